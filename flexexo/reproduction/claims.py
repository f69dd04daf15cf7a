"""The paper's claims as data, and how one is judged from a scenario's numbers.

Each claim of the paper's Section 4, of its abstract and of its list of
contributions is one :class:`ClaimSpec` in :data:`CLAIMS`: its text, the
paper's words and where they are printed, the paper's number if it states
one, what is measured (a key of :data:`MEASURES`, a function of one seed's
:class:`~flexexo.reproduction.numbers.SeedNumbers`), the controllers it is
about, and the rule (a key of :data:`~flexexo.reproduction.rules.RULES`) that
judges it. The code that judges them, :func:`judge`, is written once; diverged
runs, failed premises and abstract rows that repeat a case row are handled
there (:data:`~flexexo.reproduction.rules.COMMON_RULES`), not per claim. Rules
cannot reward a failure: "no overshoot" needs a run that reached its target, a
comparison needs both sides to track, and where both sides fail nothing is
tested.

The rules themselves live in :mod:`flexexo.reproduction.rules`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from flexexo.reproduction._keyed import lookup
from flexexo.reproduction.rules import (FLOORS, RULES, Verdict, _finite_or_none, _median, _order,
                                        _stat, _undecided, fmt, judge_at_most, judge_event,
                                        judge_number, judge_zero, seed_range)

__all__ = ["ClaimSpec", "CLAIMS", "MEASURES", "claim", "judge"]


@dataclass(frozen=True)
class ClaimSpec:
    """One claim of the paper.

    Attributes
    ----------
    id : str
    case : str
        "1" … "4", "sampling", or "abstract".
    text : str
        The claim, in one sentence.
    quote : str
        The paper's words.
    where : str
        Where the paper prints it.
    rule : str
        Key of :data:`~flexexo.reproduction.rules.RULES`.
    paper : float or None
        The paper's number, in ``unit``.
    unit : str
    measure : str or None
        Key of :data:`MEASURES`.
    how : str
        What is measured: signal, joint, window.
    subjects : tuple of str
        Runs the claim is about (diverged: not reproduced).
    comparators : tuple of str
        Runs it is compared with (diverged: not testable).
    premise : str or None
        Key of :data:`MEASURES` of a boolean that must hold for the claim
        to be testable, with ``premise_text`` saying what it is.
    premise_text : str
    rests_on : str or None
        For abstract rows: the id of the case row that measures it.
    figure : str
        Label of the book's figure or cell that shows the evidence.
    requires : str or None
        Key of :data:`MEASURES` of a boolean each seed's run must satisfy
        for the claim's rule to apply at all (else not reproduced), with
        ``requires_text`` saying what it is: "no overshoot" requires a run
        that reached its target.
    requires_text : str
    tracking : bool
        A Case 4 comparison: every subject and comparator must track
        (``"tracks"`` of its Case 4 numbers) for it to be testable.
    """

    id: str
    case: str
    text: str
    quote: str
    where: str
    rule: str
    paper: float | None = None
    unit: str = ""
    measure: str | None = None
    how: str = ""
    subjects: tuple = ()
    comparators: tuple = ()
    premise: str | None = None
    premise_text: str = ""
    rests_on: str | None = None
    figure: str = ""
    requires: str | None = None
    requires_text: str = ""
    tracking: bool = False


# ---------------------------------------------------------------------------
# Measures: functions of a case's numbers (one dict per seed, see
# flexexo.reproduction.reproduce) returning a float, a bool, or a list of claimed
# inequalities (a, b) meaning "a < b".
# ---------------------------------------------------------------------------

def _ratio_gain(a: float, b: float) -> float:
    """How much smaller a is than b [%]; NaN where either is not finite or b is 0."""
    if not (math.isfinite(a) and math.isfinite(b)) or b == 0:
        return float("nan")
    return 100.0 * (1.0 - a / b)


#: Measures, by name: functions of one seed's numbers, a
#: :class:`~flexexo.reproduction.numbers.SeedNumbers` (see :func:`judge`).
MEASURES = {
    # Case 1
    "c1_pid_overshoot": lambda n: n.case1.pid.overshoot_pct,
    "c1_st_overshoot": lambda n: n.case1.stsmc.overshoot_pct,
    "c1_ist_overshoot": lambda n: n.case1.istsmc.overshoot_pct,
    "c1_st_track": lambda n: n.case1.stsmc.time_to_track_s,
    "c1_ist_track": lambda n: n.case1.istsmc.time_to_track_s,
    "c1_speedup": lambda n: _ratio_gain(n.case1.istsmc.time_to_track_s, n.case1.stsmc.time_to_track_s),
    "c1_st_tracks": lambda n: math.isfinite(n.case1.stsmc.time_to_track_s),
    "c1_st_reached": lambda n: bool(n.case1.stsmc.reached_band),
    "c1_ist_reached": lambda n: bool(n.case1.istsmc.reached_band),
    # The PID is stable under the reading: its Case 1 and Case 4 runs finish, its Case 2 run
    # until the fault.
    "pid_stable": lambda n: bool(n.case1.pid.ok and n.case4.pid.ok and n.case2.pid.stable_before_fault),
    # Case 2
    "c2_pid_diverges_after": lambda n: n.case2.pid.diverged_after_fault,
    "c2_pid_stable_before": lambda n: n.case2.pid.stable_before_fault,
    "c2_st_recovery": lambda n: n.case2.stsmc.recovery_s,
    "c2_ist_recovery": lambda n: n.case2.istsmc.recovery_s,
    "c2_order": lambda n: [(n.case2.istsmc.recovery_s, n.case2.stsmc.recovery_s)],
    # Case 3: λ = −0.45, −0.3, −0.1 in that order
    "c3_chatter": lambda n: [(a, b) for a, b in zip(n.case3.chattering_Nm_per_s[:-1],
                                                   n.case3.chattering_Nm_per_s[1:])],
    "c3_error": lambda n: [(b, a) for a, b in zip(n.case3.rmse_deg[:-1], n.case3.rmse_deg[1:])],
    # Case 4
    "c4_faster_than_pid": lambda n: [(c.time_to_track_s, n.case4.pid.time_to_track_s)
                                     for c in (n.case4.stsmc, n.case4.istsmc)],
    "c4_st_track": lambda n: n.case4.stsmc.time_to_track_s,
    "c4_ist_track": lambda n: n.case4.istsmc.time_to_track_s,
    "c4_smaller_error": lambda n: [(n.case4.istsmc.rmse_deg[j], n.case4.stsmc.rmse_deg[j]) for j in (0, 1)],
    "c4_steady_vs_pid": lambda n: 100.0 * (1.0 - n.case4.istsmc.steady_error_deg[0]
                                           / n.case4.pid.steady_error_deg[0]),
    "c4_reversal": lambda n: 100.0 * (1.0 - n.case4.istsmc.reversal_error_deg[0]
                                      / n.case4.stsmc.reversal_error_deg[0]),
    "c4_max_at_reversal": lambda n: n.case4.istsmc.max_error_near_reversal,
    "c4_torque_ratio": lambda n: n.case4.istsmc.peak_torque_net_Nm[0] / n.case4.stsmc.peak_torque_net_Nm[0],
    "c4_vibration": lambda n: [(sum(n.case4.istsmc.chattering_Nm_per_s),
                                sum(n.case4.stsmc.chattering_Nm_per_s))],
    "c4_flat_top": lambda n: [(n.case4.istsmc.flat_top_s[j], n.case4.stsmc.flat_top_s[j])
                              for j in (0, 1)],
    # A run that did not finish has no flat top to show; the rules on lost runs judge it.
    "c4_flat_top_seen": lambda n: (n.case4.stsmc.flat_top_s is None
                                   or max(n.case4.stsmc.flat_top_s) > FLOORS["s"][0]),
    # Sampling sweep
    "sampling": lambda n: [(n.sampling.istsmc.growth, n.sampling.stsmc.growth)],
}

_S4 = "Section 4"
_PID_STABLE = "the PID is stable under the reading (its Case 1 and 4 runs finish, its Case 2 run until the fault)"
_REACHED = "the run reached the tracking band of its target"
_FLAT_TOP_SEEN = ("the platform shows a flat top: STSMC's excess dwell at the reversals exceeds "
                  "one sample time on a joint")
#: Every claim of the paper that the reproduction judges, in the book's order.
CLAIMS = (
    ClaimSpec("C1-PID-overshoot", "1", "PID overshoots the step by 11 %",
              "in order to speed up the tracking speed, the PID has 11% overshoot",
              f"{_S4}, Case 1, Figure 4", "number", 11.0, "%", "c1_pid_overshoot",
              "overshoot of q2 beyond the step, % of the step", ("PID",), premise="pid_stable",
              premise_text=_PID_STABLE, figure="case1-figure"),
    ClaimSpec("C1-STSMC-overshoot", "1", "STSMC does not overshoot the step",
              "Although STSMC has no overshoot", f"{_S4}, Case 1", "zero", 0.0, "%",
              "c1_st_overshoot", "overshoot of q2, % of the step", ("STSMC",), figure="case1-figure",
              requires="c1_st_reached", requires_text=_REACHED),
    ClaimSpec("C1-STSMC-track", "1", "STSMC tracks the step after 0.7 s",
              "only tracks the step signal after 0.7 s", f"{_S4}, Case 1", "number", 0.7, "s",
              "c1_st_track", "time after which |e2| stays within the tracking band of the step",
              ("STSMC",), figure="case1-figure"),
    ClaimSpec("C1-ISTSMC-overshoot", "1", "ISTSMC does not overshoot the step",
              "can track the upper signal after 0.3 s without overshooting", f"{_S4}, Case 1",
              "zero", 0.0, "%", "c1_ist_overshoot", "overshoot of q2, % of the step",
              ("ISTSMC",), figure="case1-figure", requires="c1_ist_reached", requires_text=_REACHED),
    ClaimSpec("C1-ISTSMC-track", "1", "ISTSMC tracks the step after 0.3 s",
              "can track the upper signal after 0.3 s", f"{_S4}, Case 1", "number", 0.3, "s",
              "c1_ist_track", "time after which |e2| stays within the tracking band of the step",
              ("ISTSMC",), figure="case1-figure"),
    ClaimSpec("C1-faster", "1", "ISTSMC tracks the step 57 % faster than STSMC",
              "which is 57% faster than STSMC", f"{_S4}, Case 1", "number", 57.0, "%",
              "c1_speedup", "1 − t_ISTSMC / t_STSMC of the times to track", ("ISTSMC",),
              ("STSMC",), premise="c1_st_tracks", premise_text="STSMC tracks the step",
              figure="case1-figure"),
    ClaimSpec("C2-PID", "2", "PID loses stability after the disturbance",
              "the PID directly loses the ability to stabilize", f"{_S4}, Case 2, Figure 3",
              "event", None, "", "c2_pid_diverges_after", "the PID run is lost or diverges after 5.9 s",
              premise="pid_stable", premise_text=_PID_STABLE, figure="case2-figure"),
    ClaimSpec("C2-STSMC", "2", "STSMC recovers 0.7 s after the disturbance",
              "STSMC gradually converges after being disturbed for 0.7 s", f"{_S4}, Case 2",
              "number", 0.7, "s", "c2_st_recovery",
              "time after 5.9 s until |e2| stays within max(band, twice its largest value in the "
              "second before the fault)", ("STSMC",), figure="case2-figure"),
    ClaimSpec("C2-ISTSMC", "2", "ISTSMC overcomes the disturbance within 0.1 s",
              "ISTSMC can overcome the influence of disturbance within 0.1 s", f"{_S4}, Case 2",
              "at_most", 0.1, "s", "c2_ist_recovery", "as for STSMC", ("ISTSMC",),
              figure="case2-figure"),
    ClaimSpec("C2-order", "2", "ISTSMC recovers from the disturbance faster than STSMC",
              "showing excellent anti-disturbance ability", f"{_S4}, Case 2", "order", None, "s",
              "c2_order", "recovery times", ("ISTSMC",), ("STSMC",), figure="case2-figure"),
    ClaimSpec("C3-chatter", "3", "A larger λ gives more chattering",
              "increasing the parameter λ will increase the chattering of the system",
              f"{_S4}, Case 3, Figure 5", "order", None, "N·m/s", "c3_chatter",
              "torque-2 variation per second, 5–20 s, λ = −0.45 < −0.3 < −0.1", ("ISTSMC",),
              figure="case3-figure"),
    ClaimSpec("C3-error", "3", "A larger λ gives a smaller tracking error",
              "but the tracking error will decrease", f"{_S4}, Case 3, Figure 5", "order", None,
              "°", "c3_error", "RMS of e2, 5–20 s", ("ISTSMC",), figure="case3-figure"),
    ClaimSpec("C4-faster-than-PID", "4", "STSMC and ISTSMC respond faster than PID",
              "the control responses of STSMC and ISTSMC are faster than PID control",
              f"{_S4}, Case 4, Figures 6a, 7a", "order", None, "s", "c4_faster_than_pid",
              "slower joint's time to track", ("STSMC", "ISTSMC"), ("PID",), premise="pid_stable",
              premise_text=_PID_STABLE, figure="case4-figure", tracking=True),
    ClaimSpec("C4-STSMC-track", "4", "STSMC tracks the sines within 0.1 s",
              "can track the upper trajectory in 0.1 s", f"{_S4}, Case 4", "at_most", 0.1, "s",
              "c4_st_track", "slower joint's time until |e| stays within the band of its amplitude",
              ("STSMC",), figure="case4-figure"),
    ClaimSpec("C4-ISTSMC-track", "4", "ISTSMC tracks the sines within 0.1 s",
              "can track the upper trajectory in 0.1 s", f"{_S4}, Case 4", "at_most", 0.1, "s",
              "c4_ist_track", "as for STSMC", ("ISTSMC",), figure="case4-figure"),
    ClaimSpec("C4-smaller-error", "4", "ISTSMC tracks with a smaller error than STSMC",
              "ISTSMC has a smaller error than PID and STSMC", f"{_S4}, Case 4", "order", None, "°",
              "c4_smaller_error", "RMS of e1 and of e2, 2–20 s", ("ISTSMC",), ("STSMC",),
              figure="case4-figure", tracking=True),
    ClaimSpec("C4-steady-vs-PID", "4", "ISTSMC's steady-state error on joint 1 is about 70 % below PID's",
              "the steady-state error of joint 1 is about 70% less than that of PID",
              f"{_S4}, Case 4, Figure 6b", "number", 70.0, "%", "c4_steady_vs_pid",
              "1 − ratio of the mean |e1| over 10–20 s", ("ISTSMC",), ("PID",), premise="pid_stable",
              premise_text=_PID_STABLE, figure="case4-figure", tracking=True),
    ClaimSpec("C4-reversal", "4", "ISTSMC's error at the reversals is 40 % below STSMC's (joint 1)",
              "the commutation error is 40% less than that of STSMC", f"{_S4}, Case 4, Figure 6b",
              "number", 40.0, "%", "c4_reversal",
              "1 − ratio of the mean over reversals after 2 s of the largest |e1| within ±0.25 s",
              ("ISTSMC",), ("STSMC",), figure="case4-figure", tracking=True),
    ClaimSpec("C4-max-at-reversal", "4", "The largest errors fall at the reversals",
              "At 4 s and 10 s, the joint trajectories are reversed … the two joints have the "
              "largest error", f"{_S4}, Case 4", "event", None, "", "c4_max_at_reversal",
              "ISTSMC's largest |e1| after 5 s lies within 0.5 s of a reversal of q_r1 (which "
              "falls at π, 3π, … s); the window started at 2 s until the first ladder run showed "
              "that the largest error after 2 s was the tail of the start-up transient. Revised: "
              "every sample within 0.1 % of the largest counts as the largest, and the run "
              "cannot decide the event when some lie near a reversal and some do not, since a "
              "change in the last bits of the simulation's sine and cosine moved the largest "
              "sample of the first baseline's plateau out of the window",
              ("ISTSMC",), figure="case4-figure"),
    ClaimSpec("C4-torque", "4", "ISTSMC's torque is similar in size to STSMC's",
              "the control torque of ISTSMC is similar to the other two methods",
              f"{_S4}, Case 4, Figures 6c, 7c", "number", 1.0, "", "c4_torque_ratio",
              "ratio of the peak |τ1 − G1(q)| (net of the gravity torque of the controllers' "
              "model at the joint angles), ISTSMC over STSMC", ("ISTSMC",), ("STSMC",),
              figure="case4-figure", tracking=True),
    ClaimSpec("C4-vibration", "4", "ISTSMC's torque vibrates less than STSMC's",
              "the vibration is also reduced", f"{_S4}, Case 4, Figures 6c, 7c", "order", None,
              "N·m/s", "c4_vibration", "torque variation per second, both joints summed",
              ("ISTSMC",), ("STSMC",), figure="case4-figure", tracking=True),
    ClaimSpec("C4-flat-top", "4", "ISTSMC handles the 'flat top' at the reversals better",
              "ISTSMC handles this phenomenon better than PID and STSMC", f"{_S4}, Case 4",
              "order", None, "s", "c4_flat_top",
              "flat top: how much longer q dwells within 1 % of the amplitude of its extreme "
              "than q_r, within ±1 s of each reversal after 5 s, mean over the reversals, per "
              "joint; against STSMC (the PID is judged by the premise of the claims about it)",
              ("ISTSMC",), ("STSMC",), premise="c4_flat_top_seen", premise_text=_FLAT_TOP_SEEN,
              figure="case4-figure", tracking=True),
    ClaimSpec("S-sampling", "sampling", "The nonsmooth term reduces the impact of the sampling time",
              "The nonsmooth term can reduce the impact of sampling time on the system",
              "Section 1, contribution 3", "order", None, "", "sampling",
              "growth of the joint-2 RMS error after 5 s on the Case 4 sines from Ts = 1 ms to "
              "20 ms, ISTSMC against STSMC", ("ISTSMC",), ("STSMC",), figure="sampling-figure"),
    ClaimSpec("A-faster", "abstract", "ISTSMC responds faster than STSMC",
              "resulting in a faster response", "Abstract", "order", rests_on="C1-faster"),
    ClaimSpec("A-vibration", "abstract", "ISTSMC vibrates less than STSMC",
              "less vibration when performing trajectory tracking", "Abstract", "order",
              rests_on="C4-vibration"),
    ClaimSpec("A-steady", "abstract", "ISTSMC has a smaller steady-state error than STSMC",
              "and reduced steady-state error", "Abstract", "order", rests_on="C4-smaller-error"),
    ClaimSpec("A-disturbance", "abstract", "ISTSMC rejects disturbances better than STSMC",
              "a stronger anti-interference ability", "Abstract", "order", rests_on="C2-order"),
)


def claim(cid: str) -> ClaimSpec:
    """The claim with this id.

    Parameters
    ----------
    cid : str
        A ``ClaimSpec.id`` of :data:`CLAIMS`, e.g. ``"C1-faster"``.

    Returns
    -------
    ClaimSpec

    Raises
    ------
    ValueError
        If no claim has this id.
    """
    return lookup(CLAIMS, "id", cid, "cid")


def _failed_as(failed) -> str:
    """'lost', 'diverged' or 'lost or diverged' for the runs (their entries) that did not finish."""
    kinds = {f.status for f in failed}
    return "lost or diverged" if len(kinds) > 1 else kinds.pop()


def _rule_verdict(spec: ClaimSpec, values) -> tuple:
    """(verdict, low, high) of the claim's own rule on the seeds' values."""
    if spec.rule == "order":
        verdict, (lo, hi) = _order(values, FLOORS[spec.unit][0])
        return verdict, lo, hi
    if spec.rule == "event":
        return judge_event(values), None, None
    lo, hi = seed_range(values)
    if spec.rule == "number":
        return judge_number(values, spec.paper), lo, hi
    if spec.rule == "at_most":
        return judge_at_most(values, spec.paper), lo, hi
    if spec.rule == "zero":
        return judge_zero(values), lo, hi
    raise ValueError(f"spec.rule: expected one of {sorted(RULES)}, got {spec.rule!r}")


def judge(spec: ClaimSpec, numbers: list, scenario: str = "") -> Verdict:
    """Judge one claim from a scenario's numbers (one dict per seed).

    Parameters
    ----------
    spec : ClaimSpec
        The claim.
    numbers : list of SeedNumbers
        Per seed, as :func:`flexexo.reproduction.reproduce.run_scenario` gives
        them; each case's entry of a run (``n.case(case).run(name)``) has its
        ``ok``, ``status`` and ``t_end``.
    scenario : str
        Key of the scenario, recorded in the verdict.

    Returns
    -------
    Verdict
        The verdict of :data:`~flexexo.reproduction.rules.COMMON_RULES` if one applies, in their order,
        else of the claim's rule in :data:`~flexexo.reproduction.rules.RULES` on the seeds' spread, with
        how many seeds judged alone agree; an abstract row (``rests_on``)
        gives ``"see row"``.
    """
    seeds = len(numbers)

    def mk(verdict, measured, reason, **kw):
        return Verdict(spec.id, scenario, verdict, measured, reason, seeds=seeds, **kw)

    if spec.rests_on is not None:
        return mk("see row", "—", f"rests on {spec.rests_on}; not counted again")
    if spec.rule == "none" or spec.measure is None:
        return mk("not testable", "—", RULES["none"])
    case = "case" + spec.case if spec.case.isdigit() else spec.case
    # A premise that fails makes the claim untestable.
    if spec.premise is not None:
        ok = [bool(MEASURES[spec.premise](n)) for n in numbers]
        if not all(ok):
            return mk("not testable", "—", f"premise failed: {spec.premise_text} "
                      f"(in {seeds - sum(ok)} of {seeds} seeds)")
    # A failed comparator leaves nothing to compare, whatever the subject did; then a failed
    # subject fails the claim.
    for role, names, verdict in (("comparator", spec.comparators, "not testable"),
                                 ("subject", spec.subjects, "not reproduced")):
        for name in names:
            entries = [n.case(case).run(name) for n in numbers]
            failed = [e for e in entries if e is not None and not e.ok]
            if failed:
                how = _failed_as(failed)
                return mk(verdict, f"{name} {how}", f"{name} ({role}) {how} at t = "
                          f"{min(f.t_end for f in failed):.2f} s (in {len(failed)} of {seeds} seeds)")
    if spec.tracking:
        for name in spec.subjects + spec.comparators:
            off = sum(not n.case(case).run(name).tracks for n in numbers)
            if off:
                return mk("not testable", f"{name} does not track",
                          f"{name} does not track Case 4 (RMS error at or above 10 % of a joint's "
                          f"amplitude) in {off} of {seeds} seeds: nothing to compare")
    if spec.requires is not None:
        missed = sum(not MEASURES[spec.requires](n) for n in numbers)
        if missed:
            return mk("not reproduced", "target never reached",
                      f"{spec.requires_text}: not in {missed} of {seeds} seeds, so the run has "
                      "not shown the claim")
    values = [MEASURES[spec.measure](n) for n in numbers]
    verdict, lo, hi = _rule_verdict(spec, values)
    agree = sum(_rule_verdict(spec, [v])[0] == verdict for v in values)
    kw = dict(low=_finite_or_none(lo), high=_finite_or_none(hi), agree=agree)
    if spec.rule == "order":
        per = list(zip(*values))
        text = "; ".join(f"{fmt(_median([p[0] for p in s]), unit=spec.unit)} vs "
                         f"{fmt(_median([p[1] for p in s]), unit=spec.unit)}" for s in per)
        return mk(verdict, text, f"{spec.how} ({RULES['order'].split(':')[0]})", **kw)
    if spec.rule == "event":
        undecided = sum(map(_undecided, values))
        return mk(verdict, f"the event in {sum(v is True or v == 1 for v in values)} of {seeds} seeds"
                  + (f", undecided in {undecided}" if undecided else ""), spec.how, **kw)
    med = _median(values)
    sd = _stat(values)[1]
    text = fmt(med, unit=spec.unit) + (f" ({fmt(lo, 3)} to {fmt(hi, 3)})" if seeds > 1 else "")
    return mk(verdict, text, spec.how, value=_finite_or_none(med), spread=sd, **kw)
