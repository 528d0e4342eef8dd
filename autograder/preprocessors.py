"""nbgrader preprocessors of this course, named in its configuration.

- ``JudgeHiddenTests`` runs each test cell's hidden verdicts in the grader's process on what
  the cell reported (``autograder.judging``), and marks the cell failed when one fails.
- ``SaveAutoGradesByErrors`` grades a test cell by its errors only: nbgrader gives zero to any
  test cell that wrote to stderr, so a correct solution that prints a warning (its own, or one
  from numpy or gymnasium) would lose the points; and nbgrader reads a displayed number as
  partial credit, which in this course only student code could emit (the generator refuses a
  test cell that displays a value). Failures in this course are exceptions.
- ``LimitOutputSize`` caps each output by characters as well as lines: a submission that
  prints 100 MB on one line would otherwise be copied whole into the graded notebook.
- ``HideHiddenTests`` (feedback only) removes the hidden-test region from every cell and the
  source lines from error tracebacks, so feedback never shows a hidden test's code.
"""
import re
from pathlib import Path

from nbgrader import utils
from nbgrader.preprocessors import LimitOutput, NbGraderPreprocessor, SaveAutoGrades
from traitlets import Integer, Unicode

from autograder import judging

HIDDEN_BEGIN, HIDDEN_END = "### BEGIN HIDDEN TESTS", "### END HIDDEN TESTS"
ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _is_test(cell) -> bool:
    return utils.is_grade(cell) and not utils.is_solution(cell) and cell.cell_type == "code"


class JudgeHiddenTests(NbGraderPreprocessor):
    """Run every test cell's verdicts on its reports; a failing one adds an error output.

    Reports are removed from every cell (in other cells they can only be forgeries).
    """

    verdicts_dir = Unicode("", help="folder of the assignments' verdict files").tag(config=True)

    def preprocess(self, nb, resources):
        assignment = resources["nbgrader"]["assignment"]
        self._verdicts = judging.load(Path(self.verdicts_dir) / f"{assignment}.json")
        return super().preprocess(nb, resources)

    def preprocess_cell(self, cell, resources, cell_index):
        if cell.cell_type != "code":
            return cell, resources
        outputs = cell.get("outputs", [])
        if _is_test(cell):
            verdicts = self._verdicts.get(cell.metadata.nbgrader.grade_id)
            if not verdicts:
                raise judging.JudgingError(f"no hidden verdicts for the test cell "
                                           f"{cell.metadata.nbgrader.grade_id}")
            failed = any(o.output_type == "error" for o in outputs)
            failures = judging.judge(outputs, verdicts, failed)
        else:
            failures = []
        cell.outputs = [o for o in outputs if not judging.is_report(o)]
        cell.outputs += [judging.failure_output(message) for message in failures]
        return cell, resources


def scored_copy(cell):
    """A copy of a test cell with only the outputs that decide its score: not stderr streams,
    and not displayed results (student code's only way to fake partial credit)."""
    copy = cell.copy()
    copy.outputs = [o for o in cell.get("outputs", [])
                    if not (o.output_type == "stream" and o.get("name") == "stderr")
                    and o.output_type != "execute_result"]
    return copy


class SaveAutoGradesByErrors(SaveAutoGrades):
    """nbgrader's SaveAutoGrades, scoring a test cell by its errors alone."""

    def _add_score(self, cell, resources):
        super()._add_score(scored_copy(cell) if _is_test(cell) else cell, resources)


class LimitOutputSize(LimitOutput):
    """nbgrader's LimitOutput, also cutting each stream output to ``max_chars`` characters."""

    max_chars = Integer(100_000, help="maximum characters of one stream output").tag(config=True)

    def preprocess_cell(self, cell, resources, cell_index):
        if cell.cell_type == "code":
            for output in cell.outputs:
                if output.output_type == "stream" and len(output.text) > self.max_chars:
                    cut = len(output.text) - self.max_chars
                    output.text = output.text[:self.max_chars] + f"\n... {cut} more characters cut ...\n"
                elif "data" in output:
                    size = sum(len(str(v)) for v in output.data.values())
                    if size > self.max_chars:
                        output.data = {"text/plain": f"... a displayed output of {size} characters cut ..."}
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
