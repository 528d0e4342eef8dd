"""The student kit: what an instructor hands out, and nothing a student must not have.

    rl-course-grade student-kit DIR [--zip] [--assignment NAME ...]

writes the folder ``DIR`` (or, with ``--zip``, the archive ``DIR.zip`` holding it):

    README.md                            how to install and start, for Python 3.10-3.13
    requirements-student.txt             numpy, gymnasium, matplotlib, jupyterlab
    requirements-student-torch.txt       the same and torch, for the chapters that use it
    rlcourse-<version>-py3-none-any.whl  the student package: the environments and the checks
    <assignment>/<assignment>.ipynb      the released notebook of each assignment

The notebooks are nbgrader's release made by the instructor code (``Course.release``): no
solution region and no hidden test. The wheel is built from ``rlcourse/`` alone (its own
``pyproject.toml``), a package that never imports ``solutions``. Before anything is written,
the kit is checked for solution regions, hidden tests and the ``solutions`` package.
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from autograder.grading.course import Course, CourseError
from autograder.paths import NOTEBOOKS, REPO

REQUIREMENTS = ("requirements-student.txt", "requirements-student-torch.txt")
STUDENT_PACKAGE = REPO / "rlcourse"
# Regions of a source notebook that nbgrader's release removes; none may reach a student.
SECRET_MARKERS = ("BEGIN SOLUTION", "END SOLUTION", "BEGIN HIDDEN TESTS", "END HIDDEN TESTS")
_IMPORTS_SOLUTIONS = re.compile(rb"^\s*(from|import)\s+solutions\b", re.M)
_WHEEL_EPOCH = "315532800"  # 1980-01-01: the wheel's file times, so the same source gives the same wheel

README = """\
# Reinforcement Learning from First Principles: exercises

One folder per exercise notebook, the course's student package `rlcourse` (a wheel) and the
packages the notebooks need. Works with Python 3.10, 3.11, 3.12 or 3.13.

In this folder (Windows: `.venv\\Scripts\\` instead of `.venv/bin/`):

```
python3 -m venv .venv
.venv/bin/pip install -r requirements-student.txt {wheel}
.venv/bin/jupyter lab
```

For the chapters that use torch, add it (Linux without a GPU: the CPU-only build, about
200 MB instead of several GB):

```
.venv/bin/pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu   # Linux, CPU only
.venv/bin/pip install -r requirements-student-torch.txt                                 # macOS, Windows, or a GPU
```

Each exercise is followed by a test cell: run it, and it either prints nothing (passed) or
says what it tried, what it expected and what it got. Hidden tests run when the notebook is
graded and check the same ideas on other inputs. Use only the random generator `rng` you are
given. Hand in the notebook itself.
"""


def write_kit(target, assignments=None, as_zip: bool = False, notebooks: Path = NOTEBOOKS) -> Path:
    """Write the student kit to the folder ``target`` (or ``target.zip``); return its path.

    ``assignments`` (names, e.g. ``["ch02_bandits"]``) limits the notebooks; None means all.
    The target must not exist yet, or be an empty folder, so that no earlier file is handed out.
    """
    target = Path(target).resolve()
    final = target.with_name(target.name + ".zip") if as_zip else target
    if final.exists() and not (final.is_dir() and not any(final.iterdir())):
        raise CourseError(f"{final} already exists: give a new folder for the student kit")
    available = sorted(p.name for p in Path(notebooks).iterdir() if any(p.glob("*.ipynb")))
    unknown = sorted(set(assignments or ()) - set(available))
    if unknown or assignments == []:
        raise CourseError(f"unknown assignment(s) {unknown}; the course has {available}")
    with tempfile.TemporaryDirectory(prefix="student-kit-") as scratch:
        kit = Path(scratch) / target.name
        kit.mkdir()
        for name in REQUIREMENTS:
            shutil.copyfile(REPO / name, kit / name)
        wheel = build_wheel(kit)
        (kit / "README.md").write_text(README.format(wheel=wheel.name), encoding="utf-8")
        release_notebooks(kit, Path(scratch) / "course", assignments, notebooks)
        check_kit(kit)
        if as_zip:
            _zip(kit, final)
        else:
            final.mkdir(parents=True, exist_ok=True)
            shutil.copytree(kit, final, dirs_exist_ok=True)
    return final


def build_wheel(out: Path) -> Path:
    """Build the ``rlcourse`` wheel into ``out`` from a clean copy of the package; its path.

    Offline: setuptools of the course environment builds it (no build isolation, no download).
    """
    with tempfile.TemporaryDirectory(prefix="rlcourse-build-") as scratch:
        source = Path(scratch) / "rlcourse"
        shutil.copytree(STUDENT_PACKAGE, source,
                        ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", "build"))
        result = subprocess.run(
            [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
             "--disable-pip-version-check", "--wheel-dir", str(out), str(source)],
            capture_output=True, text=True, env={**os.environ, "SOURCE_DATE_EPOCH": _WHEEL_EPOCH})
    wheels = sorted(out.glob("rlcourse-*.whl"))
    if result.returncode != 0 or len(wheels) != 1:
        raise CourseError(f"could not build the rlcourse wheel:\n{result.stderr[-2000:]}")
    return wheels[0]


def release_notebooks(kit: Path, course_dir: Path, assignments=None,
                      notebooks: Path = NOTEBOOKS) -> list[Path]:
    """nbgrader's release of each assignment, in a scratch course, copied to ``kit/<name>/``."""
    course = Course.create(course_dir, notebooks=notebooks)
    names = course.assignments if assignments is None else list(assignments)
    written = []
    for name in names:
        shutil.copytree(course.release(name), kit / name,
                        ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
        written += sorted((kit / name).glob("*.ipynb"))
    return written


def check_kit(kit: Path) -> None:
    """Refuse a kit that holds a solution region, a hidden test or the ``solutions`` package."""
    problems = []
    for path in sorted(kit.rglob("*")):
        relative = path.relative_to(kit)
        if "solutions" in relative.parts or path.name == "nbgrader_config.py":
            problems.append(f"{relative}: instructor file")
        elif path.suffix == ".ipynb":
            text = path.read_text(encoding="utf-8")
            problems += [f"{relative}: holds {marker!r}" for marker in SECRET_MARKERS if marker in text]
        elif path.suffix == ".whl":
            problems += _wheel_problems(path, relative)
    if problems:
        raise CourseError("the student kit would hand out what students must not have:\n  "
                          + "\n  ".join(problems))


def _wheel_problems(wheel: Path, relative: Path) -> list[str]:
    problems = []
    with zipfile.ZipFile(wheel) as archive:
        for name in archive.namelist():
            top = name.split("/", 1)[0]
            if top != "rlcourse" and not top.endswith(".dist-info"):
                problems.append(f"{relative}: holds {name}")
            elif name.endswith(".py") and _IMPORTS_SOLUTIONS.search(archive.read(name)):
                problems.append(f"{relative}: {name} imports solutions")
    return problems


def _zip(kit: Path, path: Path) -> None:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for file in sorted(kit.rglob("*")):
            if file.is_file():
                archive.write(file, file.relative_to(kit.parent))


def _command(args) -> int:
    """Write the student kit: student requirements, the rlcourse wheel, the released notebooks."""
    path = write_kit(args.kit, args.assignment, as_zip=args.zip)
    print(f"student kit in {path}")
    return 0


def add_command(subparsers) -> None:
    """Add ``student-kit DIR [--zip] [--assignment NAME ...]`` to the instructor command."""
    command = subparsers.add_parser("student-kit", help=_command.__doc__)
    command.add_argument("kit", type=Path, help="the folder to write (it must not exist yet)")
    command.add_argument("--zip", action="store_true", help="write DIR.zip instead of the folder")
    command.add_argument("--assignment", action="append", metavar="NAME",
                         help="only this assignment's notebook (repeat for more; default: all)")
    command.set_defaults(handler=_command)
