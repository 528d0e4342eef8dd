"""Hidden tests judged outside the kernel: the split of a hidden test, the reports that carry
values out of the kernel, the verdicts, and the preprocessors that score a cell by them."""
import json

import nbformat
import numpy as np
import pytest
from nbclient import NotebookClient

from autograder.authoring.hidden_checks import split_hidden
from autograder.grading.judging import Verdict, judge
from autograder.grading.preprocessors import JudgeHiddenTests, scored_copy
from rlcourse.reports import MIME_TYPE, ReportError, decode, encode
from tests.classroom import ASSIGNMENT, new_course, release_of
from tests.grading import tampered


def _report_output(key, value):
    return nbformat.v4.new_output("display_data", data={MIME_TYPE: encode(key, value)})


def test_a_hidden_check_becomes_a_report_and_a_verdict():
    source = ("# the fold\nestimate = f(0.0,\n          1)\n"
              "check_close(estimate + 1, [1.5, 2.0], 'folded', atol=1e-3)\nprint('done')")
    kernel, verdicts = split_hidden("cell", source)
    assert kernel.splitlines() == ["from rlcourse.reports import report", "# the fold",
                                   "estimate = f(0.0,", "          1)",
                                   "report('cell:1', estimate + 1)", "print('done')"]
    assert verdicts == [Verdict("cell:1", "check_close(got, [1.5, 2.0], 'folded', atol=0.001)")]


@pytest.mark.parametrize("source,words", [
    ("for x in (1, 2):\n    check_close(f(x), 1.0, 'f')", "not a statement of its own"),
    ("expected = 2.0\ncheck_close(f(1), expected, 'f')", "['expected'] from the kernel"),
    ("check_close(f(1), 2.0, f'f at {x}')", "['x'] from the kernel"),
    ("x = f(1)", "no check"),
])
def test_a_hidden_check_that_cannot_leave_the_kernel_is_refused(source, words):
    with pytest.raises(ValueError, match=words.replace("[", r"\[").replace("]", r"\]")):
        split_hidden("cell", source)


@pytest.mark.parametrize("value", [np.array([[0.1, np.nan], [np.inf, -1e300]]), np.zeros((0, 3)),
                                   np.arange(6).reshape(2, 3), [True, False], 3, 2.5])
def test_a_report_carries_every_digit_dtype_and_shape(value):
    key, back = decode(encode("k", value))
    expected = np.asarray(value)
    assert key == "k" and back.shape == expected.shape and back.dtype.kind == expected.dtype.kind
    assert np.array_equal(back, expected, equal_nan=True)


def test_a_value_that_is_not_numbers_arrives_as_its_description():
    class Odd:
        def __repr__(self):
            return "Odd()"
    assert decode(encode("k", Odd())) == ("k", "Odd()")
    assert decode(encode("k", [[1, 2], [3]]))[1].startswith("[[1, 2], [3]]")


@pytest.mark.parametrize("text", ["not json", json.dumps({"key": "k"}), json.dumps([1]),
                                  json.dumps({"key": "k", "value": {"dtype": "object", "shape": [],
                                                                     "data": []}}),
                                  json.dumps({"key": "k", "value": {"dtype": "float64", "shape": [5],
                                                                     "data": [1.0]}}),
                                  "[" * 100_000, "x" * 2_000_000, 7])
def test_a_malformed_report_is_refused_with_a_reason(text):
    with pytest.raises(ReportError):
        decode(text)


def test_judge_passes_fails_and_misses():
    verdicts = [Verdict("c:1", "check_close(got, [1.0, 2.0], 'the pair')"),
                Verdict("c:2", "check_equal(got, 3, 'the count')")]
    assert judge([_report_output("c:1", [1.0, 2.0]), _report_output("c:2", 3)], verdicts, False) == []
    failures = judge([_report_output("c:1", [1.0, 2.5])], verdicts, False)
    assert failures[0].startswith("the pair: expected [1., 2.], got [1. , 2.5]")
    assert "did not finish" in failures[1]
    # After an error in the cell, a missing report adds nothing: the error already says why.
    assert judge([], verdicts, True) == []


def test_a_report_given_twice_or_unusable_fails():
    verdict = [Verdict("c:1", "check_close(got, 1.0, 'the value')")]
    twice = judge([_report_output("c:1", 1.0), _report_output("c:1", 1.0)], verdict, False)
    assert any("reported twice" in f for f in twice)
    unusable = judge([_report_output("c:1", object())], verdict, False)
    assert unusable and "should return numbers" in unusable[0]


def test_verdicts_are_judged_and_reports_removed_in_the_graded_notebook(tmp_path):
    (tmp_path / "a.json").write_text(json.dumps({"notebook_sha256": "", "cells": {
        "t": [{"key": "t:1", "check": "check_equal(got, 4, 'two and two')"}]}}))
    test = nbformat.v4.new_code_cell("...", metadata={"nbgrader": {
        "grade": True, "solution": False, "grade_id": "t", "points": 1, "locked": True}})
    test.outputs = [_report_output("t:1", 5)]
    other = nbformat.v4.new_code_cell("...")
    other.outputs = [_report_output("t:1", 4)]  # a forged report in another cell counts for nothing
    notebook = nbformat.v4.new_notebook(cells=[other, test])
    judged, _ = JudgeHiddenTests(verdicts_dir=str(tmp_path)).preprocess(
        notebook, {"nbgrader": {"assignment": "a"}})
    assert judged.cells[0].outputs == []
    assert [(o.output_type, o.evalue) for o in judged.cells[1].outputs] == [
        ("error", "two and two: expected 4, got 5")]


def test_a_displayed_number_is_no_partial_credit():
    test = nbformat.v4.new_code_cell("...", metadata={"nbgrader": {
        "grade": True, "solution": False, "grade_id": "t", "points": 2, "locked": True}})
    test.outputs = [nbformat.v4.new_output("execute_result", data={"text/plain": "2"}, execution_count=1),
                    nbformat.v4.new_output("error", ename="CheckFailed", evalue="wrong", traceback=[])]
    assert [o.output_type for o in scored_copy(test).outputs] == ["error"]


def test_tampering_makes_every_check_inside_the_kernel_pass(tmp_path):
    """Why verdicts must be judged outside: tampered with, the blank release (whose every
    exercise raises NotImplementedError) shows no failing visible test at all."""
    course = new_course(tmp_path)
    blank = tampered(release_of(course))
    NotebookClient(blank, timeout=60, kernel_name="python3", allow_errors=True,
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    tests = [c for c in blank.cells if c.metadata.get("nbgrader", {}).get("grade")]
    assert len(tests) == len(ASSIGNMENT.tests)
    assert [c.metadata.nbgrader.grade_id for c in tests if any(
        o.output_type == "error" for o in c.outputs)] == []
