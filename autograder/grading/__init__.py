"""Grading: what an instructor runs (course, class grading, workers, recording, status, export, feedback, judging of hidden tests); it never imports ``autograder.authoring``."""
