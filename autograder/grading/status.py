"""What happened to each student's submission of each assignment, kept in the gradebook.

nbgrader's gradebook holds scores only, so a submission it could not grade reads as 0.0. A
table of ours, ``rl_grading_status``, in the same database, says per (assignment, student):
``graded``, ``could not be graded`` (with the reason in words) and any note (a locked cell that
was edited and restored, a cell stopped at the time limit); ``not submitted`` is every student
of the gradebook without a submission. Rows are written in the same transaction as the grades,
so a status never describes grades that are not there.
"""
import csv
from dataclasses import dataclass
from pathlib import Path

from sqlalchemy import Column, DateTime, MetaData, String, Table, Text, delete, insert, select

GRADED = "graded"
NOT_GRADED = "could not be graded"
NOT_SUBMITTED = "not submitted"
NOT_COLLECTED = "not collected"  # a file in the submissions folder that names no valid student

METADATA = MetaData()
TABLE = Table(
    "rl_grading_status", METADATA,
    Column("assignment", String(128), primary_key=True),
    Column("student", String(128), primary_key=True),
    Column("status", String(32), nullable=False),
    Column("reason", Text, nullable=False, default=""),
    Column("notes", Text, nullable=False, default=""),
    Column("fingerprint", String(64), nullable=False, default=""),
    Column("finished_at", DateTime),
)


@dataclass
class Status:
    """One row of the table."""

    assignment: str
    student: str
    status: str
    reason: str = ""
    notes: str = ""
    fingerprint: str = ""
    finished_at: object = None


def ensure_table(session) -> None:
    """Create the table in the gradebook's database if it is not there yet."""
    METADATA.create_all(session.get_bind(), checkfirst=True)


def write(session, status: Status) -> None:
    """Replace the row of (assignment, student) within ``session``'s transaction (no commit)."""
    session.execute(delete(TABLE).where(TABLE.c.assignment == status.assignment,
                                        TABLE.c.student == status.student))
    session.execute(insert(TABLE).values(**vars(status)))


def read(session, assignment: str | None = None) -> dict[tuple, Status]:
    """(assignment, student) -> Status, for one assignment or all."""
    query = select(TABLE)
    if assignment is not None:
        query = query.where(TABLE.c.assignment == assignment)
    return {(r.assignment, r.student): Status(**r._asdict()) for r in session.execute(query)}


def status_of(row: dict, statuses: dict, submissions: set) -> Status:
    """The status of one row of nbgrader's CSV export, given the (assignment, student) pairs
    that have a submission in the gradebook."""
    key = (row["assignment"], row["student_id"])
    if key in statuses:
        return statuses[key]
    if key not in submissions:
        return Status(*key, NOT_SUBMITTED)
    return Status(*key, GRADED, notes="graded outside rl-course-grade")


def add_status_columns(nbgrader_csv: Path, statuses: dict, submissions: set, target: Path) -> Path:
    """nbgrader's CSV export with ``status``, ``reason`` and ``notes`` columns added.

    A submission that could not be graded keeps nbgrader's 0.0 in ``score`` but says so in
    ``status``; ``not submitted`` rows are students of the gradebook with no submission.
    """
    with open(nbgrader_csv, newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        fields, rows = list(reader.fieldnames or []), list(reader)
    submitted = {(r["assignment"], r["student_id"]) for r in rows}
    with open(target, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields + ["status", "reason", "notes"])
        writer.writeheader()
        for row in rows:
            status = status_of(row, statuses, submissions)
            writer.writerow({**row, "status": status.status, "reason": status.reason,
                             "notes": status.notes})
        for (assignment, student), status in sorted(statuses.items()):
            if (assignment, student) not in submitted:  # e.g. a student nbgrader does not list
                writer.writerow({"assignment": assignment, "student_id": student,
                                 "status": status.status, "reason": status.reason,
                                 "notes": status.notes})
    return target
