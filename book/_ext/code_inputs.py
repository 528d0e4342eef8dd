"""Execute a book page again when the code it imports changes, not only when its own code does.

The execution cache (jupyter-cache) keys a page by the code of its cells, and Sphinx reads a
page again only when its file changes; so an edit in ``solutions/`` or ``rlcourse/`` alone
would leave the page's figures and numbers as they were. For every MyST notebook page this
extension

1. finds the repository modules its code imports, directly or through other repository
   modules (read with ``ast``: nothing is imported or run), and ``requirements.lock``;
2. notes each of those files as a Sphinx dependency of the page, so that the page is read
   again when one of them changes;
3. writes a digest of their contents into the metadata of the page's first code cell, as
   ``code_inputs``. The cache hashes that metadata with the code, so a changed input is a new
   key and the page executes; an unchanged one finds its cached outputs (a file that was only
   touched costs a re-read, not an execution).

Pages whose inputs did not change still come from the cache: the build stays incremental.
"""
from __future__ import annotations

import ast
import hashlib
from pathlib import Path

from myst_nb.core.read import is_myst_markdown_notebook, read_myst_markdown_notebook

KEY = "code_inputs"
ALWAYS = ("requirements.lock",)  # the pinned packages: new versions can change every number


def _module_file(name: str, roots: list[Path]) -> Path | None:
    """The source file of module ``name`` ("a.b") under one of ``roots``, if it is one of ours."""
    parts = name.split(".")
    for root in roots:
        base = root.joinpath(*parts)
        for candidate in (base.with_suffix(".py"), base / "__init__.py"):
            if candidate.is_file():
                return candidate.resolve()
    return None


def _imported_names(tree: ast.AST, package: str) -> set[str]:
    """Every module an ``import`` anywhere in ``tree`` may load, parents included.

    ``package`` is the package relative imports start from ("" for a page). For ``from m
    import n``, ``m.n`` is listed too: it is loaded if ``n`` is a submodule.
    """
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1] if package else []
                base = ".".join(anchor + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            targets = [base] + [f"{base}.{alias.name}" if base else alias.name
                                for alias in node.names if alias.name != "*"]
        else:
            continue
        for target in targets:
            parts = target.split(".")
            names.update(".".join(parts[:i]) for i in range(1, len(parts) + 1) if parts[0])
    return names


def _package_of(path: Path, roots: list[Path]) -> str:
    """The package that relative imports in ``path`` (a module found under ``roots``) start from."""
    for root in roots:
        if path.is_relative_to(root.resolve()):
            parts = path.relative_to(root.resolve()).with_suffix("").parts
            return ".".join(parts[:-1])  # a package's __init__ and its modules: the package itself
    raise ValueError(f"{path} is under none of {roots}")


def imported_files(code: str, roots: list[Path]) -> set[Path]:
    """The files under ``roots`` that ``code`` imports, directly or through one another."""
    found: set[Path] = set()
    pending = [(code, "")]
    while pending:
        source, package = pending.pop()
        try:
            tree = ast.parse(source)
        except SyntaxError:  # the page or module fails when it runs; nothing to follow here
            continue
        for name in _imported_names(tree, package):
            path = _module_file(name, roots)
            if path is not None and path not in found:
                found.add(path)
                pending.append((path.read_text(encoding="utf-8"), _package_of(path, roots)))
    return found


def page_code(text: str) -> str:
    """The code cells of a MyST notebook page, IPython magics and shell lines left out."""
    cells = [cell.source for cell in read_myst_markdown_notebook(text).cells if cell.cell_type == "code"]
    return "\n".join(line for cell in cells for line in cell.splitlines()
                     if not line.lstrip().startswith(("%", "!")))


def digest(files, root: Path) -> str:
    """sha256 over the files' paths (relative to ``root``) and contents, in a fixed order."""
    h = hashlib.sha256()
    for path in sorted(Path(f).resolve() for f in files):
        h.update(str(path.relative_to(root.resolve())).encode() + b"\0" + path.read_bytes() + b"\0")
    return "sha256-" + h.hexdigest()


def page_inputs(text: str, page_dir: Path, root: Path) -> set[Path]:
    """Every file a page's execution depends on besides the page: its imports and ``ALWAYS``."""
    files = imported_files(page_code(text), [page_dir, root])
    return files | {(root / name).resolve() for name in ALWAYS if (root / name).is_file()}


def with_inputs_digest(text: str, value: str) -> str:
    """``text`` with ``code_inputs: value`` in the metadata of its first code cell."""
    notebook = read_myst_markdown_notebook(text, add_source_map=True)
    first = next((i for i, cell in enumerate(notebook.cells) if cell.cell_type == "code"), None)
    if first is None:
        return text
    lines = text.splitlines(keepends=True)
    options_line = notebook.metadata["source_map"][first]  # the line after the opening fence
    if options_line < len(lines) and lines[options_line].strip() == "---":  # a YAML option block
        lines.insert(options_line + 1, f"{KEY}: {value}\n")
    else:
        lines.insert(options_line, f":{KEY}: {value}\n")
    marked = "".join(lines)
    if read_myst_markdown_notebook(marked).cells[first].metadata.get(KEY) != value:
        raise RuntimeError(f"could not mark the first code cell with its inputs' digest ({KEY})")
    return marked


def _mark_page(app, docname, source):
    path = Path(app.env.doc2path(docname))
    if path.suffix != ".md" or not is_myst_markdown_notebook(source[0]):
        return
    root = Path(app.srcdir)
    files = page_inputs(source[0], path.parent, root)
    for file in files:
        app.env.note_dependency(str(file))
    source[0] = with_inputs_digest(source[0], digest(files, root))


def setup(app):
    app.connect("source-read", _mark_page)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
