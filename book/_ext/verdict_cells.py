"""One look for every verdict of the book: each verdict cell marked with its verdict's class.

A table cell (``<td>``) of any page whose text starts with a verdict's label of
:data:`flexexo.reproduction.rules.VERDICT_LABELS` ("✔ reproduced"), or with its symbol
alone followed by nothing, a space, a seed count or a dagger (the landing page's matrix
shows symbols only), gets the classes ``verdict verdict-<name>`` (``verdict-not-testable``);
a cell that shows the verdict of the row an abstract row rests on ("↑ ✔") gets
``verdict-rests`` besides, and a cell of a symbol and a count alone ``verdict-short``. The table generators need not know: the pages are marked
as they are written, and ``verdicts.css``, written into the book's ``_static`` from
:data:`flexexo.reproduction.tables.COLOURS`, colours the classes, so every verdict has
one colour on every page.
"""
import html
import re
from pathlib import Path

from flexexo.reproduction.rules import VERDICT_LABELS
from flexexo.reproduction.tables import COLOURS

CSS_NAME = "verdicts.css"
#: A cell of at most this many characters ("✘ 17/20 †") is a matrix's symbol cell, marked
#: ``verdict-short``: it is kept on one line and narrow.
SHORT = 9
_REST = VERDICT_LABELS["see row"].split(" ", 1)[0]           # ↑
_LABELS = {v: label for v, label in VERDICT_LABELS.items() if v != "see row"}
_SYMBOLS = {label.split(" ", 1)[0]: v for v, label in _LABELS.items()}
_CELL = re.compile(r"(<td\b)([^>]*)(>)(.*?)(</td>)", re.S)
_TAG = re.compile(r"<[^>]+>")


def slug(verdict: str) -> str:
    """The class name of a verdict: ``verdict-not-testable``."""
    return "verdict-" + verdict.replace(" ", "-")


def verdict_of(text: str):
    """The verdict a cell's text shows, as ``(verdict, rests)``, or None.

    ``rests`` is true for an abstract row's cell ("↑ ✔ reproduced", "↑ ✔"). A cell shows a
    verdict when its text starts with the verdict's symbol followed by nothing, a space (as
    in its label), a digit or "†"."""
    t = " ".join(text.split())
    rests = t.startswith(_REST)
    if rests:
        t = t[len(_REST):].lstrip()
        if t.startswith(VERDICT_LABELS["see row"].split(" ", 1)[1]):   # "↑ see row"
            return "see row", True
    # the symbol decides: a label starts with it and a space ("✔ reproduced")
    if t[:1] in _SYMBOLS and (len(t) == 1 or t[1] in " †" or t[1].isdigit()):
        return _SYMBOLS[t[:1]], rests
    return None


def mark(body: str) -> str:
    """``body`` (a page's HTML) with every verdict cell given its classes."""
    def one(m):
        start, attrs, gt, inner, end = m.groups()
        found = verdict_of(html.unescape(_TAG.sub("", inner)))
        if found is None:
            return m.group(0)
        verdict, rests = found
        text = " ".join(html.unescape(_TAG.sub("", inner)).split())
        classes = (["verdict", slug(verdict)] + (["verdict-rests"] if rests else [])
                   + (["verdict-short"] if len(text) <= SHORT else []))
        have = re.search(r'\bclass="([^"]*)"', attrs)
        if have:
            attrs = (attrs[:have.start(1)] + " ".join([have.group(1)] + classes)
                     + attrs[have.end(1):])
        else:
            attrs += f' class="{" ".join(classes)}"'
        return f"{start}{attrs}{gt}{inner}{end}"
    return _CELL.sub(one, body)


def stylesheet() -> str:
    """The CSS that colours each verdict's class (from ``COLOURS``)."""
    rules = ["/* Written by book/_ext/verdict_cells.py from flexexo.reproduction.tables.COLOURS. */",
             # dark text on the light backgrounds, in the theme's dark mode too
             "td.verdict, td.verdict a, td.verdict small { color: #1a1a1a !important; }",
             "td.verdict-rests { font-style: italic; }"]
    rules += [f"td.{slug(v)} {{ background-color: {c} !important; }}" for v, c in COLOURS.items()]
    return "\n".join(rules) + "\n"


def _page_context(app, pagename, templatename, context, doctree):
    if "body" in context:
        context["body"] = mark(context["body"])


def _write_css(app, exception):
    if exception is None and app.builder.format == "html":
        static = Path(app.outdir) / "_static"
        static.mkdir(parents=True, exist_ok=True)
        (static / CSS_NAME).write_text(stylesheet(), encoding="utf-8")


def setup(app):
    app.connect("html-page-context", _page_context)
    app.connect("build-finished", _write_css)
    app.add_css_file(CSS_NAME)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
