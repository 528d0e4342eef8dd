"""rl-course-grade: set up a course, release assignments, grade a class, export, feedback.

    rl-course-grade setup    COURSE_DIR [--db URL] [--memory-limit 2G] [--cell-timeout S]
                             [--submission-timeout S] [--max-notebook-size 20M] [--tasks N]
    rl-course-grade release  COURSE_DIR ASSIGNMENT
    rl-course-grade grade    COURSE_DIR ASSIGNMENT SUBMISSIONS_DIR [--workers N] [--force]
                             [--cell-timeout S] [--submission-timeout S]
    rl-course-grade slurm    COURSE_DIR ASSIGNMENT SUBMISSIONS_DIR --tasks N [--partition P]
                             [--time T] [--cpus-per-task C] [--submit]
    rl-course-grade status   COURSE_DIR ASSIGNMENT [SUBMISSIONS_DIR]
    rl-course-grade export   COURSE_DIR grades.csv
    rl-course-grade feedback COURSE_DIR ASSIGNMENT

Every command takes ``--db URL`` to use another gradebook than the one the course names. The
grading limits (``autograder.grading.limits``) are set once by ``setup`` and kept in the course's
``nbgrader_config.py``; ``grade`` may change the two time limits for one run.
"""
import argparse
import os
import sys
from pathlib import Path

from autograder.grading import slurm
from autograder.grading.class_grading import Batch, class_status, grade_class
from autograder.grading.course import Course, CourseError, configured_limits
from autograder.grading.exporting import export_with_status
from autograder.grading.limits import Limits
from autograder.grading.status import GRADED

DEFAULTS = Limits()


def _course(args) -> Course:
    limits = configured_limits(args.course) if (args.course / "nbgrader_config.py").is_file() else None
    if limits is not None:
        limits = limits.but(cell_seconds=getattr(args, "cell_timeout", None),
                            submission_seconds=getattr(args, "submission_timeout", None))
    return Course(args.course, db_url=args.db, limits=limits)


def _setup(args) -> int:
    """Create (or refresh) a course directory with every assignment and an empty gradebook."""
    limits = DEFAULTS.but(memory_bytes=args.memory_limit, cell_seconds=args.cell_timeout,
                          submission_seconds=args.submission_timeout, tasks=args.tasks,
                          notebook_bytes=args.max_notebook_size)
    course = Course.create(args.course, db_url=args.db, limits=limits)
    print(f"course directory {course.root} with assignments: {', '.join(course.assignments)}")
    return 0


def _release(args) -> int:
    """Generate the student version of an assignment."""
    course = _course(args)
    path = course.release(args.assignment)
    print(f"student version of {args.assignment} in {path}")
    for other, functions in course.answers_of_other_assignments(args.assignment).items():
        print(f"note: it gives the graded answers of {other} ({', '.join(functions)}) as code: "
              f"release it after {other} is due")
    return 0


def _grade(args) -> int:
    """Collect a folder of submissions and autograde the whole class in parallel."""
    course = _course(args)
    report = grade_class(course, args.assignment, args.submissions, workers=args.workers,
                         force=args.force, batch=Batch.parse(args.batch), scratch=args.scratch)
    print(report.table())
    return 1 if report.failed or any(row.status != GRADED for row in report.rows) else 0


def _slurm(args) -> int:
    """Write (and with --submit, submit) a Slurm job array that grades the class in batches."""
    job = slurm.prepare(_course(args), args.assignment, args.submissions, args.tasks,
                        args.partition, args.time, args.cpus_per_task)
    print(slurm.instructions(job, slurm.submit(job) if args.submit else None))
    return 0


def _status(args) -> int:
    """How many submissions of an assignment are graded, could not be graded, or wait."""
    counts = class_status(_course(args), args.assignment, args.submissions)
    print(", ".join(f"{n} {status}" for status, n in counts.items()))
    return 0


def _export(args) -> int:
    """Write every grade to CSV, with a status column (graded / not submitted / could not be graded)."""
    path = export_with_status(_course(args), args.csv)
    print(f"grades written to {path}")
    return 0


def _feedback(args) -> int:
    """Write feedback HTML for every graded student, or one (visible tests only)."""
    course = _course(args)
    result = course.generate_feedback(args.assignment, args.student)
    if not result.success:
        raise CourseError(f"feedback failed:\n{result.error}")
    print(f"feedback in {course.root / 'feedback'}")
    return 0


def _bytes(text: str, units: dict) -> int:
    """Bytes from ``2G``, ``512M`` or a plain number of bytes, in ``units``."""
    text = text.strip().upper().removesuffix("B")
    try:
        return int(float(text[:-1]) * units[text[-1]]) if text[-1:] in units else int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a size: {text!r} (e.g. 2G, 512M)") from None


def _size(text: str) -> int:
    """A memory limit: ``2G`` is 2 GiB; at least 64 MiB."""
    value = _bytes(text, {"K": 1024, "M": 1024 ** 2, "G": 1024 ** 3})
    if value < 64 * 1024 ** 2:
        raise argparse.ArgumentTypeError("must be at least 64M (a kernel needs that to start)")
    return value


def _file_size(text: str) -> int:
    """A file size: ``20M`` is 20 MB (decimal, as file managers show it); at least 1 kB."""
    value = _bytes(text, {"K": 1000, "M": 1000 ** 2, "G": 1000 ** 3})
    if value < 1000:
        raise argparse.ArgumentTypeError("must be at least 1K")
    return value


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError("must be at least 1")
    return value


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="rl-course-grade", description=__doc__.splitlines()[0])
    sub = top.add_subparsers(dest="command", required=True)
    for name, handler, extra in (("setup", _setup, []),
                                 ("release", _release, ["assignment"]),
                                 ("grade", _grade, ["assignment", "submissions"]),
                                 ("slurm", _slurm, ["assignment", "submissions"]),
                                 ("status", _status, ["assignment"]),
                                 ("export", _export, ["csv"]),
                                 ("feedback", _feedback, ["assignment"])):
        command = sub.add_parser(name, help=handler.__doc__)
        command.add_argument("course", type=Path, help="the course directory")
        for argument in extra:
            command.add_argument(argument, type=Path if argument in ("submissions", "csv") else str)
        command.add_argument("--db", metavar="URL", help="gradebook database (SQLAlchemy URL), "
                             "e.g. postgresql+psycopg://grader@localhost/rl_course")
        command.set_defaults(handler=handler)
        if name in ("setup", "grade"):
            command.add_argument("--cell-timeout", type=_positive, default=None,
                                 help="CPU seconds one cell may use, and seconds it may wait "
                                      f"without computing (default {DEFAULTS.cell_seconds})")
            command.add_argument("--submission-timeout", type=_positive, default=None,
                                 help="CPU seconds one submission may use in all "
                                      f"(default {DEFAULTS.submission_seconds})")
        if name == "setup":
            command.add_argument("--memory-limit", type=_size, default=None,
                                 help="memory a grading kernel and all it starts may use together, "
                                      f"e.g. 2G (default {DEFAULTS.memory_bytes // 1024 ** 3}G)")
            command.add_argument("--tasks", type=_positive, default=None,
                                 help="processes and threads a grading kernel and all it starts may "
                                      f"have (default {DEFAULTS.tasks})")
            command.add_argument("--max-notebook-size", type=_file_size, default=None,
                                 help="largest submitted notebook (unpacked, for a zip), e.g. 20M "
                                      f"(default {DEFAULTS.notebook_bytes // 1000 ** 2}M)")
        if name == "feedback":
            command.add_argument("--student", default=None, metavar="ID",
                                 help="only this student's feedback (default: every graded student)")
        if name == "grade":
            command.add_argument("--workers", type=_positive, default=os.cpu_count() or 1,
                                 help="worker processes (default: the number of cores)")
            command.add_argument("--force", action="store_true",
                                 help="grade every submission again, even unchanged ones")
            command.add_argument("--batch", default="0/1", metavar="I/N",
                                 help="grade only batch I of N of the class (a task of a job array)")
            command.add_argument("--scratch", type=Path, default=None, metavar="DIR",
                                 help="where the workers' scratch courses go (e.g. a node's local disk)")
        if name == "slurm":
            command.add_argument("--tasks", type=_positive, required=True,
                                 help="tasks of the job array (batches of the class)")
            command.add_argument("--partition", help="Slurm partition")
            command.add_argument("--time", help="time limit of each task, e.g. 2:00:00")
            command.add_argument("--cpus-per-task", type=_positive, default=2,
                                 help="cores of each task, one grading worker each (default 2)")
            command.add_argument("--submit", action="store_true", help="submit it with sbatch")
        if name == "status":
            command.add_argument("submissions", type=Path, nargs="?", default=None,
                                 help="the submissions folder, to count those not graded yet")
    from autograder import student_kit  # student-kit DIR: writes a folder, needs no course
    student_kit.add_command(sub)
    return top


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.handler(args)
    except (CourseError, FileNotFoundError, NotADirectoryError) as error:
        print(f"rl-course-grade: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
