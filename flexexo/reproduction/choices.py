"""Every window, threshold, band, limit and floor the verdicts rest on, in one table.

Each :class:`Choice` names a constant of the code (its value is read from there, never
typed again), what it does, why it has that value, the commit in which it got that value,
and whether it was set or moved after some verdict under it had been seen. A choice set
after verdicts were seen is not wrong for that, but a reader must know: the cells whose
verdict depends on such a move are listed in ``book/data/verdict_revisions.json`` and
marked in the scorecard.

The history was read from the repository: verdicts were first computed in commit
``258e4c3`` (2026-12-13); choices that arrived in that same commit cannot be shown, from
the history alone, to have been fixed before the verdicts were seen.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from flexexo.reproduction import assumptions, cases, plausibility, rules, scenarios
from flexexo.sim import loss

__all__ = ["Choice", "CHOICES", "FIRST_VERDICTS", "SAME_COMMIT", "choices_table"]

#: The commit that first computed verdicts.
FIRST_VERDICTS = "258e4c3"
#: What ``moved`` says of a choice that arrived with the first verdicts.
SAME_COMMIT = ("set in the commit that first computed verdicts; whether before or after they "
               "were seen cannot be checked")
_AFTER_FIRST = "set after the first verdicts were seen (98941bb, the ladder); unchanged since"
_THIS_REVISION = "set after the ladder's verdicts were seen, in the revision of this table"


@dataclass(frozen=True)
class Choice:
    """One number the verdicts rest on.

    Attributes
    ----------
    name : str
        Where it lives in the code, e.g. ``"flexexo.reproduction.cases.RMSE_WINDOW"``.
    value : object
        Its value, read from the code.
    unit : str
    kind : {"window", "band", "floor", "limit", "platform"}
    what : str
        What it decides.
    reason : str
        Why it has this value.
    fixed_in : str
        The commit in which it got this value.
    moved : str
        Empty if it was fixed before any verdict under it was seen; else when
        and how it was set or moved.
    """

    name: str
    value: object
    unit: str
    kind: str
    what: str
    reason: str
    fixed_in: str
    moved: str = ""


_R, _P, _C = "flexexo.reproduction.cases.", "flexexo.reproduction.plausibility.", "flexexo.reproduction.rules."
_S, _A, _L = "flexexo.reproduction.scenarios.", "flexexo.reproduction.assumptions.", "flexexo.sim.loss."
_CRIT = loss.DEFAULT_LOSS

#: The table, by kind.
CHOICES = (
    # Windows
    Choice(_R + "T_STEP", cases.T_STEP, "s", "window", "Case 1's horizon",
           "long enough for the slowest tracking time the paper reports (0.7 s) many times over",
           FIRST_VERDICTS, SAME_COMMIT),
    Choice(_R + "T_FAULT", cases.T_FAULT, "s", "window", "Case 2's horizon",
           "the fault at 5.9 s and six seconds after it for the recovery", FIRST_VERDICTS, SAME_COMMIT),
    Choice(_R + "T_SINE", cases.T_SINE, "s", "window", "horizon of Cases 3, 4 and the sweep",
           "the time axis of Figures 5–7", FIRST_VERDICTS, SAME_COMMIT),
    Choice(_R + "TS_SWEEP", cases.TS_SWEEP, "s", "window",
           "the sample times of the sampling sweep (contribution 3)",
           "from a tenth of Table 1's sample time to twice it",
           FIRST_VERDICTS, SAME_COMMIT),
    Choice(_R + "RMSE_WINDOW", cases.RMSE_WINDOW, "s", "window",
           "Case 4's RMS errors and the reversals they are read at",
           "after the start-up, in which every law catches up with a reference that already moves; "
           "over 0–20 s instead, the gaps of “ISTSMC tracks with a smaller error than STSMC”, as "
           "first designed, were below 5 %",
           FIRST_VERDICTS, SAME_COMMIT),
    Choice(_R + "STEADY", cases.STEADY, "s", "window", "Case 4's steady-state error",
           "the second half of the run", FIRST_VERDICTS, SAME_COMMIT),
    Choice(_R + "CASE3_WINDOW", cases.CASE3_WINDOW, "s", "window",
           "Case 3's chattering and RMS error", "after the start-up transient", FIRST_VERDICTS,
           SAME_COMMIT),
    Choice(_R + "SAMPLING_FROM", cases.SAMPLING_FROM, "s", "window",
           "where the sampling sweep's RMS error starts", "after the start-up transient",
           FIRST_VERDICTS, SAME_COMMIT),
    Choice(_R + "REVERSAL_FROM", cases.REVERSAL_FROM, "s", "window",
           "where Case 4's largest error is looked for",
           "after 2 s the largest error was the tail of the start-up transient, not a reversal's",
           "98941bb", "moved from 2 s to 5 s after the first ladder run was seen"),
    Choice(_R + "REVERSAL_WINDOW", cases.REVERSAL_WINDOW, "s", "window",
           "how near a reversal the largest error must lie", "a quarter of the time between a "
           "reversal and the next zero crossing of the reference's rate is about 1.6 s; half a "
           "second is well inside it", FIRST_VERDICTS, SAME_COMMIT),
    Choice(_R + "PEAK_BAND", cases.PEAK_BAND, "", "window",
           "samples within this fraction of the largest |e1| all count as the largest",
           "on a plateau, which sample is largest is a matter of rounding", "90bff99",
           "set after a change in the last bits of sine and cosine flipped a verdict"),
    Choice(_R + "FLAT_TOP_BAND", cases.FLAT_TOP_BAND, "", "window",
           "a joint is at its extreme within this fraction of its amplitude (the flat top)",
           "1 % of the amplitude: above one encoder count on both joints, and a plateau a reader "
           "of Figures 6a and 7a could see", "028750b"),
    Choice(_R + "FLAT_TOP_WINDOW", cases.FLAT_TOP_WINDOW, "s", "window",
           "how far from each reversal the joint's extreme (its flat top) is looked for",
           "a second either side: the joints lag the sines by far less, and the next reversal "
           "is 2π s away", "028750b"),
    Choice("flexexo.analysis.metrics.reversal_errors(half_width)", 0.25, "s", "window",
           "the window around each reversal in which the reversal error is read",
           "a quarter of a second either side of the reference's turning point", "1ab1703", ""),
    # Bands
    Choice(_C + "NUMBER_BAND", rules.NUMBER_BAND, "×", "band",
           "a stated number is reproduced within this factor either way",
           "the paper's numbers are read off its figures", "98941bb",
           "tightened after the first verdicts were seen: the first study's band was [0.5, 1.5]"),
    Choice(_C + "PARTLY_BAND", rules.PARTLY_BAND, "×", "band",
           "... and partly within this one", "the same order of size", "98941bb",
           "set after the first verdicts were seen; 'partly' first meant 'the direction holds'"),
    Choice(_C + "ZERO_REPRODUCED", rules.ZERO_REPRODUCED, "%", "band",
           "'no overshoot' holds up to this overshoot", "a percent of the step: invisible on the "
           "paper's figures", FIRST_VERDICTS, SAME_COMMIT),
    Choice(_C + "ZERO_PARTLY", rules.ZERO_PARTLY, "%", "band", "... and partly up to this one",
           "a small overshoot, a fraction of the PID's 11 %", "98941bb", _AFTER_FIRST),
    Choice(_C + "MIN_EFFECT", rules.MIN_EFFECT, "", "band",
           "an ordering's median difference must exceed this fraction of the quantities' size",
           "a difference of a few per cent could not be read off the paper's figures", "98941bb",
           _AFTER_FIRST),
    Choice(_C + "SPREAD", rules.SPREAD, "%", "band",
           "the percentiles of the seeds' values a rule judges",
           "a verdict must hold for nearly every seed, not for their mean", "bd91468",
           _THIS_REVISION),
    Choice("flexexo.reproduction.assumptions.Assumptions.track_band", assumptions.Assumptions().track_band, "",
           "band", "'tracks': the error stays within this fraction of the amplitude",
           "the usual 5 % settling band", FIRST_VERDICTS, SAME_COMMIT),
    # Floors
    Choice(_C + "ANGLE_FLOOR", rules.ANGLE_FLOOR, "°", "floor",
           "the smallest angle difference an ordering can rest on",
           "one count of the joint encoder (4096 per revolution)", "bd91468", _THIS_REVISION),
    Choice(_C + "TIME_FLOOR", rules.TIME_FLOOR, "s", "floor",
           "the smallest time difference an ordering can rest on", "one sample time (Table 1)",
           "bd91468", _THIS_REVISION),
    Choice(_C + "TORQUE_RESOLUTION", rules.TORQUE_RESOLUTION, "N·m", "floor",
           "one step of the torque command; per sample time, the floor of torque-variation "
           "orderings", "a 12-bit command over the assumed drive's ±30 N·m", "bd91468",
           _THIS_REVISION),
    # Limits
    Choice(_L + "LossCriterion.joint_range", _CRIT.joint_range, "rad", "limit",
           "a joint beyond it has lost the arm", "no arm in the exoskeleton turns over",
           "d11d32e", _THIS_REVISION),
    Choice(_L + "LossCriterion.error_limit", _CRIT.error_limit, "rad", "limit",
           "an error above it ...", "almost three times the larger reference amplitude",
           "d11d32e", _THIS_REVISION),
    Choice(_L + "LossCriterion.error_time", _CRIT.error_time, "s", "limit",
           "... held this long has lost the arm", "fifty samples: not a transient", "d11d32e",
           _THIS_REVISION),
    Choice(_L + "LossCriterion.torque_time", _CRIT.torque_time, "s", "limit",
           "a torque pinned at the drive's limit this long has lost the arm",
           "a drive gives its peak only briefly", "d11d32e", _THIS_REVISION),
    Choice(_P + "WINDUP_LIMIT", plausibility.WINDUP_LIMIT, "rad", "limit",
           "plausibility: the largest credible spring wind-up", "half a turn", "98941bb",
           _AFTER_FIRST),
    Choice(_P + "SPEED_LIMIT", round(plausibility.SPEED_LIMIT, 4), "rad/s", "limit",
           "plausibility: the largest motor speed at the reducer output",
           "8000 rpm no-load behind the assumed 30:1 reducer", "98941bb", _AFTER_FIRST),
    Choice(_A + "TORQUE_LIMIT", assumptions.TORQUE_LIMIT, "N·m", "limit",
           "the drive's peak torque: simulated from '+ sensing' on, and a plausibility criterion",
           "about 2.4 times the torque that holds the arm horizontal", "98941bb",
           _AFTER_FIRST + "; a plausibility criterion since this revision"),
    Choice(_R + "TRACKS_FRACTION", cases.TRACKS_FRACTION, "", "limit",
           "'tracks Case 4': RMS error below this fraction of each amplitude (plausibility, and "
           "the premise of Case 4's comparisons)", "an error of a tenth of the motion is no "
           "longer tracking it", "98941bb", _AFTER_FIRST),
    # Platform
    Choice(_A + "JOINT_COUNTS", assumptions.JOINT_COUNTS, "counts/rev", "platform",
           "the joint encoders", "1024 lines in quadrature", FIRST_VERDICTS, SAME_COMMIT),
    Choice(_A + "MOTOR_COUNTS", assumptions.MOTOR_COUNTS, "counts/rev", "platform",
           "the motor encoders at the reducer output", "500 lines in quadrature behind 30:1",
           FIRST_VERDICTS, SAME_COMMIT),
    Choice(_A + "PLATFORM_FRICTION", assumptions.PLATFORM_FRICTION, "", "platform",
           "motor friction unknown to the controllers", "a small planetary gearhead's no-load "
           "friction", FIRST_VERDICTS, SAME_COMMIT),
    Choice(_A + "PARAMETRIC_ERROR", assumptions.PARAMETRIC_ERROR, "", "platform",
           "the plant against Table 1 in '+ parametric error'",
           "a strapped-in limb adds mass; a spring's rate has a tolerance of about 10 %",
           "98941bb", _AFTER_FIRST),
    Choice(_A + "N_SEEDS", assumptions.N_SEEDS, "", "platform", "seeds per stochastic column",
           "enough for a 5–95 % range that rests on more than the two extreme seeds",
           "108a6a0", "5 until the ladder's verdicts were seen; 20 in this revision"),
    Choice(_S + "START_TOLERANCE", round(math.degrees(scenarios.START_TOLERANCE), 6), "°",
           "platform", "each stochastic seed's start within this of the reference's",
           "an arm set at its start by hand settles within about a degree", "108a6a0",
           _THIS_REVISION),
    Choice(_S + "AS_DESIGNED.spring", scenarios.AS_DESIGNED.spring, "", "platform",
           "Table 1's '2 N.m' read per degree on the ladder",
           "the first candidate of BASE_CANDIDATES that passes every plausibility criterion",
           "5977529", "moved from per radian after the ladder's verdicts were seen, "
           "by a procedure stated first"),
    Choice(_S + "SENSING_RATE", scenarios.SENSING_RATE, "", "platform",
           "the rate estimator of '+ sensing'",
           "the candidate with the smallest worst-channel RMS rate error on the base's Case 4 "
           "angles, quantized by the encoders", "5977529",
           "recomputed by its stated criterion on the new base (it was the filtered difference "
           "with Tf = 2 Ts on the old one)"),
)


def choices_table(kinds=("window", "band", "floor", "limit", "platform")) -> str:
    """Markdown: every choice of :data:`CHOICES` of the given kinds, one row each.

    Parameters
    ----------
    kinds : tuple of str

    Returns
    -------
    str
        Columns: choice, value, what it decides, why, fixed in, set or moved
        after verdicts were seen.
    """
    def cell(x):
        return str(x).replace("|", "\\|").replace("\n", " ")

    short = {SAME_COMMIT: "cannot be checked (set with the first verdicts)",
             _AFTER_FIRST: "yes: set after the first verdicts",
             _THIS_REVISION: "yes: set after the ladder's verdicts"}

    def moved(c):
        if not c.moved:
            return "no"
        return short.get(c.moved, "yes: " + c.moved)

    head = ("| choice | value | what it decides | why | fixed in | set or moved after verdicts "
            "were seen? |\n|---|---|---|---|---|---|\n")
    rows = [f"| `{c.name.split('.')[-1] if '(' not in c.name else c.name}` | "
            f"{cell(c.value)}{' ' + c.unit if c.unit else ''} | {cell(c.what)} | {cell(c.reason)} "
            f"| {c.fixed_in} | {cell(moved(c))} |"
            for c in CHOICES if c.kind in kinds]
    return head + "\n".join(rows)
