"""Reference solutions: one module per chapter, the answer to every exercise.

The exercise notebooks' solution regions are generated from these functions' source, and
every figure in the book is computed by them.
"""
