"""Find and end every process that grading a submission started.

Each grading job sets an environment variable, ``RL_COURSE_GRADING_JOB``, before nbgrader starts
the kernel; the kernel and anything the student's code starts inherit it. When a job ends (or
its worker is killed), every process whose environment carries the job's value is killed, so
nothing a submission started outlives its grading. (A process that rewrites its own
environment escapes this; confining student code is the job of a kernel sandbox.)
"""
import ctypes
import os
import signal
from pathlib import Path

MARKER = "RL_COURSE_GRADING_JOB"


def _environ(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/environ").read_bytes()
    except OSError:  # gone, or not ours to read
        return b""


def marked(prefix: str) -> list[int]:
    """Pids of the processes whose ``RL_COURSE_GRADING_JOB`` starts with ``prefix``."""
    needle = f"{MARKER}={prefix}".encode()
    own = os.getpid()
    found = []
    for entry in Path("/proc").iterdir() if Path("/proc").is_dir() else []:
        if entry.name.isdigit() and int(entry.name) != own:
            if any(item.startswith(needle) for item in _environ(int(entry.name)).split(b"\0")):
                found.append(int(entry.name))
    return found


def kill_marked(prefix: str) -> list[int]:
    """SIGKILL every process of the jobs whose value starts with ``prefix``; the pids killed."""
    killed = []
    for pid in marked(prefix):
        try:
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)
        except OSError:
            pass
    return killed


def die_with_parent() -> None:
    """Ask Linux to SIGKILL this process when its parent dies (kill -9 included).

    A change of user clears this setting: call it again after one.
    """
    PR_SET_PDEATHSIG = 1
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):
        pass
