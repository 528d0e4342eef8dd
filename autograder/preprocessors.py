"""nbgrader preprocessors of this course, named in its configuration.

- ``SaveAutoGradesIgnoringStderr`` grades a test cell by its errors only: nbgrader gives zero to
  any test cell that wrote to stderr, so a correct solution that prints a warning (its own, or
  one from numpy or gymnasium) would lose the points. Failures in this course are exceptions.
- ``LimitOutputSize`` caps each stream output by characters as well as lines: a submission that
  prints 100 MB on one line would otherwise be copied whole into the graded notebook.
- ``HideHiddenTests`` (feedback only) removes the hidden-test region from every cell and the
  source lines from error tracebacks, so feedback never shows a hidden test's code.
"""
import re

from nbgrader import utils
from nbgrader.preprocessors import LimitOutput, NbGraderPreprocessor, SaveAutoGrades
from traitlets import Integer

HIDDEN_BEGIN, HIDDEN_END = "### BEGIN HIDDEN TESTS", "### END HIDDEN TESTS"
ANSI = re.compile(r"\x1b\[[0-9;]*m")


def without_stderr(cell):
    """A copy of a code cell whose stderr stream outputs are dropped (for scoring only)."""
    copy = cell.copy()
    copy.outputs = [o for o in cell.get("outputs", [])
                    if not (o.output_type == "stream" and o.get("name") == "stderr")]
    return copy


class SaveAutoGradesIgnoringStderr(SaveAutoGrades):
    """nbgrader's SaveAutoGrades, scoring a test cell as if it had printed nothing on stderr."""

    def _add_score(self, cell, resources):
        if utils.is_grade(cell) and not utils.is_solution(cell) and cell.cell_type == "code":
            scored = without_stderr(cell)
            super()._add_score(scored, resources)
            return
        super()._add_score(cell, resources)


class LimitOutputSize(LimitOutput):
    """nbgrader's LimitOutput, also cutting each stream output to ``max_chars`` characters."""

    max_chars = Integer(100_000, help="maximum characters of one stream output").tag(config=True)

    def preprocess_cell(self, cell, resources, cell_index):
        if cell.cell_type == "code":
            for output in cell.outputs:
                if output.output_type == "stream" and len(output.text) > self.max_chars:
                    cut = len(output.text) - self.max_chars
                    output.text = output.text[:self.max_chars] + f"\n... {cut} more characters cut ...\n"
        return super().preprocess_cell(cell, resources, cell_index)


def strip_hidden(source: str) -> str:
    """``source`` without the lines from ``### BEGIN HIDDEN TESTS`` to ``### END HIDDEN TESTS``."""
    kept, hidden = [], False
    for line in source.splitlines():
        if HIDDEN_BEGIN in line:
            hidden = True
        elif HIDDEN_END in line:
            hidden = False
        elif not hidden:
            kept.append(line)
    return "\n".join(kept).rstrip()


class HideHiddenTests(NbGraderPreprocessor):
    """Feedback preprocessor: no hidden-test source in any cell or traceback."""

    def preprocess_cell(self, cell, resources, cell_index):
        cell.source = strip_hidden(cell.source)
        for output in cell.get("outputs", []):
            if output.output_type == "error":
                message = ANSI.sub("", f"{output.ename}: {output.evalue}")
                output.traceback = [message]
        return cell, resources
