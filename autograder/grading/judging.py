"""Hidden tests judged by the grader, outside the kernel that runs the student's code.

When the notebook generator writes a hidden test (``autograder.authoring.hidden_checks``), each top-level ``check_*(got, expected...)``
call in it becomes, in the notebook, ``report(key, got)`` (see ``rlcourse.reports``), and the
check itself, with ``got`` in place of the value, becomes a :class:`Verdict` in
``autograder/verdicts/<assignment>.json``. The expected values are in that file alone, which the
sandboxed kernel cannot read. When a submission has run, :func:`judge` decodes the reports of
each test cell and runs its verdicts in the grader's own process, with its own numpy and checks,
so no change the student's code made to its kernel can make a hidden test pass.
"""
import hashlib
import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import nbformat

from rlcourse import checks, reports

from autograder.paths import VERDICTS  # noqa: F401  (where course setup finds them)


class JudgingError(RuntimeError):
    """The verdicts cannot be used (missing, or written for another notebook)."""


@dataclass(frozen=True)
class Verdict:
    """One hidden check: ``check`` is a call of a check helper on the reported value ``got``."""

    key: str
    check: str

    def run(self, got) -> None:
        """Raise ``checks.CheckFailed`` (or another error) unless ``got`` passes."""
        namespace = {"np": np, "got": got, **{name: getattr(checks, name)
                                             for name in dir(checks) if name.startswith("check_")}}
        eval(compile(self.check, f"<verdict {self.key}>", "eval"), namespace)  # our own code


def fingerprint(notebook_text: str) -> str:
    """What ties a verdicts file to the source notebook it was written for."""
    return hashlib.sha256(notebook_text.encode("utf-8")).hexdigest()


def load(path: Path, notebook_text: str | None = None) -> dict[str, list[Verdict]]:
    """The verdicts in ``path``; with ``notebook_text``, fail unless they were written for it."""
    try:
        document = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise JudgingError(f"cannot read the hidden tests' verdicts {path}: {error}") from None
    if notebook_text is not None and document.get("notebook_sha256") != fingerprint(notebook_text):
        raise JudgingError(f"{path} was written for another version of the source notebook: "
                           "run `make notebooks` (python -m autograder.authoring.notebooks)")
    return {grade_id: [Verdict(v["key"], v["check"]) for v in cell]
            for grade_id, cell in document["cells"].items()}


def is_report(output) -> bool:
    return output.get("output_type") in ("display_data", "execute_result") and \
        reports.MIME_TYPE in output.get("data", {})


def _reports(outputs) -> tuple[dict, list[str]]:
    """{key: value} of the reports among ``outputs``, and what was wrong with the others."""
    found, problems = {}, []
    for output in outputs:
        if not is_report(output):
            continue
        try:
            key, value = reports.decode(output["data"][reports.MIME_TYPE])
        except reports.ReportError as error:
            problems.append(f"the grader could not read a result of a hidden test: {error}")
            continue
        if key in found:
            problems.append(f"a hidden test's result {key} was reported twice")
        found[key] = value
    return found, problems


def judge_verdicts(outputs, verdicts: list[Verdict], failed_already: bool) -> list[tuple]:
    """(verdict key or None, message) of each failure on the reports among ``outputs``.

    A missing report counts as a failure unless the cell has already failed (its error then
    says why the hidden test did not get that far). The key is None for a problem that
    belongs to no one verdict (a malformed or repeated report).
    """
    found, problems = _reports(outputs)
    failures = [(None, problem) for problem in problems]
    for verdict in verdicts:
        if verdict.key not in found:
            if not failed_already:
                failures.append((verdict.key, "a hidden test did not finish: its result never "
                                              "reached the grader"))
            continue
        try:
            verdict.run(found[verdict.key])
        except checks.CheckFailed as failure:
            failures.append((verdict.key, str(failure)))
        except Exception as error:  # the verdict's own code, on whatever came back
            failures.append((verdict.key, f"a hidden test could not use what your code returned "
                                          f"({type(error).__name__}: {error})"))
    return failures


def judge(outputs, verdicts: list[Verdict], failed_already: bool) -> list[str]:
    """Messages of the verdicts that fail on the reports among ``outputs`` (empty: all pass)."""
    return [message for _, message in judge_verdicts(outputs, verdicts, failed_already)]


HIDDEN_FAILURE = "HiddenCheckFailed"  # the ename of a failed verdict in the graded notebook


def failure_output(message: str, key: str | None = None):
    """The error output that makes nbgrader score a test cell 0, with the verdict's message.

    The instructor's copy (the course's graded notebook) keeps the message; feedback shows
    only which check failed (:func:`public_failure`), since the message may hold the hidden
    test's expected value.
    """
    label = f"{HIDDEN_FAILURE} ({key})" if key else HIDDEN_FAILURE
    return nbformat.v4.new_output("error", ename=HIDDEN_FAILURE, evalue=message,
                                  traceback=[f"{label}: {message}"])


def public_failure(output) -> str:
    """What feedback says of a failed verdict: which hidden check of the cell, never why."""
    match = re.match(rf"{HIDDEN_FAILURE} \(.*:(\d+)\):", (output.get("traceback") or [""])[0])
    return (f"hidden check {match[1]} of this cell failed" if match
            else "a hidden check of this cell failed")
