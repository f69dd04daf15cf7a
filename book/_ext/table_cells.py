"""Table cells that may only wrap between words: those whose words are all short.

The stylesheet lets a table cell break a long name or formula anywhere, so that no table is
wider than its column; a short word broken in two ("sever|ity") reads badly, though. A cell
(``<td>``, ``<th>``) none of whose words is longer than :data:`LONGEST` characters gets the
class ``words-whole``, which ``flexexo.css`` wraps at spaces only; a cell of a few
characters alone (:data:`SHORT`), ``short-cell``, which it keeps on one line.
"""
import html
import re

#: The longest word [characters] of a cell that keeps its words whole.
LONGEST = 12
#: A cell of at most this many characters ("R1", "none", "-0.45") stays on one line:
#: class ``short-cell``.
SHORT = 6
_CELL = re.compile(r"(<t[dh]\b)([^>]*)(>)(.*?)(</t[dh]>)", re.S)
_TAG = re.compile(r"<[^>]+>")


def whole_words(body: str) -> str:
    """``body`` (a page's HTML) with every cell of short words given the class ``words-whole``."""
    def one(m):
        start, attrs, gt, inner, end = m.groups()
        if "<table" in inner:   # a table inside a cell: its own cells are marked one by one
            return m.group(0)
        words = html.unescape(_TAG.sub(" ", inner)).split()
        if not words or max(len(w) for w in words) > LONGEST:
            return m.group(0)
        classes = "words-whole" + (" short-cell" if len(" ".join(words)) <= SHORT else "")
        have = re.search(r'\bclass="([^"]*)"', attrs)
        if have:
            attrs = attrs[:have.end(1)] + " " + classes + attrs[have.end(1):]
        else:
            attrs += f' class="{classes}"'
        return f"{start}{attrs}{gt}{inner}{end}"
    return _CELL.sub(one, body)


def _page_context(app, pagename, templatename, context, doctree):
    if "body" in context:
        context["body"] = whole_words(context["body"])


def setup(app):
    app.connect("html-page-context", _page_context)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
