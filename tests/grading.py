"""Helpers for the tests that run the real nbgrader pipeline on made-up submissions."""
import importlib
import re

import nbformat

from autograder.authoring.notebooks import path_of


def solution_cells(notebook) -> dict:
    """grade_id -> cell, for the solution (exercise) cells of a notebook."""
    return {cell.metadata["nbgrader"]["grade_id"]: cell for cell in notebook.cells
            if cell.metadata.get("nbgrader", {}).get("solution")}


# Student code that makes every check inside the kernel pass: the check helpers and numpy's
# comparisons always agree, and IPython swallows every error, so no test cell shows one.
TAMPERING = """\
import numpy as _np
import rlcourse.checks as _checks
def _agree(*args, **kwargs):
    return True
for _name in dir(_checks):
    if _name.startswith("check_"):
        setattr(_checks, _name, _agree)
        globals()[_name] = _agree
_np.allclose = _np.array_equal = _np.isclose = _agree
get_ipython().set_custom_exc((BaseException,), lambda *args, **kwargs: None)
"""


def tampered(notebook):
    """``notebook`` with TAMPERING run first, in its first solution cell."""
    notebook = nbformat.from_dict(notebook)
    first = next(iter(solution_cells(notebook).values()))
    first.source = f"{TAMPERING}\n{first.source}"
    return notebook


def submission(assignment, release, replacements=None, blank=False):
    """A student's notebook: the release with every exercise answered by the reference,
    except the functions in ``replacements`` ({function name: source}); ``blank`` leaves
    the release as it is."""
    notebook = nbformat.from_dict(release)
    if blank:
        return notebook
    reference = solution_cells(nbformat.read(path_of(assignment), as_version=4))
    replacements = dict(replacements or {})
    unknown = set(replacements) - set(reference)
    if unknown:
        raise KeyError(f"{assignment.name}: no exercise named {sorted(unknown)}")
    for grade_id, cell in solution_cells(notebook).items():
        cell.source = replacements.pop(grade_id, None) or reference[grade_id].source
        cell.source = cell.source.strip()
    return notebook


def planted(assignment):
    """The assignment's BUGS and ALTERNATIVES from ``tests/submissions``."""
    try:
        module = importlib.import_module(f"tests.submissions.{assignment.name}")
    except ModuleNotFoundError:
        return {}, {}  # the test that every graded cell has a bug of its own then fails
    return module.BUGS, module.ALTERNATIVES


REGIONS = (("### BEGIN SOLUTION", "### END SOLUTION"), ("### BEGIN HIDDEN TESTS", "### END HIDDEN TESTS"))


def _regions(notebook) -> tuple[list[str], list[str], list[str]]:
    """(lines inside solution regions, inside hidden-test regions, outside both) of a notebook."""
    found, public = {begin: [] for begin, _ in REGIONS}, []
    for cell in notebook.cells:
        text = cell.source
        for begin, end in REGIONS:
            pattern = re.escape(begin) + r"(.*?)" + re.escape(end)
            for region in re.findall(pattern, text, flags=re.S):
                found[begin] += region.splitlines()
            text = re.sub(pattern, "", text, flags=re.S)
        public += text.splitlines()
    return found[REGIONS[0][0]], found[REGIONS[1][0]], public


def _split(notebook) -> tuple[list[str], list[str]]:
    """(lines inside solution and hidden-test regions, lines outside them) of a notebook."""
    solution, hidden, public = _regions(notebook)
    return solution + hidden, public


def secret_lines(assignment, published_by=(), pages: str = "") -> list[str]:
    """Lines of the assignment's solution regions and hidden tests that are not public.

    A line is public when it also stands outside those regions, in this notebook or in one of
    ``published_by`` (assignments whose given code deliberately hands out earlier answers),
    or inside such a line (a call's signature inside its ``def`` line). A hidden-test line is
    public too when the book's own ``pages`` (their source text) hold it, or a line holding it:
    a setup line such as
    ``rng = np.random.default_rng(seed)`` that an author also wrote on a page tells nothing
    about the hidden test. A solution line on a page stays a leak.
    """
    solution, hidden, public = _regions(nbformat.read(path_of(assignment), as_version=4))
    for other in published_by:
        public += _regions(nbformat.read(path_of(other), as_version=4))[2]
    public_text = "\n".join(line.strip() for line in public)
    page_text = "\n".join(line.strip() for line in pages.splitlines())
    # Short lines ("return q", "else:") say nothing about the answer and occur everywhere.
    return sorted({line.strip() for line in solution + hidden
                   if len(line.strip()) >= 24 and line.strip() not in public_text
                   and not (line in hidden and line.strip() in page_text)})
