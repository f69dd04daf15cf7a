"""scripts/check_book.py on tiny synthetic books: each check fails on a bad page
and passes on a good one.

A synthetic book is a folder laid out like Jupyter Book's output:
``_build/html/<doc>.html`` for the pages, ``_build/html/_sources/<doc>.ipynb``
marking the pages made from notebooks, ``_build/jupyter_execute/<doc>.ipynb``
(and ``.glue.json``) for the executed notebooks. The browser tests need Debian's
``chromium`` and ``chromium-driver``; without them they skip, or fail when
FLEXEXO_REQUIRE_BROWSER=1.
"""
import hashlib
import http.server
import json
import os
import struct
import threading
import zlib
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def cb(load_module):
    """scripts/check_book.py, the checker under test."""
    return load_module("scripts/check_book.py")


def _png(width=3, height=2) -> bytes:
    """A valid RGB PNG, grey."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    raw = b"".join(b"\x00" + b"\x80" * (3 * width) for _ in range(height))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


PNG = _png()
PNG_NAME = hashlib.sha256(PNG).hexdigest() + ".png"   # how myst-nb names an output image
PNG_B64 = __import__("base64").b64encode(PNG).decode()


# ------------------------------------------------------------------ notebook builders

def md(text):
    return {"cell_type": "markdown", "metadata": {}, "source": text}


def code(*outputs, tags=()):
    return {"cell_type": "code", "metadata": {"tags": list(tags)}, "execution_count": 1,
            "source": "pass", "outputs": list(outputs)}


def image(mime="image/png", extra=None):
    data = {mime: PNG_B64, "text/plain": "<Figure>"}
    data.update(extra or {})
    return {"output_type": "display_data", "metadata": {}, "data": data}


def stream(text, name="stdout"):
    return {"output_type": "stream", "name": name, "text": text}


def glued(name, display=False, mime="image/png"):
    """A ``myst_nb.glue`` output as an executed (nbmake) notebook holds it."""
    prefix = "" if display else "application/papermill.record/"
    return {"output_type": "display_data",
            "metadata": {"scrapbook": {"name": name, "mime_prefix": prefix}},
            "data": {prefix + mime: PNG_B64, prefix + "text/plain": "<Figure>"}}


def notebook(*cells):
    return {"nbformat": 4, "nbformat_minor": 5, "metadata": {}, "cells": list(cells)}


# ------------------------------------------------------------------ HTML builders

def page(body, head="", depth=1):
    up = "../" * depth
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>t</title>{head}'
            f'</head><body><main id="main-content"><article class="bd-article">{body}</article>'
            f'</main><script src="{up}_static/page.js"></script></body></html>\n')


def img_html(depth=1, name=PNG_NAME):
    return (f'<div class="cell_output docutils container"><img alt="x" src="{"../" * depth}'
            f'_images/{name}" /></div>')


def output_html(kind, text):
    return (f'<div class="cell_output docutils container"><div class="output {kind} '
            f'highlight-myst-ansi notranslate"><div class="highlight"><pre><span></span>{text}'
            '</pre></div></div></div>')


MATH_PAGE = page('<p><span class="math notranslate nohighlight">\\(x^2\\)</span></p>',
                 head='<script defer="defer" src="_static/mathjax/tex-chtml.js"></script>', depth=0)


def make_book(tmp_path, pages, notebooks=(), glue=(), math_page=True):
    """Write a synthetic built book; return its html folder."""
    html = tmp_path / "_build" / "html"
    execd = tmp_path / "_build" / "jupyter_execute"
    files = dict(pages)
    if math_page:
        files.setdefault("math.html", MATH_PAGE)
        files.setdefault("_static/mathjax/tex-chtml.js", "/* stand-in */\n")
    files.setdefault("_static/page.js", "/* the theme */\n")
    for rel, text in files.items():
        path = html / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    (html / "_images").mkdir(parents=True, exist_ok=True)
    (html / "_images" / PNG_NAME).write_bytes(PNG)
    for doc, nb in dict(notebooks).items():
        for where in (execd / f"{doc}.ipynb", html / "_sources" / f"{doc}.ipynb"):
            where.parent.mkdir(parents=True, exist_ok=True)
            where.write_text(json.dumps(nb), encoding="utf-8")
    for doc, data in dict(glue).items():
        (execd / f"{doc}.glue.json").write_text(json.dumps(data), encoding="utf-8")
    return html


def glue_json(**keys):
    """myst-nb's <doc>.glue.json: key -> output (prefix already stripped)."""
    return {k: {"output_type": "display_data", "metadata": {"scrapbook": {"name": k}},
                "data": {mime: PNG_B64 if mime.startswith("image/") else "x", "text/plain": "x"}}
            for k, mime in keys.items()}


# ------------------------------------------------------------------ expected_figures

@pytest.mark.parametrize("cells, want", [
    ([code(image())], 1),
    ([code(image(), image()), code(image("image/svg+xml"))], 3),
    ([code(image(extra={"text/html": "<table></table>"}))], 0),   # html outranks png
    ([code(image(), tags=["remove-output"])], 0),
    ([code(image(), tags=["remove-cell"])], 0),
    ([code(image(), tags=["hide-output"])], 1),                      # hidden, still on the page
    ([code(stream("no figure\n"))], 0),
    ([code(glued("f")), md("text only")], 0),                        # glued, never shown
    ([code(glued("f")), md("```{glue:figure} f\n:name: fig-f\n\nCaption.\n```")], 1),
    ([code(glued("f")), md(":::{glue:figure} f\nCaption.\n:::")], 1),
    ([code(glued("f")), md("inline {glue}`f` and {glue:any}`f`")], 2),
    ([code(glued("f")), md("the number {glue:text}`f`")], 0),
    ([code(glued("f", display=True)), md("```{glue:figure} f\n```")], 2),  # shown twice
    ([code(glued("t", mime="text/plain")), md("```{glue:figure} t\n```")], 0),
])
def test_expected_figures_counts_what_the_page_shows(tmp_path, cells, want, cb):
    html = make_book(tmp_path, {}, {"notebooks/a": notebook(*cells)})
    assert cb.expected_figures(html, "notebooks/a") == want


def test_expected_figures_reads_glue_json_and_other_notebooks(tmp_path, cb):
    html = make_book(
        tmp_path, {},
        {"notebooks/a": notebook(md("```{glue:figure} fig\n```")),
         "notebooks/b": notebook(md("```{glue:figure} ../notebooks/a.ipynb::fig\n```\n"
                                    "```{glue:figure} a.ipynb::num\n```"))},
        glue={"notebooks/a": glue_json(fig="image/png", num="text/plain")})
    assert cb.expected_figures(html, "notebooks/a") == 1
    assert cb.expected_figures(html, "notebooks/b") == 1
    src = html / "_sources" / "book" / "intro.md"
    src.parent.mkdir(parents=True, exist_ok=True)
    src.write_text("# Intro\n\n```{glue:figure} ../notebooks/a.ipynb::fig\n```\n")
    assert cb.expected_figures(html, "book/intro") == 1     # a Markdown page
    assert cb.expected_figures(html, "genindex") == 0


# ------------------------------------------------------------------ static checks

GOOD_NB = notebook(md("# A"), code(image()), code(glued("fig")), md("```{glue:figure} fig\n```"))
GOOD_PAGE = page("<h1>A</h1>" + img_html() + f'<figure><img src="../_images/{PNG_NAME}" /></figure>'
                 + output_html("stream", "all fine\nWarnings: none\n")
                 + "<p>numpy raises a RuntimeWarning: in prose that is no output.</p>")


def test_a_good_book_passes(tmp_path, cb):
    html = make_book(tmp_path, {"notebooks/a.html": GOOD_PAGE}, {"notebooks/a": GOOD_NB})
    assert cb.check(str(html)) == []


@pytest.mark.parametrize("body, problem", [
    (output_html("stderr", "/x/_methods.py:188: RuntimeWarning: invalid value encountered\n"
                 "  x = um.subtract(arr)\n"),
     "notebooks/a.html: shows stderr output: RuntimeWarning: invalid value encountered"),
    (output_html("stderr", "progress 10%\n"), "notebooks/a.html: shows stderr output: progress 10%"),
    (output_html("traceback", "ValueError                Traceback (most recent call last)\n"),
     "notebooks/a.html: shows a traceback: ValueError Traceback (most recent call last)"),
    (output_html("stream", "Traceback (most recent call last):\n  File x\nKeyError: 1\n"),
     "notebooks/a.html: shows a traceback in an output"),
    (output_html("stream", "/x/y.py:3: UserWarning: careful here\n"),
     "notebooks/a.html: shows a warning: UserWarning: careful here"),
    ('<div class="cell_output docutils container"><div class="output text_html">'
     "<p>Warning: the fit did not converge</p></div></div>",
     "notebooks/a.html: shows a warning: Warning: the fit did not converge"),
])
def test_a_page_showing_stderr_a_traceback_or_a_warning_fails(tmp_path, body, problem, cb):
    html = make_book(tmp_path, {"notebooks/a.html": GOOD_PAGE.replace("<h1>A</h1>", body)},
                     {"notebooks/a": GOOD_NB})
    assert cb.check(str(html)) == [problem]


def test_a_page_without_the_figure_its_notebook_draws_fails(tmp_path, cb):
    nb = notebook(md("# A"), code(image()))
    html = make_book(tmp_path, {"notebooks/a.html": page("<h1>A</h1>")}, {"notebooks/a": nb})
    assert cb.check(str(html)) == [
        "notebooks/a.html: has no <img> although its notebook draws 1 figure for it"]
    (html / "notebooks" / "a.html").write_text(page("<h1>A</h1>" + img_html()))
    assert cb.check(str(html)) == []


def test_a_page_without_the_glued_figure_it_references_fails(tmp_path, cb):
    refers = notebook(md("```{glue:figure} fig\n```"))
    html = make_book(tmp_path, {"notebooks/a.html": page("<h1>A</h1>")}, {"notebooks/a": refers},
                     glue={"notebooks/a": glue_json(fig="image/png")})
    assert cb.check(str(html)) == [
        "notebooks/a.html: has no <img> although its notebook draws 1 figure for it"]
    # glued but shown on no page (or on another one): nothing expected here
    quiet = notebook(md("no figure here"), code(glued("fig")))
    html = make_book(tmp_path / "q", {"notebooks/a.html": page("<h1>A</h1>")}, {"notebooks/a": quiet})
    assert cb.check(str(html)) == []


def test_a_notebook_page_without_its_executed_notebook_fails(tmp_path, cb):
    html = make_book(tmp_path, {"notebooks/a.html": GOOD_PAGE}, {"notebooks/a": GOOD_NB})
    (tmp_path / "_build" / "jupyter_execute" / "notebooks" / "a.ipynb").unlink()
    [problem] = cb.check(str(html))
    assert problem.startswith("notebooks/a.html: its executed notebook") and "missing" in problem


def test_the_earlier_checks_still_hold(tmp_path, cb):
    html = make_book(tmp_path, {"notebooks/a.html": GOOD_PAGE.replace(
        "<h1>A</h1>", '<script src="https://cdn.example/x.js"></script>'
                      "\n| --- | --- |\n")}, {"notebooks/a": GOOD_NB}, math_page=False)
    assert cb.check(str(html)) == [
        "notebooks/a.html: loads https://cdn.example/x.js from the network",
        "notebooks/a.html: a Markdown table was left unrendered",
        "no page renders math with the local MathJax"]


# ------------------------------------------------------------------ browser checks

def need_browser(cb):
    why = cb.browser_missing()
    if why:
        if os.environ.get("FLEXEXO_REQUIRE_BROWSER") == "1":
            pytest.fail(f"FLEXEXO_REQUIRE_BROWSER=1, but {why}")
        pytest.skip(why)


def _mathjax_uri():
    try:
        dist = distribution("sphinx-mathjax-offline")
    except PackageNotFoundError:
        return None
    for f in dist.files or []:
        if str(f).endswith("static/mathjax/tex-chtml.js"):
            return Path(dist.locate_file(f)).resolve().as_uri()
    return None


def mathjax_head():
    uri = _mathjax_uri()
    if uri is None:
        pytest.skip("sphinx-mathjax-offline's MathJax not found")
    return ('<script>window.MathJax = {"options": {"processHtmlClass": "math"}}</script>'
            f'<script defer="defer" src="{uri}"></script>')


INDEX = '<meta http-equiv="Refresh" content="0; url=book/intro.html" />\n'
SECTION_A = '<section id="sec-one"><h1>A</h1>' + img_html() + "</section>"
NB_A = notebook(md("# A"), code(image()))


def landing(links):
    anchors = " ".join(f'<a class="reference internal" href="{h}">{h}</a>' for h in links)
    return page(f'<h1 id="top">Intro</h1><div id="verdict-matrix"><table><tr><td>{anchors}'
                "</td></tr></table></div>")


def test_the_browser_passes_a_good_book(tmp_path, cb):
    need_browser(cb)
    head = mathjax_head()
    math = ('<p><span class="math notranslate nohighlight">\\(x^2 + \\dot q\\)</span></p>'
            '<div class="math notranslate nohighlight">\\[\\begin{aligned} a &= b\\\\ c &= d'
            '\\end{aligned}\\]</div>')
    html = make_book(tmp_path, {
        "index.html": INDEX,
        "book/intro.html": landing(["../notebooks/a.html", "../notebooks/a.html#sec-one", "#top"]),
        "notebooks/a.html": page(SECTION_A),
        "notebooks/m.html": page(math, head=head),
    }, {"notebooks/a": NB_A, "notebooks/m": notebook(md("$x$"))}, math_page=False)
    timings = {}
    assert cb.browse(html, landing="book/intro.html", timings=timings) == []
    assert set(timings) == {"index.html", "book/intro.html", "notebooks/a.html", "notebooks/m.html"}


@pytest.fixture
def loopback_png():
    """A server on this machine that serves a PNG, to show the browser is offline."""
    hits = []

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            hits.append(self.path)
            self.send_response(200)
            self.send_header("Content-Type", "image/png")
            self.end_headers()
            self.wfile.write(PNG)

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/x.png", hits
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)


def test_the_browser_fails_each_bad_page(tmp_path, loopback_png, cb):
    need_browser(cb)
    head = mathjax_head()
    url, hits = loopback_png
    pages = {
        "index.html": INDEX,
        "book/intro.html": page("<h1>Intro</h1><p>no matrix</p>"),
        "notebooks/a.html": page(SECTION_A),
        "notebooks/missing_image.html": page(img_html(name="0" * 64 + ".png")),
        "notebooks/console.html": page('<p>x</p><script>console.error("boom")</script>'),
        "notebooks/throws.html": page('<p>x</p><script>throw new Error("kaboom")</script>'),
        "notebooks/network.html": page(f'<img alt="remote" src="{url}" />'),
        "notebooks/no_mathjax.html": page('<span class="math notranslate nohighlight">\\(x\\)</span>'),
        "notebooks/tex_error.html": page('<span class="math notranslate nohighlight">'
                                         '\\(x^1^2\\)</span>', head=head),
        "notebooks/too_few.html": page(img_html()),
        "notebooks/too_many.html": page(img_html() + img_html()),
    }
    html = make_book(tmp_path, pages, {
        "notebooks/a": NB_A,
        "notebooks/too_few": notebook(code(image(), image())),
        "notebooks/too_many": notebook(code(image())),
    }, math_page=False)
    problems = cb.browse(html, landing="book/intro.html")
    expected = {
        "book/intro.html": ["has no element with id 'verdict-matrix'"],
        "index.html": ["has no element with id 'verdict-matrix'"],
        "notebooks/missing_image.html": ["image ../_images/000", "did not load",
                                         "shows 1 figure but its notebook drew 0"],
        "notebooks/console.html": ["console error:", "boom"],
        "notebooks/throws.html": ["console error:", "Uncaught Error: kaboom"],
        "notebooks/network.html": [f"image {url} did not load", "console error:"],
        "notebooks/no_mathjax.html": ["has 1 math element but MathJax did not load"],
        "notebooks/tex_error.html": ["MathJax error: Double exponent"],
        "notebooks/too_few.html": ["shows 1 figure but its notebook drew 2"],
        "notebooks/too_many.html": ["shows 2 figures but its notebook drew 1"],
    }
    for rel, parts in expected.items():
        mine = [p for p in problems if p.startswith(rel + ": ")]
        for part in parts:
            assert any(part in p for p in mine), (rel, part, mine)
    assert not [p for p in problems if p.startswith("notebooks/a.html")]
    assert hits == [], "the browser reached a server: networking was not off"


def test_the_browser_checks_the_verdict_matrix_links(tmp_path, cb):
    need_browser(cb)
    html = make_book(tmp_path, {
        "book/intro.html": landing(["../notebooks/a.html#sec-one", "../notebooks/gone.html",
                                    "../notebooks/a.html#no-such-anchor", "https://example.org/"]),
        "notebooks/a.html": page(SECTION_A),
    }, {"notebooks/a": NB_A}, math_page=False)
    problems = cb.browse(html, landing="book/intro.html", pages=["book/intro.html"])
    assert len(problems) == 3, problems
    assert "book/intro.html: verdict-matrix link ../notebooks/gone.html: no page" in problems[0]
    assert problems[1] == ("book/intro.html: verdict-matrix link ../notebooks/a.html#no-such-anchor: "
                           "no anchor #no-such-anchor in notebooks/a.html")
    assert problems[2] == "book/intro.html: verdict-matrix links outside the book: https://example.org/"


# ------------------------------------------------------------------ widths at 1280 px

WIDE = "x" * 400   # some 3000 px of text on one line


def test_the_browser_fails_what_is_wider_than_its_column(tmp_path, cb):
    """At 1280 px: a table, an image or a formula wider than the article's column, or a table
    that scrolls inside it, fails; so does a page that scrolls sideways. Code may scroll."""
    need_browser(cb)
    head = mathjax_head()
    scroll = "display:block;max-width:100%;overflow-x:auto"
    code_block = f'<div class="highlight"><pre style="overflow-x:auto">{WIDE}</pre></div>'
    pages = {
        "notebooks/fits.html": page("<table><tr><td>a</td><td>b</td></tr></table>" + code_block
                                    + '<p><span class="math notranslate nohighlight">\\(x^2\\)</span></p>',
                                    head=head),
        "notebooks/scrolls.html": page(f'<table style="{scroll}"><tr><td style="white-space:nowrap">'
                                       f"{WIDE}</td></tr></table>"),
        "notebooks/overflows.html": page(f'<table><tr><td style="white-space:nowrap">{WIDE}</td></tr></table>'),
        "notebooks/image.html": page(f'<img alt="big" style="width:3000px" src="../_images/{PNG_NAME}" />'),
        "notebooks/formula.html": page('<div class="math notranslate nohighlight">\\['
                                       + " + ".join(f"x_{{{i}}}" for i in range(300)) + "\\]</div>",
                                       head=head),
    }
    html = make_book(tmp_path, pages, math_page=False)
    problems = cb.browse(html, pages=list(pages))
    mine = lambda rel: [p for p in problems if p.startswith(rel + ": ")]  # noqa: E731
    assert mine("notebooks/fits.html") == []
    assert any("table" in p and "behind a sideways scroll" in p for p in mine("notebooks/scrolls.html")), problems
    over = mine("notebooks/overflows.html")
    assert any("table" in p and "past the column's edge" in p for p in over), over
    assert any("the page scrolls sideways" in p for p in over), over
    assert any(p.startswith("notebooks/image.html: img") and "wider than its column" in p
               for p in mine("notebooks/image.html")), problems
    assert any(("mjx-container" in p or "div" in p) and "wider than its column" in p
               for p in mine("notebooks/formula.html")), problems


# ------------------------------------------------------------------ verdict cells

SYMBOLS = {"reproduced": "✔", "partly": "◐", "inconclusive": "?", "not reproduced": "✘",
           "not testable": "⊘"}


def verdict_td(text, verdict=None, colour="#c8e6c9", rests=False):
    classes = "" if verdict is None else f' class="verdict verdict-{verdict.replace(" ", "-")}' + (
        ' verdict-rests"' if rests else '"')
    return f'<td{classes} style="background:{colour}">{text}</td>'


def test_the_browser_fails_a_verdict_cell_without_its_class_or_colour(tmp_path, cb):
    """Every cell showing a verdict carries its verdict's class; a verdict has one colour on
    every page, and two verdicts never share one."""
    need_browser(cb)
    good = page("<table><tr>" + verdict_td("✔ reproduced", "reproduced")
                + verdict_td("? <small>3/20</small>", "inconclusive", "#c9dcf6")
                + verdict_td("↑ ✔", "reproduced", "#eeeeee", rests=True)
                + "<td>2.5 s</td><td>–</td></tr></table>")
    html = make_book(tmp_path, {"notebooks/good.html": good}, math_page=False)
    assert cb.browse(html, pages=["notebooks/good.html"], symbols=SYMBOLS) == []

    pages = {
        "notebooks/good.html": good,
        "notebooks/unmarked.html": page("<table><tr>" + verdict_td("⊘ not testable", colour="#e2e2e2")
                                        + "</tr></table>"),
        "notebooks/recoloured.html": page("<table><tr>" + verdict_td("✔", "reproduced", "#ff0000")
                                          + "</tr></table>"),
        "notebooks/shared.html": page("<table><tr>" + verdict_td("✘ not reproduced", "not reproduced",
                                                                 "#c9dcf6") + "</tr></table>"),
        # a stability chapter's check ("◐ holds in part") is a verdict cell too
        "notebooks/stability.html": page("<table><tr>" + verdict_td("◐ holds in part", colour="#fff3b0")
                                         + "</tr></table>"),
    }
    html = make_book(tmp_path / "bad", pages, math_page=False)
    problems = cb.browse(html, pages=list(pages), symbols=SYMBOLS)
    assert any(p.startswith("notebooks/unmarked.html: a cell showing '⊘ not testable' lacks the class "
                            "verdict-not-testable") for p in problems), problems
    assert any(p.startswith("notebooks/stability.html: a cell showing '◐ holds in part' lacks the class "
                            "verdict-partly") for p in problems), problems
    assert any(p.startswith("'reproduced' has 2 colours") and "notebooks/recoloured.html" in p
               for p in problems), problems
    assert any("'not reproduced' and 'inconclusive' share the colour" in p
               or "'inconclusive' and 'not reproduced' share the colour" in p for p in problems), problems


# ------------------------------------------------------------------ claim ids, bookkeeping, legends

IDS = ["C1-faster", "C4-torque"]


def test_a_page_showing_a_claim_id_or_bookkeeping_fails(tmp_path, cb):
    pages = {
        "notebooks/a.html": page("<p>The claim C1-faster holds.</p>"),
        "notebooks/b.html": page('<table><tr><td><span title="rests on C4-torque">↑</span></td></tr></table>'
                                 "<p>↑ an abstract row.</p>"),
        "notebooks/c.html": page(output_html("stream", "0 verdict(s) differ from the snapshot\n")),
        "notebooks/d.html": page("<p>Claims such as C1-fasterly or XC1-faster are other words.</p>"),
        "book/api.html": page("<p>flexexo ids: C1-faster</p>"),
    }
    html = make_book(tmp_path, pages)
    problems = cb.check(str(html), claim_ids=IDS, symbols=SYMBOLS)
    assert "notebooks/a.html: shows the claim id 'C1-faster' (pages name claims by their text)" in problems
    assert "notebooks/b.html: shows the claim id 'C4-torque' (pages name claims by their text)" in problems
    assert any(p.startswith("notebooks/c.html: shows bookkeeping") for p in problems), problems
    assert not [p for p in problems if p.startswith(("notebooks/d.html", "book/api.html"))], problems


def test_a_figure_numbered_like_the_papers_fails(tmp_path, cb):
    """The book's own figures read "Figure B4": Sphinx's "Fig. 4", or "Figure 4", can be taken
    for the paper's Figure 4."""
    def figure(number):
        return (f'<figure class="align-default" id="f"><img src="../_images/{PNG_NAME}" />'
                f'<figcaption><p><span class="caption-number">{number} </span>'
                '<span class="caption-text">Case 1.</span></p></figcaption></figure>')
    table = '<table><caption><span class="caption-number">Table B1 </span>t</caption></table>'
    pages = {"notebooks/own.html": page(figure("Figure B4") + figure("Figure B12") + table),
             "notebooks/sphinx.html": page(figure("Fig. 4")),
             "notebooks/paper.html": page(figure("Figure 4")
                                          + '<table><caption><span class="caption-number">Table 2 '
                                            "</span>t</caption></table>")}
    html = make_book(tmp_path, pages)
    problems = [p for p in cb.check(str(html), claim_ids=IDS, symbols=SYMBOLS) if "numbers its own" in p]
    assert sorted(problems) == sorted(
        f"notebooks/{doc}.html: numbers its own figure or table {n!r}, which can be taken for the "
        "paper's (expected 'Figure B4' or 'Table B1')"
        for doc, n in (("sphinx", "Fig. 4"), ("paper", "Figure 4"), ("paper", "Table 2"))), problems


def test_a_table_symbol_without_a_legend_on_its_page_fails(tmp_path, cb):
    table = ("<table><tr><th>claim</th><th>as designed</th></tr><tr><td>a</td><td>✔ reproduced</td>"
             "<td>? <small>3/20</small></td><td>⊘ not testable †</td></tr></table>")
    legend = "<p>Legend: ✔ reproduced; ? inconclusive; ⊘ not testable; † moved by a revision.</p>"
    pages = {"notebooks/with.html": page(table + legend),
             "notebooks/without.html": page(table + "<p>Is this clear? No.</p>")}
    html = make_book(tmp_path, pages)
    problems = cb.check(str(html), claim_ids=IDS, symbols=SYMBOLS)
    assert not [p for p in problems if p.startswith("notebooks/with.html")], problems
    mine = sorted(p for p in problems if p.startswith("notebooks/without.html"))
    assert mine == sorted([
        "notebooks/without.html: its tables show ✔ but no legend on the page says '✔ reproduced' or what "
        "else it means",
        "notebooks/without.html: its tables show ? but no legend on the page says '? inconclusive' or what "
        "else it means",
        "notebooks/without.html: its tables show ⊘ but no legend on the page says '⊘ not testable' or what "
        "else it means",
        "notebooks/without.html: its tables show † but the page never explains it"]), mine


def test_a_stability_table_needs_its_own_legend(tmp_path, cb):
    """The stability chapters' ✔/◐/✘ mean holds / holds in part / fails: their tables count as
    verdict tables, and a page that shows them without saying what they mean fails."""
    table = ("<table><tr><th>step</th><th>verdict</th></tr><tr><td>Lemma 2</td><td>✔ holds</td></tr>"
             "<tr><td>Lemma 3</td><td>◐ holds in part</td></tr><tr><td>Eq. (26)</td><td>✘ +0.98</td></tr>"
             "</table>")
    legend = "<p>✔ holds, ◐ holds in part (for some λ only), ✘ fails as printed.</p>"
    pages = {"notebooks/with.html": page(table + legend), "notebooks/without.html": page(table)}
    html = make_book(tmp_path, pages)
    problems = cb.check(str(html), claim_ids=IDS, symbols=SYMBOLS)
    assert not [p for p in problems if p.startswith("notebooks/with.html")], problems
    mine = sorted(p.split(": ", 1)[1].split(" but ")[0] for p in problems
                  if p.startswith("notebooks/without.html"))
    assert mine == sorted(f"its tables show {sym}" for sym in "✔◐✘"), mine


# ------------------------------------------------------------------ glued numbers

def glued_text(name, value):
    """``glue(name, value, display=False)`` of a text value, as an executed notebook holds it."""
    prefix = "application/papermill.record/"
    return {"output_type": "display_data", "metadata": {"scrapbook": {"name": name, "mime_prefix": prefix}},
            "data": {prefix + "text/plain": repr(value)}}


def pasted(text):
    return f'<span class="pasted-text">{text}</span>'


def test_glued_numbers_agree_with_the_page(tmp_path, cb):
    """A glued value shows exactly as glued, and a number typed beside it in the prose must
    not contradict it with another rounding; a number that rounds it agrees."""
    nb = lambda prose: notebook(code(glued_text("first", "0.32"), glued_text("last", 2.2061)),  # noqa: E731
                                md(prose))
    good = ("Between {glue:text}`first` s and {glue:text}`last:.2f` s, about 0.3 s and 2.2 s; "
            "the band is 1.5 and $0.31$ is math.")
    html = make_book(tmp_path, {"notebooks/a.html": page(f"<p>{pasted('0.32')} {pasted('2.21')}</p>")},
                     {"notebooks/a": nb(good)})
    assert cb.check(str(html), claim_ids=IDS, symbols=SYMBOLS) == []

    stale = "Between 0.31 s and 2.20 s ({glue:text}`first` s and {glue:text}`last:.2f` s)."
    html = make_book(tmp_path / "stale", {"notebooks/a.html": page(f"<p>{pasted('0.32')} {pasted('2.21')}</p>")},
                     {"notebooks/a": nb(stale)})
    assert cb.check(str(html), claim_ids=IDS, symbols=SYMBOLS) == [
        "notebooks/a.html: the prose says 0.31 where the glued 'first' shows '0.32'",
        "notebooks/a.html: the prose says 2.20 where the glued 'last' shows '2.21'"]

    html = make_book(tmp_path / "shown", {"notebooks/a.html": page(f"<p>{pasted('0.33')} {pasted('2.21')}</p>")},
                     {"notebooks/a": nb(good)})
    assert cb.check(str(html), claim_ids=IDS, symbols=SYMBOLS) == [
        "notebooks/a.html: the glued value 'first' = '0.32' is not on the page as glued"]


def test_a_glued_number_contradicted_by_a_printed_one_fails(tmp_path, cb):
    """The number a cell prints, with the unit the prose gives the glued value, must agree
    with it: "between 0.31 s" glued beside a printed "lost at t = 0.32 s" fails."""
    nb = notebook(code(glued_text("first", "0.31")),
                  md("Every run is lost, the first after {glue:text}`first` s; the band is 1.5 %."))
    out = output_html("stream", "gains per degree: lost at t = {} s: |e1| &gt; 1 rad; 1.4 %\n")
    html = make_book(tmp_path, {"notebooks/a.html": page(out.format("0.32") + f"<p>{pasted('0.31')}</p>")},
                     {"notebooks/a": nb})
    assert cb.check(str(html), claim_ids=IDS, symbols=SYMBOLS) == [
        "notebooks/a.html: it shows 0.32 s where the glued 'first' shows 0.31 s"]
    html = make_book(tmp_path / "ok", {"notebooks/a.html": page(out.format("0.31") + f"<p>{pasted('0.31')}</p>")},
                     {"notebooks/a": nb})
    assert cb.check(str(html), claim_ids=IDS, symbols=SYMBOLS) == []


def test_a_link_showing_raw_tex_fails(cb):
    page = ('<p>see <a href="x.html#phi"><span class="std std-ref">What \\phi is: the residual'
            '</span></a> and <a><span class="std std-ref">What φ is</span></a></p>')
    (problem,) = cb.link_text_problems(Path("p.html"), page)
    assert "What \\phi is" in problem and "plain characters" in problem
    assert not cb.link_text_problems(Path("p.html"), page.replace("\\phi", "φ"))
