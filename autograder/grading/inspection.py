"""Look at a submitted notebook before nbgrader runs it, and say in words what is wrong.

nbgrader grades what it can and turns the rest into zeros or log warnings; these checks give
the reasons instead: a file that is not a notebook, a notebook of another assignment, graded
cells deleted or duplicated (refused), and locked cells that were edited (graded: nbgrader puts
the released cell back; reported as a note for that student).
"""
import json
from collections import Counter
from dataclasses import dataclass, field

import nbformat


@dataclass
class Inspection:
    """``problem`` is why the notebook cannot be graded ('' when it can); ``notes`` are facts
    worth telling the instructor about a notebook that is graded."""

    problem: str = ""
    notes: list = field(default_factory=list)


def _ids(notebook) -> list[str]:
    return [c.metadata["nbgrader"]["grade_id"] for c in notebook.cells
            if isinstance(c.get("metadata", {}).get("nbgrader"), dict)
            and "grade_id" in c.metadata["nbgrader"]]


def _names(ids) -> str:
    ids = sorted(ids)
    return ", ".join(ids[:5]) + (f" and {len(ids) - 5} more" if len(ids) > 5 else "")


# The nbgrader metadata of a released cell that says how it is graded.
GRADING_FIELDS = ("grade", "solution", "locked", "task", "points")


def _changed_metadata(released: dict, submitted: dict) -> list[str]:
    """'cell (field released -> submitted)' for each released cell whose grading fields differ."""
    changed = []
    for grade_id in sorted(set(released) & set(submitted)):
        before, after = released[grade_id].metadata["nbgrader"], submitted[grade_id].metadata["nbgrader"]
        fields = [f"{name} {before.get(name)!r} -> {after.get(name)!r}" for name in GRADING_FIELDS
                  if before.get(name) != after.get(name)]
        if fields:
            changed.append(f"{grade_id} ({', '.join(fields)})")
    return changed


def read_notebook(content: bytes):
    """The notebook in ``content``, or ValueError saying in words why it is not one."""
    try:
        text = content.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError("invalid notebook: the file is not UTF-8 text") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"invalid notebook: the file is not valid JSON ({error.msg} at line "
                         f"{error.lineno}, column {error.colno})") from None
    if not isinstance(data, dict) or not isinstance(data.get("cells"), list):
        raise ValueError("invalid notebook: valid JSON but not a Jupyter notebook (no list of cells)")
    try:
        return nbformat.reads(text, as_version=4)
    except Exception as error:  # nbformat raises several kinds for malformed notebooks
        raise ValueError(f"invalid notebook: not in Jupyter's notebook format ({error})") from None


def inspect_submission(content: bytes, release, assignment: str) -> Inspection:
    """Compare a submitted notebook (raw bytes) with the released notebook of ``assignment``."""
    try:
        submitted = read_notebook(content)
    except ValueError as error:
        return Inspection(str(error))
    released = {c.metadata["nbgrader"]["grade_id"]: c for c in release.cells
                if "nbgrader" in c.get("metadata", {})}
    graded = {i for i, c in released.items() if c.metadata["nbgrader"].get("grade")}
    ids = _ids(submitted)
    known = [i for i in ids if i in released]
    if not set(known) & graded and set(ids) - set(released):
        return Inspection(f"notebook of another assignment: none of the graded cells of "
                          f"{assignment} ({_names(graded)}) is in it, but cells it does not have "
                          f"({_names(set(ids) - set(released))}) are")
    twice = {i for i, n in Counter(known).items() if n > 1}
    if twice:
        return Inspection(f"duplicated grade cells: {_names(twice)} appear more than once, so "
                          "which one to grade is ambiguous; the student should resubmit")
    deleted = graded - set(known)
    if deleted:
        return Inspection(f"graded cells deleted: {_names(deleted)}")
    cells = {c.metadata["nbgrader"]["grade_id"]: c for c in submitted.cells
             if isinstance(c.get("metadata", {}).get("nbgrader"), dict)
             and "grade_id" in c.metadata["nbgrader"]}
    changed = _changed_metadata(released, cells)
    if changed:
        return Inspection(f"nbgrader metadata changed: {'; '.join(changed)}; nbgrader refuses such "
                          "a notebook, so the student should resubmit their answers in the "
                          "released notebook")
    notes = []
    exercises = {i for i, c in released.items() if c.metadata["nbgrader"].get("solution")}
    if exercises - set(known):
        notes.append(f"exercise cells deleted: {_names(exercises - set(known))}")
    edited = {i for i, cell in released.items()
              if cell.metadata["nbgrader"].get("locked") and i in cells
              and (cells[i].source.strip() != cell.source.strip()
                   or cells[i].cell_type != cell.cell_type)}
    if edited:
        notes.append(f"locked cells edited: {_names(edited)} (nbgrader restored the released "
                     "version before grading)")
    return Inspection("", notes)
