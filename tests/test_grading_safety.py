"""The pieces that keep what leaves the sandbox from being trusted, one by one: reading files
without following links, bounded unzipping, hidden parts run as cells of their own and judged
on their own outputs, feedback that says which hidden check failed and never why, reasons for
changed metadata, the limits in one place, and a grade fingerprint that sees every input."""
import io
import os
import socket
import zipfile
from pathlib import Path

import nbformat
import pytest

from autograder.grading import class_grading
from autograder.grading.class_grading import grade_fingerprint, worker_environment
from autograder.grading.inspection import inspect_submission
from autograder.grading.judging import HIDDEN_FAILURE
from autograder.grading.limits import Limits
from autograder.grading.outcome import reason_of_failure
from autograder.grading.preprocessors import (HIDDEN_BEGIN, HIDDEN_END, JudgeHiddenTests,
                                      SplitHiddenTests, public_outputs)
from autograder.grading.safe_files import UnsafeFile, read_member, read_regular, replace_folder_with_file
from rlcourse.reports import MIME_TYPE, encode


def test_a_regular_file_is_read_and_anything_else_refused_in_words(tmp_path):
    (tmp_path / "ok").write_bytes(b"12345")
    assert read_regular(tmp_path / "ok", 5) == b"12345"
    with pytest.raises(UnsafeFile, match="larger than 4 bytes"):
        read_regular(tmp_path / "ok", 4)
    (tmp_path / "link").symlink_to(tmp_path / "ok")
    with pytest.raises(UnsafeFile, match="symbolic link"):
        read_regular(tmp_path / "link", 100, "the notebook")
    os.mkfifo(tmp_path / "pipe")  # opened without blocking, then refused
    with pytest.raises(UnsafeFile, match="not a regular file"):
        read_regular(tmp_path / "pipe", 100)
    server = socket.socket(socket.AF_UNIX)
    server.bind(str(tmp_path / "socket"))
    with pytest.raises(UnsafeFile):
        read_regular(tmp_path / "socket", 100)
    with pytest.raises(UnsafeFile, match="not a regular file"):
        read_regular(tmp_path, 100)


def test_a_zip_member_is_unpacked_only_up_to_the_limit(tmp_path):
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("big.ipynb", b" " * 5_000_000)
        archive.writestr("small.ipynb", b"{}")
    with zipfile.ZipFile(buffer) as archive:
        assert read_member(archive, "small.ipynb", 10, "small") == b"{}"
        with pytest.raises(UnsafeFile, match="larger than 1 MB"):
            read_member(archive, "big.ipynb", 1_000_000, "the notebook")


def test_a_folder_is_replaced_by_one_new_file_without_following_its_links(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    folder = tmp_path / "graded"
    folder.mkdir()
    (folder / "notebook.ipynb").symlink_to(victim)
    os.mkfifo(folder / "pipe")
    path = replace_folder_with_file(folder, "notebook.ipynb", b"new")
    assert path.read_bytes() == b"new" and not path.is_symlink()
    assert sorted(p.name for p in folder.iterdir()) == ["notebook.ipynb"]
    assert victim.read_text() == "keep me"


def _test_cell(source: str, grade_id: str = "t"):
    return nbformat.v4.new_code_cell(source, metadata={"nbgrader": {
        "grade": True, "solution": False, "grade_id": grade_id, "points": 1, "locked": True}})


def _report(key, value):
    return nbformat.v4.new_output("display_data", data={MIME_TYPE: encode(key, value)})


def _stream(text):
    return nbformat.v4.new_output("stream", name="stdout", text=text)


def _split_and_judge(tmp_path, visible_outputs, hidden_outputs):
    (tmp_path / "a.json").write_text('{"notebook_sha256": "", "cells": {"t": ['
                                     '{"key": "t:1", "check": "check_equal(got, 4, \'sum\')"}]}}')
    source = f"x = 2\n{HIDDEN_BEGIN}\nreport('t:1', x + x)\n{HIDDEN_END}"
    notebook = nbformat.v4.new_notebook(cells=[_test_cell(source)])
    resources = {"nbgrader": {"assignment": "a"}}
    notebook, resources = SplitHiddenTests().preprocess(notebook, resources)
    assert [c.source for c in notebook.cells] == ["x = 2", "report('t:1', x + x)"]
    notebook.cells[0].outputs, notebook.cells[1].outputs = visible_outputs, hidden_outputs
    judged, _ = JudgeHiddenTests(verdicts_dir=str(tmp_path)).preprocess(notebook, resources)
    assert len(judged.cells) == 1 and judged.cells[0].source == source
    return judged.cells[0]


def test_a_hidden_part_runs_as_its_own_cell_and_is_judged_on_its_own_outputs(tmp_path):
    forged = _report("t:1", 4)  # a report in the visible part counts for nothing
    cell = _split_and_judge(tmp_path, [forged, _stream("seen\n")], [_report("t:1", 5)])
    kinds = [o.output_type for o in cell.outputs]
    assert kinds == ["stream", "display_data", "error"]
    assert cell.outputs[2].ename == HIDDEN_FAILURE and cell.outputs[2].evalue == "sum: expected 4, got 5"
    passed = _split_and_judge(tmp_path, [], [_report("t:1", 4)])
    assert [o.output_type for o in passed.outputs] == ["display_data"]  # the marker alone


def test_after_a_failed_visible_part_the_hidden_part_changes_nothing(tmp_path):
    error = nbformat.v4.new_output("error", ename="CheckFailed", evalue="visible", traceback=[])
    cell = _split_and_judge(tmp_path, [error], [_stream("printed by the hidden part\n")])
    assert [(o.output_type, o.get("evalue")) for o in cell.outputs] == [("error", "visible")]


def test_feedback_says_which_hidden_check_failed_and_drops_what_the_hidden_part_printed(tmp_path):
    cell = _split_and_judge(tmp_path, [_stream("visible output\n")],
                            [_stream("the hidden input is 7\n"), _report("t:1", 5)])
    shown = public_outputs(cell.outputs, hidden_lines=set())
    assert [o.output_type for o in shown] == ["stream", "error"]
    assert shown[0].text == "visible output\n"
    assert shown[1].evalue == "hidden check 1 of this cell failed"
    crashed = _split_and_judge(tmp_path, [], [nbformat.v4.new_output(
        "error", ename="IndexError", evalue="index 7 of the hidden input", traceback=[])])
    assert [o.evalue for o in public_outputs(crashed.outputs, set())] == [
        "the hidden tests of this cell stopped with IndexError raised in your code"]


def test_feedback_removes_an_output_that_quotes_a_hidden_line():
    outputs = [_stream("In: ['report(\\'t:1\\', secret_case(17))']\n"), _stream("fine\n")]
    shown = public_outputs(outputs, hidden_lines={"report('t:1', secret_case(17))".replace("'", "\\'")})
    assert [o.get("text", o.get("evalue")) for o in shown] == [
        "an output was removed: it quoted a hidden test", "fine\n"]


def test_changed_grading_metadata_is_refused_with_the_cell_and_the_field():
    release = nbformat.v4.new_notebook(cells=[_test_cell("check()", "t1")])
    submitted = nbformat.from_dict(release)
    submitted.cells[0].metadata["nbgrader"]["points"] = 100
    problem = inspect_submission(nbformat.writes(submitted).encode(), release, "a").problem
    assert "t1 (points 1 -> 100)" in problem


def test_a_failure_reason_names_the_exception_not_the_traceback_hint():
    log = ("[AutogradeApp | ERROR] ValueError: Checksum for grade cell t1 has changed!\n"
           "[AutogradeApp | ERROR] There was an error processing assignment. Please see the "
           "above traceback for details.")
    assert reason_of_failure("", log) == ("nbgrader failed: ValueError: Checksum for grade cell "
                                          "t1 has changed!")


def test_limits_are_checked_and_travel_whole():
    limits = Limits(cell_seconds=5, memory_bytes=10 ** 9)
    assert Limits.from_json(limits.to_json()) == limits
    assert Limits.from_config(limits.config()) == limits
    assert limits.but(cell_seconds=None, tasks=7) == Limits(cell_seconds=5, memory_bytes=10 ** 9, tasks=7)
    assert (limits.cell_wall_seconds, limits.submission_wall_seconds) == (50, 9000)
    with pytest.raises(ValueError, match="cell_seconds"):
        Limits(cell_seconds=0)


def test_the_grade_fingerprint_sees_the_submission_source_limits_and_judging_code(monkeypatch, tmp_path):
    base = grade_fingerprint(b"notebook", b"source", Limits())
    assert grade_fingerprint(b"notebook!", b"source", Limits()) != base
    assert grade_fingerprint(b"notebook", b"source!", Limits()) != base
    for change in ({"memory_bytes": 10 ** 9}, {"cell_seconds": 61}, {"submission_seconds": 901},
                   {"tasks": 99}, {"output_chars": 10}, {"notebook_bytes": 10 ** 6}):
        assert grade_fingerprint(b"notebook", b"source", Limits(**change)) != base, change
    fake = tmp_path / "checks.py"
    fake.write_text("# another version of the checks\n")
    monkeypatch.setattr(class_grading, "JUDGING_CODE", (type("M", (), {"__file__": str(fake)}),))
    assert grade_fingerprint(b"notebook", b"source", Limits()) != base


def test_workers_get_no_secret_of_the_grader(monkeypatch):
    monkeypatch.setenv("PGPASSWORD", "secret")
    monkeypatch.setenv("RL_COURSE_DB_URL", "postgresql://u:secret@h/db")
    monkeypatch.setenv("LC_ALL", "C.UTF-8")
    environment = worker_environment()
    assert "secret" not in "".join(environment.values())
    assert environment["LC_ALL"] == "C.UTF-8" and Path(environment["PATH"].split(os.pathsep)[0]).is_dir()
