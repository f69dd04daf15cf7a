"""Record the numbers of the friction scenarios under the integrator they had before.

Until the revision told in the assumptions chapter (section *Revised: the
integration with friction*), runs with motor friction took 80 classical
Runge–Kutta steps per sample; they now take 9 eighth-order steps. This script
reruns every friction scenario, every seed, with the old steps
(``Assumptions.integrator = "rk4"``, whose default step count with friction is
80) and writes their numbers, as :func:`flexexo.reproduction.reproduce.run_scenario` gives
them, to ``book/data/friction_rk4x80_numbers.json``. The chapter judges them
with the current rules beside the current numbers. The test suite reruns one
scenario and seed and checks the file.

Run: ``python scripts/friction_integrator_before.py [--workers N]``.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
from pathlib import Path

from flexexo.reproduction import reproduce, scenarios
from flexexo.sim import sample_graph

OUT = Path(__file__).resolve().parent.parent / "book" / "data" / "friction_rk4x80_numbers.json"
#: The integration the friction scenarios had before the revision.
BEFORE = "rk4"


def before_scenarios() -> list:
    """Every scenario with friction, its assumptions naming the old integrator."""
    return [dataclasses.replace(s, assumptions=s.assumptions.replace(integrator=BEFORE))
            for s in scenarios.SCENARIOS if s.assumptions.friction is not None]


def _task(args):
    key, seed = args
    sc = next(s for s in before_scenarios() if s.key == key)
    n = reproduce.run_scenario(sc, seed).to_json()
    n.pop("runs")  # each run's record (messages, loss measures) is in the reproduction itself
    return key, seed, n


def record(workers: int = 2) -> dict:
    """The numbers of :func:`before_scenarios`, every seed: ``{key: [numbers of each seed]}``."""
    tasks = [(s.key, seed) for s in before_scenarios() for seed in s.assumptions.seeds]
    with multiprocessing.get_context("fork").Pool(workers) as pool:
        done = pool.map(_task, tasks, chunksize=1)
    numbers = {s.key: [None] * len(s.assumptions.seeds) for s in before_scenarios()}
    for key, seed, n in done:
        numbers[key][seed] = n
    return numbers


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    args = ap.parse_args(argv)
    substeps = sample_graph.INTEGRATOR_SUBSTEPS[BEFORE]["friction"]
    data = {"about": f"Numbers of every friction scenario and seed with {substeps} classical "
                     f"Runge-Kutta steps per sample, the integration they had before the "
                     f"eighth-order steps became the default; written by "
                     f"scripts/friction_integrator_before.py.",
            "integrator": BEFORE, "substeps": substeps, "numbers": record(args.workers)}
    tmp = OUT.with_name(f".{OUT.name}.part")
    tmp.write_text(json.dumps(data, indent=1, ensure_ascii=False, sort_keys=True) + "\n")
    tmp.replace(OUT)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
