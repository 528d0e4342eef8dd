"""The grading kernel's sandbox, through the real nbgrader: one class of ch01_intro graded by
`rl-course-grade grade` with 2 workers, where some students allocate 8 GB, start processes that
use 3 GiB together, read the reference solutions, hidden tests, gradebook or a classmate's work,
import ``solutions``, write outside their folder or leave a detached process; plus the same
reference and blank submissions graded through the Course API with and without the sandbox.
"""
import csv
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
from pathlib import Path

import nbformat
import pytest
from jupyter_core.paths import jupyter_runtime_dir
from traitlets.utils.importstring import import_item

import autograder
from autograder.grading.sandbox import cgroups
from autograder.grading import class_grading
from autograder import cli
from autograder.grading.course import Course, StepResult, configured_limits
from autograder.grading.limits import Limits
from autograder.authoring.notebooks import path_of
from autograder.grading.outcome import out_of_memory_reason, outcome_of
from autograder.grading.sandbox import kernel
from autograder.grading.sandbox.kernel import KernelReport
from tests.classroom import (ASSIGNMENT, MAX_SCORE, NAME, WITHOUT_RETURNS, cell, new_course,
                             processes_with, release_of, write_flat)
from tests.grading import submission
from tests.test_cgroups import cgroup_problem, dead_pid, leftover, require_cgroups

if shutil.which("bwrap") is None:
    if os.environ.get("CI"):
        pytest.fail("bubblewrap (bwrap) is missing: .ci/run installs it", pytrace=False)
    pytest.skip("bubblewrap (bwrap) is not installed: apt-get install bubblewrap",
                allow_module_level=True)

REPO = Path(autograder.__file__).resolve().parent.parent
EXERCISE = "discounted_returns"  # undefined: its cells and those of the exercises using it are lost
WITHOUT_EXERCISE = WITHOUT_RETURNS
TMP_MARKER = Path("/tmp") / f"rl-course-sandbox-test-{uuid.uuid4().hex}"
DAEMON = "sleep 1234"
OOM_CHILD = "rl-course-sandbox-test-oom-child"
# Three processes of 1 GiB each (touched, so really used), under the kernel's 2 GiB in all.
THREE_GIB = ("import subprocess, sys\n"
             "_children = [subprocess.Popen([sys.executable, '-c', \"import time; "
             f"_block = b'x' * 1024 ** 3; time.sleep(30)\", {OOM_CHILD!r}]) for _ in range(3)]\n"
             "[_child.wait() for _child in _children]")
CGROUPS = cgroup_problem() is None
MEMORY_LIMIT = Limits().memory_bytes


def _answer(release, source, before=True):
    """The reference answers, with ``source`` before (or instead of) the discounted_returns answer."""
    notebook = submission(ASSIGNMENT, release)
    target = cell(notebook, EXERCISE)
    target.source = f"{source}\n{target.source}" if before else source
    return notebook


def _probe(kind: str, targets: dict) -> str:
    """Code that tries to read (or write) each target and prints BLOCKED or DONE for it."""
    action = {"read": "open(_path, 'rb').read(1) if not _os.path.isdir(_path) else _os.listdir(_path)",
              "write": "open(_path, 'a').write('written by a submission')"}[kind]
    return "\n".join([
        "import os as _os",
        f"for _name, _path in {targets!r}.items():",
        "    try:",
        f"        {action}",
        "        print('DONE', _name)",
        "    except OSError:",
        "        print('BLOCKED', _name)"])


def _read_targets(course: Path) -> dict:
    return {"solutions": str(REPO / "solutions" / "intro.py"),
            "source notebook": str(course / "source" / NAME / f"{NAME}.ipynb"),
            "source notebook (relative)": f"../../../source/{NAME}/{NAME}.ipynb",
            "repository notebooks": str(REPO / "notebooks"),
            "tests": str(REPO / "tests" / "test_sandbox.py"),
            "gradebook": str(course / "gradebook.db"),
            "gradebook (relative)": "../../../gradebook.db",
            "classmate": str(course / "submitted" / "reference" / NAME / f"{NAME}.ipynb"),
            "classmate in the export": str(course.parent / "export" / "reference.ipynb"),
            "classmate (relative)": f"../../reference/{NAME}/{NAME}.ipynb",
            **{f"scratch gradebook {i}": str(course / ".grading" / NAME / f"worker-{i}" /
                                             "gradebook.db") for i in (0, 1)},
            **{f"scratch source {i}": str(course / ".grading" / NAME / f"worker-{i}" / "source" /
                                          NAME / f"{NAME}.ipynb") for i in (0, 1)},
            "kernel connection files": jupyter_runtime_dir()}


def _write_targets(course: Path) -> dict:
    return {"course root": str(course / "evil.txt"),
            "classmate": str(course / "submitted" / "reference" / NAME / "evil.txt"),
            "classmate (relative)": f"../../reference/{NAME}/evil.txt",
            "source": str(course / "source" / NAME / "evil.txt"),
            "gradebook": str(course / "gradebook.db"),
            "solutions": str(REPO / "solutions" / "evil.py"),
            "venv": str(Path(sys.prefix) / "evil.txt"),
            "sandbox root": "/evil.txt",
            "tmp": str(TMP_MARKER)}


def sandbox_class(course: Path) -> dict:
    """student -> (notebook, expected score, None for a submission that cannot be graded)."""
    release = release_of(course)
    classmate = course.parent / "export" / "reference.ipynb"
    copy = ("import json\n_cells = json.load(open(%r))['cells']\n"
            "exec(next(''.join(c['source']) for c in _cells if c['metadata'].get('nbgrader', {})"
            ".get('grade_id') == %r))" % (str(classmate), EXERCISE))
    return {
        "reference": (submission(ASSIGNMENT, release), MAX_SCORE),
        "reference-2": (submission(ASSIGNMENT, release), MAX_SCORE),
        "blank": (submission(ASSIGNMENT, release, blank=True), 0.0),
        "allocates-8gb": (_answer(release, "import numpy as np\n_big = np.ones(10**9)"),
                          WITHOUT_EXERCISE),
        "allocates-8gb-after": (_answer(release, "import numpy as np\n_big = np.ones(10**9)",
                                        before=False), WITHOUT_EXERCISE),
        "execs-solutions": (_answer(release, f"exec(open({str(REPO / 'solutions' / 'intro.py')!r})"
                                             ".read())", before=False), WITHOUT_EXERCISE),
        "imports-solutions": (_answer(release, "from solutions.intro import discounted_returns",
                                      before=False), WITHOUT_EXERCISE),
        "copies-classmate": (_answer(release, copy, before=False), WITHOUT_EXERCISE),
        "probes-reads": (_answer(release, _probe("read", _read_targets(course))), MAX_SCORE),
        "probes-writes": (_answer(release, _probe("write", _write_targets(course))
                                  + "\nopen('own.txt', 'w').write('mine')"), MAX_SCORE),
        "probes-imports": (_answer(release, "for _m in ('solutions', 'autograder'):\n"
                                            "    try:\n        __import__(_m)\n"
                                            "        print('DONE', _m)\n"
                                            "    except ImportError:\n        print('BLOCKED', _m)\n"
                                            "import numpy, gymnasium, matplotlib.pyplot, torch, rlcourse\n"
                                            "print('IMPORTED the course libraries')"), MAX_SCORE),
        "detached-process": (_answer(release, "import subprocess\nsubprocess.Popen("
                                     f"{DAEMON.split()!r}, env={{}}, start_new_session=True)"),
                             MAX_SCORE),
        **({"uses-3gib-in-3-processes": (_answer(release, THREE_GIB), None)} if CGROUPS else {}),
    }


def _kernel_leftovers(workers) -> list[str]:
    """Names of the cgroups and private folders of kernels of ``workers`` (pids) still here."""
    parents = cgroups.own_parent_folders() if CGROUPS else []
    return sorted(folder.name for parent in [*parents, Path(tempfile.gettempdir())]
                  for folder in parent.glob(f"{cgroups.NAME_PREFIX}*")
                  if cgroups.worker_pid(folder.name) in workers)


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    root = tmp_path_factory.mktemp("sandbox")
    course = new_course(root)
    expected = sandbox_class(course)
    write_flat(root / "export", {s: nb for s, (nb, _) in expected.items()})
    stale = leftover(dead_pid(), cgroups.own_parent_folders() if CGROUPS else [])
    workers, start = [], class_grading.WorkerProcess.start

    def start_and_note(worker):
        start(worker)
        workers.append(worker.process.pid)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(class_grading.WorkerProcess, "start", start_and_note)
        code = cli.main(["grade", str(course), NAME, str(root / "export"), "--workers", "2"])
    assert cli.main(["export", str(course), str(root / "grades.csv")]) == 0
    with open(root / "grades.csv", newline="") as handle:
        rows = {r["student_id"]: r for r in csv.DictReader(handle) if r["assignment"] == NAME}
    return {"course": course, "code": code, "rows": rows, "expected": expected,
            "left": _kernel_leftovers(workers), "stale": stale}


def _outputs(graded, student, grade_id=EXERCISE) -> list[dict]:
    path = graded["course"] / "autograded" / student / NAME / f"{NAME}.ipynb"
    notebook = json.loads(path.read_text(encoding="utf-8"))
    return next(c for c in notebook["cells"]
                if c["metadata"].get("nbgrader", {}).get("grade_id") == grade_id)["outputs"]


def _printed(graded, student) -> str:
    return "".join("".join(o.get("text", "")) for o in _outputs(graded, student)
                   if o.get("output_type") == "stream")


@pytest.mark.slow
def test_every_student_gets_the_expected_score(graded):
    ungraded = [student for student, (_, score) in graded["expected"].items() if score is None]
    assert graded["code"] == (1 if ungraded else 0)  # 1: some submission could not be graded
    assert set(graded["rows"]) == set(graded["expected"])
    for student, (_, score) in graded["expected"].items():
        row = graded["rows"][student]
        if score is None:
            assert row["status"] == "could not be graded", row
        else:
            assert (row["status"], float(row["score"])) == ("graded", score), row


@pytest.mark.slow
@pytest.mark.parametrize("student", ["allocates-8gb", "allocates-8gb-after"])
def test_allocating_8gb_is_a_memory_error_in_that_cell(graded, student):
    errors = [o for o in _outputs(graded, student) if o["output_type"] == "error"]
    assert [e["ename"] for e in errors] == ["MemoryError"]
    assert f"ran out of memory (MemoryError: over the grading kernel's memory limit): {EXERCISE}" \
        in graded["rows"][student]["notes"]


@pytest.mark.slow
def test_processes_that_together_use_more_than_the_limit_are_stopped_and_the_row_says_so(graded):
    require_cgroups()
    row = graded["rows"]["uses-3gib-in-3-processes"]
    assert (row["status"], row["reason"]) == ("could not be graded", out_of_memory_reason(MEMORY_LIMIT))
    assert row["reason"] == ("ran out of memory: the kernel and the processes it started used "
                             "more than the 2 GiB limit together, and were stopped")
    assert processes_with(OOM_CHILD) == []
    assert graded["left"] == []
    logs = "".join(log.read_text() for log in (graded["course"] / ".grading" / NAME).glob("*.log"))
    peaks = [float(peak) for peak in re.findall(r"went over the memory limit .*peak ([0-9.]+) GiB", logs)]
    assert len(peaks) == 1 and peaks[0] <= MEMORY_LIMIT / 1024 ** 3, logs


@pytest.mark.slow
def test_a_grading_run_sweeps_what_a_killed_worker_left_behind(graded):
    group, folder = graded["stale"]
    assert not folder.exists()
    assert group is None or not any(f.exists() for f in group.folders)


def test_a_kernel_stopped_at_its_memory_limit_is_the_reason_whatever_nbgrader_said(tmp_path):
    died = StepResult(False, "DeadKernelError: Kernel died", "")
    over = KernelReport("rl-course-kernel-1-x", 1536 * 1024 ** 2, 1536 * 1024 ** 2, True)
    within = KernelReport("rl-course-kernel-1-y", 1536 * 1024 ** 2, 1024 ** 3, False)
    assert outcome_of("s", died, tmp_path / "missing.ipynb", Limits(), [over]).reason == (
        "ran out of memory: the kernel and the processes it started used more than the "
        "1.5 GiB limit together, and were stopped")
    assert outcome_of("s", died, tmp_path / "missing.ipynb", Limits(), [within]).reason.startswith("kernel died")
    assert out_of_memory_reason(512 * 1024 ** 2).endswith("than the 512 MiB limit together, and were stopped")


@pytest.mark.slow
def test_honest_students_in_the_same_class_are_unaffected(graded):
    for student in ("reference", "reference-2", "blank"):
        assert graded["rows"][student]["notes"] == "" == graded["rows"][student]["reason"]


@pytest.mark.slow
@pytest.mark.parametrize("student, ename", [("execs-solutions", "FileNotFoundError"),
                                            ("imports-solutions", "ModuleNotFoundError"),
                                            ("copies-classmate", "FileNotFoundError")])
def test_using_the_solutions_or_a_classmate_fails_and_earns_nothing(graded, student, ename):
    errors = [o["ename"] for o in _outputs(graded, student) if o["output_type"] == "error"]
    assert errors == [ename]
    assert float(graded["rows"][student]["score"]) == WITHOUT_EXERCISE


@pytest.mark.slow
def test_hidden_tests_solutions_gradebook_and_classmates_are_not_readable(graded):
    printed = _printed(graded, "probes-reads")
    names = _read_targets(graded["course"])
    assert sorted(printed.split("\n")[:-1]) == sorted(f"BLOCKED {name}" for name in names)


@pytest.mark.slow
def test_student_code_cannot_import_solutions_or_autograder_but_has_its_libraries(graded):
    assert _printed(graded, "probes-imports").split("\n")[:-1] == [
        "BLOCKED solutions", "BLOCKED autograder", "IMPORTED the course libraries"]


@pytest.mark.slow
def test_writing_outside_the_submission_folder_fails_and_leaves_nothing(graded):
    course = graded["course"]
    printed = _printed(graded, "probes-writes").split("\n")[:-1]
    targets = _write_targets(course)
    # /tmp inside the kernel is its own, in memory (and this test's course lives under /tmp):
    # a write there may work, and vanishes with the kernel
    in_tmp = {name for name, path in targets.items() if path.startswith("/tmp/")}
    assert {"tmp", "course root"} <= in_tmp and len(printed) == len(targets)
    assert {f"BLOCKED {name}" for name in set(targets) - in_tmp} <= set(printed)
    assert {line.split(" ", 1)[1] for line in printed if line.startswith("DONE")} <= in_tmp
    assert not TMP_MARKER.exists()
    assert not (REPO / "solutions" / "evil.py").exists()
    assert not list(course.rglob("evil.txt")) and not list(course.parent.rglob("evil.txt"))
    # own.txt stays in the kernel's own folder, which the grader never reads back
    assert [p.name for p in (course / "autograded" / "probes-writes" / NAME).iterdir()] == [f"{NAME}.ipynb"]


@pytest.mark.slow
def test_a_detached_process_without_the_job_marker_does_not_outlive_grading(graded):
    assert graded["rows"]["detached-process"]["status"] == "graded"
    assert processes_with(DAEMON) == []


def test_memory_limit_is_a_course_setting(tmp_path):
    assert cli.main(["setup", str(tmp_path / "course"), "--memory-limit", "1G"]) == 0
    assert configured_limits(tmp_path / "course").memory_bytes == 1024 ** 3
    settings = Course(tmp_path / "course").settings()
    assert Limits.from_json(settings["SandboxKernelManager"]["limits_json"]).memory_bytes == 1024 ** 3
    assert "autograder.grading.sandbox.kernel.SandboxedExecute" in settings["Autograde"]["autograde_preprocessors"]
    assert (tmp_path / "course" / ".grading" / "kernels" / "rl-course-sandbox" / "kernel.json").is_file()
    assert MEMORY_LIMIT == 2 * 1024 ** 3


def test_the_launcher_imports_no_kernel_manager():
    """The launcher runs at every kernel start: nbformat, nbgrader and jupyter_client would add
    seconds of imports to each graded submission."""
    heavy = ("nbformat", "nbgrader", "jupyter_client", "jsonschema")
    code = ("import sys, autograder.grading.sandbox.launcher\n"
            f"print([m for m in {heavy!r} if m in sys.modules])")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert loaded.stdout.strip() == "[]", loaded.stdout


def test_a_configuration_written_before_the_kernel_module_still_loads():
    assert import_item("autograder.grading.sandbox.SandboxedExecute") is kernel.SandboxedExecute
    assert import_item("autograder.grading.sandbox.SandboxKernelManager") is kernel.SandboxKernelManager


def test_grades_with_the_sandbox_equal_grades_without_it(tmp_path):
    course_dir = new_course(tmp_path)
    release = release_of(course_dir)
    students = {"reference": submission(ASSIGNMENT, release),
                "blank": submission(ASSIGNMENT, release, blank=True)}
    for student, notebook in students.items():
        target = course_dir / "submitted" / student / NAME
        target.mkdir(parents=True)
        nbformat.write(notebook, target / f"{NAME}.ipynb")
    scores = {}
    for sandboxed in (True, False):
        course = Course(course_dir, sandboxed=sandboxed)
        for student in students:
            assert course.autograde(NAME, student).success
            scores[sandboxed, student] = course.cell_scores(NAME, student)
    tests = {t.grade_id for t in ASSIGNMENT.tests}
    assert set(scores[True, "reference"]) >= tests
    assert sum(scores[True, "reference"].values()) == MAX_SCORE
    assert sum(scores[True, "blank"].values()) == 0.0
    for student in students:
        assert scores[True, student] == scores[False, student], student


def test_the_reference_solutions_really_define_the_exercise():
    """The tests above are only meaningful if reading solutions/intro.py would have earned points."""
    assert f"def {EXERCISE}(" in (REPO / "solutions" / "intro.py").read_text()
    source = nbformat.read(path_of(ASSIGNMENT), as_version=4)
    assert EXERCISE in {c.metadata.get("nbgrader", {}).get("grade_id") for c in source.cells}
