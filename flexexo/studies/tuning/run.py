"""Every controller tuned by one stated procedure: PID, STSMC and ISTSMC compared fairly.

Table 2 gives each controller its own hand-picked gains, and on the reproduction's base
rung its PID loses the arm. A comparison of the three laws means something only if each
was tuned the same way. The procedure, stated before any result:

* **the rung and the cases** (:mod:`~flexexo.studies.tuning.spec`): one deterministic rung
  of the ladder (by default its base, ``"designed"``) and the tuning cases (by default
  Case 4's sines); the cases the tuning does not see judge the result
  (:mod:`flexexo.studies.tuning.verdicts`);
* **the search spaces and the cost** (:mod:`~flexexo.studies.tuning.space`): every gain
  over a stated range around Table 2's, the surface's triple pole and ISTSMC's λ
  included; the mean tracking error plus a stated weight on the torque's variation, lost
  runs penalized above any finished run;
* **the platform's limits**, if the spec asks for them (the second procedure, "tuned
  within the platform's limits"): the drive's torque limit in the plant
  (``[tuning] torque_limit``), and runs beyond the plausibility check's limits costed
  above every run within them (``[cost] limit_penalty``);
* **the optimizer** (:func:`tune`, :data:`OPTIMIZER`): scipy's ``differential_evolution``
  (best1bin, dithered mutation (0.5, 1), recombination 0.7, no polishing, no early stop)
  on the unit cube of each space, with the same population and the same number of
  evaluations for every controller and seed, from a Latin hypercube drawn from the seed.
  Each generation's candidates run side by side on the batch engine's lanes
  (:class:`Evaluator`), each as :func:`~flexexo.sim.simulation.simulate` runs it alone.

:func:`run_tuning` runs a spec into a folder (``spec.toml``, ``tuning.json``,
``history.parquet``, ``manifest.json``) and :func:`load_tuning` reads it back. From the
shell: ``python -m flexexo.studies.tuning SPEC --out DIR [--workers N]``.
"""
from __future__ import annotations

import dataclasses
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexexo import _manifest
from flexexo._version import __version__
from flexexo.reproduction.scenarios import scenario
from flexexo.sim import engine, layouts
from flexexo.sim.closed_loop import ClosedLoop, rest_state
from flexexo.studies.sweep.grid import case_inputs
from flexexo.studies.tuning.space import (AT_BOUND, COST_CAP, LIMIT_BASE, LIMIT_SLOPE, LIMITS,
                                          LOST_BASE, LOST_SLOPE, SPACES, limit_excess,
                                          run_cost, settings_of)
from flexexo.studies.tuning.spec import TuningSpec, load_tuning_spec, tuning_spec_from_dict

__all__ = ["tuning_assumptions", "Evaluator", "tune", "run_tuning", "Tuning", "load_tuning", "OPTIMIZER", "FORMAT",
           "WRITER", "main"]

#: Version of the layout of ``tuning.json`` and ``history.parquet``.
FORMAT = "flexexo.tuning/1"
#: The manifest's ``writer``: the folders :func:`run_tuning` wrote.
WRITER = "flexexo.studies.tuning.run_tuning"
#: The optimizer's settings, the same for every controller.
OPTIMIZER = {"method": "scipy.optimize.differential_evolution", "strategy": "best1bin",
             "mutation": (0.5, 1.0), "recombination": 0.7, "polish": False, "tol": 0.0,
             "atol": 0.0, "updating": "deferred",
             "init": "Latin hypercube of `population` points, drawn from the seed"}


# --------------------------------------------------------------------------- the cost

class _Inputs:
    """A run's whole input stream, made once, that also gives the recorded reference."""

    def __init__(self, U):
        self.U = U

    def __call__(self, k0, k1):
        return self.U[k0:k1]

    def reference(self, rows):
        return self.U[:rows, layouts.INPUT.slice("r")]


@dataclass(frozen=True)
class _Case:
    name: str
    reference: object
    T: float
    loop: ClosedLoop
    n: int
    x0: np.ndarray
    U: np.ndarray


def tuning_assumptions(spec: TuningSpec):
    """The assumptions a spec tunes under: its rung's, with its torque limit if it sets one.

    Parameters
    ----------
    spec : TuningSpec

    Returns
    -------
    Assumptions
        ``scenario(spec.rung).assumptions``, with ``tau_max = spec.torque_limit`` [N·m]
        when that is not None.
    """
    a = scenario(spec.rung).assumptions
    return a if spec.torque_limit is None else a.replace(tau_max=float(spec.torque_limit))


class Evaluator:
    """The cost of candidate gains of one controller on a spec's rung and tuning cases.

    The loop of each case is built once around the rung's plant, sensor, friction, torque
    limit (the spec's ``torque_limit`` if it sets one) and the case's faults; a candidate is
    the same loop with the controller that the rung's
    :class:`~flexexo.reproduction.assumptions.Assumptions` build with its gains
    (:func:`~flexexo.studies.tuning.space.settings_of`). Candidates run side by side on the
    batch engine's lanes, each giving what :func:`~flexexo.sim.simulation.simulate` gives it
    alone, bit for bit.

    Parameters
    ----------
    spec : TuningSpec
    controller : {"pid", "stsmc", "istsmc"}
    compile : bool
        Compile the loop to C (else CasADi's virtual machine, one run at a time).
    """

    def __init__(self, spec: TuningSpec, controller: str, compile: bool = True):
        self.spec, self.name, self.compile = spec, controller, compile
        self.space = SPACES[controller]
        self.a = tuning_assumptions(spec)
        base = self.controller(None)
        self.cases = []
        for case in spec.cases:
            ref, faults = case_inputs(self.a, case)
            T = spec.horizon(case)
            loop = ClosedLoop(self.a.plant(), base, disturbances=faults, **self.a.sim_kwargs(0))
            n = int(round(T / loop.Ts))
            U = loop.inputs(ref, n)(0, n)
            U.flags.writeable = False
            self.cases.append(_Case(case, ref, T, loop, n,
                                    rest_state(ref.before(0.0)[0:2], self.a.plant()), U))
        self.horizon = self.cases[0].loop.horizon(compile)
        self.batched = compile and self.horizon.lanes() is not None

    def controller(self, values):
        """The controller with the gains ``values`` (Table 2's if None).

        Parameters
        ----------
        values : sequence of float or None
            One value per gain of the space, in its unit.

        Returns
        -------
        Controller
        """
        a = self.a if values is None else self.a.replace(gains=settings_of(self.name, values))
        return {"pid": a.pid, "stsmc": a.stsmc, "istsmc": a.istsmc}[self.name]()

    def values(self, unit) -> list:
        """The gains at a point of the unit cube.

        Parameters
        ----------
        unit : (n_gains,) array_like
            Positions in [0, 1], one per gain.

        Returns
        -------
        list of float
        """
        return [g.value(float(u)) for g, u in zip(self.space, unit)]

    def results(self, controllers) -> list:
        """Every case's run of each controller.

        Parameters
        ----------
        controllers : sequence of Controller

        Returns
        -------
        list of list of SimulationResult
            ``[case][candidate]``.
        """
        out = []
        for c in self.cases:
            loops = [dataclasses.replace(c.loop, controller=k) for k in controllers]
            if self.batched and len(loops) > 1:
                runs = []
                for i in range(0, len(loops), 64):  # at most 64 runs' records at once
                    part = loops[i:i + 64]
                    runs += engine.run_batch(c.loop.horizon(True),
                                             [lp.initial_state(c.x0, c.U[0]) for lp in part],
                                             _Inputs(c.U), c.n, [lp.settings() for lp in part],
                                             1, c.loop.bounds)
                out.append([lp.finish(r, _Inputs(c.U), c.n,
                                      lp.meta(c.reference, c.T, c.x0, "compiled-batch"))
                            for lp, r in zip(loops, runs)])
            else:
                out.append([lp.run(c.reference, c.T, x0=c.x0, compile=self.compile)
                            for lp in loops])
        return out

    def cost_of(self, controllers) -> np.ndarray:
        """The cost of each controller over the tuning cases.

        Parameters
        ----------
        controllers : sequence of Controller

        Returns
        -------
        numpy.ndarray, shape (len(controllers),)
            The mean over the cases of :func:`~flexexo.studies.tuning.space.run_cost` if every
            case finished (within the platform's limits, under ``limit_penalty``); else
            ``LOST_BASE + LOST_SLOPE·(1 − S)`` with ``S`` the mean part of the horizons
            survived, if a case was lost; else (every case finished, some beyond the
            limits) ``LIMIT_BASE + LIMIT_SLOPE·min(1, X)`` with ``X`` the largest
            :func:`~flexexo.studies.tuning.space.limit_excess` over the cases.
        """
        runs = self.results(controllers)
        per = [[run_cost(r, c.T, self.spec.torque_weight) for r in rs]
               for c, rs in zip(self.cases, runs)]
        out = []
        for k in range(len(controllers)):
            costs, survived = zip(*(p[k] for p in per))
            finished = all(x <= COST_CAP for x in costs)  # a lost case costs more than the cap
            if not finished:
                out.append(LOST_BASE + LOST_SLOPE * (1.0 - float(np.mean(survived))))
                continue
            excess = (max(limit_excess(rs[k]) for rs in runs) if self.spec.limit_penalty
                      else 0.0)
            out.append(float(np.mean(costs)) if excess == 0.0
                       else LIMIT_BASE + LIMIT_SLOPE * min(1.0, excess))
        return np.array(out)

    def __call__(self, units) -> np.ndarray:
        """Costs of points of the unit cube: the optimizer's objective.

        Parameters
        ----------
        units : (n_gains, S) or (n_gains,) array_like
            As ``differential_evolution(vectorized=True)`` passes them.

        Returns
        -------
        numpy.ndarray, shape (S,)
        """
        x = np.asarray(units, dtype=float).reshape(len(self.space), -1)
        return self.cost_of([self.controller(self.values(col)) for col in x.T])


# --------------------------------------------------------------------------- the optimizer

def tune(evaluator: Evaluator, seed: int) -> dict:
    """Tune one controller from one optimizer seed, with the spec's budget.

    Parameters
    ----------
    evaluator : Evaluator
        The controller's costs on the spec's rung and cases.
    seed : int
        Seeds the initial Latin hypercube and the optimizer's generator.

    Returns
    -------
    dict
        ``controller``, ``seed``, ``costs`` (every evaluation's cost, in order), ``best_cost``,
        ``best_unit`` and ``best`` (``{gain: value}``) of the best evaluation, ``nfev``,
        ``seconds`` (wall time) and the optimizer's ``message``.
    """
    from scipy.optimize import differential_evolution
    from scipy.stats import qmc

    spec, n = evaluator.spec, len(evaluator.space)
    costs = []

    def objective(units):
        c = evaluator(units)
        costs.extend(c.tolist())
        return c

    init = qmc.LatinHypercube(d=n, rng=np.random.default_rng([seed, n])).random(spec.population)
    t0 = time.perf_counter()
    res = differential_evolution(
        objective, [(0.0, 1.0)] * n, strategy=OPTIMIZER["strategy"],
        maxiter=spec.generations - 1, tol=OPTIMIZER["tol"], atol=OPTIMIZER["atol"],
        mutation=OPTIMIZER["mutation"], recombination=OPTIMIZER["recombination"],
        rng=np.random.default_rng(seed), polish=OPTIMIZER["polish"], init=init,
        updating=OPTIMIZER["updating"], vectorized=True)
    seconds = time.perf_counter() - t0
    best = int(np.argmin(costs))
    if costs[best] != res.fun:  # the population keeps the best evaluated point
        raise RuntimeError(f"internal: the optimizer's best {res.fun!r} is not the best "
                           f"evaluated cost {costs[best]!r}")
    unit = [float(u) for u in res.x]
    return {"controller": evaluator.name, "seed": int(seed), "costs": costs,
            "best_cost": float(res.fun), "best_unit": unit,
            "best": dict(zip((g.name for g in evaluator.space), evaluator.values(unit))),
            "nfev": len(costs), "seconds": seconds, "message": str(res.message)}


_EVALUATORS: dict = {}  # filled before a pool forks: its workers inherit the built loops


def _job(args):
    controller, seed = args
    return tune(_EVALUATORS[controller], seed)


def _at_bound(space, unit) -> dict:
    return {g.name: ("low" if u <= AT_BOUND else "high" if u >= 1.0 - AT_BOUND else None)
            for g, u in zip(space, unit)}


def _record(spec: TuningSpec, runs: list, table2: dict, seconds: float, workers: int,
            batched: bool) -> dict:
    import scipy

    from flexexo.reproduction.reproduce import fingerprint

    best = {}
    for c in spec.controllers:
        mine = [r for r in runs if r["controller"] == c]
        top = min(mine, key=lambda r: (r["best_cost"], r["seed"]))
        best[c] = {"seed": top["seed"], "cost": top["best_cost"], "gains": top["best"],
                   "at_bound": _at_bound(SPACES[c], top["best_unit"]),
                   "settings": [list(s) for s in settings_of(c, top["best"].values())]}
    total = sum(r["nfev"] for r in runs)
    return {
        "format": FORMAT, "name": spec.name, "version": __version__,
        "fingerprint": fingerprint(), "spec": spec.describe(), "spec_sha256": spec.digest(),
        "optimizer": {**OPTIMIZER, "scipy": scipy.__version__},
        "cost": {"definition": "mean over the tuning cases of min(E + w·V, cap) for finished "
                               "runs, E = Ts·Σ(|e1|+|e2|)/T [deg], V = Σ(|Δτ1|+|Δτ2|)/T "
                               "[N·m/s]; lost or diverged in a case: lost_base + "
                               "lost_slope·(1 − mean part of the horizons survived)",
                 "torque_weight": spec.torque_weight, "cap": COST_CAP, "lost_base": LOST_BASE,
                 "lost_slope": LOST_SLOPE, "at_bound": AT_BOUND,
                 **({"limits": {"definition": "every case finished, some beyond a limit of the "
                                              "plausibility check: limit_base + limit_slope·"
                                              "min(1, X), X = max over the cases and limits of "
                                              "peak/limit − 1",
                                "limit_base": LIMIT_BASE, "limit_slope": LIMIT_SLOPE,
                                "limits": [list(x) for x in LIMITS]}}
                    if spec.limit_penalty else {})},
        "spaces": {c: [dataclasses.asdict(g) for g in SPACES[c]] for c in spec.controllers},
        "budget": {"evaluations_per_seed": spec.evaluations, "population": spec.population,
                   "generations": spec.generations, "seeds": list(spec.seeds),
                   "evaluations_per_controller": spec.evaluations * len(spec.seeds),
                   "runs": total * len(spec.cases)},
        "table2_cost": table2,
        "runs": [{k: v for k, v in r.items() if k != "costs"} for r in runs],
        "best": best,
        "speed": {"runs": total * len(spec.cases), "seconds": seconds, "workers": workers,
                  "batched": batched, "runs_per_s": total * len(spec.cases) / seconds},
    }


def _history(runs: list):
    import pandas as pd

    frames = []
    for r in runs:
        c = np.array(r["costs"], dtype=float)
        frames.append(pd.DataFrame({"controller": r["controller"], "seed": np.int64(r["seed"]),
                                    "evaluation": np.arange(1, len(c) + 1, dtype=np.int64),
                                    "cost": c, "best": np.minimum.accumulate(c)}))
    return pd.concat(frames, ignore_index=True)


def run_tuning(spec, out, *, workers: int = 2, compile: bool = True) -> "Tuning":
    """Tune every controller of a spec from every seed, and write the results to ``out``.

    Parameters
    ----------
    spec : TuningSpec or path-like
        The study, or its TOML file (copied to ``out/spec.toml``).
    out : path-like
        New, empty, or a folder an earlier ``run_tuning`` wrote (with none of its files
        changed since); replaced whole.
    workers : int
        Processes, >= 1: the (controller, seed) pairs are shared among them.
    compile : bool
        Compile the loops to C.

    Returns
    -------
    Tuning
        What was written, as :func:`load_tuning` reads it.

    Raises
    ------
    ValueError
        If ``workers`` is not a positive integer, ``out`` holds files this function did not
        write, or as :func:`~flexexo.studies.tuning.spec.load_tuning_spec`.
    """
    import multiprocessing
    import shutil
    import tempfile

    text = None
    if not isinstance(spec, TuningSpec):
        text = Path(spec).read_text(encoding="utf-8")
        spec = load_tuning_spec(spec)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers: expected a positive integer, got {workers!r}")
    out = Path(out).expanduser().resolve()
    _manifest.check(out, WRITER, "out", "run_tuning")
    t0 = time.perf_counter()
    _EVALUATORS.clear()
    table2 = {}
    for c in spec.controllers:  # built (and compiled) before the workers fork
        ev = _EVALUATORS[c] = Evaluator(spec, c, compile)
        table2[c] = float(ev.cost_of([ev.controller(None)])[0])
    jobs = [(c, s) for c in spec.controllers for s in spec.seeds]
    try:
        if workers > 1 and "fork" in multiprocessing.get_all_start_methods():
            with multiprocessing.get_context("fork").Pool(min(workers, len(jobs))) as pool:
                runs = pool.map(_job, jobs, chunksize=1)
        else:
            runs = [_job(j) for j in jobs]
        batched = all(ev.batched for ev in _EVALUATORS.values())
    finally:
        _EVALUATORS.clear()
    record = _record(spec, runs, table2, time.perf_counter() - t0, workers, batched)
    out.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".part", dir=out.parent))
    try:
        _manifest.write_text(work / "spec.toml", text if text is not None else _render(spec))
        _manifest.write_text(work / "tuning.json",
                             json.dumps(record, indent=1, ensure_ascii=False) + "\n")
        _history(runs).to_parquet(work / "history.parquet", engine="pyarrow", index=False)
        _manifest.write(work, WRITER)
        _manifest.check(out, WRITER, "out", "run_tuning")  # again: it may have changed
        if out.exists():
            shutil.rmtree(out)
        work.replace(out)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    return load_tuning(out)


def _render(spec: TuningSpec) -> str:
    from flexexo.studies.store import toml_value

    d = spec.describe()
    lines = [f"# tuning {spec.name!r}, as flexexo.studies.tuning reads it", "[tuning]"]
    lines += [f"{k} = {toml_value(v)}" for k, v in d["tuning"].items() if v is not None]
    lines += ["", "[cost]"] + [f"{k} = {toml_value(v)}" for k, v in d["cost"].items()]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class Tuning:
    """A tuning's results, as :func:`run_tuning` wrote them.

    Attributes
    ----------
    record : dict
        ``tuning.json``: the spec, the procedure (optimizer, cost, spaces, budget), Table
        2's cost, each (controller, seed) run's best and each controller's best over the
        seeds (``record["best"]``), and the speed.
    history : pandas.DataFrame
        ``history.parquet``: ``controller``, ``seed``, ``evaluation`` (from 1), ``cost``
        and ``best`` (the lowest cost so far), one row per evaluation.
    """

    record: dict
    history: object

    @property
    def spec(self) -> TuningSpec:
        """The spec the tuning ran."""
        return tuning_spec_from_dict(self.record["spec"] | {
            "tuning": {k: v for k, v in self.record["spec"]["tuning"].items() if v is not None}})

    def gains(self, controllers=None) -> tuple:
        """The best gains of each controller, as ``Assumptions.gains`` takes them.

        Parameters
        ----------
        controllers : sequence of str, optional
            By default every controller tuned.

        Returns
        -------
        tuple of (str, str, value)
        """
        names = self.record["spec"]["tuning"]["controllers"] if controllers is None else controllers
        return tuple((c, k, tuple(v) if isinstance(v, list) else v)
                     for c in names for c, k, v in self.record["best"][c]["settings"])


def load_tuning(folder) -> Tuning:
    """Read what :func:`run_tuning` wrote.

    Parameters
    ----------
    folder : path-like

    Returns
    -------
    Tuning

    Raises
    ------
    ValueError
        If ``folder`` holds no ``tuning.json`` of this format.
    """
    import pandas as pd

    folder = Path(folder)
    try:
        record = json.loads((folder / "tuning.json").read_text())
    except (OSError, ValueError):
        raise ValueError(f"folder: expected a folder written by run_tuning, got "
                         f"{str(folder)!r}, which holds no readable tuning.json") from None
    if record.get("format") != FORMAT:
        raise ValueError(f"folder: expected format {FORMAT!r}, got {record.get('format')!r}")
    return Tuning(record, pd.read_parquet(folder / "history.parquet", engine="pyarrow"))


def main(argv=None) -> int:
    """``python -m flexexo.studies.tuning SPEC --out DIR [--workers N]``.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (``sys.argv[1:]`` by default).

    Returns
    -------
    int
        0 on success, 2 for a bad spec or argument (one line on stderr naming it).
    """
    import argparse

    ap = argparse.ArgumentParser(prog="python -m flexexo.studies.tuning",
                                 description="Tune PID, STSMC and ISTSMC by one procedure.")
    ap.add_argument("spec", help="the tuning's TOML file")
    ap.add_argument("--out", required=True, help="output folder (replaced whole)")
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    args = ap.parse_args(argv)
    try:
        t = run_tuning(args.spec, args.out, workers=args.workers)
    except (ValueError, OSError) as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    for c, b in t.record["best"].items():
        print(f"{c}: cost {b['cost']:.4g} (Table 2: {t.record['table2_cost'][c]:.4g}), "
              f"seed {b['seed']}: " + ", ".join(f"{k} = {v:.4g}" for k, v in b["gains"].items()))
    sp = t.record["speed"]
    print(f"{sp['runs']} runs in {sp['seconds']:.1f} s ({sp['runs_per_s']:.0f} runs/s); "
          f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
