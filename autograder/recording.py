"""Write one submission's outcome into the class's gradebook, all of it or nothing.

Only the coordinating process writes the gradebook. Each outcome, the grades of every cell and
the status row, is one database transaction: killed halfway (kill -9 included), the database
rolls back and the gradebook keeps the previous state of that submission; it never holds a
half-written grade.
"""
import shutil
from datetime import datetime, timezone
from pathlib import Path

from nbgrader import utils
from nbgrader.api import Comment, Grade, MissingEntry, SubmittedAssignment, SubmittedNotebook

from autograder import status as statuses


def _new_submission(gradebook, assignment: str, student: str):
    """nbgrader's add_submission without its commit: the structure of the assignment, empty."""
    with gradebook.db.no_autoflush:
        submission = SubmittedAssignment(assignment=gradebook.find_assignment(assignment),
                                         student=gradebook.find_student(student))
        for notebook in submission.assignment.notebooks:
            submitted = SubmittedNotebook(notebook=notebook, assignment=submission)
            for cell in notebook.grade_cells:
                Grade(cell_id=cell.id, notebook=submitted)
            for cell in notebook.solution_cells:
                Comment(cell_id=cell.id, notebook=submitted)
            for cell in notebook.task_cells:
                Comment(cell_id=cell.id, notebook=submitted)
                Grade(cell_id=cell.id, notebook=submitted)
        gradebook.db.add(submission)  # cascades to the notebooks, grades and comments
    gradebook.db.flush()
    gradebook.db.expire_all()  # reload the new rows (cell names) within this transaction
    return gradebook.find_submission(assignment, student)


def _fill(submission, grades: dict) -> None:
    """Copy the scores and comments that a worker's nbgrader recorded."""
    submission.timestamp = utils.parse_utc(grades["timestamp"]) if grades.get("timestamp") else None
    for notebook in submission.notebooks:
        recorded = grades["notebooks"][notebook.name]
        notebook.late_submission_penalty = recorded["late_penalty"]
        for grade in notebook.grades:
            grade.auto_score, grade.needs_manual_grade = recorded["grades"][grade.name]
        for comment in notebook.comments:
            comment.auto_comment = recorded["comments"].get(comment.name)


def _replace_dir(source: Path, target: Path) -> None:
    """Put a copy of ``source`` at ``target``, replacing what was there, never half of it."""
    staging = target.with_name(f".{target.name}.incoming")
    if staging.exists():
        shutil.rmtree(staging)
    shutil.copytree(source, staging)
    if target.exists():
        shutil.rmtree(target)
    staging.rename(target)


def record(course, assignment: str, result: dict, fingerprint: str) -> None:
    """Store a worker's result (graded or not) for one student, in one transaction."""
    student = result["student"]
    graded = result["status"] == statuses.GRADED
    autograded = course.root / "autograded" / student / assignment
    if graded:
        _replace_dir(Path(result["autograded"]), autograded)
    elif autograded.exists():
        shutil.rmtree(autograded)  # no stale graded notebook, so no feedback for it either
    with course.gradebook() as gradebook:
        gradebook.update_or_create_student(student)
        session = gradebook.db
        try:
            try:
                submission = gradebook.find_submission(assignment, student)
            except MissingEntry:
                submission = _new_submission(gradebook, assignment, student) if graded else None
            if graded:
                _fill(submission, result["grades"])
            elif submission is not None:
                for notebook in submission.notebooks:
                    for row in list(notebook.grades) + list(notebook.comments):
                        session.delete(row)
                    session.delete(notebook)
                session.delete(submission)
            statuses.write(session, statuses.Status(
                assignment, student, result["status"], result.get("reason", ""),
                "; ".join(result.get("notes", [])), fingerprint, datetime.now(timezone.utc)))
            session.commit()
        except BaseException:
            session.rollback()
            raise
