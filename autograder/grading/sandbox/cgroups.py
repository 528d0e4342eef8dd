"""Control groups of grading kernels: the memory of a kernel and of every process it starts,
together, under one limit.

``RLIMIT_AS`` caps each process on its own: a submission that starts N processes could use N
times the limit. Each kernel therefore runs in a group of its own, ``rl-course-kernel-<worker
pid>-<suffix>``, made below the grading worker's own group: in the cgroup v1 ``memory``
hierarchy, or in cgroup v2 when the memory controller is enabled in the subtree of the
worker's v2 group. The group also caps the number of tasks (v1 ``pids`` hierarchy, or v2), so
a fork bomb stays inside it. Swap cannot be used to get round the memory limit.

When the OOM killer fires in a group, it kills one process (v1) and the kernel would carry on
without it (a ``multiprocessing`` pool then waits forever); :meth:`KernelCgroup.stop_on_oom`
stops the whole group instead, as v2's ``memory.oom.group`` does.

Only the standard library is used: ``autograder.grading.sandbox.launcher`` imports this module to join
the group before it starts the kernel.
"""
import os
import re
import signal
import threading
import time
from pathlib import Path

PROC_SELF = Path("/proc/self")
NAME_PREFIX = "rl-course-kernel-"
NAME = re.compile(rf"{re.escape(NAME_PREFIX)}(\d+)-[a-z0-9_]+$")  # the digits: the worker's pid
# Tasks are threads: BLAS and torch start one per core in each process.
PIDS_LIMIT = 1024
POLL_SECONDS = 0.1  # how often a watched group's OOM count is read
STOP_SECONDS = 5.0  # how long killing a group's processes may take


class CgroupError(RuntimeError):
    """Control groups cannot be used as needed; the message says why."""


def _unescape(field: str) -> str:
    """A path of ``/proc/self/mountinfo``, its octal escapes (``\\040`` for a space) decoded."""
    return re.sub(r"\\([0-7]{3})", lambda match: chr(int(match[1], 8)), field)


def _cgroup_mounts(mountinfo: str) -> list[tuple[str, set, str, Path]]:
    """(fs type, super options, root inside the hierarchy, mount point) of each cgroup mount."""
    mounts = []
    for line in mountinfo.splitlines():
        before, _, after = line.partition(" - ")
        fields, tail = before.split(" "), after.split(" ")
        if len(fields) >= 5 and len(tail) >= 3 and tail[0] in ("cgroup", "cgroup2"):
            mounts.append((tail[0], set(tail[2].split(",")), _unescape(fields[3]),
                           Path(_unescape(fields[4]))))
    return mounts


def _memberships(cgroup: str) -> dict[str, str]:
    """controller -> this process's group in its hierarchy (``/proc/self/cgroup``); "" is v2."""
    groups = {}
    for line in cgroup.splitlines():
        if line.count(":") >= 2:
            _, controllers, path = line.split(":", 2)
            for controller in controllers.split(",") if controllers else [""]:
                groups[controller] = path
    return groups


def _folder(mount_point: Path, mount_root: str, group: str) -> Path | None:
    """Where ``group`` is under a mount of its hierarchy; None if the mount does not show it."""
    relative = os.path.relpath(group, mount_root)
    return None if relative.startswith("..") else mount_point / relative


def _subtree_controllers(folder: Path) -> set[str]:
    """The controllers that the children of a v2 group get (its ``cgroup.subtree_control``)."""
    try:
        return set((folder / "cgroup.subtree_control").read_text().split())
    except OSError:
        return set()


def parent_folders(mountinfo: str, cgroup: str) -> list[Path]:
    """The folders of this process's own groups, under which kernels' groups are made.

    ``mountinfo`` and ``cgroup`` are the texts of ``/proc/self/mountinfo`` and
    ``/proc/self/cgroup``. Memory comes from the v1 ``memory`` hierarchy, else from the v2 group
    if ``memory`` is in its ``cgroup.subtree_control``; the task limit likewise from v1 ``pids``,
    else v2; CPU time from v1 ``cpuacct``, else v2. Raises CgroupError when there is no memory
    controller to use.
    """
    groups = _memberships(cgroup)
    v1, v2 = {}, None
    for fstype, options, root, mount_point in _cgroup_mounts(mountinfo):
        if fstype == "cgroup":
            for controller in ("memory", "pids", "cpuacct"):
                if controller in options and controller in groups and controller not in v1:
                    v1[controller] = _folder(mount_point, root, groups[controller])
        elif v2 is None and "" in groups:
            v2 = _folder(mount_point, root, groups[""])
    enabled = _subtree_controllers(v2) if v2 is not None else set()
    chosen = {controller: v1.get(controller) or (v2 if controller in enabled else None)
              for controller in ("memory", "pids")}
    # CPU time: v1's cpuacct hierarchy, else v2's cpu.stat (there with or without the controller).
    chosen["cpuacct"] = v1.get("cpuacct") or (v2 if chosen["memory"] == v2 else None)
    if chosen["memory"] is None:
        raise CgroupError("no memory cgroup to use: no cgroup v1 memory hierarchy, and the "
                          "memory controller is not enabled below this process's cgroup v2 "
                          f"group ({v2 or 'not mounted'})")
    return list(dict.fromkeys(folder for folder in chosen.values() if folder is not None))


def own_parent_folders() -> list[Path]:
    """:func:`parent_folders` of this process; CgroupError if cgroups cannot be used."""
    try:
        mountinfo = (PROC_SELF / "mountinfo").read_text()
        cgroup = (PROC_SELF / "cgroup").read_text()
    except OSError as error:
        raise CgroupError(f"cannot read this process's cgroups: {error}") from error
    return parent_folders(mountinfo, cgroup)


def _write(path: Path, value) -> None:
    """Write one value into a control file."""
    path.write_text(f"{value}\n")


def _counters(path: Path) -> dict[str, int]:
    """The ``name number`` lines of a control file such as ``memory.oom_control``."""
    counters = {}
    for line in path.read_text().splitlines():
        name, _, value = line.partition(" ")
        if value.strip().isdigit():
            counters[name] = int(value)
    return counters


def join(folders, pid: int | None = None) -> None:
    """Move process ``pid`` (this one by default) into the group of each of ``folders``."""
    for folder in folders:
        try:
            _write(Path(folder) / "cgroup.procs", pid or os.getpid())
        except OSError as error:
            raise CgroupError(f"cannot join the cgroup {folder}: {error.strerror}") from error


def _tasks(folders) -> set[int]:
    """The processes in the groups of ``folders`` now (a missing folder has none)."""
    found = set()
    for folder in folders:
        try:
            found |= {int(pid) for pid in (Path(folder) / "cgroup.procs").read_text().split()}
        except FileNotFoundError:
            pass
    return found


def _remove_folders(folders, wait_seconds: float = STOP_SECONDS) -> None:
    """rmdir each group; a task that has just been killed may keep it busy for a moment."""
    deadline = time.monotonic() + wait_seconds
    for folder in folders:
        while True:
            try:
                Path(folder).rmdir()
                break
            except FileNotFoundError:
                break
            except OSError as error:
                if time.monotonic() > deadline:
                    raise CgroupError(f"cannot remove the cgroup {folder}: "
                                      f"{error.strerror}") from error
                time.sleep(0.01)


class KernelCgroup:
    """One kernel's group: its folder in each hierarchy used (one for v2, up to two for v1)."""

    def __init__(self, folders, memory_limit: int):
        self.folders = tuple(Path(folder) for folder in folders)
        self.memory_limit = memory_limit  # bytes, for all the group's processes together
        self.over_cpu = False  # stopped by stop_on_cpu
        self.ignored_interrupt = False  # stopped because a cell went on after its interrupt
        self._unwatched = threading.Event()

    @property
    def name(self) -> str:
        return self.folders[0].name

    @classmethod
    def create(cls, name: str, memory_limit: int, pids_limit: int = PIDS_LIMIT,
               parents=None) -> "KernelCgroup":
        """A new group ``name`` below each of ``parents`` (default: :func:`own_parent_folders`),
        with at most ``memory_limit`` bytes of memory (swap included) and ``pids_limit`` tasks.

        Raises CgroupError, with nothing left behind, when the group cannot be made or limited.
        """
        parents = own_parent_folders() if parents is None else parents
        made = []
        try:
            for parent in parents:
                folder = Path(parent) / name
                folder.mkdir()
                made.append(folder)
                if not (folder / "cgroup.procs").exists():
                    raise CgroupError(f"{parent} is not a cgroup folder")
            group = cls(made, memory_limit)
            group._limit(pids_limit)
            return group
        except CgroupError:
            _remove_folders(made)
            raise
        except OSError as error:
            _remove_folders(made)
            raise CgroupError(f"cannot set up the cgroup {name} in {', '.join(map(str, parents))}: "
                              f"{error.strerror or error}") from error

    def _limit(self, pids_limit: int) -> None:
        """Write the limits into the control files this kernel's hierarchies have."""
        limited = False
        for folder in self.folders:
            if (folder / "memory.limit_in_bytes").exists():  # v1; memsw must not go below it
                _write(folder / "memory.limit_in_bytes", self.memory_limit)
                if (folder / "memory.memsw.limit_in_bytes").exists():
                    _write(folder / "memory.memsw.limit_in_bytes", self.memory_limit)
                limited = True
            elif (folder / "memory.max").exists():  # v2
                _write(folder / "memory.max", self.memory_limit)
                for control, value in (("memory.swap.max", 0), ("memory.oom.group", 1)):
                    if (folder / control).exists():
                        _write(folder / control, value)
                limited = True
            if (folder / "pids.max").exists():
                _write(folder / "pids.max", pids_limit)
        if not limited:
            raise CgroupError(f"no memory controller in {', '.join(map(str, self.folders))}")

    def pids(self) -> set[int]:
        """The processes in the group now."""
        return _tasks(self.folders)

    def threads(self) -> set[int]:
        """The thread ids of the group's processes now."""
        found = set()
        for folder in self.folders:
            for control in ("tasks", "cgroup.threads"):  # v1, v2
                try:
                    found |= {int(tid) for tid in (folder / control).read_text().split()}
                    break
                except FileNotFoundError:
                    continue
        return found

    def computing(self) -> bool:
        """Whether a thread of the group is running, waiting for a CPU or in a disk wait (state
        R or D), as opposed to sleeping: a kernel on a busy machine computes, one in a ``sleep``
        or a blocked read waits."""
        for tid in self.threads():
            try:
                stat = Path(f"/proc/{tid}/stat").read_text()
            except OSError:
                continue  # ended meanwhile
            if stat.rpartition(")")[2].split()[:1] in (["R"], ["D"]):
                return True
        return False

    def oom_kills(self) -> int:
        """How many processes of the group the OOM killer has killed."""
        for folder in self.folders:
            for control in ("memory.oom_control", "memory.events"):  # v1, v2
                if (folder / control).exists():
                    return _counters(folder / control).get("oom_kill", 0)
        return 0

    def peak_memory(self) -> int | None:
        """The most memory the group has held at once, in bytes (None if Linux does not say)."""
        for folder in self.folders:
            for control in ("memory.max_usage_in_bytes", "memory.peak"):  # v1, v2
                if (folder / control).exists():
                    return int((folder / control).read_text().split()[0])
        return None

    def cpu_seconds(self) -> float | None:
        """CPU time the group's processes have used so far, in seconds (None: not counted)."""
        for folder in self.folders:
            if (folder / "cpuacct.usage").exists():  # v1, nanoseconds
                return int((folder / "cpuacct.usage").read_text().split()[0]) / 1e9
            if (folder / "cpu.stat").exists():  # v2, microseconds
                return _counters(folder / "cpu.stat").get("usage_usec", 0) / 1e6
        return None

    def stop_on_cpu(self, limit_seconds: float, poll_seconds: float = POLL_SECONDS) -> None:
        """Kill the whole group once its processes have used ``limit_seconds`` of CPU time in
        all (a thread reads the count every ``poll_seconds`` s, until :meth:`remove`); then
        :attr:`over_cpu` is set."""
        if self.cpu_seconds() is None:
            return

        def watch() -> None:
            while not self._unwatched.wait(poll_seconds):
                try:
                    if self.cpu_seconds() >= limit_seconds:
                        self.over_cpu = True
                        self.kill()
                        return
                except (OSError, CgroupError, TypeError):
                    return  # the group is being removed
        threading.Thread(target=watch, name=f"cpu-watch-{self.name}", daemon=True).start()

    def kill(self) -> None:
        """SIGKILL every process of the group, and wait until none is left."""
        for folder in self.folders:
            if (folder / "cgroup.kill").exists():  # v2: the kernel kills them all at once
                _write(folder / "cgroup.kill", 1)
        deadline = time.monotonic() + STOP_SECONDS
        while pids := self.pids():
            if time.monotonic() > deadline:
                raise CgroupError(f"processes {sorted(pids)} of the cgroup {self.name} "
                                  "would not stop")
            for pid in pids:
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            time.sleep(0.01)

    def stop_on_oom(self, poll_seconds: float = POLL_SECONDS) -> None:
        """Kill the whole group as soon as the OOM killer fires in it (a thread reads the
        group's OOM count every ``poll_seconds`` s, until :meth:`remove`)."""
        def watch() -> None:
            while not self._unwatched.wait(poll_seconds):
                try:
                    if self.oom_kills():
                        self.kill()
                        return
                except (OSError, CgroupError):
                    return  # the group is being removed
        threading.Thread(target=watch, name=f"oom-watch-{self.name}", daemon=True).start()

    def remove(self) -> None:
        """Kill what is left in the group and remove it (CgroupError if it cannot be)."""
        self._unwatched.set()
        self.kill()
        _remove_folders(self.folders)


def worker_pid(name: str) -> int | None:
    """The worker pid in the name of a kernel's group or private folder (None: not such a name)."""
    match = NAME.match(name)
    return int(match[1]) if match else None


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        pass
    return True


def is_stale(name: str, parents) -> bool:
    """Whether the kernel ``name`` is a leftover: its worker is gone and no process is left in
    its group below any of ``parents`` (a kernel without a group has none)."""
    pid = worker_pid(name)
    if pid is None or _alive(pid):
        return False
    try:
        return not _tasks(Path(parent) / name for parent in parents)
    except OSError:  # cannot tell: keep it
        return False


def sweep(parents) -> list[Path]:
    """Remove the kernels' groups below ``parents`` that a killed worker left behind (see
    :func:`is_stale`); the folders removed."""
    removed = []
    for parent in parents:
        for folder in sorted(Path(parent).glob(f"{NAME_PREFIX}*")):
            if folder.is_dir() and is_stale(folder.name, parents):
                try:
                    _remove_folders([folder], wait_seconds=0)
                    removed.append(folder)
                except CgroupError:
                    pass  # a task joined it meanwhile: not stale after all
    return removed
