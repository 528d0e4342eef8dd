"""The book's execution cache sees a page's inputs: the code it imports (book/_ext/code_inputs.py).

A page executes again when a module it imports, directly or through other modules of ours,
changes; a page whose code and imports did not change comes from the cache.
"""
import importlib.util
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
EXT = REPO / "book" / "_ext"
_spec = importlib.util.spec_from_file_location("code_inputs", EXT / "code_inputs.py")
code_inputs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(code_inputs)


def _inputs(page: Path, root: Path) -> set[str]:
    files = code_inputs.page_inputs(page.read_text(encoding="utf-8"), page.parent, root)
    return {str(f.relative_to(root.resolve())) for f in files}


def test_the_book_loads_the_extension():
    config = yaml.safe_load((REPO / "_config.yml").read_text(encoding="utf-8"))
    assert config["execute"]["execute_notebooks"] == "cache"
    assert config["sphinx"]["local_extensions"]["code_inputs"] == "book/_ext"


def test_imports_are_followed_through_our_modules_only(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    for name, text in {"__init__.py": "", "a.py": "from .b import base\nimport numpy\n",
                       "b.py": "def base():\n    from .sub import deep\n", "c.py": "",
                       "unused.py": "", "sub/__init__.py": "", "sub/deep.py": "from .. import c\n"}.items():
        (pkg / name).write_text(text)
    found = code_inputs.imported_files("import os\nfrom pkg import a, missing\n", [tmp_path])
    assert {str(f.relative_to(tmp_path)) for f in found} == {
        "pkg/__init__.py", "pkg/a.py", "pkg/b.py", "pkg/sub/__init__.py", "pkg/sub/deep.py", "pkg/c.py"}


def test_each_page_depends_on_the_modules_it_uses():
    book = REPO / "book"
    ch01, ch04 = _inputs(book / "ch01_intro.md", REPO), _inputs(book / "ch04_td.md", REPO)
    assert {"solutions/intro.py", "rlcourse/envs/random_walk.py", "requirements.lock"} <= ch01
    assert {"solutions/mc_td.py", "solutions/td_control.py", "rlcourse/envs/windy_gridworld.py",
            "rlcourse/envs/max_bias.py"} <= ch04
    assert "solutions/td_control.py" not in ch01  # chapter 1 uses no later chapter's code


def test_a_changed_function_changes_the_digest_of_the_pages_that_use_it_only(tmp_path):
    # A temporary copy of the pages and the code they import; the real tree is never changed.
    copy = tmp_path / "repo"
    for part in ("book", "solutions", "rlcourse"):
        shutil.copytree(REPO / part, copy / part, ignore=shutil.ignore_patterns("__pycache__", "exercises"))
    shutil.copy2(REPO / "requirements.lock", copy)
    pages = sorted((copy / "book").glob("ch0[1-4]_*.md"))

    def digests():
        return {page.name: code_inputs.digest(code_inputs.page_inputs(page.read_text(), page.parent, copy), copy)
                for page in pages}
    before = digests()
    intro = copy / "solutions" / "intro.py"
    source = intro.read_text()
    assert "def discounted_returns(" in source
    intro.write_text(source.replace("def discounted_returns(", "def _unused():\n    pass\n\n\ndef discounted_returns(", 1))
    after = digests()
    changed = {name for name in before if before[name] != after[name]}
    assert changed == {"ch01_intro.md", "ch04_td.md"}  # ch04 imports solutions.intro through td_control


def test_the_digest_lands_in_the_first_code_cell_in_either_option_form():
    for options in (":tags: [hide-input]\n", "---\ntags: [hide-input]\n---\n", ""):
        page = f"---\nkernelspec:\n  name: python3\n---\n# T\n\n```{{code-cell}} ipython3\n{options}x = 1\n```\n"
        marked = code_inputs.with_inputs_digest(page, "sha256-00")
        cells = code_inputs.read_myst_markdown_notebook(marked).cells
        assert cells[1].metadata[code_inputs.KEY] == "sha256-00" and cells[1].source == "x = 1"
        assert cells[1].metadata.get("tags", ["hide-input"]) == ["hide-input"]


def _mini_book(tmp_path: Path, pages: dict[str, str]) -> Path:
    """A Sphinx project with myst-nb's execution cache and ``code_inputs``, with ``pages``
    ({name: code of its one cell}; "index" lists the others) and a package ``pkg`` (modules a,
    b, unrelated)."""
    src = tmp_path / "src"
    (src / "pkg").mkdir(parents=True)
    (src / "conf.py").write_text(textwrap.dedent(f"""\
        import sys
        sys.path.insert(0, {str(EXT)!r})
        extensions = ["myst_nb", "code_inputs"]
        exclude_patterns = ["_build"]
        nb_execution_mode = "cache"
        nb_execution_cache_path = {str(tmp_path / "cache")!r}
        nb_execution_raise_on_error = True
        """))
    header = textwrap.dedent("""\
        ---
        jupytext:
          text_representation:
            format_name: myst
        kernelspec:
          display_name: Python 3
          language: python
          name: python3
        ---
        # Page {name}

        ```{{code-cell}} ipython3
        """)
    for name, code in pages.items():
        (src / f"{name}.md").write_text(header.format(name=name) + code.rstrip("\n") + "\n```\n")
    others = [name for name in pages if name != "index"]
    if others:
        with (src / "index.md").open("a") as index:
            index.write("\n```{toctree}\n" + "\n".join(others) + "\n```\n")
    (src / "pkg" / "__init__.py").write_text("")
    (src / "pkg" / "a.py").write_text("from .b import base\n\n\ndef value():\n    return base() + 1\n")
    (src / "pkg" / "b.py").write_text("def base():\n    return 1\n")
    (src / "pkg" / "unrelated.py").write_text("X = 1\n")
    return src


def _counted(runs: Path, name: str) -> str:
    """A page's code that appends a line to ``runs`` each time it executes and prints a value."""
    return textwrap.dedent(f"""\
        from pkg import a

        with open({str(runs)!r}, "a") as log:
            log.write("{name}\\n")
        print("value", a.value())
        """)


def _sphinx_build(src: Path, tmp_path: Path) -> None:
    result = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-W", "-q",
                             "-d", str(tmp_path / "doctrees"), str(src), str(tmp_path / "html")],
                            capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.mark.slow
def test_a_page_executes_again_when_an_imported_function_changes_and_only_then(tmp_path):
    """Real Sphinx builds with the execution cache, on a one-page book that counts its executions."""
    runs = tmp_path / "runs.txt"
    src = _mini_book(tmp_path, {"index": _counted(runs, "index")})

    def build() -> tuple[int, str]:
        _sphinx_build(src, tmp_path)
        executions = len(runs.read_text().splitlines()) if runs.exists() else 0
        return executions, (tmp_path / "html" / "index.html").read_text(encoding="utf-8")

    executions, html = build()
    assert executions == 1 and "value 2" in html
    assert build()[0] == 1, "nothing changed, yet the page executed again"
    (src / "pkg" / "unrelated.py").write_text("X = 2\n")
    assert build()[0] == 1, "a module the page does not import changed, yet the page executed again"
    (src / "pkg" / "b.py").write_text("def base():\n    return 41\n")
    executions, html = build()
    assert executions == 2 and "value 42" in html, "an imported function changed, yet the page kept its outputs"
    later = os.stat(src / "pkg" / "b.py").st_mtime + 5
    os.utime(src / "pkg" / "b.py", (later, later))  # touched, not changed: read again, not executed
    assert build()[0] == 2


@pytest.mark.slow
def test_pages_executed_beforehand_come_from_the_cache_in_the_build(tmp_path, monkeypatch):
    """tools/build_book.py runs the uncached pages in parallel first: the build must find each of
    them under the key it computes itself, and execute none again."""
    monkeypatch.syspath_prepend(str(EXT))  # as tools/build_book.py imports it
    page_execution = importlib.import_module("page_execution")
    runs = tmp_path / "runs.txt"
    src = _mini_book(tmp_path, {"index": _counted(runs, "index"), "other": _counted(runs, "other"),
                                "fails": "raise RuntimeError('page error')"})
    pages = [src / "index.md", src / "other.md", src / "fails.md"]
    assert page_execution.execute_uncached(pages, src, tmp_path / "cache", timeout=60,
                                           exclude=("*.md",)) == {}  # as execute.exclude_patterns
    done = page_execution.execute_uncached(pages, src, tmp_path / "cache", timeout=60, jobs=2)
    assert set(done) == set(pages) and isinstance(done[src / "other.md"], float)
    assert "page error" in done[src / "fails.md"]
    assert sorted(runs.read_text().split()) == ["index", "other"]
    assert page_execution.execute_uncached(pages[:2], src, tmp_path / "cache", timeout=60) == {}
    (src / "fails.md").write_text((src / "fails.md").read_text().replace("raise RuntimeError('page error')", "print('fixed')"))
    _sphinx_build(src, tmp_path)
    assert sorted(runs.read_text().split()) == ["index", "other"], "the build executed a page again"
    assert "value 2" in (tmp_path / "html" / "other.html").read_text(encoding="utf-8")
    assert "fixed" in (tmp_path / "html" / "fails.html").read_text(encoding="utf-8")
