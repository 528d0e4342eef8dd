"""How a hidden test hands what the student's code returned to the grader.

A hidden test never compares inside the grading kernel: everything in that kernel (builtins,
numpy, the check helpers, IPython itself) runs beside the student's code and may have been
changed by it. Instead the hidden test calls ``report(key, value)``, which publishes the value
as plain numbers in a display output of the test cell, and the grader, in its own process,
decodes it and runs the check against expected values that never enter the kernel.

A report is the JSON text of ``{"key": key, "value": {"dtype": ..., "shape": [...],
"data": [...]}}``; a value that is not an array of numbers travels as ``{"unreadable": repr}``
so that the grader's check can say what came back. Floats keep every digit (JSON's shortest
repr); NaN and infinities are written as JSON's ``NaN`` / ``Infinity`` extensions.
"""
import json

import numpy as np

MIME_TYPE = "application/x-rl-course-report"
MAX_CHARS = 1_000_000  # a report longer than this is refused by the grader
_KINDS = {"b": "bool", "i": "int64", "u": "int64", "f": "float64"}


class ReportError(ValueError):
    """A report the grader cannot read; the message says why, for the student."""


def encode(key: str, value) -> str:
    """The report text for ``value`` (anything that numpy turns into an array of numbers, or a
    torch tensor)."""
    try:
        array = np.asarray(_plain(value))
        kind = _KINDS[array.dtype.kind]
        payload = {"dtype": kind, "shape": list(array.shape),
                   "data": array.astype(kind).ravel().tolist()}
    except Exception:  # any object at all may come back from student code
        payload = {"unreadable": _describe(value)}
    return json.dumps({"key": key, "value": payload})


def _plain(value):
    """A torch tensor (anything with ``detach``, found without importing torch) as its detached
    CPU numpy values, so that a tensor that requires grad reports its numbers; else ``value``."""
    if hasattr(value, "detach") and hasattr(value, "cpu"):
        return value.detach().cpu().numpy()
    return value


def _describe(value) -> str:
    try:
        text = repr(value)
    except Exception:
        text = f"an object of type {type(value).__name__}"
    return text if len(text) <= 300 else text[:300] + " ..."


def report(key: str, value) -> None:
    """Publish ``value`` for the grader under ``key`` (in a hidden test cell)."""
    from IPython.display import publish_display_data
    publish_display_data({MIME_TYPE: encode(key, value)})


def decode(text) -> tuple[str, object]:
    """(key, value) of a report: value is a numpy array, or a string saying what it was.

    Raises ReportError for text that is not a well-formed report.
    """
    if not isinstance(text, str) or len(text) > MAX_CHARS:
        raise ReportError(f"a result larger than {MAX_CHARS} characters")
    try:
        report_ = json.loads(text)
        key, payload = report_["key"], report_["value"]
        if not isinstance(key, str) or not isinstance(payload, dict):
            raise TypeError("key or value of the wrong type")
        if set(payload) == {"unreadable"}:
            return key, str(payload["unreadable"])
        dtype, shape, data = payload["dtype"], payload["shape"], payload["data"]
        if dtype not in _KINDS.values() or not isinstance(data, list):
            raise TypeError(f"dtype {dtype!r}")
        array = np.array(data, dtype=dtype).reshape([int(n) for n in shape])
    except (ValueError, TypeError, KeyError, RecursionError, OverflowError) as error:
        raise ReportError(f"a malformed result ({type(error).__name__}: {error})") from None
    return key, array
