"""The book builds without a warning, renders from local files, and every page
shows what its notebook computed, without a warning, an error or stderr.

Under the README's test command the notebooks have already been executed by
nbmake in the staged copy named by FLEXEXO_BOOK_STAGE, and the book is built
from it with execution off. Run alone, this test stages and executes itself.
FLEXEXO_BOOK_HTML may name a book already built (its html folder, with
jupyter_execute beside it, e.g. _build/html) to check instead: that tries the
checks on it but does not test the build.

The browser test needs Debian's chromium and chromium-driver; without them it
is skipped, and fails instead when FLEXEXO_REQUIRE_BROWSER=1 (as in CI).
"""
import os
import subprocess
import sys
import unicodedata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def built_book(tmp_path_factory, load_module):
    if os.environ.get("FLEXEXO_BOOK_HTML"):
        return Path(os.environ["FLEXEXO_BOOK_HTML"]).resolve()
    stage = os.environ.get("FLEXEXO_BOOK_STAGE")
    if stage:
        root = Path(stage)
    else:
        root = tmp_path_factory.mktemp("book")
        load_module("scripts/stage_book.py").main(str(root))
        cfg = root / "_config.yml"
        cfg.write_text(cfg.read_text().replace('execute_notebooks: "off"', "execute_notebooks: force"))
    jb = Path(sys.executable).with_name("jupyter-book")
    proc = subprocess.run([str(jb), "build", str(root), "--builder", "html", "-W", "-n",
                           "--keep-going"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    return root / "_build" / "html"


def _toc_files():
    """Every file of ``_toc.yml`` (root and chapters), as listed there."""
    import yaml

    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    files = [toc["root"]]
    for part in toc.get("parts", []):
        files += [ch["file"] for ch in part["chapters"]]
    return files


def test_book_builds_every_chapter(built_book):
    files = _toc_files()
    # The table of contents itself is checked against the files on disk: nothing left out.
    on_disk = {f"notebooks/{p.stem}" for p in (ROOT / "notebooks").glob("*.ipynb")}
    assert on_disk <= set(files), sorted(on_disk - set(files))
    for page in files:
        assert (built_book / f"{page}.html").exists(), page


def test_book_passes_the_static_checks(built_book, load_module):
    """Scripts and math are local; no page shows stderr, a traceback or a warning;
    no page lacks the figures its notebook draws; no page but the API reference shows a
    claim id or bookkeeping, or a table symbol its page does not explain; every glued
    value shows as glued and nothing on its page contradicts it (scripts/check_book.py)."""
    problems = load_module("scripts/check_book.py").check(str(built_book))
    assert problems == [], "\n".join(problems)


def test_api_reference_lists_every_public_name(built_book):
    """Every name in the ``__all__`` of each module on the API page is in the built inventory."""
    import importlib
    import re

    from sphinx.util.inventory import InventoryFile

    with open(built_book / "objects.inv", "rb") as f:
        inv = InventoryFile.load(f, "", lambda base, uri: uri)
    documented = {name for entries in inv.values() for name in entries}
    api = (ROOT / "book" / "api.md").read_text()
    modules = re.findall(r"automodule:: (flexexo[\w.]*)", api)  # every module, at any depth
    assert len(modules) >= 40
    def attr(dotted, name):
        try:
            return getattr(importlib.import_module(dotted), name, None)
        except ImportError:  # a class path such as flexexo.control.pid.PID
            return None

    missing = []
    for mod in modules:
        m = importlib.import_module(mod)
        for name in getattr(m, "__all__", []):
            # a name re-exported from another module counts where it is documented
            elsewhere = [d for d in documented if d.endswith(f".{name}") and d.startswith("flexexo.")
                         and attr(d.rsplit(".", 1)[0], name) is getattr(m, name)]
            if f"{mod}.{name}" not in documented and not elsewhere:
                missing.append(f"{mod}.{name}")
    assert not missing, f"not in the API reference: {missing}"
    assert "py:function" in inv and "flexexo.sim.simulation.simulate" in inv["py:function"]


def test_executed_chapters_carry_outputs(built_book):
    html = (built_book / "notebooks" / "02_codegen.html").read_text()
    assert "identical to the committed file: True" in html


def test_every_page_in_a_headless_browser(built_book, load_module):
    """Open every page from disk (file://) in headless Chromium with networking off.

    Per page: math typesets (each math element holds MathJax's mjx-container,
    no mjx-merror); every <img> has loaded; the page shows as many output
    figures as its executed notebook drew for it (its image outputs plus the
    glued images the page references); nothing is logged to the console at the
    SEVERE level; at 1280 px nothing but code is wider than the column; every
    verdict cell has its verdict's class and one colour on every page. The landing page (book/intro.html, where index.html redirects)
    has an element #verdict-matrix whose links resolve to pages and anchors of
    the book. See scripts/check_book.py, browse()."""
    check_book = load_module("scripts/check_book.py")
    why = check_book.browser_missing()
    if why:
        if os.environ.get("FLEXEXO_REQUIRE_BROWSER") == "1":
            pytest.fail(f"FLEXEXO_REQUIRE_BROWSER=1, but {why}")
        pytest.skip(why)
    timings = {}
    problems = check_book.browse(built_book, landing="book/intro.html", timings=timings)
    pages = {p.relative_to(built_book).as_posix() for p in check_book.pages_of(built_book)}
    assert set(timings) == pages, "not every page was opened"
    slowest = max(timings, key=timings.get)
    assert problems == [], "\n".join(problems) + (
        f"\n({len(timings)} pages in {sum(timings.values()):.1f} s; slowest {slowest}, "
        f"{timings[slowest]:.1f} s)")


def test_the_report_prints_to_one_pdf_linked_from_the_landing_page(built_book, tmp_path, load_module):
    """scripts/report_pdf.py prints the report's chapters from the built pages and merges them:
    one bookmark per chapter, in order, each on its own page run, the text of each chapter
    extractable (its title on the page it starts), math typeset (no raw TeX left)."""
    report_pdf = load_module("scripts/report_pdf.py")
    check_book = load_module("scripts/check_book.py")
    html = (built_book / "book" / "intro.html").read_text()
    assert f'href="../{report_pdf.NAME}"' in html
    if report_pdf.chromium() is None:
        if os.environ.get("FLEXEXO_REQUIRE_BROWSER") == "1":
            pytest.fail("FLEXEXO_REQUIRE_BROWSER=1, but there is no Chromium to print the report")
        pytest.skip(check_book.browser_missing() or "no Chromium")
    from pypdf import PdfReader

    path = report_pdf.build(built_book)
    assert path == built_book / report_pdf.NAME
    reader = PdfReader(str(path))
    titles = [o.title for o in reader.outline]
    assert titles == [t for _, t in report_pdf.PAGES]
    starts = [reader.get_destination_page_number(o) for o in reader.outline]
    assert starts == sorted(starts) and len(set(starts)) == len(starts) and starts[0] == 0
    for (page, title), first in zip(report_pdf.PAGES, starts):
        text = unicodedata.normalize("NFKC", reader.pages[first].extract_text())  # ligatures
        heading = title.split(":")[0] if page != "book/intro.html" else "flexexo"
        assert heading in text, (page, text[:300])
    every = "\n".join(p.extract_text() for p in reader.pages)
    assert "\\frac" not in every and "\\dot" not in every  # MathJax typeset before printing
