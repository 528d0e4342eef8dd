"""Grading a class on a Slurm cluster: one job array whose task i grades batch i of the class.

``rl-course-grade slurm COURSE ASSIGNMENT SUBMISSIONS --tasks N`` writes the job script into
the course (``.grading/slurm/<assignment>.sh``) and, with ``--submit``, hands it to ``sbatch``.
Every task runs the ordinary grading command on its batch (``rl-course-grade grade ...
--batch $SLURM_ARRAY_TASK_ID/N``), with its workers' scratch courses on the node's local disk,
and records into the course's PostgreSQL gradebook: one transaction per submission, only its
own students' rows, so the gradebook is whole when every task has ended, and a task that is
cancelled or fails is simply submitted again (it resumes where it stopped). The course folder
(sources, verdicts, configuration, graded notebooks) must be on a file system every node
sees; feedback is written afterwards, once, by ``rl-course-grade feedback`` in that folder.
"""
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from autograder.grading.course import CourseError, configured_db_url

SQLITE_REFUSED = ("a Slurm job array needs a PostgreSQL gradebook: its tasks write at the same "
                  "time from several machines, and a shared sqlite file on a network file system "
                  "loses writes. Set the course up with `rl-course-grade setup COURSE --db "
                  "postgresql+psycopg://USER:PASSWORD@HOST/DB` (or pass --db here)")


@dataclass(frozen=True)
class ArrayJob:
    """A job array that grades ``assignment`` of ``course`` in ``tasks`` batches."""

    course: Path
    assignment: str
    submissions: Path
    tasks: int
    partition: str | None = None
    time: str | None = None
    cpus_per_task: int = 2
    scratch: str = "${TMPDIR:-/tmp}"  # the node's local disk, as the shell on the node sees it

    @property
    def script_path(self) -> Path:
        return self.course / ".grading" / "slurm" / f"{self.assignment}.sh"

    @property
    def log_pattern(self) -> Path:
        return self.course / ".grading" / "slurm" / f"{self.assignment}-%A-%a.log"

    def script(self, command: list[str]) -> str:
        """The sbatch script; ``command`` runs the instructor command (e.g. this venv's)."""
        options = [f"--job-name=rl-{self.assignment}", f"--array=0-{self.tasks - 1}",
                   f"--cpus-per-task={self.cpus_per_task}", f"--output={self.log_pattern}"]
        options += [f"--partition={self.partition}"] if self.partition else []
        options += [f"--time={self.time}"] if self.time else []
        grade = [*command, "grade", str(self.course), self.assignment, str(self.submissions),
                 "--batch", f"$SLURM_ARRAY_TASK_ID/{self.tasks}",
                 "--workers", "$SLURM_CPUS_PER_TASK", "--scratch", "$scratch"]
        quoted = " ".join(f'"{part}"' if part.startswith("$") else shlex.quote(part) for part in grade)
        return "\n".join([
            "#!/bin/bash",
            f"# Grades batch $SLURM_ARRAY_TASK_ID of {self.tasks} of {self.assignment}; written by "
            "`rl-course-grade slurm`.",
            *(f"#SBATCH {option}" for option in options),
            "set -euo pipefail",
            f'scratch="{self.scratch}/rl-course-$SLURM_ARRAY_JOB_ID-$SLURM_ARRAY_TASK_ID"',
            'trap \'rm -rf "$scratch"\' EXIT',
            # exit status 1 means "some submissions could not be graded": the task did its work
            f"{quoted} || [ $? -eq 1 ]",
            ""])


def prepare(course, assignment: str, submissions: Path, tasks: int, partition=None, time=None,
            cpus_per_task: int = 2) -> ArrayJob:
    """Check the course can be graded on a cluster and write its job script."""
    if configured_db_url(course.root).startswith("sqlite"):  # what the tasks will use
        raise CourseError(SQLITE_REFUSED)
    if tasks < 1:
        raise CourseError("a job array needs at least one task")
    course.notebook_name(assignment)  # a known assignment with one notebook
    if not Path(submissions).is_dir():
        raise CourseError(f"no submissions folder at {submissions}")
    job = ArrayJob(course.root, assignment, Path(submissions).resolve(), tasks, partition, time,
                   cpus_per_task)
    job.script_path.parent.mkdir(parents=True, exist_ok=True)
    job.script_path.write_text(job.script([sys.executable, "-m", "autograder"]), encoding="utf-8")
    return job


def submit(job: ArrayJob, tasks: str | None = None) -> str:
    """Submit the job script (only the array tasks ``tasks``, e.g. ``3,7``, if given); its id."""
    command = ["sbatch", "--parsable"] + ([f"--array={tasks}"] if tasks else []) + [str(job.script_path)]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    except FileNotFoundError:
        raise CourseError("sbatch is not on PATH: run this on a machine of the Slurm cluster") from None
    if done.returncode != 0:
        raise CourseError(f"sbatch refused the job: {done.stderr.strip()}")
    return done.stdout.strip().split(";")[0]


def instructions(job: ArrayJob, job_id: str | None) -> str:
    """What the instructor does next: submit, follow, re-run failed tasks, write feedback."""
    script = shlex.quote(str(job.script_path))
    first = (f"submitted as job {job_id}" if job_id else f"submit it with: sbatch {script}")
    follow = job_id or "JOBID"
    return "\n".join([
        f"job array of {job.tasks} tasks for {job.assignment} written to {job.script_path}; {first}",
        f"follow it:    squeue -j {follow}    (or: sacct -j {follow} --format=JobID,State,Elapsed)",
        f"class status: rl-course-grade status {shlex.quote(str(job.course))} {job.assignment} "
        f"{shlex.quote(str(job.submissions))}",
        f"re-run only failed or cancelled tasks (they resume): sbatch --array=I,J,... {script}",
        f"when all have ended: rl-course-grade feedback {shlex.quote(str(job.course))} {job.assignment}",
    ])
