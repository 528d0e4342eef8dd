"""The gradebook in PostgreSQL (nbgrader through SQLAlchemy, the psycopg driver).

The server is the one `.ci/run` installs and starts on loopback; its URL (of a database the
role may connect to, the role allowed to create databases) is in RL_COURSE_TEST_POSTGRES. In CI
(CI=true) a missing server fails the test; elsewhere the test is skipped with the reason.
"""
import csv
import os
import uuid

import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

from autograder import cli
from autograder.grading.course import Course
from tests.classroom import ASSIGNMENT, MAX_SCORE, NAME, new_course, release_of, write_flat
from tests.grading import submission

URL = os.environ.get("RL_COURSE_TEST_POSTGRES",
                     "postgresql+psycopg://rlcourse:rlcourse@127.0.0.1:5432/postgres")


@pytest.fixture
def database():
    """A new, empty database on the server; dropped afterwards."""
    admin = create_engine(URL, isolation_level="AUTOCOMMIT")
    try:
        with admin.connect() as connection:
            connection.execute(text("select 1"))
    except Exception as error:  # no server, no role: which one is in the message
        message = f"no PostgreSQL server at {make_url(URL).render_as_string()}: {error}"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    name = f"rl_course_test_{uuid.uuid4().hex[:8]}"
    with admin.connect() as connection:
        connection.execute(text(f'create database "{name}"'))
    yield make_url(URL).set(database=name).render_as_string(hide_password=False)
    with admin.connect() as connection:
        connection.execute(text(f'drop database "{name}" with (force)'))
    admin.dispose()


@pytest.mark.slow
def test_class_graded_into_postgresql(database, tmp_path):
    course_root = new_course(tmp_path, db_url=database)
    assert "postgresql" in Course(course_root).db_url  # the course setting names the database
    release = release_of(course_root)
    folder = write_flat(tmp_path / "export", {
        "reference": submission(ASSIGNMENT, release),
        "blank": submission(ASSIGNMENT, release, blank=True),
        "bad-json": b"{",
    })
    assert cli.main(["grade", str(course_root), NAME, str(folder), "--workers", "2"]) == 1
    assert cli.main(["export", str(course_root), str(tmp_path / "grades.csv")]) == 0
    with open(tmp_path / "grades.csv", newline="") as handle:
        rows = {r["student_id"]: r for r in csv.DictReader(handle) if r["assignment"] == NAME}
    assert (rows["reference"]["status"], float(rows["reference"]["score"])) == ("graded", MAX_SCORE)
    assert (rows["blank"]["status"], float(rows["blank"]["score"])) == ("graded", 0.0)
    assert rows["bad-json"]["status"] == "could not be graded"
    engine = create_engine(database)
    with engine.connect() as connection:  # the grades are in PostgreSQL, not in a sqlite file
        count = connection.execute(text("select count(*) from submitted_assignment")).scalar()
    engine.dispose()
    assert count == 2 and not (course_root / "gradebook.db").exists()
