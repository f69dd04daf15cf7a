"""Time of one ``step`` of each exported controller in C, against a 1 kHz loop's 1 ms.

Each controller of Case 4 as designed (PID, STSMC and ISTSMC with Table 2's
gains, on the printed model) is exported with :func:`flexexo.export.export_c`
and timed by :func:`flexexo.export.time_step`: a small timing program, built
with the flags the tests use (:data:`flexexo.export.STRICT_CFLAGS`), steps the controller
through the measurements and references of the 20-s ISTSMC run (Table 2's
PID diverges within the first second, so its own run is short), ``REPEATS`` times,
timing every step with the monotonic clock. A step's cost is the least time
its sample took over the repeats (one pre-empted repeat on a shared machine
does not count); the script prints the mean and the slowest of these per
controller, in microseconds.

Run: ``python benchmarks/bench_export_c.py [--quick]``. The exit status is 0
when every controller's slowest step is under ``TARGET_STEP_S``, 1 when one is
not, 2 when there is no C compiler or the timing program fails; ``--quick``
(the test suite's smoke run) repeats less and judges nothing.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from flexexo import export
from flexexo.reproduction import reproduce, scenarios
from flexexo.reproduction.cases import run_case

TARGET_STEP_S = 1e-3   # the sample period of a 1 kHz loop
REPEATS = 50
QUICK_REPEATS = 2

def measure(quick: bool) -> dict:
    """Time every controller; ``{name: {"mean": s, "worst": s, "samples": n}}``.

    Raises RuntimeError when there is no C compiler or a timing program fails.
    """
    cc = export.c_compiler()
    if cc is None:
        raise RuntimeError("no C compiler found ($CC, cc, gcc or clang)")
    a = scenarios.AS_DESIGNED
    run = run_case("case4", a)["ISTSMC"]  # the whole 20 s (Table 2's PID diverges)
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, ctrl in a.controllers().items():
            exp = export.export_c(ctrl, Path(tmp, name))
            mean, worst = export.time_step(exp, run.y, run.ref, cc=cc,
                                           repeats=QUICK_REPEATS if quick else REPEATS)
            out[name] = {"mean": mean, "worst": worst, "samples": len(run.t)}
    return out


def missed_targets(m: dict) -> list:
    """The controllers of ``m`` (of :func:`measure`) whose slowest step misses the target."""
    return [f"{name}: slowest step {r['worst'] * 1e6:.1f} µs > {TARGET_STEP_S * 1e6:g} µs"
            for name, r in m.items() if not r["worst"] < TARGET_STEP_S]


def main(argv=None) -> int:
    """Run the benchmark and return the exit status (see the module's docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help=f"{QUICK_REPEATS} repeats instead of {REPEATS} (a smoke run: no verdict)")
    args = ap.parse_args(argv)
    try:
        m = measure(args.quick)
    except RuntimeError as exc:
        print(f"FAILED: {exc}", file=sys.stderr)
        return 2
    for name, r in m.items():
        print(f"{name:>7} step in C: mean {r['mean'] * 1e6:8.2f} µs, slowest {r['worst'] * 1e6:8.2f} µs "
              f"over {r['samples']} samples (target {TARGET_STEP_S * 1e6:g} µs)")
    if args.quick:
        print("timed (quick run: the target is judged by the full run only)")
        return 0
    missed = missed_targets(m)
    print("target NOT met: " + "; ".join(missed) if missed else "target met")
    return 1 if missed else 0


if __name__ == "__main__":
    raise SystemExit(main())
