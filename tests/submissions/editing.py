"""How a planted bug or an alternative is made from the reference: its source with one edit."""
import inspect
import textwrap


def source_of(function) -> str:
    """The function's source, dedented."""
    return textwrap.dedent(inspect.getsource(function))


def edit(function, old: str, new: str) -> dict:
    """{function name: its reference source with ``old`` replaced by ``new`` (exactly once)}."""
    source = source_of(function)
    if source.count(old) != 1:
        raise ValueError(f"{function.__name__}: the planted edit {old!r} matches {source.count(old)} times")
    return {function.__name__: source.replace(old, new)}
