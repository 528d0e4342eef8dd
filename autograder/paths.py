"""Where the course's files are: shared by the authoring and grading wings."""
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
REPO = PACKAGE.parent
NOTEBOOKS = REPO / "notebooks"  # the generated nbgrader source notebooks, one folder each
VERDICTS = PACKAGE / "verdicts"  # the hidden tests' verdicts, <assignment>.json
