"""Check a built book: math is rendered from local files only, and every page
shows what its notebook computed, without warnings or errors.

Static checks (``check``), from the HTML and the executed notebooks that
myst-nb writes beside it (``_build/jupyter_execute``). A page fails if

* it loads a script from the network, or a script it points to is missing
  (and the book fails if no page carries math with the local MathJax);
* a Markdown table was left unrendered;
* it shows stderr output (myst-nb's ``output stderr`` blocks), a traceback
  (``output traceback``, or ``Traceback (most recent call last)`` printed in an
  output) or a warning (``RuntimeWarning: …``, ``UserWarning: …``,
  ``Warning: …``) in a cell's output;
* it has no ``<img>`` although its notebook draws a figure for it
  (``expected_figures``).

Browser checks (``browse``) open every page from disk (file://) in headless
Chromium, through Selenium and Debian's chromedriver, with networking off:
math typesets, every image loads, the page shows as many figures as its
notebook drew, the landing page has a ``#verdict-matrix`` whose links resolve,
and nothing is logged to the console at the SEVERE level.

    python scripts/check_book.py _build/html            # static checks
    python scripts/check_book.py _build/html --browser  # and the browser checks
"""
import html
import json
import posixpath
import re
import shutil
import sys
import tempfile
import time
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urljoin, urlsplit
from urllib.request import url2pathname

# myst-nb's render priority for the html builder (lower wins): an output is
# drawn as an image when the first of these it carries is an image type.
MIME_PRIORITY = ["application/vnd.jupyter.widget-view+json", "application/javascript", "text/html",
                 "image/svg+xml", "image/png", "image/gif", "image/jpeg", "text/markdown",
                 "text/latex", "text/plain"]
IMAGE_MIMES = {"image/svg+xml", "image/png", "image/gif", "image/jpeg"}
# myst-nb writes every image it renders from an output (inline or glued) to a
# file named by the SHA-256 of its bytes; Sphinx copies it to _images/ by name.
OUTPUT_IMAGE = re.compile(r"^[0-9a-f]{64}\.[a-z+]+$")
# {glue:figure} / {glue} / {glue:any} directives, in back-tick or colon fences,
# and the {glue} / {glue:any} roles: the forms that can display a glued image.
_GLUE_DIRECTIVE = re.compile(r"^[ \t>]*(?:`{3,}|:{3,})\{glue(?::figure|:any)?\}[ \t]+(\S+)", re.M)
_GLUE_ROLE = re.compile(r"\{glue(?::any)?\}`([^`]+)`")
_WARNING = re.compile(r"(?<![\w.])(?:[A-Z]\w*Warning|Warning): .*")
_TRACEBACK = "Traceback (most recent call last)"
_VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "param",
         "source", "track", "wbr"}
PAGE_SKIP = {"_static", "_sources", "_images", "_downloads"}  # not pages of the book


class _Page(HTMLParser):
    """What the checks need from one HTML page: ids, images, outputs, redirect."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.ids, self.imgs, self.outputs, self.refresh = set(), [], [], None
        self._stack = []  # (tag, [open output records])

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(a["id"])
        if tag == "a" and a.get("name"):
            self.ids.add(a["name"])
        if tag == "img":
            self.imgs.append(a.get("src") or "")
        if tag == "meta" and (a.get("http-equiv") or "").lower() == "refresh":
            m = re.search(r"url=(.+)$", a.get("content") or "", flags=re.I)
            if m:
                self.refresh = m.group(1).strip().strip("'\"")
        if tag in _VOID:
            return
        classes = set((a.get("class") or "").split())
        opened = []
        if "cell_output" in classes:
            opened.append({"kind": "output", "text": []})
        if "output" in classes and ("stderr" in classes or "traceback" in classes):
            opened.append({"kind": "stderr" if "stderr" in classes else "traceback", "text": []})
        self.outputs.extend(opened)
        self._stack.append((tag, opened))

    def handle_endtag(self, tag):
        for i in range(len(self._stack) - 1, -1, -1):
            if self._stack[i][0] == tag:
                del self._stack[i:]
                return

    def handle_data(self, data):
        for _, opened in self._stack:
            for rec in opened:
                rec["text"].append(data)


def parse_page(path) -> _Page:
    page = _Page()
    page.feed(Path(path).read_text(encoding="utf-8"))
    page.close()
    for rec in page.outputs:
        rec["text"] = "".join(rec["text"])
    return page


def pages_of(html_dir) -> list[Path]:
    root = Path(html_dir)
    return [p for p in sorted(root.rglob("*.html"))
            if not PAGE_SKIP.intersection(p.relative_to(root).parts[:-1])]


def executed_dir_of(html_dir) -> Path:
    """Where myst-nb writes the executed notebooks: ``_build/jupyter_execute``."""
    return Path(html_dir).resolve().parent / "jupyter_execute"


def _shown_mime(data: dict):
    for mime in MIME_PRIORITY:
        if mime in data:
            return mime
    return None


def _removed_outputs(cell) -> bool:
    tags = set(cell.get("metadata", {}).get("tags", []))
    mystnb = cell.get("metadata", {}).get("mystnb", {})
    return bool(tags & {"remove-cell", "remove_cell", "remove-output", "remove_output"}
                or mystnb.get("remove_code_outputs"))


def _glue_meta(output):
    return output.get("metadata", {}).get("scrapbook")


def _load_json(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def glue_store(executed_dir, docname) -> dict:
    """Glued outputs of a notebook, key -> mime bundle.

    Read from myst-nb's ``<doc>.glue.json`` and from the notebook's own outputs
    (an nbmake-executed notebook keeps them, with the hidden ones' mime types
    prefixed ``application/papermill.record/``)."""
    executed_dir = Path(executed_dir)
    store = {}
    nb = _load_json(executed_dir / f"{docname}.ipynb")
    for cell in (nb or {}).get("cells", []):
        for out in cell.get("outputs", []):
            meta = _glue_meta(out)
            if meta and meta.get("name"):
                cut = len(meta.get("mime_prefix", ""))
                store[meta["name"]] = {k[cut:]: v for k, v in out.get("data", {}).items()}
    for key, out in (_load_json(executed_dir / f"{docname}.glue.json") or {}).items():
        store[key] = out.get("data", {})
    return store


def _page_text(html_dir, executed_dir, docname) -> str:
    """The MyST text a page renders: a notebook's Markdown cells and Markdown
    outputs (rendered as MyST here), or a Markdown page's copied source."""
    nb = _load_json(Path(executed_dir) / f"{docname}.ipynb")
    if nb is not None:
        parts = []
        for cell in nb.get("cells", []):
            if cell.get("cell_type") == "markdown":
                parts.append("".join(cell.get("source", "")))
            elif cell.get("cell_type") == "code" and not _removed_outputs(cell):
                for out in cell.get("outputs", []):
                    md = out.get("data", {}).get("text/markdown")
                    if md and not (_glue_meta(out) or {}).get("mime_prefix"):
                        parts.append("".join(md))
        return "\n".join(parts)
    sources = Path(html_dir) / "_sources"
    for cand in sorted(sources.glob(f"{docname}.*")):
        if cand.suffix != ".ipynb":
            return cand.read_text(encoding="utf-8", errors="replace")
    return ""


def expected_figures(html_dir, docname, executed_dir=None) -> int:
    """How many figures (output images) the page ``docname`` should show.

    The image outputs myst-nb renders from the executed notebook's cells (the
    output's highest-priority mime type is an image; cells whose outputs are
    removed and hidden glue outputs do not count), plus every glued image that
    the page's text displays with ``{glue:figure}``, ``{glue}`` or
    ``{glue:any}`` (``path::key`` looks the key up in another notebook).
    A page with no executed notebook shows only the glued images it references."""
    executed_dir = Path(executed_dir) if executed_dir else executed_dir_of(html_dir)
    count = 0
    nb = _load_json(executed_dir / f"{docname}.ipynb")
    for cell in (nb or {}).get("cells", []):
        if cell.get("cell_type") != "code" or _removed_outputs(cell):
            continue
        for out in cell.get("outputs", []):
            if out.get("output_type") not in ("display_data", "execute_result"):
                continue
            if (_glue_meta(out) or {}).get("mime_prefix"):
                continue  # glue(..., display=False): shown only where referenced
            if _shown_mime(out.get("data", {})) in IMAGE_MIMES:
                count += 1
    stores = {}
    text = _page_text(html_dir, executed_dir, docname)
    for ref in _GLUE_DIRECTIVE.findall(text) + _GLUE_ROLE.findall(text):
        doc, key = docname, ref.strip()
        if "::" in key:
            path, key = key.split("::", 1)
            doc = posixpath.normpath(posixpath.join(posixpath.dirname(docname), path))
            doc = posixpath.splitext(doc)[0]
        if doc not in stores:
            stores[doc] = glue_store(executed_dir, doc)
        if _shown_mime(stores[doc].get(key, {})) in IMAGE_MIMES:
            count += 1
    return count


def _docname(root: Path, page: Path) -> str:
    return page.relative_to(root).with_suffix("").as_posix()


def check(html_dir: str, executed_dir=None, claim_ids=None, symbols=None) -> list[str]:
    """The static checks of a built book; ``claim_ids`` (the ids no page may show) and
    ``symbols`` (verdict -> its table symbol) default to the package's."""
    root = Path(html_dir)
    executed_dir = Path(executed_dir) if executed_dir else executed_dir_of(root)
    claim_ids = _claim_ids() if claim_ids is None else list(claim_ids)
    symbols = _verdict_symbols() if symbols is None else dict(symbols)
    problems, math_pages = [], 0
    pages = sorted(root.rglob("*.html"))
    if not pages:
        return [f"{root}: no HTML pages"]
    for page in pages:
        if "_static" in page.relative_to(root).parts:
            continue  # theme templates, not pages
        rel = page.relative_to(root)
        text = page.read_text(encoding="utf-8")
        for src in re.findall(r'<script[^>]+src="([^"]+)"', text):
            if re.match(r"(https?:)?//", src):
                problems.append(f"{rel}: loads {src} from the network")
            else:
                target = (page.parent / src.split("?")[0]).resolve()
                if not target.exists():
                    problems.append(f"{rel}: script {src} is missing")
        # A table's separator row left as text (Sphinx turns "---" into "—").
        body = re.sub(r"<pre.*?</pre>", "", text, flags=re.S)
        if re.search(r"^\|(?:\s*(?:-{3,}|—)\s*\|){2,}\s*$", body, flags=re.M):
            problems.append(f"{rel}: a Markdown table was left unrendered")
        if "mathjax/tex-chtml.js" in text and ("\\(" in text or "\\[" in text or "math notranslate" in text):
            math_pages += 1
        if PAGE_SKIP.intersection(rel.parts[:-1]):
            continue
        problems += _output_problems(rel, parse_page(page))
        problems += number_problems(rel, text)
        problems += link_text_problems(rel, text)
        problems += _figure_problems(root, executed_dir, page)
        doc = _docname(root, page)
        text = page_text(page)
        problems += glue_problems(rel, executed_dir, doc, text)
        if doc not in TEXT_SKIP:
            problems += text_problems(rel, text, claim_ids, symbols)
    if math_pages == 0:
        problems.append("no page renders math with the local MathJax")
    return problems


#: How the book numbers its own figures and captioned tables (``numfig_format`` in
#: ``_config.yml``): "Figure B4", never the paper's "Figure 4" or Sphinx's "Fig. 4".
OWN_NUMBER = re.compile(r"(?:Figure|Table) B\d+(?:\.\d+)*")
_CAPTION_NUMBER = re.compile(r'<span class="caption-number">(.*?)</span>', re.S)


def number_problems(rel, html_text: str) -> list[str]:
    """A page's own figure or table numbers that could be read as the paper's."""
    problems = []
    for m in _CAPTION_NUMBER.finditer(html_text):
        shown = " ".join(html.unescape(re.sub(r"<[^>]+>", "", m.group(1))).split())
        if not OWN_NUMBER.fullmatch(shown):
            problems.append(f"{rel}: numbers its own figure or table {shown!r}, which can be taken "
                            f"for the paper's (expected 'Figure B4' or 'Table B1')")
    return problems


_REF_TEXT = re.compile(r'<span class="std std-ref">(.*?)</span>', re.S)


def link_text_problems(rel, html_text: str) -> list[str]:
    """Cross-references whose text shows raw TeX: a link takes a section's title as plain
    text, so math in a referenced title shows as its source ("What \\phi is")."""
    return [f"{rel}: a link reads “{shown}”: the title it refers to has math; write it in "
            f"plain characters (φ, not $\\phi$)"
            for shown in (html.unescape(re.sub(r"<[^>]+>", "", m.group(1)))
                          for m in _REF_TEXT.finditer(html_text)) if "\\" in shown]


def _first_line(text: str, pattern=None) -> str:
    lines = [" ".join(ln.split()) for ln in text.splitlines() if ln.strip()]
    if pattern is not None:
        lines = [m.group(0).strip() for ln in lines if (m := pattern.search(ln))] or lines
    return (lines[0] if lines else "")[:200]


def _output_problems(rel, parsed: _Page) -> list[str]:
    problems = []
    for rec in parsed.outputs:
        if rec["kind"] == "stderr":
            problems.append(f"{rel}: shows stderr output: {_first_line(rec['text'], _WARNING)}")
        elif rec["kind"] == "traceback":
            problems.append(f"{rel}: shows a traceback: {_first_line(rec['text'])}")
    # Warnings and tracebacks printed elsewhere (stdout, rich outputs); the
    # text of stderr/traceback blocks is already reported above.
    inner = [r for r in parsed.outputs if r["kind"] != "output"]
    for rec in parsed.outputs:
        if rec["kind"] != "output":
            continue
        text = rec["text"]
        for r in inner:
            if r["text"] and r["text"] in text:
                text = text.replace(r["text"], "")
        if _TRACEBACK in text:
            problems.append(f"{rel}: shows a traceback in an output")
        for m in _WARNING.finditer(text):
            problems.append(f"{rel}: shows a warning: {m.group(0).strip()[:200]}")
    return problems


def _figure_problems(root: Path, executed_dir: Path, page: Path) -> list[str]:
    doc = _docname(root, page)
    notebook_page = (root / "_sources" / f"{doc}.ipynb").exists()
    if notebook_page and not (executed_dir / f"{doc}.ipynb").exists():
        return [f"{page.relative_to(root)}: its executed notebook {executed_dir / doc}.ipynb "
                "is missing, so its figures cannot be checked"]
    want = expected_figures(root, doc, executed_dir)
    if want and "<img" not in page.read_text(encoding="utf-8"):
        return [f"{page.relative_to(root)}: has no <img> although its notebook draws "
                f"{want} figure{'s' if want > 1 else ''} for it"]
    return []


# --------------------------------------------------------------------------- the pages' text

#: Pages whose text is not the book's prose: the API reference names claims by id on purpose.
TEXT_SKIP = {"book/api", "genindex", "py-modindex", "search"}
#: Symbols of the tables that a reader must find explained on the same page: the verdicts'
#: (flexexo.reproduction.rules.VERDICT_LABELS) and the marks beside them.
MARKS = ("↑", "†", "⚠")
#: Bookkeeping that belongs in the repository, not on a page of the book.
BOOKKEEPING = (
    (re.compile(r"\bsnapshot\b", re.I), "a comparison with the verdict snapshot"),
    (re.compile(r"\b\d+ [a-z]{3,}\(s\)(?= [a-z])", re.I), "a machine-written count"),
    (re.compile(r"\b(?:verdicts?|cells?) (?:differ|changed) from\b", re.I), "a comparison with a stored copy"),
    (re.compile(r"\brevision (?:no\.?|number|#)?\s*\d+\b", re.I), "a revision counter"),
)
_MATH_SRC = re.compile(r"\$\$.*?\$\$|\$[^$\n]+\$|```.*?```|:::.*?:::|`[^`\n]*`|\{[\w:]+\}`[^`]*`"
                       r"|\]\([^)]*\)|^\([\w-]+\)=\s*$|<[^>]+>", re.S | re.M)
_DECIMAL = re.compile(r"(?<![\w.^_])-?\d+\.\d+(?![\w.])")
# "Theorem 3.4", "Section 2.2", "Eq. (12)": numbers that name, not measure
_NAMED = re.compile(r"\b(?:Eqs?\.|Equations?|Tables?|Figures?|Figs?\.|Sections?|Cases?|Lemmas?|"
                    r"Theorems?|Remarks?|Definitions?|Assumptions?|Chapters?|Parts?|version)\s*\(?\d+(?:\.\d+)*")
# what Sphinx's smart quotes make of a pasted text
_SMART = str.maketrans({"’": "'", "‘": "'", "“": '"', "”": '"'})
_GLUE_TEXT = re.compile(r"\{glue(?::text)?\}`([^`]+)`")
_UNIT = r"(ms|s|%|°|rad/s|rad|N·m/s|N·m|Hz|deg)"
_WITH_UNIT = re.compile(r"(?<![\w.])(-?\d+\.\d+)\s*" + _UNIT + r"(?![\w/·])")
_UNIT_AFTER = re.compile(r"\s*" + _UNIT + r"(?![\w/·])")


class _Text(HTMLParser):
    """The text of a page's article, as the reader sees it: prose, table cells, tooltips,
    and the values myst-nb pasted from glue (``pasted-text``); code inputs left out."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.prose, self.cells, self.heads, self.titles, self.pasted = [], [], [], [], []
        self._stack = []  # (tag, flags)

    def _flags(self):
        return self._stack[-1][1] if self._stack else {}

    def handle_starttag(self, tag, attrs):
        a, f = dict(attrs), dict(self._flags())
        classes = set((a.get("class") or "").split())
        if tag == "article" or "bd-article" in classes:
            f["article"] = True
        if tag in ("script", "style") or "cell_input" in classes or "headerlink" in classes:
            f["skip"] = True
        if f.get("article") and not f.get("skip") and a.get("title"):
            self.titles.append(a["title"])
        if tag in ("td", "th"):
            f["cell"] = []
            (self.cells if tag == "td" else self.heads).append(f["cell"])
        if "pasted-text" in classes:
            f["pasted"] = []
            self.pasted.append(f["pasted"])
        if tag not in _VOID:
            self._stack.append((tag, f))

    def handle_endtag(self, tag):
        for i in range(len(self._stack) - 1, -1, -1):
            if self._stack[i][0] == tag:
                del self._stack[i:]
                return

    def handle_data(self, data):
        f = self._flags()
        if not f.get("article") or f.get("skip"):
            return
        (f["cell"] if "cell" in f else self.prose).append(data)
        if "pasted" in f:
            f["pasted"].append(data)

    def texts(self):
        join = lambda parts: " ".join("".join(parts).split())  # noqa: E731
        return {"prose": join(self.prose), "cells": [join(c) for c in self.cells],
                "heads": [join(c) for c in self.heads], "titles": [" ".join(t.split()) for t in self.titles],
                "pasted": [join(p) for p in self.pasted]}


def page_text(path) -> dict:
    """What a reader sees of a page: ``prose`` (outside table cells), ``cells`` (each ``<td>``),
    ``heads`` (each ``<th>``), ``titles`` (tooltips) and ``pasted`` (each glued value shown)."""
    parser = _Text()
    parser.feed(Path(path).read_text(encoding="utf-8"))
    parser.close()
    return parser.texts()


def _verdict_symbols():
    from flexexo.reproduction.rules import VERDICT_LABELS

    return {v: label.split(" ", 1)[0] for v, label in VERDICT_LABELS.items() if v != "see row"}


def _claim_ids():
    from flexexo.reproduction.claims import CLAIMS

    return [c.id for c in CLAIMS]


def text_problems(rel, text: dict, claim_ids, symbols) -> list[str]:
    """A page's claim ids, bookkeeping and table symbols without a legend.

    ``symbols`` maps each verdict to its table symbol; a verdict's symbol counts as used
    where a cell starts with it (followed by nothing, a space, a digit or †), and as
    explained where, outside the table cells, it is followed by a word ("✔ reproduced";
    for "?" the verdict's own word, "? inconclusive"). The marks ↑ † ⚠ count as explained
    where they appear outside the cells at all."""
    problems = []
    everything = [text["prose"]] + text["cells"] + text["heads"] + text["titles"]
    for cid in claim_ids:
        pat = re.compile(r"(?<![\w-])" + re.escape(cid) + r"(?![\w-])")
        if any(pat.search(t) for t in everything):
            problems.append(f"{rel}: shows the claim id {cid!r} (pages name claims by their text)")
    for pat, what in BOOKKEEPING:
        for t in everything:
            m = pat.search(t)
            if m:
                problems.append(f"{rel}: shows bookkeeping ({what}): {_around(t, m)!r}")
                break
    outside = " ".join([text["prose"]] + text["heads"])
    for verdict, sym in symbols.items():
        used = any(c.startswith(sym) and (len(c) == len(sym) or c[len(sym)] in " †" or c[len(sym)].isdigit())
                   or c.startswith("↑ " + sym) for c in text["cells"])
        # a legend writes the symbol and then what it means ("✔ reproduced", "✔ holds"); a
        # question mark in prose ends a question, so "?" needs its verdict's word
        said = (f"{sym} {verdict}" in outside if sym == "?"
                else re.search(re.escape(sym) + r"\s*[^\W\d_]", outside) is not None)
        if used and not said:
            problems.append(f"{rel}: its tables show {sym} but no legend on the page says "
                            f"'{sym} {verdict}' or what else it means")
    for sym in MARKS:
        if any(sym in c for c in text["cells"]) and sym not in outside:
            problems.append(f"{rel}: its tables show {sym} but the page never explains it")
    return problems


def _around(text, m, width=40) -> str:
    return text[max(0, m.start() - width): m.end() + width].strip()


def _plain(value: str, fmt: str) -> str:
    """A glued text/plain value as ``{glue:text}`` pastes it (myst-nb's format_plain_text)."""
    from ast import literal_eval

    try:
        val = literal_eval(value)
    except (SyntaxError, ValueError):
        val = value
    if fmt == "":
        return str(val)
    kind = fmt[-1]
    if kind == "s":
        val = str(val)
    elif kind in "bcdoxX":
        val = int(val)
    elif kind in "eEfFgGn%":
        val = float(val)
    return format(val, fmt)


def glued_texts(executed_dir, docname, source: str) -> list:
    """``(key, text, unit)`` of every glued value the MyST ``source`` of page ``docname``
    pastes with ``{glue:text}`` or ``{glue}`` (text values only), as myst-nb renders it,
    with the unit the prose writes after it ("" if none)."""
    stores, out = {}, []
    for role in _GLUE_TEXT.finditer(source):
        ref = role.group(1).strip()
        unit = _UNIT_AFTER.match(source, role.end())
        parts = ref.rsplit(":", 1)   # as myst-nb reads the role: key[:format]
        key, fmt = (parts[0], parts[1]) if len(parts) == 2 else (parts[0], "s")
        doc = docname
        if "::" in key:
            path, key = key.split("::", 1)
            doc = posixpath.splitext(posixpath.normpath(posixpath.join(posixpath.dirname(docname), path)))[0]
        if doc not in stores:
            stores[doc] = glue_store(executed_dir, doc)
        data = stores[doc].get(key, {})
        if "text/plain" in data and _shown_mime(data) == "text/plain":
            plain = data["text/plain"]
            out.append((key, _plain("".join(plain) if isinstance(plain, list) else plain, fmt),
                        unit.group(1) if unit else ""))
    return out


def _decimals(s: str) -> int:
    return len(s.split(".", 1)[1]) if "." in s else 0


def typed_numbers(prose_source: str) -> list:
    """The decimal numbers typed in MyST prose, outside math, code, roles, links and labels."""
    return _DECIMAL.findall(_NAMED.sub(" ", _MATH_SRC.sub(" ", prose_source)))


def shown_with_units(text: str) -> list:
    """``(number, unit)`` of every decimal number a page shows followed by a unit."""
    return _WITH_UNIT.findall(text)


def contradictions(typed, glued: list) -> list:
    """The numbers of ``typed`` that a glued number contradicts.

    A number and a glued text's number are taken for the same quantity when they lie
    within one unit of the coarser one's last digit and within 5 % of each other; they
    contradict when the more precise one does not round to the other (0.31 beside a
    glued 0.32; 0.314 beside a glued 0.3142 agrees). ``glued`` holds ``(key, text)``.
    Returns ``(number, glued key, glued text)``."""
    values = [(k, t, m) for k, t in glued for m in _DECIMAL.findall(t)]
    exact = {m for _, _, m in values}
    out = []
    for x in typed:
        if x in exact or float(x) in {float(m) for m in exact}:
            continue
        for key, text, g in values:
            fx_, fg = float(x), float(g)
            d = min(_decimals(x), _decimals(g))
            near = abs(fx_ - fg) <= 10.0 ** -d + 1e-12 and abs(fx_ - fg) <= 0.05 * max(abs(fx_), abs(fg))
            fine, coarse = (x, g) if _decimals(x) >= _decimals(g) else (g, x)
            if near and round(float(fine), _decimals(coarse)) != float(coarse):
                out.append((x, key, text))
                break
    return out


def glue_problems(rel, executed_dir, docname, text: dict) -> list[str]:
    """Every glued text value a page pastes is on it exactly as glued, and nothing on the
    page contradicts one of them (:func:`contradictions`): no number typed in its prose,
    and no number it shows with the unit the prose gives the glued one (a printed
    "t = 0.32 s" beside a glued "0.31 s")."""
    nb = _load_json(Path(executed_dir) / f"{docname}.ipynb")
    if nb is None:
        return []
    source = "\n".join("".join(c.get("source", "")) for c in nb.get("cells", [])
                       if c.get("cell_type") == "markdown")
    glued = glued_texts(executed_dir, docname, source)
    problems, shown = [], [t.translate(_SMART) for t in text["pasted"]]
    for key, want, _ in glued:
        want = " ".join(want.split()).replace("---", "—").replace("--", "–").replace("...", "…")
        if want.translate(_SMART) in shown:
            want = want.translate(_SMART)
            shown.remove(want)
        else:
            problems.append(f"{rel}: the glued value {key!r} = {want!r} is not on the page as glued")
    pairs = [(k, t) for k, t, _ in glued]
    for x, key, g in contradictions(typed_numbers(source), pairs):
        problems.append(f"{rel}: the prose says {x} where the glued {key!r} shows {g!r}")
    seen, typed = " ".join([text["prose"]] + text["cells"]), set(typed_numbers(source))
    for unit in sorted({u for _, _, u in glued if u}):
        numbers = [x for x, u in shown_with_units(seen) if u == unit and x not in typed]
        for x, key, g in contradictions(numbers, [(k, t) for k, t, u in glued if u == unit]):
            problems.append(f"{rel}: it shows {x} {unit} where the glued {key!r} shows {g} {unit}")
    return problems


# --------------------------------------------------------------------------- browser

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--host-resolver-rules=MAP * ~NOTFOUND", "--window-size=1280,1024"]


def find_browser():
    """(chromium, chromedriver) paths, either None when missing."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    return chromium, driver


def browser_missing():
    """Why the browser checks cannot run here, or None."""
    chromium, driver = find_browser()
    missing = [pkg for pkg, path in (("chromium", chromium), ("chromium-driver", driver)) if not path]
    if missing:
        return ("no headless browser on this machine: install Debian's "
                + " and ".join(f"'{m}'" for m in missing))
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (requirements.txt)"
    return None


_PAGE_JS = r"""
const done = arguments[arguments.length - 1];
const spec = (arguments.length > 1 && arguments[0]) || {symbols: {}, rest: '↑', seeRow: 'see row'};
(async () => {
  const out = {url: location.href};
  const mj = window.MathJax;
  out.mathjax = !!(mj && mj.startup && mj.startup.promise);
  if (out.mathjax) {
    try { await mj.startup.promise; } catch (e) { out.mathjaxError = String(e); }
  }
  const math = [...document.querySelectorAll('span.math, div.math')];
  out.math = math.length;
  out.untypeset = math.filter(m => !m.querySelector('mjx-container'))
                      .map(m => m.textContent.trim().slice(0, 80));
  out.mjx = document.querySelectorAll('mjx-container').length;
  out.merrors = [...document.querySelectorAll('mjx-merror')]
      .map(e => (e.getAttribute('data-mjx-error') || e.textContent).slice(0, 120));
  await Promise.all([...document.images].map(img => img.complete ? null : new Promise(r => {
    img.loading = 'eager';
    img.addEventListener('load', r, {once: true});
    img.addEventListener('error', r, {once: true});
    setTimeout(r, 10000);
  })));
  out.images = [...document.images].map(i => ({src: i.getAttribute('src') || '', url: i.currentSrc || i.src,
                                              width: i.naturalWidth}));
  // Nothing wider than its column: the page, and every table, formula, figure and image
  // (code blocks may scroll). Closed dropdowns are opened first, so that what they hold is
  // measured too.
  document.querySelectorAll('details').forEach(d => { d.open = true; });
  await new Promise(r => requestAnimationFrame(() => setTimeout(r, 0)));
  const col = document.querySelector('article.bd-article') || document.querySelector('main') || document.body;
  const right = col.getBoundingClientRect().right;
  const what = el => el.tagName.toLowerCase() + (el.id ? '#' + el.id : '') + ' "'
      + (el.textContent || el.getAttribute('alt') || el.getAttribute('src') || '')
          .replace(/\s+/g, ' ').trim().slice(0, 60) + '"';
  const html = document.documentElement;
  out.page = {scroll: html.scrollWidth, client: html.clientWidth};
  out.wide = [];
  const flagged = new Set();   // what lies inside a table already reported is not reported again
  for (const el of col.querySelectorAll('table, mjx-container, div.math, figure, img')) {
    if (el.closest('pre, div.highlight, div.cell_input')) continue;
    if (el.tagName !== 'TABLE' && flagged.has(el.closest('table'))) continue;
    const box = el.getBoundingClientRect();
    if (!box.width) continue;                      // not displayed
    // inline math is measured by its box alone: MathJax's glyphs overhang an inline box
    const inline = el.tagName === 'MJX-CONTAINER' && el.getAttribute('display') !== 'true';
    const scrolls = !inline && el.clientWidth > 0 && el.scrollWidth > el.clientWidth + 2;
    const past = box.right > right + 2;
    if (scrolls || past) {
      if (el.tagName === 'TABLE') flagged.add(el);
      out.wide.push({what: what(el), scrolls, scroll: el.scrollWidth, client: el.clientWidth,
                     width: Math.round(box.width), past: Math.round(box.right - right)});
    }
  }
  // Every cell that shows a verdict (its text starts with a verdict's symbol, alone or with
  // its word, a seed count or a dagger; "↑" first for an abstract row): its classes and colour.
  out.verdictCells = [];
  for (const td of col.querySelectorAll('td')) {
    let t = td.textContent.replace(/\s+/g, ' ').trim();
    const rests = t.startsWith(spec.rest);
    if (rests) t = t.slice(spec.rest.length).trim();
    let verdict = null;
    if (rests && t.startsWith(spec.seeRow)) verdict = spec.seeRow;
    else if (t && spec.symbols[[...t][0]] !== undefined) {
      const sym = [...t][0], next = t.slice(sym.length, sym.length + 1);
      if (next === '' || next === ' ' || next === '†' || /[0-9]/.test(next)) verdict = spec.symbols[sym];
    }
    if (verdict === null) continue;
    out.verdictCells.push({verdict, rests, text: t.slice(0, 40), classes: td.className,
                           colour: getComputedStyle(td).backgroundColor});
  }
  const vm = document.getElementById('verdict-matrix');
  out.verdict = vm ? [...vm.querySelectorAll('a[href]')]
      .map(a => ({href: a.getAttribute('href'), url: a.href})) : null;
  await new Promise(r => setTimeout(r, 50));  // let late console messages arrive
  return out;
})().then(done, e => done({url: location.href, error: String(e)}));
"""


def _file_of(url: str) -> Path:
    return Path(url2pathname(urlsplit(url).path))


def _start_browser(user_data_dir):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    chromium, driver = find_browser()
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for flag in CHROMIUM_FLAGS + [f"--user-data-dir={user_data_dir}"]:
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    # An explicit driver path: Selenium Manager (which downloads) is never run.
    drv = webdriver.Chrome(options=opts, service=Service(executable_path=driver))
    drv.execute_cdp_cmd("Network.enable", {})
    drv.execute_cdp_cmd("Network.emulateNetworkConditions", {
        "offline": True, "latency": 0, "downloadThroughput": -1, "uploadThroughput": -1})
    return drv


def browse(html_dir, executed_dir=None, landing=None, pages=None, timeout=30.0, timings=None,
           symbols=None) -> list[str]:
    """Open every page of a built book in headless Chromium; return the problems.

    ``landing`` (a path relative to ``html_dir``) must carry ``#verdict-matrix``;
    by default it is where ``index.html`` redirects. ``pages`` restricts the
    pages opened (paths relative to ``html_dir``). ``timings``, a dict, receives
    the seconds spent per page. ``symbols`` maps each verdict to its table symbol
    (by default the package's). One browser serves all pages; local storage is
    cleared after each, so that every page is seen as by a first-time visitor.

    Besides what the module's docstring lists: at 1280 px, no page scrolls sideways
    and no table, formula, figure or image is wider than the article's column or
    scrolls inside it (code blocks may); every cell that shows a verdict carries the
    classes ``verdict-<verdict>`` (and ``verdict-rests`` for an abstract row), each
    verdict has one background colour on every page, and no two verdicts share one."""
    from selenium.common.exceptions import WebDriverException

    symbols = _verdict_symbols() if symbols is None else dict(symbols)
    spec = {"symbols": {sym: v for v, sym in symbols.items()}, "rest": "↑", "seeRow": "see row"}
    colours = {}   # (verdict, rests) -> {colour: first page}

    root = Path(html_dir).resolve()
    executed_dir = Path(executed_dir) if executed_dir else executed_dir_of(root)
    todo = [root / p for p in pages] if pages is not None else pages_of(root)
    if landing is None and (root / "index.html").exists():
        target = parse_page(root / "index.html").refresh
        if target:
            landing = (root / "index.html").parent.joinpath(target.split("#")[0]).resolve().relative_to(root)
    landing_path = (root / landing).resolve() if landing else None
    problems, ids_cache, landed = [], {}, False
    if landing_path is not None and not landing_path.is_file():
        problems.append(f"{landing}: the landing page is missing")

    def ids_of(path):
        if path not in ids_cache:
            ids_cache[path] = parse_page(path).ids
        return ids_cache[path]

    with tempfile.TemporaryDirectory(prefix="flexexo-chromium-") as profile:
        drv = _start_browser(profile)
        try:
            drv.set_page_load_timeout(timeout)
            drv.set_script_timeout(timeout)
            drv.get_log("browser")  # drop anything logged before the first page
            for page in todo:
                rel = page.relative_to(root).as_posix()
                t0 = time.perf_counter()
                try:
                    found, at = _visit(drv, page, timeout, spec)
                except WebDriverException as exc:
                    problems.append(f"{rel}: the browser failed: {exc.msg or exc}")
                    continue
                finally:
                    if timings is not None:
                        timings[rel] = time.perf_counter() - t0
                problems += [f"{rel}: {p}" for p in found]
                if at is None:
                    continue
                state, final = at
                problems += [f"{rel}: {p}" for p in _judge(root, executed_dir, final, state)]
                problems += [f"{rel}: {p}" for p in _width_problems(state)]
                problems += [f"{rel}: {p}" for p in _verdict_cell_problems(state, rel, colours)]
                if landing_path is not None and final == landing_path:
                    landed = True
                    problems += [f"{rel}: {p}" for p in _verdict_problems(root, final, state, ids_of)]
        finally:
            drv.quit()
    if landing_path is not None and landing_path.is_file() and not landed:
        problems.append(f"{landing}: the landing page was not opened")
    return problems + _colour_problems(colours)


def _width_problems(state) -> list[str]:
    problems = []
    page = state.get("page") or {}
    if page and page["scroll"] > page["client"] + 1:
        problems.append(f"the page scrolls sideways: {page['scroll']} px of content in a "
                        f"{page['client']} px window")
    for w in state.get("wide", []):
        if w.get("scrolls"):
            problems.append(f"{w['what']} is wider than its column: {w['scroll']} px of content "
                            f"in {w['client']} px, behind a sideways scroll")
        else:
            problems.append(f"{w['what']} is wider than its column: {w['width']} px wide, "
                            f"{w['past']} px past the column's edge")
    return problems


def _verdict_cell_problems(state, rel, colours) -> list[str]:
    problems = []
    for cell in state.get("verdictCells", []):
        want = ["verdict-" + cell["verdict"].replace(" ", "-")] + (["verdict-rests"] if cell["rests"] else [])
        missing = [c for c in want if c not in cell["classes"].split()]
        if missing:
            problems.append(f"a cell showing {cell['text']!r} lacks the class {' '.join(missing)}")
        colours.setdefault((cell["verdict"], cell["rests"]), {}).setdefault(cell["colour"], rel)
    return problems


def _colour_problems(colours) -> list[str]:
    problems, owner = [], {}
    for (verdict, rests), seen in sorted(colours.items()):
        what = ("an abstract row's " if rests else "") + repr(verdict)
        if len(seen) > 1:
            problems.append(f"{what} has {len(seen)} colours: "
                            + "; ".join(f"{c} on {page}" for c, page in seen.items()))
        for colour, page in seen.items():
            if colour in ("transparent", "rgba(0, 0, 0, 0)"):
                problems.append(f"{page}: {what} is not coloured")
            elif not rests and verdict != "see row":
                if colour in owner and owner[colour] != verdict:
                    problems.append(f"{what} and {owner[colour]!r} share the colour {colour}")
                owner.setdefault(colour, verdict)
    return problems


def _visit(drv, page, timeout, spec=None):
    """Load one page (following a redirect) as a first-time visitor; return its
    problems and (the page's state, the path finally shown), or None."""
    from selenium.common.exceptions import TimeoutException
    from selenium.webdriver.support.ui import WebDriverWait

    problems = []
    drv.get(page.as_uri())
    refresh = parse_page(page).refresh
    if refresh:
        want = urljoin(page.as_uri(), refresh).split("#")[0]
        try:
            WebDriverWait(drv, min(timeout, 10)).until(lambda d: d.current_url.split("#")[0] == want)
        except TimeoutException:
            return [f"does not redirect to {refresh} (stays at {drv.current_url})"], None
        WebDriverWait(drv, timeout).until(
            lambda d: d.execute_script("return document.readyState") == "complete")
    state = drv.execute_async_script(_PAGE_JS, spec)
    for entry in drv.get_log("browser"):
        if entry.get("level") == "SEVERE":
            problems.append(f"console error: {entry.get('message', '')[:300]}")
    drv.execute_script("try { localStorage.clear(); sessionStorage.clear(); } catch (e) {}")
    if state.get("error"):
        problems.append(f"the page check failed: {state['error']}")
        return problems, None
    final = _file_of(state["url"]).resolve()
    return problems, (state, final)


def _judge(root, executed_dir, final, state) -> list[str]:
    problems = []
    if state["math"]:
        if not state["mathjax"]:
            n = state["math"]
            problems.append(f"has {n} math element{'s' if n != 1 else ''} but MathJax did not load")
        elif state.get("mathjaxError"):
            problems.append(f"MathJax failed: {state['mathjaxError']}")
        if state["mathjax"] and state["untypeset"]:
            problems.append(f"{len(state['untypeset'])} of {state['math']} math elements were not "
                            f"typeset, the first: {state['untypeset'][0]!r}")
        for err in state["merrors"]:
            problems.append(f"MathJax error: {err}")
    shown = 0
    for img in state["images"]:
        if not img["width"]:
            problems.append(f"image {img['src']} did not load")
        if OUTPUT_IMAGE.match(posixpath.basename(urlsplit(img["src"]).path)):
            shown += 1
    try:
        doc = final.relative_to(root).with_suffix("").as_posix()
    except ValueError:
        return problems + [f"left the book for {state['url']}"]
    want = expected_figures(root, doc, executed_dir)
    if shown != want:
        problems.append(f"shows {shown} figure{'s' if shown != 1 else ''} but its notebook "
                        f"drew {want} for it")
    return problems


def _verdict_problems(root, final, state, ids_of) -> list[str]:
    links = state.get("verdict")
    if links is None:
        return ["has no element with id 'verdict-matrix'"]
    problems = []
    for link in links:
        parts = urlsplit(link["url"])
        if parts.scheme != "file":
            problems.append(f"verdict-matrix links outside the book: {link['href']}")
            continue
        target = _file_of(link["url"]).resolve()
        if not target.is_file() or root not in target.parents:
            problems.append(f"verdict-matrix link {link['href']}: no page {target}")
            continue
        frag = unquote(parts.fragment)
        if frag and frag not in ids_of(target):
            problems.append(f"verdict-matrix link {link['href']}: no anchor #{frag} "
                            f"in {target.relative_to(root)}")
    return problems


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--browser"]
    if len(args) != 1:
        raise SystemExit("usage: check_book.py HTML_DIR [--browser]")
    found = check(args[0])
    if "--browser" in sys.argv[1:]:
        why = browser_missing()
        if why:
            found.append(why)
        else:
            spent = {}
            found += browse(args[0], timings=spent)
            print(f"browser: {len(spent)} pages in {sum(spent.values()):.1f} s", file=sys.stderr)
    for line in found:
        print(line)
    if found:
        raise SystemExit(1)
    print(f"{args[0]}: every script is local; math renders offline; no page shows a warning, "
          "an error or stderr; every figure is there")
