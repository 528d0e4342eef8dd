"""The sandbox of the grading kernel: student code runs confined, with a memory limit.

nbgrader's ``Execute`` (here ``kernel.SandboxedExecute``) starts each kernel through
``kernel.SandboxKernelManager``, from the kernelspec ``rl-course-sandbox`` kept in
``<course>/.grading/kernels/``; its command is ``autograder.grading.sandbox.launcher``, which joins the
kernel's control group, sets the per-process memory limit and starts ``ipykernel`` inside
bubblewrap.

Memory: the kernel and every process it starts share one limit, enforced by a control group
per kernel (``autograder.grading.sandbox.cgroups``); when they go over it, all of them are stopped and the
kernel's ``kernel.KernelReport`` says so (the grading worker reads it with
``kernel.take_kernel_reports``). Each process on its own also has the limit as its address space
(``RLIMIT_AS``), so one huge allocation is a ``MemoryError`` in the student's cell. On a machine
where cgroups cannot be used (no permission, read-only), kernels get ``RLIMIT_AS`` alone, and
the process says so once on stderr.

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

# This package imports nothing: the launcher, run once per kernel, is one of its modules, and
# the kernel manager's imports (nbgrader, nbformat, jupyter_client) take seconds to load.


def __getattr__(name: str):
    """``autograder.grading.sandbox.SandboxedExecute`` as course configurations written before
    the kernel manager had a module of its own name it."""
    if name in ("SandboxedExecute", "SandboxKernelManager"):
        from autograder.grading.sandbox import kernel
        return getattr(kernel, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
