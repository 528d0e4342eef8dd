"""What grading one submission came to: the record a worker sends, the recorder stores and the
summary shows (the status words are those of ``autograder.grading.status``)."""
import json
from dataclasses import asdict, dataclass, field

from autograder.grading.status import GRADED, NOT_GRADED


@dataclass
class Result:
    """One student's outcome for one assignment.

    ``grades`` is what nbgrader recorded in the worker's scratch gradebook (timestamp, and per
    notebook its late penalty, {grade id: [score, needs manual grade]} and comments);
    ``graded_notebook`` is the worker's graded notebook, which the recorder copies.
    """

    student: str
    status: str
    reason: str = ""
    notes: list = field(default_factory=list)
    grades: dict = field(default_factory=dict)
    graded_notebook: str | None = None
    seconds: float = 0.0

    @property
    def graded(self) -> bool:
        return self.status == GRADED

    @classmethod
    def not_graded(cls, student: str, reason: str, notes=()) -> "Result":
        """A submission that could not be graded, and why, in words."""
        return cls(student, NOT_GRADED, reason, list(notes))

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> "Result":
        return cls(**json.loads(text))


@dataclass(frozen=True)
class SummaryRow:
    """One line of a run's summary table."""

    student: str
    status: str
    score: float | None
    max_score: float | None
    detail: str  # the reason, or the notes of a graded submission
