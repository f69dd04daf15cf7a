"""The tuning procedure (flexexo.studies.tuning): its cost, its spaces, its optimizer, its data.

A small version of the tuning (a few evaluations of a few seconds' runs) is checked against
a recorded reference, ``tests/data/tuning_small_reference.json``; regenerate it with
``python tests/test_tuning.py`` after a change that is meant to move it, and say why in the
commit. On the machine that wrote it the numbers agree to the last bit; elsewhere the
compiled loop may differ in the last bits, hence :data:`REFERENCE_RTOL`.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from flexexo.paper import surface_gains
from flexexo.reproduction.scenarios import AS_DESIGNED, sine_reference
from flexexo.sim.simulation import simulate
from flexexo.studies.tuning.run import Evaluator, load_tuning, main, run_tuning, tune
from flexexo.studies.tuning.space import (COST_CAP, LOST_BASE, LOST_SLOPE, SPACES, TORQUE_WEIGHT,
                                          run_cost, settings_of)
from flexexo.studies.tuning.spec import load_tuning_spec, tuning_spec_from_dict

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "data" / "tuning_small_reference.json"
COMMITTED = ROOT / "book" / "data" / "tuning"
#: Relative tolerance of the small tuning's costs and optima against the reference.
REFERENCE_RTOL = 1e-6
#: The small version: every controller, two seeds, two generations of eight, 4 s of Case 4.
SMALL = {"tuning": {"name": "small", "seeds": [0, 1], "evaluations": 16, "population": 8,
                    "T": 4.0}}


@pytest.fixture(scope="module")
def small():
    return tuning_spec_from_dict(SMALL)


@pytest.fixture(scope="module")
def evaluators(small):
    return {c: Evaluator(small, c) for c in small.controllers}


def _small_results(evaluators, small):
    return {f"{c}/{s}": tune(evaluators[c], s) for c in small.controllers for s in small.seeds}


def _independent_cost(res, T):
    """The cost of a finished run, from its arrays, without the package's cost code."""
    err = np.abs(res.error).sum() * res.meta["Ts"] / T
    var = np.abs(np.diff(res.tau, axis=0)).sum() / T
    return min(math.degrees(err) + TORQUE_WEIGHT * var, COST_CAP)


def test_small_tuning_matches_its_recorded_reference(evaluators, small):
    ref = json.loads(REFERENCE.read_text())
    got = _small_results(evaluators, small)
    assert sorted(got) == sorted(ref)
    for key, r in got.items():
        assert r["nfev"] == small.evaluations, key
        np.testing.assert_allclose(r["best_cost"], ref[key]["best_cost"], rtol=REFERENCE_RTOL,
                                   err_msg=key)
        np.testing.assert_allclose(r["best_unit"], ref[key]["best_unit"], rtol=REFERENCE_RTOL,
                                   atol=1e-12, err_msg=key)
        np.testing.assert_allclose(r["costs"], ref[key]["costs"], rtol=REFERENCE_RTOL,
                                   err_msg=key)


def test_the_same_seed_gives_the_same_history(evaluators):
    ev = evaluators["istsmc"]
    a, b, c = tune(ev, 0), tune(ev, 0), tune(ev, 1)
    assert a["costs"] == b["costs"] and a["best_unit"] == b["best_unit"]
    assert a["costs"] != c["costs"]


@pytest.mark.parametrize("name", ["stsmc", "istsmc"])
def test_table2_cost_is_the_cost_of_a_simulate_run(evaluators, small, name):
    """Computed independently: a plain ``simulate`` run and the cost written out here."""
    ev = evaluators[name]
    res = simulate(AS_DESIGNED.plant(), getattr(AS_DESIGNED, name)(), sine_reference(),
                   small.T, **AS_DESIGNED.sim_kwargs(0))
    assert res.ok
    assert ev.cost_of([ev.controller(None)])[0] == pytest.approx(_independent_cost(res, small.T),
                                                                 rel=1e-12)


def test_a_lost_run_gets_the_stated_penalty(evaluators, small):
    """Table 2's PID loses the arm on the base rung: it costs the penalty of its stop time."""
    ev = evaluators["pid"]
    res = simulate(AS_DESIGNED.plant(), AS_DESIGNED.pid(), sine_reference(), small.T,
                   **AS_DESIGNED.sim_kwargs(0))
    assert res.status == "lost"
    cost = ev.cost_of([ev.controller(None)])[0]
    penalty = LOST_BASE + LOST_SLOPE * (1 - res.stopped_at / small.T)
    assert cost == pytest.approx(penalty, rel=1e-12) and cost > COST_CAP
    assert run_cost(res, small.T) == pytest.approx((penalty, res.stopped_at / small.T), rel=1e-12)


def test_a_finished_run_never_costs_more_than_the_cap(small):
    """Weighted absurdly, a finished run's torque variation is clipped at the cap."""
    heavy = tuning_spec_from_dict({"tuning": dict(SMALL["tuning"], controllers=["stsmc"]),
                                   "cost": {"torque_weight": 1e12}})
    ev = Evaluator(heavy, "stsmc")
    assert ev.cost_of([ev.controller(None)])[0] == COST_CAP


def test_batched_candidates_run_as_simulate_runs_them(evaluators, small):
    ev = evaluators["istsmc"]
    rng = np.random.default_rng(3)
    ctrls = [ev.controller(ev.values(u)) for u in rng.uniform(0, 1, (5, 4))]
    assert ev.batched
    for ctrl, res in zip(ctrls, ev.results(ctrls)[0]):
        alone = simulate(AS_DESIGNED.plant(), ctrl, sine_reference(), small.T,
                         **AS_DESIGNED.sim_kwargs(0))
        assert res.status == alone.status and np.array_equal(res.x, alone.x)
        assert np.array_equal(res.tau, alone.tau)


def test_istsmc_at_minus_one_half_costs_what_stsmc_costs(evaluators):
    """λ = −1/2 makes ISTSMC an STSMC: its space holds STSMC's, cost for cost."""
    st, ist = evaluators["stsmc"], evaluators["istsmc"]
    rng = np.random.default_rng(5)
    for u in rng.uniform(0, 1, (4, 3)):
        lam_low = SPACES["istsmc"][3].position(-0.5)
        assert ist(np.append(u, lam_low))[0] == st(u)[0]


def test_the_spaces_are_centred_on_table2():
    for name, space in SPACES.items():
        for g in space:
            assert g.low < g.table2 < g.high, (name, g.name)
            assert g.value(g.position(g.table2)) == pytest.approx(g.table2, rel=1e-12)
            if g.scale == "log":
                assert g.position(g.table2) == pytest.approx(0.5, abs=1e-12), (name, g.name)
    lam = SPACES["istsmc"][3]
    assert lam.name == "lam" and lam.low == -0.5 < lam.high < 0.0
    w = SPACES["stsmc"][0].table2
    (_, _, c), *_ = settings_of("stsmc", [w, 40.0, 200.0])
    np.testing.assert_allclose(c, surface_gains("triple_pole"), rtol=1e-12)


@pytest.mark.parametrize("data, match", [
    ({}, "tuning: missing"),
    ({"tuning": {"name": "x", "budget": 3}}, "tuning.budget: unknown key"),
    ({"tuning": {"name": "x", "evaluations": 50, "population": 40}}, "tuning.evaluations"),
    ({"tuning": {"name": "x", "population": 4, "evaluations": 8}}, "tuning.population"),
    ({"tuning": {"name": "x", "rung": "sensing"}}, "tuning.rung: expected a deterministic"),
    ({"tuning": {"name": "x", "seeds": [0, 0]}}, "tuning.seeds"),
    ({"tuning": {"name": "x", "cases": ["case3"]}}, "tuning.cases"),
    ({"tuning": {"name": "x"}, "cost": {"torque_weight": -1.0}}, "cost.torque_weight"),
])
def test_a_bad_spec_names_its_key(data, match):
    with pytest.raises(ValueError, match=match):
        tuning_spec_from_dict(data)


def test_run_writes_a_folder_that_loads_back_and_refuses_foreign_ones(tmp_path, small):
    spec = tuning_spec_from_dict({"tuning": dict(SMALL["tuning"], controllers=["stsmc"])})
    out = tmp_path / "t"
    t = run_tuning(spec, out, workers=1)
    runs = t.record["runs"]
    assert [r["seed"] for r in runs] == [0, 1]
    assert t.record["best"]["stsmc"]["cost"] == min(r["best_cost"] for r in runs)
    assert sorted(p.name for p in out.iterdir()) == ["history.parquet", "manifest.json",
                                                     "spec.toml", "tuning.json"]
    again = load_tuning(out)
    assert again.record == t.record and len(again.history) == 2 * spec.evaluations
    assert load_tuning_spec(out / "spec.toml") == spec
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="out"):
        run_tuning(spec, tmp_path / "mine", workers=1)


def test_the_command_line_refuses_a_bad_spec_with_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[tuning]\nname = "x"\nevaluations = 7\n')
    assert main([str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "tuning.evaluations" in capsys.readouterr().err


# --------------------------------------------------------------------------- the committed data

@pytest.fixture(scope="module")
def committed():
    return load_tuning(COMMITTED)


def test_committed_tuning_spent_the_same_budget_on_every_controller(committed):
    rec, h = committed.record, committed.history
    spec = committed.spec
    assert spec.evaluations >= 2000 and len(spec.seeds) >= 3
    assert spec == load_tuning_spec(COMMITTED / "spec.toml")
    for c in spec.controllers:
        for s in spec.seeds:
            part = h[(h["controller"] == c) & (h["seed"] == s)]
            assert len(part) == spec.evaluations, (c, s)
            assert part["evaluation"].tolist() == list(range(1, spec.evaluations + 1))
            assert np.array_equal(part["best"], np.minimum.accumulate(part["cost"]))
            run = next(r for r in rec["runs"] if r["controller"] == c and r["seed"] == s)
            assert run["nfev"] == spec.evaluations and run["best_cost"] == part["cost"].min()
        assert rec["best"][c]["cost"] == min(r["best_cost"] for r in rec["runs"]
                                             if r["controller"] == c)


def test_committed_optima_cost_what_the_code_computes(committed):
    """The recorded best gains, run again: the recorded cost (the data matches the code)."""
    spec = committed.spec
    for c in spec.controllers:
        ev = Evaluator(spec, c)
        best = committed.record["best"][c]
        got = ev.cost_of([ev.controller(list(best["gains"].values()))])[0]
        assert got == pytest.approx(best["cost"], rel=REFERENCE_RTOL), c
        assert ev.cost_of([ev.controller(None)])[0] == pytest.approx(
            committed.record["table2_cost"][c], rel=REFERENCE_RTOL), c


def test_committed_tuned_istsmc_is_at_least_as_good_as_tuned_stsmc(committed):
    """λ = −1/2 lies in ISTSMC's range, where it is STSMC: with the full budget the optimizer
    must find at least STSMC's optimum (the small version's budget need not)."""
    lam = next(g for g in SPACES["istsmc"] if g.name == "lam")
    assert lam.low <= -0.5 <= lam.high
    best = committed.record["best"]
    assert best["istsmc"]["cost"] <= best["stsmc"]["cost"]


def write_reference():
    """Run the small version and record it as the reference."""
    spec = tuning_spec_from_dict(SMALL)
    got = _small_results({c: Evaluator(spec, c) for c in spec.controllers}, spec)
    keep = ("best_cost", "best_unit", "costs")
    REFERENCE.write_text(json.dumps({k: {f: r[f] for f in keep} for k, r in got.items()},
                                    indent=1) + "\n")


if __name__ == "__main__":
    write_reference()
