"""Instructor tools: the exercise notebooks' specifications, the generator that writes the
nbgrader source notebooks from them and from ``solutions``, and the grading command line."""
