"""Every test cell's reference run uses at most a tenth of the cell's CPU-time limit, so that a
correct answer is never near the limit, however busy the grading machine is.

Each assignment's source notebook (reference answers, visible and hidden tests) runs in a
plain kernel; the kernel's CPU time (its own and that of the children it waited for, from
``/proc/<pid>/stat``) is read before and after every cell.
"""
import os
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from autograder.grading.limits import Limits
from autograder.authoring.notebooks import all_assignments, path_of

BUDGET = Limits().cell_seconds / 10  # CPU seconds
TICKS = os.sysconf("SC_CLK_TCK")


def _cpu_seconds(pid: int) -> float:
    """utime + stime + cutime + cstime of process ``pid``, in seconds."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return sum(int(value) for value in fields[11:15]) / TICKS


class _MeasuringClient(NotebookClient):
    """Runs a notebook and notes the kernel's CPU seconds of each cell."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.seconds = {}

    async def async_execute_cell(self, cell, cell_index, execution_count=None, store_history=True):
        pid = self.km.provisioner.process.pid
        before = _cpu_seconds(pid)
        try:
            return await super().async_execute_cell(cell, cell_index, execution_count, store_history)
        finally:
            grade_id = cell.get("metadata", {}).get("nbgrader", {}).get("grade_id", f"cell {cell_index}")
            self.seconds[grade_id] = _cpu_seconds(pid) - before


@pytest.mark.slow
@pytest.mark.parametrize("assignment", all_assignments(), ids=lambda a: a.name)
def test_the_reference_uses_at_most_a_tenth_of_each_cells_limit(assignment, tmp_path):
    notebook = nbformat.read(path_of(assignment), as_version=4)
    client = _MeasuringClient(notebook, timeout=600, kernel_name="python3",
                              resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [(c.metadata.get("nbgrader", {}).get("grade_id"), o.get("evalue"))
              for c in notebook.cells for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert errors == []
    tests = {t.grade_id for t in assignment.tests}
    over = {cell: round(seconds, 2) for cell, seconds in client.seconds.items()
            if cell in tests and seconds > BUDGET}
    assert over == {}, f"test cells over {BUDGET:g} s of CPU: {over}"
