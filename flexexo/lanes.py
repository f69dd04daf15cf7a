"""One sample of many plants at once: the sample's C code over lanes, for batches.

A batch runs the same closed loop for many plants that differ only in their
settings (:func:`flexexo.layouts.settings`). Run one after the other, each
plant pays the full scalar cost of a sample. Here CasADi's C code for one
sample is rewritten so that every statement runs over :data:`LANES` plants
held side by side (structure of arrays: element ``i`` of lane ``l`` at
``i * LANES + l``). Each statement becomes a short loop of fixed length that
the compiler turns into vector instructions (``-O3 -march=native``). The
inputs of a batch (reference, noise, disturbances) are the same for every
plant and are read once.

**The same floats as a single run.** Vector instructions compute additions,
multiplications, divisions, square roots and selections lane by lane with
the same IEEE rounding as scalar ones, and no fused multiply-add is formed
(``-ffp-contract=off``). What libm computes has no vector form the compiler
can use without changing its results, so :data:`TRIG_C` gives sine and
cosine of their own: Cody–Waite reduction by π/2 in three parts and the
fdlibm kernel polynomials, written once as a selection (vectorizable, for
the lanes) and once with branches (for the single run). Both give the same
float for every argument, and both are used by the compiled loop of
:func:`flexexo.simulation.simulate`, so a plant run in a batch gives bit for
bit what it gives alone. The other libm calls (``pow``, ``fmin``, ``fmax``,
``floor``, …) stay scalar calls, lane by lane. Against libm the two functions
differ by at most two units in the last place for ``|x| ≤ 2¹⁹·π`` (tested),
which covers any angle inside the divergence bounds (at most
:data:`MAX_ANGLE_BOUND`); CasADi's virtual machine and the Python loop,
which call libm, agree with the compiled loop to 1e-12 rad.
"""
from __future__ import annotations

import re

from flexexo.layouts import ANGLES, RATES

__all__ = ["LANES", "MAX_ANGLE_BOUND", "TRIG_C", "OUTSIDE_C", "outside_source", "scalar_source",
           "lane_source", "BATCH_DRIVER"]

#: Plants per group: eight doubles fill one 512-bit vector.
LANES = 8

#: rad: the largest angle bound a run may set, inside which the sine and cosine are accurate.
MAX_ANGLE_BOUND = 1e6

#: Sine and cosine, the same floats from both forms (see the module's docstring).
TRIG_C = r"""
/* ---- flexexo sine and cosine: the same floats in scalar and vector code ---- */
#include <math.h>
#define FX_ROUND 6755399441055744.0          /* 1.5 * 2^52: (t + R) - R rounds t to an integer */
#define FX_2_OVER_PI 6.36619772367581382433e-01
#define FX_PIO2_1 1.57079632673412561417e+00  /* first 33 bits of pi/2 */
#define FX_PIO2_2 6.07710050630396597660e-11  /* next 33 bits */
#define FX_PIO2_3 2.02226624879595063154e-21  /* pi/2 - FX_PIO2_1 - FX_PIO2_2 */
static inline double fx_ksin(double x) {   /* fdlibm __kernel_sin, |x| <= pi/4 */
  const double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
    S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
    S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  double z = x*x, v = z*x, r = S2 + z*(S3 + z*(S4 + z*(S5 + z*S6)));
  return x + v*(S1 + z*r);
}
static inline double fx_kcos(double x) {   /* fdlibm __kernel_cos, |x| <= pi/4 */
  const double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
    C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
    C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  double z = x*x, r = z*(C1 + z*(C2 + z*(C3 + z*(C4 + z*(C5 + z*C6))))), hz = 0.5*z,
    w = 1.0 - hz;
  return w + (((1.0 - w) - hz) + z*r);
}
/* x = n pi/2 + y with |y| <= pi/4 (n * FX_PIO2_1 and n * FX_PIO2_2 are exact for
   |n| < 2^20); *q = n - 4 round(n/4), one of -2, -1, 0, 1, 2. */
static inline double fx_reduce(double x, double* q) {
  double n = (x*FX_2_OVER_PI + FX_ROUND) - FX_ROUND;
  double m = (n*0.25 + FX_ROUND) - FX_ROUND;
  *q = n - 4.0*m;
  return ((x - n*FX_PIO2_1) - n*FX_PIO2_2) - n*FX_PIO2_3;
}
static double fx_sin(double x) {
  double q, y = fx_reduce(x, &q);
  if (q == 0.0) return fx_ksin(y);
  if (q == 1.0) return fx_kcos(y);
  if (q == -1.0) return -fx_kcos(y);
  return -fx_ksin(y);
}
static double fx_cos(double x) {
  double q, y = fx_reduce(x, &q);
  if (q == 0.0) return fx_kcos(y);
  if (q == 1.0) return -fx_ksin(y);
  if (q == -1.0) return fx_ksin(y);
  return -fx_kcos(y);
}
static inline double fx_vsin(double x) {
  double q, y = fx_reduce(x, &q), s = fx_ksin(y), c = fx_kcos(y);
  double v = (q == 1.0) | (q == -1.0) ? c : s;
  return (q == 2.0) | (q == -2.0) | (q == -1.0) ? -v : v;
}
static inline double fx_vcos(double x) {
  double q, y = fx_reduce(x, &q), s = fx_ksin(y), c = fx_kcos(y);
  double v = (q == 1.0) | (q == -1.0) ? s : c;
  return (q == 1.0) | (q == 2.0) | (q == -2.0) ? -v : v;
}
/* For tests: y[i] = sin(x[i]) (which = 0) or cos(x[i]) (which = 1), scalar (vector = 0)
   or vector form. */
void flexexo_trig(const double* x, double* y, long long n, int which, int vector) {
  long long i;
  if (vector) {
    if (which) for (i = 0; i < n; ++i) y[i] = fx_vcos(x[i]);
    else for (i = 0; i < n; ++i) y[i] = fx_vsin(x[i]);
  } else {
    if (which) for (i = 0; i < n; ++i) y[i] = fx_cos(x[i]);
    else for (i = 0; i < n; ++i) y[i] = fx_sin(x[i]);
  }
}
"""

_SIN_COS = re.compile(r"\b(sin|cos)\(")
_VAR = re.compile(r"\ba(\d+)\b")


def _body(source: str, fn: str = "casadi_f0") -> tuple[int, int, str]:
    """Start and end of the body of ``fn`` in ``source``, and the body."""
    start = source.index(f"static int {fn}(")
    open_ = source.index("{", start) + 1
    close = source.index("\n  return 0;\n}", open_)
    return open_, close, source[open_:close]


def scalar_source(source: str) -> str:
    """CasADi's C code for ``sample`` with its sines and cosines those of :data:`TRIG_C`.

    Parameters
    ----------
    source : str
        Generated C code (any number of Functions).

    Returns
    -------
    str
        :data:`TRIG_C` followed by ``source`` with every ``sin(`` and ``cos(``
        call renamed.
    """
    return TRIG_C + _SIN_COS.sub(lambda m: f"fx_{m.group(1)}(", source)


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
        :data:`TRIG_C`, CasADi's helpers from ``source`` and ``fx_lanes``.

    Raises
    ------
    ValueError
        If the code has a statement this rewriting does not know (the batch
        then runs its plants one after the other).
    """
    if "casadi_f1(" in source:
        raise ValueError("internal: expected the code of one flattened Function")
    _, _, body = _body(source)
    out = []
    for line in body.strip("\n").split("\n"):
        s = line.strip()
        if s.startswith("casadi_real "):
            names = [n.strip() for n in s[len("casadi_real "):-1].split(",")]
            out.append("  casadi_real " + ", ".join(f"{n}[FX_LANES]" for n in names) + ";")
            continue
        m = re.fullmatch(r"(a\d+)=arg\[(\d)\]\? arg\[\2\]\[(\d+)\] : 0;", s)
        if m:
            a, j, i = m.groups()
            at = i if j == "1" else f"{i}*FX_LANES+l"
            out.append(f"  for (l=0;l<FX_LANES;++l) {a}[l]=arg[{j}][{at}];")
            continue
        m = re.fullmatch(r"if \(res\[(\d)\]!=0\) res\[\1\]\[(\d+)\]=(a\d+);", s)
        if m:
            j, i, a = m.groups()
            out.append(f"  for (l=0;l<FX_LANES;++l) res[{j}][{i}*FX_LANES+l]={a}[l];")
            continue
        m = re.fullmatch(r"(a\d+)=([^;]*);", s)
        if m and "[" not in m.group(2) and "arg" not in m.group(2):
            a, rhs = m.groups()
            rhs = _VAR.sub(lambda v: f"a{v.group(1)}[l]", rhs)
            rhs = _SIN_COS.sub(lambda v: f"fx_v{v.group(1)}(", rhs)
            out.append(f"  for (l=0;l<FX_LANES;++l) {a}[l]={rhs};")
            continue
        raise ValueError(f"internal: no lane form for the statement {s!r}")
    head = source[:source.index("\nstatic int casadi_f0(")]
    return (f"#define FX_LANES {int(lanes)}\n" + TRIG_C + head
            + "\nstatic void fx_lanes(const casadi_real** arg, casadi_real** res) {\n  int l;\n"
            + "\n".join(out) + "\n}\n")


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
    """:data:`OUTSIDE_C` for records of ``n_rec`` entries (:data:`flexexo.layouts.RECORD`)."""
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
