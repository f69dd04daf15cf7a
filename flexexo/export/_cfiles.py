"""The exported C files: the header (every input and output with its units) and the source.

The source wraps the post-processed law in ``init``, ``reset`` and ``step`` on a
state struct the caller owns; ``init`` checks the sample time and the constants
against the ranges the Python constructor accepts.
"""
from __future__ import annotations

import inspect
import json
import re
import textwrap
from dataclasses import dataclass

import numpy as np

from flexexo.control import ISTSMC, PID, STSMC, Controller
from flexexo.export.interface import _ascii, _Signals
from flexexo.model.params import _NONNEGATIVE, PARAM_NAMES, _POSITIVE

# --------------------------------------------------------------------------- the C files

def _c_double(x: float) -> str:
    return repr(float(x))  # the shortest literal that reads back as the same double


def _c_array(values, per_line: int = 4, indent: str = "    ") -> str:
    items = [_c_double(x) for x in values]
    lines = [", ".join(items[i:i + per_line]) for i in range(0, len(items), per_line)]
    return (",\n" + indent).join(lines)


def _comment_block(text: str, width: int = 76) -> str:
    """``text`` (paragraphs split by blank lines) as the body of a C block comment."""
    lines = []
    for para in _ascii(text).split("\n\n"):
        if para.startswith("    "):  # preformatted
            lines += [f" * {ln}".rstrip() for ln in para.splitlines()]
        else:
            lines += [f" * {ln}" for ln in textwrap.wrap(" ".join(para.split()), width)] or [" *"]
        lines.append(" *")
    return "\n".join(lines[:-1]).replace("*/", "* /")


def _constants_notes(cls) -> str:
    """The Notes of the first class in ``cls``'s MRO whose Notes describe ``constants``."""
    for klass in cls.__mro__:
        doc = inspect.cleandoc(klass.__dict__.get("__doc__") or "")
        m = re.search(r"^Notes\n-+\n(.*?)(?=^\S[^\n]*\n-{3,}\n|\Z)", doc, re.S | re.M)
        if m and "constants" in m.group(1):
            text = " ".join(m.group(1).split())
            text = re.sub(r":\w+:`~?(?:[\w.]*\.)?(\w+)`", r"\1", text)
            return text.replace("``", "")
    return f"See the documentation of {cls.__name__}.constants()."


def _model_rules(at: int, what: str) -> list:
    """The ranges :class:`~flexexo.model.params.Params` checks, for a model whose vector starts at k[at]."""
    index = {name: at + i for i, name in enumerate(PARAM_NAMES)}
    rules = [(f"k[{index[n]}] > 0.0", f"{what} {n} > 0") if n in _POSITIVE else
             (f"k[{index[n]}] >= 0.0", f"{what} {n} >= 0") for n in PARAM_NAMES]
    if set(PARAM_NAMES) != set(_POSITIVE) | set(_NONNEGATIVE):
        raise RuntimeError("flexexo.model.params: expected every parameter positive or non-negative")
    rules += [(f"k[{index[lc]}] <= k[{index[length]}]", f"{what} {lc} <= {length}")
              for lc, length in (("lc1", "l1"), ("lc2", "l2"))]
    return rules


def _constant_rules(controller: Controller) -> list:
    """``(C condition on k, what it says)`` for each range the controller's constructor checks.

    These are the constraints ``init`` puts on the constants (beside their being finite and
    the sample time, their last entry, being the build's), in the layout of the classes'
    :meth:`~flexexo.control.base.Controller.constants`: the constructor's ranges, and
    equality where the law was built for one value (a λ the implicit laws are built for,
    STSMC's fixed λ and exponent) or derives one (p = 1 + λ when the exponent is not given).
    A controller of another class gets no range beyond these.
    """
    n_p = len(PARAM_NAMES)
    if isinstance(controller, PID):
        rules = [(f"k[{i}] >= 0.0", f"{g}{j} >= 0")
                 for i, (g, j) in enumerate((g, j) for g in ("kp", "ki", "kd") for j in (1, 2))]
        at = 6
        for model, what in ((controller.gravity, "gravity"), (controller.model, "model")):
            if model is not None:
                rules += _model_rules(at, what)
                at += n_p
        size = at + 1
    elif isinstance(controller, ISTSMC):  # STSMC too: its λ = −1/2
        lam, p = 5 + n_p, 6 + n_p
        rules = [(f"k[{i}] > 0.0", f"c{i + 1} > 0") for i in range(3)]
        rules += [("k[3] > 0.0", "k1 > 0"), ("k[4] > 0.0", "k2 > 0")]
        rules += _model_rules(5, "model")
        # STSMC fixes λ and its exponent; an implicit law is built for its λ and p
        fixed = isinstance(controller, STSMC) or controller.discretization != "euler"
        if fixed:
            rules.append((f"k[{lam}] == {_c_double(controller.lam)}",
                          f"lambda = {_c_double(controller.lam)}, the law's own"))
            rules.append((f"k[{p}] == {_c_double(controller.proportional_exponent)}",
                          f"p = {_c_double(controller.proportional_exponent)}, the law's own"))
        else:
            rules.append((f"k[{lam}] >= -0.5 && k[{lam}] < 0.0", "lambda in [-1/2, 0)"))
            rules.append((f"k[{p}] == 1.0 + k[{lam}]", "p = 1 + lambda")
                         if controller.exponent is None else (f"k[{p}] > 0.0", "p > 0"))
        size = p + 2
    else:
        return []
    if size != len(controller.constants()):
        raise RuntimeError(f"{type(controller).__name__}.constants(): expected {size} entries "
                           f"as laid out in its Notes, got {len(controller.constants())}")
    return rules


@dataclass(frozen=True)
class _Spec:
    """Everything the three C files are written from."""

    name: str
    params: str
    cls: str
    settings: dict
    notes: str
    Ts: float
    k: np.ndarray
    n_state: int
    n_y: int
    n_r: int
    n_tau: int
    n_diag: int
    signals: _Signals
    sizes: dict
    version: str
    rules: tuple = ()

    @property
    def up(self) -> str:
        return self.name.upper()


#: Where the constants hold a model, its entries (in the header of an export).
_MODEL_NOTE = ("A model's parameter vector is flexexo's Params.to_vector(), in the order "
               f"{', '.join(PARAM_NAMES)} (SI units, as documented in flexexo.Params).")


def _layout_lines(labels, symbol: str) -> str:
    return "\n".join(f" *     {symbol}[{i}]  {_ascii(lab)}" for i, lab in enumerate(labels))


_RANGES_NOTE = ("Ranges: init refuses ({U}_ERR_RANGE) constants that break one of these, the "
                "ranges flexexo's {cls} constructor checks (a model's are those of "
                "flexexo.Params); where the law was built for one value, it is the only one. "
                "Every constant must be finite ({U}_ERR_INPUT) and the last, the sample time, "
                "{U}_TS ({U}_ERR_TS).")


def _ranges_lines(rules) -> str:
    if not rules:
        return " *     (none beyond finite constants and the sample time)"
    return "\n".join(f" *     {_ascii(what)}:  {cond}" for cond, what in rules)


def _range_checks(s: _Spec) -> str:
    """The C lines of ``check_constants`` that test ``s.rules``, each with what it says."""
    return "".join(f"    if (!({cond})) return {s.up}_ERR_RANGE;  /* {_ascii(what)} */\n"
                   for cond, what in s.rules)


def _header(s: _Spec) -> str:
    n, U = s.name, s.up
    checks = (f"Returns {U}_OK, or, leaving s unusable (step refuses it with {U}_ERR_INIT): "
              f"{U}_ERR_TS if the sample time k[{U}_N_K - 1] is not {U}_TS (so also if it is "
              f"<= 0 or non-finite: the law was built for {U}_TS); {U}_ERR_INPUT if another "
              f"constant is non-finite; {U}_ERR_RANGE if a constant is outside the range the "
              f"law is defined for (listed under 'Ranges').")
    if s.params == "compiled":
        init_doc = (f"int {n}_init({n}_state *s);", "Prepare s: the constants k are compiled in "
                    f"(the values listed under 'Constants'), and checked as constants passed "
                    f"at run time would be. {checks}")
    else:
        init_doc = (f"int {n}_init({n}_state *s, const {n}_params *params);",
                    f"Prepare s with the constants in *params (copied into s). {checks} "
                    f"A NULL params is {U}_ERR_INPUT.")
    settings = json.dumps(s.settings, sort_keys=True)
    state_fields = [f"    double xc[{max(1, s.n_state)}];   /* controller state xc, {U}_N_STATE entries */",
                    f"    double diag[{U}_N_DIAG];  /* diagnostics of the last step (see step) */",
                    "    int started;             /* 0 until the first step sets xc */",
                    "    int ready;               /* 1 once init accepted the constants */"]
    if s.params == "struct":
        state_fields.append(f"    double k[{U}_N_K];        /* the constants, copied by init */")
    state_fields += [f"    int iw[{U}_WORK_IW];       /* work space of the generated law */",
                     f"    double w[{U}_WORK_W];"]
    params_part = ""
    if s.params == "struct":
        params_part = f"""
/* The law's constants k, in the order given under 'Constants' above. */
typedef struct {{
    double k[{U}_N_K];
}} {n}_params;

/* Fill *params with the values this file was exported with. */
void {n}_default_params({n}_params *params);
"""
    intro = (
        f"{n}.h -- the {s.cls} control law of flexexo {s.version}, as standalone C99.\n\n"
        f"Generated by flexexo.export.export_c; do not edit: export again instead. Needs "
        f"{n}.c, a C99 compiler and libm; no other library, no global state, no dynamic "
        f"allocation. Every function works on a state struct ({n}_state) the caller owns, so "
        f"several controllers (each exported under its own name) can run in one program.\n\n"
        f"Use: call {n}_init once, then {n}_step once every sample time {U}_TS, with the "
        f"latest measurement and reference; hold the torque it writes until the next sample. "
        f"{n}_reset starts over (the next step takes its initial state from its inputs, as "
        f"the first one does).\n\n"
        f"Settings exported (flexexo's {s.cls}.settings(), SI units):\n\n"
        + "\n".join("    " + ln for ln in _wrap_json(settings)))
    return f"""/*
{_comment_block(intro)}
 */
#ifndef {U}_H
#define {U}_H

#ifdef __cplusplus
extern "C" {{
#endif

/* Dimensions */
#define {U}_N_Y {s.n_y}          /* measurement y */
#define {U}_N_R {s.n_r}         /* reference r */
#define {U}_N_TAU {s.n_tau}        /* torque tau */
#define {U}_N_DIAG {s.n_diag}       /* diagnostics */
#define {U}_N_STATE {s.n_state}      /* controller state xc */
#define {U}_N_K {len(s.k)}         /* constants k */

/* Work space of the generated law, as CasADi's work query gave it at export
 * (at least one entry each: C has no empty arrays); it lives in the state. */
#define {U}_WORK_IW {max(1, s.sizes['IW'])}
#define {U}_WORK_W {max(1, s.sizes['W'])}

/* Sample time of the exported constants [s]: step must be called at this period. The law
 * reads the sample time from the last constant, k[{U}_N_K - 1], which holds this value as
 * exported; init refuses constants in which it is another ({U}_ERR_TS). */
#define {U}_TS {_c_double(s.Ts)}

/* Return codes of init and step */
#define {U}_OK 0
#define {U}_ERR_INPUT 1   /* a non-finite input (step: y or r, nothing was changed;
                             init: a constant other than the sample time, or params NULL) */
#define {U}_ERR_OUTPUT 2  /* step: the law gave a non-finite torque or state: s not advanced */
#define {U}_ERR_TS 3      /* init: the sample time k[{U}_N_K - 1] is not {U}_TS
                             (<= 0, non-finite, or another period) */
#define {U}_ERR_RANGE 4   /* init: a constant outside the range the law is defined for
                             (see 'Ranges' below) */
#define {U}_ERR_INIT 5    /* step: s is a state init refused */

/*
 * Inputs and outputs of {n}_step, SI units, radians:
 *
 *   y    measurement, {U}_N_Y entries, in the plant's state order:
{_layout_lines(s.signals.y, "y")}
 *        (rates as the target estimates them: the law takes them as given)
 *   r    reference and its derivatives, {U}_N_R entries:
{_layout_lines(s.signals.r, "r")}
 *   tau  motor torque to apply until the next sample, {U}_N_TAU entries:
{_layout_lines(s.signals.tau, "tau")}
 *   s->diag  diagnostics of the step, {U}_N_DIAG entries:
{_layout_lines(s.signals.diag, "diag")}
 *
 * Constants k ({U}_N_K entries, the law's input k, flexexo's {s.cls}.constants()):
{_comment_block(s.notes)}
{_comment_block(_MODEL_NOTE)}
 * Values exported:
{_layout_lines([_c_double(x) for x in s.k], "k")}
 *
{_comment_block(_RANGES_NOTE.format(cls=s.cls, U=U))}
{_ranges_lines(s.rules)}
 */
{params_part}
/* Controller state: owned by the caller, set up by {n}_init. */
typedef struct {{
{chr(10).join(state_fields)}
}} {n}_state;

/*
{_comment_block(init_doc[1])}
 */
{init_doc[0]}

/* Forget the state: the next step starts as the first one (xc from its y and r). */
void {n}_reset({n}_state *s);

/* One sample: reads y[{U}_N_Y] and r[{U}_N_R], writes tau[{U}_N_TAU], advances s.
 * Returns {U}_OK, or {U}_ERR_INPUT / {U}_ERR_OUTPUT (then tau is not written). */
int {n}_step({n}_state *s, const double y[{U}_N_Y], const double r[{U}_N_R],
             double tau[{U}_N_TAU]);

#ifdef __cplusplus
}} /* extern "C" */
#endif

#endif /* {U}_H */
"""


def _wrap_json(text: str, width: int = 70) -> list:
    """A JSON line cut after commas into lines of at most ``width`` characters."""
    lines, cur = [], ""
    for piece in re.split(r"(?<=,) ", text):
        if cur and len(cur) + len(piece) + 1 > width:
            lines.append(cur)
            cur = piece
        else:
            cur = f"{cur} {piece}" if cur else piece
    return lines + [cur]


def _source(s: _Spec, generated: str) -> str:
    n, U = s.name, s.up
    law, init = f"{n}_law", f"{n}_law_init"
    if s.params == "compiled":
        k_decl = f"static const double {n}_k[{U}_N_K] = {{\n    {_c_array(s.k)}\n}};\n"
        k_ref = f"{n}_k"
        init_def = f"""int {n}_init({n}_state *s)
{{
    int code = check_constants({n}_k);
    s->ready = 0;
    if (code != {U}_OK) return code;
    {n}_reset(s);
    s->ready = 1;
    return {U}_OK;
}}"""
    else:
        k_decl = ""
        k_ref = "s->k"
        init_def = f"""void {n}_default_params({n}_params *params)
{{
    static const double k[{U}_N_K] = {{
        {_c_array(s.k, indent="        ")}
    }};
    int i;
    for (i = 0; i < {U}_N_K; ++i) params->k[i] = k[i];
}}

int {n}_init({n}_state *s, const {n}_params *params)
{{
    int i, code;
    s->ready = 0;
    if (params == 0) return {U}_ERR_INPUT;
    code = check_constants(params->k);
    if (code != {U}_OK) return code;
    for (i = 0; i < {U}_N_K; ++i) s->k[i] = params->k[i];
    {n}_reset(s);
    s->ready = 1;
    return {U}_OK;
}}"""
    return f"""/*
 * {n}.c -- the {_ascii(s.cls)} control law of flexexo {s.version}; interface in {n}.h.
 *
 * Generated by flexexo.export.export_c; do not edit: export again instead.
 * The first part is CasADi's generated code for the law and for the initial
 * state, post-processed only for linkage and unused parameters.
 */
#include <math.h>

#include "{n}.h"

/* ------------------------------------------------------------------ CasADi's code */
{generated.strip()}

/* ------------------------------------------------------------------ interface */
{k_decl}
static int all_finite(const double *v, int n)
{{
    int i;
    for (i = 0; i < n; ++i)
        if (!isfinite(v[i])) return 0;
    return 1;
}}

/* {U}_OK if the constants k are ones the law is defined for, else the code of the first
 * check they fail: the ranges flexexo's {_ascii(s.cls)} constructor checks (see {n}.h). */
static int check_constants(const double k[{U}_N_K])
{{
    /* != also refuses NaN; {U}_TS is finite and positive */
    if (k[{U}_N_K - 1] != {U}_TS) return {U}_ERR_TS;
    if (!all_finite(k, {U}_N_K)) return {U}_ERR_INPUT;
{_range_checks(s)}    return {U}_OK;
}}

void {n}_reset({n}_state *s)
{{
    int i;
    for (i = 0; i < {U}_N_STATE; ++i) s->xc[i] = 0.0;
    for (i = 0; i < {U}_N_DIAG; ++i) s->diag[i] = 0.0;
    s->started = 0;
}}

{init_def}

int {n}_step({n}_state *s, const double y[{U}_N_Y], const double r[{U}_N_R],
             double tau[{U}_N_TAU])
{{
    const double *arg[{s.sizes['ARG']}];
    double *res[{s.sizes['RES']}];
    double xc[{max(1, s.n_state)}], xc_next[{max(1, s.n_state)}];  /* at least one entry */
    double tau_new[{U}_N_TAU], diag[{U}_N_DIAG];
    int i;
    if (!s->ready) return {U}_ERR_INIT;
    if (!all_finite(y, {U}_N_Y) || !all_finite(r, {U}_N_R)) return {U}_ERR_INPUT;
    if (s->started) {{
        for (i = 0; i < {U}_N_STATE; ++i) xc[i] = s->xc[i];
    }} else {{  /* the initial state, from the first measurement and reference */
        arg[0] = y; arg[1] = r; arg[2] = {k_ref};
        res[0] = xc;
        if ({init}(arg, res, s->iw, s->w, 0) != 0) return {U}_ERR_OUTPUT;
    }}
    arg[0] = xc; arg[1] = y; arg[2] = r; arg[3] = {k_ref};
    res[0] = tau_new; res[1] = xc_next; res[2] = diag;
    if ({law}(arg, res, s->iw, s->w, 0) != 0) return {U}_ERR_OUTPUT;
    if (!all_finite(tau_new, {U}_N_TAU) || !all_finite(xc_next, {U}_N_STATE))
        return {U}_ERR_OUTPUT;
    for (i = 0; i < {U}_N_STATE; ++i) s->xc[i] = xc_next[i];
    for (i = 0; i < {U}_N_DIAG; ++i) s->diag[i] = diag[i];
    for (i = 0; i < {U}_N_TAU; ++i) tau[i] = tau_new[i];
    s->started = 1;
    return {U}_OK;
}}
"""
