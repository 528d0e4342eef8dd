"""The rendered book (``_build/html``, built by ``make book`` before the tests run).

It must hold the student form of every exercise notebook and nothing more: no line of a
solution region and no hidden test, in the pages, the search index or the downloadable
sources. It must also work offline: every script and stylesheet is served from the build.
"""
import re
from functools import lru_cache
from html import unescape

import nbformat
import pytest
from bs4 import BeautifulSoup

from autograder.notebooks import REPO, all_assignments
from tests.grading import secret_lines

HTML = REPO / "_build" / "html"
ASSIGNMENTS = all_assignments()
CHAPTER_PAGES = sorted((REPO / "book").glob("ch*.md"))
TEXT_SUFFIXES = {".html", ".js", ".txt", ".ipynb", ".md", ".json", ".inv"}


@pytest.fixture(scope="module", autouse=True)
def built_book():
    if not (HTML / "index.html").is_file():
        pytest.fail(f"no built book at {HTML}: run `make book` (or `make test`, which builds it first)")


@lru_cache(maxsize=1)
def published_text() -> str:
    """Everything a reader can fetch: page text without markup, and every other text file."""
    parts = []
    for path in sorted(HTML.rglob("*")):
        if path.suffix not in TEXT_SUFFIXES or not path.is_file():
            continue
        raw = path.read_text(encoding="utf-8", errors="replace")
        parts.append(raw)
        if path.suffix == ".html":
            parts.append(BeautifulSoup(raw, "html.parser").get_text("\n"))
        parts.append(unescape(raw).replace("\\n", "\n").replace('\\"', '"'))
    return "\n".join(parts)


@pytest.mark.slow
@pytest.mark.parametrize("assignment", ASSIGNMENTS, ids=lambda a: a.name)
def test_no_solution_code_or_hidden_test_is_published(assignment):
    text = published_text()
    for marker in ("BEGIN SOLUTION", "END SOLUTION", "BEGIN HIDDEN TESTS", "END HIDDEN TESTS"):
        assert marker not in text, f"{marker!r} reached the built book"
    # A later chapter may hand out an earlier chapter's answers as given code (chapter 4
    # gives chapter 1's episode loop): what a notebook shows openly is public.
    lines = secret_lines(assignment, published_by=ASSIGNMENTS)
    assert lines, "no secret lines found: the scan would prove nothing"
    leaked = [line for line in lines if line in text]
    assert not leaked, f"{assignment.name}: lines of the answer or hidden tests are in the book: {leaked[:5]}"


@pytest.mark.slow
@pytest.mark.parametrize("assignment", ASSIGNMENTS, ids=lambda a: a.name)
def test_exercise_page_offers_the_student_notebook_for_download(assignment):
    page = HTML / "book" / "exercises" / f"{assignment.name}.html"
    assert page.is_file(), f"no exercise page for {assignment.name}"
    download = HTML / "_sources" / "book" / "exercises" / f"{assignment.name}.ipynb"
    assert download.is_file()
    assert f"_sources/book/exercises/{assignment.name}.ipynb" in page.read_text(encoding="utf-8")
    student = nbformat.read(download, as_version=4)
    stubs = [c for c in student.cells if c.cell_type == "code" and "raise NotImplementedError()" in c.source]
    assert len(stubs) == len(assignment.exercises), "every exercise reaches the student as a stub"


def _pages():
    return sorted(HTML.rglob("*.html"))


@pytest.mark.slow
def test_every_script_and_stylesheet_is_served_by_the_book():
    for page in _pages():
        soup = BeautifulSoup(page.read_text(encoding="utf-8"), "html.parser")
        remote = [tag.get("src") or tag.get("href") for tag in soup.find_all(["script", "link"])
                  if re.match(r"^(https?:)?//", tag.get("src") or tag.get("href") or "")
                  and (tag.name == "script" or "stylesheet" in (tag.get("rel") or []))]
        assert not remote, f"{page.relative_to(HTML)} loads {remote} from the network"


@pytest.mark.slow
@pytest.mark.parametrize("page", [p.stem for p in CHAPTER_PAGES])
def test_chapter_math_is_rendered_by_the_local_mathjax(page):
    html = (HTML / "book" / f"{page}.html").read_text(encoding="utf-8")
    scripts = [tag.get("src", "") for tag in BeautifulSoup(html, "html.parser").find_all("script")]
    assert any(src.split("?")[0].endswith("_static/mathjax/tex-svg-full.js") for src in scripts), scripts
    assert (HTML / "_static" / "mathjax" / "tex-svg-full.js").stat().st_size > 1_000_000
    assert html.count('class="math') > 5, "the chapter's math did not reach the page"


@pytest.mark.slow
@pytest.mark.parametrize("page", [p.stem for p in CHAPTER_PAGES])
def test_chapter_figures_were_computed_and_published(page):
    soup = BeautifulSoup((HTML / "book" / f"{page}.html").read_text(encoding="utf-8"), "html.parser")
    images = [img["src"] for img in soup.find_all("img") if img.get("src", "").endswith(".png")]
    assert images, f"{page} shows no figure"
    for src in images:
        assert (HTML / "book" / src).resolve().is_file(), src


@pytest.mark.slow
def test_chinese_terms_stand_beside_the_english_and_in_the_glossary():
    glossary = BeautifulSoup((HTML / "book" / "glossary.html").read_text(encoding="utf-8"), "html.parser")
    terms = [dt.get_text(" ", strip=True) for dt in glossary.find_all("dt")]
    for english, chinese in (("policy", "策略"), ("reward", "奖励"), ("value function", "价值函数")):
        assert any(english in term.lower() and chinese in term for term in terms), (english, terms)
    intro = (HTML / "book" / "ch01_intro.html").read_text(encoding="utf-8")
    assert "策略" in intro and "glossary.html#term" in intro
