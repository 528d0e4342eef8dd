"""Authoring: what a course author writes (the cell specification, the chapters' specs) and the generator that turns it into nbgrader source notebooks and hidden-test verdicts."""
