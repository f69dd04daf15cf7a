"""Accuracy and cost of the integration between samples when the motors have friction.

Every run is the friction rung as it was when the integration was revised
(``flexexo.reproduction.scenarios.FRICTION_AS_REVISED``: Table 1's springs read per radian,
the platform's encoders with filtered-difference rates and zero offsets, the
30 N·m drive limit and ``PLATFORM_FRICTION`` on both motors, seed 0), with Table 2's ISTSMC and STSMC, on Case 4's sines
``q_r = (−0.26, 0.35)·sin(0.5 t)`` rad and on Case 1's step, for 20 s at
Ts = 0.01 s. Between samples the torque is held and the plant is integrated by

* classical Runge–Kutta (``integrator="rk4"``) with 5, 10, 20, 40, 80 (its
  count with friction, the default before the eighth-order steps) and 160
  steps per sample;
* Cooper and Verner's eighth-order Runge–Kutta (``integrator="rk8"``, the
  default with friction) with 2 to 12 steps per sample, 9 by default;

against a reference: the same closed loop with 2560 classical steps per
sample, checked against 5120. For each run and contender it measures, all in
one process:

* ``e5``: the largest joint-angle error over the first 5 s of the closed loop
  against the reference [rad];
* ``e20``: the same over the whole 20 s. After about 10 s it no longer
  measures the integration: a difference of 1e-12 rad grows by about e per
  second in these loops until an encoder count flips (the reference and its
  check, or the compiled loop and CasADi's virtual machine with the same
  integration, part by about 1e-3 rad), so ``e20`` is printed beside that
  floor and judged by nothing;
* ``replay``: the open-loop replay of the reference's first 5 s of torques
  (:func:`flexexo.sim.sample_graph.integrate_zoh`, as the test suite measures the
  integration) against the reference's states, largest error over the full
  state [rad, rad/s];
* ``sample``: the largest one-sample error over the 20 s: each sample
  integrated from the reference's state under its torque
  (:func:`flexexo.sim.sample_graph.zoh_step`) against the reference's next state,
  full state [rad, rad/s];
* the plant evaluations per sample and the time of a warm compiled 20-s run
  of ISTSMC on the sines, as a ratio to the same loop without friction (the
  book's sensing rung, 5 classical steps), contenders interleaved, best of
  the repeats;
* (full run) the first call of the classical and of the eighth-order loop, each
  in a new process with an empty compiled-code cache: what building its
  compiled loop costs [s].

The accuracy criterion (exit 2 when missed): for every run, the ``e5``,
``replay`` and ``sample`` errors of 9 eighth-order steps are no larger than
those of the 80 classical steps, or below what cannot be told apart:
:data:`ERROR_FLOOR` (rounding), and for ``e5`` the reference's own difference
from its check (on the step runs the loop lifts the rounding of thousands of
steps per sample to about 1e-10 rad by 5 s). The speed targets (exit 1 when
missed, full run only): the eighth-order friction run at most
:data:`TARGET_VS_SMOOTH` times the run without friction, and at most
:data:`TARGET_VS_RK4` times the run with 80 classical steps.

What was measured: 9 eighth-order steps (99 plant evaluations per sample)
were at least as accurate as 80 classical ones (320) on all four runs, by a
factor of about two to six on ``e5``, ``replay`` and ``sample``; 8 were not, on
ISTSMC's sines; 6 already met the test suite's criterion (halving the step
changes a 5-s replay by less than 1e-8) but not the accuracy of 80 classical
steps. A warm 20-s friction run took 0.35 to 0.4 of the time of 80 classical
steps: about 6 times the run without friction instead of 16 to 18. Higher order pays because the friction's ``tanh(θ̇/eps)`` has poles
at ``θ̇ = ±iπ·eps/2``: when a motor's rate passes through zero the state
changes on a time scale of ``π·eps/(2|θ̈|)``, a few milliseconds here, which
every fixed step must resolve; stiffness is not the limit (``Fs/eps`` over the
motor inertia times a step of Ts/5 is about 0.3, well inside RK4's stability
region), and an IMEX Runge–Kutta method that takes the friction implicitly
(ARS(4,4,3), Newton on each motor's scalar equation) was less accurate per
evaluation than classical Runge–Kutta, as was RK4 with step doubling
(extrapolated, order 5). The eighth-order steps first stayed an option
because of their first call: the engine flattened their loop into one C
function, whose first call took several seconds against about one and whose
batch build took minutes. The engine now flattens no graph above
``flexexo.sim.engine._FLATTEN_MAX`` instructions, so neither loop is flattened;
the eighth-order steps then became the default with friction (the assumptions
chapter tells that revision and keeps the numbers it moved).

Run: ``python benchmarks/bench_friction.py [--quick]``. Exit status: 0 when
the accuracy criterion and (full run) the speed targets are met; 1 when the
full run misses a speed target; 2 when the accuracy criterion is missed.
``--quick`` (a smoke run: 5 s, two runs, a few contenders, no first calls)
judges accuracy only, never speed.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import casadi as ca
import numpy as np

import flexexo as fx
from flexexo.reproduction import scenarios
from flexexo.sim.sample_graph import DEFAULT_SUBSTEPS, INTEGRATOR_SUBSTEPS, zoh_step
from flexexo.sim.sample_graph import integrate_zoh

#: The eighth-order friction run at most this many times the same run without friction.
TARGET_VS_SMOOTH = 10.0
#: The eighth-order friction run at most this many times the run with 80 classical steps.
TARGET_VS_RK4 = 0.5
#: Errors below this [rad, rad/s] are rounding: the criterion treats them as equal.
ERROR_FLOOR = 1e-13
#: The eighth-order steps (the default with friction), and what they must be at least as
#: accurate as: the 80 classical steps, the default before them.
CANDIDATE = ("rk8", DEFAULT_SUBSTEPS["friction"])
BASELINE = ("rk4", INTEGRATOR_SUBSTEPS["rk4"]["friction"])
#: Steps per sample of the reference and of its check (classical Runge–Kutta).
REFERENCE_STEPS, CHECK_STEPS = 2560, 5120

TS = 0.01
T_SHORT = 5.0


def contenders(quick: bool) -> list:
    """``(integrator, steps per sample)`` in the order they are printed."""
    if quick:
        return [("rk4", 20), ("rk4", 40), BASELINE, ("rk8", 6), CANDIDATE]
    return ([("rk4", n) for n in (5, 10, 20, 40, 80, 160)]
            + [("rk8", n) for n in (2, 3, 4, 6, 8, 9, 10, 12)])


def runs(quick: bool) -> dict:
    """``{name: (controller factory, reference)}`` of the friction rung."""
    a = scenarios.FRICTION_AS_REVISED
    sines, step = fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5)), scenarios.step_reference(a)
    out = {"ISTSMC, Case 4 sines": (a.istsmc, sines), "STSMC, Case 4 sines": (a.stsmc, sines),
           "ISTSMC, Case 1 step": (a.istsmc, step), "STSMC, Case 1 step": (a.stsmc, step)}
    if quick:
        return {k: out[k] for k in ("ISTSMC, Case 4 sines", "STSMC, Case 1 step")}
    return out


def _simulate(make, ref, T, integrator, steps, **kw):
    a = scenarios.FRICTION_AS_REVISED
    return fx.simulate(a.plant(), make(), ref, T, substeps=steps,
                       **{**a.sim_kwargs(0), "integrator": integrator, **kw})


def _one_sample_errors(res, integrator, steps):
    """Largest one-sample error along ``res`` (full state): each sample restarted from ``res``."""
    a = scenarios.FRICTION_AS_REVISED
    X, TAU = res.x, res.tau_applied
    n = len(X) - 1
    step = zoh_step(TS, steps, friction=True, integrator=integrator)
    fv = np.concatenate([a.friction.vector()] * 2)
    nxt = step.map(n)(X[:-1].T, TAU[:-1].T, ca.DM.zeros(4, n),
                      ca.repmat(ca.DM(a.plant().to_vector()), 1, n), ca.repmat(ca.DM(fv), 1, n))
    return float(np.abs(np.array(nxt).T - X[1:]).max())


_FIRST_CALL = """
import sys, time
import flexexo as fx
from flexexo.reproduction import scenarios
a = scenarios.FRICTION_AS_REVISED
t0 = time.perf_counter()
fx.simulate(a.plant(), a.istsmc(), scenarios.sine_reference(), 0.1,
            substeps=int(sys.argv[2]), **{**a.sim_kwargs(0), "integrator": sys.argv[1]})
print(time.perf_counter() - t0)
"""


def first_call(contender) -> float:
    """Seconds of the first run of ``contender``'s loop in a new process with an empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        out = subprocess.run([sys.executable, "-c", _FIRST_CALL, contender[0], str(contender[1])],
                             env={**os.environ, "FLEXEXO_CACHE": cache}, check=True,
                             capture_output=True, text=True)
    return float(out.stdout.split()[-1])


def _best(fn, repeats):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def measure(quick: bool) -> dict:
    """Run every contender on every run; return the measurements (no verdict).

    Keys: ``T`` [s]; ``contenders`` (list of ``(integrator, steps)``);
    ``evals`` (contender → plant evaluations per sample); ``reference``
    (run → ``{"e5": …, "state5": …, "e20": …}``, the reference against its
    check [rad, rad/s]); ``errors`` (run → contender → ``{"e5", "e20",
    "replay", "sample"}`` [rad, rad/s]); ``t_smooth`` [s], ``times``
    (contender → seconds per warm run); ``first`` (the classical and the
    eighth-order steps → seconds of their first call with an empty cache;
    empty in the quick run).
    """
    T = T_SHORT if quick else 20.0
    k5 = int(round(T_SHORT / TS))
    a = scenarios.FRICTION_AS_REVISED
    plant = a.plant()
    cons = contenders(quick)
    m = {"T": T, "contenders": cons, "reference": {}, "errors": {},
         "evals": {c: (4 if c[0] == "rk4" else 11) * c[1] for c in cons}}
    for name, (make, ref) in runs(quick).items():
        r = _simulate(make, ref, T, "rk4", REFERENCE_STEPS)
        chk = _simulate(make, ref, T, "rk4", CHECK_STEPS)
        m["reference"][name] = {"e5": float(np.abs(r.x[:k5 + 1, 0:2] - chk.x[:k5 + 1, 0:2]).max()),
                                "state5": float(np.abs(r.x[:k5 + 1] - chk.x[:k5 + 1]).max()),
                                "e20": float(np.abs(r.x[:, 0:2] - chk.x[:, 0:2]).max())}
        k = min(k5, len(r.x) - 1)  # samples replayed: the first 5 s, or all but the last
        errs = {}
        for integ, n in cons:
            run = _simulate(make, ref, T, integ, n)
            replay = integrate_zoh(plant, r.x[0], r.tau_applied[:k], TS, n, a.friction, integ)
            errs[integ, n] = {
                "e5": float(np.abs(run.x[:k5 + 1, 0:2] - r.x[:k5 + 1, 0:2]).max()),
                "e20": float(np.abs(run.x[:, 0:2] - r.x[:, 0:2]).max()),
                "replay": float(np.abs(replay - r.x[:k + 1]).max()),
                "sample": _one_sample_errors(r, integ, n)}
        m["errors"][name] = errs
    # Cost: ISTSMC on the sines, 20 s, compiled and warm, interleaved with the smooth run.
    make, ref = runs(False)["ISTSMC, Case 4 sines"]
    smooth = scenarios.SENSING_AS_REVISED
    if smooth.replace(friction=a.friction) != a:
        raise RuntimeError("the friction rung is no longer the sensing rung with friction")

    def run_smooth():
        return fx.simulate(smooth.plant(), smooth.istsmc(), ref, 20.0, **smooth.sim_kwargs(0))

    jobs = {c: (lambda c=c: _simulate(make, ref, 20.0, *c)) for c in cons}
    run_smooth()
    for job in jobs.values():
        job()  # builds (or loads) each loop
    repeats = 3 if quick else 15
    t_smooth, times = [], {c: [] for c in cons}
    for _ in range(repeats):
        t_smooth.append(_best(run_smooth, 1))
        for c, job in jobs.items():
            times[c].append(_best(job, 1))
    m["t_smooth"] = min(t_smooth)
    m["times"] = {c: min(v) for c, v in times.items()}
    m["first"] = {} if quick else {c: first_call(c) for c in (BASELINE, CANDIDATE)}
    return m


def accuracy_missed(m: dict) -> list[str]:
    """Where the eighth-order steps are less accurate than the 80 classical ones (and above the floor), as sentences."""
    missed = []
    for name, errs in m["errors"].items():
        new, old = errs[CANDIDATE], errs[BASELINE]
        for what in ("e5", "replay", "sample"):
            floor = max(ERROR_FLOOR, m["reference"][name]["e5"] if what == "e5" else 0.0)
            if not new[what] <= max(old[what], floor):  # NaN misses too
                missed.append(f"{name}: {what} {new[what]:.2e} > {old[what]:.2e} "
                              f"({BASELINE[0]}, {BASELINE[1]} steps)")
    return missed


def speed_missed(m: dict) -> list[str]:
    """The speed targets that the measurements ``m`` miss, as sentences."""
    t = m["times"][CANDIDATE]
    missed = []
    if t > TARGET_VS_SMOOTH * m["t_smooth"]:
        missed.append(f"eighth-order friction run {t / m['t_smooth']:.2f}x the run without "
                      f"friction > {TARGET_VS_SMOOTH:g}x")
    if t > TARGET_VS_RK4 * m["times"][BASELINE]:
        missed.append(f"eighth-order friction run {t / m['times'][BASELINE]:.2f}x the run "
                      f"with {BASELINE[1]} classical steps > {TARGET_VS_RK4:g}x")
    return missed


def _label(c):
    return f"{c[0]} x{c[1]:<4d}"


def main(argv=None) -> int:
    """Run the benchmark and return the exit status (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="5 s, two runs, a few contenders (a smoke run: accuracy only, no targets)")
    args = ap.parse_args(argv)
    m = measure(args.quick)
    print(f"Friction rung, horizon {m['T']:g} s, Ts = {TS:g} s; reference: {REFERENCE_STEPS} "
          f"classical steps per sample")
    for name, r in m["reference"].items():
        print(f"reference vs {CHECK_STEPS} steps, {name}: first 5 s {r['e5']:.1e} rad "
              f"(state {r['state5']:.1e}); whole run {r['e20']:.1e} rad (the loop's sensitivity)")
    for name, errs in m["errors"].items():
        print(f"\n{name}: largest error against the reference")
        print("integrator  evals/sample   e5 [rad]   e20 [rad]   replay 5 s   one sample")
        for c in m["contenders"]:
            e = errs[c]
            mark = {BASELINE: "  (the default before)", CANDIDATE: "  (default)"}.get(c, "")
            print(f"{_label(c)}  {m['evals'][c]:8d}    {e['e5']:9.1e}   {e['e20']:9.1e}   "
                  f"{e['replay']:9.1e}    {e['sample']:9.1e}{mark}")
    print(f"\ncost of a warm 20-s run (ISTSMC, sines); without friction: "
          f"{m['t_smooth'] * 1e3:.2f} ms")
    for c in m["contenders"]:
        t = m["times"][c]
        print(f"{_label(c)}  {t * 1e3:8.2f} ms   {t / m['t_smooth']:6.2f}x without friction   "
              f"{t / m['times'][BASELINE]:5.2f}x {BASELINE[0]} x{BASELINE[1]}")
    for c, t in m["first"].items():
        print(f"first call, empty cache, {_label(c)}: {t:.2f} s (builds its compiled loop)")
    bad = accuracy_missed(m)
    if bad:
        print(f"FAILED: {CANDIDATE[0]} x{CANDIDATE[1]} is less accurate than {BASELINE[0]} "
              f"x{BASELINE[1]}: " + "; ".join(bad), file=sys.stderr)
        return 2
    print(f"accuracy: {CANDIDATE[0]} x{CANDIDATE[1]} at least as accurate as "
          f"{BASELINE[0]} x{BASELINE[1]} on every run")
    if args.quick:
        print("quick run: speed targets are judged by the full run only")
        return 0
    missed = speed_missed(m)
    if missed:
        print("targets NOT met: " + "; ".join(missed))
        return 1
    print(f"targets met ({CANDIDATE[0]} x{CANDIDATE[1]} friction run <= {TARGET_VS_SMOOTH:g}x "
          f"the run without friction, <= {TARGET_VS_RK4:g}x {BASELINE[0]} x{BASELINE[1]})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
