"""The reproduction: its runs start where they should, its matrix is recomputed from the
saved data, its rules cannot be passed by noise, and every verdict change is reviewed."""
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

import flexexo as fx
from flexexo.reproduction import cases, claims, reproduce, report
from flexexo.reproduction import numbers as N
from flexexo.reproduction.numbers import from_json
from flexexo.reproduction.claims import CLAIMS, judge
from flexexo.reproduction.rules import judge_number, judge_order
from flexexo.reproduction import scenarios as scenarios_module
from flexexo.reproduction.scenarios import LADDER, SCENARIOS, scenario
from flexexo.reproduction.cases import CASES, PEAK_BAND, REVERSAL_WINDOW, peak_near_reversal, run_case
from flexexo.reproduction.figures import load_runs
from flexexo.reproduction.matrix import Matrix, SCHEMA
from flexexo.reproduction.rules import ANGLE_FLOOR, FLOORS, NUMBER_BAND, PARTLY_BAND, RULES, ZERO_PARTLY, ZERO_REPRODUCED, judge_at_most, judge_event, judge_zero

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).parent / "data" / "case_metrics.json"
SNAPSHOT = ROOT / "book" / "data" / "verdict_snapshot.json"
#: Relative tolerance on recorded RMS errors: sign switching differs across
#: platforms, so runs are compared through RMS values, not samples.
RMSE_RTOL = 0.05
#: Numbers recomputed from saved runs must equal the saved numbers to this.
RECOMPUTE_RTOL = 1e-12


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    """The full reproduction: the book's, if the test command has just built it; else a fresh one."""
    stage = os.environ.get("FLEXEXO_BOOK_STAGE")
    out = Path(stage) / "_build" / "reproduction" if stage else tmp_path_factory.mktemp("reproduction")
    matrix, numbers = reproduce.load_or_run(out)
    return out, matrix, numbers


# --------------------------------------------------------------------------- starts
def test_case1_runs_start_at_rest_at_the_foot_of_the_step(reproduction):
    out = reproduction[0]
    for key in ("designed", "sensing", "parametric", "first-baseline"):
        a = scenario(key).assumptions
        for name, r in load_runs(out, key, "case1").items():
            assert abs(r.q[0, 1]) <= a.start_tolerance and r.dq[0, 1] == 0.0, (key, name)
            assert r.q_ref[0, 1] == pytest.approx(math.radians(a.step_deg)), (key, name)
            assert abs(r.error[0, 1]) == pytest.approx(math.radians(a.step_deg) - r.q[0, 1]), (key, name)


def test_every_saved_run_starts_at_rest_near_its_reference(reproduction):
    """Audit of every case's initial state: at rest within the scenario's start tolerance of
    q_r(0⁻), springs holding gravity; exactly at q_r(0⁻) where the tolerance is 0."""
    out = reproduction[0]
    for folder in sorted(p for p in (out / "data").iterdir() if p.is_dir()):
        tol = scenario(folder.name).assumptions.start_tolerance
        for f in folder.glob("*.npz"):
            r = fx.load_result(f)
            ref = r.meta["reference"]
            sig = [getattr(fx, ref[j].pop("type"))(**ref[j]) for j in ("joint1", "joint2")]
            start = fx.Reference(*sig).before(0.0)[0:2]
            assert np.all(np.abs(r.x[0, 0:2] - start) <= tol), str(f)
            x0 = fx.rest_state(r.x[0, 0:2], fx.Params(**r.meta["plant"]))
            np.testing.assert_array_equal(r.x[0], x0, err_msg=str(f))
            if tol == 0:
                np.testing.assert_array_equal(r.x[0, 0:2], start, err_msg=str(f))


def test_seeds_differ_in_their_start_and_their_encoders_zero():
    a = scenario("sensing").assumptions
    assert len(a.seeds) >= 20 and a.start_tolerance > 0
    ref = scenarios_module.sine_reference()
    starts = np.array([a.start(ref, s)[0:2] for s in a.seeds])
    assert np.all(np.abs(starts) <= a.start_tolerance) and len(np.unique(starts[:, 0])) == len(a.seeds)
    assert scenario("designed").assumptions.start(ref, 3) is None


# --------------------------------------------------------------------------- recomputation
def _settle(t, e_abs, tol):
    """The first sample time after which e_abs <= tol to the end (inf if the last is out)."""
    out = np.flatnonzero(e_abs > tol)
    if not out.size:
        return float(t[0])
    return float(t[out[-1] + 1]) if out[-1] + 1 < t.size else math.inf


def test_numbers_recomputed_from_saved_runs(reproduction):
    """numbers.json against numpy written here, from the saved runs (seed 0): Case 1's
    overshoot (% of the step from 0) and time to track, Case 3's RMS error and torque
    variation per second over its window, Case 4's RMS error per joint after 2 s."""
    out, _, numbers = reproduction
    checked = 0
    for s in SCENARIOS:
        a = s.assumptions
        saved = numbers[s.key][0]
        target = math.radians(a.step_deg)
        for name, r in load_runs(out, s.key, "case1").items():
            got = saved.case1.run(name)
            if not r.ok:
                assert math.isnan(got.overshoot_pct) and got.time_to_track_s == math.inf
                continue
            q2 = r.x[:, 1]
            assert got.overshoot_pct == pytest.approx(
                max(0.0, float(np.max(q2 - target))) / target * 100, rel=RECOMPUTE_RTOL, abs=1e-12)
            e2 = r.q_ref[:, 1] - q2
            assert got.time_to_track_s == pytest.approx(
                _settle(r.t, np.abs(e2), a.track_band * target) - r.t[0], rel=RECOMPUTE_RTOL)
            checked += 1
        runs3 = list(load_runs(out, s.key, "case3").values())
        for k, r in enumerate(runs3):
            if not r.ok:
                continue
            w = (r.t >= cases.CASE3_WINDOW[0]) & (r.t <= cases.CASE3_WINDOW[1])
            e2, tau2, tw = r.q_ref[w, 1] - r.x[w, 1], r.tau[w, 1], r.t[w]
            assert saved.case3.rmse_deg[k] == pytest.approx(
                math.degrees(math.sqrt(np.mean(e2 ** 2))), rel=RECOMPUTE_RTOL)
            assert saved.case3.chattering_Nm_per_s[k] == pytest.approx(
                np.sum(np.abs(np.diff(tau2))) / (tw[-1] - tw[0]), rel=RECOMPUTE_RTOL)
            checked += 1
        for name, r in load_runs(out, s.key, "case4").items():
            if not r.ok:
                continue
            late = r.t >= cases.RMSE_WINDOW[0]
            e = r.q_ref[late] - r.x[late][:, 0:2]
            np.testing.assert_allclose(saved.case4.run(name).rmse_deg,
                                       np.degrees(np.sqrt(np.mean(e ** 2, axis=0))),
                                       rtol=RECOMPUTE_RTOL, err_msg=f"{s.key}/{name}")
            checked += 1
    assert checked >= 20  # most runs finish; a check that compares nothing passes nothing


def test_published_case4_runs_match_the_recorded_reference(reproduction):
    """The saved Case 4 runs (seed 0) against tests/data/case_metrics.json, recorded by
    tests/data/regenerate.py: the same status, the same stopping time for a run that stopped
    (within 0.05 s), and the RMS error after 5 s within RMSE_RTOL; matrix.json is of the
    current schema."""
    out, _, numbers = reproduction
    ref = json.loads(DATA.read_text())
    for key, rec in ref.items():
        runs = load_runs(out, key, "case4")
        assert set(runs) == set(rec), key
        for name, r in runs.items():
            assert r.status == rec[name]["status"], (key, name)
            assert numbers[key][0].case4.run(name).status == rec[name]["status"], (key, name)
            if r.ok:
                late = r.t >= 5.0
                rmse = np.degrees(np.sqrt(np.mean((r.q_ref[late] - r.x[late][:, 0:2]) ** 2, axis=0)))
                np.testing.assert_allclose(rmse, rec[name]["rmse_deg"], rtol=RMSE_RTOL,
                                           err_msg=f"{key}, {name}")
            else:
                assert abs(r.t[-1] - rec[name]["t_end"]) <= 0.05, (key, name)
    assert json.loads((out / "matrix.json").read_text())["schema"] == SCHEMA


def test_verdicts_match_the_reviewed_snapshot(reproduction):
    """A verdict may change only together with book/data/verdict_snapshot.json."""
    matrix = reproduction[1]
    snap = json.loads(SNAPSHOT.read_text())
    assert snap["schema"] == SCHEMA
    now = matrix.verdict_table()
    diff = [(cid, key, old, now.get(cid, {}).get(key)) for cid, row in snap["verdicts"].items()
            for key, old in row.items() if now.get(cid, {}).get(key) != old]
    diff += [(cid, key, None, v) for cid, row in now.items() for key, v in row.items()
             if key not in snap["verdicts"].get(cid, {})]
    assert not diff, ("verdicts changed; review them and run `python -m flexexo reproduce --out DIR "
                      f"--snapshot book/data/verdict_snapshot.json`: {diff}")


def test_every_decided_band_verdict_holds_for_the_whole_seed_range(reproduction):
    """Recomputed from numbers.json: each seed's value, the 5–95 % range by numpy, and the
    verdict's band; no "reproduced" or "partly" rests on a mean alone."""
    _, matrix, numbers = reproduction
    for c in CLAIMS:
        if c.rule not in ("number", "at_most", "zero") or c.rests_on:
            continue
        for s in SCENARIOS:
            v = matrix.verdicts[c.id][s.key]
            if v.verdict not in ("reproduced", "partly"):
                continue
            vals = np.array([claims.MEASURES[c.measure](n) for n in numbers[s.key]], float)
            lo, hi = np.percentile(vals, [5, 95])
            assert (v.low, v.high) == (pytest.approx(lo), pytest.approx(hi)), (c.id, s.key)
            if c.rule == "number":
                inner, outer = (1 / NUMBER_BAND, NUMBER_BAND), (1 / PARTLY_BAND, PARTLY_BAND)
                lo, hi = lo / c.paper, hi / c.paper
            else:
                top = (ZERO_REPRODUCED, ZERO_PARTLY) if c.rule == "zero" else \
                    (NUMBER_BAND * c.paper, PARTLY_BAND * c.paper)
                inner, outer = (-np.inf, top[0]), (top[0], top[1])
            band = inner if v.verdict == "reproduced" else outer
            assert band[0] <= lo and hi <= band[1], (c.id, s.key, lo, hi, v.verdict)
            assert v.agree is not None and 1 <= v.agree <= v.seeds


def test_every_decided_ordering_clears_zero_and_its_floor(reproduction):
    """Recomputed from numbers.json: a decided ordering's paired differences have a 5–95 %
    range that excludes zero and a median beyond the measure's absolute floor."""
    _, matrix, numbers = reproduction
    for c in CLAIMS:
        if c.rule != "order" or c.rests_on:
            continue
        floor = FLOORS[c.unit][0]
        for s in SCENARIOS:
            v = matrix.verdicts[c.id][s.key]
            if v.verdict not in ("reproduced", "not reproduced") or v.agree is None:
                continue
            pairs = list(zip(*[claims.MEASURES[c.measure](n) for n in numbers[s.key]]))
            decided = 0
            for seeds in pairs:
                a = np.array([p[0] for p in seeds], float)
                b = np.array([p[1] for p in seeds], float)
                if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
                    decided += 1  # a time that never comes: finite against infinite
                    continue
                d = b - a if v.verdict == "reproduced" else a - b
                lo = np.percentile(d, 5)
                if lo > 0 and np.median(d) > floor:
                    decided += 1
            # "reproduced" needs every inequality; "not reproduced" one reversed
            assert decided == len(pairs) if v.verdict == "reproduced" else decided >= 1, (c.id, s.key)


def test_every_claim_is_judged_under_every_scenario_once(reproduction):
    matrix = reproduction[1]
    assert set(matrix.verdicts) == {c.id for c in CLAIMS}
    for row in matrix.verdicts.values():
        assert set(row) == {s.key for s in SCENARIOS}
    for s in SCENARIOS:
        counted = sum(matrix.counts(s.key).values())
        assert counted == sum(1 for c in CLAIMS if c.rests_on is None)


def test_the_numbers_before_the_friction_revision_are_the_old_integration():
    """book/data/friction_rk4x80_numbers.json holds what 80 classical steps give: one
    scenario rerun with Assumptions.integrator = "rk4" matches it exactly, and it covers
    every friction scenario and seed (the assumptions chapter judges it)."""
    import dataclasses

    from flexexo.sim import sample_graph

    data = json.loads((ROOT / "book" / "data" / "friction_rk4x80_numbers.json").read_text())
    assert (data["integrator"], data["substeps"]) == ("rk4", sample_graph.INTEGRATOR_SUBSTEPS["rk4"]["friction"])
    assert sample_graph.DEFAULT_INTEGRATOR["friction"] != data["integrator"]
    friction = [s for s in SCENARIOS if s.assumptions.friction is not None]
    assert sorted(data["numbers"]) == sorted(s.key for s in friction)
    assert all(len(data["numbers"][s.key]) == len(s.assumptions.seeds) for s in friction)
    sc = scenario("first-baseline")
    old = dataclasses.replace(sc, assumptions=sc.assumptions.replace(integrator="rk4"))
    rerun = reproduce.run_scenario(old, 0).to_json()
    rerun.pop("runs")  # not kept in the file (the script drops it)
    rerun = json.loads(json.dumps(rerun))
    assert rerun == data["numbers"]["first-baseline"][0]


def test_numbers_moved_counts_what_differs():
    a = [{"case1": {"PID": {"ok": True, "t_end": 5.0, "rmse": [2.0, None]}}, "plausibility": {"run": "x"}}]
    same = report.numbers_moved(a, json.loads(json.dumps(a)))
    assert (same["compared"], same["moved"], same["largest"], same["changed"]) == (5, 0, 0.0, [])
    b = [{"case1": {"PID": {"ok": False, "t_end": 4.0, "rmse": [2.0, float("nan")]}},
          "plausibility": {"run": "y", "extra": 1.0}}]
    m = report.numbers_moved(a, b)
    assert m["moved"] == 3 and m["relative"] == {"[0]/case1/PID/t_end": 0.2}
    assert m["flipped"] == [("[0]/case1/PID", True, False)]
    assert m["changed"] == ["[0]/case1/PID/ok", "[0]/plausibility/run"]
    assert m["unmatched"] == ["[0]/plausibility/extra"]


def test_case4_metrics_match_recorded():
    ref = json.loads(DATA.read_text())
    for key, rec in ref.items():
        runs = run_case("case4", scenario(key).assumptions, seed=0)
        for name, r in runs.items():
            assert r.status == rec[name]["status"], (key, name)
            if r.ok:
                rmse = np.degrees(np.sqrt((r.error[r.t >= 5] ** 2).mean(axis=0)))
                np.testing.assert_allclose(rmse, rec[name]["rmse_deg"], rtol=RMSE_RTOL,
                                           err_msg=f"{key}, {name}")
            else:
                assert abs(r.t[-1] - rec[name]["t_end"]) <= 0.05


def test_as_designed_tracks_case4_closely():
    """The paper's own model as plant and controller model: both sliding-mode laws cancel it."""
    runs = run_case("case4", scenario("designed").assumptions)
    for name in ("STSMC", "ISTSMC"):
        r = runs[name]
        assert r.ok
        assert np.degrees(np.abs(r.error[r.t >= 5]).max()) < 0.5


# --------------------------------------------------------------------------- rules
def test_number_rule_bands():
    assert judge_number(0.8, 0.7) == "reproduced"
    assert judge_number(2.0, 0.7) == "partly"
    assert judge_number(0.25, 40.0) == "not reproduced"   # a finite value is not enough
    assert judge_number(-10.0, 40.0) == "not reproduced"  # the other sign
    assert judge_number(math.inf, 0.7) == "not reproduced"
    assert judge_number(math.nan, 0.7) == "not reproduced"
    assert judge_at_most(0.01, 0.1) == "reproduced"
    assert judge_at_most(0.25, 0.1) == "partly"
    assert judge_zero(0.5) == "reproduced" and judge_zero(28.0) == "not reproduced"


def test_a_mean_inside_the_band_with_the_seeds_straddling_it_is_inconclusive():
    """The seeds of C1-ISTSMC-overshoot on + sensing before this rule: a mean of 0.75 % inside
    the 1 % band, two seeds above it."""
    seeds = [0.0, 0.0, 2.47, 1.29, 0.0]
    assert np.mean(seeds) < ZERO_REPRODUCED
    assert judge_zero(seeds) == "inconclusive"
    # C4-reversal on + sensing: 27, 66, 34, 62 and 13 % against the paper's 40 %
    rev = [27.0, 66.0, 34.0, 62.0, 13.0]
    assert 1 / NUMBER_BAND <= np.mean(rev) / 40.0 <= NUMBER_BAND
    assert judge_number(rev, 40.0) == "partly"       # all within ×3, not all within ×1.5
    assert judge_number([5.0, 40.0, 45.0], 40.0) == "inconclusive"  # straddles the ×3 edge
    assert judge_number([40.0] * 20 + [500.0], 40.0) == "reproduced"  # one seed of 21 beyond 95 %
    assert judge_at_most([0.05, 0.12, 0.2], 0.1) == "inconclusive"
    assert judge_at_most([0.2, 0.25], 0.1) == "partly"


def test_a_difference_below_one_encoder_count_is_inconclusive_even_with_one_seed():
    """C3-error as designed was decided by 3×10⁻⁴°, 1/300 of a count."""
    assert judge_order([[(0.00142, 0.00176)]], floor=ANGLE_FLOOR) == "inconclusive"
    assert judge_order([[(0.00142, 0.00176)]], floor=0.0) == "reproduced"
    assert FLOORS["°"][0] == pytest.approx(360 / 4096)


def test_equal_values_are_inconclusive():
    """12.8, 12.8, 12.8° cannot order anything."""
    assert judge_order([[(12.8, 12.8), (12.8, 12.8)]]) == "inconclusive"
    assert judge_order([[(12.8, 12.81), (12.81, 12.83)]]) == "inconclusive"  # below the minimum effect


def test_an_ordering_whose_seed_range_crosses_zero_is_inconclusive():
    seeds = [[(10.0, 10.0 + d)] for d in (3.0, -2.0, 4.0, -1.0, 1.0)]
    assert judge_order(seeds) == "inconclusive"
    tight = [[(10.0, 10.0 + d)] for d in (1.0, 1.01, 0.99, 1.02, 0.98)]
    assert judge_order(tight) == "reproduced"
    assert judge_order([[(11.0, 10.0)]]) == "not reproduced"
    assert judge_order([[(1.0, math.inf)]]) == "reproduced"   # a time that never comes
    assert judge_order([[(math.inf, 1.0)]]) == "not reproduced"


def test_a_plateau_cannot_place_the_largest_error():
    """Which sample of a plateau is largest is a matter of rounding: the event must hold for
    every sample within PEAK_BAND of the largest, else the run cannot decide it."""
    t = np.arange(0.0, 20.0, 0.01)
    rev = np.array([np.pi, 3 * np.pi, 5 * np.pi])
    bump = lambda c, w: np.exp(-((t - c) / w) ** 2)  # noqa: E731
    sharp = 0.1 * bump(3 * np.pi + 0.2, 0.05)
    assert peak_near_reversal(t, sharp, rev) is True
    assert peak_near_reversal(t, 0.1 * bump(12.0, 0.05), rev) is False
    # a broad plateau around 5π + 0.5 s: its top spans both sides of the window's edge
    flat = 0.1 * bump(5 * np.pi + REVERSAL_WINDOW, 0.5)
    assert peak_near_reversal(t, flat, rev) is None
    # a last-bit change that moves the single largest sample cannot change the answer
    nudged = flat * (1 + 1e-15 * np.sign(t - 5 * np.pi - REVERSAL_WINDOW))
    assert peak_near_reversal(t, nudged, rev) is None
    assert peak_near_reversal(t, sharp, []) is False
    assert judge_event([True, math.nan]) == "inconclusive"
    assert judge_event([True, None]) == "inconclusive"
    assert judge_event([True, True]) == "reproduced"
    assert judge_event([False, False]) == "not reproduced"
    how = next(c for c in CLAIMS if c.id == "C4-max-at-reversal").how
    assert f"{PEAK_BAND:.1%}".replace("%", " %") in how


def _st(ok=True, t=20.0, status=None):
    return {"ok": ok, "status": status or ("ok" if ok else "diverged"), "t_end": t}


def _numbers(pid_ok=True, pid_t=20.0, st=0.5, ist=0.2, st_reached=True, ist_rms=0.5, st_ok=True,
             ist_ok=True):
    """One seed's numbers, typed, with what the judge tests vary and fillers elsewhere."""
    c1 = N.Case1Numbers(
        N.Case1Run(**_st(pid_ok, pid_t), overshoot_pct=11.0, time_to_track_s=1.0, reached_band=True),
        N.Case1Run(**_st(), overshoot_pct=0.0, time_to_track_s=st, reached_band=st_reached),
        N.Case1Run(**_st(), overshoot_pct=0.0, time_to_track_s=ist, reached_band=True))
    c2run = lambda ok=True, t=20.0: N.Case2Run(**_st(ok, t), stable_before_fault=t > 5.9,  # noqa: E731
                                               diverged_after_fault=t > 5.9 and not ok,
                                               band_deg=1.0, recovery_s=1.0)
    c4run = lambda ok, rms, status=None: N.Case4Run(  # noqa: E731
        **_st(ok, 20.0 if ok else 3.0, status), rmse_deg=(rms, rms), tracks=rms < 1.5,
        time_to_track_s=1.0, steady_error_deg=(rms, rms))
    c4 = N.Case4Numbers(c4run(pid_ok, 0.9), c4run(st_ok, 1.0, None if st_ok else "lost"),
                        c4run(ist_ok, ist_rms, None if ist_ok else "lost"))
    c3 = N.Case3Numbers(N.RunStatus(**_st()), (-0.45, -0.3, -0.1), (1.0, 1.0, 1.0), (1.0, 1.0, 1.0))
    sw = N.SamplingNumbers(*(N.SamplingRun(**_st(), rmse_deg={"1": 1.0}, growth=1.0) for _ in "ab"))
    return N.SeedNumbers(c1, N.Case2Numbers(c2run(pid_ok, pid_t), c2run(), c2run()), c3, c4, sw)


def test_common_rules_are_applied_once():
    by = {c.id: c for c in CLAIMS}
    assert judge(by["C1-faster"], [_numbers()]).verdict == "reproduced"       # 60 % against 57 %
    # the PID diverged before the fault: the claim that the fault destabilizes it is not testable
    v = judge(by["C2-PID"], [_numbers(pid_ok=False, pid_t=1.7)])
    assert v.verdict == "not testable" and "premise" in v.reason
    assert judge(by["C2-PID"], [_numbers(pid_ok=True)]).verdict == "not reproduced"
    assert judge(by["A-faster"], [_numbers()]).verdict == "see row"


def test_a_pid_unstable_under_the_reading_makes_every_pid_row_not_testable():
    unstable = [_numbers(pid_ok=False, pid_t=0.3)]
    rows = [c for c in CLAIMS if "PID" in c.subjects + c.comparators or c.case == "2" and "PID" in c.id]
    assert {c.id for c in rows} == {"C1-PID-overshoot", "C2-PID", "C4-faster-than-PID", "C4-steady-vs-PID"}
    for c in rows:
        v = judge(c, unstable)
        assert v.verdict == "not testable" and "the PID is stable" in v.reason, c.id


def test_a_run_that_never_reaches_its_target_fails_no_overshoot():
    """C1-STSMC on + distributed mass before this rule: q2 peaked at 18.1° of a 20° step, so it
    never overshot — and never tracked."""
    st = next(c for c in CLAIMS if c.id == "C1-STSMC-overshoot")
    v = judge(st, [_numbers(st_reached=False)])
    assert v.verdict == "not reproduced" and "reached the tracking band" in v.reason
    assert judge(st, [_numbers()]).verdict == "reproduced"


def test_both_sides_lost_is_not_testable_and_a_side_that_does_not_track_too():
    smaller = next(c for c in CLAIMS if c.id == "C4-smaller-error")
    both = judge(smaller, [_numbers(st_ok=False, ist_ok=False)])
    assert both.verdict == "not testable" and "STSMC (comparator) lost" in both.reason
    assert judge(smaller, [_numbers(ist_ok=False)]).verdict == "not reproduced"
    off = judge(smaller, [_numbers(ist_rms=30.0)])
    assert off.verdict == "not testable" and "does not track" in off.reason
    assert judge(smaller, [_numbers(ist_rms=0.5)]).verdict == "reproduced"


def test_case4_torque_is_measured_net_of_gravity(reproduction):
    """peak_torque_net_Nm recomputed sample by sample with the public gravity_vector."""
    out, _, numbers = reproduction
    a = scenario("designed").assumptions
    for name, r in load_runs(out, "designed", "case4").items():
        if not r.ok:
            continue
        G = np.array([fx.gravity_vector(q, a.model()) for q in r.q])
        net = np.abs(r.tau - G).max(axis=0)
        assert numbers["designed"][0].case4.run(name).peak_torque_net_Nm == pytest.approx(net, rel=1e-12)
        assert net[0] < 0.5 * np.abs(r.tau[:, 0]).max()  # joint 1's peak torque is mostly gravity


def test_holds_up_to():
    from flexexo.reproduction.rules import Verdict
    rungs = list(LADDER)
    seq = ["reproduced", "reproduced", "not reproduced", "reproduced", "reproduced"]
    verdicts = {c.id: {s.key: Verdict(c.id, s.key, "not testable", "", "") for s in rungs} for c in CLAIMS}
    for s, v in zip(rungs, seq):
        verdicts["C4-torque"][s.key] = Verdict("C4-torque", s.key, v, "", "")
    m = Matrix(rungs, verdicts)
    assert m.holds_up_to("C4-torque") == (rungs[1].label, True)
    assert m.holds_up_to("C4-flat-top") == ("none", False)


def test_claims_table_is_complete():
    ids = [c.id for c in CLAIMS]
    assert len(ids) == len(set(ids))
    for c in CLAIMS:
        assert c.rule in RULES
        assert c.measure is None or c.measure in claims.MEASURES, c.id
        assert c.rests_on is None or c.rests_on in ids, c.id
        assert c.where and c.quote, c.id
        if c.rule in ("number", "at_most"):
            assert c.paper is not None, c.id


def test_readme_example_tracks():
    """The README's closed loop, run as written, tracks for the full horizon."""
    import re
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    env = {}
    for b in blocks:
        exec(compile(b, "README.md", "exec"), env)
    res = env["res"]
    assert res.status == "ok" and res.t[-1] >= 19.99
    assert np.degrees(np.abs(res.error[res.t >= 5]).max()) < 1.0


def test_cli_reproduce_one_scenario(tmp_path):
    import subprocess
    import sys
    bad = subprocess.run([sys.executable, "-m", "flexexo", "reproduce", "--out", str(tmp_path),
                          "--scenarios", "nonsense"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--scenarios: key: expected one of" in bad.stderr
    out = subprocess.run([sys.executable, "-m", "flexexo", "reproduce", "--out", str(tmp_path),
                          "--scenarios", "designed", "--no-progress"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "matrix.md").exists() and (tmp_path / "matrix.json").exists()
    assert not (tmp_path / "fingerprint.txt").exists()  # a partial run is never stamped as the book's


def test_rate_estimator_choice_holds(reproduction):
    """The sensing rung's estimator is the best candidate by its stated criterion, and the
    Levant candidates' L bound the derivatives they assume bounded (with a factor 2)."""
    from flexexo.control import differentiators
    from flexexo.reproduction import scenarios
    run = load_runs(reproduction[0], "designed", "case4")["ISTSMC"]
    res = scenario("sensing").assumptions.sensor.resolution()
    measured = res * np.floor(np.column_stack([run.q, run.theta]) / res + 0.5)
    rates = np.column_stack([run.dq, run.dtheta])
    worst = {k: np.sqrt(np.mean((differentiators.estimate(e, measured, run.meta["Ts"]) - rates)[run.t >= 2.0] ** 2,
                                axis=0)).max() for k, e in scenarios.RATE_CANDIDATES.items()}
    assert min(worst, key=worst.get) == scenarios.SENSING_RATE, worst
    acc = np.gradient(rates, run.meta["Ts"], axis=0)
    jerk = np.gradient(acc, run.meta["Ts"], axis=0)
    for label, deriv in (("Levant, order 1", acc), ("Levant, order 2", jerk)):
        L = np.array(scenarios.RATE_CANDIDATES[label].L)
        bound = np.abs(deriv).max(axis=0)
        assert np.all(L >= 1.9 * bound) and np.all(L <= 2.6 * bound), (label, L, bound)


# --------------------------------------------------------------------------- lost is lost
def test_no_saved_run_that_lost_the_arm_counts_as_finished(reproduction):
    """An independent scan of every saved run's signals: a joint beyond ±π, or an error above
    1 rad for over 0.5 s, is never status "ok"; every lost run's message says why and when."""
    out = reproduction[0]
    scanned = 0
    for folder in sorted(p for p in (out / "data").iterdir() if p.is_dir()):
        for f in folder.glob("*.npz"):
            r = fx.load_result(f)
            scanned += 1
            if r.status == "lost":
                assert r.message.startswith("lost at t = ") and "since t = " in r.message \
                    or "range" in r.message, f
                continue
            if r.status != "ok":
                continue
            assert np.all(np.abs(r.q) <= math.pi), f
            for j in (0, 1):
                over = np.abs(r.error[:, j]) > 1.0
                longest, run = 0, 0
                for flag in over:
                    run = run + 1 if flag else 0
                    longest = max(longest, run)
                assert (longest - 1) * r.meta["Ts"] < 0.5 - 1e-9, (f, j, longest)
    assert scanned > 100


def test_every_run_of_every_seed_records_its_loss_measures_within_the_limits(reproduction):
    _, _, numbers = reproduction
    for key, seeds in numbers.items():
        for seed, n in enumerate(seeds):
            for case in CASES:
                runs = n.runs[case]
                assert runs, (key, seed, case)
                for name, rec in runs.items():
                    assert {"max_abs_q_rad", "longest_error_over_s", "longest_pinned_s",
                            "max_windup_rad"} <= set(rec), (key, seed, case, name)
                    if rec["status"] == "ok":
                        assert rec["max_abs_q_rad"] <= math.pi, (key, seed, case, name)
                        assert rec["longest_error_over_s"] < 0.5 + 1e-9, (key, seed, case, name)
                        assert rec["longest_pinned_s"] < 1.0 + 1e-9, (key, seed, case, name)
                    elif rec["status"] == "lost":
                        assert rec["message"].startswith(f"lost at t = {rec['t_end']:.4g} s: ")


# --------------------------------------------------------------------------- a plausible base
def test_the_base_is_the_first_candidate_that_passes_every_plausibility_criterion(reproduction):
    """The stated procedure: candidates in the order of what they contradict; the base is the
    first that passes. The one before it is the column spring-radian, and fails."""
    _, matrix, numbers = reproduction
    names = [c[0] for c in scenarios_module.BASE_CANDIDATES]
    base = names.index(next(n for n, a, _ in scenarios_module.BASE_CANDIDATES
                            if a == scenario("designed").assumptions))
    assert base == 1
    column_of = {0: "spring-radian", 1: "designed"}
    for i in range(base):
        assert scenario(column_of[i]).assumptions == scenarios_module.BASE_CANDIDATES[i][1]
        assert not matrix.is_plausible(column_of[i])
    assert matrix.is_plausible("designed")
    for n in numbers["designed"]:
        for case in ("case1", "case2", "case3", "case4"):
            for name, rec in n.runs[case].items():
                if rec["status"] == "ok":
                    assert rec["max_windup_rad"] <= math.pi, (case, name)
    assert matrix.plausible_rungs()[0].key == "designed"


def test_implausible_columns_never_count_in_the_headline_or_in_holds_up_to(reproduction):
    matrix = reproduction[1]
    rungs = matrix.plausible_rungs()
    assert all(matrix.is_plausible(s.key) for s in rungs)
    labels = {s.label for s in rungs} | {"none"}
    for c in CLAIMS:
        if c.rests_on is None:
            assert matrix.holds_up_to(c.id)[0] in labels, c.id
    text = report.headline(matrix)
    for s in matrix.scenarios:
        if not matrix.is_plausible(s.key):
            assert f"{matrix.counts(s.key)['reproduced']} on “{s.label}”" not in text


def test_each_root_cause_decides_what_the_matrix_says_it_decides(reproduction):
    """The landing page's causes, read off the matrix independently: a column cause lists
    exactly the judged claims whose verdict differs between the base and its column; the PID
    cause exactly the PID-premise claims untestable on the base; the ladder cause every
    implausible rung above the base. Every evidence label exists in the book."""
    import json as _json
    import re as _re
    from pathlib import Path as _Path

    matrix = reproduction[1]
    judged = [c for c in CLAIMS if c.rests_on is None]
    causes = dict((rc.kind + ":" + str(rc.key), hits) for rc, hits in report.root_causes(matrix))
    for rc in report.ROOT_CAUSES:
        hits = causes[rc.kind + ":" + str(rc.key)]
        if rc.kind == "column":
            moved = [c for c in judged
                     if matrix.verdicts[c.id][rc.key].verdict != matrix.verdicts[c.id]["designed"].verdict]
            assert [h.rsplit(" (", 1)[0] for h in hits] == [c.text for c in moved]
        elif rc.kind == "premise":
            assert len(hits) == sum(c.premise == rc.key for c in judged) == 4
        elif rc.kind == "ladder":
            assert len(hits) == sum(not matrix.is_plausible(s.key) for s in scenarios_module.LADDER)
        elif rc.kind == "case":  # the case's claims not reproduced on the base, the PID's aside
            failing = [c.text for c in judged if c.case == rc.key and c.premise != "pid_stable"
                       and matrix.verdicts[c.id]["designed"].verdict in ("not reproduced",
                                                                         "not testable")]
            assert [h.rsplit(" (", 1)[0] for h in hits] == failing and failing
    labels = set()
    root = _Path(__file__).resolve().parents[1]
    for nb in list((root / "notebooks").glob("*.ipynb")) + list((root / "book").glob("*.ipynb")):
        for cell in _json.loads(nb.read_text())["cells"]:
            labels |= set(_re.findall(r"^\(([\w-]+)\)=$", "".join(cell["source"]), _re.M))
    for rc in report.ROOT_CAUSES:
        assert set(rc.evidence) <= labels, rc.evidence
    table = report.root_causes_table(matrix)
    assert table.split("\n\n")[0].count("\n") == len(report.ROOT_CAUSES) + 1
    assert " C1-" not in table and "Symbols: ✔ reproduced" in table


# --------------------------------------------------------------------------- typed numbers
def test_numbers_json_loads_back_into_the_dataclasses_it_was_written_from(reproduction):
    """Every value of numbers.json, read into the dataclasses and written again, is the same."""
    from flexexo.reproduction import numbers_file

    out = reproduction[0]
    raw = json.loads((out / "numbers.json").read_text())
    loaded = numbers_file.load_numbers(out / "numbers.json")
    assert sorted(loaded) == sorted(s.key for s in SCENARIOS)
    assert all(isinstance(n, N.SeedNumbers) for seeds in loaded.values() for n in seeds)
    assert numbers_file.numbers_to_json(loaded) == raw


def test_case1_overshoot_recomputed_from_the_saved_runs(reproduction):
    """Independently of flexexo.analysis.metrics: the largest excess of q2 over the step."""
    out, _, numbers = reproduction
    finished = 0
    for s in SCENARIOS:
        target = math.radians(s.assumptions.step_deg)
        for name, r in load_runs(out, s.key, "case1").items():
            entry = numbers[s.key][0].case1.run(name)
            assert entry.ok == r.ok and entry.status == r.status, (s.key, name)
            if r.ok:
                want = max(0.0, float(np.max(r.q[:, 1] - target))) / target * 100.0
                assert entry.overshoot_pct == pytest.approx(want, rel=1e-12, abs=1e-12), (s.key, name)
                finished += 1
            else:
                assert math.isnan(entry.overshoot_pct), (s.key, name)
    assert finished >= 5  # the test sees runs that reached their step


def test_the_case_pages_glue_every_name_their_prose_uses(reproduction):
    """The names the case chapters' Markdown shows ({glue:figure}, {glue:text}) are the ones
    their page glues: its figures, and for Case 2 the fault's budget."""
    import re

    from flexexo.reproduction import case_page

    table, glued = case_page.fault_budget(reproduction[0])
    assert table.count("\n| ") == 4 and all(isinstance(v, str) and v for v in glued.values())
    for nb, case in (("11_case1", "case1"), ("12_case2", "case2"), ("13_case3", "case3"),
                     ("14_case4", "case4")):
        cells = json.loads((ROOT / "notebooks" / f"{nb}.ipynb").read_text())["cells"]
        prose = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "markdown")
        used = set(re.findall(r"\{glue:figure\}\s+(\w+)", prose) + re.findall(r"\{glue(?::\w+)?\}`(\w+)", prose))
        made = set(case_page.CASE_PAGES[case].glue_names) | (set(glued) if case == "case2" else set())
        made |= {case_page.STEP_PROBE_FIGURE} if case == "case1" else set()
        assert used == made, (nb, sorted(used ^ made))
