"""What a grading process pays to start, for each course set up and each worker of a class.

A new gradebook is stamped with nbgrader's newest schema revision, read in-process
(``autograder.grading.course.alembic_head``) instead of from an ``alembic heads`` process; and
no grading process builds rfc3987_syntax's grammar (``autograder/grading/__init__.py``).
"""
import sqlite3
import subprocess
import sys

import nbgrader.api
from nbgrader.dbutil import _temp_alembic_ini

from autograder.grading.course import Course, alembic_head, venv_path


def test_the_head_is_the_one_alembic_reports():
    with _temp_alembic_ini("sqlite:////tmp/unused.db") as ini:
        output = subprocess.run(["alembic", "-c", ini, "heads"], capture_output=True, text=True,
                                check=True, env={"PATH": venv_path()}).stdout
    assert output.split()[0] == alembic_head()


def test_a_new_course_gradebook_carries_that_revision(tmp_path):
    assert nbgrader.api.get_alembic_version is alembic_head
    course = Course.create(tmp_path / "course")
    with sqlite3.connect(course.root / "gradebook.db") as db:
        assert db.execute("SELECT version_num FROM alembic_version").fetchall() == [(alembic_head(),)]


def test_a_worker_starts_without_the_iri_grammar_and_still_validates_notebooks():
    code = ("import sys, autograder.grading.worker, nbformat\n"
            "nbformat.validate(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell('1')]))\n"
            "try:\n"
            "    nbformat.validate({'nbformat': 4})\n"
            "except nbformat.ValidationError:\n"
            "    print('invalid caught')\n"
            "print(sys.modules['rfc3987_syntax'])")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.split("\n")[:2] == ["invalid caught", "None"], run.stdout + run.stderr
