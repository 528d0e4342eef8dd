"""Planted bugs and alternative answers for the chapter 5 exercises."""
import inspect
import textwrap

from solutions import dqn


def _source(function) -> str:
    return textwrap.dedent(inspect.getsource(function))


def _edit(function, old: str, new: str) -> dict:
    """{function name: its reference source with ``old`` replaced by ``new`` (exactly once)}."""
    source = _source(function)
    if source.count(old) != 1:
        raise ValueError(f"{function.__name__}: the planted edit {old!r} matches {source.count(old)} times")
    return {function.__name__: source.replace(old, new)}


BUGS = {
    "buffer_writes_at_size": (
        {"store_transition_circular"},
        _edit(dqn.store_transition, "slot = buffer.position", "slot = min(buffer.size, buffer.capacity - 1)")),
}

ALTERNATIVES = {}
