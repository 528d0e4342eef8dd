"""The kernels' control groups (autograder/grading/sandbox/cgroups.py): finding this process's groups, making a
kernel's group with its limits, joining it, the OOM killer, stopping and removing it; the
fallback where cgroups cannot be used; sweeping what a killed worker left behind.

Tests that need real cgroups skip where this machine cannot make them, and fail under CI.
"""
import os
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import pytest

from autograder.grading.sandbox import cgroups
from autograder.grading.sandbox import kernel
from autograder.grading.limits import Limits

LIMIT = 64 * 1024 ** 2  # bytes: small, so that going over it costs little
CHILD_MARKER = "rl-course-cgroup-test-child"


def cgroup_problem() -> str | None:
    """Why this machine cannot give a kernel a cgroup, or None if it can."""
    try:
        cgroups.KernelCgroup.create(f"{cgroups.NAME_PREFIX}{os.getpid()}-probe", LIMIT).remove()
    except cgroups.CgroupError as error:
        return str(error)
    return None


def require_cgroups() -> None:
    """Skip (fail under CI) when cgroups cannot be used here."""
    problem = cgroup_problem()
    if problem:
        message = f"kernels' cgroups cannot be used on this machine: {problem}"
        if os.environ.get("CI"):
            pytest.fail(f"{message} (CI must run as root with a writable cgroup hierarchy)",
                        pytrace=False)
        pytest.skip(message)


def _name() -> str:
    """A fresh kernel name of this process."""
    return f"{cgroups.NAME_PREFIX}{os.getpid()}-{uuid.uuid4().hex[:8]}"


@pytest.fixture
def group():
    require_cgroups()
    made = cgroups.KernelCgroup.create(_name(), LIMIT, pids_limit=16)
    yield made
    made.remove()


def _child(code: str) -> subprocess.Popen:
    """A Python process that waits for a line on stdin, then runs ``code``."""
    return subprocess.Popen([sys.executable, "-c", f"import sys\nsys.stdin.readline()\n{code}",
                             CHILD_MARKER], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True)


def _go(child: subprocess.Popen) -> None:
    """Let a :func:`_child` run its code."""
    child.stdin.write("go\n")
    child.stdin.flush()


def dead_pid() -> int:
    """The pid of a process that has just ended."""
    process = subprocess.Popen(["true"])
    process.wait()
    return process.pid


# Finding this process's groups, from the texts of /proc/self/mountinfo and /proc/self/cgroup.

HYBRID_MOUNTS = """\
33 32 0:30 / /sys/fs/cgroup/cpu rw,relatime - cgroup cgroup rw,cpu
36 32 0:33 / /sys/fs/cgroup/memory rw,relatime - cgroup cgroup rw,memory
40 32 0:37 / /sys/fs/cgroup/pids rw,relatime - cgroup cgroup rw,pids
42 32 0:39 / /sys/fs/cgroup/unified rw,relatime - cgroup2 cgroup2 rw
"""
HYBRID_GROUPS = "8:pids:/\n4:memory:/jobs/42\n1:cpu:/\n0::/\n"


def test_v1_memory_and_pids_hierarchies_are_found():
    assert cgroups.parent_folders(HYBRID_MOUNTS, HYBRID_GROUPS) == [
        Path("/sys/fs/cgroup/memory/jobs/42"), Path("/sys/fs/cgroup/pids")]


def test_a_mount_of_part_of_a_hierarchy_and_escaped_paths_are_understood():
    mounts = "36 32 0:33 /jobs /mnt/my\\040cgroups rw - cgroup cgroup rw,memory,pids\n"
    assert cgroups.parent_folders(mounts, "4:memory,pids:/jobs/42\n") == [
        Path("/mnt/my cgroups/42")]


def test_v2_is_used_when_the_memory_controller_is_enabled_below_this_process(tmp_path):
    (tmp_path / "worker").mkdir()
    mounts = f"42 32 0:39 / {tmp_path} rw - cgroup2 cgroup2 rw\n"
    (tmp_path / "worker" / "cgroup.subtree_control").write_text("cpu memory pids\n")
    assert cgroups.parent_folders(mounts, "0::/worker\n") == [tmp_path / "worker"]
    (tmp_path / "worker" / "cgroup.subtree_control").write_text("cpu pids\n")
    with pytest.raises(cgroups.CgroupError, match="memory controller is not enabled"):
        cgroups.parent_folders(mounts, "0::/worker\n")


def test_no_cgroup_mounted_is_a_clear_error():
    with pytest.raises(cgroups.CgroupError, match="no memory cgroup to use"):
        cgroups.parent_folders("25 1 8:1 / / rw - ext4 /dev/sda1 rw\n", "0::/\n")


# Where cgroups cannot be used: CgroupError, nothing left behind, the kernel runs without one.

def test_a_folder_that_is_not_a_cgroup_is_refused_and_left_as_it_was(tmp_path):
    with pytest.raises(cgroups.CgroupError, match="is not a cgroup folder"):
        cgroups.KernelCgroup.create(_name(), LIMIT, parents=[tmp_path])
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("parent", ["/nonexistent/cgroup", "/sys/kernel"])  # missing, not writable
def test_a_missing_or_unwritable_hierarchy_is_a_cgroup_error(parent):
    with pytest.raises(cgroups.CgroupError, match="cannot set up the cgroup"):
        cgroups.KernelCgroup.create(_name(), LIMIT, parents=[Path(parent)])


def test_without_cgroups_kernels_get_none_and_the_log_says_so_once(tmp_path, monkeypatch, capsys):
    (tmp_path / "mountinfo").write_text("25 1 8:1 / / rw - ext4 /dev/sda1 rw\n")
    (tmp_path / "cgroup").write_text("0::/\n")
    monkeypatch.setattr(cgroups, "PROC_SELF", tmp_path)
    monkeypatch.setattr(kernel, "_cgroups_unusable", False)
    assert kernel._new_cgroup(_name(), Limits(memory_bytes=LIMIT)) is None
    assert kernel._new_cgroup(_name(), Limits(memory_bytes=LIMIT)) is None
    log = capsys.readouterr().err.splitlines()
    assert len(log) == 1 and "kernels run without a cgroup" in log[0], log
    assert "RLIMIT_AS" in log[0] and "no memory cgroup to use" in log[0]


def test_the_launcher_does_not_start_a_kernel_outside_the_cgroup_it_was_given(tmp_path):
    launched = subprocess.run([sys.executable, "-m", "autograder.grading.sandbox.launcher",
                               "--cgroup", "/nonexistent/cgroup", "-f", str(tmp_path / "k.json")],
                              capture_output=True, text=True, timeout=60)
    assert launched.returncode == 1
    assert "cannot join the cgroup /nonexistent/cgroup" in launched.stderr


# A kernel's group on this machine.

def _control(group: cgroups.KernelCgroup, name: str) -> str | None:
    """The content of a control file of the group, from whichever hierarchy has it."""
    for folder in group.folders:
        if (folder / name).exists():
            return (folder / name).read_text().strip()
    return None


def test_a_group_has_its_limits_and_is_removed(group):
    assert group.name.startswith(f"{cgroups.NAME_PREFIX}{os.getpid()}-")
    assert all(folder.is_dir() for folder in group.folders)
    assert int(_control(group, "memory.limit_in_bytes") or _control(group, "memory.max")) == LIMIT
    assert _control(group, "memory.memsw.limit_in_bytes") in (None, str(LIMIT))
    assert _control(group, "memory.swap.max") in (None, "0")
    assert _control(group, "pids.max") == "16"
    group.remove()
    assert not any(folder.exists() for folder in group.folders)


def test_a_child_that_joins_and_goes_over_the_limit_is_killed_and_counted(group):
    child = _child("_block = b'x' * (4 * 64 * 1024 ** 2)\nprint('allocated')")
    cgroups.join(group.folders, child.pid)
    assert group.pids() == {child.pid}
    assert group.oom_kills() == 0
    _go(child)
    assert child.wait(timeout=30) == -signal.SIGKILL
    assert child.stdout.read() == ""
    assert group.oom_kills() == 1
    assert group.peak_memory() <= LIMIT
    assert group.pids() == set()


def test_a_group_computes_while_a_thread_runs_and_not_while_all_sleep(group):
    child = _child("import threading, time\n"
                   "threading.Thread(target=time.sleep, args=(60,), daemon=True).start()\n"
                   "print('sleeping', flush=True)\ntime.sleep(3)\n"
                   "print('looping', flush=True)\nwhile True:\n    pass")
    cgroups.join(group.folders, child.pid)
    _go(child)
    assert child.stdout.readline() == "sleeping\n"
    assert len(group.threads()) == 2
    # Both threads are asleep within moments (on a busy machine a thread waiting for a CPU
    # counts as computing, so only "at some point" is certain).
    deadline = time.monotonic() + 2
    while group.computing() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not group.computing()
    assert child.stdout.readline() == "looping\n"
    assert all(group.computing() for _ in range(20))  # a busy loop is running or runnable
    group.kill()
    assert child.wait(timeout=30) == -signal.SIGKILL


def test_when_the_oom_killer_fires_the_whole_group_is_stopped(group):
    group.stop_on_oom()
    sleeper = _child("import time\ntime.sleep(60)")
    allocator = _child("_block = b'x' * (4 * 64 * 1024 ** 2)")
    for child in (sleeper, allocator):
        cgroups.join(group.folders, child.pid)
        _go(child)
    assert allocator.wait(timeout=30) == -signal.SIGKILL
    assert sleeper.wait(timeout=10) == -signal.SIGKILL
    assert group.pids() == set()


def test_a_fork_bomb_stops_at_the_task_limit(group):
    bomb = _child("import os, time\nstarted = 0\ntry:\n    while started < 100:\n"
                  "        if os.fork() == 0:\n            time.sleep(60)\n            os._exit(0)\n"
                  "        started += 1\nexcept OSError:\n    pass\n"
                  "print(started, flush=True)\ntime.sleep(60)")
    cgroups.join(group.folders, bomb.pid)
    _go(bomb)
    started = int(bomb.stdout.readline())
    assert 0 < started < 16
    assert len(group.pids()) == started + 1
    group.remove()
    assert bomb.wait(timeout=10) == -signal.SIGKILL
    assert not any(folder.exists() for folder in group.folders)


# What a killed worker leaves behind.

def leftover(pid: int, parents) -> tuple[cgroups.KernelCgroup | None, Path]:
    """The cgroup (below ``parents``; None without them) and the private folder, with a dead
    socket in it, of a kernel of worker ``pid``."""
    name = f"{cgroups.NAME_PREFIX}{pid}-{uuid.uuid4().hex[:8]}"
    group = cgroups.KernelCgroup.create(name, LIMIT, parents=parents) if parents else None
    folder = Path(tempfile.gettempdir()) / name
    folder.mkdir()
    (folder / "socket-1").write_text("")
    return group, folder


def test_a_dead_workers_folder_and_empty_cgroup_are_swept_others_are_kept():
    require_cgroups()
    parents = cgroups.own_parent_folders()
    live_worker = subprocess.Popen(["sleep", "60"])
    still_running = _child("import time\ntime.sleep(60)")
    kept, swept = [], []
    try:
        swept.append(leftover(dead_pid(), parents))
        kept.append(leftover(live_worker.pid, parents))
        kept.append(leftover(dead_pid(), parents))  # ... whose kernel is still running
        cgroups.join(kept[-1][0].folders, still_running.pid)
        kernel.sweep_stale_kernels()
        for group, folder in swept:
            assert not folder.exists() and not any(f.exists() for f in group.folders)
        for group, folder in kept:
            assert folder.is_dir() and all(f.is_dir() for f in group.folders)
    finally:
        live_worker.kill()
        still_running.kill()
        for group, folder in kept + swept:
            group.remove()
            if folder.exists():
                for path in folder.iterdir():
                    path.unlink()
                folder.rmdir()


def test_names_carry_the_workers_pid():
    assert cgroups.worker_pid("rl-course-kernel-1234-ab_9x0yz") == 1234
    assert cgroups.worker_pid("rl-course-kernel-ab_9x0yz") is None  # made before pids were in names
    assert cgroups.worker_pid("something-else-1234-ab") is None
