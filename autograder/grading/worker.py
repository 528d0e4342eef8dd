"""A grading worker: one process that autogrades submissions one at a time, in its own scratch
course directory, and reports each result as one JSON line.

    python -m autograder.grading.worker COURSE_ROOT SCRATCH ASSIGNMENT LIMITS_JSON JOB_PREFIX

It reads student ids, one per line, on stdin. The scratch directory is a course of its own (a
copy of the sources, its own sqlite gradebook, made once with ``generate_assignment``), so
workers never share a database or a file; the coordinator alone writes the class's gradebook.
The kernel is started by nbgrader from the settings in ``autograder.grading.course.settings``; what
the sandbox reports about it (a kernel stopped at its memory limit) goes into the result. At
its start a worker removes what killed workers left behind
(``autograder.grading.sandbox.kernel.sweep_stale_kernels``).

A worker keeps what does not change from one submission to the next: one ``NbGraderAPI``, one
session on the scratch gradebook, the released notebook. The scratch gradebook is written
without waiting for the disk (``PRAGMA synchronous=OFF``): nbgrader commits some forty times
per submission, the file only matters while the worker lives, and SQLite keeps it consistent
when the process is killed; only an operating-system crash could corrupt it, and the class's
gradebook, which the coordinator writes, keeps full durability.
"""
import json
import os
import shutil
import sqlite3
import sys
import time
from contextlib import ExitStack
from pathlib import Path

from sqlalchemy import event
from sqlalchemy.engine import Engine

from autograder.grading.limits import Limits
from autograder.grading.sandbox.processes import MARKER, die_with_parent, kill_marked
from autograder.grading.inspection import inspect_submission
from autograder.grading.outcome import outcome_of
from autograder.grading.results import Result
from autograder.grading.safe_files import UnsafeFile, read_regular, replace_folder_with_file
from autograder.grading.sandbox.kernel import sweep_stale_kernels, take_kernel_reports


def _unsynced_sqlite(connection, _record) -> None:
    """Let SQLite hand writes to the OS without waiting for the disk (see the module's docstring)."""
    if isinstance(connection, sqlite3.Connection):
        cursor = connection.cursor()
        cursor.execute("PRAGMA synchronous=OFF")
        cursor.close()


class Worker:
    """Grades submissions of ``assignment`` from ``course_root/submitted`` in ``scratch``."""

    def __init__(self, course_root: Path, scratch: Path, assignment: str, limits: Limits,
                 job_prefix: str):
        from autograder.grading.course import Course, verdicts_dir
        import nbformat
        self.source_root, self.assignment, self.job_prefix = course_root, assignment, job_prefix
        ready = scratch / "ready"
        if not ready.exists():
            if scratch.exists():
                shutil.rmtree(scratch)
            Course.create(scratch, notebooks=course_root / "source", limits=limits,
                          verdicts=verdicts_dir(course_root))
        self.course = Course(scratch, limits=limits)
        self.max_notebook_bytes = limits.notebook_bytes
        self.notebook = self.course.notebook_name(assignment)
        if not ready.exists():
            self.course.release(assignment)
            ready.touch()
        self.release = nbformat.read(scratch / "release" / assignment / self.notebook, as_version=4)
        self.api = self.course.api()
        self._open = ExitStack()
        self.gradebook = self._open.enter_context(self.course.gradebook())
        self.jobs = 0

    def close(self) -> None:
        self._open.close()

    def grade(self, student: str) -> Result:
        """Inspect, then autograde, one student's submission."""
        start = time.monotonic()
        source = self.source_root / "submitted" / student / self.assignment / self.notebook
        content = read_regular(source, self.max_notebook_bytes, "the submitted notebook")
        target = self.course.root / "submitted" / student / self.assignment
        replace_folder_with_file(target, self.notebook, content)
        inspection = inspect_submission(content, self.release, self.assignment)
        if inspection.problem:
            result = Result.not_graded(student, inspection.problem, inspection.notes)
        else:
            result = self._autograde(student, inspection.notes)
        result.seconds = time.monotonic() - start
        return result

    def _autograde(self, student: str, notes: list) -> Result:
        """nbgrader's autograde of one inspected submission, as a job of its own."""
        self.jobs += 1
        job = f"{self.job_prefix}:{os.getpid()}:{self.jobs}"
        os.environ[MARKER] = job
        take_kernel_reports()  # forget kernels of earlier submissions
        try:
            step = self.course.autograde(self.assignment, student, self.api)
        finally:
            kill_marked(job)
            os.environ.pop(MARKER, None)
        graded = self.course.root / "autograded" / student / self.assignment / self.notebook
        result = outcome_of(student, step, graded, self.course.limits, take_kernel_reports(), notes)
        if result.graded:
            result.grades = self._grades(student)
        return result

    def _grades(self, student: str) -> dict:
        """What nbgrader recorded in the scratch gradebook for this submission."""
        session = self.gradebook.db
        try:
            submission = self.gradebook.find_submission(self.assignment, student)
            return {"timestamp": submission.timestamp.isoformat() if submission.timestamp else None,
                    "notebooks": {nb.name: {
                        "late_penalty": nb.late_submission_penalty,
                        "grades": {g.name: [g.auto_score, bool(g.needs_manual_grade)] for g in nb.grades},
                        "comments": {c.name: c.auto_comment for c in nb.comments}}
                        for nb in submission.notebooks}}
        finally:
            session.rollback()  # end the read: nbgrader writes this database from other sessions


def main(argv) -> int:
    die_with_parent()
    event.listen(Engine, "connect", _unsynced_sqlite)
    out = os.fdopen(os.dup(1), "w", encoding="utf-8")  # results only; everything else to stderr
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    course_root, scratch, assignment, limits, job_prefix = argv
    try:
        sweep_stale_kernels()
        worker = Worker(Path(course_root), Path(scratch), assignment, Limits.from_json(limits),
                        job_prefix)
    except Exception as error:  # reported to the coordinator, which stops with the message
        out.write(json.dumps({"ready": False, "error": f"{type(error).__name__}: {error}"}) + "\n")
        out.flush()
        return 1
    out.write(json.dumps({"ready": True}) + "\n")
    out.flush()
    for line in sys.stdin:
        student = line.strip()
        if not student:
            continue
        try:
            result = worker.grade(student)
        except UnsafeFile as error:
            result = Result.not_graded(student, f"could not read the submission: {error}")
        except Exception as error:  # one submission's failure must not end the worker
            result = Result.not_graded(student, f"internal error of the grader: "
                                                f"{type(error).__name__}: {error}")
        out.write(result.to_json() + "\n")
        out.flush()
    worker.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
