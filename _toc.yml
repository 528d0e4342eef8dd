# Chapters in the order of the lecture slides.
format: jb-book
root: book/index
parts:
  - caption: Chapters
    numbered: true
    chapters:
      - file: book/ch01_intro
      - file: book/ch02_bandits
      - file: book/ch03_dp
      - file: book/ch04_td
      - file: book/ch05_fa
      - file: book/ch06_pg
      - file: book/ch07_mbrl
  - caption: Exercises
    chapters:
      - file: book/exercises/ch01_intro
      - file: book/exercises/ch02_bandits
      - file: book/exercises/ch03_dp
      - file: book/exercises/ch04_td
      - file: book/exercises/ch05_fa
      - file: book/exercises/ch06_pg
      - file: book/exercises/ch07_mbrl
  - caption: Reference
    chapters:
      - file: book/glossary
