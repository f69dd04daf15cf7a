"""The package's layers: what may import what, no import cycle, modules of a readable size.

The layers, lowest first: the private base modules (``_version``,
``_validation``, ``_compile``, ``_manifest``), ``model``, ``paper``, ``control``,
``sim``, then ``analysis`` and ``export`` side by side (neither imports the
other), ``reproduction``, ``studies``, the command line and the package's face. A module
imports only from lower layers or from its own subpackage. Every import counts,
including those deferred into a function: a deferred import up the layers is
still a dependency up the layers.
"""
from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "flexexo"

#: layer of each top-level part of the package; equal ranks in different parts do not mix
# (the command line sits above the face, whose names it uses)
RANKS = {"_version": 0.0, "_validation": 0.1, "_compile": 0.2, "_manifest": 0.3, "model": 1,
         "paper": 2, "control": 3, "sim": 4, "analysis": 5, "export": 5, "reproduction": 6,
         "studies": 6.5, "": 7, "cli": 8, "__main__": 9}
#: the largest module, in lines
MAX_LINES = 700


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py")) if "generated" not in p.parts}


MODULES = _modules()


def _is_module(name: str) -> bool:
    return name in MODULES


def _imports(name: str, path: Path) -> set[str]:
    """The package's modules that ``name`` imports (anywhere in its source)."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "flexexo" or alias.name.startswith("flexexo."):
                    found.add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = importlib.util.resolve_name("." * node.level + base, package)
            if not (base == "flexexo" or base.startswith("flexexo.")):
                continue
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.add(sub if _is_module(sub) else base)
    return found - {name}


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _part(name: str) -> str:
    """``model`` for ``flexexo.model.dynamics``, ``""`` for the package's face."""
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_every_part_has_a_rank():
    assert {_part(n) for n in MODULES} == set(RANKS)


def upward(graph: dict) -> dict:
    """``{module: [imports from its own layer (another part) or above]}``, for the modules that have any."""
    out = {}
    for name, deps in graph.items():
        here = _part(name)
        wrong = sorted(d for d in deps if _part(d) != here and RANKS[_part(d)] >= RANKS[here])
        if wrong:
            out[name] = wrong
    return out


def cycles(graph: dict) -> list:
    """The import cycles of ``graph`` that a depth-first walk meets, each as a closed path."""
    state, stack, found = {}, [], []

    def visit(n):
        state[n] = "open"
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == "open":
                found.append(stack[stack.index(m):] + [m])
            elif m not in state:
                visit(m)
        stack.pop()
        state[n] = "done"

    for n in sorted(graph):
        if n not in state:
            visit(n)
    return found


@pytest.mark.parametrize("name", sorted(MODULES))
def test_imports_go_down_the_layers(name):
    wrong = upward({name: GRAPH[name]}).get(name)
    assert not wrong, f"{name} (layer {_part(name) or 'face'}) imports from its layer or above: {wrong}"


def test_the_import_graph_has_no_cycle():
    found = cycles(GRAPH)
    assert not found, "import cycles: " + "; ".join(" -> ".join(c) for c in found)


def test_the_checks_find_a_cycle_and_imports_up_or_across():
    """The checks on made-up graphs: each flags what it is for, and only that."""
    made_up = {"flexexo.sim.a": {"flexexo.sim.b", "flexexo.model.params"},
               "flexexo.sim.b": {"flexexo.sim.a"},
               "flexexo.control.c": {"flexexo.reproduction.d"},
               "flexexo.analysis.e": {"flexexo.export.f"}, "flexexo.export.f": set(),
               "flexexo.reproduction.d": {"flexexo.model.params"}, "flexexo.model.params": set()}
    assert cycles(made_up) == [["flexexo.sim.a", "flexexo.sim.b", "flexexo.sim.a"]]
    assert upward(made_up) == {"flexexo.control.c": ["flexexo.reproduction.d"],
                               "flexexo.analysis.e": ["flexexo.export.f"]}
    # the real graph is the one the package's files give: the face imports every layer
    assert {"flexexo.model", "flexexo.sim"} <= GRAPH["flexexo"]


#: Layers inside ``studies``, lowest first: the study folder; sweeps; maps and tuning side by
#: side (a map judges points, a tuning tunes gains: neither uses the other); Monte Carlo
#: (plants judged as a map's points); a study file of any kind and the overview on top.
STUDY_RANKS = {"store": 0, "sweep": 1, "maps": 2, "tuning": 2, "montecarlo": 3, "study": 4,
               "overview": 4}


def _study_part(name: str) -> str:
    """``maps`` for ``flexexo.studies.maps.run``."""
    return name.split(".")[2]


def test_every_part_of_the_studies_has_a_rank():
    assert {_study_part(n) for n in MODULES if n.startswith("flexexo.studies.")} == set(STUDY_RANKS)


@pytest.mark.parametrize("name", sorted(n for n in MODULES if n.startswith("flexexo.studies.")))
def test_the_studies_import_down_their_own_layers(name):
    here = _study_part(name)
    wrong = sorted(d for d in GRAPH[name] if d.startswith("flexexo.studies.")
                   and _study_part(d) != here and STUDY_RANKS[_study_part(d)] >= STUDY_RANKS[here])
    assert not wrong, f"{name} ({here}) imports from its own layer of the studies or above: {wrong}"


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_module_is_over_the_size_limit(name):
    n = len(MODULES[name].read_text().splitlines())
    assert n <= MAX_LINES, f"{name}: {n} lines, more than {MAX_LINES}: split it by concept"


@pytest.mark.parametrize("name", sorted(n for n, p in MODULES.items() if p.name == "__init__.py"))
def test_a_face_only_hands_names_on(name):
    """A subpackage's ``__init__`` holds its docstring, imports and ``__all__``: no code."""
    tree = ast.parse(MODULES[name].read_text())
    body = tree.body[1:] if tree.body and isinstance(tree.body[0], ast.Expr) else tree.body
    other = [type(n).__name__ for n in body
             if not isinstance(n, (ast.Import, ast.ImportFrom))
             and not (isinstance(n, ast.Assign) and [t.id for t in n.targets] == ["__all__"])
             and not (isinstance(n, ast.AugAssign) and n.target.id == "__all__")]
    assert not other, f"{name}: {other}"
