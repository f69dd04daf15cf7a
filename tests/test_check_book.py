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
