"""The verdict rules: how the seeds' measured values decide a verdict.

The rules (:data:`RULES`) judge the spread of the seeds, not their mean: a
rule's verdict holds for the range from the 5th to the 95th percentile of the
seeds' values (:data:`SPREAD`), a range that straddles a band's edge is
inconclusive, and an ordering must also exceed an absolute floor stated per
measure (:data:`FLOORS`: one encoder count, one sample time, one step of the
drive's torque command), in single-seed columns too. The claims they judge,
and the rules common to all (:data:`COMMON_RULES`), are applied by
:func:`flexexo.reproduction.claims.judge`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Verdict", "RULES", "COMMON_RULES", "VERDICTS", "VERDICT_LABELS", "NUMBER_BAND",
           "PARTLY_BAND", "ZERO_REPRODUCED", "ZERO_PARTLY", "MIN_EFFECT", "SPREAD", "FLOORS",
           "ANGLE_FLOOR", "TIME_FLOOR", "TORQUE_RESOLUTION", "seed_range", "judge_number",
           "judge_at_most", "judge_zero", "judge_order", "judge_event", "fmt"]

#: Verdicts, best first.
VERDICTS = ("reproduced", "partly", "inconclusive", "not reproduced", "not testable")
#: How each verdict is shown in tables ("see row": an abstract row resting on a case row):
#: a symbol of its own, then the verdict. The book marks and colours every table cell that
#: starts with one of these (``book/_ext/verdict_cells.py``), so each symbol must be distinct.
VERDICT_LABELS = {"reproduced": "✔ reproduced", "partly": "◐ partly",
                  "inconclusive": "? inconclusive", "not reproduced": "✘ not reproduced",
                  "not testable": "⊘ not testable", "see row": "↑ see row"}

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
#: encoder (4096 counts per revolution, ``flexexo.reproduction.assumptions.JOINT_COUNTS``); the platform
#: could not have shown a smaller one.
ANGLE_FLOOR = 360.0 / 4096.0
#: The smallest time difference an ordering can rest on [s]: one sample time of Table 1.
TIME_FLOOR = 0.01
#: The drive's torque resolution [N·m]: a 12-bit command over the assumed drive's
#: ±30 N·m (``flexexo.reproduction.assumptions.TORQUE_LIMIT``). A difference of torque variation below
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
class Verdict:
    """A claim judged under one scenario.

    Attributes
    ----------
    claim : str
        Id of the :class:`~flexexo.reproduction.claims.ClaimSpec`.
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



def _finite_or_none(x):
    return None if x is None or not math.isfinite(x) else float(x)


def _median(values) -> float:
    """The median of the seeds' values (NaN counted as inf, as in :func:`seed_range`)."""
    v = np.atleast_1d(np.asarray(values, dtype=float)).copy()
    v[np.isnan(v)] = np.inf
    if not v.size:
        return math.nan
    m = float(np.median(np.clip(v, -_BIG, _BIG)))
    return math.inf if m >= _BIG else (-math.inf if m <= -_BIG else m)
