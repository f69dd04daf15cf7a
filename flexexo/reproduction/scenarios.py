"""The reproduction's scenarios: hypotheses about the platform, stated before any verdict.

The paper leaves open what its controllers did not know. Each field of
:class:`~flexexo.reproduction.assumptions.Assumptions` is one such choice; a
scenario is one named :class:`~flexexo.reproduction.assumptions.Assumptions`. The scenarios come in three kinds:

* the **ladder** (``LADDER``): rungs that add, one at a time, what the
  paper's controller does not know, from the conditions its law is derived
  under ("as designed") to a digital twin with the platform's sensors,
  friction, distributed link mass and parametric error;
* the **case readings** (``READINGS``): the choices each case leaves
  unstated (Case 2's disturbance and reference, Case 3's reference, Case 1's
  step), each changed alone from "as designed";
* the **sensitivity** columns (``SENSITIVITY``): other readings of the
  paper's tables, each changed alone from "as designed".

History, kept in the open: the first version of this study had one
baseline (now the column ``FIRST_BASELINE``, shown last) and one-change
alternatives around it. After its verdicts were seen, a review found that
the baseline could not have produced the paper's results at all (a
point-mass controller model on a distributed-mass arm leaves joint 1 about
54° off), so it said nothing about the paper's claims; the ladder replaced it.
The ladder's rungs were fixed before any verdict under them was computed.

A second revision, after the ladder's verdicts were seen: its base, the
printed model with the springs read as 2 N·m/rad, failed the project's own
plausibility check (the springs wind up 6.2 rad, almost a full turn, to hold
the arm against gravity, where the check allows half a turn). The base is now chosen by a procedure stated first
(:data:`BASE_CANDIDATES`): the candidates in the order of how much of the
paper's text they contradict, the first that passes every plausibility
criterion. Read per degree, like Table 2's PID gains, the springs hold the arm
with 0.11 rad of wind-up, and nothing printed is contradicted; the horizontal
plane, which had already been seen to reproduce "ISTSMC overcomes the disturbance within
0.1 s", contradicts the printed G(q) and comes last. The old base stays as the column
``spring-radian``, greyed with what it fails, and its ladder's verdicts are
kept in ``book/data``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from flexexo.reproduction._keyed import lookup
from flexexo.reproduction.assumptions import (JOINT_COUNTS, MOTOR_COUNTS, PARAMETRIC_ERROR,
                                              PLATFORM_FRICTION, TORQUE_LIMIT, Assumptions)
from flexexo.control.differentiators import FilteredDifference, LevantDifferentiator
from flexexo.sim.references import Constant, Reference, Sine, Step
from flexexo.control.sensors import Sensor

__all__ = ["Scenario", "LADDER", "READINGS", "SENSITIVITY", "FIRST_BASELINE",
           "SCENARIOS", "AS_DESIGNED", "AS_PRINTED", "BASE_CANDIDATES", "SENSING_AS_REVISED",
           "FRICTION_AS_REVISED", "scenario", "sine_reference", "step_reference",
           "RATE_CANDIDATES", "SENSING_RATE", "START_TOLERANCE"]

#: How far from the reference's start each joint of a stochastic scenario starts [rad]:
#: uniform in ±1°, drawn from the seed. The arm is set at its start pose (0° in Case 4,
#: "the initial angle of the two joints before the start of the experiment was 0 degrees")
#: by hand or by a motion that settles within about a degree, as repeated runs on a
#: platform would; with the encoders' random zero, a seed varies both.
START_TOLERANCE = math.radians(1.0)

_ENCODERS = (JOINT_COUNTS, JOINT_COUNTS, MOTOR_COUNTS, MOTOR_COUNTS)

#: Rate estimators a real implementation of the paper's controller could use
#: on its encoders. Levant's differentiators take the published gains with
#: L, per channel (q1, q2, θ1, θ2), twice the largest ``|f''|`` (order 1) or
#: ``|f'''|`` (order 2) of the "as designed" Case 4 ISTSMC run (checked by a
#: test). The sensing rung uses :data:`SENSING_RATE`, the candidate whose
#: largest per-channel RMS rate error on that run's own angles, sampled and
#: quantized by the platform's encoders, is smallest (computed in the
#: assumptions chapter and checked by a test): a criterion that looks at the
#: estimator alone, not at any verdict.
RATE_CANDIDATES = {
    "backward difference": FilteredDifference(Tf=0.0),
    "filtered difference (Tf = Ts)": FilteredDifference(Tf=0.01),
    "filtered difference (Tf = 2 Ts)": FilteredDifference(Tf=0.02),
    "Levant, order 1": LevantDifferentiator(order=1, L=(0.8, 1.0, 0.85, 1.05)),
    "Levant, order 2": LevantDifferentiator(order=2, L=(4.0, 5.1, 29.0, 8.6)),
}
#: The key of :data:`RATE_CANDIDATES` that the sensing rung uses.
SENSING_RATE = "Levant, order 2"


@dataclass(frozen=True)
class Scenario:
    """A column of the verdict matrix.

    Attributes
    ----------
    key : str
        Short identifier (file names, JSON).
    label : str
        Column heading.
    kind : {"rung", "reading", "sensitivity", "history", "tuned"}
        ``"tuned"``: a rung with tuned gains, built by ``flexexo.studies.tuning.verdicts``,
        never one of :data:`SCENARIOS`.
    assumptions : Assumptions
    change : str
        What this column changes from the one it builds on.
    reason : str
        Why it is a plausible reading of the paper or the platform.
    base : str or None
        Key of the column it changes; None for the first rung.
    """

    key: str
    label: str
    kind: str
    assumptions: Assumptions
    change: str
    reason: str
    base: str | None = None


#: The literal reading of Table 1 with the printed model: the springs at 2 N·m/rad in a
#: vertical plane. It fails the plausibility check (the springs wind up 6.2 rad, almost a
#: full turn, just to hold the arm, where the check allows half a turn), so it is not the
#: ladder's base; it stays as a column.
AS_PRINTED = Assumptions()

#: The candidates for the ladder's base, in the order of how much of the paper's text each
#: contradicts. Their order and what each contradicts were fixed before the base was
#: chosen, but not before every verdict under them had been seen: the first was the old
#: base, and the third had been seen to reproduce C2-ISTSMC. The order is the text's. The
#: base is the first that passes every plausibility criterion
#: (:func:`flexexo.reproduction.plausibility.plausibility`); a test checks that each candidate before it
#: fails one. ``(key, assumptions, what it contradicts)``.
BASE_CANDIDATES = (
    ("as printed", AS_PRINTED,
     "nothing printed: Table 1's '2 N.m' read as 2 N·m/rad, the printed G(q) with g"),
    ("spring per degree", AS_PRINTED.replace(spring="per_degree"),
     "nothing printed: Table 1's '2 N.m' names no angle, read per degree as the reproduction "
     "reads Table 2's PID gains, which also name none"),
    ("horizontal plane", AS_PRINTED.replace(plane="horizontal"),
     "the printed G(q), which has g and cos q1: gravity acts in the plane of motion"),
)

#: The first rung: the conditions the control law is derived under, on the first
#: candidate of :data:`BASE_CANDIDATES` that passes the plausibility check.
AS_DESIGNED = BASE_CANDIDATES[1][1]

_SENSING = AS_DESIGNED.replace(
    sensor=Sensor(counts_per_rev=_ENCODERS, velocity=RATE_CANDIDATES[SENSING_RATE],
                  zero_offset=True),
    tau_max=TORQUE_LIMIT, start_tolerance=START_TOLERANCE)
_FRICTION = _SENSING.replace(friction=PLATFORM_FRICTION)
_DISTRIBUTED = _FRICTION.replace(plant_links="rigid_body")
_PARAMETRIC = _DISTRIBUTED.replace(plant_factors=PARAMETRIC_ERROR)

#: The sensing and friction rungs as they were when the integration with friction was
#: revised (the springs per radian, rates by the filtered difference with Tf = 2 Ts, every run
#: at its start): the benchmark and the tests of that revision, and of the exported C's
#: replay through Case 2's fault, run on them, where the sliding-mode loops stay finite; on the
#: ladder's present base the same rungs diverge within seconds.
SENSING_AS_REVISED = AS_PRINTED.replace(
    sensor=Sensor(counts_per_rev=_ENCODERS, velocity=RATE_CANDIDATES["filtered difference (Tf = 2 Ts)"],
                  zero_offset=True),
    tau_max=TORQUE_LIMIT)
#: :data:`SENSING_AS_REVISED` with the platform's motor friction: the friction rung on which the
#: integration with friction was revised (``benchmarks/bench_friction.py``).
FRICTION_AS_REVISED = SENSING_AS_REVISED.replace(friction=PLATFORM_FRICTION)

#: The first study's baseline, exactly as it was run, except that its Case 1
#: step is now applied (the first version started every run on its target).
FIRST_BASELINE_ASSUMPTIONS = Assumptions(
    plant_links="rigid_body", model_links="point_mass", friction=PLATFORM_FRICTION,
    sensor=Sensor(counts_per_rev=_ENCODERS, velocity="difference"))

#: The ladder's rungs, in order.
LADDER = (
    Scenario("designed", "as designed", "rung", AS_DESIGNED,
             "the printed point-mass model as plant and as controller model, its springs at "
             "2 N·m per degree (114.6 N·m/rad); exact angles and rates; no friction; no torque "
             "limit",
             "the conditions Eqs. (4)–(9) are derived under, on the first reading of Table 1 "
             "that describes a plausible platform (see BASE_CANDIDATES): Table 1 prints the "
             "spring rate as '2 N.m', a unit without an angle, and read per radian the springs "
             "wind up almost a full turn to hold the arm; a claim that fails here fails with the "
             "reproduction's surface (triple pole at −c1^(1/3)), its |s|^½ for Eq. (8) and "
             "explicit Euler sampling, each named in its own column"),
    Scenario("sensing", "+ sensing", "rung", _SENSING,
             f"the platform's quadrature encoders ({JOINT_COUNTS:.0f} counts per joint revolution, "
             f"{MOTOR_COUNTS:.0f} per motor-side revolution), each zeroed at a random fraction "
             f"of a count; rates by {SENSING_RATE}; drive limit {TORQUE_LIMIT:g} N·m; each run "
             f"starts within ±{math.degrees(START_TOLERANCE):g}° of its start pose",
             "Section 4: 'Each motor has a quadrature encoder on the bottom and joint side'; "
             "no tachometer is named, so rates must be estimated; the random zero and start "
             "make seeds differ as runs on a real platform would", "designed"),
    Scenario("friction", "+ friction", "rung", _FRICTION,
             "Coulomb, Stribeck and viscous motor friction unknown to the controllers",
             "the abstract names nonlinear friction as the problem the controller addresses",
             "sensing"),
    Scenario("distributed", "+ distributed mass", "rung", _DISTRIBUTED,
             "the simulated links carry Table 1's inertias (centre of mass at mid-link); "
             "the controllers keep the printed point-mass model",
             "Table 1 lists link inertias that the printed M(q), G(q) ignore", "friction"),
    Scenario("parametric", "+ parametric error", "rung", _PARAMETRIC,
             "plant masses +10 %, spring rates −10 % against Table 1",
             "a strapped-in limb adds mass; a torsion spring's rate has a tolerance of about ±10 %",
             "distributed"),
)

#: The case readings, each one change from "as designed".
READINGS = (
    Scenario("c1-step10", "Case 1: 10° step", "reading", AS_DESIGNED.replace(step_deg=10.0),
             "Case 1's step is 10° instead of 20°",
             "the paper does not give the step's height; 20° is Case 4's joint-2 amplitude, "
             "10° a smaller step of the same kind", "designed"),
    Scenario("c1-smooth", "Case 1: smoothed step", "reading", AS_DESIGNED.replace(step_rise=0.2),
             "Case 1's step rises over 0.2 s (a degree-9 polynomial) instead of at once",
             "a sliding-mode law needs q_r⁽⁴⁾; an ideal step has none, so an implementation "
             "may have smoothed it", "designed"),
    Scenario("c2-additive", "Case 2: additive step", "reading",
             AS_DESIGNED.replace(case2_disturbance="additive"),
             "the disturbance is an additive motor-2 torque step of half the torque commanded "
             "at 5.9 s, instead of a 1.5 gain on the delivered torque",
             "'the torque output is suddenly increased by 50 %' reads either way", "designed"),
    Scenario("c2-step", "Case 2: step reference", "reading",
             AS_DESIGNED.replace(case2_reference="step"),
             "Case 2 runs on Case 1's step instead of Case 4's sines",
             "Figure 3's reference is not described in the text", "designed"),
    Scenario("c3-step", "Case 3: step reference", "reading",
             AS_DESIGNED.replace(case3_reference="step"),
             "Case 3 runs on Case 1's step instead of Case 4's sines",
             "Figure 5's reference is not described in the text", "designed"),
)

#: Other readings of the paper's tables, each one change from "as designed".
SENSITIVITY = (
    Scenario("spring-radian", "spring 2 N·m/rad", "sensitivity", AS_PRINTED,
             "Table 1's spring rate read as 2 N·m/rad instead of 2 N·m per degree",
             "the literal reading, and the ladder's base until it was found to fail the "
             "plausibility check: the springs wind up almost a full turn to hold the arm", "designed"),
    Scenario("horizontal", "horizontal plane", "sensitivity", AS_DESIGNED.replace(plane="horizontal"),
             "g = 0: the arm moves in a horizontal plane",
             "the third candidate for the base (it contradicts the printed G(q)); with the "
             "springs per radian it was the only reading whose springs hold the arm", "designed"),
    Scenario("pid-radian", "PID gains per radian", "sensitivity",
             AS_DESIGNED.replace(pid_units="radian"),
             "Table 2's PID gains read per radian instead of per degree",
             "Table 2 gives no units", "designed"),
    Scenario("literal-surface", "literal surface", "sensitivity",
             AS_DESIGNED.replace(surface="literal"),
             "c1 = 50, c2 = c3 = 1 as printed",
             "Table 2 as printed (an unstable surface, see the errata)", "designed"),
    Scenario("fast-surface", "faster surface", "sensitivity",
             AS_DESIGNED.replace(surface="fast_triple_pole"),
             "the surface's triple pole at −21 rad/s instead of −c1^(1/3) = −3.7 rad/s: the surface "
             "alone brings an error within 5 % in the paper's 0.3 s",
             "an attribution, not a reading of Table 2: whether the tracking times are set by "
             "the surface the reproduction had to choose, or by the reaching law", "designed"),
    Scenario("band2", "2 % tracking band", "sensitivity", AS_DESIGNED.replace(track_band=0.02),
             "'tracks' read as within 2 % instead of 5 % of the amplitude",
             "the paper does not define when a signal is tracked", "designed"),
    Scenario("implicit", "implicit discretization", "sensitivity",
             AS_DESIGNED.replace(discretization="implicit"),
             "both sliding-mode controllers sample their law implicitly (the implicit "
             "super-twisting discretization of Brogliato, Polyakov and Efimov for STSMC, "
             "implicit Euler of Eq. (9) for ISTSMC) instead of by explicit Euler, each read as "
             "a nominal prediction: the law is evaluated at the next s that the controllers' "
             "model predicts without perturbation",
             "the paper does not say how its laws were discretized beyond Ts; explicit Euler "
             "chatters at the sampling period, implicit laws do not. Hypothesis, stated before "
             "this column's verdicts were computed: the claims that compare chattering or "
             "sampling (“ISTSMC's torque vibrates less than STSMC's”, “The nonsmooth term "
             "reduces the impact of the sampling time”, “A larger λ gives more chattering”) and "
             "the small error differences between the two laws (“ISTSMC tracks with a smaller "
             "error than STSMC”, “ISTSMC's error at the reversals is 40 % below STSMC's (joint "
             "1)”) measure explicit Euler's "
             "discretization, and move towards inconclusive or not reproduced here; the PID "
             "rows, Case 1 and the tracking, torque and reversal-position rows of Case 4 stay; "
             "in Case 2 the fault is a persistent perturbation φ, of which the implicit law "
             "keeps Ts·φ on the surface, so recovery is slower and its rows stay not reproduced",
             "designed"),
)

#: The first study's baseline, kept as the last column.
FIRST_BASELINE = Scenario(
    "first-baseline", "first baseline (superseded)", "history", FIRST_BASELINE_ASSUMPTIONS,
    "distributed-mass arm, point-mass controllers, encoders with backward differences, "
    "friction, no torque limit",
    "the first study's single baseline, replaced after review because it could not have "
    "produced the paper's results; kept to show its verdicts", None)

#: Every column of the verdict matrix, in order.
SCENARIOS = LADDER + READINGS + SENSITIVITY + (FIRST_BASELINE,)


def scenario(key: str) -> Scenario:
    """The scenario with this key.

    Parameters
    ----------
    key : str
        A key of one of :data:`SCENARIOS` (``Scenario.key``).

    Returns
    -------
    Scenario

    Raises
    ------
    ValueError
        If no scenario has this key.
    """
    return lookup(SCENARIOS, "key", key, "key")


def sine_reference() -> Reference:
    """Case 4: q_r1 = −15·sin(0.5 t)°, q_r2 = 20·sin(0.5 t)°.

    Returns
    -------
    Reference
        Two :class:`~flexexo.sim.references.Sine` signals, amplitudes in rad,
        ω = 0.5 rad/s, no phase or offset.
    """
    return Reference(Sine(math.radians(-15.0), 0.5), Sine(math.radians(20.0), 0.5))


def step_reference(a: Assumptions) -> Reference:
    """Case 1: joint 2 steps by ``a.step_deg`` at t = 0 (from rest at 0); joint 1 holds 0.

    Parameters
    ----------
    a : Assumptions
        Gives the step's height ``step_deg`` [deg] and rise time
        ``step_rise`` [s] (0: an ideal step).

    Returns
    -------
    Reference
        A :class:`~flexexo.sim.references.Constant` 0 on joint 1 and a
        :class:`~flexexo.sim.references.Step` of ``radians(a.step_deg)`` at
        t0 = 0 on joint 2.
    """
    return Reference(Constant(0.0), Step(math.radians(a.step_deg), t0=0.0, rise=a.step_rise))
