"""The student kit installs and works on every Python a student may have, 3.10 to 3.13.

For each version on this machine, a fresh venv gets the kit's requirements and its rlcourse
wheel, and every released notebook, with the reference answers filled in, runs its visible
tests there through nbconvert, as a student's Jupyter would: any failing check is an error.
Chapters whose notebooks import torch run on 3.11 only: this machine holds a torch wheel (the
CPU build) for 3.11 alone, and PyPI's Linux torch is the CUDA build of several GB.

Packages come from a wheelhouse per Python (``~/.cache/rl-course-student-wheels/py3.X``, or
``$RL_COURSE_WHEELHOUSE``), filled by ``pip download`` from PyPI the first time and then
installed from offline: pip's own HTTP cache keeps nothing on this machine. The four venvs are
set up two at a time (2 cores). Marked slow: ``make test-quick`` leaves it out, CI runs it.
"""
import json
import os
import re
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import nbformat
import pytest

from autograder.authoring.notebooks import all_assignments
from autograder.student_kit import write_kit
from tests.grading import submission

pytestmark = pytest.mark.slow

VERSIONS = ("3.10", "3.11", "3.12", "3.13")
TORCH_VERSION = "3.11"  # the one Python with a torch wheel on this machine's disk
WHEELHOUSE = Path(os.environ.get("RL_COURSE_WHEELHOUSE",
                                 Path.home() / ".cache" / "rl-course-student-wheels"))
PROBE = "import sys, rlcourse\nprint(sys.executable)\nprint(rlcourse.__file__)"
_IMPORTS_TORCH = re.compile(r"^\s*(import|from)\s+torch\b", re.M)


def interpreter(version: str) -> str | None:
    """A ``python3.X`` of this machine (on PATH or under pyenv) that really is that version."""
    candidates = [shutil.which(f"python{version}")]
    candidates += sorted(map(str, Path.home().glob(f".pyenv/versions/{version}.*/bin/python{version}")))
    for candidate in filter(None, candidates):
        probe = subprocess.run([candidate, "-c", "import sys, venv; print('%d.%d' % sys.version_info[:2])"],
                               capture_output=True, text=True)
        if probe.returncode == 0 and probe.stdout.strip() == version:
            return candidate
    return None


def uses_torch(notebook) -> bool:
    return any(cell.cell_type == "code" and _IMPORTS_TORCH.search(cell.source)
               for cell in notebook.cells)


def _run(command, env, timeout=1800) -> subprocess.CompletedProcess:
    """The command's result; one that runs past ``timeout`` seconds fails, saying so."""
    command = [str(c) for c in command]
    try:
        return subprocess.run(command, capture_output=True, text=True, env=env, timeout=timeout)
    except subprocess.TimeoutExpired:
        return subprocess.CompletedProcess(command, -9, "", f"{command[:4]}: timed out after {timeout} s")


def _clean_env(home: Path) -> dict:
    """No PYTHONPATH or venv of ours leaks in; Jupyter's own folders are private to the run."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    env.update(JUPYTER_DATA_DIR=str(home / "data"), JUPYTER_CONFIG_DIR=str(home / "config"),
               JUPYTER_RUNTIME_DIR=str(home / "runtime"), PIP_DISABLE_PIP_VERSION_CHECK="1",
               MPLCONFIGDIR=str(home / "matplotlib"))
    return env


def set_up(version: str, python: str, kit: Path, notebooks: dict[str, Path], work: Path) -> dict:
    """Venv, install, and one nbconvert run per notebook; what happened, as data."""
    work.mkdir()
    env = _clean_env(work)
    venv = work / "venv"
    result = {"python": python, "notebooks": {}}
    created = _run([python, "-m", "venv", venv], env)
    if created.returncode:
        return {**result, "error": f"venv: {created.stderr[-2000:]}"}
    pip = [venv / "bin" / "python", "-m", "pip"]
    requirements = "requirements-student-torch.txt" if version == TORCH_VERSION else "requirements-student.txt"
    wheel = next(kit.glob("rlcourse-*.whl"))
    wheels = WHEELHOUSE / f"py{version}"
    # --no-compile: the modules a notebook imports are compiled when imported, the rest never
    # (measured on 3.12: 12 s of CPU for the install instead of 27 s).
    install = [*pip, "install", "--quiet", "--no-compile", "--no-index", "--find-links", wheels,
               "-r", kit / requirements, wheel]
    installed = _run(install, env)
    if installed.returncode:  # the wheelhouse lacks something: fetch it once, install again
        fetched = _run([*pip, "download", "--quiet", "--dest", wheels, "-r", kit / requirements], env)
        installed = _run(install, env) if fetched.returncode == 0 else fetched
    if installed.returncode:
        return {**result, "error": f"pip install: {installed.stderr[-3000:]}"}
    if version == TORCH_VERSION:
        torch = _run([venv / "bin" / "python", "-c", "import torch; print(torch.__version__)"], env)
        result["torch"] = torch.stdout.strip() or torch.stderr[-500:]
    out = work / "executed"
    for name, notebook in notebooks.items():
        if version != TORCH_VERSION and uses_torch(nbformat.read(notebook, as_version=4)):
            continue
        ran = _run([venv / "bin" / "jupyter", "nbconvert", "--to", "notebook", "--execute",
                    "--ExecutePreprocessor.timeout=300", "--output-dir", out, notebook], env)
        executed = out / notebook.name
        result["notebooks"][name] = {
            "returncode": ran.returncode, "stderr": ran.stderr[-3000:],
            "probe": (nbformat.read(executed, as_version=4).cells[-1].outputs[0].get("text", "")
                      if ran.returncode == 0 else "")}
    return result


@pytest.fixture(scope="module")
def installs(tmp_path_factory):
    """{version: what set_up found} for every Python version, set up two at a time, with
    "chapters" (the kit's assignments) and "torch chapters" (those whose notebooks import torch)."""
    pythons = {version: interpreter(version) for version in VERSIONS}
    absent = [version for version, python in pythons.items() if python is None]
    if absent:
        message = f"no Python {', '.join(absent)} on this machine"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    root = tmp_path_factory.mktemp("student-install")
    kit = write_kit(root / "kit")
    notebooks = {}
    assignments = {assignment.name: assignment for assignment in all_assignments()}
    for release in sorted(kit.glob("*/*.ipynb")):  # every assignment that has a notebook yet
        assignment = assignments[release.parent.name]
        filled = submission(assignment, nbformat.read(release, as_version=4))
        filled.cells.append(nbformat.v4.new_code_cell(PROBE))
        notebooks[assignment.name] = root / "filled" / release.name
        notebooks[assignment.name].parent.mkdir(exist_ok=True)
        nbformat.write(filled, notebooks[assignment.name])
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {version: pool.submit(set_up, version, python, kit, notebooks, root / f"py{version}")
                   for version, python in pythons.items()}
    results = {version: future.result() for version, future in futures.items()}
    results["chapters"] = set(notebooks)
    results["torch chapters"] = {name for name, path in notebooks.items()
                                 if uses_torch(nbformat.read(path, as_version=4))}
    return results


@pytest.mark.parametrize("version", VERSIONS)
def test_every_released_notebook_passes_its_visible_tests(installs, version):
    result = installs[version]
    assert "error" not in result, f"Python {version}: {result.get('error')}"
    assert result["notebooks"], f"Python {version}: no notebook ran"
    for name, run in result["notebooks"].items():
        assert run["returncode"] == 0, f"{name} on Python {version}:\n{run['stderr']}"
        executable, module = run["probe"].split()
        venv = Path(executable).parent.parent
        assert venv.name == "venv" and f"py{version}" in venv.parent.name, (
            f"{name} ran in {executable}, not in the Python {version} venv")
        assert Path(module).is_relative_to(venv / "lib" / f"python{version}" / "site-packages"), (
            f"{name} imported rlcourse from {module}, not from the installed wheel")


def test_every_chapter_runs_on_every_version_and_torch_chapters_on_3_11(installs):
    chapters = installs["chapters"]
    assert len(chapters) >= 4, chapters
    torch_chapters = installs["torch chapters"]
    for version in VERSIONS:
        expected = chapters if version == TORCH_VERSION else chapters - torch_chapters
        assert set(installs[version]["notebooks"]) == expected, version
    assert installs[TORCH_VERSION]["torch"].startswith("2.13.0"), (
        f"torch in the Python {TORCH_VERSION} venv: {installs[TORCH_VERSION]['torch']}")
