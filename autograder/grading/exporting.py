"""Grades to CSV: nbgrader's own export, with the status of every submission added."""
import tempfile
from pathlib import Path

from autograder.grading import status as statuses


def export_with_status(course, path) -> Path:
    """Write ``path``: nbgrader's CSV columns, then ``status``, ``reason`` and ``notes``.

    A submission that could not be graded shows nbgrader's 0.0 as its score, and says in
    ``status`` and ``reason`` that this is not a grade.
    """
    path = Path(path).resolve()
    if path.parent and not path.parent.is_dir():
        raise FileNotFoundError(f"no folder {path.parent} to write {path.name} in")
    with tempfile.TemporaryDirectory() as scratch:
        raw = course.export_nbgrader_csv(Path(scratch) / "nbgrader.csv")
        with course.gradebook() as gradebook:
            statuses.ensure_table(gradebook.db)
            known = statuses.read(gradebook.db)
            submitted = {(s.assignment.name, s.student.id)
                         for a in gradebook.assignments for s in a.submissions}
        return statuses.add_status_columns(raw, known, submitted, path)
