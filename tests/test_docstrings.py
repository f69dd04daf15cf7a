"""Every public function and class documents its parameters, numpydoc style.

In the spirit of python-control's ``tests/docstrings_test.py``: the API
reference is generated from the docstrings (sphinx autodoc + napoleon), so a
parameter that the signature has and the docstring does not list is a hole in
the reference, and a listed parameter that the signature lacks is a lie.

What is checked, for each module below:

* the public names: ``__all__`` where the module defines it; otherwise (a
  module without ``__all__``) every public name (no leading ``_``) that the
  module itself defines;
* of those, every function or class defined in flexexo:

  - a function's ``Parameters`` (or ``Other Parameters``) section lists every
    parameter of :func:`inspect.signature` (``self``/``cls`` excepted,
    ``*args`` as ``*args`` and ``**kwargs`` as ``**kwargs``) and nothing else;
    a function without parameters needs no section. A function whose return
    annotation is not ``None`` also needs a ``Returns`` or ``Yields`` section
    (without an annotation, nothing is required);
  - a class's docstring lists every ``__init__`` parameter (for a dataclass,
    every field) under ``Parameters`` or ``Attributes``, and its
    ``Parameters`` section lists nothing that is neither; each public method
    (no leading ``_``, defined in flexexo, not a property; the methods that
    :mod:`dataclasses` generates are all dunders) is checked like a function.

The sections are parsed here, without numpydoc: a section is a title line
followed by a line of dashes; an entry is a line at the section's indentation,
``name``, ``name : type`` or ``name1, name2 : type`` (each name documented).
"""
from __future__ import annotations

import dataclasses
import functools
import importlib
import inspect
import re

import pytest

def _public_modules() -> tuple[str, ...]:
    """Every public module of the package, found by walking it (no list to forget a module in).

    Private modules (a leading ``_``), the generated code, the command line and
    the subpackages' faces (which only hand names on) are left out.
    """
    import pkgutil

    import flexexo

    found = []
    for info in pkgutil.walk_packages(flexexo.__path__, "flexexo."):
        parts = info.name.split(".")
        if info.ispkg or any(p.startswith("_") for p in parts) or "generated" in parts:
            continue
        found.append(info.name)
    return tuple(sorted(found))


MODULES = _public_modules()

PARAMETER_SECTIONS = ("Parameters", "Other Parameters")
RETURN_SECTIONS = ("Returns", "Yields")

_DASHES = re.compile(r"^\s*-{3,}\s*$")
_NAME = re.compile(r"^\*{0,2}[A-Za-z_]\w*$")


# --------------------------------------------------------------------------- parsing

def parse_sections(doc: str | None) -> dict[str, list[str]]:
    """Numpydoc sections of ``doc``: title -> the lines of its body.

    A section starts at a non-blank line followed by a line of (3 or more)
    dashes and ends where the next section starts. Each body line keeps its
    indentation relative to the section title.
    """
    lines = inspect.cleandoc(doc or "").splitlines()
    starts = [i for i in range(len(lines) - 1)
              if lines[i].strip() and not _DASHES.match(lines[i]) and _DASHES.match(lines[i + 1])]
    sections = {}
    for k, i in enumerate(starts):
        end = starts[k + 1] if k + 1 < len(starts) else len(lines)
        indent = len(lines[i]) - len(lines[i].lstrip())
        body = [ln[indent:] if ln[:indent].strip() == "" else ln.lstrip() for ln in lines[i + 2:end]]
        sections[lines[i].strip()] = body
    return sections


def entry_names(body: list[str]) -> tuple[list[str], list[str]]:
    """Names documented by the entries of a section body, and malformed entries.

    An entry is a line at the section's indentation: ``name``, ``name : type``
    or ``a, b : type``. Backslashes (``\\*args``) are ignored.
    """
    names, malformed = [], []
    for line in body:
        if not line.strip() or line[0].isspace():
            continue
        head = line.split(" : ", 1)[0].strip().rstrip(":").strip()
        parts = [p.strip().replace("\\", "") for p in head.split(",")]
        if all(_NAME.match(p) for p in parts):
            names.extend(parts)
        else:
            malformed.append(line.strip())
    return names, malformed


# --------------------------------------------------------------------------- checks

def _signature_names(func) -> list[str]:
    sig = inspect.signature(func)
    out = []
    for i, (name, par) in enumerate(sig.parameters.items()):
        if i == 0 and name in ("self", "cls"):
            continue
        if par.kind is inspect.Parameter.VAR_POSITIONAL:
            name = "*" + name
        elif par.kind is inspect.Parameter.VAR_KEYWORD:
            name = "**" + name
        out.append(name)
    return out


def _returns_something(func) -> bool:
    ann = inspect.signature(func).return_annotation
    if ann is inspect.Signature.empty:
        return False
    if isinstance(ann, str):  # postponed evaluation: "None", or "'None'" for -> "None"
        return ann.strip().strip("'\"") != "None"
    return ann not in (None, type(None))


def _documented(sections, titles):
    names, malformed = [], []
    for title in titles:
        n, m = entry_names(sections.get(title, []))
        names += n
        malformed += m
    return names, malformed


def check_function(func, name: str | None = None) -> list[str]:
    """Problems with the docstring of ``func``; empty when it is complete."""
    name = name or f"{func.__module__}.{func.__qualname__}"
    doc = inspect.getdoc(func)
    sections = parse_sections(doc)
    wanted = _signature_names(func)
    listed, malformed = _documented(sections, PARAMETER_SECTIONS)
    problems = []
    if wanted and not any(t in sections for t in PARAMETER_SECTIONS):
        problems.append(f"{name}: no 'Parameters' section; undocumented: {', '.join(wanted)}")
    else:
        missing = [p for p in wanted if p not in listed]
        extra = [p for p in listed if p not in wanted]
        if missing:
            problems.append(f"{name}: parameters not documented: {', '.join(missing)}")
        if extra:
            problems.append(f"{name}: documented parameters not in the signature: "
                            f"{', '.join(extra)}")
    if malformed:
        problems.append(f"{name}: malformed parameter entries: {malformed}")
    if _returns_something(func) and not any(t in sections for t in RETURN_SECTIONS):
        problems.append(f"{name}: returns {inspect.signature(func).return_annotation!s} "
                        f"but has no 'Returns' section")
    return problems


def check_class(cls, name: str | None = None) -> list[str]:
    """Problems with the class docstring of ``cls`` (not its methods)."""
    name = name or f"{cls.__module__}.{cls.__qualname__}"
    sections = parse_sections(inspect.getdoc(cls))
    try:
        wanted = _signature_names(cls)
    except (TypeError, ValueError):  # no introspectable signature
        wanted = []
    if dataclasses.is_dataclass(cls):
        wanted += [f.name for f in dataclasses.fields(cls) if f.name not in wanted]
    params, bad_p = _documented(sections, PARAMETER_SECTIONS)
    attrs, bad_a = _documented(sections, ("Attributes",))
    problems = []
    missing = [p for p in wanted if p not in params + attrs]
    if missing:
        problems.append(f"{name}: constructor parameters/fields not documented: "
                        f"{', '.join(missing)}")
    extra = [p for p in params if p not in wanted]
    if extra:
        problems.append(f"{name}: documented parameters not in the signature: {', '.join(extra)}")
    if bad_p + bad_a:
        problems.append(f"{name}: malformed parameter entries: {bad_p + bad_a}")
    return problems


def _in_flexexo(obj, package: str = "flexexo") -> bool:
    return (getattr(obj, "__module__", None) or "").split(".")[0] == package


def public_methods(cls, package: str = "flexexo"):
    """``(name, function)`` of the public methods of ``cls`` defined in ``package``."""
    out = []
    for attr in sorted(dir(cls)):
        if attr.startswith("_"):
            continue
        raw = inspect.getattr_static(cls, attr)
        if isinstance(raw, (property, functools.cached_property)):
            continue
        if not isinstance(raw, (staticmethod, classmethod)) and not inspect.isfunction(raw):
            continue
        func = getattr(cls, attr)
        if _in_flexexo(inspect.unwrap(func), package):
            out.append((attr, func))
    return out


def public_names(mod) -> list[str]:
    names = getattr(mod, "__all__", None)
    if names is None:
        names = [n for n, obj in vars(mod).items()
                 if not n.startswith("_") and getattr(obj, "__module__", None) == mod.__name__]
    return list(names)


def _collect():
    """``(id, kind, object, owner)`` for every object to check, each once."""
    items, seen = [], set()
    for modname in MODULES:
        mod = importlib.import_module(modname)
        for name in public_names(mod):
            obj = getattr(mod, name)
            if inspect.isclass(obj) and _in_flexexo(obj):
                key = (obj.__module__, obj.__qualname__)
                if key in seen:
                    continue
                seen.add(key)
                items.append((f"{obj.__module__}.{obj.__qualname__}", "class", obj, None))
                for attr, meth in public_methods(obj):
                    mkey = (key, attr)
                    if mkey not in seen:
                        seen.add(mkey)
                        items.append((f"{obj.__module__}.{obj.__qualname__}.{attr}", "method",
                                      meth, obj))
            elif inspect.isfunction(inspect.unwrap(obj)) and _in_flexexo(inspect.unwrap(obj)):
                key = (obj.__module__, obj.__qualname__)
                if key in seen:
                    continue
                seen.add(key)
                items.append((f"{obj.__module__}.{obj.__qualname__}", "function", obj, None))
    return items


ITEMS = _collect()


@pytest.mark.parametrize("label, kind, obj, owner", ITEMS, ids=[i[0] for i in ITEMS])
def test_docstring_documents_parameters(label, kind, obj, owner):
    problems = check_class(obj, label) if kind == "class" else check_function(obj, label)
    assert not problems, "\n".join(problems)


def test_every_module_contributes():
    """Each listed module imports and has something public to check."""
    modules = {obj.__module__ for _, _, obj, _ in ITEMS}
    assert len(MODULES) >= 30 and "flexexo.sim.simulation" in MODULES
    assert modules == set(MODULES), sorted(set(MODULES) - modules)


# --------------------------------------------------------------------------- the checker itself

def _good(a, b: float = 1.0, *args, c=None, **kwargs) -> float:
    """Good.

    Parameters
    ----------
    a : float
        First.
    b : float, optional
        Second.
    *args : tuple
        More.
    c : object, optional
    **kwargs
        Options.

    Returns
    -------
    float
    """
    return 0.0


def _missing(a, b):
    """Missing one.

    Parameters
    ----------
    a : float
        Only a.
    """


def _extra(a):
    """One too many.

    Parameters
    ----------
    a : float
    zeta : float
        Not in the signature.
    """


def _combined(a, b) -> None:
    """Two on one line.

    Parameters
    ----------
    a, b : float
        Both, in N·m.
    """


def _combined_short(a, b, c):
    """Two on one line, the third forgotten.

    Parameters
    ----------
    a, b : float
    """


def _no_section(x):
    """No sections at all."""


def _no_parameters() -> None:
    """Nothing to document."""


def _no_returns(x) -> float:
    """Forgets its Returns.

    Parameters
    ----------
    x : float
    """
    return x


def _unannotated(x):
    """Returns something, but says nothing about it and has no annotation.

    Parameters
    ----------
    x : float
    """
    return x


def _bad_entry(x):
    """A colon without spaces is not an entry.

    Parameters
    ----------
    x: float
    """


def _stars_missing(*args, **kwargs):
    """Star arguments documented without their stars.

    Parameters
    ----------
    args
    kwargs
    """


class _Documented:
    """A class.

    Parameters
    ----------
    gain : float
        [N·m/rad].

    Attributes
    ----------
    state : float
    """

    def __init__(self, gain):
        self.gain = gain
        self.state = 0.0

    def step(self, dt) -> float:
        """One step.

        Parameters
        ----------
        dt : float
            [s].

        Returns
        -------
        float
        """
        return dt

    def forgets(self, x):
        """No section."""

    @property
    def value(self):
        return 1.0

    def _private(self, y):
        pass


@dataclasses.dataclass
class _Fields:
    """A dataclass with one field forgotten and one invented.

    Parameters
    ----------
    a : float
    ghost : float
    """

    a: float
    b: float = 0.0


def test_checker_accepts_a_complete_docstring():
    assert check_function(_good) == []
    assert check_function(_no_parameters) == []
    assert check_function(_unannotated) == []
    assert check_class(_Documented) == []


def test_checker_catches_a_missing_parameter():
    problems = check_function(_missing)
    assert len(problems) == 1
    assert "_missing" in problems[0] and "not documented: b" in problems[0]


def test_checker_catches_an_extra_parameter():
    problems = check_function(_extra)
    assert len(problems) == 1
    assert "_extra" in problems[0] and "not in the signature: zeta" in problems[0]


def test_checker_reads_names_on_one_line():
    assert entry_names(["a, b : float", "    Both.", "c", "*args : tuple"]) == \
        (["a", "b", "c", "*args"], [])
    assert check_function(_combined) == []
    problems = check_function(_combined_short)
    assert len(problems) == 1 and "not documented: c" in problems[0]


def test_checker_catches_other_holes():
    (problem,) = check_function(_no_section)
    assert "no 'Parameters' section" in problem and "x" in problem
    (problem,) = check_function(_no_returns)
    assert "no 'Returns' section" in problem
    problems = check_function(_bad_entry)
    assert any("malformed" in p and "x: float" in p for p in problems)
    assert any("not documented: x" in p for p in problems)
    problems = check_function(_stars_missing)
    assert any("not documented: *args, **kwargs" in p for p in problems)
    assert any("not in the signature: args, kwargs" in p for p in problems)


def test_checker_on_classes_and_methods():
    names = [n for n, _ in public_methods(_Documented, package=__name__.split(".")[0])]
    assert names == ["forgets", "step"]          # no property, no private method
    assert check_function(_Documented.step) == []
    (problem,) = check_function(_Documented.forgets)
    assert "_Documented.forgets" in problem and "x" in problem
    problems = check_class(_Fields)
    assert any("not documented: b" in p for p in problems)
    assert any("not in the signature: ghost" in p for p in problems)


def test_sections_need_dashes():
    doc = """Summary.

    Parameters
    ----------
    a : float
        Text that mentions Returns
        but is no section.

    Returns
    -------
    float
    """
    sections = parse_sections(doc)
    assert list(sections) == ["Parameters", "Returns"]
    assert entry_names(sections["Parameters"]) == (["a"], [])
