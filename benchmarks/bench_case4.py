"""Speed of the Case-4 closed loop: flexexo against independent loops, in one process.

Every contender runs the same 20-s closed loop (both joints on the paper's
sines, ISTSMC with Table 2's k1, k2, λ on the triple-pole surface, exact
measurements, Ts = 0.01 s, 5 Runge–Kutta substeps), interleaved, in this
process:

* flexexo ``simulate``, warm, and its first call at a horizon not run before;
* a hand-written C loop of the same method (``c_reference/loop.c``), whose
  model expressions SymPy prints from the derivation, without CasADi,
  compiled here with ``-O3 -march=native`` (and ``-ffp-contract=off``, so
  that it computes what the source says);
* the same loop in plain Python floats (flexexo's law, a hand-written
  right-hand side);
* scipy's DOP853 between samples (zero-order hold, rtol 1e-12);
* python-control's discrete interconnection (skipped with a message when
  python-control is missing);
* ``simulate_batch`` of perturbed plants on both cores, returning a summary,
  and in this process alone (its plants run ``flexexo.sim.lanes.LANES`` at a time
  on the vector lanes; its runs must equal single runs bit for bit). Each
  batch is timed three times and the best is kept, as the single runs are;
  the C reference is timed again beside the batches, so that the batch's
  rate per core can be read against a C run's rate under the same load.

It prints each time, each ratio, each contender's agreement with flexexo,
and the scaling of flexexo's warm time in T, in substeps and in batch size.

Run: ``python benchmarks/bench_case4.py [--quick]``. Exit status: 0 when every
contender agrees and (full run) every target is met; 1 when the full run
misses a speed target; 2 when a contender disagrees. ``--quick`` (the test
suite's smoke run) judges agreement only, never speed.
"""
from __future__ import annotations

import argparse
import ctypes
import dataclasses
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import flexexo as fx
from flexexo.paper import TABLE2, surface_gains

HERE = Path(__file__).resolve().parent

#: rad: largest joint-angle difference allowed between flexexo and any contender.
AGREE_TOL = 1e-8
#: flexexo's warm run at most this many times the C reference's.
TARGET_VS_C = 1.5
#: flexexo's first call at a new horizon at most this many times its warm run of that horizon.
TARGET_FIRST = 2.0
#: Batch runs per second per core, at least.
TARGET_BATCH_RATE = 700.0
CORES = 2


def numpy_rhs(x, tau, p):
    """Eq. (3) for point-mass links, written out by hand (independent of the generated code)."""
    q1, q2, dq1, dq2, th1, th2, dth1, dth2 = x
    a = p.m2 * p.l1 * p.l2
    c2, s2 = math.cos(q2), math.sin(q2)
    M = np.array([[(p.m1 + p.m2) * p.l1**2 + p.m2 * p.l2**2 + 2 * a * c2, p.m2 * p.l2**2 + a * c2],
                  [p.m2 * p.l2**2 + a * c2, p.m2 * p.l2**2]])
    C = np.array([[-a * dq2 * s2, -a * (dq1 + dq2) * s2], [a * dq1 * s2, 0.0]])
    G = np.array([(p.m1 + p.m2) * p.l1 * p.g * math.cos(q1) + p.m2 * p.l2 * p.g * math.cos(q1 + q2),
                  p.m2 * p.l2 * p.g * math.cos(q1 + q2)])
    spring = np.array([p.K1 * (th1 - q1), p.K2 * (th2 - q2)])
    ddq = np.linalg.solve(M, spring - C @ np.array([dq1, dq2]) - G)
    ddth = (np.asarray(tau) - np.array([p.B1 * dth1, p.B2 * dth2]) - spring) / np.array([p.J1, p.J2])
    return np.array([dq1, dq2, *ddq, dth1, dth2, *ddth])


def float_rhs(x, tau, p):
    """:func:`numpy_rhs` in plain Python floats (a 2×2 solve by Cramer's rule)."""
    q1, q2, dq1, dq2, th1, th2, dth1, dth2 = x
    a = p.m2 * p.l1 * p.l2
    c2, s2 = math.cos(q2), math.sin(q2)
    m11 = (p.m1 + p.m2) * p.l1**2 + p.m2 * p.l2**2 + 2 * a * c2
    m12 = p.m2 * p.l2**2 + a * c2
    m22 = p.m2 * p.l2**2
    sp1, sp2 = p.K1 * (th1 - q1), p.K2 * (th2 - q2)
    g1 = (p.m1 + p.m2) * p.l1 * p.g * math.cos(q1) + p.m2 * p.l2 * p.g * math.cos(q1 + q2)
    g2 = p.m2 * p.l2 * p.g * math.cos(q1 + q2)
    r1 = sp1 + a * s2 * (dq2 * dq1 + (dq1 + dq2) * dq2) - g1
    r2 = sp2 - a * s2 * dq1 * dq1 - g2
    det = m11 * m22 - m12 * m12
    return [dq1, dq2, (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det, dth1, dth2,
            (tau[0] - p.B1 * dth1 - sp1) / p.J1, (tau[1] - p.B2 * dth2 - sp2) / p.J2]


def _rk4_floats(x, tau, p, h, n):
    for _ in range(n):
        k1 = float_rhs(x, tau, p)
        k2 = float_rhs([a + h / 2 * b for a, b in zip(x, k1)], tau, p)
        k3 = float_rhs([a + h / 2 * b for a, b in zip(x, k2)], tau, p)
        k4 = float_rhs([a + h * b for a, b in zip(x, k3)], tau, p)
        x = [a + h / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4)]
    return x


def python_reference(p, ctrl, ref, T, substeps=5):
    """The loop in plain Python floats, with flexexo's control law; joint angles (n, 2)."""
    ctrl.reset()
    Ts, n = ctrl.Ts, int(round(T / ctrl.Ts))
    x = list(fx.rest_state(ref.before(0.0)[0:2], p))
    q = []
    for k in range(n):
        q.append(x[0:2])
        tau = ctrl.step(k * Ts, x, ref.at(k * Ts))
        x = _rk4_floats(x, [float(tau[0]), float(tau[1])], p, Ts / substeps, substeps)
    return np.array(q)


def scipy_reference(p, ctrl, ref, T):
    """DOP853 between samples, the torque held; the state at each sample (n, 8)."""
    ctrl.reset()
    Ts, n = ctrl.Ts, int(round(T / ctrl.Ts))
    x = fx.rest_state(ref.before(0.0)[0:2], p)
    xs = []
    for k in range(n):
        t = k * Ts
        xs.append(x)
        tau = ctrl.step(t, x, ref.at(t))
        sol = solve_ivp(lambda _t, xx: numpy_rhs(xx, tau, p), (t, t + Ts), x, method="DOP853",
                        rtol=1e-12, atol=1e-12)
        x = sol.y[:, -1]
    return np.array(xs)


def control_reference(p, ctrl, ref, T, substeps=5):
    """python-control's discrete interconnection of plant and law; joint angles (n, 2), or None."""
    try:
        import control as ct
    except ImportError:
        return None
    Ts, n = ctrl.Ts, int(round(T / ctrl.Ts))
    law, k = ctrl.law, ctrl.constants()
    h = Ts / substeps

    def plant_update(t, x, u, params):
        for _ in range(substeps):
            k1 = numpy_rhs(x, u, p)
            k2 = numpy_rhs(x + h / 2 * k1, u, p)
            k3 = numpy_rhs(x + h / 2 * k2, u, p)
            k4 = numpy_rhs(x + h * k3, u, p)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return x

    def law_at(t, z, y, which):
        return np.array(law(z, y, ref.at(t), k)[which], dtype=float).ravel()

    states = [f"x{i}" for i in range(8)]
    plant = ct.nlsys(plant_update, lambda t, x, u, params: x, inputs=["tau0", "tau1"],
                     outputs=states, states=8, dt=Ts, name="plant")
    law_sys = ct.nlsys(lambda t, z, y, params: law_at(t, z, y, 1),
                       lambda t, z, y, params: law_at(t, z, y, 0),
                       inputs=states, outputs=["tau0", "tau1"], states=2, dt=Ts, name="law")
    loop = ct.interconnect([plant, law_sys], inputs=[], outputs=states)
    x0 = np.concatenate([fx.rest_state(ref.before(0.0)[0:2], p), np.zeros(2)])
    out = ct.input_output_response(loop, np.arange(n) * Ts, 0, X0=x0)
    return out.outputs.T[:, 0:2]


class CReference:
    """``c_reference/loop.c`` with SymPy's expressions, built here by the system compiler."""

    FLAGS = ("-O3", "-march=native", "-ffp-contract=off", "-std=c99", "-fPIC", "-shared")

    def __init__(self):
        cc = shutil.which(os.environ.get("CC", "")) or shutil.which("cc") or shutil.which("gcc")
        if cc is None:
            raise RuntimeError("no C compiler: the C reference cannot be built")
        sys.path.insert(0, str(HERE / "c_reference"))
        import exprs  # noqa: E402 -- the generator beside loop.c

        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            exprs.write(tmp)
            lib = tmp / "loop.so"
            subprocess.run([cc, *self.FLAGS, str(HERE / "c_reference" / "loop.c"), f"-I{tmp}",
                            "-o", str(lib), "-lm"], check=True)
            # Loaded before the folder goes: the mapping outlives the file.
            self.fn = ctypes.CDLL(str(lib)).reference_run
        vp, d = ctypes.c_void_p, ctypes.c_double
        self.fn.argtypes = [vp, vp, ctypes.c_long, vp, vp, vp, d, d, d, d, ctypes.c_int, vp, vp]

    def run(self, p, ctrl, ref, T, substeps=5):
        """Joint angles (n, 2) and torques (n, 2) of the reference loop."""
        n = int(round(T / ctrl.Ts))
        arrays = [np.ascontiguousarray(a, dtype=float) for a in (
            fx.rest_state(ref.before(0.0)[0:2], p), ref.at(np.arange(n) * ctrl.Ts),
            p.to_vector(), ctrl.model.to_vector(), ctrl.c)]
        X, TAU = np.empty((n, 8)), np.empty((n, 2))
        ptr = [a.ctypes.data_as(ctypes.c_void_p) for a in (*arrays, X, TAU)]
        self.fn(ptr[0], ptr[1], n, ptr[2], ptr[3], ptr[4], ctrl.k1, ctrl.k2, ctrl.lam,
                ctrl.Ts, substeps, ptr[5], ptr[6])
        return X[:, 0:2], TAU


def _best(fn, repeats):
    """Smallest wall time of ``repeats`` calls of ``fn`` [s] (the least disturbed by the machine)."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def _plants(p, n, seed=2023):
    rng = np.random.default_rng(seed)
    return [dataclasses.replace(p, m1=p.m1 * a, m2=p.m2 * b, K1=p.K1 * c, K2=p.K2 * d)
            for a, b, c, d in rng.uniform(0.98, 1.02, (n, 4))]


def measure(quick: bool) -> dict:
    """Time every contender; return the measurements (no verdict).

    Keys: ``T`` [s], ``samples``; ``t_fx``, ``t_c``, ``t_py``, ``t_scipy``,
    ``t_control`` (None when skipped) [s per run]; ``t_first`` (first call at a
    new horizon) and ``t_fx_same_T`` (warm, that horizon), medians over five new
    horizons [s]; ``diff`` (a dict:
    contender → largest joint-angle difference from flexexo [rad]); ``batch_n``,
    ``t_batch`` [s, best of three], ``t_c_batch`` (the C reference timed beside the
    batches) [s], ``batch_rate`` [runs/s per core], ``batch_rate_1`` [runs/s in this
    process]; ``scaling`` (a list of
    ``(what, value, seconds)``).
    """
    T = 1.0 if quick else 20.0
    repeats = 3 if quick else 30
    p = fx.Params.paper()
    g = TABLE2["istsmc"]
    ctrl = fx.ISTSMC(surface_gains("triple_pole"), g["k1"], g["k2"], g["lam"], 0.01, p)
    ref = fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5))
    res = fx.simulate(p, ctrl, ref, T)  # compiles (or loads) the loop
    cref = CReference()
    q_c, _ = cref.run(p, ctrl, ref, T)
    # Interleaved, so that both see the same load on the machine.
    t_fx, t_c = [], []
    for _ in range(repeats):
        t_fx.append(_best(lambda: fx.simulate(p, ctrl, ref, T), 1))
        t_c.append(_best(lambda: cref.run(p, ctrl, ref, T), 1))
    m = {"T": T, "samples": int(res.t.size), "t_fx": min(t_fx), "t_c": min(t_c)}
    # Horizons not run before in this process; one first call each is noisy, so the
    # median over five of them is compared with the median of their warm runs.
    firsts, warms = [], []
    for extra in (0.37, 0.41, 0.53, 0.67, 0.79):
        new_T = T + extra
        firsts.append(_best(lambda: fx.simulate(p, ctrl, ref, new_T), 1))
        warms.append(_best(lambda: fx.simulate(p, ctrl, ref, new_T), max(3, repeats // 3)))
    m["t_first"], m["t_fx_same_T"] = statistics.median(firsts), statistics.median(warms)

    t0 = time.perf_counter()
    q_py = python_reference(p, ctrl, ref, T)
    m["t_py"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    x_sp = scipy_reference(p, ctrl, ref, T)
    m["t_scipy"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    q_ct = control_reference(p, ctrl, ref, T)
    m["t_control"] = None if q_ct is None else time.perf_counter() - t0
    q = res.x[:, 0:2]
    m["diff"] = {"C reference": float(np.abs(q - q_c).max()),
                 "plain Python": float(np.abs(q - q_py).max()),
                 "scipy DOP853": float(np.abs(q - x_sp[:, 0:2]).max())}
    if q_ct is not None:
        m["diff"]["python-control"] = float(np.abs(q - q_ct).max())

    m["batch_n"] = 20 if quick else 2000
    plants = _plants(p, m["batch_n"])
    last = lambda r: r.x[-1, 0:2].tolist()  # noqa: E731 -- what the batch returns
    fx.simulate_batch(plants[:CORES], ctrl, ref, T, workers=CORES, summary=last)
    batch_repeats = 1 if quick else 3
    t_c_beside = []  # the C reference under the load the batches see
    t_batch = []
    for _ in range(batch_repeats):
        t_c_beside.append(_best(lambda: cref.run(p, ctrl, ref, T), 5))
        t_batch.append(_best(lambda: fx.simulate_batch(plants, ctrl, ref, T, workers=CORES,
                                                       summary=last), 1))
    m["t_batch"], m["t_c_batch"] = min(t_batch), min(t_c_beside)
    m["batch_rate"] = m["batch_n"] / m["t_batch"] / CORES
    # One core, no worker processes: the lanes' own rate, against the C reference's runs/s.
    one = plants[: max(CORES, m["batch_n"] // 4)]
    m["batch_rate_1"] = len(one) / _best(
        lambda: fx.simulate_batch(one, ctrl, ref, T, workers=1, summary=last), batch_repeats)
    firsts = fx.simulate_batch(one[:3], ctrl, ref, T, workers=1, summary=last)
    # a batch's runs are its plants' single runs, bit for bit
    m["batch_same"] = all(firsts[i] == last(fx.simulate(one[i], ctrl, ref, T)) for i in range(3))

    scaling = []
    if not quick:
        for T_s in (5.0, 20.0, 80.0):
            scaling.append(("T [s]", T_s, _best(lambda: fx.simulate(p, ctrl, ref, T_s), 10)))
        for sub in (5, 10, 20):
            fx.simulate(p, ctrl, ref, 20.0, substeps=sub)
            scaling.append(("substeps", sub,
                            _best(lambda: fx.simulate(p, ctrl, ref, 20.0, substeps=sub), 10)))
        for nb in (100, 1000):
            t0 = time.perf_counter()
            fx.simulate_batch(plants[:nb], ctrl, ref, 20.0, workers=CORES, summary=last)
            scaling.append(("batch runs", nb, time.perf_counter() - t0))
    m["scaling"] = scaling
    return m


def missed_targets(m: dict) -> list[str]:
    """The speed targets that the measurements ``m`` (of :func:`measure`) miss, as sentences."""
    missed = []
    if m["t_fx"] > TARGET_VS_C * m["t_c"]:
        missed.append(f"warm run {m['t_fx'] / m['t_c']:.2f}x the C reference > {TARGET_VS_C:g}x")
    if m["t_first"] > TARGET_FIRST * m["t_fx_same_T"]:
        missed.append(f"first call at a new T {m['t_first'] / m['t_fx_same_T']:.2f}x a warm run "
                      f"> {TARGET_FIRST:g}x")
    if m["batch_rate"] < TARGET_BATCH_RATE:
        missed.append(f"batch {m['batch_rate']:.0f} runs/s per core < {TARGET_BATCH_RATE:g}")
    return missed


def _ms(seconds):
    return f"{seconds * 1e3:9.2f} ms"


def main(argv=None) -> int:
    """Run the benchmark and return the exit status (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="short horizon and small batch (a smoke run: agreement only, no targets)")
    args = ap.parse_args(argv)
    m = measure(args.quick)
    t_fx = m["t_fx"]
    print(f"Case 4, ISTSMC, horizon {m['T']:g} s ({m['samples']} samples), best of the repeats")
    print(f"flexexo simulate, warm     : {_ms(t_fx)}   1.00x")
    print(f"C reference (-O3 native)   : {_ms(m['t_c'])}   {t_fx / m['t_c']:.2f}x slower: flexexo "
          f"(target <= {TARGET_VS_C:g}x)")
    print(f"first call at a new T      : {_ms(m['t_first'])}   {m['t_first'] / m['t_fx_same_T']:.2f}x "
          f"a warm run of that T, medians over 5 new T (target <= {TARGET_FIRST:g}x)")
    print(f"plain Python floats        : {_ms(m['t_py'])}   {m['t_py'] / t_fx:8.0f}x flexexo")
    print(f"scipy DOP853 per sample    : {_ms(m['t_scipy'])}   {m['t_scipy'] / t_fx:8.0f}x flexexo")
    if m["t_control"] is None:
        print("python-control             : skipped (python-control is not installed)")
    else:
        print(f"python-control             : {_ms(m['t_control'])}   "
              f"{m['t_control'] / t_fx:8.0f}x flexexo")
    print(f"batch of {m['batch_n']} runs, {CORES} cores : {m['t_batch']:9.2f} s   "
          f"{m['batch_rate']:.0f} runs/s per core (target >= {TARGET_BATCH_RATE:g}), "
          f"{m['batch_rate'] * m['t_c_batch']:.2f}x the C reference's "
          f"{1 / m['t_c_batch']:.0f} runs/s timed beside it")
    print(f"batch in this process      : {m['batch_rate_1']:9.0f} runs/s, "
          f"{m['batch_rate_1'] * m['t_c_batch']:.1f}x the C reference's {1 / m['t_c_batch']:.0f} "
          f"runs/s; its runs {'equal' if m['batch_same'] else 'DIFFER FROM'} single runs bit for bit")
    for what, value, secs in m["scaling"]:
        print(f"scaling: {what} = {value:g}: {_ms(secs)}")
    for name, d in m["diff"].items():
        print(f"agreement: max |q_flexexo - q_{name}| = {d:.2e} rad (tolerance {AGREE_TOL:g})")
    bad = [n for n, d in m["diff"].items() if not d <= AGREE_TOL]  # NaN disagrees too
    if not m["batch_same"]:
        bad.append("simulate_batch (against single runs, bit for bit)")
    if bad:
        print(f"FAILED: {', '.join(bad)} disagree(s) with flexexo by more than {AGREE_TOL:g} rad",
              file=sys.stderr)
        return 2
    if args.quick:
        print("trajectories agree (quick run: speed targets are judged by the full run only)")
        return 0
    missed = missed_targets(m)
    if missed:
        print("targets NOT met: " + "; ".join(missed))
        return 1
    print("targets met")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
