"""The writing half of judging hidden tests outside the kernel: a hidden test's checks become
reports in the notebook and verdicts in the assignment's verdicts file, which the grader alone
reads (``autograder.grading.judging``)."""
import ast
import json

from autograder.grading.judging import Verdict, fingerprint

# What a verdict's expected values may use besides literals.
VERDICT_NAMES = {"np", "float", "int", "bool"}
REPORT_IMPORT = "from rlcourse.reports import report"


def _check_call(statement) -> ast.Call | None:
    """The check call that ``statement`` is, or None."""
    if (isinstance(statement, ast.Expr) and isinstance(statement.value, ast.Call)
            and getattr(statement.value.func, "id", "").startswith("check_")):
        return statement.value
    return None


def _names(node) -> set[str]:
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}


def split_hidden(grade_id: str, source: str) -> tuple[str, list[Verdict]]:
    """The kernel's part of a hidden test and the verdicts the grader runs on its reports.

    Every check in ``source`` must be a statement of its own at the top level, with literal
    expected values (the ``got`` argument may use anything): a check inside a loop, or one
    whose expected value the kernel computes, could only be judged inside the kernel.
    """
    tree = ast.parse(source)
    lines = source.splitlines()
    replaced, verdicts = {}, []
    for statement in tree.body:
        call = _check_call(statement)
        if call is None:
            nested = [n for n in ast.walk(statement) if isinstance(n, ast.Name) and n.id.startswith("check_")]
            if nested:
                raise ValueError(f"test {grade_id}, hidden line {statement.lineno}: {nested[0].id} is not a "
                                 "statement of its own at the top level, so it cannot be judged outside the kernel")
            continue
        if not call.args or any(isinstance(a, ast.Starred) for a in call.args):
            raise ValueError(f"test {grade_id}, hidden line {statement.lineno}: a check needs the value first")
        got, rest = call.args[0], call.args[1:] + [k.value for k in call.keywords]
        unknown = set().union(*(_names(node) for node in rest)) - VERDICT_NAMES if rest else set()
        if unknown:
            raise ValueError(f"test {grade_id}, hidden line {statement.lineno}: the expected values use "
                             f"{sorted(unknown)} from the kernel; write them as literals ($placeholders)")
        key = f"{grade_id}:{len(verdicts) + 1}"
        check = ast.Call(call.func, [ast.Name("got")] + call.args[1:], call.keywords)
        verdicts.append(Verdict(key, ast.unparse(check)))
        indent = " " * statement.col_offset
        replaced[statement.lineno - 1] = (statement.end_lineno,
                                          f"{indent}report({key!r}, {ast.get_source_segment(source, got)})")
    if not verdicts:
        raise ValueError(f"test {grade_id}: its hidden part has no check, so nothing would be judged "
                         "outside the kernel")
    kernel, index = [REPORT_IMPORT], 0
    while index < len(lines):
        if index in replaced:
            end, text = replaced[index]
            kernel.append(text)
            index = end
        else:
            kernel.append(lines[index])
            index += 1
    return "\n".join(kernel), verdicts


def verdicts_text(notebook_text: str, verdicts: dict[str, list[Verdict]]) -> str:
    """The verdicts file of a source notebook: {grade_id: [{key, check}]} and its fingerprint."""
    document = {"notebook_sha256": fingerprint(notebook_text),
                "cells": {grade_id: [{"key": v.key, "check": v.check} for v in cell]
                          for grade_id, cell in verdicts.items()}}
    return json.dumps(document, indent=1) + "\n"
