"""The progress line and the closing summary table of a class grading run."""
import sys
import time


def _clock(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


class Progress:
    """done / failed / time left, on ``stream``: redrawn in place on a terminal, one line per
    finished submission otherwise (logs, CI)."""

    def __init__(self, total: int, workers: int, stream=None):
        self.total, self.workers = total, workers
        self.stream = stream or sys.stderr
        self.done = self.failed = 0
        self.start = time.monotonic()
        self.live = hasattr(self.stream, "isatty") and self.stream.isatty()

    def eta(self) -> float | None:
        finished = self.done + self.failed
        if not finished:
            return None
        return (time.monotonic() - self.start) / finished * (self.total - finished)

    def line(self, last: str = "") -> str:
        finished = self.done + self.failed
        width = 30
        filled = int(width * finished / self.total) if self.total else width
        eta = self.eta()
        left = "--:--:--" if eta is None else _clock(eta)
        bar = "#" * filled + "." * (width - filled)
        return (f"[{bar}] {finished}/{self.total} graded {self.done} failed {self.failed} "
                f"left {left}" + (f"  {last}" if last else ""))

    def update(self, student: str, ok: bool, status: str) -> None:
        if ok:
            self.done += 1
        else:
            self.failed += 1
        text = self.line(f"{student}: {status}")
        if self.live:
            self.stream.write("\r\x1b[K" + text[:200])
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.live:
            self.stream.write("\n")
            self.stream.flush()


def summary_table(rows: list, elapsed: float, skipped: int) -> str:
    """``autograder.grading.results.SummaryRow`` s -> a plain-text table with a tally."""
    header = ("student", "status", "score", "reason / notes")
    cells = [(r.student, r.status, "" if r.score is None else f"{r.score:g}/{r.max_score:g}", r.detail)
             for r in rows]
    widths = [max(len(header[i]), *(len(str(c[i])) for c in cells)) if cells else len(header[i])
              for i in range(3)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header[:3], widths)) + "  " + header[3]]
    lines.append("-" * (sum(widths) + 6 + len(header[3])))
    for row in cells:
        lines.append("  ".join(str(v).ljust(w) for v, w in zip(row[:3], widths)) + "  " + row[3])
    counts = {}
    for row in rows:
        counts[row.status] = counts.get(row.status, 0) + 1
    tally = ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))
    lines.append(f"{tally or 'nothing to grade'}; {skipped} unchanged since the last run "
                 f"(not graded again); {elapsed:.1f} s")
    return "\n".join(lines)
