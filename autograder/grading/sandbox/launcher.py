"""The launcher of the sandboxed grading kernel (the command of the ``rl-course-sandbox`` kernelspec):

    python -m autograder.grading.sandbox.launcher --memory-limit BYTES [--cgroup DIR ...] [--uid UID]
        -f CONNECTION_FILE

It moves itself into the kernel's control group (each ``--cgroup`` folder, made by the kernel
manager: the memory of the kernel and of everything it starts, together, is capped there), caps
the address space of each process (``RLIMIT_AS``: a larger allocation raises ``MemoryError`` in
the student's cell), then replaces itself by bubblewrap (``bwrap``), which runs ``ipykernel`` in new mount, pid,
network, ipc, uts and cgroup namespaces with no capabilities: as ``--uid`` (an unprivileged
user, when the grader runs as root), or in a user namespace of its own otherwise. bwrap itself is
started with an almost empty environment: it is pid 1 of the sandbox, so the kernel can read
its ``/proc/1/environ``. Only the standard library is imported here: it runs once per kernel.
See ``autograder.grading.sandbox`` for what the kernel can and cannot see.
"""
import argparse
import importlib.util
import os
import resource
import shutil
import sys
from pathlib import Path

from autograder.grading.sandbox import cgroups
from autograder.grading.limits import Limits
from autograder.grading.sandbox.processes import MARKER, die_with_parent

DEFAULT_MEMORY_LIMIT = Limits().memory_bytes  # bytes: of each kernel process, and of its cgroup
TMP_SIZE = 256 * 1024 ** 2  # the kernel's private /tmp lives in memory: keep it small
# The kernel's working folder is a private tmpfs too, never read back by the grader; its pages
# (and its files' inodes) count against the kernel's memory cgroup as well.
WORKDIR_SIZE = 64 * 1024 ** 2
MAX_FILE_SIZE = 64 * 1024 ** 2  # largest file the student's code may write
NOBODY = 65534  # the kernel's user when the grader runs as root
BWRAP = "bwrap"
SETPRIV = "setpriv"  # util-linux: changes the kernel's user inside the sandbox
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
    args += ["--perms", "0755", "--dir", "/etc"]  # bwrap would make it 0700: closed to the kernel
    for name in ETC_FILES:
        if (Path("/etc") / name).exists():
            args += _ro(Path("/etc") / name)
    return args


def _student_package() -> Path:
    """The folder of the student package ``rlcourse`` that this grader imports."""
    spec = importlib.util.find_spec("rlcourse")
    if spec is None or not spec.submodule_search_locations:
        raise SandboxError("the student package rlcourse is not installed")
    return Path(next(iter(spec.submodule_search_locations))).resolve()


def _python_mounts() -> list[str]:
    """The interpreter, the venv and the student package ``rlcourse``, read-only.

    The kernel finds ``rlcourse`` where the grader found it (``PYTHONPATH``). The venv's
    editable-install finder still names ``solutions`` and ``autograder``, but their folders are
    not mounted, so importing them fails.
    """
    paths = {Path(sys.base_prefix).resolve(), Path(sys.prefix).resolve(), Path(sys.prefix),
             _student_package()}
    args, made, bound = [], set(), []
    for path in sorted(paths, key=lambda p: len(p.parts)):  # parents before children
        for parent in reversed(path.parents):
            # bwrap would copy a parent's mode (/root is 0700): make it passable for the kernel,
            # unless it lies inside a folder already mounted (which has its own modes)
            if parent not in made and parent != Path("/") and not any(
                    folder == parent or folder in parent.parents for folder in bound):
                args += ["--perms", "0755", "--dir", str(parent)]
                made.add(parent)
        args += _ro(path)
        bound.append(path)
    return args


def _environment() -> list[str]:
    """``--setenv`` arguments: a clean environment with the few variables the kernel needs."""
    values = {name: value for name, value in os.environ.items() if name in KEPT_ENVIRONMENT}
    values.update({"HOME": HOME, "TMPDIR": "/tmp", "MPLCONFIGDIR": f"{HOME}/.matplotlib",
                   "PYTHONPATH": str(_student_package().parent),
                   "PATH": os.pathsep.join([str(Path(sys.executable).parent), "/usr/bin", "/bin"]),
                   "PYTHONNOUSERSITE": "1", "PYTHONDONTWRITEBYTECODE": "1"})
    args = ["--clearenv"]
    for name, value in sorted(values.items()):
        args += ["--setenv", name, value]
    return args


def bwrap_command(connection_file: str, workdir: str, uid: int | None = None) -> list[str]:
    """The bwrap command line that runs the kernel of ``connection_file`` in ``workdir``.

    The connection file's folder is the kernel's private folder (its ZeroMQ ``ipc`` sockets
    are made there), the only writable folder shared with the grader. With ``uid``, the kernel
    runs as that (unprivileged) user; bwrap, started as root, sets the sandbox up. ``workdir`` (where
    nbgrader writes the graded notebook) is hidden behind an empty, size-limited tmpfs of the
    kernel's own: what the student's code writes there (links, pipes, big files) never reaches
    the grader's folder, and nbgrader's own write of the graded notebook cannot be redirected.
    """
    private = str(Path(connection_file).resolve().parent)
    workdir = str(Path(workdir).resolve())
    # bwrap mounts in order: the private /tmp first, so that a venv or a course that lives
    # under /tmp is mounted on top of it rather than hidden by it.
    return [BWRAP, *namespace_args(uid), "--die-with-parent", *capability_args(uid),
            *_system_mounts(),
            "--proc", "/proc", "--dev", "/dev",
            "--perms", "1777", "--size", str(TMP_SIZE), "--tmpfs", "/tmp",
            "--perms", "0777", "--dir", HOME,
            *_python_mounts(),
            "--bind", private, private,
            "--perms", "1777", "--size", str(WORKDIR_SIZE), "--tmpfs", workdir, "--chdir", workdir,
            "--remount-ro", "/",
            *_environment(),
            *as_user_args(uid), sys.executable, "-m", "ipykernel_launcher", "-f", connection_file]


def namespace_args(uid: int | None) -> list[str]:
    """Every namespace bwrap can make; a user namespace only if the kernel keeps this user
    (as root, bwrap makes the others without one, and the kernel then becomes ``uid``)."""
    if uid is None:
        return ["--unshare-all"]
    return ["--unshare-ipc", "--unshare-pid", "--unshare-net", "--unshare-uts",
            "--unshare-cgroup-try"]


def capability_args(uid: int | None) -> list[str]:
    """No capabilities, but those that let the kernel's first command become ``uid``."""
    keep = ["--cap-add", "CAP_SETUID", "--cap-add", "CAP_SETGID"] if uid is not None else []
    return ["--cap-drop", "ALL", *keep]


def as_user_args(uid: int | None) -> list[str]:
    """The command prefix that makes the kernel ``uid`` (which leaves it no capability)."""
    if uid is None:
        return []
    return [SETPRIV, "--reuid", str(uid), "--regid", str(uid), "--clear-groups",
            "--no-new-privs", "--"]


def tie_to_worker() -> None:
    """Die with the grading worker that started this kernel, even if it died a moment ago.

    The death signal survives the exec into bwrap. Without the check after it, a worker
    killed while this launcher was still starting would leave an orphan kernel behind.
    """
    die_with_parent()
    worker = os.environ.get("JPY_PARENT_PID")
    if worker and os.getppid() != int(worker):
        sys.exit("the grading worker that started this kernel is gone")


def bwrap_environment() -> dict:
    """What bwrap itself runs with: nothing of the grader's (see the module's docstring) but
    the grading job's mark, by which the grader finds what a submission started."""
    marker = {MARKER: os.environ[MARKER]} if MARKER in os.environ else {}
    return {"PATH": os.pathsep.join(["/usr/bin", "/bin"]), "LANG": "C.UTF-8", **marker}


def limit_resources(memory_limit: int) -> None:
    """Cap this process and its children: address space, file size, no core dumps."""
    resource.setrlimit(resource.RLIMIT_AS, (memory_limit, memory_limit))
    resource.setrlimit(resource.RLIMIT_FSIZE, (MAX_FILE_SIZE, MAX_FILE_SIZE))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def main(argv=None) -> None:
    """Replace this process by the sandboxed kernel (bwrap keeps the pid, so signals reach it)."""
    parser = argparse.ArgumentParser(prog="python -m autograder.grading.sandbox.launcher")
    parser.add_argument("--memory-limit", type=int, default=DEFAULT_MEMORY_LIMIT)
    parser.add_argument("--cgroup", action="append", default=[], metavar="DIR",
                        help="a folder of the kernel's control group to join (once per hierarchy)")
    parser.add_argument("--uid", type=int, default=None,
                        help="the unprivileged user the kernel runs as (the grader being root)")
    parser.add_argument("-f", dest="connection_file", required=True)
    args = parser.parse_args(argv)
    tie_to_worker()
    try:
        cgroups.join(args.cgroup)
    except cgroups.CgroupError as error:  # never run the kernel outside the group it was given
        sys.exit(str(error))
    check_available()
    command = bwrap_command(args.connection_file, os.getcwd(), args.uid)
    limit_resources(args.memory_limit)
    os.execvpe(command[0], command, bwrap_environment())


if __name__ == "__main__":
    main()
