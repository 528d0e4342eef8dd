"""A new gradebook is stamped with nbgrader's newest schema revision, read in-process
(``autograder.grading.course.alembic_head``) instead of from an ``alembic heads`` process."""
import sqlite3
import subprocess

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
