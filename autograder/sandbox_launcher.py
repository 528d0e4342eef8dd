"""The launcher of the sandboxed grading kernel (the command of the ``rl-course-sandbox`` kernelspec):

    python -m autograder.sandbox_launcher --memory-limit BYTES [--cgroup DIR ...] -f CONNECTION_FILE

It moves itself into the kernel's control group (each ``--cgroup`` folder, made by the kernel
manager: the memory of the kernel and of everything it starts, together, is capped there), caps
the address space of each process (``RLIMIT_AS``: a larger allocation raises ``MemoryError`` in
the student's cell), then replaces itself by bubblewrap (``bwrap``), which runs ``ipykernel`` in
new user, mount, pid, network, ipc, uts and cgroup namespaces with no capabilities. Only the
standard library is imported here: it runs once per kernel. See ``autograder.sandbox`` for what
the kernel can and cannot see.
"""
import argparse
import ctypes
import importlib.util
import os
import resource
import shutil
import signal
import sys
from pathlib import Path

from autograder import cgroups

DEFAULT_MEMORY_LIMIT = 2 * 1024 ** 3  # bytes: of each kernel process, and of its cgroup in all
TMP_SIZE = 256 * 1024 ** 2  # the kernel's private /tmp lives in memory: keep it small
MAX_FILE_SIZE = 1024 ** 3  # largest file the student's code may write
BWRAP = "bwrap"
HOME = "/tmp/home"

# Environment passed into the sandbox; everything else (e.g. a database URL) stays outside.
# JPY_PARENT_PID is left out: in its own pid namespace the kernel would take its parent for dead.
KEPT_ENVIRONMENT = ("LANG", "LC_ALL", "LC_CTYPE", "TZ", "TERM", "PYTHONHASHSEED", "MPLBACKEND",
                    "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                    "JPY_SESSION_NAME", "RL_COURSE_GRADING_JOB")
# What the kernel needs of /etc: the dynamic linker's cache, users, time zone, fonts.
ETC_FILES = ("ld.so.cache", "ld.so.conf", "ld.so.conf.d", "passwd", "group", "nsswitch.conf",
             "localtime", "timezone", "fonts", "mime.types")


class SandboxError(RuntimeError):
    """The sandbox cannot be set up on this machine; the message says what is missing."""


def check_available() -> None:
    """Raise SandboxError if bubblewrap is missing (the kernel could not start)."""
    if shutil.which(BWRAP) is None:
        raise SandboxError("the grading sandbox needs bubblewrap: apt-get install bubblewrap")


def _ro(path) -> list[str]:
    return ["--ro-bind", str(path), str(path)]


def _system_mounts() -> list[str]:
    """The system, read-only: /usr, the merged-/usr links, and the few files of /etc needed."""
    args = _ro("/usr")
    for name in ("bin", "sbin", "lib", "lib32", "lib64"):
        path = Path("/") / name
        if path.is_symlink():
            args += ["--symlink", os.readlink(path), str(path)]
        elif path.is_dir():
            args += _ro(path)
    for name in ETC_FILES:
        if (Path("/etc") / name).exists():
            args += _ro(Path("/etc") / name)
    return args


def _python_mounts() -> list[str]:
    """The interpreter, the venv and the student package ``rlcourse``, read-only.

    The venv's editable-install finder still names ``solutions`` and ``autograder``, but their
    folders are not mounted, so importing them fails.
    """
    paths = {Path(sys.base_prefix).resolve(), Path(sys.prefix).resolve(), Path(sys.prefix)}
    spec = importlib.util.find_spec("rlcourse")
    if spec is None or not spec.submodule_search_locations:
        raise SandboxError("the student package rlcourse is not installed")
    paths |= {Path(p).resolve() for p in spec.submodule_search_locations}
    args = []
    for path in sorted(paths, key=lambda p: len(p.parts)):  # parents before children
        args += _ro(path)
    return args


def _environment() -> list[str]:
    """``--setenv`` arguments: a clean environment with the few variables the kernel needs."""
    values = {name: value for name, value in os.environ.items() if name in KEPT_ENVIRONMENT}
    values.update({"HOME": HOME, "TMPDIR": "/tmp", "MPLCONFIGDIR": f"{HOME}/.matplotlib",
                   "PATH": os.pathsep.join([str(Path(sys.executable).parent), "/usr/bin", "/bin"]),
                   "PYTHONNOUSERSITE": "1", "PYTHONDONTWRITEBYTECODE": "1"})
    args = ["--clearenv"]
    for name, value in sorted(values.items()):
        args += ["--setenv", name, value]
    return args


def bwrap_command(connection_file: str, workdir: str) -> list[str]:
    """The bwrap command line that runs the kernel of ``connection_file`` in ``workdir``.

    The connection file's folder is the kernel's private folder (its ZeroMQ ``ipc`` sockets
    are made there); it and ``workdir`` are the only writable folders shared with the grader.
    """
    private = str(Path(connection_file).resolve().parent)
    workdir = str(Path(workdir).resolve())
    # bwrap mounts in order: the private /tmp first, so that a venv or a course that lives
    # under /tmp is mounted on top of it rather than hidden by it.
    return [BWRAP, "--unshare-all", "--die-with-parent", "--cap-drop", "ALL",
            *_system_mounts(),
            "--proc", "/proc", "--dev", "/dev",
            "--size", str(TMP_SIZE), "--tmpfs", "/tmp", "--dir", HOME,
            *_python_mounts(),
            "--bind", private, private,
            "--bind", workdir, workdir, "--chdir", workdir,
            "--remount-ro", "/",
            *_environment(),
            sys.executable, "-m", "ipykernel_launcher", "-f", connection_file]


def tie_to_worker() -> None:
    """Die with the grading worker that started this kernel, even if it died a moment ago.

    The death signal survives the exec into bwrap. Without the check after it, a worker
    killed while this launcher was still starting would leave an orphan kernel behind.
    """
    PR_SET_PDEATHSIG = 1
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    worker = os.environ.get("JPY_PARENT_PID")
    if worker and os.getppid() != int(worker):
        sys.exit("the grading worker that started this kernel is gone")


def limit_resources(memory_limit: int) -> None:
    """Cap this process and its children: address space, file size, no core dumps."""
    resource.setrlimit(resource.RLIMIT_AS, (memory_limit, memory_limit))
    resource.setrlimit(resource.RLIMIT_FSIZE, (MAX_FILE_SIZE, MAX_FILE_SIZE))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def main(argv=None) -> None:
    """Replace this process by the sandboxed kernel (bwrap keeps the pid, so signals reach it)."""
    parser = argparse.ArgumentParser(prog="python -m autograder.sandbox_launcher")
    parser.add_argument("--memory-limit", type=int, default=DEFAULT_MEMORY_LIMIT)
    parser.add_argument("--cgroup", action="append", default=[], metavar="DIR",
                        help="a folder of the kernel's control group to join (once per hierarchy)")
    parser.add_argument("-f", dest="connection_file", required=True)
    args = parser.parse_args(argv)
    tie_to_worker()
    try:
        cgroups.join(args.cgroup)
    except cgroups.CgroupError as error:  # never run the kernel outside the group it was given
        sys.exit(str(error))
    check_available()
    command = bwrap_command(args.connection_file, os.getcwd())
    limit_resources(args.memory_limit)
    os.execvp(command[0], command)


if __name__ == "__main__":
    main()
