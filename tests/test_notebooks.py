"""The book's sources: numbers in prose come from code, notebooks use only the public API.

A numeral in a Markdown cell (or a page of ``book/``) is accepted only
* inside math, a code span, a role (``{glue:text}`…```, ``{doc}`…```) or a label, or
* as part of a reference to the paper: ``Eq. (9)``, ``Eqs. (4)–(7)``, ``Table 2``,
  ``Figure 4``, ``Section 2.2``, ``Case 1``, ``Lemma 3``, ``Theorem 1``, …, or
* in a sentence that cites the paper's equation, table, figure, section or case
  it quotes from.
Everything else must be glued from a computation.
"""
import ast
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb")) + sorted((ROOT / "book").glob("*.ipynb"))
PAGES = sorted((ROOT / "book").glob("*.md"))

_REF = (r"(?:Eqs?\.|Equations?|Tables?|Figures?|Fig\.|Sections?|Cases?|Lemmas?|Theorem|Remark|"
        r"Definition|Assumption|contributions?|Chapter|Part)")
_REF_TOKEN = re.compile(_REF + r"\s*\(?\d+(?:\.\d+)?[a-c]?\)?(?:\s*(?:[–,-]|and|or)\s*\(?\d+[a-c]?\)?)*")
#: Names that hold a digit but are not counts or measurements: joint 1, motor 2, Case-4,
#: seed 0, d2, k1, q_r1.
_NAMES = re.compile(r"\b(?:[Jj]oints?|[Mm]otors?|[Ll]inks?|Case|[Ss]eed)[ -]\d\b|\b[A-Za-z_]+\d+[A-Za-z_\d]*\b"
                    r"|\b\d[A-Za-z]\b")
_STRIP = [
    re.compile(r"\$\$.*?\$\$", re.S),          # display math
    re.compile(r"\$[^$]*\$"),                   # inline math
    re.compile(r"```.*?```", re.S),             # fenced code
    re.compile(r"\{[a-z:-]+\}`[^`]*`"),         # roles: glue, doc, ref, cite, eq
    re.compile(r"`[^`]*`"),                     # code spans
    re.compile(r"^\([\w-]+\)=\s*$", re.M),      # labels
    re.compile(r"^:::.*$|^:[a-z]+:.*$", re.M),  # directive fences and options
    re.compile(r"\]\([^)]*\)"),                 # link targets
    re.compile(r"<[^>]+>"),                     # html
]


def markdown_sources():
    for nb in NOTEBOOKS:
        for i, cell in enumerate(json.loads(nb.read_text())["cells"]):
            if cell["cell_type"] == "markdown":
                yield f"{nb.name} cell {i}", "".join(cell["source"])
    for page in PAGES:
        yield page.name, page.read_text()


def unglued_numerals(text: str) -> list:
    """Sentences of ``text`` holding a numeral that is neither glued nor a cited quote."""
    for pat in _STRIP:
        text = pat.sub(" ", text)
    text = _REF_TOKEN.sub(" ⟨ref⟩ ", text)
    text = _NAMES.sub(" ", text)
    text = re.sub(r"\b(e\.g|i\.e|cf|vs|etc)\.", r"\1", text)
    bad = []
    for sentence in re.split(r"(?<=[.!?:;])\s+|\n\s*\n|\n[-*] ", text):
        if re.search(r"\d", sentence) and "⟨ref⟩" not in sentence:
            bad.append(" ".join(sentence.split()))
    return bad


def test_the_checker_catches_typed_numbers():
    assert unglued_numerals("The PID goes unstable within the first 1.7 s.")
    assert not unglued_numerals("The PID goes unstable after {glue:text}`pid_t` s.")
    assert not unglued_numerals("Table 2 prints $k_1 = 40$ and Eq. (9) uses it.")
    assert not unglued_numerals("The paper: *“the PID has 11% overshoot”* (Section 4, Case 1).")
    assert unglued_numerals("The paper says the PID has 11% overshoot.")


@pytest.mark.parametrize("where, text", list(markdown_sources()), ids=lambda x: x if len(x) < 40 else "")
def test_no_typed_numbers_in_prose(where, text):
    bad = unglued_numerals(text)
    assert not bad, f"{where}: numbers typed in prose (glue them or cite the paper): {bad}"


def _private_uses(code: str) -> list:
    code = "\n".join(line for line in code.splitlines() if not line.lstrip().startswith(("%", "!")))
    tree = ast.parse(code)
    names = set()
    bad = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "flexexo":
                    names.add(a.asname or a.name.split(".")[0])
                    if any(p.startswith("_") for p in a.name.split(".")):
                        bad.append(a.name)
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "flexexo":
            if any(p.startswith("_") for p in node.module.split(".")):
                bad.append(node.module)
            for a in node.names:
                names.add(a.asname or a.name)
                if a.name.startswith("_"):
                    bad.append(f"{node.module}.{a.name}")
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            base = node.value
            while isinstance(base, ast.Attribute):
                base = base.value
            if isinstance(base, ast.Name) and base.id in names:
                bad.append(ast.unparse(node))
    return bad


def test_the_private_name_checker_works():
    assert _private_uses("from flexexo import reproduce\nreproduce._clean(1)") == ["reproduce._clean"]
    assert _private_uses("import flexexo as fx\nfx.simulation._rk4") == ["fx.simulation._rk4"]
    assert _private_uses("from flexexo.sim.simulation import _rk4") == ["flexexo.sim.simulation._rk4"]
    assert _private_uses("import flexexo as fx\nfx.simulate") == []


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_notebooks_use_only_the_public_api(nb):
    cells = json.loads(nb.read_text())["cells"]
    code = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
    assert _private_uses(code) == [], f"{nb.name} uses private names"


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_notebooks_are_committed_without_outputs(nb):
    for cell in json.loads(nb.read_text())["cells"]:
        if cell["cell_type"] == "code":
            assert cell.get("outputs", []) == [] and cell.get("execution_count") is None, nb.name


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_notebooks_are_valid_nbformat(nb):
    """Valid under nbformat's own schema, cell ids included (a missing id is a warning today)."""
    import warnings

    import nbformat

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        nbformat.validate(nbformat.read(nb, as_version=4))


def test_notebooks_select_the_inline_backend():
    """Each notebook's first code cell selects the inline backend, whatever MPLBACKEND says."""
    for nb in NOTEBOOKS:
        first = next(c for c in json.loads(nb.read_text())["cells"] if c["cell_type"] == "code")
        assert "".join(first["source"]).startswith("%matplotlib inline"), nb.name


def test_a_notebook_run_under_agg_still_has_its_figure(tmp_path):
    """Executed with MPLBACKEND=Agg in its environment, a chapter still produces its image."""
    import os
    import shutil

    import nbformat
    from nbclient import NotebookClient

    src = ROOT / "notebooks" / "40_interactive.ipynb"
    shutil.copy(src, tmp_path / src.name)
    nb = nbformat.read(tmp_path / src.name, as_version=4)
    old = os.environ.get("MPLBACKEND")
    os.environ["MPLBACKEND"] = "Agg"   # the kernel inherits it
    try:
        NotebookClient(nb, timeout=300, resources={"metadata": {"path": str(tmp_path)}}).execute()
    finally:
        if old is None:
            os.environ.pop("MPLBACKEND")
        else:
            os.environ["MPLBACKEND"] = old
    # a glued figure is stored as "application/papermill.record/image/png"
    images = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if any(k.endswith("image/png") for k in o.get("data", {}))]
    assert images, "no image output: the notebook did not select the inline backend"


CASE_CHAPTERS = [ROOT / "notebooks" / f"{n}.ipynb" for n in ("11_case1", "12_case2", "13_case3", "14_case4")]


@pytest.mark.parametrize("nb", CASE_CHAPTERS, ids=lambda p: p.name)
def test_a_case_chapter_is_its_prose_and_a_few_calls(nb):
    """At most 15 lines of code in all, none over 100 characters (flexexo.reproduction.case_page)."""
    cells = json.loads(nb.read_text())["cells"]
    lines = [line for c in cells if c["cell_type"] == "code"
             for line in "".join(c["source"]).splitlines() if line.strip()]
    assert len(lines) <= 15, f"{nb.name}: {len(lines)} lines of code"
    assert all(len(line) <= 100 for line in lines), [line for line in lines if len(line) > 100]


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_no_notebook_spells_the_reproduction_folder(nb):
    """The folder is found in one place, flexexo.reproduction.reproduce.book_reproduction."""
    cells = json.loads(nb.read_text())["cells"]
    code = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
    assert "_build" not in code and "reproduction\")" not in code, nb.name


_SHOWN_GLUE = re.compile(r"glue\([^)]*display=True\)|\.figures\(\)")


@pytest.mark.parametrize("nb_path", NOTEBOOKS, ids=lambda p: p.stem)
def test_a_figure_shown_in_jupyter_is_shown_once_in_the_book(nb_path):
    """A cell that displays a glued figure (so that Jupyter shows it) is tagged remove-output:
    the book then shows the figure once, where the text places it with {glue:figure}."""
    cells = json.loads(nb_path.read_text())["cells"]
    bad = [c.get("id") for c in cells if c["cell_type"] == "code"
           and _SHOWN_GLUE.search("".join(c["source"]))
           and "remove-output" not in c["metadata"].get("tags", [])]
    assert not bad, f"{nb_path.name}: cells {bad} display a glued figure without remove-output"
    # a figure glued without display (its cell shows other outputs) is displayed by the next
    # cell, which the book removes
    code = [c for c in cells if c["cell_type"] == "code"]
    hidden = [i for i, c in enumerate(code)
              if re.search(r"glue\([^)]*fig[^)]*display=False\)", "".join(c["source"]))]
    unshown = [code[i].get("id") for i in hidden
               if i + 1 >= len(code) or "display(fig" not in "".join(code[i + 1]["source"])
               or "remove-cell" not in code[i + 1]["metadata"].get("tags", [])]
    assert not unshown, f"{nb_path.name}: cells {unshown} glue a figure that Jupyter never shows"
