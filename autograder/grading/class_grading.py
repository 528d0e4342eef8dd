"""Grade a whole class: N worker processes, one writer of the gradebook, resumable.

Design:
- Each worker (``autograder.grading.worker``) is a long-lived process with a scratch course directory
  of its own (sources, sqlite gradebook), where nbgrader autogrades one submission at a time.
  Workers share no database and no file, so sqlite's single-writer locking never comes into
  play and a worker killed at any moment leaves nothing behind that matters.
- This process alone writes the class's gradebook (sqlite or PostgreSQL): each result is one
  transaction holding the cell grades and the status row (``autograder.grading.recording``).
- Each submission has a fingerprint (its bytes, the source notebook and its hidden-test
  verdicts, every grading limit, and the code that judges and scores: the check helpers, the
  report decoder, the judging and scoring steps); a submission whose fingerprint is already in
  the status table is not graded again, so a re-run is idempotent and a killed run resumes
  where it stopped.
- A submission is held to its time limits in its kernel's cgroup (``autograder.grading.sandbox``);
  past ``Limits.submission_wall_seconds`` of wall time in all (a grading process that hangs) its
  worker is killed with every process the submission started, and a fresh worker takes over.
  What a killed worker's kernel leaves behind (its private folder, its cgroup) is swept when a
  run or a worker starts.
- Workers start with a small environment of their own (``WORKER_ENVIRONMENT``): nothing the
  instructor's shell holds (a database URL, a token) reaches them or their kernels.
- Nothing about one submission stops the run: whatever goes wrong while grading or recording
  it becomes that student's "could not be graded" row, with the reason in words.
"""
import fcntl
import hashlib
import json
import os
import queue
import select
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import sqlalchemy
from nbgrader.api import SubmittedAssignment

from autograder.grading import judging, preprocessors
from autograder.grading import status as statuses
from autograder.grading.course import CourseError, venv_path, verdicts_dir
from autograder.grading.limits import Limits
from autograder.grading.sandbox.processes import kill_marked
from autograder.grading.progress import Progress, summary_table
from autograder.grading.recording import recorder
from autograder.grading.results import Result, SummaryRow
from autograder.grading.sandbox.kernel import sweep_stale_kernels
from autograder.grading.safe_files import UnsafeFile, read_regular
from autograder.grading.submissions import STUDENT_ID, collect, submitted_students
from rlcourse import checks, reports

WORKER_START_SECONDS = 300
# What a worker keeps of this process's environment (and LC_* variables): where things are,
# language and threads; never credentials.
WORKER_ENVIRONMENT = ("HOME", "USER", "LOGNAME", "LANG", "LC_ALL", "TZ", "TMPDIR", "PYTHONPATH",
                      "PYTHONHASHSEED", "VIRTUAL_ENV", "MPLBACKEND", "OMP_NUM_THREADS",
                      "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_CORETYPE",
                      "OPENBLAS_L2_SIZE")
# The code that turns what a kernel reported into points: a change in it may change a grade.
JUDGING_CODE = (checks, reports, judging, preprocessors)


class WorkerError(RuntimeError):
    """A worker could not start: the message is the worker's."""


def _judging_code() -> bytes:
    return b"".join(Path(module.__file__).read_bytes() for module in JUDGING_CODE)


def grade_fingerprint(content: bytes, source: bytes, limits: Limits) -> str:
    """What a grade depends on: the submission, the source (notebook and verdicts), the limits
    and the judging code."""
    digest = hashlib.sha256()
    for part in (content, source, limits.to_json().encode(), _judging_code()):
        digest.update(hashlib.sha256(part).digest())
    return digest.hexdigest()


def worker_environment() -> dict:
    """The environment of a worker: ``WORKER_ENVIRONMENT`` of this one, this venv first on PATH."""
    kept = {name: value for name, value in os.environ.items()
            if name in WORKER_ENVIRONMENT or name.startswith("LC_")}
    return {**kept, "PATH": venv_path()}


class WorkerProcess:
    """One ``autograder.grading.worker`` subprocess, driven over its stdin and stdout."""

    def __init__(self, course, assignment: str, scratch: Path, job_prefix: str):
        self.course, self.assignment, self.scratch = course, assignment, scratch
        self.job_prefix = job_prefix
        self.process = None

    def start(self) -> None:
        self.scratch.parent.mkdir(parents=True, exist_ok=True)
        log = open(self.scratch.with_suffix(".log"), "ab")
        self.process = subprocess.Popen(
            [sys.executable, "-m", "autograder.grading.worker", str(self.course.root), str(self.scratch),
             self.assignment, self.course.limits.to_json(), self.job_prefix],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, env=worker_environment(),
            start_new_session=True, text=True, bufsize=1)
        log.close()
        reply = self._read(WORKER_START_SECONDS)
        if not reply or not reply.get("ready"):
            self.kill()
            why = reply.get("error") if reply else f"no answer (see {self.scratch.with_suffix('.log')})"
            raise WorkerError(f"a grading worker could not start: {why}")

    def _read(self, timeout: float) -> dict | None:
        """The worker's next JSON line, or None if it died or took longer than ``timeout``."""
        ready, _, _ = select.select([self.process.stdout], [], [], max(0.0, timeout))
        if not ready:
            return None
        line = self.process.stdout.readline()
        return json.loads(line) if line else None

    def grade(self, student: str, timeout: float) -> Result:
        """The worker's result for ``student``; a result that says why if it died or hung."""
        self.process.stdin.write(student + "\n")
        self.process.stdin.flush()
        reply = self._read(timeout)
        if reply is not None:
            return Result(**reply)
        alive = self.process.poll() is None
        self.kill()
        if alive:
            reason = (f"timed out: grading took longer than {timeout:g} s of wall-clock time in all, "
                      "so it was stopped (e.g. a loop that waits and ignores the interrupt sent at "
                      "the per-cell time limit)")
        else:
            reason = (f"the grading process died (exit status {self.process.returncode}), "
                      "e.g. the notebook used up the memory")
        return Result.not_graded(student, reason)

    def kill(self) -> None:
        """End the worker and every process of its jobs (kernels, what student code started)."""
        if self.process is None:
            return
        try:
            os.killpg(self.process.pid, signal.SIGKILL)
        except OSError:
            pass
        self.process.wait()
        kill_marked(f"{self.job_prefix}:{self.process.pid}:")
        self.process = None

    def close(self) -> None:
        """Let the worker finish (end of its input), then make sure nothing is left."""
        if self.process is None:
            return
        self.process.stdin.close()
        try:
            self.process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            pass
        self.kill()


@dataclass
class ClassReport:
    """What a run did: the summary rows and counts."""

    rows: list = field(default_factory=list)
    graded: int = 0
    failed: int = 0
    skipped: int = 0
    elapsed: float = 0.0

    def table(self) -> str:
        return summary_table(self.rows, self.elapsed, self.skipped)


class _Lock:
    """One grading run per course and assignment at a time (released even on kill -9)."""

    def __init__(self, path: Path):
        path.parent.mkdir(parents=True, exist_ok=True)
        self.handle = open(path, "w")
        try:
            fcntl.flock(self.handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.handle.close()
            raise CourseError(f"another grading run of this assignment is going on ({path})") from None

    def release(self) -> None:
        self.handle.close()


def batch_of(student: str, batches: int) -> int:
    """The batch (0 .. batches - 1) a student's submission belongs to: the same in every run,
    whatever else is in the class."""
    return int.from_bytes(hashlib.sha256(student.encode()).digest()[:8], "big") % batches


@dataclass(frozen=True)
class Batch:
    """Batch ``index`` of ``count``: the students a run grades, when a class is split between
    runs (e.g. the tasks of a Slurm job array); the whole class is batch 0 of 1."""

    index: int = 0
    count: int = 1

    def __post_init__(self):
        if not 0 <= self.index < self.count:
            raise CourseError(f"no batch {self.index} of {self.count}: batches are numbered "
                              f"0 to {self.count - 1}")

    @classmethod
    def parse(cls, text: str) -> "Batch":
        """``I/N`` -> batch I of N."""
        try:
            index, count = (int(part) for part in text.split("/"))
        except ValueError:
            raise CourseError(f"a batch is I/N, e.g. 0/10, not {text!r}") from None
        return cls(index, count)

    def holds(self, student: str) -> bool:
        return batch_of(student, self.count) == self.index

    def name(self, assignment: str) -> str:
        """The run's name: the assignment, and the batch if the class is split."""
        return assignment if self.count == 1 else f"{assignment}-batch-{self.index}-of-{self.count}"


def _job_prefix(course, assignment: str, batch: Batch = Batch()) -> str:
    return hashlib.sha1(f"{course.root}:{batch.name(assignment)}".encode()).hexdigest()[:16]


def _todo(course, assignment, known, students, source, force) -> tuple[dict, int]:
    """student -> fingerprint of those to grade now, and how many are unchanged."""
    notebook = course.notebook_name(assignment)
    todo, skipped = {}, 0
    for student in students:
        try:
            content = read_regular(course.root / "submitted" / student / assignment / notebook,
                                   course.limits.notebook_bytes, "the submitted notebook")
        except UnsafeFile as error:
            content = str(error).encode()  # graded (and refused) again only if that changes
        mark = grade_fingerprint(content, source, course.limits)
        previous = known.get((assignment, student))
        if not force and previous is not None and previous.fingerprint == mark:
            skipped += 1
        else:
            todo[student] = mark
    return todo, skipped


def _run_pool(course, assignment, todo: dict, workers: int, timeout: float, on_result,
              base: Path, prefix: str) -> None:
    """Grade ``todo`` with ``workers`` worker processes whose scratch courses are in ``base`` and
    whose jobs are marked ``prefix``; ``on_result`` runs in this thread."""
    jobs, results = queue.Queue(), queue.Queue()
    for student in todo:
        jobs.put(student)
    stop = threading.Event()

    def slot(index: int) -> None:
        worker = None
        try:
            while not stop.is_set():
                try:
                    student = jobs.get_nowait()
                except queue.Empty:
                    break
                if worker is None:
                    worker = WorkerProcess(course, assignment, base / f"worker-{index}", prefix)
                    worker.start()
                result = worker.grade(student, timeout)
                if worker.process is None:  # killed: the next submission gets a new worker
                    worker = None
                results.put(result)
        except BaseException as error:  # noqa: BLE001  reported by the main thread
            results.put(error)
        finally:
            if worker is not None:
                worker.close()

    threads = [threading.Thread(target=slot, args=(i,), daemon=True) for i in range(workers)]
    for thread in threads:
        thread.start()
    try:
        for _ in range(len(todo)):
            item = results.get()
            if isinstance(item, BaseException):
                raise CourseError(str(item)) from item
            on_result(item)
    finally:
        stop.set()
        for thread in threads:
            thread.join(timeout=60)
        kill_marked(prefix)


def _summary_rows(writer, students) -> list[SummaryRow]:
    """The summary row of each student with a status."""
    session, assignment = writer.session, writer.assignment
    known = statuses.read(session, assignment)
    max_score = writer.gradebook.find_assignment(assignment).max_score
    scores = dict(session.execute(
        sqlalchemy.select(SubmittedAssignment.student_id, SubmittedAssignment.score)
        .where(SubmittedAssignment.assignment_id == writer.assignment_id)).all())
    session.commit()
    return [SummaryRow(student, row.status, scores.get(student), max_score, row.reason or row.notes)
            for student in sorted(students) if (row := known.get((assignment, student)))]


def grade_class(course, assignment: str, folder, workers: int | None = None, force: bool = False,
                stream=None, batch: Batch = Batch(), scratch: Path | None = None) -> ClassReport:
    """Collect every submission in ``folder`` and grade those not graded yet in this form.

    Args:
        course: the ``Course`` (its ``limits`` hold for every submission).
        assignment: the assignment's name.
        folder: submissions in nbgrader's layout or a flat ``<student>.ipynb`` / ``.zip`` export.
        workers: worker processes (default: the number of cores).
        force: grade every submission again, changed or not.
        stream: where the progress line goes (default: stderr).
        batch: grade only the students of this batch (runs of other batches may go on at the
            same time, on this machine or others, on one PostgreSQL gradebook).
        scratch: where the workers' scratch courses go (default: the course's ``.grading/``),
            e.g. a node's local disk.
    """
    start = time.monotonic()
    notebook = course.notebook_name(assignment)
    workers = max(1, int(workers or os.cpu_count() or 1))
    run = batch.name(assignment)
    lock = _Lock(course.root / ".grading" / f"{run}.lock")
    base = Path(scratch or course.root / ".grading") / run
    prefix = _job_prefix(course, assignment, batch)
    try:
        kill_marked(prefix)  # left over by a run killed with -9
        sweep_stale_kernels()
        shutil.rmtree(base, ignore_errors=True)
        collected = collect(folder, course.root, assignment, notebook, course.limits.notebook_bytes,
                            keep=batch.holds)
        source = ((course.root / "source" / assignment / notebook).read_bytes()
                  + (verdicts_dir(course.root) / f"{assignment}.json").read_bytes())
        with recorder(course, assignment) as writer:
            report = _grade_collected(writer, collected, source, workers, force, stream,
                                      base, prefix)
        report.rows += [SummaryRow(s, statuses.NOT_COLLECTED, None, None, why)
                        for s, why in sorted(collected.problems.items()) if not STUDENT_ID.match(s)]
        report.elapsed = time.monotonic() - start
        return report
    finally:
        lock.release()


def _grade_collected(writer, collected, source: bytes, workers: int, force: bool,
                     stream, base: Path, prefix: str) -> ClassReport:
    """Grade the collected submissions not graded yet; record each result as it comes."""
    course, assignment = writer.course, writer.assignment
    todo, skipped = _todo(course, assignment, statuses.read(writer.session, assignment),
                          collected.students, source, force)
    writer.session.commit()  # end the read: no transaction stays open while workers grade
    unreadable = {s: why for s, why in collected.problems.items() if STUDENT_ID.match(s)}
    progress = Progress(len(todo) + len(unreadable), min(workers, max(1, len(todo))), stream)
    report = ClassReport(skipped=skipped)

    def on_result(result: Result, mark: str | None = None) -> None:
        result = _record(writer, result, mark or todo[result.student])
        report.graded += result.graded
        report.failed += not result.graded
        progress.update(result.student, result.graded, result.reason or result.status)

    for student, why in sorted(unreadable.items()):
        on_result(Result.not_graded(student, why), grade_fingerprint(why.encode(), source, course.limits))
    if todo:
        _run_pool(course, assignment, todo, min(workers, len(todo)),
                  course.limits.submission_wall_seconds, on_result, base, prefix)
    progress.close()
    report.rows = _summary_rows(writer, set(collected.students) | set(unreadable))
    return report


def _record(writer, result: Result, mark: str) -> Result:
    """Record ``result``; if that fails, record why instead, as that student's "could not be
    graded" row (and if even that fails, say so and go on: the next run grades them again)."""
    try:
        return writer.record(result, mark)
    except Exception as error:  # noqa: BLE001  one student's problem must not stop the class
        failed = Result.not_graded(result.student, f"internal error of the grader while recording "
                                                   f"the result: {type(error).__name__}: {error}")
    try:
        return writer.record(failed, mark)
    except Exception as error:  # noqa: BLE001
        print(f"rl-course-grade: could not record {result.student}: {error}", file=sys.stderr)
        failed.reason += " (not recorded: graded again by the next run)"
        return failed


def class_status(course, assignment: str, folder=None) -> dict:
    """{status: how many} for the class of ``assignment``, whatever ran its grading: those with
    a status row, and, given the submissions ``folder``, those in it without one yet."""
    with course.gradebook() as gradebook:
        statuses.ensure_table(gradebook.db)
        known = statuses.read(gradebook.db, assignment)
        gradebook.db.commit()
    counts = {statuses.GRADED: 0, statuses.NOT_GRADED: 0}
    for row in known.values():
        counts[row.status] = counts.get(row.status, 0) + 1
    if folder is not None:
        waiting = set(submitted_students(folder, assignment)) - {s for _, s in known}
        counts["not graded yet"] = len(waiting)
    return counts
