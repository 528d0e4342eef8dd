"""Turn what nbgrader did with one submission into its ``Result``: a status, a reason and notes,
in words."""
import json
import re
from pathlib import Path

from autograder.grading.limits import Limits
from autograder.grading.safe_files import UnsafeFile, read_regular
from autograder.grading.results import Result
from autograder.grading.status import GRADED
from autograder.markers import CUT_MARK

MAX_GRADED_NOTEBOOK_BYTES = 50 * 1000 ** 2  # the largest graded notebook the grader reads back

TIMEOUT_ENAME = "CellTimeoutError"
EXCEPTION_LINE = re.compile(r"^(\w+\.)*\w*(Error|Exception): \S")  # "ValueError: why", as Python prints it
LOG_PREFIX = re.compile(r"^\[[^\]]*\]\s*")  # "[AutogradeApp | ERROR] " of nbgrader's log lines
KERNEL_DIED = ("DeadKernelError", "Kernel died")


def _cell_name(cell, index: int) -> str:
    return cell.get("metadata", {}).get("nbgrader", {}).get("grade_id") or f"cell {index + 1}"


def _text(output: dict) -> str:
    text = output.get("text", "")
    return "".join(text) if isinstance(text, list) else text


def notes_from_notebook(path: Path, limits: Limits) -> list[str]:
    """Facts about a graded notebook: cells stopped at the time limit, outputs cut, exits."""
    try:
        notebook = json.loads(read_regular(path, MAX_GRADED_NOTEBOOK_BYTES, "the graded notebook"))
    except (UnsafeFile, ValueError):
        return []
    stopped, exited, cut, memory = [], [], [], []
    for index, cell in enumerate(notebook.get("cells", [])):
        for output in cell.get("outputs", []):
            if output.get("output_type") == "error" and output.get("ename") == TIMEOUT_ENAME:
                stopped.append(_cell_name(cell, index))
            elif output.get("output_type") == "error" and output.get("ename") == "SystemExit":
                exited.append(_cell_name(cell, index))
            elif output.get("output_type") == "error" and output.get("ename") == "MemoryError":
                memory.append(_cell_name(cell, index))
            elif output.get("output_type") == "stream" and CUT_MARK in _text(output):
                cut.append(_cell_name(cell, index))
    notes = []
    if stopped:
        notes.append(f"stopped at the {limits.cell_seconds} s time limit (of CPU time, or of "
                     f"waiting without computing): {', '.join(stopped)}")
    if exited:
        notes.append(f"called sys.exit(), which stops only that cell: {', '.join(exited)}")
    if memory:
        notes.append("ran out of memory (MemoryError: over the grading kernel's memory limit): "
                     f"{', '.join(memory)}")
    if cut:
        notes.append(f"output cut to its first characters: {', '.join(sorted(set(cut)))}")
    return notes


def reason_of_failure(error: str, log: str) -> str:
    """Why nbgrader could not grade a submission, from its error and log."""
    text = f"{error}\n{log}"
    if any(marker in text for marker in KERNEL_DIED):
        return ("kernel died: the Python process running the notebook ended during grading "
                "(os._exit(), a crash, or running out of memory)")
    if "CellTimeoutError" in text or "Timeout waiting for" in text:
        return IGNORED_INTERRUPT_REASON
    lines = [LOG_PREFIX.sub("", line).strip() for line in text.strip().splitlines() if line.strip()]
    causes = [line for line in lines if EXCEPTION_LINE.match(line)]
    lines = [line for line in lines if "see the above traceback" not in line.lower()]
    cause = causes[-1] if causes else (lines[-1] if lines else "")
    return f"nbgrader failed: {cause}" if cause else "nbgrader failed without saying why"


def _size(size: int) -> str:
    """Bytes in words: ``2 GiB``, ``1.5 GiB``, ``512 MiB``."""
    for unit, factor in (("GiB", 1024 ** 3), ("MiB", 1024 ** 2)):
        if size >= factor:
            return f"{size / factor:.1f}".removesuffix(".0") + f" {unit}"
    return f"{size} bytes"


def out_of_memory_reason(memory_limit: int) -> str:
    """Why a submission whose kernel went over its cgroup's ``memory_limit`` bytes was not graded."""
    return (f"ran out of memory: the kernel and the processes it started used more than the "
            f"{_size(memory_limit)} limit together, and were stopped")


def over_cpu_reason(limits: Limits) -> str:
    """Why a submission stopped at its CPU-time limit in all was not graded."""
    return (f"timed out: the notebook used more than {limits.submission_seconds} s of CPU time "
            "in all (its limit), so grading stopped")


IGNORED_INTERRUPT_REASON = ("timed out: a cell kept running after its time limit and ignored the "
                            "interrupt (e.g. a loop that catches KeyboardInterrupt), so grading "
                            "stopped")


def outcome_of(student: str, step, graded_notebook: Path, limits: Limits, kernels=(),
               notes=()) -> Result:
    """The ``Result`` of one nbgrader autograde step, with the inspection's ``notes`` first.

    ``kernels`` are the ``autograder.grading.sandbox.kernel.KernelReport`` of the kernels the step ran: one
    that went over its memory or CPU-time limit was stopped with everything it started, so the
    submission was not graded, whatever nbgrader made of the rest.
    """
    if any(kernel.out_of_memory for kernel in kernels):
        over = next(kernel for kernel in kernels if kernel.out_of_memory)
        return Result.not_graded(student, out_of_memory_reason(over.memory_limit), notes)
    if any(kernel.over_cpu for kernel in kernels):
        return Result.not_graded(student, over_cpu_reason(limits), notes)
    if any(kernel.ignored_interrupt for kernel in kernels):
        return Result.not_graded(student, IGNORED_INTERRUPT_REASON, notes)
    if not step.success:
        return Result.not_graded(student, reason_of_failure(step.error, step.log), notes)
    return Result(student, GRADED, notes=[*notes, *notes_from_notebook(graded_notebook, limits)],
                  graded_notebook=str(graded_notebook))
