"""Grading a whole class: parallel equals serial, re-runs are idempotent, a kill -9 resumes.

Real nbgrader throughout, on ch01_intro (the cheapest assignment).
"""
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import nbformat
import pytest

from autograder import cli
from autograder.grading.class_grading import _job_prefix, grade_class
from autograder.grading.course import Course, verdicts_dir
from autograder.grading.sandbox.processes import marked
from autograder.grading.submissions import collect
from tests.classroom import NAME, honest_class, new_course, processes_with, release_of, write_flat


def _scores(course: Course, students) -> dict:
    return {s: course.cell_scores(NAME, s) for s in students}


@pytest.fixture(scope="module")
def honest(tmp_path_factory):
    """The honest class (reference, blank, planted bugs, alternatives) as a flat export."""
    root = tmp_path_factory.mktemp("honest")
    course = new_course(root)
    students = honest_class(release_of(course))
    folder = write_flat(root / "export", {s: nb for s, (nb, _) in students.items()})
    return {"root": root, "course": course, "students": students, "folder": folder}


@pytest.mark.slow
def test_parallel_grades_equal_plain_serial_nbgrader(honest, tmp_path):
    assert cli.main(["grade", str(honest["course"]), NAME, str(honest["folder"]), "--workers", "2"]) == 0
    parallel = _scores(Course(honest["course"]), honest["students"])
    serial_root = new_course(tmp_path)
    collect(honest["folder"], serial_root, NAME, f"{NAME}.ipynb")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    plain = subprocess.run([sys.executable, "-m", "nbgrader", "autograde", NAME, "--create"],
                           cwd=serial_root, env=env, capture_output=True, text=True)
    assert plain.returncode == 0, plain.stderr[-2000:]
    assert parallel == _scores(Course(serial_root), honest["students"])
    for student, (_, expected) in honest["students"].items():
        assert sum(parallel[student].values()) == expected, student


@pytest.mark.slow
def test_rerun_grades_only_what_changed(honest):
    course = Course(honest["course"])
    first = grade_class(course, NAME, honest["folder"], workers=2)  # after the test above, or not
    again = grade_class(course, NAME, honest["folder"], workers=2)
    assert (again.graded, again.failed, again.skipped) == (0, 0, len(honest["students"]))
    changed = nbformat.read(honest["folder"] / "blank.ipynb", as_version=4)
    changed.cells.append(nbformat.v4.new_markdown_cell("I tried."))
    nbformat.write(changed, honest["folder"] / "blank.ipynb")
    third = grade_class(course, NAME, honest["folder"], workers=2)
    assert (third.graded, third.skipped) == (1, len(honest["students"]) - 1)
    assert first.graded + first.skipped == len(honest["students"])
    verdicts = verdicts_dir(course.root) / f"{NAME}.json"
    verdicts.write_text(verdicts.read_text() + "\n")  # new verdicts, same notebook: regrade all
    fourth = grade_class(course, NAME, honest["folder"], workers=2)
    assert (fourth.graded, fourth.skipped) == (len(honest["students"]), 0)


def _finished(db: Path) -> int:
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1) as connection:
            return connection.execute("select count(*) from rl_grading_status").fetchone()[0]
    except sqlite3.Error:
        return 0


@pytest.mark.slow
def test_kill_9_in_the_middle_then_resume(honest, tmp_path):
    course_root = new_course(tmp_path)
    students = honest["students"]
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    run = subprocess.Popen([sys.executable, "-m", "autograder", "grade", str(course_root), NAME,
                            str(honest["folder"]), "--workers", "2"], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    while _finished(course_root / "gradebook.db") < 3 and time.monotonic() < deadline:
        assert run.poll() is None, "the run ended before it could be killed"
        time.sleep(0.2)
    run.send_signal(signal.SIGKILL)
    run.wait()
    course = Course(course_root)
    prefix = _job_prefix(course, NAME)
    for _ in range(100):  # workers die with the coordinator; kernels with their worker
        if not processes_with(f"autograder.grading.worker {course_root}") and not marked(prefix):
            break
        time.sleep(0.2)
    assert processes_with(f"autograder.grading.worker {course_root}") == []
    assert marked(prefix) == []
    with course.gradebook() as gradebook:  # every grade there is whole and has its status
        from autograder.grading import status
        done = status.read(gradebook.db, NAME)
        for submission in gradebook.find_assignment(NAME).submissions:
            assert done[(NAME, submission.student.id)].status == "graded"
            assert all(g.auto_score is not None for nb in submission.notebooks for g in nb.grades)
    assert 3 <= len(done) < len(students)
    resumed = grade_class(course, NAME, honest["folder"], workers=2)
    assert resumed.skipped == len(done) and resumed.graded == len(students) - len(done)
    for student, (_, expected) in students.items():
        assert sum(course.cell_scores(NAME, student).values()) == expected, student


@pytest.mark.parametrize("argv,words", [
    (["grade", "{course}", "ch99", "{folder}"], "unknown assignment 'ch99'"),
    (["grade", "{course}", NAME, "{missing}"], "no submissions folder"),
    (["grade", "{missing}", NAME, "{folder}"], "is not a course directory"),
    (["export", "{course}", "{missing}/grades.csv"], "no folder"),
    (["grade", "{course}", NAME, "{folder}", "--db", "sqlite:////nonexistent/dir/x.db"],
     "cannot open the gradebook"),
])
def test_bad_input_gives_a_clear_error(honest, tmp_path, capsys, argv, words):
    values = {"course": honest["course"], "folder": honest["folder"], "missing": tmp_path / "nope"}
    assert cli.main([a.format(**values) for a in argv]) == 2
    error = capsys.readouterr().err
    assert words in error and "Traceback" not in error, error


def test_workers_must_be_positive(honest, capsys):
    with pytest.raises(SystemExit):
        cli.main(["grade", str(honest["course"]), NAME, str(honest["folder"]), "--workers", "0"])
    assert "must be at least 1" in capsys.readouterr().err
