"""Speed of friction batches on the vector lanes against friction runs one plant at a time.

Every run is Case 4 (both joints on the paper's sines ``q_r = (−0.26, 0.35)·sin(0.5 t)``
rad, 20 s at Ts = 0.01 s), Table 2's ISTSMC, exact measurements, on one of 64
plants whose masses and springs differ by up to 2 % (seeded). With friction
(``PLATFORM_FRICTION`` on both motors) the default integration runs: 9 of Cooper
and Verner's eighth-order steps per sample. All in this process and its thread
(``workers=1``), interleaved, best of the repeats, each timed by the thread's
CPU time (``time.thread_time``), which other processes' load on the machine
lengthens less than the wall clock's:

* the friction batch: ``simulate_batch`` of the 64 plants, on the lanes
  (:func:`flexexo.sim.lanes.looped_source`: the sample in its parts, looped over
  stages and steps in C);
* the same 64 plants one at a time: the same call with the lane driver taken
  away, which is how friction batches ran before (each plant through the scalar
  compiled loop of its single run);
* beside them, the same two without friction (5 classical steps; the lanes run
  its sample flattened whole).

Each run returns a summary (its status and a digest of every float of its
records), so the comparison holds the results too: the batch's must equal the
plant-by-plant ones bit for bit (exit 2 otherwise). The full run also measures
the first build of the friction lane driver in a new process with an empty
compiled-code cache (:meth:`flexexo.sim.engine.Horizon.lanes`), and of the scalar
loop before it, and the frictionless lane driver's, the same way.

The target (exit 1 when missed, full run only): the friction batch at least
:data:`TARGET_RATIO` times faster per run than the plants one at a time.

What was measured (on a 2-core AMD EPYC with AVX2, no AVX-512, shared with
other work at a load of 4 to 9): the friction batch took 23.0 ms of CPU time
per run against 41.9 ms one at a time, 1.82 times faster (1.6 to 1.8 over
runs of the benchmark); without friction 3.8 ms against 5.7 ms, 1.5 times.
The target is missed, for two reasons that this structure does not remove:

* friction's smoothed sign and Stribeck term call libm's ``tanh`` and ``exp``
  for each motor at each of the 99 evaluations of the right-hand side per
  sample, and a libm call runs one lane at a time (a vector ``exp`` or
  ``tanh`` gives other last bits than the scalar one, so a batch would no
  longer equal its single runs). Profiled (perf), those calls
  (``__expm1_fma`` under ``tanh``, ``__ieee754_exp_fma``) took about a third
  of a single friction run's compiled time and more than half of the batch's;
* the lanes themselves gain about two on this machine (four doubles per
  vector instruction): the compiled loops alone, without Python, ran 2.3
  times faster per run in the batch, and the frictionless batch gains 1.5.

With ``exp`` and ``tanh`` replaced, for a measurement only, by a polynomial
from operations that vectorize (other floats than libm's), the friction batch
ran 3.1 to 3.9 times faster per run than its plants one at a time: computing
them so, as :mod:`flexexo.model.trig` does for sine and cosine, would move
every friction run's last bits (single runs included, so the recorded friction
data) and still not reach 10 here.

The first build in a new process with an empty cache (wall clock, at that
load): the friction lane driver 8.8 s after 5.5 s for the scalar loop of the
single runs (the compiler's own CPU time for the lane driver's C about
2.4 s); the frictionless lane driver 92 s (27 s of the compiler's CPU time;
71 s before its statements shared loops). The friction sample flattened whole
had taken minutes. No C reference of the friction loop is timed: the
hand-written loop of ``c_reference/`` has no friction and classical steps only.

Run: ``python benchmarks/bench_friction_batch.py [--quick]``. Exit status: 0
when the batch equals the runs one at a time and (full run) the target is met; 1
when the full run misses it; 2 when a batch's run differs from the same plant
run alone. ``--quick`` (a smoke run: 1 s, 5 plants, no builds) judges equality
only, never speed.
"""
from __future__ import annotations

import argparse
import dataclasses
import hashlib
import os
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager

import numpy as np

import flexexo as fx
from flexexo.reproduction.assumptions import PLATFORM_FRICTION
from flexexo.sim import engine

#: The friction batch at least this many times faster per run than the plants one at a time.
TARGET_RATIO = 10.0
#: Plants in the batch, and the horizon [s]: full run, quick run.
PLANTS, PLANTS_QUICK = 64, 5
T_FULL, T_QUICK = 20.0, 1.0
SINES = fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5))


def plants(n: int, seed: int = 2023) -> list:
    """``n`` arms around Table 1's, masses and springs within ±2 % (seeded)."""
    p = fx.Params.paper()
    rng = np.random.default_rng(seed)
    return [dataclasses.replace(p, m1=p.m1 * a, m2=p.m2 * b, K1=p.K1 * c, K2=p.K2 * d)
            for a, b, c, d in rng.uniform(0.98, 1.02, (n, 4))]


def digest(res) -> tuple:
    """A run's status and a digest of every float of its records (what the batch returns)."""
    h = hashlib.sha256()
    for k in ("t", "x", "y", "tau", "tau_applied", "diag"):
        h.update(np.ascontiguousarray(getattr(res, k)).tobytes())
    return res.status, h.hexdigest()


@contextmanager
def one_at_a_time():
    """Batches without the lane driver: each plant through its single run's compiled loop."""
    lanes = engine.Horizon.lanes
    engine.Horizon.lanes = lambda self: None
    try:
        yield
    finally:
        engine.Horizon.lanes = lanes


def _batch(arms, friction, T):
    return fx.simulate_batch(arms, fx.ISTSMC.paper(fx.Params.paper()), SINES, T, workers=1,
                             summary=digest, friction=friction)


_FIRST_BUILD = """
import sys, time
import flexexo as fx
from flexexo.reproduction.assumptions import PLATFORM_FRICTION
friction = PLATFORM_FRICTION if sys.argv[1] == "friction" else None
loop = fx.ClosedLoop(fx.Params.paper(), fx.ISTSMC.paper(fx.Params.paper()), friction=friction)
t0 = time.perf_counter()
h = loop.horizon(True)
t1 = time.perf_counter()
assert h.lanes() is not None, "no lane driver"
print(t1 - t0, time.perf_counter() - t1)
"""


def first_build(case: str) -> tuple[float, float]:
    """Seconds to build the scalar loop, then the lane driver, of ``case`` ("friction" or
    "smooth") in a new process with an empty compiled-code cache."""
    with tempfile.TemporaryDirectory() as cache:
        out = subprocess.run([sys.executable, "-c", _FIRST_BUILD, case],
                             env={**os.environ, "FLEXEXO_CACHE": cache}, check=True,
                             capture_output=True, text=True)
    scalar, lanes = out.stdout.split()[-2:]
    return float(scalar), float(lanes)


def measure(quick: bool) -> dict:
    """Time the batches and the plants one at a time; return the measurements (no verdict).

    Keys: ``T`` [s], ``n`` (plants); per case ``"friction"`` and ``"smooth"``, a dict
    with ``batch`` and ``alone`` [s per run, best of the repeats] and ``same`` (the
    batch's summaries equal the runs' one at a time); ``builds`` (case → seconds of
    the scalar loop's and of the lane driver's first build, empty in the quick run).
    """
    T = T_QUICK if quick else T_FULL
    arms = plants(PLANTS_QUICK if quick else PLANTS)
    repeats = 1 if quick else 3
    m = {"T": T, "n": len(arms), "builds": {}}
    for case, friction in (("friction", PLATFORM_FRICTION), ("smooth", None)):
        _batch(arms[:2], friction, 0.1)  # builds (or loads) both drivers
        with one_at_a_time():
            _batch(arms[:2], friction, 0.1)
        batch, alone = [], []
        for _ in range(repeats):  # interleaved, so that both see the same load
            t0 = time.thread_time()
            got = _batch(arms, friction, T)
            batch.append((time.thread_time() - t0) / len(arms))
            with one_at_a_time():
                t0 = time.thread_time()
                want = _batch(arms, friction, T)
                alone.append((time.thread_time() - t0) / len(arms))
        m[case] = {"batch": min(batch), "alone": min(alone), "same": got == want}
    if not quick:
        m["builds"] = {case: first_build(case) for case in ("friction", "smooth")}
    return m


def missed_targets(m: dict) -> list[str]:
    """The speed target that the measurements ``m`` (of :func:`measure`) miss, as sentences."""
    ratio = m["friction"]["alone"] / m["friction"]["batch"]
    if ratio < TARGET_RATIO:
        return [f"friction batch {ratio:.2f}x faster per run than one at a time "
                f"< {TARGET_RATIO:g}x"]
    return []


def main(argv=None) -> int:
    """Run the benchmark and return the exit status (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="short horizon, few plants, no builds (a smoke run: equality only)")
    args = ap.parse_args(argv)
    m = measure(args.quick)
    print(f"Case 4, ISTSMC, {m['n']} plants, horizon {m['T']:g} s, this thread's CPU time per "
          f"run, best of the repeats")
    for case, what in (("friction", "friction, rk8 x 9"), ("smooth", "no friction, rk4 x 5")):
        c = m[case]
        print(f"{what:22}: batch {c['batch'] * 1e3:8.2f} ms/run, one at a time "
              f"{c['alone'] * 1e3:8.2f} ms/run, {c['alone'] / c['batch']:5.2f}x; the batch's runs "
              f"{'equal' if c['same'] else 'DIFFER FROM'} the runs one at a time bit for bit")
    for case, (scalar, lanes) in m["builds"].items():
        print(f"first build, empty cache, {case:8}: scalar loop {scalar:6.1f} s, "
              f"lane driver {lanes:6.1f} s")
    bad = [case for case in ("friction", "smooth") if not m[case]["same"]]
    if bad:
        print(f"FAILED: the {' and '.join(bad)} batch differs from its runs one at a time",
              file=sys.stderr)
        return 2
    if args.quick:
        print("batches equal their runs one at a time (quick run: the target is judged by the "
              "full run only)")
        return 0
    missed = missed_targets(m)
    if missed:
        print("target NOT met: " + "; ".join(missed))
        return 1
    print(f"target met (>= {TARGET_RATIO:g}x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
