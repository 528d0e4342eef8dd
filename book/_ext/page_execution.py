"""Execute the book's pages that the execution cache lacks, several at a time, before Sphinx runs.

Sphinx reads pages one after another, and in ``cache`` mode myst-nb executes each page whose
outputs the cache does not hold as it reads it: on two cores one of them idles while the
slowest pages run. :func:`execute_uncached` runs those pages in parallel first and stores each
result in the cache under the key myst-nb computes for the page, so the build that follows
finds every page there. The key comes from the notebook the build reads: the page as
``code_inputs`` marks it (its imports' digest in the first code cell), read by myst-nb's MyST
reader. A page that fails here is not cached; the build executes it again and reports the
error as usual.
"""
from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path, PurePosixPath

from jupyter_cache import get_cache
from jupyter_cache.base import CacheBundleIn
from jupyter_cache.executors.utils import single_nb_execution
from myst_nb.core.read import is_myst_markdown_notebook, read_myst_markdown_notebook

import code_inputs


def prepared_notebook(page: Path, root: Path):
    """The notebook the build reads from ``page`` (a MyST page under ``root``), or None if the
    page is not a notebook."""
    text = page.read_text(encoding="utf-8")
    if not is_myst_markdown_notebook(text):
        return None
    files = code_inputs.page_inputs(text, page.parent, root)
    marked = code_inputs.with_inputs_digest(text, code_inputs.digest(files, root))
    return read_myst_markdown_notebook(marked, add_source_map=True, path=str(page))


def _execute(notebook, cwd: str, timeout: int):
    """Run ``notebook`` in a fresh kernel: (the executed notebook, seconds, error text or None)."""
    try:
        result = single_nb_execution(notebook, cwd=cwd, timeout=timeout, allow_errors=False)
    except Exception as error:  # e.g. a kernel that died: the build runs the page again and says why
        return notebook, 0.0, f"{type(error).__name__}: {error}"
    return result.nb, result.time, result.exc_string if result.err is not None else None


def execute_uncached(pages: list[Path], root: Path, cache_path: Path, timeout: int,
                     jobs: int | None = None, exclude: tuple[str, ...] = ()) -> dict[Path, float | str]:
    """Execute the notebook pages among ``pages`` that ``cache_path`` lacks, ``jobs`` at a time
    (default: the number of cores), each in its own folder as the build would, and cache the
    ones that succeed. Pages whose path relative to ``root`` matches a glob of ``exclude`` are
    left alone, as the book's ``execute.exclude_patterns``.

    Returns:
        {page: seconds it took, or the error's text} for each page that was executed.
    """
    cache = get_cache(str(cache_path))
    pending = {}
    for page in pages:
        if any(PurePosixPath(page.relative_to(root).as_posix()).match(glob) for glob in exclude):
            continue
        notebook = prepared_notebook(page, root)
        if notebook is None:
            continue
        try:
            cache.match_cache_notebook(notebook)
        except KeyError:
            pending[page] = notebook
    done: dict[Path, float | str] = {}
    if not pending:
        return done
    with ProcessPoolExecutor(max_workers=min(jobs or os.cpu_count() or 1, len(pending))) as pool:
        futures = {page: pool.submit(_execute, notebook, str(page.parent), timeout)
                   for page, notebook in pending.items()}
        for page, future in futures.items():
            executed, seconds, error = future.result()
            if error is not None:
                done[page] = error
                continue
            cache.cache_notebook_bundle(CacheBundleIn(executed, str(page), data={"execution_seconds": seconds}),
                                        check_validity=False, overwrite=True)
            done[page] = seconds
    return done

