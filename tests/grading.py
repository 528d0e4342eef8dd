"""Helpers for the tests that run the real nbgrader pipeline on made-up submissions."""
import importlib

import nbformat

from autograder.notebooks import path_of


def solution_cells(notebook) -> dict:
    """grade_id -> cell, for the solution (exercise) cells of a notebook."""
    return {cell.metadata["nbgrader"]["grade_id"]: cell for cell in notebook.cells
            if cell.metadata.get("nbgrader", {}).get("solution")}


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
