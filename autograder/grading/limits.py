"""Every limit that grading one submission is held to, in one place.

``rl-course-grade setup`` writes them into the course's ``nbgrader_config.py`` (section
``GradingLimits``); every command reads them back from there, and ``grade`` may override the
two time limits for one run. Time limits count, on the kernel's cgroup, CPU time and time
spent waiting without computing (a ``sleep``, a blocked read), so that they mean the same on
an idle and on a busy machine. Wall-clock ceilings, ``wall_factor`` times the limits, only stop
what those cannot see (a grading process that hangs); a cell of the reference uses at most a
tenth of its CPU limit, so even a machine ten times oversubscribed grades it in time.
"""
import json
from dataclasses import asdict, dataclass, fields, replace

GIB, MB = 1024 ** 3, 1000 ** 2


@dataclass(frozen=True)
class Limits:
    """Limits of grading one submission (seconds of CPU time, bytes, counts)."""

    cell_seconds: int = 60  # CPU time one cell may use (the kernel and all it starts)
    submission_seconds: int = 900  # CPU time of the whole notebook
    memory_bytes: int = 2 * GIB  # memory of the kernel and all it starts, together
    tasks: int = 1024  # processes and threads of the kernel and all it starts
    output_chars: int = 100_000  # characters of one output kept in the graded notebook
    notebook_bytes: int = 20 * MB  # a submitted notebook (a zip's member: unpacked)
    wall_factor: int = 10  # a cell's wall-clock ceiling = wall_factor x cell_seconds

    SECTION = "GradingLimits"

    def __post_init__(self):
        for field in fields(self):
            value = getattr(self, field.name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"grading limit {field.name} must be a whole number of at "
                                 f"least 1, not {value!r}")

    @property
    def cell_wall_seconds(self) -> int:
        return self.cell_seconds * self.wall_factor

    @property
    def iopub_wall_seconds(self) -> int:
        """How long the outputs of a finished cell may take to arrive (100 MB of print on a
        busy machine take a while); a kernel still busy after that ignored an interrupt."""
        return max(1, self.cell_wall_seconds // 2)

    @property
    def submission_wall_seconds(self) -> int:
        return self.submission_seconds * self.wall_factor

    def config(self) -> dict:
        """The ``GradingLimits`` section of a course's nbgrader configuration."""
        return asdict(self)

    @classmethod
    def from_config(cls, section: dict) -> "Limits":
        """Limits from a configuration section; missing ones keep their defaults."""
        known = {field.name for field in fields(cls)}
        return cls(**{name: int(value) for name, value in dict(section).items() if name in known})

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> "Limits":
        return cls(**json.loads(text))

    def but(self, **changes) -> "Limits":
        """These limits with ``changes`` (None values ignored)."""
        return replace(self, **{name: value for name, value in changes.items() if value is not None})
