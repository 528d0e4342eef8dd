"""The download button of a chapter page offers the executed notebook, never the ``.md`` source.

A chapter's MyST source imports the reference ``solutions`` package, which a reader does not
have, so downloading it gives a page that cannot run. sphinx-book-theme's download button
offers that source. This extension rewrites the button's menu after the theme has built it:
on a page written in MyST markdown it drops the source entry and, when the page was executed
(MyST-NB keeps the executed notebook in ``_build/jupyter_execute``), offers that notebook, with
its outputs, as ``.ipynb``. Pages written as notebooks (the exercise pages) keep their entry,
which is the notebook itself.
"""
from pathlib import Path

import nbformat
from jupyter_cache import get_cache

EXECUTED = "jupyter_execute"


def _outputs(notebook) -> int:
    return sum(len(cell.get("outputs", [])) for cell in notebook.cells if cell.cell_type == "code")


def _with_outputs(app, path: Path):
    """The executed notebook at ``path``, or None if it has no outputs to offer.

    When a page comes from the execution cache, MyST-NB writes the notebook without the
    cached outputs; they are merged back from the cache here.
    """
    notebook = nbformat.read(path, as_version=4)
    if _outputs(notebook) == 0:
        cache_path = Path(app.config["nb_execution_cache_path"] or Path(app.outdir).parent / ".jupyter_cache")
        if not cache_path.is_absolute():
            cache_path = Path(app.srcdir) / cache_path
        try:
            _, notebook = get_cache(cache_path).merge_match_into_notebook(notebook)
        except KeyError:  # not in the cache: nothing executed to offer
            return None
    return notebook if _outputs(notebook) else None


def _download_group(context):
    for button in context.get("header_buttons", []):
        if button.get("label") == "download-buttons":
            return button
    return None


def _rewrite(app, pagename, templatename, context, doctree):
    group = _download_group(context)
    if group is None or not str(context.get("sourcename", "")).endswith((".md", ".md.txt")):
        return
    buttons = [b for b in group["buttons"] if b.get("label") != "download-source-button"]
    executed = Path(app.outdir).parent / EXECUTED / f"{pagename}.ipynb"
    notebook = _with_outputs(app, executed) if executed.is_file() else None
    if notebook is not None:
        target = Path(app.outdir) / "_sources" / f"{pagename}.ipynb"
        target.parent.mkdir(parents=True, exist_ok=True)
        nbformat.write(notebook, target)
        buttons.insert(0, {
            "type": "link",
            "url": f"{context['pathto']('_sources', 1)}/{pagename}.ipynb",
            "text": ".ipynb",
            "icon": "fas fa-code",
            "tooltip": "Download this page as an executed notebook",
            "label": "download-notebook-button",
        })
    group["buttons"] = buttons


def setup(app):
    # After sphinx-book-theme's add_header_buttons (priority 501).
    app.connect("html-page-context", _rewrite, priority=502)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
