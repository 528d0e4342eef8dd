"""Cut Noto Sans CJK SC down to the Chinese characters the book uses: small web fonts.

    python tools/subset_cjk_font.py           # rewrite book/_static/fonts/*.woff from Debian's fonts-noto-cjk
    python tools/subset_cjk_font.py --check   # list characters the pages use that the committed fonts lack

A reader without a CJK font (common on Linux) would see boxes for the Chinese terms, so the
book ships a subset of a free CJK font as a web font (``book/_static/cjk.css``). Only this
script needs the Debian package (``apt-get install fonts-noto-cjk``): the subsets are committed,
and ``--check`` (also run by ``tests/test_cjk_font.py``) needs nothing but fontTools. Re-run it
after a page gains a Chinese character; it writes the same files for the same pages.
"""
import argparse
import re
import sys
from pathlib import Path

from fontTools import subset
from fontTools.ttLib import TTFont

REPO = Path(__file__).resolve().parent.parent
PAGES = "book/**/*.md"
FONTS = REPO / "book" / "_static" / "fonts"
SOURCE_DIR = Path("/usr/share/fonts/opentype/noto")  # Debian's fonts-noto-cjk
FAMILY = "Noto Sans CJK SC"  # the Simplified Chinese face of each collection
# weight -> (collection in SOURCE_DIR, subset written to FONTS)
FACES = {"Regular": ("NotoSansCJK-Regular.ttc", "NotoSansCJKsc-Regular-subset.woff"),
         "Bold": ("NotoSansCJK-Bold.ttc", "NotoSansCJKsc-Bold-subset.woff")}
# The code points the web font is used for: CJK radicals to CJK unified ideographs (with CJK
# punctuation, kana and extension A), compatibility ideographs, full-width forms. The same
# ranges are the unicode-range of book/_static/cjk.css.
CJK_RANGES = ((0x2E80, 0x9FFF), (0xF900, 0xFAFF), (0xFF00, 0xFFEF))
CJK = re.compile("[" + "".join(f"{chr(lo)}-{chr(hi)}" for lo, hi in CJK_RANGES) + "]")


def used_characters(repo: Path = REPO) -> dict[str, list[str]]:
    """Every CJK character of the book's pages: {character: [pages that use it]}, sorted."""
    used: dict[str, list[str]] = {}
    for page in sorted(repo.glob(PAGES)):
        for character in sorted(set(CJK.findall(page.read_text(encoding="utf-8")))):
            used.setdefault(character, []).append(str(page.relative_to(repo)))
    return dict(sorted(used.items()))


def font_characters(path: Path) -> set[str]:
    """The characters a font file maps to a glyph."""
    with TTFont(path, lazy=True) as font:
        return {chr(code) for code in font.getBestCmap()}


def missing(repo: Path = REPO) -> dict[str, dict[str, list[str]]]:
    """{subset file: {character: pages}} for every page character a committed subset lacks."""
    used = used_characters(repo)
    gaps = {}
    for _, name in FACES.values():
        path = repo / "book" / "_static" / "fonts" / name
        have = font_characters(path) if path.is_file() else set()
        lacking = {c: pages for c, pages in used.items() if c not in have}
        if lacking:
            gaps[name] = lacking
    return gaps


def _face_index(collection: Path) -> int:
    """Index of FAMILY in a font collection."""
    from fontTools.ttLib import TTCollection
    with TTCollection(collection, lazy=True) as fonts:
        for index, font in enumerate(fonts.fonts):
            if font["name"].getDebugName(1) == FAMILY:
                return index
    raise SystemExit(f"{collection} holds no {FAMILY!r} face")


def write_subset(collection: Path, characters: str, target: Path) -> int:
    """Write the WOFF subset of FAMILY in ``collection`` holding ``characters``; its size in bytes."""
    font = TTFont(collection, fontNumber=_face_index(collection), lazy=False, recalcTimestamp=False)
    options = subset.Options()
    options.hinting = False  # the CFF hints do little at screen sizes and cost a third of the file
    options.name_languages = ["*"]
    options.flavor = "woff"  # zlib: WOFF2 would need brotli, which the course environment lacks
    subsetter = subset.Subsetter(options)
    subsetter.populate(text=characters)
    subsetter.subset(font)
    target.parent.mkdir(parents=True, exist_ok=True)
    font.flavor = options.flavor
    font.save(target)
    return target.stat().st_size


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="only report characters that the committed subsets lack")
    parser.add_argument("--source-dir", type=Path, default=SOURCE_DIR,
                        help=f"folder of the Noto CJK collections (default {SOURCE_DIR})")
    args = parser.parse_args(argv)
    if args.check:
        gaps = missing()
        for name, lacking in gaps.items():
            for character, pages in lacking.items():
                print(f"{name} lacks {character} (U+{ord(character):04X}), used in {', '.join(pages)}")
        return 1 if gaps else 0
    characters = "".join(used_characters())
    for weight, (collection, name) in FACES.items():
        source = args.source_dir / collection
        if not source.is_file():
            raise SystemExit(f"no {source}: install Debian's fonts-noto-cjk (only needed to re-cut)")
        size = write_subset(source, characters, FONTS / name)
        print(f"{FONTS / name}: {len(characters)} characters, {size / 1024:.1f} KiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
