"""The grading kernel's manager: nbgrader's ``Execute`` (here :class:`SandboxedExecute`) starts
each kernel through :class:`SandboxKernelManager`, from the kernelspec ``rl-course-sandbox`` kept
in ``<course>/.grading/kernels/``, in a control group of its own; its :class:`KernelReport`
says how it ended (the grading worker reads it with :func:`take_kernel_reports`). What the
kernel can see and what holds it is in ``autograder.grading.sandbox``.
"""
import asyncio
import json
import os
import shutil
import subprocess
import sys
import tempfile
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import nbformat
from jupyter_client.kernelspec import KernelSpecManager
from jupyter_client.manager import AsyncKernelManager
from nbclient.util import run_sync
from nbgrader.preprocessors import Execute
from traitlets import Unicode, default

from autograder.grading.sandbox import cgroups
from autograder.grading.limits import Limits
from autograder.grading.outcome import TIMEOUT_ENAME
from autograder.grading.sandbox.launcher import (BWRAP, DEFAULT_MEMORY_LIMIT, NOBODY, SandboxError,
                                         as_user_args, bwrap_environment, capability_args,
                                         check_available, namespace_args)

KERNEL_NAME = "rl-course-sandbox"
__all__ = ["DEFAULT_MEMORY_LIMIT", "KERNEL_NAME", "KernelReport", "SandboxError",
           "SandboxKernelManager", "SandboxedExecute", "install_kernelspec", "kernels_dir",
           "sweep_stale_kernels", "take_kernel_reports"]


@dataclass(frozen=True)
class KernelReport:
    """How one kernel ended, as far as memory and CPU time go."""

    name: str  # of its private folder and of its cgroup
    memory_limit: int  # bytes
    peak_memory: int | None  # bytes the cgroup held at most; None without a cgroup
    out_of_memory: bool  # the cgroup went over the limit, and all its processes were stopped
    cpu_seconds: float | None = None  # CPU time the kernel and all it started used
    over_cpu: bool = False  # stopped at the submission's CPU-time limit
    ignored_interrupt: bool = False  # stopped: a cell went on after its time limit's interrupt


# Reports of the kernels this process ended, oldest first; a worker runs one kernel at a time
# and takes them after each submission, so only the last few matter.
_reports = deque(maxlen=16)
_cgroups_unusable = False  # set (and said on stderr) on the first failure to make a cgroup
_kernel_uid = ...  # the user kernels run as: found once per process by kernel_uid()


def take_kernel_reports() -> list[KernelReport]:
    """The reports of the kernels ended since the last call, oldest first."""
    reports = list(_reports)
    _reports.clear()
    return reports


def _log(message: str) -> None:
    """One line on stderr: a grading worker's log."""
    print(f"rl-course sandbox: {message}", file=sys.stderr, flush=True)


def _gib(size: int) -> str:
    """Bytes as GiB, for the log."""
    return f"{size / 1024 ** 3:.2f} GiB"


def _new_cgroup(name: str, limits: Limits) -> cgroups.KernelCgroup | None:
    """A cgroup for the kernel ``name`` held to ``limits`` (memory, tasks, CPU time in all),
    stopped as a whole when it goes over; None when this machine has none to give (said once
    per process)."""
    global _cgroups_unusable
    if _cgroups_unusable:
        return None
    try:
        group = cgroups.KernelCgroup.create(name, limits.memory_bytes, limits.tasks)
    except cgroups.CgroupError as error:
        _cgroups_unusable = True
        _log(f"kernels run without a cgroup, so the memory limit holds for each process alone "
             f"(RLIMIT_AS), not for a kernel and the processes it starts together, and time "
             f"limits count wall-clock time: {error}")
        return None
    group.stop_on_oom()
    group.stop_on_cpu(limits.submission_seconds)
    return group


def _end_cgroup(group: cgroups.KernelCgroup) -> KernelReport:
    """Remove a kernel's cgroup (killing what is left in it); how the kernel did."""
    try:
        report = KernelReport(group.name, group.memory_limit, group.peak_memory(),
                              group.oom_kills() > 0, group.cpu_seconds(), group.over_cpu,
                              group.ignored_interrupt)
    except OSError as error:
        _log(f"cannot read the cgroup of kernel {group.name}: {error}")
        report = KernelReport(group.name, group.memory_limit, None, False)
    try:
        group.remove()
    except (OSError, cgroups.CgroupError) as error:
        _log(f"cannot remove the cgroup of kernel {group.name} (swept once this process is "
             f"gone): {error}")
    if report.out_of_memory:
        _log(f"kernel {report.name} and its processes went over the memory limit "
             f"({_gib(report.memory_limit)} together; peak {_gib(report.peak_memory or 0)}) "
             "and were stopped")
    return report


def kernel_uid() -> int | None:
    """The unprivileged user a kernel runs as, or None to keep the grader's own user.

    A grader running as root hands the kernel to ``nobody`` (bubblewrap sets the sandbox up
    as root, then ``setpriv`` changes the kernel's user), if that works here; otherwise the
    kernel keeps root's uid, inside a user namespace without capabilities, and the process says
    so once. A grader that is not root runs kernels as itself.
    """
    global _kernel_uid
    if _kernel_uid is ...:
        _kernel_uid = None
        if os.geteuid() == 0:
            probe = subprocess.run(
                [BWRAP, *namespace_args(NOBODY), *capability_args(NOBODY), "--ro-bind", "/", "/",
                 *as_user_args(NOBODY), "true"],
                env=bwrap_environment(), capture_output=True, text=True, timeout=60)
            if probe.returncode == 0:
                _kernel_uid = NOBODY
            else:
                _log("kernels run as root inside their namespaces (no capabilities): they "
                     f"cannot be made the user nobody here ({probe.stderr.strip()})")
    return _kernel_uid


def sweep_stale_kernels() -> None:
    """Remove the private folders and cgroups that grading workers killed with SIGKILL left
    behind: those named with a worker pid that is gone, and with no process left in the cgroup."""
    try:
        parents = cgroups.own_parent_folders()
    except cgroups.CgroupError:
        parents = []
    removed = {folder.name for folder in cgroups.sweep(parents)}
    for folder in Path(tempfile.gettempdir()).glob(f"{cgroups.NAME_PREFIX}*"):
        if folder.is_dir() and cgroups.is_stale(folder.name, parents):
            shutil.rmtree(folder, ignore_errors=True)
            removed.add(folder.name)
    if removed:
        _log(f"removed what killed workers left of kernels {', '.join(sorted(removed))}")


def kernels_dir(course_root) -> Path:
    """Where a course keeps the sandbox's kernelspec."""
    return Path(course_root) / ".grading" / "kernels"


def kernelspec() -> dict:
    """The ``kernel.json`` of the sandboxed kernel (``python`` is the grader's own interpreter;
    the kernel manager fills in ``{memory_limit}`` and adds the kernel's ``--cgroup`` folders).

    Interrupts go as a message, on which the kernel signals itself: a SIGINT sent from outside
    to the kernel's process group would reach bwrap, which does not pass it on.
    """
    return {"argv": ["python", "-m", "autograder.grading.sandbox.launcher", "--memory-limit",
                     "{memory_limit}", "-f", "{connection_file}"],
            "display_name": "Python 3 (rl-course grading sandbox)",
            "language": "python",
            "interrupt_mode": "message",
            "metadata": {"debugger": False}}


def install_kernelspec(folder) -> Path:
    """Write ``<folder>/rl-course-sandbox/kernel.json`` unless it is already up to date."""
    target = Path(folder) / KERNEL_NAME / "kernel.json"
    text = json.dumps(kernelspec(), indent=1) + "\n"
    if not target.is_file() or target.read_text(encoding="utf-8") != text:
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text, encoding="utf-8")
    return target.parent


class SandboxKernelManager(AsyncKernelManager):
    """Starts the sandboxed kernelspec over the ``ipc`` transport.

    Each kernel gets a fresh private folder for its connection file and sockets, the only
    folder of the grader's that it may write besides the submission's, and a cgroup of the same
    name, ``rl-course-kernel-<this process's pid>-<suffix>``. Both are removed when the kernel is
    shut down, and the kernel's :class:`KernelReport` is kept for :func:`take_kernel_reports`.
    """

    limits_json = Unicode(Limits().to_json(), config=True,
                          help="The grading limits (autograder.grading.limits.Limits, as JSON).")
    kernels_dir = Unicode("", config=True, help="Folder holding the rl-course-sandbox kernelspec.")

    @property
    def limits(self) -> Limits:
        return Limits.from_json(self.limits_json)

    @property
    def memory_limit(self) -> int:
        """Bytes of memory the kernel and the processes it starts may use together (its
        cgroup), and of address space each of them may use."""
        return self.limits.memory_bytes

    @property
    def cgroup(self) -> cgroups.KernelCgroup | None:
        """The running kernel's cgroup (None without one)."""
        return self._cgroup

    def __init__(self, **kwargs):
        kwargs["kernel_name"] = KERNEL_NAME
        super().__init__(**kwargs)
        self.transport = "ipc"
        self._private_dir = None
        self._cgroup = None

    @default("kernel_spec_manager")
    def _kernel_spec_manager_default(self) -> KernelSpecManager:
        if not self.kernels_dir:
            raise SandboxError("SandboxKernelManager.kernels_dir is not configured")
        install_kernelspec(self.kernels_dir)  # also for a course set up before the sandbox
        return KernelSpecManager(kernel_dirs=[self.kernels_dir])

    async def _async_pre_start_kernel(self, **kw):
        check_available()
        if self._private_dir is None:
            self._private_dir = tempfile.mkdtemp(prefix=f"{cgroups.NAME_PREFIX}{os.getpid()}-")
            self.connection_file = os.path.join(self._private_dir, "connection.json")
            self.ip = os.path.join(self._private_dir, "socket")
            self._cgroup = _new_cgroup(Path(self._private_dir).name, self.limits)
        started = await super()._async_pre_start_kernel(**kw)
        uid = kernel_uid()
        if uid is not None:  # the kernel's own folder and connection file are its to read
            for path in (self._private_dir, self.connection_file):
                os.chown(path, uid, uid)
        return started

    def format_kernel_cmd(self, extra_arguments=None) -> list[str]:
        command = super().format_kernel_cmd(extra_arguments)
        command = [part.replace("{memory_limit}", str(self.memory_limit)) for part in command]
        for folder in self._cgroup.folders if self._cgroup is not None else ():
            command += ["--cgroup", str(folder)]
        if kernel_uid() is not None:
            command += ["--uid", str(kernel_uid())]
        return command

    async def _async_cleanup_resources(self, restart: bool = False) -> None:
        await super()._async_cleanup_resources(restart=restart)
        if not restart and self._private_dir is not None:
            _reports.append(self._end_kernel())

    # AsyncKernelManager binds its public name to the base class's coroutine, and nbclient calls
    # it alone when the kernel has died: without this, a dead kernel's folder and cgroup stay.
    cleanup_resources = _async_cleanup_resources

    def _end_kernel(self) -> KernelReport:
        """Remove the ended kernel's cgroup and private folder; how the kernel did."""
        if self._cgroup is not None:
            report = _end_cgroup(self._cgroup)
        else:
            report = KernelReport(Path(self._private_dir).name, self.memory_limit, None, False)
        shutil.rmtree(self._private_dir, ignore_errors=True)
        self._private_dir = self._cgroup = None
        return report


def cpu_timeout_output(seconds: int):
    """The error output of a cell stopped at its CPU-time limit (the ename nbgrader uses)."""
    text = (f"the cell used more than {seconds} s of CPU time, or waited {seconds} s without "
            "computing (its limits), so it was stopped")
    return nbformat.v4.new_output("error", ename=TIMEOUT_ENAME, evalue=text,
                                  traceback=[f"{TIMEOUT_ENAME}: {text}"])


class SandboxedExecute(Execute):
    """nbgrader's ``Execute``, with every kernel started by :class:`SandboxKernelManager`, and
    each cell held to its time limit (``Limits.cell_seconds``) twice over, both counted on the
    kernel's cgroup so that neither depends on how busy the machine is: CPU time, and time spent
    waiting without computing (every thread asleep: a ``sleep``, a blocked read). At either
    limit the kernel is interrupted and the cell ends with a timeout error; a kernel still in the
    cell after as much again ignored the interrupt, and is stopped with all it started (its
    :class:`KernelReport` says so). nbclient's own wall-clock timeout stays as a far ceiling.

    nbgrader's ``Execute`` passes its kernel manager class as an argument, which overrides
    ``Execute.kernel_manager_class`` in the configuration: this subclass is the hook instead.
    """

    def __init__(self, *args, **kwargs):
        kwargs["kernel_manager_class"] = SandboxKernelManager
        kwargs["kernel_name"] = KERNEL_NAME
        super().__init__(*args, **kwargs)

    async def async_execute_cell(self, cell, cell_index, execution_count=None, store_history=True):
        group = getattr(self.km, "cgroup", None)
        if cell.cell_type != "code" or group is None or group.cpu_seconds() is None:
            return await super().async_execute_cell(cell, cell_index, execution_count, store_history)
        limit = self.km.limits.cell_seconds
        stopped = asyncio.Event()
        watchdog = asyncio.ensure_future(self._hold_to_cell_limit(group, limit, stopped))
        try:
            return await super().async_execute_cell(cell, cell_index, execution_count, store_history)
        finally:
            watchdog.cancel()
            if stopped.is_set():  # the kernel's KeyboardInterrupt becomes the timeout it is
                cell.outputs = [o for o in cell.outputs if not (
                    o.output_type == "error" and o.ename == "KeyboardInterrupt")]
                cell.outputs.append(cpu_timeout_output(limit))

    # nbclient binds ``execute_cell`` to its own coroutine when its class is made, and
    # nbconvert's preprocess_cell calls that name: without this, the override above never runs.
    execute_cell = run_sync(async_execute_cell)

    async def _hold_to_cell_limit(self, group, limit: int, stopped: asyncio.Event) -> None:
        """Interrupt the kernel once the running cell has used ``limit`` s of CPU time or
        waited ``limit`` s; stop the group if the cell goes on for as much again."""
        cpu_start, waited = group.cpu_seconds(), 0.0
        while True:
            await asyncio.sleep(cgroups.POLL_SECONDS)
            used = group.cpu_seconds()
            if used is None:
                return
            if not group.computing():
                waited += cgroups.POLL_SECONDS
            spent = max(used - cpu_start, waited)
            if spent >= 2 * limit and stopped.is_set():
                group.ignored_interrupt = True
                group.kill()
                return
            if spent >= limit and not stopped.is_set():
                stopped.set()
                await self.km.interrupt_kernel()
