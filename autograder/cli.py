"""rl-course-grade: set up a course, release assignments, grade a class, export, feedback.

    rl-course-grade setup COURSE_DIR
    rl-course-grade release COURSE_DIR ASSIGNMENT
    rl-course-grade grade COURSE_DIR ASSIGNMENT SUBMISSIONS_DIR
    rl-course-grade export COURSE_DIR grades.csv
    rl-course-grade feedback COURSE_DIR ASSIGNMENT
"""
import argparse
import sys
from pathlib import Path

from autograder.course import Course, CourseError
from autograder.submissions import collect


def _setup(args) -> int:
    course = Course.create(args.course)
    print(f"course directory {course.root} with assignments: {', '.join(course.assignments)}")
    return 0


def _release(args) -> int:
    path = Course(args.course).release(args.assignment)
    print(f"student version of {args.assignment} in {path}")
    return 0


def _grade(args) -> int:
    course = Course(args.course)
    if args.assignment not in course.assignments:
        raise CourseError(f"unknown assignment {args.assignment!r}; this course has {course.assignments}")
    notebook = sorted((course.root / "source" / args.assignment).glob("*.ipynb"))[0].name
    collected = collect(args.submissions, course.root, args.assignment, notebook)
    failed = dict(collected.problems)
    for i, student in enumerate(collected.students, start=1):
        result = course.autograde(args.assignment, student)
        status = "graded" if result.success else "could not be graded"
        if not result.success:
            failed[student] = result.error.strip().splitlines()[-1] if result.error.strip() else "unknown error"
        print(f"[{i}/{len(collected.students)}] {student}: {status}", flush=True)
    for student, why in sorted(failed.items()):
        print(f"not graded: {student}: {why}")
    print(f"{len(collected.students) - len(set(failed) & set(collected.students))} graded, "
          f"{len(failed)} not graded")
    return 1 if failed else 0


def _export(args) -> int:
    path = Course(args.course).export_csv(args.csv)
    print(f"grades written to {path}")
    return 0


def _feedback(args) -> int:
    result = Course(args.course).generate_feedback(args.assignment)
    if not result.success:
        raise CourseError(f"feedback failed:\n{result.error}")
    print(f"feedback in {Path(args.course).resolve() / 'feedback'}")
    return 0


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="rl-course-grade", description=__doc__.splitlines()[0])
    sub = top.add_subparsers(dest="command", required=True)
    for name, handler, extra in (("setup", _setup, []),
                                 ("release", _release, ["assignment"]),
                                 ("grade", _grade, ["assignment", "submissions"]),
                                 ("export", _export, ["csv"]),
                                 ("feedback", _feedback, ["assignment"])):
        command = sub.add_parser(name, help=handler.__doc__)
        command.add_argument("course", type=Path, help="the course directory")
        for argument in extra:
            command.add_argument(argument, type=Path if argument in ("submissions", "csv") else str)
        command.set_defaults(handler=handler)
    return top


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.handler(args)
    except (CourseError, FileNotFoundError) as error:
        print(f"rl-course-grade: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
