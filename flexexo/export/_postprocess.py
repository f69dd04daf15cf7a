"""CasADi's generated C, post-processed so that it compiles without a warning.

Under ``-std=c99 -Wall -Wextra -Werror -pedantic``: the entry points that the
interface does not call are removed, the rest is given internal linkage, unused
parameters are marked ``(void)`` and unused tables dropped. Nothing the law
computes is rewritten.
"""
from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

import casadi as ca

# --------------------------------------------------------------------------- post-processing

_DEF = re.compile(r"^(?P<head>(?:static |CASADI_SYMBOL_EXPORT )?[A-Za-z_][\w \*]*?\b(?P<name>\w+)"
                  r"\((?P<params>[^()]*)\))\s*\{", re.M)


def _definitions(code: str):
    """``(start, end, match)`` of each top-level function definition CasADi emitted.

    CasADi writes a definition's head at column 0 and closes its body either
    on the same line or with a ``}`` alone at column 0.
    """
    for m in _DEF.finditer(code):
        line_end = code.find("\n", m.end())
        line_end = len(code) if line_end < 0 else line_end
        if code[m.end():line_end].rstrip().endswith("}"):
            end = line_end
        else:
            close = code.find("\n}", m.end())
            if close < 0:
                raise RuntimeError(f"unterminated definition of {m['name']} in CasADi's output")
            end = close + 2
        yield m.start(), end, m


def _param_names(params: str) -> list:
    names = []
    for part in params.split(","):
        words = re.findall(r"\w+", part)
        if words and words != ["void"]:
            names.append(words[-1])
    return names


def _postprocess(code: str, keep: set) -> str:
    """CasADi's C for the functions in ``keep``, internal and warning-free.

    Removes the entry points not in ``keep`` (memory management, name and
    sparsity queries, ``_work``: the interface has the sizes as ``#define``),
    gives every remaining function internal linkage, and marks the parameters
    a body does not use with ``(void)`` (``-Wextra``'s unused-parameter
    warning), which changes no computation.
    """
    out, pos = [], 0
    for start, end, m in _definitions(code):
        out.append(code[pos:start])
        pos = end
        head, name = m["head"], m["name"]
        if head.startswith("CASADI_SYMBOL_EXPORT "):
            if name not in keep:
                continue
            head = "static " + head[len("CASADI_SYMBOL_EXPORT "):]
        elif not head.startswith("static "):
            head = "static " + head
        body = code[m.end():end]
        unused = [p for p in _param_names(m["params"]) if not re.search(rf"\b{p}\b", body)]
        marks = "".join(f" (void){p};" for p in unused)
        out.append(f"{head} {{{marks}{body}")
    out.append(code[pos:])
    text = _drop_unused_tables("".join(out))
    return re.sub(r"\n{3,}", "\n\n", text)


_TABLE = re.compile(r"^static const [\w ]+? (\w+)\[\d*\] = \{[^;]*\};\n", re.M)


def _drop_unused_tables(code: str) -> str:
    """Remove the constant tables (sparsity patterns) only removed functions used, and their macros."""
    names = [m[1] for m in _TABLE.finditer(code)]
    for name in names:
        m = next(t for t in _TABLE.finditer(code) if t[1] == name)
        macro = re.compile(rf"^#define {name} \S+\n", re.M)
        rest = macro.sub("", code[:m.start()] + code[m.end():])
        if not re.search(rf"\b{name}\b", rest):
            code = rest
    return code


def _generate(functions, prefix: str) -> tuple:
    """CasADi's C code for ``functions`` and the work sizes it reports, per function."""
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{prefix}_casadi", {"with_header": True, "casadi_int": "int",
                                                   "casadi_real": "double",
                                                   "prefix": f"{prefix}_casadi_"})
        for f in functions:
            cg.add(f)
        cg.generate(tmp + os.sep)
        code = Path(tmp, f"{prefix}_casadi.c").read_text()
        header = Path(tmp, f"{prefix}_casadi.h").read_text()
    sizes = {}
    for f in functions:
        got = dict(re.findall(rf"#define {re.escape(f.name())}_SZ_(ARG|RES|IW|W) (\d+)", header))
        if set(got) != {"ARG", "RES", "IW", "W"}:
            raise RuntimeError(f"CasADi's header gives no work sizes for {f.name()}")
        sizes[f.name()] = {key: int(val) for key, val in got.items()}
    return _postprocess(code, {f.name() for f in functions}), sizes
