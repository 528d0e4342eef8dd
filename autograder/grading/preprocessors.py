"""nbgrader preprocessors of this course, named in its configuration.

- ``SplitHiddenTests`` (before ``Execute``) runs the hidden part of each test cell as a cell
  of its own, right after the visible part, so that the grader knows which outputs the hidden
  part produced: a student's hook that prints the cell's code or its inputs does so in the
  hidden part's outputs, which feedback never shows.
- ``JudgeHiddenTests`` (after ``Execute``) puts each hidden part back into its test cell and
  runs the cell's hidden verdicts in the grader's process on what the hidden part reported
  (``autograder.grading.judging``), marking the cell failed when one fails.
- ``SaveAutoGradesByErrors`` grades a test cell by its errors only: nbgrader gives zero to any
  test cell that wrote to stderr, so a correct solution that prints a warning (its own, or one
  from numpy or gymnasium) would lose the points; and nbgrader reads a displayed number as
  partial credit, which in this course only student code could emit (the generator refuses a
  test cell that displays a value). Failures in this course are exceptions.
- ``LimitOutputSize`` caps each output by characters as well as lines: a submission that
  prints 100 MB on one line would otherwise be copied whole into the graded notebook.
- ``HideHiddenTests`` (feedback only) removes the hidden-test region from every cell, the
  source lines from error tracebacks, everything the hidden part of a test cell output (a
  failed hidden check becomes "hidden check 2 of this cell failed", never its expected value),
  and any output that quotes a line of a hidden test.
"""
import re
from pathlib import Path

import nbformat

from nbgrader import utils
from nbgrader.preprocessors import LimitOutput, NbGraderPreprocessor, SaveAutoGrades
from traitlets import Integer, Unicode

from autograder.grading import judging
from autograder.markers import CUT_MARK, HIDDEN_BEGIN, HIDDEN_END

ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _is_test(cell) -> bool:
    return utils.is_grade(cell) and not utils.is_solution(cell) and cell.cell_type == "code"


HIDDEN_PART_MIME = "application/x-rl-course-hidden-part"  # where a hidden part's outputs begin
_HIDDEN_OF = "rl_course_hidden_part_of"  # metadata of a split-off hidden part: its test's grade_id


def _hidden_region(source: str) -> tuple[str, str] | None:
    """(the visible lines, the hidden lines) of a test cell's source; None without a region."""
    if HIDDEN_BEGIN not in source:
        return None
    visible, hidden, inside = [], [], False
    for line in source.splitlines():
        if HIDDEN_BEGIN in line:
            inside = True
        elif HIDDEN_END in line:
            inside = False
        else:
            (hidden if inside else visible).append(line)
    return "\n".join(visible), "\n".join(hidden)


class SplitHiddenTests(NbGraderPreprocessor):
    """Before execution: the hidden part of each test cell becomes a cell of its own after it."""

    def preprocess(self, nb, resources):
        sources, cells = {}, []
        for cell in nb.cells:
            cells.append(cell)
            region = _hidden_region(cell.source) if _is_test(cell) else None
            if region is None:
                continue
            grade_id = cell.metadata.nbgrader.grade_id
            sources[grade_id] = cell.source
            cell.source = region[0]
            cells.append(nbformat.v4.new_code_cell(region[1], metadata={_HIDDEN_OF: grade_id}))
        nb.cells = cells
        resources["rl_course_test_sources"] = sources
        return nb, resources


def hidden_part_marker():
    """The output that separates a test cell's visible outputs from its hidden part's."""
    return nbformat.v4.new_output("display_data", data={
        HIDDEN_PART_MIME: "", "text/plain": "(the hidden tests of this cell ran from here)"})


class JudgeHiddenTests(NbGraderPreprocessor):
    """After execution: put each hidden part back into its test cell and run the cell's
    verdicts on the reports of the hidden part; a failing one adds an error output.

    Reports are removed from every cell (outside a hidden part they can only be forgeries).
    A test cell whose visible part failed keeps only the visible outputs: its hidden part
    (which ran all the same, as a cell of its own) changes nothing.
    """

    verdicts_dir = Unicode("", help="folder of the assignments' verdict files").tag(config=True)

    def preprocess(self, nb, resources):
        assignment = resources["nbgrader"]["assignment"]
        verdicts = judging.load(Path(self.verdicts_dir) / f"{assignment}.json")
        sources = resources.pop("rl_course_test_sources", {})
        cells = []
        for cell in nb.cells:
            hidden_of = cell.get("metadata", {}).get(_HIDDEN_OF)
            if hidden_of is not None:
                if cells and _is_test(cells[-1]) and cells[-1].metadata.nbgrader.grade_id == hidden_of:
                    self._judge(cells[-1], verdicts, cell.get("outputs", []))
                    cells[-1].source = sources.get(hidden_of, cells[-1].source)
                continue  # a hidden part never stays a cell of its own
            if _is_test(cell) and cell.metadata.nbgrader.grade_id not in sources:
                self._judge(cell, verdicts, None)  # not split: judged on all its outputs
            elif cell.cell_type == "code":
                cell.outputs = [o for o in cell.get("outputs", []) if not judging.is_report(o)]
            cells.append(cell)
        nb.cells = cells
        return nb, resources

    @staticmethod
    def _judge(cell, verdicts: dict, hidden_outputs) -> None:
        grade_id = cell.metadata.nbgrader.grade_id
        cell_verdicts = verdicts.get(grade_id)
        if not cell_verdicts:
            raise judging.JudgingError(f"no hidden verdicts for the test cell {grade_id}")
        visible = cell.get("outputs", [])
        failed = any(o.output_type == "error" for o in visible)
        if hidden_outputs is None:  # one cell: visible and hidden outputs together
            failures = judging.judge_verdicts(visible, cell_verdicts, failed)
            cell.outputs = [o for o in visible if not judging.is_report(o)]
        elif failed:
            cell.outputs = [o for o in visible if not judging.is_report(o)]
            return
        else:
            failures = judging.judge_verdicts(
                hidden_outputs, cell_verdicts, any(o.output_type == "error" for o in hidden_outputs))
            cell.outputs = ([o for o in visible if not judging.is_report(o)] + [hidden_part_marker()]
                            + [o for o in hidden_outputs if not judging.is_report(o)])
        cell.outputs += [judging.failure_output(message, key) for key, message in failures]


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
                    output.text = output.text[:self.max_chars] + f"\n... {cut} {CUT_MARK}\n"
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


def _is_marker(output) -> bool:
    return output.get("output_type") == "display_data" and HIDDEN_PART_MIME in output.get("data", {})


def _output_text(output) -> str:
    """Everything an output would show, as one text."""
    parts = [output.get("text", ""), output.get("ename", ""), output.get("evalue", "")]
    parts += [str(value) for value in output.get("data", {}).values()]
    parts += list(output.get("traceback", []))
    return "\n".join("".join(p) if isinstance(p, list) else str(p) for p in parts)


def _public_error(text: str):
    return nbformat.v4.new_output("error", ename="HiddenTest", evalue=text,
                                  traceback=[f"HiddenTest: {text}"])


def _error_name(output) -> str:
    """The exception's class name, as far as it is a plain name (student code chose it)."""
    name = str(output.get("ename", ""))
    return name if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.]{0,60}", name) else "an error"


def public_outputs(outputs, hidden_lines) -> list:
    """What feedback shows of a cell's outputs.

    Up to the hidden-part marker, the outputs as they are, except any that quotes a line of a
    hidden test; after it, only which hidden check failed, or that the hidden part stopped with
    an error (its name, not its message, which may describe the hidden input).
    """
    shown, hidden = [], False
    for output in outputs:
        if _is_marker(output):
            hidden = True
        elif not hidden:
            text = _output_text(output)
            if any(line in text for line in hidden_lines):
                shown.append(_public_error("an output was removed: it quoted a hidden test"))
            else:
                shown.append(output)
        elif output.get("output_type") == "error" and output.get("ename") == judging.HIDDEN_FAILURE:
            shown.append(_public_error(judging.public_failure(output)))
        elif output.get("output_type") == "error":
            shown.append(_public_error(f"the hidden tests of this cell stopped with "
                                       f"{_error_name(output)} raised in your code"))
    return shown


def _hidden_lines(nb, shortest: int = 12) -> set[str]:
    """The lines of the notebook's hidden tests that feedback must never show (long enough to
    be telling, and not also a line of a visible part)."""
    hidden, visible = set(), set()
    for cell in nb.cells:
        region = _hidden_region(cell.source) if cell.cell_type == "code" else None
        visible |= {line.strip() for line in (region[0] if region else cell.source).splitlines()}
        if region:
            hidden |= {line.strip() for line in region[1].splitlines() if len(line.strip()) >= shortest}
    return hidden - visible


class HideHiddenTests(NbGraderPreprocessor):
    """Feedback preprocessor: no hidden-test source, output or expected value anywhere."""

    def preprocess(self, nb, resources):
        self._lines = _hidden_lines(nb)
        return super().preprocess(nb, resources)

    def preprocess_cell(self, cell, resources, cell_index):
        cell.source = strip_hidden(cell.source)
        if cell.cell_type == "code":
            cell.outputs = public_outputs(cell.get("outputs", []), self._lines)
            for output in cell.outputs:
                if output.output_type == "error":
                    message = ANSI.sub("", f"{output.ename}: {output.evalue}")
                    output.traceback = [message]
        return cell, resources
