"""Reading what grading produced, and writing what the grader keeps, without trusting a path.

A file that student code could have touched is read only if it is a regular file at that very
path (no symbolic link followed, no pipe or socket opened for reading, which could block),
and only up to a size limit; the grader's own copies are written as new files in folders it
made itself.
"""
import os
import shutil
import stat
from pathlib import Path


class UnsafeFile(ValueError):
    """A file that the grader will not read; the message says why, in words."""


def _size(size: int) -> str:
    """Bytes in words: ``20 MB``, ``1.5 GB``, ``512 bytes`` (decimal units, as file managers say)."""
    for unit, factor in (("GB", 10 ** 9), ("MB", 10 ** 6), ("kB", 10 ** 3)):
        if size >= factor:
            return f"{size / factor:.1f}".removesuffix(".0") + f" {unit}"
    return f"{size} bytes"


def read_regular(path, max_bytes: int, what: str = "the file") -> bytes:
    """The bytes of the regular file ``path``, refusing links, other kinds and big files.

    Raises UnsafeFile (``what`` names the file in the message) for a symbolic link, a folder,
    a pipe, a socket or a device, a file larger than ``max_bytes``, or one that cannot be read.
    """
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as error:
        if os.path.islink(path):
            raise UnsafeFile(f"{what} is a symbolic link, which the grader does not follow") from None
        raise UnsafeFile(f"cannot read {what}: {error.strerror}") from None
    try:
        info = os.fstat(descriptor)
        if not stat.S_ISREG(info.st_mode):
            raise UnsafeFile(f"{what} is not a regular file")
        if info.st_size > max_bytes:
            raise UnsafeFile(f"{what} is larger than {_size(max_bytes)} "
                             f"({_size(info.st_size)})")
        with os.fdopen(os.dup(descriptor), "rb") as handle:
            content = handle.read(max_bytes + 1)
    finally:
        os.close(descriptor)
    if len(content) > max_bytes:  # grew while being read
        raise UnsafeFile(f"{what} is larger than {_size(max_bytes)}")
    return content


def read_member(archive, name: str, max_bytes: int, what: str) -> bytes:
    """One member of an open ``zipfile.ZipFile``, unpacking at most ``max_bytes`` of it, so a
    zip bomb costs no more memory than the limit."""
    if archive.getinfo(name).file_size > max_bytes:
        raise UnsafeFile(f"{what} is larger than {_size(max_bytes)} "
                         f"({_size(archive.getinfo(name).file_size)} unpacked)")
    with archive.open(name) as handle:
        content = handle.read(max_bytes + 1)
    if len(content) > max_bytes:  # the declared size lied
        raise UnsafeFile(f"{what} is larger than {_size(max_bytes)} unpacked")
    return content


def replace_folder_with_file(folder, name: str, content: bytes) -> Path:
    """Make ``folder`` hold exactly one new file, ``name`` with ``content``; its path.

    The file is written into a staging folder made for it, then the staging folder replaces
    ``folder`` (what was there, links included, is removed without being followed).
    """
    folder = Path(folder)
    staging = folder.with_name(f".{folder.name}.incoming")
    remove(staging)
    staging.mkdir(parents=True)
    target = staging / name
    descriptor = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
    with os.fdopen(descriptor, "wb") as handle:
        handle.write(content)
    remove(folder)
    staging.rename(folder)
    return folder / name


def remove(path: Path) -> None:
    """Remove a file, a link (not its target) or a folder tree, if there is one."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.is_symlink() or path.exists():  # a file, a link, a pipe, a socket
        path.unlink()
