"""An nbgrader course directory for the course's assignments, driven through nbgrader's API.

The course directory is what nbgrader expects (``source/``, ``release/``, ``submitted/``,
``autograded/``, ``feedback/``, ``gradebook.db``, ``nbgrader_config.py``); every step runs
nbgrader's own apps through ``NbGraderAPI``, so an instructor may also use the plain
``nbgrader`` commands in the same directory.
"""
import os
import shutil
import sys
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from nbgrader.api import Gradebook, MissingEntry
from nbgrader.apps import NbGraderAPI
from nbgrader.coursedir import CourseDirectory
from nbgrader.plugins.export import CsvExportPlugin
from traitlets.config import Config

from autograder.notebooks import NOTEBOOKS

COURSE_ID = "rl-course"
CELL_TIMEOUT_SECONDS = 60  # per cell; nbgrader's default of 30 s is set explicitly instead


class CourseError(RuntimeError):
    """A course step failed; the message says which and why."""


def settings(root: Path) -> dict:
    """nbgrader settings of a course rooted at ``root``: the one source for the API and the file."""
    return {
        "CourseDirectory": {"root": str(root), "course_id": COURSE_ID},
        "Execute": {"timeout": CELL_TIMEOUT_SECONDS, "interrupt_on_timeout": True},
    }


def _config_file(root: Path) -> str:
    lines = ["# nbgrader configuration of this course, written by `rl-course-grade setup`.",
             "c = get_config()  # noqa: F821"]
    for section, values in settings(root).items():
        lines += [f"c.{section}.{key} = {value!r}" for key, value in values.items()]
    return "\n".join(lines) + "\n"


@contextmanager
def _venv_on_path():
    """nbgrader runs the ``alembic`` and ``jupyter`` executables from PATH: put ours first."""
    saved = os.environ.get("PATH", "")
    os.environ["PATH"] = str(Path(sys.executable).parent) + os.pathsep + saved
    try:
        yield
    finally:
        os.environ["PATH"] = saved


@dataclass
class StepResult:
    """What one nbgrader step did for one student (or for the class)."""

    success: bool
    error: str = ""
    log: str = ""


class Course:
    """A course directory at ``root``."""

    def __init__(self, root):
        self.root = Path(root).resolve()
        if not (self.root / "nbgrader_config.py").is_file():
            raise CourseError(f"{self.root} is not a course directory (no nbgrader_config.py): "
                              "create it with `rl-course-grade setup`")
        self.db_url = f"sqlite:///{self.root / 'gradebook.db'}"

    @classmethod
    def create(cls, root, notebooks: Path = NOTEBOOKS) -> "Course":
        """Set up ``root`` with every assignment under ``notebooks`` and an empty gradebook.

        Running it again refreshes the source notebooks and keeps the gradebook.
        """
        root = Path(root).resolve()
        assignments = sorted(p.name for p in Path(notebooks).iterdir() if any(p.glob("*.ipynb")))
        if not assignments:
            raise CourseError(f"no assignments (folders with notebooks) in {notebooks}")
        for name in assignments:
            target = root / "source" / name
            target.mkdir(parents=True, exist_ok=True)
            for notebook in sorted((Path(notebooks) / name).glob("*.ipynb")):
                shutil.copy2(notebook, target / notebook.name)
        (root / "nbgrader_config.py").write_text(_config_file(root), encoding="utf-8")
        course = cls(root)
        with _venv_on_path(), course.gradebook() as gradebook:
            for name in assignments:
                gradebook.update_or_create_assignment(name)
        return course

    @contextmanager
    def gradebook(self):
        with _venv_on_path():
            gradebook = Gradebook(self.db_url, course_id=COURSE_ID)
        try:
            yield gradebook
        finally:
            gradebook.close()

    def api(self) -> NbGraderAPI:
        config = Config(settings(self.root))
        return NbGraderAPI(coursedir=CourseDirectory(config=config), config=config)

    @property
    def assignments(self) -> list[str]:
        return sorted(p.name for p in (self.root / "source").iterdir() if p.is_dir())

    def _check_assignment(self, assignment: str) -> None:
        if assignment not in self.assignments:
            raise CourseError(f"unknown assignment {assignment!r}; this course has {self.assignments}")

    def release(self, assignment: str) -> Path:
        """Generate the student version (``release/<assignment>/``): no solutions, no hidden tests."""
        self._check_assignment(assignment)
        with _venv_on_path():
            result = self.api().generate_assignment(assignment, force=True, create=True)
        if not result["success"]:
            raise CourseError(f"nbgrader could not generate {assignment}:\n{result.get('error', '')}"
                              f"\n{result.get('log', '')}")
        return self.root / "release" / assignment

    def submitted_students(self, assignment: str) -> list[str]:
        submitted = self.root / "submitted"
        if not submitted.is_dir():
            return []
        return sorted(p.parent.name for p in submitted.glob(f"*/{assignment}") if p.is_dir())

    def autograde(self, assignment: str, student: str) -> StepResult:
        """Grade one collected submission; nbgrader's own errors come back as data."""
        self._check_assignment(assignment)
        with _venv_on_path():
            result = self.api().autograde(assignment, student, force=True, create=True)
        return StepResult(bool(result["success"]), result.get("error") or "", result.get("log") or "")

    def generate_feedback(self, assignment: str, student: str | None = None) -> StepResult:
        """Write ``feedback/<student>/<assignment>/*.html`` from the autograded notebooks."""
        with _venv_on_path():
            result = self.api().generate_feedback(assignment, student, force=True)
        return StepResult(bool(result["success"]), result.get("error") or "", result.get("log") or "")

    def export_csv(self, path) -> Path:
        """nbgrader's CSV export of every grade in the gradebook."""
        path = Path(path).resolve()
        with self.gradebook() as gradebook:
            CsvExportPlugin(to=str(path)).export(gradebook)
        return path

    def cell_scores(self, assignment: str, student: str) -> dict[str, float]:
        """Score of every graded cell of the student's submission: {grade_id: points}."""
        with self.gradebook() as gradebook:
            try:
                submission = gradebook.find_submission(assignment, student)
            except MissingEntry:
                return {}
            return {grade.name: float(grade.score) for notebook in submission.notebooks
                    for grade in notebook.grades}
