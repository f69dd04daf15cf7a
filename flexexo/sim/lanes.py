"""One sample of many plants at once: the sample's C code over lanes, for batches.

A batch runs the same closed loop for many plants that differ only in their
settings (:func:`flexexo.sim.layouts.settings`). Run one after the other, each
plant pays the full scalar cost of a sample. Here CasADi's C code for one
sample is rewritten so that every statement runs over :data:`LANES` plants
held side by side (structure of arrays: element ``i`` of lane ``l`` at
``i * LANES + l``). Consecutive statements share a loop over the lanes, of
fixed length, that the compiler turns into vector instructions (``-O3
-march=native``), CasADi's variables its scalars (registers); a value that a
later loop reads is kept between the loops in an array over the lanes. A
statement that calls libm (other than ``sqrt``, ``fabs``, ``floor``) or
branches has a loop of its own, lane by lane, so that it does not keep the
statements around it from vectorizing. (With one loop per statement, as this
module first wrote them, the frictionless batch's sample took 2.6 times as
long to compile: 71 s of the compiler's CPU time against 27 s.) The inputs of
a batch (reference, noise, disturbances) are the same for every plant and are
read once.

**A sample too large to flatten** (friction's 9 eighth-order steps per sample,
47 300 instructions expanded: as one C function its vectorized build took
minutes) runs in its parts (:class:`flexexo.sim.sample_graph.SampleParts`,
:func:`looped_source`): the law's part, the right-hand side and each stage's
point are each flattened and rewritten over the lanes, and a short C function
written here loops over the steps and their stages, so that the code grows
with neither. The parts are traced from the same step code as the single
run's, which calls the same step in the same order: the floats are the same.

**The same floats as a single run.** Vector instructions compute additions,
multiplications, divisions, square roots, ``floor`` and selections lane by
lane with the same IEEE rounding as scalar ones, and no fused multiply-add is
formed (``-ffp-contract=off``). The model computes sine and cosine from such
operations alone (:mod:`flexexo.model.trig`), so a plant run in a batch gives bit
for bit what it gives alone; the other libm calls (``pow``, ``fmin``,
``fmax``, ``exp``, ``tanh``, …) stay scalar calls, lane by lane. So the lanes
speed up friction runs little: friction's ``exp`` and ``tanh``, four calls at
each evaluation of the right-hand side, take much of a friction run's time
and run lane by lane (``benchmarks/bench_friction_batch.py``).
"""
from __future__ import annotations

import re

from flexexo.sim.layouts import ANGLES, RATES

__all__ = ["LANES", "OUTSIDE_C", "outside_source", "lane_function", "lane_source", "LOOPED_C",
           "looped_source", "BATCH_DRIVER"]

#: Plants per group: sixteen doubles, two 512-bit vectors per statement. Two independent
#: chains of operations keep the vector units busier than one: on the benchmark's batch,
#: 16 lanes ran 1.24x as fast as 8, while 4, 24 and 32 were slower than 16.
LANES = 16

_VAR = re.compile(r"\ba(\d+)\b")
_CALL = re.compile(r"\b([A-Za-z_]\w*)\(")
#: Calls the compiler turns into vector instructions (CasADi's square, and libm's square
#: root, absolute value and floor, which are exact); any other call is made lane by lane.
_VECTOR_CALLS = frozenset({"casadi_sq", "sqrt", "fabs", "floor"})
#: C's short-circuit operators: control flow, which keeps a loop from vectorizing.
_BRANCH = re.compile(r"\|\||&&")


def _body(source: str, fn: str = "casadi_f0") -> tuple[int, int, str]:
    """Start and end of the body of ``fn`` in ``source``, and the body."""
    start = source.index(f"static int {fn}(")
    open_ = source.index("{", start) + 1
    close = source.index("\n  return 0;\n}", open_)
    return open_, close, source[open_:close]


def lane_function(source: str, fn: str = "casadi_f0", name: str = "fx_lanes",
                  shared: tuple = (1,)) -> str:
    """The body of CasADi's function ``fn`` in ``source`` rewritten over the lanes, as ``name``.

    ``static void name(arg, res)``: the inputs numbered in ``shared`` are the
    same for every lane (one vector); the other inputs and every output are
    structure-of-arrays (element ``i`` of lane ``l`` at ``i * FX_LANES + l``).
    ``source`` must define ``FX_LANES`` before the result.

    Parameters
    ----------
    source : str
        Generated code holding ``fn``, a flat function (one that calls no other).
    fn : str
        The name CasADi gave the function (``casadi_f0`` for the first added).
    name : str
        The name of the rewritten function.
    shared : tuple of int
        The inputs read once for all lanes.

    Returns
    -------
    str
        C source of ``name``.

    Raises
    ------
    ValueError
        If the function calls another or has a statement this rewriting does
        not know (the batch then runs its plants one after the other).
    """
    _, _, body = _body(source, fn)
    if re.search(r"\bcasadi_f\d+\(", body):
        raise ValueError("internal: expected the code of one flattened Function")
    # Each statement as (C, variables read, variable written), in groups: one loop each.
    groups, ins, outs = [[]], set(), set()
    for line in body.strip("\n").split("\n"):
        s = line.strip()
        if s.startswith("casadi_real "):  # CasADi's scalars: declared again per loop below
            continue
        m = re.fullmatch(r"(a\d+)=arg\[(\d+)\]\? arg\[\2\]\[(\d+)\] : 0;", s)
        if m:
            a, j, i = m.groups()
            ins.add(int(j))
            at = i if int(j) in shared else f"{i}*FX_LANES+l"
            groups[-1].append((f"{a}=in{j}[{at}];", (), a))
            continue
        m = re.fullmatch(r"if \(res\[(\d+)\]!=0\) res\[\1\]\[(\d+)\]=(a\d+);", s)
        if m:
            j, i, a = m.groups()
            outs.add(int(j))
            groups[-1].append((f"out{j}[{i}*FX_LANES+l]={a};", (a,), None))
            continue
        m = re.fullmatch(r"(a\d+)=([^;]*);", s)
        if m and "[" not in m.group(2) and "arg" not in m.group(2):
            a, rhs = m.groups()
            stmt = (s, tuple(f"a{v}" for v in _VAR.findall(rhs)), a)
            if set(_CALL.findall(rhs)) <= _VECTOR_CALLS and not _BRANCH.search(rhs):
                groups[-1].append(stmt)
            else:  # a scalar call or a branch, lane by lane: alone in its loop, so that
                groups += [[stmt], []]  # the statements around it vectorize
            continue
        raise ValueError(f"internal: no lane form for the statement {s!r}")
    # Within a loop the variables are scalars (registers); a value that a later loop reads
    # is kept for it in an array over the lanes, aK_[l]. Liveness, from the last loop back.
    groups = [g for g in groups if g]
    plans, live = [], set()
    for g in reversed(groups):
        loads, written = set(), set()
        for _, reads, write in g:
            loads |= set(reads) - written
            if write:
                written.add(write)
        plans.append((loads, written, written & live))
        live = loads | (live - written)
    plans.reverse()
    key = lambda v: int(v[1:])  # noqa: E731 -- a0, a1, ... in order
    kept = sorted(set().union(*(p[2] for p in plans)) if plans else set(), key=key)
    decls = [f"  casadi_real {', '.join(f'{v}_[FX_LANES]' for v in kept)};"] if kept else []
    # The drivers never pass overlapping inputs and outputs (see BATCH_DRIVER, LOOPED_C).
    ptrs = [f"  const casadi_real* in{j} = arg[{j}];" for j in sorted(ins)] \
        + [f"  casadi_real* out{j} = res[{j}];" for j in sorted(outs)]
    loops = []
    for g, (loads, written, store) in zip(groups, plans):
        scalars = sorted(loads | written, key=key)
        lines = ([f"casadi_real {', '.join(scalars)};"] if scalars else []) \
            + [f"{v}={v}_[l];" for v in sorted(loads, key=key)] + [c for c, _, _ in g] \
            + [f"{v}_[l]={v};" for v in sorted(store, key=key)]
        # ivdep: the compiler cannot see that the pointers never overlap, and would otherwise
        # check each pair at run time, or give up vectorizing a loop that reads many of them.
        loops.append("#pragma GCC ivdep\n  for (l=0;l<FX_LANES;++l) {\n"
                     + "\n".join(f"    {t}" for t in lines) + "\n  }")
    return (f"\nstatic void {name}(const casadi_real** arg, casadi_real** res) {{\n  int l;\n"
            + "\n".join(decls + ptrs + loops) + "\n}\n")


def _helpers(source: str) -> str:
    """CasADi's definitions and helpers in ``source``: everything before its first function."""
    return source[:source.index("\nstatic int casadi_f")]


def lane_source(source: str, lanes: int = LANES) -> str:
    """The body of ``sample`` rewritten over ``lanes`` plants, as ``fx_lanes(arg, res)``.

    Input 1 (the sample's inputs) is shared by the lanes; inputs 0 and 2 and
    both outputs are structure-of-arrays (element ``i`` of lane ``l`` at
    ``i * lanes + l``).

    Parameters
    ----------
    source : str
        The generated code of one flattened sample Function.
    lanes : int
        Plants side by side.

    Returns
    -------
    str
        CasADi's helpers from ``source``, then ``fx_lanes``.

    Raises
    ------
    ValueError
        If the code has a statement this rewriting does not know (the batch
        then runs its plants one after the other).
    """
    if "casadi_f1(" in source:
        raise ValueError("internal: expected the code of one flattened Function")
    body = lane_function(source)
    return f"#define FX_LANES {int(lanes)}\n" + _helpers(source) + body


#: One sample over the lanes from its parts (:class:`flexexo.sim.sample_graph.SampleParts`):
#: ``fx_head``, then ``FX_STEPS`` steps, each ``FX_NK`` stages (``fx_stage<j>`` gives the
#: point, ``fx_rhs`` the slope there) and ``fx_update``, whose state starts the next step.
#: ``{steps}``, ``{n_x}``, ``{n_step}``, ``{n_k}``, ``{stages}``, ``{n_rhs}``, ``{rhs_args}``
#: and ``{Ts}`` are filled in from :data:`flexexo.sim.layouts.STEP`.
LOOPED_C = r"""
#define FX_STEPS {steps}
#define FX_NX {n_x}
#define FX_NSTEP {n_step}
#define FX_NK {n_k}

typedef void (*fx_part)(const casadi_real**, casadi_real**);

/* arg and res as the sample's: xa, u (shared), P in; xa_next, rec out. No part runs in
   place: each reads its inputs while it writes its output. */
static void fx_lanes(const casadi_real** arg, casadi_real** res) {{
  static const fx_part stage[FX_NK] = {{{stages}}};
  casadi_real in[FX_NSTEP * FX_LANES], x[2][FX_NX * FX_LANES], xs[FX_NX * FX_LANES],
    k[FX_NK][FX_NX * FX_LANES];
  const casadi_real *farg[{n_rhs}], *sarg[FX_NK + 2];
  casadi_real *hres[3], *r[1];
  int j, s;
  /* the head writes the first step's inputs, xa_next after its x, and the record */
  hres[0] = in; hres[1] = res[0] + FX_NX * FX_LANES; hres[2] = res[1];
  fx_head(arg, hres);
  farg[0] = xs;
{rhs_args}
  sarg[0] = in;  /* the first step starts from the sample's state */
  sarg[1] = in + {Ts} * FX_LANES;
  for (s = 0; s < FX_NK; ++s) sarg[s + 2] = k[s];
  for (j = 0; j < FX_STEPS; ++j) {{
    for (s = 0; s < FX_NK; ++s) {{
      r[0] = xs; stage[s](sarg, r);
      r[0] = k[s]; fx_rhs(farg, r);
    }}
    r[0] = j + 1 == FX_STEPS ? res[0] : x[j % 2];
    fx_update(sarg, r);
    sarg[0] = r[0];
  }}
}}
"""


def looped_source(source: str, steps: int, n_stages: int, step_layout, lanes: int = LANES) -> str:
    """A sample in parts over ``lanes`` plants, as ``fx_lanes(arg, res)`` (see :func:`lane_source`).

    Parameters
    ----------
    source : str
        The generated code of the flattened parts of
        :class:`flexexo.sim.sample_graph.SampleParts`, added in the order
        ``head`` (``casadi_f0``), ``rhs`` (``casadi_f1``), the ``n_stages``
        stages, ``update``.
    steps : int
        Steps of the integrator per sample.
    n_stages : int
        Evaluations of the right-hand side per step.
    step_layout : flexexo.sim.layouts.Layout
        The step's inputs (:data:`flexexo.sim.layouts.STEP`): ``head``'s first
        output packs them, ``rhs`` takes the blocks before ``Ts`` in this order.
    lanes : int
        Plants side by side.

    Returns
    -------
    str
        CasADi's helpers, each part over the lanes, and ``fx_lanes``.

    Raises
    ------
    ValueError
        If a part has a statement with no lane form.
    """
    names = ["fx_head", "fx_rhs", *(f"fx_stage{j}" for j in range(n_stages)), "fx_update"]
    parts = "".join(lane_function(source, f"casadi_f{i}", name, shared=(1,) if i == 0 else ())
                    for i, name in enumerate(names))
    rhs = [b for b, _ in step_layout.blocks][:-1]  # all but Ts
    args = "\n".join(f"  farg[{i}] = in + {step_layout.slice(b).start} * FX_LANES;  /* {b} */"
                     for i, b in enumerate(rhs) if i > 0)
    return (f"#define FX_LANES {int(lanes)}\n" + _helpers(source) + parts
            + LOOPED_C.format(steps=int(steps), n_x=step_layout.slice("x").stop,
                              n_step=step_layout.size, n_k=int(n_stages),
                              stages=", ".join(names[2:-1]), n_rhs=len(rhs), rhs_args=args,
                              Ts=step_layout.slice("Ts").start))


#: The divergence check of one record (``{n_rec}``, ``{angles}``, ``{rates}`` filled in):
#: 1 if it is non-finite or outside ``bounds = [angle, rate]``.
OUTSIDE_C = r"""
static int fx_outside(const casadi_real* rec, const casadi_real* bounds) {{
  static const int angles[4] = {{{angles}}}, rates[4] = {{{rates}}};
  int i;
  for (i = 0; i < {n_rec}; ++i) if (!isfinite(rec[i])) return 1;
  for (i = 0; i < 4; ++i) {{
    if (fabs(rec[angles[i]]) > bounds[0]) return 1;
    if (fabs(rec[rates[i]]) > bounds[1]) return 1;
  }}
  return 0;
}}
"""


def outside_source(n_rec: int) -> str:
    """:data:`OUTSIDE_C` for records of ``n_rec`` entries (:data:`flexexo.sim.layouts.RECORD`).

    Parameters
    ----------
    n_rec : int
        Entries per recorded sample.

    Returns
    -------
    str
        C source of the bounds check over a record, with the angle and rate
        positions of the layout written in.
    """
    return OUTSIDE_C.format(n_rec=int(n_rec), angles=", ".join(map(str, ANGLES)),
                            rates=", ".join(map(str, RATES)))


#: The batch driver, appended to :func:`lane_source` (``{n_xa}`` etc. filled in).
BATCH_DRIVER = r"""
/* ---- flexexo batch driver ---- */
#include <math.h>
#include <string.h>

#define FX_NXA {n_xa}
#define FX_NU {n_u}
#define FX_NP {n_p}
#define FX_NREC {n_rec}

{outside}
/* Run m plants over samples k0 ... k0 + n - 1 of the run, with inputs U (n x FX_NU,
   row-major, shared by the plants). xa (m x FX_NXA) holds each plant's state and is
   updated; P (m x FX_NP) its settings. stopped[p] is -1 while plant p runs; at the first
   sample whose record is non-finite or outside bounds = [angle, rate] it is set to that
   sample's index in the run, and p runs no further (its xa is then the state before it).
   A sample whose run index is a multiple of every has its record copied to row
   written[p] of plant p's block of rec_out (m blocks of rows x FX_NREC) and written[p]
   is incremented. */
CASADI_SYMBOL_EXPORT void flexexo_batch(casadi_real* xa, const casadi_real* U,
    const casadi_real* P, long long m, long long n, long long k0, long long every,
    const casadi_real* bounds, casadi_real* rec_out, long long rows, long long* written,
    long long* stopped) {{
  casadi_real xs[FX_NXA * FX_LANES], xn[FX_NXA * FX_LANES], ps[FX_NP * FX_LANES],
    rec[FX_NREC * FX_LANES], one[FX_NREC];
  const casadi_real* arg[3];
  casadi_real* res[2];
  long long g, k, p;
  int i, l, nl, active, run[FX_LANES];
  for (g = 0; g < m; g += FX_LANES) {{
    nl = m - g < FX_LANES ? (int) (m - g) : FX_LANES;
    active = 0;
    for (l = 0; l < FX_LANES; ++l) {{
      p = g + (l < nl ? l : nl - 1);  /* spare lanes repeat the last plant, unused */
      run[l] = l < nl && stopped[p] < 0;
      active += run[l];
      for (i = 0; i < FX_NXA; ++i) xs[i * FX_LANES + l] = xa[p * FX_NXA + i];
      for (i = 0; i < FX_NP; ++i) ps[i * FX_LANES + l] = P[p * FX_NP + i];
    }}
    for (k = 0; k < n && active; ++k) {{
      arg[0] = xs; arg[1] = U + k * FX_NU; arg[2] = ps;
      res[0] = xn; res[1] = rec;
      fx_lanes(arg, res);
      for (l = 0; l < nl; ++l) {{
        if (!run[l]) continue;
        p = g + l;
        for (i = 0; i < FX_NREC; ++i) one[i] = rec[i * FX_LANES + l];
        if (fx_outside(one, bounds)) {{ stopped[p] = k0 + k; run[l] = 0; --active; continue; }}
        if ((k0 + k) % every == 0) {{
          memcpy(rec_out + (p * rows + written[p]) * FX_NREC, one, sizeof one);
          ++written[p];
        }}
        for (i = 0; i < FX_NXA; ++i) xs[i * FX_LANES + l] = xn[i * FX_LANES + l];
      }}
    }}
    for (l = 0; l < nl; ++l)
      for (i = 0; i < FX_NXA; ++i) xa[(g + l) * FX_NXA + i] = xs[i * FX_LANES + l];
  }}
}}
"""
