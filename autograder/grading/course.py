"""An nbgrader course directory for the course's assignments, driven through nbgrader's API.

The course directory is what nbgrader expects (``source/``, ``release/``, ``submitted/``,
``autograded/``, ``feedback/``, ``gradebook.db``, ``nbgrader_config.py``); every step runs
nbgrader's own apps through ``NbGraderAPI``, so an instructor may also use the plain
``nbgrader`` commands in the same directory.
"""
import functools
import json
import os
import re
import shutil
import sys
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import nbgrader.api
from nbgrader.api import Gradebook, MissingEntry
from nbgrader.apps import NbGraderAPI
from nbgrader.coursedir import CourseDirectory
from nbgrader.dbutil import ALEMBIC_DIR
from nbgrader.plugins.export import CsvExportPlugin
from traitlets.config import Config, PyFileConfigLoader

from autograder.grading import judging
from autograder.grading.sandbox import kernel
from autograder.grading.limits import Limits
from autograder.markers import EARLIER_ANSWERS_KEY
from autograder.paths import NOTEBOOKS

COURSE_ID = "rl-course"

# nbgrader's autograde steps, with four of ours: hidden parts of test cells run as cells of
# their own and are judged outside the kernel, scores come from errors alone, outputs are
# capped in size.
AUTOGRADE_PREPROCESSORS = [
    "autograder.grading.preprocessors.SplitHiddenTests",
    "nbgrader.preprocessors.Execute",
    "autograder.grading.preprocessors.JudgeHiddenTests",
    "nbgrader.preprocessors.IgnorePattern",
    "nbconvert.preprocessors.ClearMetadataPreprocessor",
    "autograder.grading.preprocessors.LimitOutputSize",
    "autograder.grading.preprocessors.SaveAutoGradesByErrors",
    "nbgrader.preprocessors.AssignLatePenalties",
    "nbgrader.preprocessors.CheckCellMetadata",
]
# nbgrader's feedback steps, with hidden tests (and tracebacks that quote them) removed.
FEEDBACK_PREPROCESSORS = [
    "nbgrader.preprocessors.GetGrades",
    "autograder.grading.preprocessors.HideHiddenTests",
    "nbconvert.preprocessors.CSSHTMLHeaderPreprocessor",
]


class CourseError(RuntimeError):
    """A course step failed; the message says which and why."""


def sqlite_url(root: Path) -> str:
    """The default gradebook: ``gradebook.db`` in the course directory."""
    return f"sqlite:///{Path(root) / 'gradebook.db'}"


def verdicts_dir(root) -> Path:
    """Where a course keeps its assignments' hidden-test verdicts (never seen by a kernel)."""
    return Path(root) / ".grading" / "verdicts"


def settings(root: Path, db_url: str | None = None, limits: Limits = Limits(),
             sandboxed: bool = True) -> dict:
    """nbgrader settings of a course rooted at ``root``: the one source for the API and the file.

    The ``Execute`` step starts the kernel; with ``sandboxed`` (always, except in the tests
    that compare grades with and without it) it is ``autograder.grading.sandbox.kernel.SandboxedExecute``,
    whose kernels run confined and are held to ``limits`` (CPU time per cell and in all,
    memory and tasks of the kernel with all it starts); nbclient's own per-cell timeout is then
    the wall-clock ceiling.
    """
    return {
        "CourseDirectory": {"root": str(root), "course_id": COURSE_ID,
                            "db_url": db_url or sqlite_url(root)},
        "Execute": {"timeout": limits.cell_wall_seconds if sandboxed else limits.cell_seconds,
                    "interrupt_on_timeout": True, "raise_on_iopub_timeout": True,
                    "iopub_timeout": limits.iopub_wall_seconds},
        "Autograde": {"autograde_preprocessors": _autograde_preprocessors(sandboxed)},
        "GenerateFeedback": {"preprocessors": FEEDBACK_PREPROCESSORS},
        "JudgeHiddenTests": {"verdicts_dir": str(verdicts_dir(root))},
        "LimitOutputSize": {"max_chars": limits.output_chars},
        "SandboxKernelManager": {"limits_json": limits.to_json(),
                                 "kernels_dir": str(kernel.kernels_dir(root))},
        Limits.SECTION: limits.config(),
    }


def _autograde_preprocessors(sandboxed: bool) -> list[str]:
    if not sandboxed:
        return AUTOGRADE_PREPROCESSORS
    sandboxed_execute = f"{kernel.__name__}.{kernel.SandboxedExecute.__name__}"
    return [sandboxed_execute if name == "nbgrader.preprocessors.Execute" else name
            for name in AUTOGRADE_PREPROCESSORS]


def _configured(root: Path) -> dict:
    return PyFileConfigLoader("nbgrader_config.py", path=str(root)).load_config()


def configured_db_url(root: Path) -> str:
    """The gradebook URL written in the course's ``nbgrader_config.py`` (sqlite by default)."""
    return _configured(root).get("CourseDirectory", {}).get("db_url") or sqlite_url(root)


def configured_limits(root: Path) -> Limits:
    """The grading limits written in the course's ``nbgrader_config.py`` (defaults for a course
    set up before they were all written there, taking its memory limit)."""
    config = _configured(root)
    section = dict(config.get(Limits.SECTION, {}))
    old_memory = config.get("SandboxKernelManager", {}).get("memory_limit")
    if old_memory is not None and "memory_bytes" not in section:
        section["memory_bytes"] = old_memory
    return Limits.from_config(section)


def _config_file(root: Path, db_url: str | None = None, limits: Limits = Limits()) -> str:
    lines = ["# nbgrader configuration of this course, written by `rl-course-grade setup`.",
             "c = get_config()  # noqa: F821"]
    for section, values in settings(root, db_url, limits).items():
        lines += [f"c.{section}.{key} = {value!r}" for key, value in values.items()]
    return "\n".join(lines) + "\n"


def venv_path() -> str:
    """PATH with this venv's ``bin/`` first: nbgrader runs the ``alembic`` and ``jupyter``
    executables from PATH."""
    return str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", "")


@functools.cache
def alembic_head() -> str:
    """The newest revision of nbgrader's gradebook schema, read from nbgrader's migration
    scripts in this process (in some milliseconds).

    nbgrader stamps every gradebook it creates with this revision, and finds it by starting an
    ``alembic heads`` process each time: some 3 s of CPU, paid by every course set up and by
    every grading worker's scratch course. ``nbgrader.api.get_alembic_version`` is this
    function instead (set below); nbgrader's own code still creates and stamps the database.
    alembic is imported here, when a gradebook is created, not with this module (0.15 s).
    """
    from alembic.config import Config as AlembicConfig
    from alembic.script import ScriptDirectory

    config = AlembicConfig()
    config.set_main_option("script_location", ALEMBIC_DIR)
    return ScriptDirectory.from_config(config).get_current_head()


nbgrader.api.get_alembic_version = alembic_head


@contextmanager
def _venv_on_path():
    """This process, with this venv's ``bin/`` first on PATH for the block."""
    saved = os.environ.get("PATH", "")
    os.environ["PATH"] = venv_path()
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
    """A course directory at ``root``; its gradebook is ``db_url`` or the one its config names."""

    def __init__(self, root, db_url: str | None = None, limits: Limits | None = None,
                 sandboxed: bool = True):
        self.root = Path(root).resolve()
        if not (self.root / "nbgrader_config.py").is_file():
            raise CourseError(f"{self.root} is not a course directory (no nbgrader_config.py): "
                              "create it with `rl-course-grade setup`")
        self.db_url = db_url or configured_db_url(self.root)
        self.limits = limits or configured_limits(self.root)
        self.sandboxed = sandboxed

    @classmethod
    def create(cls, root, notebooks: Path = NOTEBOOKS, db_url: str | None = None,
               limits: Limits = Limits(), verdicts: Path = judging.VERDICTS) -> "Course":
        """Set up ``root`` with every assignment under ``notebooks`` and an empty gradebook.

        Running it again refreshes the source notebooks and keeps the gradebook. ``db_url``
        (SQLAlchemy URL, e.g. ``postgresql+psycopg://user@host/db``) replaces the sqlite file;
        ``limits`` are what grading one submission is held to (``autograder.grading.limits``).
        Each assignment's hidden-test verdicts (``<verdicts>/<assignment>.json``) are copied to
        ``.grading/verdicts/``, after checking that they were written for its notebook.
        """
        root = Path(root).resolve()
        assignments = sorted(p.name for p in Path(notebooks).iterdir() if any(p.glob("*.ipynb")))
        if not assignments:
            raise CourseError(f"no assignments (folders with notebooks) in {notebooks}")
        verdicts_dir(root).mkdir(parents=True, exist_ok=True)
        for name in assignments:
            target = root / "source" / name
            target.mkdir(parents=True, exist_ok=True)
            for notebook in sorted((Path(notebooks) / name).glob("*.ipynb")):
                shutil.copy2(notebook, target / notebook.name)
            _copy_verdicts(Path(verdicts) / f"{name}.json", target, verdicts_dir(root))
        (root / "nbgrader_config.py").write_text(_config_file(root, db_url, limits),
                                                 encoding="utf-8")
        kernel.install_kernelspec(kernel.kernels_dir(root))
        course = cls(root, db_url)
        with _venv_on_path(), course.gradebook() as gradebook:
            for name in assignments:
                gradebook.update_or_create_assignment(name)
        return course

    @contextmanager
    def gradebook(self):
        """nbgrader's Gradebook on this course's database; a database that cannot be opened
        gives a CourseError that says so."""
        try:
            with _venv_on_path():
                gradebook = Gradebook(self.db_url, course_id=COURSE_ID)
        except Exception as error:  # SQLAlchemy and alembic raise many kinds
            raise CourseError(f"cannot open the gradebook {_safe_url(self.db_url)}: "
                              f"{str(error).splitlines()[0] if str(error) else type(error).__name__}"
                              ) from error
        try:
            yield gradebook
        finally:
            gradebook.close()

    def settings(self) -> dict:
        return settings(self.root, self.db_url, self.limits, self.sandboxed)

    def api(self) -> NbGraderAPI:
        config = Config(self.settings())
        return NbGraderAPI(coursedir=CourseDirectory(config=config), config=config)

    def notebook_name(self, assignment: str) -> str:
        """File name of the assignment's (single) source notebook."""
        self._check_assignment(assignment)
        notebooks = sorted((self.root / "source" / assignment).glob("*.ipynb"))
        if len(notebooks) != 1:
            raise CourseError(f"{assignment}: expected one source notebook, found {len(notebooks)}")
        return notebooks[0].name

    @property
    def assignments(self) -> list[str]:
        return sorted(p.name for p in (self.root / "source").iterdir() if p.is_dir())

    def _check_assignment(self, assignment: str) -> None:
        if assignment not in self.assignments:
            raise CourseError(f"unknown assignment {assignment!r}; this course has {self.assignments}")

    def answers_of_other_assignments(self, assignment: str) -> dict[str, list[str]]:
        """The graded answers of other assignments that this one gives as code, {assignment:
        [function names]} (from its source notebook's metadata, written by the generator)."""
        path = self.root / "source" / assignment / self.notebook_name(assignment)
        metadata = json.loads(path.read_text(encoding="utf-8")).get("metadata", {})
        return metadata.get("rl_course", {}).get(EARLIER_ANSWERS_KEY, {})

    def release(self, assignment: str) -> Path:
        """Generate the student version (``release/<assignment>/``): no solutions, no hidden tests."""
        self._check_assignment(assignment)
        with _venv_on_path():
            result = self.api().generate_assignment(assignment, force=True, create=True)
        if not result["success"]:
            raise CourseError(f"nbgrader could not generate {assignment}:\n{result.get('error', '')}"
                              f"\n{result.get('log', '')}")
        return self.root / "release" / assignment

    def autograde(self, assignment: str, student: str, api: NbGraderAPI | None = None) -> StepResult:
        """Grade one collected submission (with ``api``, e.g. a worker's, or a new one);
        nbgrader's own errors come back as data."""
        self._check_assignment(assignment)
        with _venv_on_path():
            result = (api or self.api()).autograde(assignment, student, force=True, create=True)
        return StepResult(bool(result["success"]), result.get("error") or "", result.get("log") or "")

    def generate_feedback(self, assignment: str, student: str | None = None) -> StepResult:
        """Write ``feedback/<student>/<assignment>/*.html`` from the autograded notebooks."""
        with _venv_on_path():
            result = self.api().generate_feedback(assignment, student, force=True)
        return StepResult(bool(result["success"]), result.get("error") or "", result.get("log") or "")

    def export_nbgrader_csv(self, path) -> Path:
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


def _copy_verdicts(path: Path, source: Path, target: Path) -> None:
    """Copy an assignment's verdicts into a course, once they are known to fit its notebook."""
    notebooks = sorted(source.glob("*.ipynb"))
    try:
        judging.load(path, notebooks[0].read_text(encoding="utf-8") if len(notebooks) == 1 else None)
    except judging.JudgingError as error:
        raise CourseError(str(error)) from None
    shutil.copyfile(path, target / path.name)


def _safe_url(url: str) -> str:
    """A database URL without its password, for messages."""
    return re.sub(r"://([^:/@]+):[^@]*@", r"://\1:***@", url)
