"""The book's own equation numbers read (B1), (B2), …, and its figures Figure B1, B2, … (tables
Table B1, …), so that they cannot be taken for the paper's.

Sphinx numbers the labelled equations of each page (1), (2), …; the paper's equations keep
their printed numbers, set in the formula with ``\\tag{12}`` and never labelled. This
rewrites the number Sphinx prints beside each labelled equation, ``<span class="eqno">(1)``,
as ``(B1)``; the references to them are formatted the same way by the configuration's
``math_eqref_format: "(B{number})"``. The book's figures are numbered through the book by
Sphinx's ``numfig``; the configuration's ``numfig_format`` makes their captions (and any
``{numref}``) read "Figure B4", so that "Figure 4" is always the paper's, and a captioned
table's "Table B1", so that "Table 2" is too. The formats are checked when the configuration
is read.
"""
import re

PREFIX = "B"
#: How the book numbers its own figures and captioned tables: the word, then the prefix.
NUMFIG_FORMATS = {"figure": "Figure " + PREFIX + "%s", "table": "Table " + PREFIX + "%s"}
_EQNO = re.compile(r'(<span class="eqno">\()(\d+(?:\.\d+)*)(\))')


def prefix_numbers(body: str) -> str:
    """``body`` (a page's HTML) with every equation number Sphinx printed prefixed by ``B``."""
    return _EQNO.sub(lambda m: f"{m.group(1)}{PREFIX}{m.group(2)}{m.group(3)}", body)


def _page_context(app, pagename, templatename, context, doctree):
    if "body" in context:
        context["body"] = prefix_numbers(context["body"])


def _check_format(app, config):
    if PREFIX not in (config.math_eqref_format or ""):
        raise ValueError(f"math_eqref_format: expected a format with the prefix {PREFIX!r} "
                         f"of the book's equation numbers, got {config.math_eqref_format!r}")
    for kind, want in NUMFIG_FORMATS.items():
        got = (config.numfig_format or {}).get(kind)
        if got != want:
            raise ValueError(f"numfig_format: expected the {kind} format {want!r} of the book's "
                             f"own {kind} numbers, got {got!r}")


def setup(app):
    app.connect("config-inited", _check_format)
    app.connect("html-page-context", _page_context)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
