"""Write one submission's outcome into the class's gradebook, all of it or nothing.

Only the coordinating process writes the gradebook. Each outcome, the grades of every cell and
the status row, is one database transaction: killed halfway (kill -9 included), the database
rolls back and the gradebook keeps the previous state of that submission; it never holds a
half-written grade.

A ``Recorder`` keeps one gradebook session open for a whole grading run and learns the
assignment's structure (notebooks, graded cells, commented cells) once; each outcome is then a
handful of SQL statements on nbgrader's own tables, rather than an ORM walk that loads every
cell again. A submission graded before keeps its rows, so manual scores and comments that an
instructor added in formgrader survive a re-grade, as with ``nbgrader autograde``.
"""
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from nbgrader import utils
from nbgrader.api import Comment, Grade, Student, SubmittedAssignment, SubmittedNotebook, new_uuid
from sqlalchemy import delete, insert, select, update

from autograder.grading import safe_files
from autograder.grading.course import CourseError
from autograder.grading.outcome import MAX_GRADED_NOTEBOOK_BYTES
from autograder.grading.results import Result
from autograder.grading import status as statuses

SUBMISSIONS, NOTEBOOKS = SubmittedAssignment.__table__, SubmittedNotebook.__table__
GRADES, COMMENTS, STUDENTS = Grade.__table__, Comment.__table__, Student.__table__


@dataclass
class _Notebook:
    """One notebook of the assignment: its id and the cell id of each grade and comment."""

    id: str
    grades: dict
    comments: dict


def _layout(gradebook, assignment: str) -> tuple[str, dict]:
    """The assignment's id and {notebook name: _Notebook}, as nbgrader's add_submission sees it."""
    found = gradebook.find_assignment(assignment)
    notebooks = {}
    for notebook in found.notebooks:
        graded = list(notebook.grade_cells) + list(notebook.task_cells)
        commented = list(notebook.solution_cells) + list(notebook.task_cells)
        notebooks[notebook.name] = _Notebook(notebook.id, {c.name: c.id for c in graded},
                                             {c.name: c.id for c in commented})
    return found.id, notebooks


class Recorder:
    """Stores workers' results for one assignment in ``course``'s gradebook, one transaction each."""

    def __init__(self, course, gradebook, assignment: str):
        self.course, self.gradebook, self.assignment = course, gradebook, assignment
        self.session = gradebook.db
        statuses.ensure_table(self.session)
        self.assignment_id, self.notebooks = _layout(gradebook, assignment)
        if not self.notebooks:  # nbgrader learns an assignment's cells when it is released
            raise CourseError(f"the gradebook does not know the cells of {assignment} yet: release "
                              f"it first (rl-course-grade release {course.root} {assignment})")
        self.students = set(self.session.execute(select(STUDENTS.c.id)).scalars())
        self.session.commit()

    def record(self, result: Result, fingerprint: str) -> Result:
        """Store a worker's result (graded or not) for one student, in one transaction; the
        result as stored (not graded, with the reason, if its graded notebook cannot be kept)."""
        autograded = self.course.root / "autograded" / result.student / self.assignment
        if result.graded:
            result = self._keep_graded_notebook(result, autograded)
        if not result.graded:
            safe_files.remove(autograded)  # no stale graded notebook, so no feedback for it either
        try:
            self._add_student(result.student)
            submission = self._submission_id(result.student)
            if result.graded:
                self._store_grades(submission, result.student, result.grades)
            elif submission is not None:
                self._delete_submission(submission)
            statuses.write(self.session, statuses.Status(
                self.assignment, result.student, result.status, result.reason,
                "; ".join(result.notes), fingerprint, datetime.now(timezone.utc)))
            self.session.commit()
        except BaseException:
            self.session.rollback()
            self.students = set(self.session.execute(select(STUDENTS.c.id)).scalars())
            raise
        return result

    @staticmethod
    def _keep_graded_notebook(result: Result, autograded: Path) -> Result:
        """Copy the graded notebook (only it: a regular file, read without following a link,
        within the size limit) into the course; a result that says why if it cannot be."""
        path = Path(result.graded_notebook)
        try:
            content = safe_files.read_regular(path, MAX_GRADED_NOTEBOOK_BYTES, "the graded notebook")
        except safe_files.UnsafeFile as error:
            return Result.not_graded(result.student, f"the graded notebook could not be kept: "
                                                     f"{error}", result.notes)
        safe_files.replace_folder_with_file(autograded, path.name, content)
        return result

    def _add_student(self, student: str) -> None:
        if student not in self.students:
            self.session.execute(insert(STUDENTS).values(id=student))
            self.students.add(student)

    def _submission_id(self, student: str) -> str | None:
        return self.session.execute(select(SUBMISSIONS.c.id).where(
            SUBMISSIONS.c.assignment_id == self.assignment_id,
            SUBMISSIONS.c.student_id == student)).scalar()

    def _store_grades(self, submission: str | None, student: str, grades: dict) -> None:
        """Create the submission's rows or update those there; scores as the worker found them."""
        timestamp = utils.parse_utc(grades["timestamp"]) if grades.get("timestamp") else None
        if submission is None:
            submission = new_uuid()
            self.session.execute(insert(SUBMISSIONS).values(
                id=submission, assignment_id=self.assignment_id, student_id=student,
                timestamp=timestamp))
        else:
            self.session.execute(update(SUBMISSIONS).where(SUBMISSIONS.c.id == submission)
                                 .values(timestamp=timestamp))
        for name, notebook in self.notebooks.items():
            self._store_notebook(submission, notebook, grades["notebooks"][name])

    def _store_notebook(self, submission: str, notebook: _Notebook, recorded: dict) -> None:
        submitted = self.session.execute(select(NOTEBOOKS.c.id).where(
            NOTEBOOKS.c.assignment_id == submission, NOTEBOOKS.c.notebook_id == notebook.id)).scalar()
        grades = {cell: {"auto_score": recorded["grades"][name][0],
                         "needs_manual_grade": recorded["grades"][name][1]}
                  for name, cell in notebook.grades.items()}
        comments = {cell: {"auto_comment": recorded["comments"].get(name)}
                    for name, cell in notebook.comments.items()}
        if submitted is None:
            submitted = new_uuid()
            self.session.execute(insert(NOTEBOOKS).values(
                id=submitted, assignment_id=submission, notebook_id=notebook.id, flagged=False,
                late_submission_penalty=recorded["late_penalty"]))
            self._insert(GRADES, submitted, grades)
            self._insert(COMMENTS, submitted, comments)
            return
        self.session.execute(update(NOTEBOOKS).where(NOTEBOOKS.c.id == submitted)
                             .values(late_submission_penalty=recorded["late_penalty"]))
        for table, rows in ((GRADES, grades), (COMMENTS, comments)):
            for cell, values in rows.items():
                self._upsert(table, submitted, cell, values)

    def _insert(self, table, submitted: str, rows: dict) -> None:
        """Add the rows {cell id: values} of a new submitted notebook, in one statement."""
        if rows:
            self.session.execute(insert(table), [
                {"id": new_uuid(), "notebook_id": submitted, "cell_id": cell, **values}
                for cell, values in rows.items()])

    def _upsert(self, table, submitted: str, cell: str, values: dict) -> None:
        """Set ``values`` on the row of (submitted notebook, cell), adding the row if missing."""
        where = (table.c.notebook_id == submitted, table.c.cell_id == cell)
        if self.session.execute(update(table).where(*where).values(**values)).rowcount == 0:
            self._insert(table, submitted, {cell: values})

    def _delete_submission(self, submission: str) -> None:
        """Remove a submission's grades: one that could not be graded has no score at all."""
        notebooks = select(NOTEBOOKS.c.id).where(NOTEBOOKS.c.assignment_id == submission)
        for table in (GRADES, COMMENTS):
            self.session.execute(delete(table).where(table.c.notebook_id.in_(notebooks)))
        self.session.execute(delete(NOTEBOOKS).where(NOTEBOOKS.c.assignment_id == submission))
        self.session.execute(delete(SUBMISSIONS).where(SUBMISSIONS.c.id == submission))


@contextmanager
def recorder(course, assignment: str):
    """A ``Recorder`` on ``course``'s gradebook, open until the block ends."""
    with course.gradebook() as gradebook:
        yield Recorder(course, gradebook, assignment)

