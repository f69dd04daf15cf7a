"""The paper's claims as data, and the verdict rules that judge them.

Each claim of the paper's Section 4, of its abstract and of its list of
contributions is one :class:`ClaimSpec` in :data:`CLAIMS`: its text, the
paper's words and where they are printed, the paper's number if it states
one, what is measured (a key of :data:`MEASURES`), the controllers it is
about, and the rule (a key of :data:`RULES`) that judges it. The code that
judges them, :func:`judge`, is written once; diverged runs, failed premises
and abstract rows that repeat a case row are handled there, not per claim.

The rules (:data:`RULES`) judge the spread of the seeds, not their mean: a
rule's verdict holds for the range from the 5th to the 95th percentile of the
seeds' values (:data:`SPREAD`), a range that straddles a band's edge is
inconclusive, and an ordering must also exceed an absolute floor stated per
measure (:data:`FLOORS`: one encoder count, one sample time, one step of the
drive's torque command), in single-seed columns too. Rules cannot reward a
failure: "no overshoot" needs a run that reached its target, a comparison
needs both sides to track, and where both sides fail nothing is tested.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ClaimSpec", "Verdict", "CLAIMS", "RULES", "COMMON_RULES", "VERDICTS", "MEASURES",
           "NUMBER_BAND", "PARTLY_BAND", "ZERO_REPRODUCED", "ZERO_PARTLY", "MIN_EFFECT",
           "SPREAD", "FLOORS", "ANGLE_FLOOR", "TIME_FLOOR", "TORQUE_RESOLUTION", "seed_range",
           "judge", "judge_number", "judge_at_most", "judge_zero",
           "judge_order", "judge_event", "claim", "fmt", "VERDICT_LABELS"]

#: Verdicts, best first.
VERDICTS = ("reproduced", "partly", "inconclusive", "not reproduced", "not testable")
#: How each verdict is shown in tables ("see row": an abstract row resting on a case row).
VERDICT_LABELS = {"reproduced": "✔ reproduced", "partly": "◐ partly",
                  "inconclusive": "? inconclusive", "not reproduced": "✘ not reproduced",
                  "not testable": "– not testable", "see row": "↑ see row"}

#: A stated number is reproduced when measured/paper lies in [1/NUMBER_BAND, NUMBER_BAND]:
#: the paper's numbers are read off its figures, so a factor of 1.5 either way.
NUMBER_BAND = 1.5
#: ... and "partly" within [1/PARTLY_BAND, PARTLY_BAND]: the same order of size.
PARTLY_BAND = 3.0
#: "No overshoot" is reproduced up to this overshoot [% of the step] ...
ZERO_REPRODUCED = 1.0
#: ... and "partly" up to this one [%].
ZERO_PARTLY = 5.0
#: An ordering's median difference must exceed this fraction of the compared quantities'
#: mean size, and the absolute floor of its measure (:data:`FLOORS`).
MIN_EFFECT = 0.05
#: Percentiles of the seeds' values that a rule judges: a verdict must hold for the range
#: between them (with one seed, the value itself).
SPREAD = (5.0, 95.0)
#: The smallest angle difference an ordering can rest on [deg]: one count of the joint
#: encoder (4096 counts per revolution, ``flexexo.reproduction.scenarios.JOINT_COUNTS``); the platform
#: could not have shown a smaller one.
ANGLE_FLOOR = 360.0 / 4096.0
#: The smallest time difference an ordering can rest on [s]: one sample time of Table 1.
TIME_FLOOR = 0.01
#: The drive's torque resolution [N·m]: a 12-bit command over the assumed drive's
#: ±30 N·m (``flexexo.reproduction.scenarios.TORQUE_LIMIT``). A difference of torque variation below
#: one such step per sample time cannot be seen in a real drive's torque.
TORQUE_RESOLUTION = 60.0 / 4096.0
#: The absolute floor of each ordering's measure, in the claim's unit, and why.
FLOORS = {
    "°": (ANGLE_FLOOR, "one joint-encoder count (360°/4096)"),
    "s": (TIME_FLOOR, "one sample time (Table 1)"),
    "N·m/s": (TORQUE_RESOLUTION / TIME_FLOOR,
              "one step of a 12-bit torque command over ±30 N·m per sample time"),
    "": (MIN_EFFECT, "a ratio of two errors: no instrument resolution applies, so the relative "
                     "minimum effect is also its floor"),
}

#: The verdict rules, one line each; the book prints this table.
RULES = {
    "number": f"over the seeds' 5–95 % range of measured/paper: reproduced if all of it lies in "
              f"[1/{NUMBER_BAND:g}, {NUMBER_BAND:g}]; partly if all of it lies in [1/{PARTLY_BAND:g}, "
              f"{PARTLY_BAND:g}] but not all in the first band; not reproduced if all of it lies "
              f"outside [1/{PARTLY_BAND:g}, {PARTLY_BAND:g}] (a value of the other sign, or a time "
              "that never comes, lies outside); inconclusive if it straddles that band's edge",
    "at_most": f"a bound ('within p'), over the seeds' 5–95 % range: reproduced if all of it is "
               f"≤ {NUMBER_BAND:g}·p; partly if all of it lies in ({NUMBER_BAND:g}·p, "
               f"{PARTLY_BAND:g}·p]; not reproduced if all of it is > {PARTLY_BAND:g}·p; "
               "inconclusive if it straddles an edge",
    "zero": f"'none' (no overshoot), over the seeds' 5–95 % range: reproduced if all of it is "
            f"≤ {ZERO_REPRODUCED:g} % of the step; partly if all of it lies in "
            f"({ZERO_REPRODUCED:g} %, {ZERO_PARTLY:g} %]; not reproduced if all of it is "
            f"> {ZERO_PARTLY:g} %; inconclusive if it straddles an edge; a run that never "
            "reached its target's tracking band has not shown 'no overshoot' (not reproduced)",
    "order": "each claimed inequality a < b, over the seeds' paired differences b − a: it holds "
             "if their 5–95 % range lies above zero and their median exceeds both the measure's "
             f"floor and {MIN_EFFECT:.0%} of the mean of |a| and |b|; it is reversed if the same "
             "holds for a − b; the claim is reproduced if every inequality holds, not reproduced "
             "if one is reversed, inconclusive otherwise",
    "event": "reproduced if the event happens in every seed, not reproduced if in none, "
             "inconclusive otherwise (also where a seed's run cannot decide it)",
    "none": "not testable: the paper defines no measure and its figures are not available",
}
#: Rules applied before any of :data:`RULES`, in this order.
COMMON_RULES = (
    "a claim whose premise fails is not testable; every claim about the PID has the premise "
    "that the PID is stable under the reading (its Case 1 and Case 4 runs finish, its Case 2 "
    "run until the fault)",
    "a comparison against a controller whose run was lost or diverged is not testable, "
    "whatever its subject did",
    "a claim about a controller whose run was lost (flexexo.sim.loss: a joint past ±π, an error "
    "above 1 rad held 0.5 s, or the drive pinned at its limit for 1 s) or diverged is not "
    "reproduced",
    "a Case 4 comparison where either side does not track (RMS error over 2–20 s at or above "
    "10 % of a joint's amplitude) is not testable",
    "a rule judges the seeds' spread (5–95 %), never their mean; scenarios with exact sensors "
    "have one seed, where the range is the value itself",
    "an abstract row rests on a case row: it shows that row's verdict and is not counted again",
)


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
        Key of :data:`RULES`.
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


@dataclass(frozen=True)
class Verdict:
    """A claim judged under one scenario.

    Attributes
    ----------
    claim : str
        Id of the :class:`ClaimSpec`.
    scenario : str
        Key of the scenario.
    verdict : str
        One of :data:`VERDICTS`, or ``"see row"`` for an abstract row.
    measured : str
        What was measured, formatted with its unit (mean ± standard
        deviation over the seeds where there is one); for ``"see row"``, the
        verdict of the row it rests on.
    reason : str
        Why: what was measured, or the common rule that decided.
    value : float or None
        The median over the seeds, in the claim's ``unit``, for the rules
        "number", "at_most" and "zero" when it is finite; None otherwise.
    spread : float or None
        The standard deviation over the seeds (0 for one seed) for those
        rules; None otherwise or when the median is not finite.
    seeds : int
        Number of seeds judged.
    low, high : float or None
        The 5–95 % range over the seeds (:data:`SPREAD`) of the value the
        rule judged: for "number", "at_most" and "zero" the measured value in
        ``unit``; for "order" the paired difference b − a of the inequality
        that decided (the first reversed or unclear one, else the first);
        None where there is none or it is not finite.
    agree : int or None
        How many seeds, each judged alone by the same rule, give the
        verdict; None where the verdict is not the rule's (a common rule
        decided, or an abstract row).
    """

    claim: str
    scenario: str
    verdict: str
    measured: str
    reason: str
    value: float | None = None
    spread: float | None = None
    seeds: int = 1
    low: float | None = None
    high: float | None = None
    agree: int | None = None


# ---------------------------------------------------------------------------
# Measures: functions of a case's numbers (one dict per seed, see
# flexexo.reproduction.reproduce) returning a float, a bool, or a list of claimed
# inequalities (a, b) meaning "a < b".
# ---------------------------------------------------------------------------

def _ratio_gain(n, fast, slow, key):
    a, b = n[fast][key], n[slow][key]
    if not (math.isfinite(a) and math.isfinite(b)) or b == 0:
        return float("nan")
    return 100.0 * (1.0 - a / b)


#: Measures, by name: functions of one seed's numbers (see :func:`judge`).
MEASURES = {
    # Case 1
    "c1_pid_overshoot": lambda n: n["case1"]["PID"]["overshoot_pct"],
    "c1_st_overshoot": lambda n: n["case1"]["STSMC"]["overshoot_pct"],
    "c1_ist_overshoot": lambda n: n["case1"]["ISTSMC"]["overshoot_pct"],
    "c1_st_track": lambda n: n["case1"]["STSMC"]["time_to_track_s"],
    "c1_ist_track": lambda n: n["case1"]["ISTSMC"]["time_to_track_s"],
    "c1_speedup": lambda n: _ratio_gain(n["case1"], "ISTSMC", "STSMC", "time_to_track_s"),
    "c1_st_tracks": lambda n: math.isfinite(n["case1"]["STSMC"]["time_to_track_s"]),
    "c1_st_reached": lambda n: bool(n["case1"]["STSMC"]["reached_band"]),
    "c1_ist_reached": lambda n: bool(n["case1"]["ISTSMC"]["reached_band"]),
    # The PID is stable under the reading: its Case 1 and Case 4 runs finish, its Case 2 run
    # until the fault.
    "pid_stable": lambda n: bool(n["case1"]["PID"]["ok"] and n["case4"]["PID"]["ok"]
                                 and n["case2"]["PID"]["stable_before_fault"]),
    # Case 2
    "c2_pid_diverges_after": lambda n: n["case2"]["PID"]["diverged_after_fault"],
    "c2_pid_stable_before": lambda n: n["case2"]["PID"]["stable_before_fault"],
    "c2_st_recovery": lambda n: n["case2"]["STSMC"]["recovery_s"],
    "c2_ist_recovery": lambda n: n["case2"]["ISTSMC"]["recovery_s"],
    "c2_order": lambda n: [(n["case2"]["ISTSMC"]["recovery_s"], n["case2"]["STSMC"]["recovery_s"])],
    # Case 3: λ = −0.45, −0.3, −0.1 in that order
    "c3_chatter": lambda n: [(a, b) for a, b in zip(n["case3"]["chattering_Nm_per_s"][:-1],
                                                   n["case3"]["chattering_Nm_per_s"][1:])],
    "c3_error": lambda n: [(b, a) for a, b in zip(n["case3"]["rmse_deg"][:-1],
                                                 n["case3"]["rmse_deg"][1:])],
    # Case 4
    "c4_faster_than_pid": lambda n: [(n["case4"][c]["time_to_track_s"], n["case4"]["PID"]["time_to_track_s"])
                                     for c in ("STSMC", "ISTSMC")],
    "c4_st_track": lambda n: n["case4"]["STSMC"]["time_to_track_s"],
    "c4_ist_track": lambda n: n["case4"]["ISTSMC"]["time_to_track_s"],
    "c4_smaller_error": lambda n: [(n["case4"]["ISTSMC"]["rmse_deg"][j], n["case4"]["STSMC"]["rmse_deg"][j])
                                   for j in (0, 1)],
    "c4_steady_vs_pid": lambda n: 100.0 * (1.0 - n["case4"]["ISTSMC"]["steady_error_deg"][0]
                                           / n["case4"]["PID"]["steady_error_deg"][0]),
    "c4_reversal": lambda n: 100.0 * (1.0 - n["case4"]["ISTSMC"]["reversal_error_deg"][0]
                                      / n["case4"]["STSMC"]["reversal_error_deg"][0]),
    "c4_max_at_reversal": lambda n: n["case4"]["ISTSMC"]["max_error_near_reversal"],
    "c4_torque_ratio": lambda n: (n["case4"]["ISTSMC"]["peak_torque_net_Nm"][0]
                                  / n["case4"]["STSMC"]["peak_torque_net_Nm"][0]),
    "c4_vibration": lambda n: [(sum(n["case4"]["ISTSMC"]["chattering_Nm_per_s"]),
                                sum(n["case4"]["STSMC"]["chattering_Nm_per_s"]))],
    # Sampling sweep
    "sampling": lambda n: [(n["sampling"]["ISTSMC"]["growth"], n["sampling"]["STSMC"]["growth"])],
}

_S4 = "Section 4"
_PID_STABLE = "the PID is stable under the reading (its Case 1 and 4 runs finish, its Case 2 run until the fault)"
_REACHED = "the run reached the tracking band of its target"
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
              "none", figure="case4-figure"),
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
    for c in CLAIMS:
        if c.id == cid:
            return c
    raise ValueError(f"cid: expected one of {[c.id for c in CLAIMS]}, got {cid!r}")


# ---------------------------------------------------------------------------
# Rules
# ---------------------------------------------------------------------------

_BIG = 1e300  # stands in for inf in the percentiles, which would interpolate inf − inf


def seed_range(values) -> tuple:
    """The 5–95 % range (:data:`SPREAD`) of the seeds' values: ``(low, high)``.

    Parameters
    ----------
    values : float or sequence of float
        One value per seed (a single number is one seed). inf (a time that
        never comes) counts as larger than any number, -inf as smaller; NaN
        (a value that could not be measured) as inf, the worst for a bound.

    Returns
    -------
    (float, float)
        The percentiles :data:`SPREAD` by linear interpolation between the
        sorted seeds; with one seed, its value twice.

    Examples
    --------
    >>> seed_range([1.0, 2.0, 3.0])
    (1.1, 2.9)
    >>> seed_range(0.5)
    (0.5, 0.5)
    """
    v = np.atleast_1d(np.asarray(values, dtype=float)).copy()
    if v.size == 0:
        raise ValueError("values: expected at least one seed's value, got none")
    v[np.isnan(v)] = np.inf
    v = np.clip(v, -_BIG, _BIG)
    lo, hi = (float(x) for x in np.percentile(v, SPREAD))
    back = lambda x: math.inf if x >= _BIG else (-math.inf if x <= -_BIG else x)  # noqa: E731
    return back(lo), back(hi)


def _banded(lo: float, hi: float, inner: tuple, outer: tuple) -> str:
    """The verdict for a range [lo, hi] against nested bands inner ⊂ outer (closed)."""
    if inner[0] <= lo and hi <= inner[1]:
        return "reproduced"
    if outer[0] <= lo and hi <= outer[1]:
        return "partly"
    if hi < outer[0] or lo > outer[1]:
        return "not reproduced"
    return "inconclusive"


def judge_number(values, paper: float) -> str:
    """Rule "number": the seeds' measured values against the paper's number.

    Parameters
    ----------
    values : float or sequence of float
        The measured value of each seed (a single number is one seed), in
        the claim's unit; NaN or inf (a time that never comes) lies outside
        every band.
    paper : float
        The paper's number, in the same unit, not zero.

    Returns
    -------
    str
        On the 5–95 % range of measured/paper (:func:`seed_range`):
        ``"reproduced"`` if it lies in [1/:data:`NUMBER_BAND`,
        :data:`NUMBER_BAND`]; ``"partly"`` if in [1/:data:`PARTLY_BAND`,
        :data:`PARTLY_BAND`] but not all in the first; ``"not reproduced"``
        if it lies wholly outside the second (a value of the other sign is
        outside); ``"inconclusive"`` if it straddles its edge.

    Examples
    --------
    >>> judge_number([0.6, 0.7, 0.8], 0.7), judge_number([0.2, 0.7, 2.5], 0.7)
    ('reproduced', 'inconclusive')
    """
    if not paper:
        raise ValueError(f"paper: expected a non-zero number, got {paper!r}")
    v = np.atleast_1d(np.asarray(values, dtype=float)) / paper
    v = np.where(np.isnan(v), np.inf, v)
    v = np.where(v < 0, 0.0, v)  # the other sign: as far from the band as can be on that side
    lo, hi = seed_range(v)
    return _banded(lo, hi, (1 / NUMBER_BAND, NUMBER_BAND), (1 / PARTLY_BAND, PARTLY_BAND))


def judge_at_most(values, bound: float) -> str:
    """Rule "at_most": the paper states an upper bound ("within ``bound``").

    Parameters
    ----------
    values : float or sequence of float
        The measured value of each seed, in the claim's unit; NaN or inf is
        beyond every bound.
    bound : float
        The paper's bound, in the same unit.

    Returns
    -------
    str
        On the seeds' 5–95 % range: ``"reproduced"`` if all of it is ≤
        ``NUMBER_BAND * bound``, ``"partly"`` if all of it lies in
        (``NUMBER_BAND * bound``, ``PARTLY_BAND * bound``], ``"not
        reproduced"`` if all of it is above ``PARTLY_BAND * bound``,
        ``"inconclusive"`` if it straddles an edge.
    """
    return _judge_bounds(values, NUMBER_BAND * bound, PARTLY_BAND * bound)


def judge_zero(values) -> str:
    """Rule "zero": the paper says there is none (overshoot, in %).

    Parameters
    ----------
    values : float or sequence of float
        The measured overshoot of each seed [% of the step]; NaN or inf is
        beyond every band.

    Returns
    -------
    str
        :func:`judge_at_most`'s verdict with the bands :data:`ZERO_REPRODUCED`
        and :data:`ZERO_PARTLY` in place of ``NUMBER_BAND * bound`` and
        ``PARTLY_BAND * bound``.

    Examples
    --------
    >>> judge_zero([0.0, 0.2, 0.5]), judge_zero([0.1, 0.4, 2.5])
    ('reproduced', 'inconclusive')
    """
    return _judge_bounds(values, ZERO_REPRODUCED, ZERO_PARTLY)


def _judge_bounds(values, inner: float, outer: float) -> str:
    """Nested upper bounds inner < outer on the seeds' 5–95 % range."""
    lo, hi = seed_range(values)
    if hi <= inner:
        return "reproduced"
    if lo > inner and hi <= outer:
        return "partly"
    if lo > outer:
        return "not reproduced"
    return "inconclusive"


def _one_order(a, b, floor: float = 0.0):
    """('holds' | 'reversed' | 'unclear', 5–95 % range of b − a) for the claim a < b, each an
    array over seeds."""
    a, b = np.atleast_1d(np.asarray(a, dtype=float)), np.atleast_1d(np.asarray(b, dtype=float))
    fa, fb = np.isfinite(a), np.isfinite(b)
    if np.all(fa) and np.all(fb):
        d = b - a
        lo, hi = seed_range(d)
        med = float(np.median(d))
        scale = 0.5 * (float(np.mean(np.abs(a))) + float(np.mean(np.abs(b))))
        need = max(floor, MIN_EFFECT * scale)
        if lo > 0 and med > need:
            return "holds", (lo, hi)
        if hi < 0 and -med > need:
            return "reversed", (lo, hi)
        return "unclear", (lo, hi)
    # A time that never comes is infinite: a finite a below an infinite b holds.
    if np.all(fa) and not np.any(fb):
        return "holds", (math.inf, math.inf)
    if np.all(fb) and not np.any(fa):
        return "reversed", (-math.inf, -math.inf)
    return "unclear", (None, None)


def judge_order(pairs_per_seed, floor: float = 0.0) -> str:
    """Rule "order": ``pairs_per_seed[k]`` is the list of claimed (a, b), a < b, of seed k.

    Parameters
    ----------
    pairs_per_seed : sequence of sequence of (float, float)
        One entry per seed; each lists the claimed inequalities ``(a, b)``,
        meaning a < b, the same ones in the same order for every seed. An
        infinite value is a time that never comes.
    floor : float
        The measure's absolute floor (:data:`FLOORS`), in its unit.

    Returns
    -------
    str
        ``"reproduced"`` if every inequality holds over the seeds,
        ``"not reproduced"`` if one is reversed, ``"inconclusive"``
        otherwise. An inequality holds if the 5–95 % range of the paired
        differences ``b - a`` lies above zero and their median exceeds both
        ``floor`` and :data:`MIN_EFFECT` times the mean size of ``|a|`` and
        ``|b|``; it is reversed if the same holds for ``a - b``. With
        non-finite values, finite ``a`` in every seed against infinite ``b``
        in every seed holds (and the other way round is reversed); any other
        mix is unclear.

    Examples
    --------
    A difference of 3×10⁻⁴° in one seed, below one encoder count:

    >>> judge_order([[(1.0, 1.0003)]], floor=ANGLE_FLOOR)
    'inconclusive'
    """
    return _order(pairs_per_seed, floor)[0]


def _order(pairs_per_seed, floor):
    """(verdict, range of the deciding inequality's differences)."""
    per = list(zip(*pairs_per_seed))  # one tuple of seed pairs per inequality
    results = [_one_order([p[0] for p in seeds], [p[1] for p in seeds], floor) for seeds in per]
    kinds = [r[0] for r in results]
    if all(k == "holds" for k in kinds):
        return "reproduced", results[0][1]
    if "reversed" in kinds:
        return "not reproduced", results[kinds.index("reversed")][1]
    return "inconclusive", results[kinds.index("unclear")][1]


def _undecided(flag) -> bool:
    """A seed's event flag that its run could not decide: None or NaN."""
    return flag is None or (isinstance(flag, float) and math.isnan(flag))


def judge_event(flags) -> str:
    """Rule "event": the event happened in each seed (booleans).

    Parameters
    ----------
    flags : iterable of bool
        One per seed: whether the event happened; None or NaN where that
        seed's run could not decide it.

    Returns
    -------
    str
        ``"reproduced"`` if it happened in every seed, ``"not reproduced"``
        if in none, ``"inconclusive"`` otherwise.
    """
    flags = list(flags)
    if any(_undecided(f) for f in flags):  # a seed whose run cannot decide the event
        return "inconclusive"
    flags = [bool(f) for f in flags]
    if all(flags):
        return "reproduced"
    return "not reproduced" if not any(flags) else "inconclusive"


def fmt(x, digits: int = 3, unit: str = "") -> str:
    """A number for a table: NaN as "undefined", inf as "never" for times else "unbounded".

    Parameters
    ----------
    x : float, int, bool, None or object
        The value; None gives "—", a bool "yes" or "no", anything that is
        not a number ``str(x)``.
    digits : int
        Significant digits.
    unit : str
        Appended after a space; ``"s"`` marks a time (inf is "never").

    Returns
    -------
    str
    """
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, float, np.floating)):
        x = float(x)
        if math.isnan(x):
            return "undefined"
        if math.isinf(x):
            return "never" if unit == "s" else "unbounded"
        return f"{x:.{digits}g}" + (f" {unit}" if unit else "")
    return str(x)


def _stat(values):
    vals = np.asarray(values, dtype=float)
    if vals.size and np.all(np.isfinite(vals)):
        return float(np.mean(vals)), (float(np.std(vals, ddof=1)) if vals.size > 1 else 0.0)
    if np.any(np.isinf(vals)):
        return float("inf"), None
    return float("nan"), None


def _failed_as(failed) -> str:
    """'lost', 'diverged' or 'lost or diverged' for the runs (status dicts) that did not finish."""
    kinds = {f.get("status", "diverged") for f in failed}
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


def _finite_or_none(x):
    return None if x is None or not math.isfinite(x) else float(x)


def judge(spec: ClaimSpec, numbers: list, scenario: str = "") -> Verdict:
    """Judge one claim from a scenario's numbers (one dict per seed).

    Parameters
    ----------
    spec : ClaimSpec
        The claim.
    numbers : list of dict
        Per seed, ``{"case1": {...}, …}`` as written by :func:`flexexo.reproduction.reproduce.run_scenario`;
        each case's dict maps a run name to its numbers, with ``"ok"``,
        ``"status"`` and ``"t_end"``.
    scenario : str
        Key of the scenario, recorded in the verdict.

    Returns
    -------
    Verdict
        The verdict of :data:`COMMON_RULES` if one applies, in their order,
        else of the claim's rule in :data:`RULES` on the seeds' spread, with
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
    runs = numbers[0][case]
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
            failed = [n[case][name] for n in numbers if not n[case][name]["ok"]] if name in runs else []
            if failed:
                how = _failed_as(failed)
                return mk(verdict, f"{name} {how}", f"{name} ({role}) {how} at t = "
                          f"{min(f['t_end'] for f in failed):.2f} s (in {len(failed)} of {seeds} seeds)")
    if spec.tracking:
        for name in spec.subjects + spec.comparators:
            off = sum(not n[case][name]["tracks"] for n in numbers)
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


def _median(values) -> float:
    """The median of the seeds' values (NaN counted as inf, as in :func:`seed_range`)."""
    v = np.atleast_1d(np.asarray(values, dtype=float)).copy()
    v[np.isnan(v)] = np.inf
    if not v.size:
        return math.nan
    m = float(np.median(np.clip(v, -_BIG, _BIG)))
    return math.inf if m >= _BIG else (-math.inf if m <= -_BIG else m)
