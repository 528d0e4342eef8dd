"""The book's math renders in a real browser with no network: headless Chromium loads each
chapter from disk, MathJax (served by the build) typesets it, and no formula fails."""
import os
import shutil
import subprocess
import tempfile

import pytest

from autograder.notebooks import REPO

HTML = REPO / "_build" / "html"
CHAPTERS = sorted(p.stem for p in (REPO / "book").glob("ch*.md"))
CHROMIUM = shutil.which("chromium")


def rendered_dom(page) -> str:
    with tempfile.TemporaryDirectory() as profile:
        # No network: background services off, and every host name resolves nowhere.
        result = subprocess.run(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             "--host-resolver-rules=MAP * ~NOTFOUND", f"--user-data-dir={profile}",
             "--virtual-time-budget=15000", "--dump-dom", page.as_uri()],
            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout


@pytest.fixture(scope="module", autouse=True)
def browser():
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("CI must install Debian's chromium (see .ci/run)")
        pytest.skip("Debian's chromium is not installed here (CI installs it)")
    if not (HTML / "index.html").is_file():
        pytest.fail(f"no built book at {HTML}: run `make book` first")


@pytest.mark.slow
@pytest.mark.parametrize("chapter", CHAPTERS)
def test_every_formula_is_typeset_offline(chapter):
    page = HTML / "book" / f"{chapter}.html"
    source = page.read_text(encoding="utf-8")
    formulas = source.count('class="math')
    dom = rendered_dom(page)
    assert formulas > 5
    assert dom.count("<mjx-container") >= formulas, "MathJax did not typeset every formula"
    assert 'data-mml-node="merror"' not in dom.replace('g[data-mml-node="merror"]', ""), (
        "a formula failed to parse (MathJax shows it in red)")
