"""Build the book: the student exercise notebooks first, then Jupyter Book.

    python tools/build_book.py          # incremental: pages whose code did not change come from the cache
    python tools/build_book.py --clean  # from scratch (the execution cache too)

The exercise pages are the nbgrader *release* of each assignment (no solutions, no hidden
tests), generated into ``book/exercises/`` by the same instructor code that releases them to
a class. The chapter pages that the execution cache lacks run first, one per core
(``book/_ext/page_execution.py``); Sphinx then finds them all in the cache. The build treats
every warning as an error and prints the page to open.
"""
import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(REPO), str(REPO / "book" / "_ext")]  # the course's packages; page_execution

import nbformat  # noqa: E402
import yaml  # noqa: E402

import page_execution  # noqa: E402
from autograder.grading.course import Course  # noqa: E402

EXERCISES = REPO / "book" / "exercises"
BUILD = REPO / "_build"
# A chapter page marks each section its exercises practise with a label
# ``(practised-<assignment>-<slug>)=`` on the line above the section's heading.
PRACTISED = re.compile(r"^\((practised-[\w-]+)\)=\n#+ (.+)$", re.MULTILINE)


def backlinks(assignment: str) -> str | None:
    """Markdown linking an exercise page back to its chapter and the sections it practises."""
    page = REPO / "book" / f"{assignment}.md"
    if not page.is_file():
        return None
    text = page.read_text(encoding="utf-8")
    title = re.search(r"^# (.+)$", text, re.MULTILINE)
    chapter = title.group(1) if title else assignment
    sections = [f"[{heading}](#{label})" for label, heading in PRACTISED.findall(text)]
    line = f"These exercises practise the chapter [{chapter}](../{assignment}.md)"
    return line + (": " + "; ".join(sections) + "." if sections else ".")


def add_backlinks(notebook: Path, assignment: str) -> None:
    """Insert the back-links as the second cell (after the notebook's title)."""
    text = backlinks(assignment)
    if text is None:
        return
    nb = nbformat.read(notebook, as_version=4)
    nb.cells.insert(1, nbformat.v4.new_markdown_cell(text))
    nbformat.write(nb, notebook)


def write_exercise_pages() -> list[Path]:
    """Release every assignment into a scratch course and copy the student notebooks."""
    EXERCISES.mkdir(parents=True, exist_ok=True)
    written = []
    with tempfile.TemporaryDirectory() as scratch:
        course = Course.create(Path(scratch) / "course")
        for assignment in course.assignments:
            for notebook in sorted(course.release(assignment).glob("*.ipynb")):
                target = EXERCISES / f"{assignment}.ipynb"
                shutil.copyfile(notebook, target)
                add_backlinks(target, assignment)
                written.append(target)
    return written


def toc_pages() -> list[Path]:
    """The source file of every page in ``_toc.yml``, root first."""
    toc = yaml.safe_load((REPO / "_toc.yml").read_text(encoding="utf-8"))
    files = [toc["root"]] + [entry["file"] for part in toc["parts"] for entry in part["chapters"]]
    return [REPO / f"{name}.md" for name in files if (REPO / f"{name}.md").is_file()]


def execute_pages() -> None:
    """Run the pages the execution cache lacks, in parallel, with the book's execution settings."""
    execute = yaml.safe_load((REPO / "_config.yml").read_text(encoding="utf-8"))["execute"]
    start = time.perf_counter()
    done = page_execution.execute_uncached(toc_pages(), REPO, REPO / execute["cache"], execute["timeout"],
                                           exclude=tuple(execute.get("exclude_patterns", ())))
    if done:
        times = ", ".join(f"{page.stem} {result:.0f} s" if isinstance(result, float) else f"{page.stem} FAILED"
                          for page, result in done.items())
        print(f"executed {len(done)} page(s) in {time.perf_counter() - start:.0f} s ({times})")


def build_html() -> int:
    command = [str(Path(sys.executable).parent / "jupyter-book"), "build", str(REPO),
               "--builder", "html", "-W", "-n", "--keep-going"]
    return subprocess.call(command, cwd=REPO)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clean", action="store_true", help="delete _build (and its cache) first")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    if args.clean and BUILD.exists():
        shutil.rmtree(BUILD)
    write_exercise_pages()
    execute_pages()
    status = build_html()
    elapsed = time.perf_counter() - start
    index = BUILD / "html" / "index.html"
    if status != 0:
        print(f"book build FAILED after {elapsed:.0f} s (warnings count as errors; see above)")
        return status
    print(f"book built in {elapsed:.0f} s: open {index}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
