"""The second tuning procedure, within the platform's limits: the drive's torque limit in the
plant (``[tuning] torque_limit``) and runs beyond the plausibility check's limits costed above
every run within them (``[cost] limit_penalty``).

A small version (a few evaluations of 4 s runs) is checked against a recorded reference,
``tests/data/tuning_limits_small_reference.json``; regenerate it with
``python tests/test_tuning_limits.py`` after a change that is meant to move it, and say why in
the commit. On the machine that wrote it the numbers agree to the last bit; elsewhere the
compiled loop may differ in the last bits, hence ``REFERENCE_RTOL``.
"""
from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from flexexo.reproduction.assumptions import TORQUE_LIMIT
from flexexo.reproduction.plausibility import SPEED_LIMIT, WINDUP_LIMIT
from flexexo.reproduction.scenarios import AS_DESIGNED, sine_reference
from flexexo.sim.simulation import simulate
from flexexo.studies.tuning import space
from flexexo.studies.tuning.run import Evaluator, load_tuning, tune, tuning_assumptions
from flexexo.studies.tuning.space import (COST_CAP, LIMIT_BASE, LIMIT_SLOPE, LOST_BASE,
                                          TORQUE_WEIGHT, limit_excess)
from flexexo.studies.tuning.spec import load_tuning_spec, tuning_spec_from_dict

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "data" / "tuning_limits_small_reference.json"
FIRST = ROOT / "book" / "data" / "tuning"
COMMITTED = ROOT / "book" / "data" / "tuning-limits"
#: Relative tolerance of the small tuning's costs and optima against the reference.
REFERENCE_RTOL = 1e-6
#: The small version: the first's (tests/test_tuning.py), within the limits.
SMALL = {"tuning": {"name": "small-limits", "seeds": [0, 1], "evaluations": 16,
                    "population": 8, "T": 4.0, "torque_limit": TORQUE_LIMIT},
         "cost": {"limit_penalty": True}}
#: An ISTSMC whose Case 4 run (4 s) finishes within every limit, commanding about 17 N·m.
HIGH_TORQUE_UNIT = [0.9, 0.73, 0.65, 0.64]
#: A torque limit that run exceeds [N·m].
LOWER_LIMIT = 15.0


def _small(**tuning):
    return tuning_spec_from_dict({"tuning": {**SMALL["tuning"], **tuning}, "cost": SMALL["cost"]})


def _fake(tau=1.0, speed=1.0, windup=0.1, n=5):
    """A finished run's arrays with the given peaks (one sample at the peak)."""
    col = lambda peak: np.r_[np.zeros(n - 1), peak]  # noqa: E731
    q = np.zeros((n, 2))
    return SimpleNamespace(tau=np.c_[col(tau), -col(tau) / 2], dtheta=np.c_[col(-speed), col(0.0)],
                           theta=np.c_[col(windup), col(0.0)], q=q)


def test_the_limits_are_the_plausibility_checks():
    assert [lim for _, lim, _ in space.LIMITS] == [TORQUE_LIMIT, SPEED_LIMIT, WINDUP_LIMIT]


def test_limit_excess_is_the_largest_relative_excess():
    assert limit_excess(_fake()) == 0.0
    assert limit_excess(_fake(tau=TORQUE_LIMIT)) == 0.0  # at the limit is within it
    assert limit_excess(_fake(tau=1.5 * TORQUE_LIMIT)) == pytest.approx(0.5)
    assert limit_excess(_fake(speed=2.0 * SPEED_LIMIT)) == pytest.approx(1.0)  # |θ̇|: sign ignored
    assert limit_excess(_fake(windup=1.25 * WINDUP_LIMIT)) == pytest.approx(0.25)
    assert limit_excess(_fake(tau=1.1 * TORQUE_LIMIT, speed=1.3 * SPEED_LIMIT)) == \
        pytest.approx(0.3)


def test_within_the_limits_costs_less_than_beyond_them_and_beyond_less_than_lost():
    assert LIMIT_BASE >= COST_CAP  # every run within the limits costs at most the cap
    assert LIMIT_BASE + LIMIT_SLOPE <= LOST_BASE  # a lost run costs more than LOST_BASE


def test_the_spec_sets_the_drives_limit_on_the_tuning_plant():
    """A 5 N·m drive cannot hold the arm (gravity asks about 12 N·m): the Evaluator's run is
    the run of ``simulate`` with that limit, and the applied torque stays within it."""
    spec = _small(torque_limit=5.0, controllers=["stsmc"])
    assert tuning_assumptions(spec).tau_max == 5.0
    assert tuning_assumptions(tuning_spec_from_dict({"tuning": {"name": "x"}})).tau_max is None
    ev = Evaluator(spec, "stsmc")
    (res,), = ev.results([ev.controller(None)])
    alone = simulate(AS_DESIGNED.plant(), AS_DESIGNED.stsmc(), sine_reference(), spec.T,
                     **AS_DESIGNED.replace(tau_max=5.0).sim_kwargs(0))
    assert res.status == alone.status and np.array_equal(res.x, alone.x)
    assert np.abs(res.tau_applied).max() <= 5.0 < np.abs(res.tau).max()


def test_a_run_beyond_a_limit_costs_the_stated_penalty(monkeypatch):
    """Against a torque limit lowered to 15 N·m, a run commanding about 17 N·m costs the
    penalty of its excess, computed here from its arrays; without ``limit_penalty``, or within
    the true limits, it costs what the first procedure makes it cost."""
    spec = _small(controllers=["istsmc"])
    ev = Evaluator(spec, "istsmc")
    ctrl = ev.controller(ev.values(HIGH_TORQUE_UNIT))
    (res,), = ev.results([ctrl])
    peak = float(np.abs(res.tau).max())
    assert res.ok and LOWER_LIMIT < peak < TORQUE_LIMIT and limit_excess(res) == 0.0
    err = np.abs(res.error).sum() * res.meta["Ts"] / spec.T
    plain = min(math.degrees(err) + TORQUE_WEIGHT * np.abs(np.diff(res.tau, axis=0)).sum() / spec.T,
                COST_CAP)
    assert ev.cost_of([ctrl])[0] == pytest.approx(plain, rel=1e-12)  # within the true limits
    monkeypatch.setattr(space, "LIMITS", (("commanded torque", LOWER_LIMIT, "N·m"),
                                          *space.LIMITS[1:]))
    want = LIMIT_BASE + LIMIT_SLOPE * min(1.0, peak / LOWER_LIMIT - 1.0)
    got = ev.cost_of([ctrl])[0]
    assert got == pytest.approx(want, rel=1e-12) and COST_CAP < got < LOST_BASE
    off = Evaluator(tuning_spec_from_dict({"tuning": SMALL["tuning"] | {"controllers": ["istsmc"]}}),
                    "istsmc")
    assert off.cost_of([ctrl])[0] == pytest.approx(plain, rel=1e-12)


@pytest.mark.parametrize("data, match", [
    ({"tuning": {"name": "x", "torque_limit": -30.0}}, "tuning.torque_limit: expected a positive"),
    ({"tuning": {"name": "x", "torque_limit": 0}}, "tuning.torque_limit: expected a positive"),
    ({"tuning": {"name": "x", "torque_limit": "30"}}, "tuning.torque_limit: expected a finite"),
    ({"tuning": {"name": "x", "torque_limit": True}}, "tuning.torque_limit: expected a finite"),
    ({"tuning": {"name": "x"}, "cost": {"limit_penalty": 1}}, "cost.limit_penalty: expected true"),
    ({"tuning": {"name": "x"}, "cost": {"limit_penalty": "yes"}}, "cost.limit_penalty"),
    ({"tuning": {"name": "x"}, "cost": {"limits": True}}, "cost.limits: unknown key"),
])
def test_a_bad_limit_key_is_named(data, match):
    with pytest.raises(ValueError, match=match):
        tuning_spec_from_dict(data)


def test_the_first_procedures_spec_describes_itself_as_it_did():
    """Without the new keys a spec's description and digest are those the first tuning
    recorded: the first procedure is unchanged."""
    first = load_tuning(FIRST)
    spec = load_tuning_spec(FIRST / "spec.toml")
    assert (spec.torque_limit, spec.limit_penalty) == (None, False)
    assert spec.describe() == first.record["spec"]
    assert spec.digest() == first.record["spec_sha256"]
    assert "limits" not in first.record["cost"]


def _small_results(spec):
    evs = {c: Evaluator(spec, c) for c in spec.controllers}
    return {f"{c}/{s}": tune(evs[c], s) for c in spec.controllers for s in spec.seeds}


def test_small_tuning_within_the_limits_matches_its_recorded_reference():
    spec = tuning_spec_from_dict(SMALL)
    ref = json.loads(REFERENCE.read_text())
    got = _small_results(spec)
    assert sorted(got) == sorted(ref)
    for key, r in got.items():
        np.testing.assert_allclose(r["best_cost"], ref[key]["best_cost"], rtol=REFERENCE_RTOL,
                                   err_msg=key)
        np.testing.assert_allclose(r["best_unit"], ref[key]["best_unit"], rtol=REFERENCE_RTOL,
                                   atol=1e-12, err_msg=key)
        np.testing.assert_allclose(r["costs"], ref[key]["costs"], rtol=REFERENCE_RTOL,
                                   err_msg=key)


# --------------------------------------------------------------------------- the committed data

@pytest.fixture(scope="module")
def committed():
    return load_tuning(COMMITTED)


def test_the_committed_procedure_differs_from_the_first_only_in_the_limits(committed):
    first = copy.deepcopy(load_tuning(FIRST).record["spec"])
    second = copy.deepcopy(committed.record["spec"])
    assert second["tuning"].pop("torque_limit") == TORQUE_LIMIT
    assert second["cost"].pop("limit_penalty") is True
    for d in (first, second):
        d["tuning"].pop("name")
    assert second == first
    assert committed.spec == load_tuning_spec(COMMITTED / "spec.toml")


def test_the_committed_tuning_spent_the_first_ones_budget(committed):
    spec, h = committed.spec, committed.history
    assert spec.evaluations >= 2000 and len(spec.seeds) >= 3
    for c in spec.controllers:
        for s in spec.seeds:
            part = h[(h["controller"] == c) & (h["seed"] == s)]
            assert part["evaluation"].tolist() == list(range(1, spec.evaluations + 1)), (c, s)
            assert np.array_equal(part["best"], np.minimum.accumulate(part["cost"]))


def test_committed_optima_cost_what_the_code_computes(committed):
    """The recorded best gains and Table 2's, run again on the limited plant: the recorded
    costs (the data matches the code)."""
    spec = committed.spec
    for c in spec.controllers:
        ev = Evaluator(spec, c)
        best = committed.record["best"][c]
        got = ev.cost_of([ev.controller(list(best["gains"].values()))])[0]
        assert got == pytest.approx(best["cost"], rel=REFERENCE_RTOL), c
        assert ev.cost_of([ev.controller(None)])[0] == pytest.approx(
            committed.record["table2_cost"][c], rel=REFERENCE_RTOL), c


def write_reference():
    """Run the small version and record it as the reference."""
    got = _small_results(tuning_spec_from_dict(SMALL))
    keep = ("best_cost", "best_unit", "costs")
    REFERENCE.write_text(json.dumps({k: {f: r[f] for f in keep} for k, r in got.items()},
                                    indent=1) + "\n")


if __name__ == "__main__":
    write_reference()
