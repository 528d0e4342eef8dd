#!/usr/bin/env python3
"""Audit nbgrader source notebooks for the mistakes that cost students points or leak answers.

    python tools/audit_notebooks.py [NOTEBOOK_OR_DIR ...]     (default: notebooks/)

Prints one line per problem (path, cell, what is wrong), then a summary line; exits with 1
when a problem was found. Standard library only, so it runs before any environment exists.

The rules (README "For instructors" and the grading rules of the design):
- a source notebook is nbformat 4 and stores no outputs;
- solution and hidden-test markers come in pairs, and only in nbgrader cells;
- every nbgrader cell has a grade_id of its own; a solution cell has a solution region;
- a graded test cell is locked, worth points, has a hidden region that only reports values
  (the checks and their expected values live in the verdicts file, judged by the grader), and
  writes nothing to stderr on purpose (nbgrader scores such a cell 0);
- a notebook has at least one graded test cell.
"""
import json
import re
import sys
from pathlib import Path

MARKER_PAIRS = (("### BEGIN SOLUTION", "### END SOLUTION"),
                ("### BEGIN HIDDEN TESTS", "### END HIDDEN TESTS"))
WRITES_STDERR = re.compile(r"\b(tqdm|sys\.stderr|warnings\.warn|logging\.)")
CHECK_CALL = re.compile(r"\bcheck_\w+\s*\(")


def _source(cell: dict) -> str:
    source = cell.get("source", "")
    return "".join(source) if isinstance(source, list) else source


def _hidden_regions(source: str) -> list[str]:
    begin, end = MARKER_PAIRS[1]
    return [part.split(end)[0] for part in source.split(begin)[1:]]


def _test_cell_problems(source: str, meta: dict) -> list[str]:
    problems = []
    if not meta.get("locked"):
        problems.append("graded test cell is not locked")
    points = meta.get("points") or 0
    if points <= 0:
        problems.append(f"graded test cell worth {points!r} points")
    if WRITES_STDERR.search(source):
        problems.append("test cell may write to stderr (nbgrader scores that cell 0)")
    hidden = _hidden_regions(source)
    if not hidden:
        problems.append("graded test cell without a hidden-test region")
    for region in hidden:
        if CHECK_CALL.search(region):
            problems.append("hidden region calls a check in the kernel (it must only report values)")
        if "report(" not in region:
            problems.append("hidden region reports nothing to the grader")
    return problems


def audit(path: Path) -> list[str]:
    """Every problem found in one notebook, as lines ``path: cell i: what``."""
    try:
        notebook = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        return [f"{path}: not a readable JSON notebook ({exc})"]
    problems = []
    if notebook.get("nbformat") != 4:
        problems.append(f"{path}: nbformat {notebook.get('nbformat')!r}, expected 4")
    first_cell_of = {}
    graded = 0
    for i, cell in enumerate(notebook.get("cells", [])):
        where = f"{path}: cell {i}"
        source, meta = _source(cell), cell.get("metadata", {}).get("nbgrader")
        is_code = cell.get("cell_type") == "code"
        if is_code and cell.get("outputs"):
            problems.append(f"{where}: stored outputs in a source notebook (strip them)")
        for begin, end in MARKER_PAIRS:
            if source.count(begin) != source.count(end):
                problems.append(f"{where}: unbalanced {begin!r} / {end!r} markers")
        if not meta:
            if any(begin in source for begin, _ in MARKER_PAIRS):
                problems.append(f"{where}: solution or hidden-test markers in a cell without nbgrader metadata")
            continue
        grade_id = meta.get("grade_id")
        if not grade_id:
            problems.append(f"{where}: nbgrader cell without grade_id")
        elif grade_id in first_cell_of:
            problems.append(f"{where}: grade_id {grade_id!r} also used by cell {first_cell_of[grade_id]}")
        else:
            first_cell_of[grade_id] = i
        if meta.get("solution") and is_code and not meta.get("grade") and MARKER_PAIRS[0][0] not in source:
            problems.append(f"{where}: solution cell with no BEGIN/END SOLUTION region")
        if meta.get("grade") and is_code and not meta.get("solution"):
            graded += 1
            problems.extend(f"{where}: {problem}" for problem in _test_cell_problems(source, meta))
    if not first_cell_of:
        problems.append(f"{path}: no nbgrader cells at all")
    elif graded == 0:
        problems.append(f"{path}: no graded test cell")
    return problems


def notebooks_under(roots: list[Path]) -> list[Path]:
    return sorted(p for root in roots for p in (root.rglob("*.ipynb") if root.is_dir() else [root])
                  if ".ipynb_checkpoints" not in p.parts)


def main(argv: list[str]) -> int:
    paths = notebooks_under([Path(a) for a in argv] or [Path(__file__).resolve().parent.parent / "notebooks"])
    problems = [line for path in paths for line in audit(path)]
    for line in problems:
        print(line)
    print(f"audited {len(paths)} notebook(s): {len(problems)} problem(s)")
    return 1 if problems or not paths else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
