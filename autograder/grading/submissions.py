"""Bring a folder of submissions into a course's ``submitted/`` tree.

Two layouts are understood:
- nbgrader's own: ``<folder>/<student>/<assignment>/<notebook>.ipynb``;
- a flat export, as learning-management systems give it: ``<folder>/<student>.ipynb`` or
  ``<folder>/<student>.zip`` holding one notebook.
Either way each student's notebook lands in ``submitted/<student>/<assignment>/<name>.ipynb``
under the name of the assignment's source notebook, which nbgrader requires.
"""
import io
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path

from autograder.grading.limits import Limits
from autograder.grading.safe_files import UnsafeFile, read_member, read_regular, replace_folder_with_file

STUDENT_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


@dataclass
class Collected:
    """Students whose notebook was placed, and submissions that could not be read (id -> why)."""

    students: list
    problems: dict


def _notebook_from_zip(path: Path, max_bytes: int) -> bytes:
    """The one notebook in the zip file ``path``, unpacked to at most ``max_bytes``."""
    with zipfile.ZipFile(path) as archive:
        notebooks = [n for n in archive.namelist()
                     if n.endswith(".ipynb") and "__MACOSX" not in n and ".ipynb_checkpoints" not in n]
        if len(notebooks) != 1:
            raise ValueError(f"the zip file holds {len(notebooks)} notebooks, expected exactly one")
        return read_member(archive, notebooks[0], max_bytes, f"the notebook {notebooks[0]}")


def _found(folder: Path, assignment: str) -> dict[str, Path]:
    """student id -> the file they submitted, in whichever layout ``folder`` uses."""
    found = {}
    for student_dir in sorted(p for p in folder.iterdir() if p.is_dir()):
        notebooks = sorted((student_dir / assignment).glob("*.ipynb"))
        if notebooks:
            found[student_dir.name] = notebooks[0]
    for path in sorted(folder.iterdir()):
        if path.suffix in (".ipynb", ".zip") and not path.is_dir():
            found.setdefault(path.stem, path)  # a link or a pipe is refused when read
    return found


def submitted_students(folder, assignment: str) -> list[str]:
    """The ids of the students who handed something in, in either layout (nothing is read)."""
    return sorted(_found(Path(folder), assignment))


def collect(folder, course_root, assignment: str, notebook_name: str,
            max_bytes: int = Limits().notebook_bytes, keep=lambda student: True) -> Collected:
    """Copy every submission in ``folder`` into ``course_root/submitted``.

    A file is read only if it is a regular file (no link followed) of at most ``max_bytes``
    (a zip's notebook: unpacked); anything else is that student's problem, said in words.

    Args:
        folder: the submissions, in either layout.
        course_root: the course directory.
        assignment: the assignment's name.
        notebook_name: file name of the assignment's source notebook (``<assignment>.ipynb``).
        max_bytes: the largest notebook accepted.
        keep: which students to collect (by id); the others are left as they are.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"no submissions folder at {folder}")
    students, problems = [], {}
    for student, path in _found(folder, assignment).items():
        if not keep(student):
            continue
        if not STUDENT_ID.match(student):
            problems[student] = "the student id may hold only letters, digits, '.', '_' and '-'"
            continue
        try:
            if path.suffix == ".zip":
                content = _notebook_from_zip(io.BytesIO(read_regular(path, max_bytes, path.name)),
                                             max_bytes)
            else:
                content = read_regular(path, max_bytes, path.name)
        except UnsafeFile as error:
            problems[student] = f"could not read the submission: {error}"
            continue
        except (OSError, zipfile.BadZipFile, zipfile.LargeZipFile, ValueError) as error:
            problems[student] = f"could not read {path.name}: {error}"
            continue
        target = Path(course_root) / "submitted" / student / assignment
        replace_folder_with_file(target, notebook_name, content)
        students.append(student)
    return Collected(students, problems)
