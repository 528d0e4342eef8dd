"""Grades never depend on the machine's load: the same ch02_bandits class graded on an idle
machine and again beside four CPU-bound processes (load about 3 per core on 2 cores) gets the
same status and the same score in every cell.

The class: the reference, the slow loop-based alternative (whose testbed cell lost its points
under load when limits counted wall-clock time) and a submission that prints 100 MB (whose
outputs took longer than nbclient's few seconds to arrive). Time limits count CPU time; only
a kernel that waits is stopped by the clock. (A cell stopped at its CPU-time limit is tested in
tests/test_broken_submissions.py.)
"""
import csv
import subprocess
import sys

import pytest

from autograder import cli
from autograder.grading.course import Course
from autograder.authoring.notebooks import all_assignments
from tests.classroom import cell, release_of, write_flat
from tests.grading import planted, submission

NAME = "ch02_bandits"
ASSIGNMENT = {a.name: a for a in all_assignments()}[NAME]
SPINNERS = 4


def _class(release) -> dict:
    _, alternatives = planted(ASSIGNMENT)
    students = {"reference": submission(ASSIGNMENT, release)}
    students.update({f"alt-{name}": submission(ASSIGNMENT, release, sources)
                     for name, sources in alternatives.items()})
    prints = submission(ASSIGNMENT, release)
    cell(prints, "softmax").source += "\nprint('x' * 100_000_000)"
    students["prints-100mb"] = prints
    return students


def _grade(root, students, busy: bool) -> dict:
    """student -> (status, {cell: score}) of a class graded in a new course."""
    course = root / "course"
    assert cli.main(["setup", str(course)]) == 0
    assert cli.main(["release", str(course), NAME]) == 0
    folder = write_flat(root / "export", students(release_of(course, NAME)))
    spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
                for _ in range(SPINNERS if busy else 0)]
    try:
        cli.main(["grade", str(course), NAME, str(folder), "--workers", "2"])
    finally:
        for spinner in spinners:
            spinner.kill()
            spinner.wait()
    assert cli.main(["export", str(course), str(root / "grades.csv")]) == 0
    with open(root / "grades.csv", newline="") as handle:
        rows = {r["student_id"]: r for r in csv.DictReader(handle) if r["assignment"] == NAME}
    graded = Course(course)
    return {student: (rows[student]["status"], graded.cell_scores(NAME, student)) for student in rows}


@pytest.mark.slow
def test_a_busy_machine_gives_the_same_grades_as_an_idle_one(tmp_path):
    idle = _grade(tmp_path / "idle", _class, busy=False)
    busy = _grade(tmp_path / "busy", _class, busy=True)
    assert set(idle) >= {"reference", "prints-100mb"} and len(idle) >= 3
    assert all(status == "graded" for status, _ in idle.values()), idle
    assert all(sum(scores.values()) == ASSIGNMENT.max_score for _, scores in idle.values()), idle
    assert busy == idle
