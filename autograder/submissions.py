"""Bring a folder of submissions into a course's ``submitted/`` tree.

Two layouts are understood:
- nbgrader's own: ``<folder>/<student>/<assignment>/<notebook>.ipynb``;
- a flat export, as learning-management systems give it: ``<folder>/<student>.ipynb`` or
  ``<folder>/<student>.zip`` holding one notebook.
Either way each student's notebook lands in ``submitted/<student>/<assignment>/<name>.ipynb``
under the name of the assignment's source notebook, which nbgrader requires.
"""
import re
import shutil
import zipfile
from dataclasses import dataclass
from pathlib import Path

STUDENT_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


@dataclass
class Collected:
    """Students whose notebook was placed, and submissions that could not be read (id -> why)."""

    students: list
    problems: dict


def _notebook_from_zip(path: Path) -> bytes:
    with zipfile.ZipFile(path) as archive:
        notebooks = [n for n in archive.namelist()
                     if n.endswith(".ipynb") and "__MACOSX" not in n and ".ipynb_checkpoints" not in n]
        if len(notebooks) != 1:
            raise ValueError(f"the zip file holds {len(notebooks)} notebooks, expected exactly one")
        return archive.read(notebooks[0])


def _found(folder: Path, assignment: str) -> dict[str, Path]:
    """student id -> the file they submitted, in whichever layout ``folder`` uses."""
    found = {}
    for student_dir in sorted(p for p in folder.iterdir() if p.is_dir()):
        notebooks = sorted((student_dir / assignment).glob("*.ipynb"))
        if notebooks:
            found[student_dir.name] = notebooks[0]
    for path in sorted(folder.iterdir()):
        if path.is_file() and path.suffix in (".ipynb", ".zip"):
            found.setdefault(path.stem, path)
    return found


def collect(folder, course_root, assignment: str, notebook_name: str) -> Collected:
    """Copy every submission in ``folder`` into ``course_root/submitted``.

    Args:
        folder: the submissions, in either layout.
        course_root: the course directory.
        assignment: the assignment's name.
        notebook_name: file name of the assignment's source notebook (``<assignment>.ipynb``).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"no submissions folder at {folder}")
    students, problems = [], {}
    for student, path in _found(folder, assignment).items():
        if not STUDENT_ID.match(student):
            problems[student] = "the student id may hold only letters, digits, '.', '_' and '-'"
            continue
        try:
            content = _notebook_from_zip(path) if path.suffix == ".zip" else path.read_bytes()
        except (OSError, zipfile.BadZipFile, ValueError) as error:
            problems[student] = f"could not read {path.name}: {error}"
            continue
        target = Path(course_root) / "submitted" / student / assignment
        if target.exists():
            shutil.rmtree(target)
        target.mkdir(parents=True)
        (target / notebook_name).write_bytes(content)
        students.append(student)
    return Collected(students, problems)
