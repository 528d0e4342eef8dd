"""The sandbox of the grading kernel: student code runs confined, with a memory limit.

nbgrader's ``Execute`` (here :class:`SandboxedExecute`) starts each kernel through
:class:`SandboxKernelManager`, from the kernelspec ``rl-course-sandbox`` kept in
``<course>/.grading/kernels/``; its command is ``autograder.sandbox_launcher``, which sets the
memory limit and starts ``ipykernel`` inside bubblewrap.

What the student's code sees: the system, the Python installation and the venv (read-only),
the student package ``rlcourse`` (read-only), the submission's own folder (its working
directory, the one writable folder it shares with the grader), a small private ``/tmp`` and
the kernel's private connection folder. The rest of the repository (``solutions``,
``notebooks``, ``tests``, ``autograder``), the rest of the course directory (sources with
hidden tests, the gradebook, other students' files) and the user's home are not there at all.
There is no network: the kernel talks to nbgrader over ZeroMQ's ``ipc`` transport (Unix sockets
in the connection folder). When the kernel ends or its parent dies, its pid namespace ends, and
with it every process the student's code started.
"""
import json
import os
import shutil
import tempfile
from pathlib import Path

from jupyter_client.kernelspec import KernelSpecManager
from jupyter_client.manager import AsyncKernelManager
from nbgrader.preprocessors import Execute
from traitlets import Integer, Unicode, default

from autograder.sandbox_launcher import DEFAULT_MEMORY_LIMIT, SandboxError, check_available

KERNEL_NAME = "rl-course-sandbox"
__all__ = ["DEFAULT_MEMORY_LIMIT", "KERNEL_NAME", "SandboxError", "SandboxKernelManager",
           "SandboxedExecute", "install_kernelspec", "kernels_dir"]


def kernels_dir(course_root) -> Path:
    """Where a course keeps the sandbox's kernelspec."""
    return Path(course_root) / ".grading" / "kernels"


def kernelspec() -> dict:
    """The ``kernel.json`` of the sandboxed kernel (``python`` is the grader's own interpreter;
    the kernel manager fills in ``{memory_limit}``).

    Interrupts go as a message, on which the kernel signals itself: a SIGINT sent from outside
    to the kernel's process group would reach bwrap, which does not pass it on.
    """
    return {"argv": ["python", "-m", "autograder.sandbox_launcher", "--memory-limit",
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
    folder of the grader's that it may write besides the submission's; it is removed when the
    kernel is shut down.
    """

    memory_limit = Integer(DEFAULT_MEMORY_LIMIT, config=True,
                           help="Bytes of address space each process of the kernel may use.")
    kernels_dir = Unicode("", config=True, help="Folder holding the rl-course-sandbox kernelspec.")

    def __init__(self, **kwargs):
        kwargs["kernel_name"] = KERNEL_NAME
        super().__init__(**kwargs)
        self.transport = "ipc"
        self._private_dir = None

    @default("kernel_spec_manager")
    def _kernel_spec_manager_default(self) -> KernelSpecManager:
        if not self.kernels_dir:
            raise SandboxError("SandboxKernelManager.kernels_dir is not configured")
        install_kernelspec(self.kernels_dir)  # also for a course set up before the sandbox
        return KernelSpecManager(kernel_dirs=[self.kernels_dir])

    async def _async_pre_start_kernel(self, **kw):
        check_available()
        if self._private_dir is None:
            self._private_dir = tempfile.mkdtemp(prefix="rl-course-kernel-")
            self.connection_file = os.path.join(self._private_dir, "connection.json")
            self.ip = os.path.join(self._private_dir, "socket")
        return await super()._async_pre_start_kernel(**kw)

    def format_kernel_cmd(self, extra_arguments=None) -> list[str]:
        command = super().format_kernel_cmd(extra_arguments)
        return [part.replace("{memory_limit}", str(self.memory_limit)) for part in command]

    async def _async_cleanup_resources(self, restart: bool = False) -> None:
        await super()._async_cleanup_resources(restart=restart)
        if not restart and self._private_dir is not None:
            shutil.rmtree(self._private_dir, ignore_errors=True)
            self._private_dir = None


class SandboxedExecute(Execute):
    """nbgrader's ``Execute``, with every kernel started by :class:`SandboxKernelManager`.

    nbgrader's ``Execute`` passes its kernel manager class as an argument, which overrides
    ``Execute.kernel_manager_class`` in the configuration: this subclass is the hook instead.
    """

    def __init__(self, *args, **kwargs):
        kwargs["kernel_manager_class"] = SandboxKernelManager
        kwargs["kernel_name"] = KERNEL_NAME
        super().__init__(*args, **kwargs)
