"""The student kit (``rl-course-grade student-kit``): the student requirements, the rlcourse
wheel and the released notebooks, and never a solution. Installing it on every Python version
is tests/test_student_install.py."""
import ast
import re
import sys
import tomllib
import zipfile
from pathlib import Path

import nbformat
import pytest
from packaging.requirements import Requirement

from autograder import cli
from autograder.grading.course import CourseError
from autograder.authoring.notebooks import NOTEBOOKS, REPO
from autograder.student_kit import REQUIREMENTS, check_kit, write_kit

PACKAGE = REPO / "rlcourse"
# requirement name -> the module it provides
MODULES = {"numpy": "numpy", "gymnasium": "gymnasium", "matplotlib": "matplotlib",
           "jupyterlab": "jupyterlab", "torch": "torch"}


def imported_modules(sources) -> set[str]:
    """Top-level names of the modules that Python sources import (stdlib left out)."""
    names = set()
    for source in sources:
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.Import):
                names |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names)


def requirements(name: str, python: str) -> dict[str, str]:
    """{package: pinned version} of a student requirements file on Python ``python``."""
    pins = {}
    for line in (REPO / name).read_text(encoding="utf-8").splitlines():
        line = line.split("#")[0].strip()
        if line.startswith("-r "):
            pins.update(requirements(line[3:].strip(), python))
        elif line:
            requirement = Requirement(line)
            if requirement.marker is None or requirement.marker.evaluate({"python_version": python}):
                (specifier,) = requirement.specifier
                assert specifier.operator == "==", f"{name}: {line} is not pinned exactly"
                pins[requirement.name.lower()] = specifier.version
    return pins


def notebook_sources(notebook: Path) -> list[str]:
    cells = nbformat.read(notebook, as_version=4).cells
    return [cell.source for cell in cells if cell.cell_type == "code"]


def test_the_student_requirements_provide_every_import_of_the_notebooks():
    torch_file, plain_file = REQUIREMENTS[1], REQUIREMENTS[0]
    for notebook in sorted(NOTEBOOKS.glob("*/*.ipynb")):
        needed = imported_modules(notebook_sources(notebook)) - {"rlcourse"}
        for python in ("3.10", "3.11", "3.12", "3.13"):
            provided = {MODULES[name] for name in requirements(torch_file, python)}
            assert needed <= provided, f"{notebook.name} imports {sorted(needed - provided)}"
        if "torch" not in needed:
            assert needed <= {MODULES[name] for name in requirements(plain_file, "3.10")}
    assert "torch" not in requirements(plain_file, "3.11")
    assert set(requirements(plain_file, "3.11")) == {"numpy", "gymnasium", "matplotlib", "jupyterlab"}


def test_the_student_pins_are_the_course_locks_on_python_3_11():
    lock = dict(line.lower().split("==") for line in
                (REPO / "requirements.lock").read_text(encoding="utf-8").splitlines()
                if "==" in line and not line.startswith("#"))
    for name, version in requirements(REQUIREMENTS[1], "3.11").items():
        assert lock.get(name) == version, f"{name}=={version}, the lock has {lock.get(name)}"
    older = requirements(REQUIREMENTS[0], "3.10")
    assert older["numpy"] != lock["numpy"], "numpy of the lock needs Python 3.11: 3.10 pins another"


def test_the_student_package_needs_only_its_declared_dependencies():
    project = tomllib.loads((PACKAGE / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    declared = {re.split(r"[<>=!~ ]", d)[0] for d in project["dependencies"]}
    imported = imported_modules(p.read_text(encoding="utf-8") for p in PACKAGE.rglob("*.py"))
    # report() publishes from inside a Jupyter kernel, which brings IPython (jupyterlab needs it).
    imported -= {"rlcourse", "IPython"}
    assert imported <= declared, f"rlcourse imports {sorted(imported - declared)}, not declared"
    assert "solutions" not in imported and "autograder" not in imported
    assert project["requires-python"] == ">=3.10"


def test_the_student_package_lists_every_subpackage():
    config = tomllib.loads((PACKAGE / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    found = {".".join(("rlcourse",) + p.parent.relative_to(PACKAGE).parts)
             for p in PACKAGE.rglob("__init__.py") if "build" not in p.relative_to(PACKAGE).parts}
    assert set(config["packages"]) == found


@pytest.fixture(scope="module")
def kit(tmp_path_factory):
    return write_kit(tmp_path_factory.mktemp("kit") / "rl-course-kit")


@pytest.mark.slow
def test_the_kit_holds_requirements_wheel_and_every_released_notebook(kit):
    for name in REQUIREMENTS:
        assert (kit / name).read_bytes() == (REPO / name).read_bytes()
    (wheel,) = kit.glob("rlcourse-*-py3-none-any.whl")
    with zipfile.ZipFile(wheel) as archive:
        packaged = {name: archive.read(name) for name in archive.namelist() if name.endswith(".py")}
    sources = {f"rlcourse/{p.relative_to(PACKAGE).as_posix()}": p.read_bytes()
               for p in PACKAGE.rglob("*.py") if "build" not in p.relative_to(PACKAGE).parts}
    assert packaged == sources
    assignments = sorted(p.name for p in NOTEBOOKS.iterdir() if any(p.glob("*.ipynb")))
    assert sorted(p.parent.name for p in kit.glob("*/*.ipynb")) == assignments
    for notebook in kit.glob("*/*.ipynb"):
        text = notebook.read_text(encoding="utf-8")
        assert "BEGIN SOLUTION" not in text and "HIDDEN TESTS" not in text
        assert "raise NotImplementedError" in text, f"{notebook.name}: no exercise left to do"
    readme = (kit / "README.md").read_text(encoding="utf-8")
    assert wheel.name in readme and "requirements-student.txt" in readme
    assert not any(p.name == "solutions" for p in kit.rglob("*"))


@pytest.mark.slow
def test_the_command_writes_a_zip_of_the_chosen_assignment(tmp_path, capsys):
    assert cli.main(["student-kit", str(tmp_path / "week1"), "--zip", "--assignment", "ch01_intro"]) == 0
    assert str(tmp_path / "week1.zip") in capsys.readouterr().out
    assert not (tmp_path / "week1").exists()
    with zipfile.ZipFile(tmp_path / "week1.zip") as archive:
        names = set(archive.namelist())
    assert {"week1/README.md", "week1/ch01_intro/ch01_intro.ipynb", *(f"week1/{n}" for n in REQUIREMENTS)} <= names
    assert not any("ch02_bandits" in name for name in names)
    assert all(name.startswith("week1/") for name in names)


def test_the_command_refuses_a_folder_in_use_and_an_unknown_assignment(tmp_path, capsys):
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "notes.txt").write_text("an earlier hand-out")
    assert cli.main(["student-kit", str(tmp_path / "old")]) == 2
    assert "already exists" in capsys.readouterr().err
    assert cli.main(["student-kit", str(tmp_path / "new"), "--assignment", "ch99_none"]) == 2
    assert "unknown assignment" in capsys.readouterr().err and not (tmp_path / "new").exists()


def _wheel(path: Path, files: dict[str, str]) -> None:
    with zipfile.ZipFile(path, "w") as archive:
        for name, text in files.items():
            archive.writestr(name, text)


@pytest.mark.parametrize("planted, reason", [
    ({"ch02/ch02.ipynb": '{"source": "### BEGIN SOLUTION\\nreturn q\\n### END SOLUTION"}'}, "BEGIN SOLUTION"),
    ({"ch02/ch02.ipynb": '{"source": "### BEGIN HIDDEN TESTS\\n"}'}, "BEGIN HIDDEN TESTS"),
    ({"solutions/dp.py": "def value_iteration(): ..."}, "instructor file"),
    ({"wheel:solutions/dp.py": "x = 1"}, "holds solutions/dp.py"),
    ({"wheel:rlcourse/envs/cheat.py": "from solutions.dp import value_iteration"}, "imports solutions"),
])
def test_check_kit_refuses_what_students_must_not_have(tmp_path, planted, reason):
    (tmp_path / "ch01").mkdir()
    (tmp_path / "ch01" / "ch01.ipynb").write_text('{"source": "raise NotImplementedError()"}')
    wheel_files = {"rlcourse/__init__.py": "", "rlcourse-0.1.0.dist-info/METADATA": ""}
    for name, text in planted.items():
        if name.startswith("wheel:"):
            wheel_files[name[len("wheel:"):]] = text
        else:
            (tmp_path / name).parent.mkdir(exist_ok=True)
            (tmp_path / name).write_text(text)
    _wheel(tmp_path / "rlcourse-0.1.0-py3-none-any.whl", wheel_files)
    with pytest.raises(CourseError, match=re.escape(reason)):
        check_kit(tmp_path)


def test_check_kit_accepts_a_clean_kit(tmp_path):
    (tmp_path / "ch01").mkdir()
    (tmp_path / "ch01" / "ch01.ipynb").write_text('{"source": "raise NotImplementedError()"}')
    _wheel(tmp_path / "rlcourse-0.1.0-py3-none-any.whl",
           {"rlcourse/__init__.py": "import numpy", "rlcourse-0.1.0.dist-info/METADATA": ""})
    check_kit(tmp_path)
