"""The horizon loop: one sample Function run over many samples, in bounded memory.

:func:`flexexo.sim.simulation.simulate` builds one CasADi Function for one
controller period (``sample(xa, u, P) -> (xa_next, rec)``, see
:mod:`flexexo.sim.layouts`). This module runs it over a horizon.

* **Compiled** (a C compiler is present): CasADi generates the sample's C
  code, and a small C driver appended to it loops over the samples, checks
  each record against the divergence bounds, and copies every ``every``-th
  record into the caller's array. The library is built once per sample graph
  (whatever the horizon) and kept in the verified compiled-code cache (see
  the README); Python calls the driver through ``ctypes``.
* **VM** (no compiler, ``compile=False``, or an unusable cache): CasADi's
  virtual machine runs ``mapaccum`` over blocks of samples.

* **Lanes** (a batch, :func:`run_batch`): the same sample rewritten over
  several plants side by side, vectorized (see :mod:`flexexo.sim.lanes`); built
  the first time a batch asks for it. A sample small enough to flatten is
  rewritten whole; one whose integration is a loop (friction's eighth-order
  steps) in its parts (:class:`~flexexo.sim.sample_graph.SampleParts`), with
  the loops over stages and steps in C, so that its code stays small.

The C drivers trust their arguments, so every call is checked first: each
array against the layout the sample Function was built for (length,
float64, C order, writable where C writes, room for the records it may
write) and each integer against C's ``long long`` (ctypes would wrap
``2**64`` to 0 silently); a mismatch is a :class:`ValueError` naming it.

Either way the horizon is run in chunks of at most :data:`CHUNK` samples:
the inputs of a chunk are made just before it runs, and only the decimated
records are kept, so memory grows with what is recorded, not with the
horizon.
"""
from __future__ import annotations

import ctypes
from dataclasses import dataclass

import casadi as ca
import numpy as np

from flexexo import _compile
from flexexo.sim import lanes, layouts
from flexexo.sim.layouts import ANGLES, INPUT, RATES, RECORD

__all__ = ["CHUNK", "LLONG_MAX", "Horizon", "c_integer", "horizon_for", "run_chunked", "run_batch"]

#: Samples per chunk: the inputs of one chunk are 8192 × 20 floats (1.3 MB).
CHUNK = 8192

#: Samples per ``mapaccum`` block on the VM path (its Function is built once per size).
_VM_BLOCK = 1024

_DRIVER = r"""
/* ---- flexexo horizon driver (appended to CasADi's code for `sample`) ---- */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define FX_NXA {n_xa}
#define FX_NU {n_u}
#define FX_NREC {n_rec}

{outside}
/* Run `sample` from state xa over n samples of inputs U (n x FX_NU, row-major)
   with settings P. Sample k of the chunk is sample k0 + k of the run; its record
   is copied to rec_out when (k0 + k) % every == 0. Stops before the first
   sample whose record is non-finite or outside bounds = [angle, rate] and sets
   *stopped to its index in the chunk (else -1). On return xa holds the state
   after the last sample run. Returns the number of records written, or -1 if
   the work arrays cannot be allocated, -2 if `sample` fails. */
CASADI_SYMBOL_EXPORT long long flexexo_horizon(casadi_real* xa, const casadi_real* U,
    const casadi_real* P, long long n, long long k0, long long every,
    const casadi_real* bounds, casadi_real* rec_out, long long* stopped) {{
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  const casadi_real** arg;
  casadi_real** res;
  casadi_int* iw;
  casadi_real *w, *xa_next, *rec;
  long long k, written = 0;
  int flag = 0;
  *stopped = -1;
  sample_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  if (sz_arg < 3) sz_arg = 3;
  if (sz_res < 2) sz_res = 2;
  arg = (const casadi_real**) malloc(sizeof(casadi_real*) * sz_arg);
  res = (casadi_real**) malloc(sizeof(casadi_real*) * sz_res);
  iw = (casadi_int*) malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  w = (casadi_real*) malloc(sizeof(casadi_real) * (sz_w + FX_NXA + FX_NREC));
  if (!arg || !res || !iw || !w) {{ free(arg); free(res); free(iw); free(w); return -1; }}
  xa_next = w + sz_w;
  rec = xa_next + FX_NXA;
  for (k = 0; k < n; ++k) {{
    arg[0] = xa; arg[1] = U + k * FX_NU; arg[2] = P;
    res[0] = xa_next; res[1] = rec;
    if (sample(arg, res, iw, w, 0)) {{ flag = -2; break; }}
    if (fx_outside(rec, bounds)) {{ *stopped = k; break; }}
    if ((k0 + k) % every == 0) {{
      memcpy(rec_out + written * FX_NREC, rec, sizeof(casadi_real) * FX_NREC);
      ++written;
    }}
    memcpy(xa, xa_next, sizeof(casadi_real) * FX_NXA);
  }}
  free(arg); free(res); free(iw); free(w);
  return flag ? flag : written;
}}
"""


#: The largest ``long long``, the C type of every integer the drivers take (``n``, ``k0``,
#: ``every``, ``m``, ``rows``: see the horizon driver's source and :data:`flexexo.sim.lanes.BATCH_DRIVER`).
LLONG_MAX = 2**63 - 1


def c_integer(value, name: str, lo: int = 0, hi: int = LLONG_MAX) -> int:
    """``value`` as an int, if it is an integer in ``[lo, hi]`` (by default C's ``long long``).

    ctypes converts a Python int to ``long long`` modulo 2**64, without an
    error: ``2**64`` would reach C as 0. Every integer passed to compiled code
    goes through this check first.

    Parameters
    ----------
    value : int
        The integer (a NumPy integer too; a bool is not one).
    name : str
        What it is, for the message.
    lo, hi : int
        The range allowed, both included.

    Returns
    -------
    int

    Raises
    ------
    ValueError
        Naming ``name``, if ``value`` is not an integer or lies outside the
        range.

    Examples
    --------
    >>> c_integer(2**64, "every", 1)
    Traceback (most recent call last):
    ...
    ValueError: every: expected an integer from 1 to 9223372036854775807, got 18446744073709551616
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) \
            or not lo <= value <= hi:
        raise ValueError(f"{name}: expected an integer from {lo} to {hi}, got {value!r}")
    return int(value)


def _buffer(a, name: str, shape: tuple, what: str = "", writable: bool = False):
    """A pointer to ``a``'s data, after checking it has the C layout: float64, C-contiguous,
    of ``shape`` (an entry None: any length there), writable if C writes it.

    ``what`` names the entries in the message ("settings").
    """
    if not isinstance(a, np.ndarray) or a.dtype != np.float64 or not a.flags.c_contiguous:
        got = (f"{a.dtype} of shape {a.shape}" + ("" if a.flags.c_contiguous
                                                  else ", not C-contiguous")
               if isinstance(a, np.ndarray) else type(a).__name__)
        raise ValueError(f"{name}: expected a C-contiguous float64 array, got {got}")
    if a.ndim != len(shape) or any(w is not None and g != w for g, w in zip(a.shape, shape)):
        if what and len(shape) == 1:
            want = f"{shape[0]} {what}"
        elif what:
            want = f"{shape[0]} rows of {' x '.join(map(str, shape[1:]))} {what}"
        else:
            want = "shape (" + ", ".join("any" if w is None else str(w) for w in shape) \
                + ("," if len(shape) == 1 else "") + ")"
        got = a.shape[0] if what and len(shape) == 1 and a.ndim == 1 else f"shape {a.shape}"
        raise ValueError(f"{name}: expected {want}, got {got}")
    if writable and not a.flags.writeable:
        raise ValueError(f"{name}: expected a writable array (the compiled code writes it)")
    return a.ctypes.data_as(ctypes.c_void_p)


def _records_in(k0: int, m: int, every: int) -> int:
    """How many of the samples ``k0 … k0 + m − 1`` are recorded (``k % every == 0``)."""
    return (k0 + m - 1) // every - (k0 - 1) // every if m > 0 else 0


@dataclass
class Horizon:
    """A sample Function made runnable over any horizon, in chunks.

    Parameters
    ----------
    sample : casadi.Function
        ``sample(xa, u, P) -> (xa_next, rec)``.
    compiled : bool
        Whether the C driver runs it (else CasADi's VM).
    fn : ctypes function, optional
        The C driver ``flexexo_horizon`` (needed when ``compiled``).
    parts : callable, optional
        ``parts() ->`` :class:`~flexexo.sim.sample_graph.SampleParts` or None: the
        same sample in its parts, for the lane form of a sample whose
        integration is a loop (too large to flatten); called when the batch
        driver is first asked for.
    """

    sample: ca.Function
    compiled: bool
    fn: object = None
    parts: object = None

    def __post_init__(self):
        self._blocks = {}  # VM path: mapaccum Functions by block length
        self._lanes = False  # the batch driver: False until asked for, then it or None

    def lanes(self):
        """The compiled batch driver over :data:`flexexo.sim.lanes.LANES` plants, or None.

        Built on first use (and kept in the compiled-code cache); None when
        this horizon is not compiled, its sample graph has no lane form (too
        large to flatten, and without ``parts``), or the vectorized
        library cannot be built here (the batch then runs its plants one
        after the other, with the same results).
        """
        if self._lanes is False:
            self._lanes = _lanes_driver(self.sample, self.parts) if self.compiled else None
        return self._lanes

    def run_chunk(self, xa: np.ndarray, U: np.ndarray, P: np.ndarray, k0: int, every: int,
                  bounds, out: np.ndarray) -> tuple[int, int | None]:
        """Run the samples of one chunk from ``xa`` (updated in place).

        Parameters
        ----------
        xa : (n_xa,) float64 array
            State at the chunk's start; on return, after the last sample run.
        U : (m, 20) float64 array
            The chunk's inputs, C-ordered (:data:`flexexo.sim.layouts.INPUT`).
        P : (n_P,) float64 array
            The run's settings.
        k0 : int
            Index in the run of the chunk's first sample.
        every : int
            Record samples whose run index is a multiple of ``every``.
        bounds : (float, float)
            Divergence bounds on angles [rad] and rates [rad/s].
        out : (rows, 24) float64 array
            Where the records go, from its first row.

        Returns
        -------
        written : int
            Rows of ``out`` written.
        stopped : int or None
            Index in the chunk of the first sample outside the bounds (the
            run stops before it), or None if every sample was inside.
        """
        # The layout the sample Function (and so the C driver) was built for, checked on
        # both paths: a vector of another size is an error naming it, never a run.
        s = self.sample
        b = np.ascontiguousarray(bounds, dtype=float)
        k0 = c_integer(k0, "k0")
        every = c_integer(every, "every", 1)
        ptrs = (_buffer(xa, "xa", (s.size1_in(0),), writable=True),
                _buffer(U, "U", (None, s.size1_in(1))),
                _buffer(P, "P", (s.size1_in(2),), "settings"),
                _buffer(b, "bounds", (2,)))
        m = len(U)
        c_integer(k0 + m, "k0 + len(U)")  # the run index of every sample fits too
        rows = _records_in(k0, m, every)
        if not (isinstance(out, np.ndarray) and out.ndim == 2 and out.shape[0] >= rows
                and out.shape[1] == s.size1_out(1)):
            raise ValueError(f"out: expected at least {rows} rows of {s.size1_out(1)} (the "
                             f"chunk's records), got "
                             + (f"shape {out.shape}" if isinstance(out, np.ndarray)
                                else type(out).__name__))
        ptrs += (_buffer(out, "out", (None, s.size1_out(1)), writable=True),)
        if self.compiled:
            stopped = ctypes.c_longlong(-1)
            written = self.fn(*ptrs[:3], m, k0, every, *ptrs[3:], ctypes.byref(stopped))
            if written < 0:
                raise RuntimeError("the compiled horizon failed "
                                   + ("to allocate its work arrays" if written == -1
                                      else "in the sample function"))
            return int(written), (None if stopped.value < 0 else int(stopped.value))
        return self._run_vm(xa, U, P, k0, every, bounds, out)

    def _run_vm(self, xa, U, P, k0, every, bounds, out):
        written = 0
        for start in range(0, len(U), _VM_BLOCK):
            block = U[start:start + _VM_BLOCK]
            F = self._block_function(len(block))
            xa_end, rec = F(xa, block.T, P)
            rec = np.array(rec, dtype=float).T
            bad = first_outside(rec, bounds)
            m = len(rec) if bad is None else bad
            kk = k0 + start + np.arange(m)
            keep = rec[:m][kk % every == 0]
            out[written:written + len(keep)] = keep
            written += len(keep)
            if bad is not None:
                return written, start + bad
            xa[:] = np.array(xa_end, dtype=float).ravel()
        return written, None

    def _block_function(self, m):
        if m not in self._blocks:
            s = self.sample
            xa = ca.MX.sym("xa0", s.size1_in(0))
            u = ca.MX.sym("U", s.size1_in(1), m)
            prm = ca.MX.sym("P", s.size1_in(2))
            xa_all, rec = s.mapaccum(m)(xa, u, ca.repmat(prm, 1, m))
            self._blocks[m] = ca.Function("block", [xa, u, prm], [xa_all[:, -1], rec])
        return self._blocks[m]


def first_outside(rec: np.ndarray, bounds) -> int | None:
    """Index of the first record that is non-finite or outside ``bounds``, or None.

    Parameters
    ----------
    rec : (n, 24) array
        Records (:data:`flexexo.sim.layouts.RECORD`).
    bounds : (float, float)
        Bounds on |angle| [rad] and |rate| [rad/s].

    Returns
    -------
    int or None
    """
    x = rec[:, RECORD.slice("x")]
    bad = ~np.all(np.isfinite(rec), axis=1)
    bad |= np.any(np.abs(x[:, list(ANGLES)]) > bounds[0], axis=1)
    bad |= np.any(np.abs(x[:, list(RATES)]) > bounds[1], axis=1)
    idx = np.flatnonzero(bad)
    return int(idx[0]) if idx.size else None


def _casadi_source(*functions: ca.Function) -> str:
    """CasADi's C code of ``functions``, in one file (the first is ``casadi_f0``, and so on)."""
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator("sample.c", {"with_header": False})
        for fn in functions:
            gen.add(fn)
        gen.generate(tmp + "/")
        return Path(tmp, "sample.c").read_text()


def _driver_source(sample: ca.Function) -> str:
    n_rec = sample.size1_out(1)
    return _casadi_source(sample) + _DRIVER.format(
        n_xa=sample.size1_in(0), n_u=sample.size1_in(1), n_rec=n_rec,
        outside=lanes.outside_source(n_rec))


def _flattened(sample: ca.Function) -> ca.Function:
    """``sample`` as one flat expression with its common subexpressions shared, for C.

    Expanding inlines the model's Functions (the plant, the sliding variable, the
    equivalent control), so that what the law and the plant compute alike is
    computed once; the results are the same floats. A graph larger than
    :data:`_FLATTEN_MAX` once expanded (one that loops over more than
    ``UNROLL_MAX`` substeps, or takes many eighth-order steps) is left as it is:
    flat, its code grows with the steps and its compile time far faster (its
    batches flatten its parts instead, see :func:`_lanes_driver`).
    """
    try:
        sx = sample.expand()
    except RuntimeError:  # a graph with a loop (mapaccum) does not expand
        return sample
    if sx.n_instructions() > _FLATTEN_MAX:
        return sample
    args = [ca.SX.sym(sample.name_in(i), sample.sparsity_in(i)) for i in range(sample.n_in())]
    outs = sx(*args)
    outs = outs if isinstance(outs, (list, tuple)) else [outs]
    sizes = [o.numel() for o in outs]
    shared = ca.cse(ca.vertcat(*[ca.vec(o) for o in outs]))
    parts, start = [], 0
    for o, m in zip(outs, sizes):
        parts.append(ca.reshape(shared[start:start + m], o.size1(), o.size2()))
        start += m
    return ca.Function(sample.name(), args, parts, sample.name_in(), sample.name_out())


#: Largest expanded graph [instructions] that is flattened before code generation: the
#: sample with up to 10 classical Runge–Kutta steps (about 10 100 instructions at 5 steps,
#: 18 700 at 10 with friction) is; 20 steps (32 900) and 9 eighth-order steps with
#: friction (47 300), whose vectorized build took minutes, are not: their single runs
#: keep the loop over one step, and their batches run their parts on the lanes (the
#: largest, the law's part, about 1 300 instructions; one step's right-hand side 380).
_FLATTEN_MAX = 20_000


_VP, _LL = ctypes.c_void_p, ctypes.c_longlong
#: The C entry points: argument and result types.
_SIGNATURES = {
    "flexexo_horizon": ([_VP, _VP, _VP, _LL, _LL, _LL, _VP, _VP, ctypes.POINTER(_LL)], _LL),
    "flexexo_batch": ([_VP, _VP, _VP, _LL, _LL, _LL, _LL, _VP, _VP, _LL, _VP, _VP], None),
}


def _load_entry(name: str, path: str):
    """The C function ``name`` of the library at ``path``, typed by :data:`_SIGNATURES`."""
    lib = ctypes.CDLL(path)
    fn = getattr(lib, name)
    fn.argtypes, fn.restype = _SIGNATURES[name]
    fn._flexexo_lib = lib  # keep the library loaded while the function lives
    return fn


def _lanes_driver(sample: ca.Function, parts=None):
    """The batch driver for ``sample`` (see :mod:`flexexo.sim.lanes`), or None.

    A sample small enough to flatten is rewritten whole. One that is not, and
    whose integration is a loop, has its parts rewritten instead (``parts()``,
    :class:`~flexexo.sim.sample_graph.SampleParts`): the law's part, the
    right-hand side and each stage's point, each flattened, looped over
    stages and steps in C (:func:`flexexo.sim.lanes.looped_source`), so that
    the code grows neither with the steps nor with the stages.
    """
    flat = _flattened(sample)
    try:
        if flat is not sample:
            code = lanes.lane_source(_casadi_source(flat))
        else:
            got = parts() if parts is not None else None
            if got is None:  # too large to flatten, and not a loop of steps: no lane form
                return None
            given = (got.head, got.rhs, *got.stages, got.update)
            flat = [_flattened(part) for part in given]
            if any(f is g for f, g in zip(flat, given)):  # a part too large to flatten
                return None
            code = lanes.looped_source(_casadi_source(*flat), got.steps, len(got.stages),
                                       layouts.STEP)
    except ValueError:
        return None
    code += lanes.BATCH_DRIVER.format(n_xa=sample.size1_in(0), n_u=sample.size1_in(1),
                                      n_p=sample.size1_in(2), n_rec=sample.size1_out(1),
                                      outside=lanes.outside_source(sample.size1_out(1)))
    return _compile.load_external("flexexo_batch", code, "flexexo_batch", loader=_load_entry,
                                  flags=_compile.VECTOR_CFLAGS, quiet=True)


def horizon_for(sample: ca.Function, compile: bool, parts=None) -> Horizon:
    """A :class:`Horizon` for ``sample``: compiled if asked and possible, else the VM.

    Parameters
    ----------
    sample : casadi.Function
        ``sample(xa, u, P) -> (xa_next, rec)``.
    compile : bool
        Try to compile (a missing compiler or an unusable cache falls back to
        the VM; the cache warns once per process, see the README).
    parts : callable, optional
        ``parts() ->`` :class:`~flexexo.sim.sample_graph.SampleParts` or None, for
        the batch's lane form of a sample too large to flatten (the horizon's ``parts``).

    Returns
    -------
    Horizon
    """
    if sample.size1_in(1) != INPUT.size or sample.size1_out(1) != RECORD.size:
        raise ValueError("internal: sample does not follow the INPUT and RECORD layouts")
    if compile:
        src = _driver_source(_flattened(sample))
        # This CPU's instructions where the compiler knows them (same floats), else plain.
        fn = _compile.load_external("flexexo_horizon", src, "flexexo_horizon",
                                    loader=_load_entry, flags=_compile.NATIVE_CFLAGS, quiet=True)
        if fn is None:
            fn = _compile.load_external("flexexo_horizon", src, "flexexo_horizon",
                                        loader=_load_entry)
        if fn is not None:
            return Horizon(sample, True, fn, parts)
    return Horizon(sample, False, parts=parts)


def run_chunked(horizon: Horizon, xa0, inputs, n: int, P, every: int, bounds,
                chunk: int | None = None):
    """Run ``n`` samples in chunks, keeping every ``every``-th record.

    Parameters
    ----------
    horizon : Horizon
        What runs each chunk.
    xa0 : (n_xa,) array_like
        The loop's initial state.
    inputs : callable
        ``inputs(k0, k1) -> (k1 − k0, 20)`` array: the inputs of samples
        ``k0 … k1 − 1``, asked for in order.
    n : int
        Samples in the run.
    P : (n_P,) array_like
        Settings.
    every : int
        Decimation: samples ``0, every, 2·every, …`` are recorded.
    bounds : (float, float)
        Divergence bounds on angles [rad] and rates [rad/s].
    chunk : int, optional
        Samples per chunk; :data:`CHUNK` by default.

    Returns
    -------
    rec : (rows, 24) numpy.ndarray
        The records kept.
    stopped : int or None
        Index of the first sample outside the bounds, or None.
    """
    chunk = c_integer(CHUNK if chunk is None else chunk, "chunk", 1)
    n, every = c_integer(n, "n"), c_integer(every, "every", 1)
    xa = np.array(xa0, dtype=float)
    P = np.ascontiguousarray(P, dtype=float)
    rows = _records_in(0, n, every)
    out = np.empty((rows, RECORD.size))
    written, stopped = 0, None
    for k0 in range(0, n, chunk):
        k1 = min(n, k0 + chunk)
        U = np.ascontiguousarray(inputs(k0, k1), dtype=float)
        w, bad = horizon.run_chunk(xa, U, P, k0, every, bounds, out[written:])
        written += w
        if bad is not None:
            stopped = k0 + bad
            break
    return out[:written], stopped


def run_batch(horizon: Horizon, xa0, inputs, n: int, P, every: int, bounds,
              chunk: int | None = None):
    """Run ``n`` samples of several plants side by side, keeping every ``every``-th record.

    The plants share their inputs and differ in their initial states and
    settings; they run on the batch driver of :meth:`Horizon.lanes`, which
    must exist. Each plant's records are those :func:`run_chunked` gives for
    it alone, bit for bit.

    Parameters
    ----------
    horizon : Horizon
        A compiled horizon whose :meth:`~Horizon.lanes` is not None.
    xa0 : (m, n_xa) array_like
        Each plant's initial loop state.
    inputs : callable
        ``inputs(k0, k1) -> (k1 − k0, 20)`` array, shared by the plants, asked
        for in order.
    n : int
        Samples in each run.
    P : (m, n_P) array_like
        Each plant's settings.
    every : int
        Decimation: samples ``0, every, 2·every, …`` are recorded.
    bounds : (float, float)
        Divergence bounds on angles [rad] and rates [rad/s].
    chunk : int, optional
        Samples per chunk; :data:`CHUNK` by default.

    Returns
    -------
    list of (rec, stopped)
        Per plant, as :func:`run_chunked` returns them.
    """
    fn = horizon.lanes()
    if fn is None:
        raise ValueError("internal: this horizon has no batch driver")
    chunk = c_integer(CHUNK if chunk is None else chunk, "chunk", 1)
    n, every = c_integer(n, "n"), c_integer(every, "every", 1)
    s = horizon.sample
    xa = np.array(xa0, dtype=float, order="C")
    P = np.ascontiguousarray(P, dtype=float)
    m = c_integer(len(xa), "len(xa0)", 1)
    rows = _records_in(0, n, every)
    out = np.empty((m, rows, RECORD.size))
    written = np.zeros(m, dtype=np.int64)
    stopped = np.full(m, -1, dtype=np.int64)
    b = np.ascontiguousarray(bounds, dtype=float)
    for k0 in range(0, n, chunk):
        k1 = min(n, k0 + chunk)
        U = np.ascontiguousarray(inputs(k0, k1), dtype=float)
        # Checked against the layout the driver was built for, just before each call; the
        # driver writes at most rows records per plant, which out holds.
        ptrs = (_buffer(xa, "xa", (m, s.size1_in(0)), "states", writable=True),
                _buffer(U, "U", (k1 - k0, s.size1_in(1))),
                _buffer(P, "P", (m, s.size1_in(2)), "settings"),
                _buffer(b, "bounds", (2,)),
                _buffer(out, "out", (m, rows, s.size1_out(1)), writable=True))
        for vec, nm in ((written, "written"), (stopped, "stopped")):
            if vec.dtype != np.int64 or vec.shape != (m,) or not vec.flags.c_contiguous:
                raise ValueError(f"internal: {nm} must be a C-contiguous int64 array of {m}")
        fn(*ptrs[:3], m, k1 - k0, k0, every, *ptrs[3:], rows,
           written.ctypes.data_as(ctypes.c_void_p), stopped.ctypes.data_as(ctypes.c_void_p))
        if np.all(stopped >= 0):
            break
    return [(out[i, :written[i]].copy(), None if stopped[i] < 0 else int(stopped[i])) for i in range(m)]
