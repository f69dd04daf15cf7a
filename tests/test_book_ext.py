"""The book's Sphinx extensions on fragments of pages: every verdict cell gets its verdict's
class, and the book's own equation numbers read (B1), (B2), … and its figures Figure B1, …"""
import re

import pytest

from flexexo.reproduction.rules import VERDICT_LABELS
from flexexo.reproduction.tables import COLOURS


@pytest.fixture(scope="module")
def vc(load_module):
    return load_module("book/_ext/verdict_cells.py")


@pytest.fixture(scope="module")
def eq(load_module):
    return load_module("book/_ext/equation_numbers.py")


@pytest.mark.parametrize("text, want", [
    ("✔ reproduced", ("reproduced", False)),
    ("✔ reproduced (17 of 20 seeds) †", ("reproduced", False)),
    ("? inconclusive", ("inconclusive", False)),
    ("⊘ not testable", ("not testable", False)),
    ("✘ not reproduced", ("not reproduced", False)),
    ("◐", ("partly", False)),
    ("✔ 17/20", ("reproduced", False)),
    ("✘†", ("not reproduced", False)),
    ("↑ ✔ reproduced", ("reproduced", True)),
    ("↑ ⊘", ("not testable", True)),
    ("↑ see row", ("see row", True)),
    ("  ✔\n reproduced ", ("reproduced", False)),
    # the stability chapters' checks: ✔ holds, ◐ holds in part, ✘ fails, with what decided
    ("✔ holds", ("reproduced", False)), ("◐ holds in part", ("partly", False)),
    ("✘ fails", ("not reproduced", False)), ("✘ violated", ("not reproduced", False)),
    ("✔ -0.64", ("reproduced", False)), ("✘ +0.98", ("not reproduced", False)),
    ("2.5 s", None), ("", None), ("↑", None), ("✔x", None), ("?why", None),
    ("not testable", None), ("reproduced", None), ("the claim (✘ → ✔)", None),
])
def test_a_cell_shows_the_verdict_its_text_starts_with(vc, text, want):
    assert vc.verdict_of(text) == want


def test_every_label_is_recognised_and_the_symbols_are_distinct(vc):
    symbols = [label.split(" ", 1)[0] for label in VERDICT_LABELS.values()]
    assert len(set(symbols)) == len(symbols), symbols
    for verdict, label in VERDICT_LABELS.items():
        assert vc.verdict_of(label)[0] == verdict


def test_mark_adds_the_classes_and_keeps_the_rest(vc):
    body = ('<table><tr><td class="text-center"><p><strong>✔ reproduced</strong><br/>1.2 s</p></td>'
            '<td>3.4</td><td style="background:#fff">↑ <a href="#x">⊘</a></td>'
            "<td>? <small>3/20</small>†</td></tr></table>")
    out = vc.mark(body)
    assert '<td class="text-center verdict verdict-reproduced">' in out
    assert "<td>3.4</td>" in out
    assert '<td style="background:#fff" class="verdict verdict-not-testable verdict-rests verdict-short">' in out
    assert '<td class="verdict verdict-inconclusive verdict-short">' in out
    assert re.sub(r' class="[^"]*"', "", out) == re.sub(r' class="[^"]*"', "", body)


def test_the_stylesheet_colours_every_verdict_from_the_one_table(vc):
    css = vc.stylesheet()
    for verdict, colour in COLOURS.items():
        assert f"td.{vc.slug(verdict)} {{ background-color: {colour} !important; }}" in css
    assert len(set(COLOURS.values())) == len(COLOURS)


def test_the_book_numbers_its_own_equations_with_a_B(eq):
    body = ('<div class="math"><span class="eqno">(1)<a class="headerlink" href="#eq-a">#</a></span>'
            "\\[x\\tag{12}\\]</div><span class=\"eqno\">(2.3)</span> (4) in prose")
    out = eq.prefix_numbers(body)
    assert '<span class="eqno">(B1)<a class="headerlink"' in out
    assert '<span class="eqno">(B2.3)</span>' in out
    assert "\\tag{12}" in out and "(4) in prose" in out


def _glossary_terms():
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "book" / "glossary.md").read_text()
    block = text.split("```{glossary}", 1)[1].split("```", 1)[0]
    return {line.strip() for line in block.splitlines() if line.strip() and not line.startswith(" ")}


def test_the_glossary_defines_the_words_of_the_matrices_and_their_legend():
    """Every {term} the legend links, every kind of column the matrices show, the history
    column's label and every verdict are glossary terms."""
    import re

    from flexexo.reproduction.rules import VERDICTS
    from flexexo.reproduction.scenarios import SCENARIOS
    from flexexo.reproduction.tables import legend

    terms = _glossary_terms()
    linked = {m.split("<")[-1].rstrip(">").strip() for m in re.findall(r"\{term\}`([^`]+)`", legend())}
    want = linked | {"rung", "reading", "scenario", "holds up to"} | set(VERDICTS)
    want |= {s.label for s in SCENARIOS if s.kind == "history"}
    assert want <= terms, sorted(want - terms)


@pytest.fixture(scope="module")
def tc(load_module):
    return load_module("book/_ext/table_cells.py")


def test_cells_of_short_words_keep_them_whole(tc):
    body = ("<table><tr><th>severity</th><th>a very long name flexexo.reproduction.report.headline</th>"
            '</tr><tr><td class="x">none</td><td>lost at 1.46 s</td><td><p>R1</p></td><td></td></tr></table>')
    out = tc.whole_words(body)
    assert '<th class="words-whole">severity</th>' in out
    assert "<th>a very long name flexexo.reproduction.report.headline</th>" in out
    assert '<td class="x words-whole short-cell">none</td>' in out
    assert '<td class="words-whole">lost at 1.46 s</td>' in out
    assert '<td class="words-whole short-cell"><p>R1</p></td>' in out
    assert "<td></td>" in out


def test_the_configuration_numbers_the_books_own_figures_with_a_B(eq):
    """The book's configuration gives figures and tables the B, and the extension refuses one
    that does not (Sphinx's default "Fig. %s" reads like the paper's Figure 4)."""
    import types
    from pathlib import Path

    import yaml

    config = yaml.safe_load((Path(__file__).resolve().parent.parent / "_config.yml").read_text())
    sphinx = config["sphinx"]["config"]
    assert sphinx["numfig"] is True
    assert sphinx["numfig_format"]["figure"] == "Figure B%s" == eq.NUMFIG_FORMATS["figure"]
    assert sphinx["numfig_format"]["table"] == "Table B%s" == eq.NUMFIG_FORMATS["table"]
    eq._check_format(None, types.SimpleNamespace(math_eqref_format=sphinx["math_eqref_format"],
                                                 numfig_format=sphinx["numfig_format"]))
    for bad in ({}, {"figure": "Fig. %s", "table": "Table B%s"}, {"figure": "Figure B%s"}):
        with pytest.raises(ValueError, match="numfig_format"):
            eq._check_format(None, types.SimpleNamespace(math_eqref_format="(B{number})",
                                                         numfig_format=bad))
