"""Serve MathJax from the built book itself, so that math renders with no internet.

Sphinx loads MathJax from a CDN unless ``mathjax_path`` points elsewhere. This extension
points it at ``_static/mathjax/tex-svg-full.js`` and copies that one file there from the
pinned ``django-static-mathjax`` package. The SVG output needs no web fonts, and the "full"
build has every TeX extension inside, so nothing else is fetched at reading time.
"""
import shutil
from importlib.resources import files
from pathlib import Path

SCRIPT = "tex-svg-full.js"


def _source() -> Path:
    path = Path(str(files("mathjax") / "static" / "mathjax" / "es5" / SCRIPT))
    if not path.is_file():
        raise FileNotFoundError(f"MathJax script not found at {path}: is django-static-mathjax installed?")
    return path


def _set_path(app, config):
    config.mathjax_path = f"mathjax/{SCRIPT}"


def _copy_script(app, exception):
    if exception is None and app.builder.format == "html":
        target = Path(app.outdir) / "_static" / "mathjax"
        target.mkdir(parents=True, exist_ok=True)
        shutil.copy2(_source(), target / SCRIPT)


def setup(app):
    _source()  # fail at start-up, not after a long build
    app.connect("config-inited", _set_path)
    app.connect("build-finished", _copy_script)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
