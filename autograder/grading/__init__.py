"""Grading: what an instructor runs (course, class grading, workers, recording, status, export, feedback, judging of hidden tests); it never imports ``autograder.authoring``."""
import sys

# jsonschema, which nbformat imports, checks the "iri" string formats with rfc3987_syntax when
# that is installed, and importing it builds a grammar: 1.5 s of CPU at the start of every
# grading process (each worker, each task of a job array), for formats that nothing graded
# uses. Without it jsonschema leaves those formats unchecked.
sys.modules.setdefault("rfc3987_syntax", None)
