"""What the tuning searches and what it minimizes: the search spaces and the cost.

Part of the procedure of :mod:`flexexo.studies.tuning`, stated before any result:

* **the search spaces** (:data:`SPACES`): every gain of a controller, over a stated range
  around Table 2's value, each with its reason (:class:`Gain`). The sliding-mode surface
  is tuned too, as its triple pole ω (``c = (ω³, 3ω², 3ω)``, Hurwitz for every ω > 0;
  the reproduction reads Table 2 as ω = 50^(1/3)), and λ is one of ISTSMC's gains, over a
  range that holds λ = −1/2, where ISTSMC is STSMC;
* **the cost** (:func:`run_cost`): the mean absolute tracking error of both joints over
  the whole run [deg], plus :data:`TORQUE_WEIGHT` times the total variation of both
  commanded torques per second [N·m/s], clipped at :data:`COST_CAP`; a lost or diverged
  run costs :data:`LOST_BASE` plus up to :data:`LOST_SLOPE` for the part of the horizon it
  did not survive, more than any finished run;
* **the platform's limits**, for a spec that asks for them (``[cost] limit_penalty``): a
  finished run that exceeds any limit of the plausibility check
  (:func:`flexexo.reproduction.plausibility.plausibility`: commanded torque
  :data:`~flexexo.reproduction.assumptions.TORQUE_LIMIT`, motor speed
  :data:`~flexexo.reproduction.plausibility.SPEED_LIMIT`, spring wind-up
  :data:`~flexexo.reproduction.plausibility.WINDUP_LIMIT`) costs :data:`LIMIT_BASE` plus up
  to :data:`LIMIT_SLOPE` for its largest relative excess (:func:`limit_excess`): more than
  any run within the limits, no more than a lost run. The limits are constraints, not
  prices: no weight trades a degree of error against a N·m beyond the drive's peak.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexexo.paper import TABLE2
from flexexo.reproduction.assumptions import TORQUE_LIMIT
from flexexo.reproduction.plausibility import SPEED_LIMIT, WINDUP_LIMIT

__all__ = ["Gain", "SPACES", "TUNING_CASES", "TORQUE_WEIGHT", "COST_CAP", "LOST_BASE",
           "LOST_SLOPE", "LIMIT_BASE", "LIMIT_SLOPE", "LIMITS", "AT_BOUND", "settings_of",
           "run_cost", "limit_excess"]

#: The cases a tuning may run (Case 3 is Case 4's sines with other λ).
TUNING_CASES = ("case1", "case2", "case4")
#: Weight of the torque variation in the cost [deg per N·m/s]: swinging a drive through
#: its whole ±:data:`~flexexo.reproduction.assumptions.TORQUE_LIMIT` range once a second
#: costs as much as one degree of mean tracking error.
TORQUE_WEIGHT = 1.0 / (2.0 * TORQUE_LIMIT)
#: The largest cost of a finished run: its cost is clipped there (a finished run's torque
#: variation has no bound on a rung without a torque limit).
COST_CAP = 1000.0
#: A lost or diverged run costs ``LOST_BASE + LOST_SLOPE·(1 − t_stop/T)``: more than any
#: finished run, and less the longer it kept the arm (which the optimizer can follow).
LOST_BASE = 2.0 * COST_CAP
#: See :data:`LOST_BASE`.
LOST_SLOPE = COST_CAP
#: A finished run beyond the platform's limits costs ``LIMIT_BASE + LIMIT_SLOPE·min(1, x)``,
#: ``x`` its largest relative excess (:func:`limit_excess`): above any run within the limits
#: (at most :data:`COST_CAP`), at most a lost run's least cost (:data:`LOST_BASE`), and less
#: the nearer the limits, which the optimizer can follow back inside them.
LIMIT_BASE = COST_CAP
#: See :data:`LIMIT_BASE`.
LIMIT_SLOPE = LOST_BASE - LIMIT_BASE
#: The platform's limits a run is held to under ``limit_penalty``, those of the plausibility
#: check: ``(what, limit, unit)``.
LIMITS = (("commanded torque", TORQUE_LIMIT, "N·m"), ("motor speed", SPEED_LIMIT, "rad/s"),
          ("spring wind-up", WINDUP_LIMIT, "rad"))
#: An optimum sits at a bound when its gain is within this fraction of the search range
#: (on the gain's own scale, log or linear) of the range's end.
AT_BOUND = 0.01


@dataclass(frozen=True)
class Gain:
    """One dimension of a controller's search space.

    Attributes
    ----------
    name : str
        The gain's name (``"kp1"``, ``"omega"``, ``"lam"``, …).
    low, high : float
        The search range, in ``unit``.
    scale : {"log", "linear"}
        How the unit interval maps onto the range: ``low·(high/low)^u`` or
        ``low + u·(high − low)``.
    table2 : float
        Table 2's value, in ``unit`` (the PID's read per degree, as the reproduction
        reads them; the surface's as its triple pole).
    unit : str
        SI; empty for λ and for the reaching gains k1, k2, whose unit depends on λ
        (Eq. 9: ``k1·|s|^(1+λ)`` is a rate of s [rad/s⁴]).
    reason : str
        Why this range.
    """

    name: str
    low: float
    high: float
    scale: str
    table2: float
    unit: str
    reason: str

    def value(self, u: float) -> float:
        """The gain at ``u`` in [0, 1] of its range.

        Parameters
        ----------
        u : float
            Position in the range, 0 at ``low``, 1 at ``high``.

        Returns
        -------
        float
            In ``unit``.
        """
        if self.scale == "log":
            return float(self.low * (self.high / self.low) ** u)
        return float(self.low + u * (self.high - self.low))

    def position(self, value: float) -> float:
        """Where ``value`` lies in the range: the inverse of :meth:`value`.

        Parameters
        ----------
        value : float
            In ``unit``.

        Returns
        -------
        float
            0 at ``low``, 1 at ``high``.
        """
        if self.scale == "log":
            return float(math.log(value / self.low) / math.log(self.high / self.low))
        return float((value - self.low) / (self.high - self.low))


_DEG = 180.0 / math.pi
_PID_REASON = ("two decades either side of Table 2's gain read per degree, as the "
               "reproduction reads it: Table 2's PID loses the arm on the base rung, so the "
               "range must reach far from it; log-scaled, since a gain's order of magnitude "
               "is what is unknown")
_W2 = TABLE2["istsmc"]["c1"] ** (1.0 / 3.0)


def _pid_gain(name, j, unit):
    t2 = TABLE2["pid"][name[:2]][j] * _DEG
    return Gain(f"{name}", t2 / 100.0, t2 * 100.0, "log", t2, unit, _PID_REASON)


_OMEGA = Gain("omega", _W2 / 10.0, _W2 * 10.0, "log", _W2, "rad/s",
              "the surface's triple pole, a decade either side of the reproduction's reading "
              "of Table 2 (c1 = 50, so c1 over six decades): at the upper end ω·Ts = 0.37, "
              "near what a sampled surface can follow")
_K1 = Gain("k1", 0.4, 4000.0, "log", TABLE2["stsmc"]["k1"], "",
           "two decades either side of Table 2's 40: Table 2's k1, k2 are small beside the "
           "perturbations of ṡ the plant produces, so the range must reach far above them")
_K2 = Gain("k2", 2.0, 20000.0, "log", TABLE2["stsmc"]["k2"], "",
           "two decades either side of Table 2's 200, for the same reason as k1")
_LAM = Gain("lam", -0.5, -0.01, "linear", TABLE2["istsmc"]["lam"], "",
            "the constructor's range [−1/2, 0) up to −0.01, where |s|^(1+λ) is still not "
            "linear; it holds λ = −1/2, where ISTSMC is STSMC")

#: The search space of each controller: its gains, in the order of the optimizer's vector.
SPACES = {
    "pid": tuple(_pid_gain(f"{k}{j + 1}", j, u) for k, u in
                 (("kp", "N·m/rad"), ("ki", "N·m/(rad·s)"), ("kd", "N·m·s/rad")) for j in (0, 1)),
    "stsmc": (_OMEGA, _K1, _K2),
    "istsmc": (_OMEGA, _K1, _K2, _LAM),
}


def settings_of(controller: str, values) -> tuple:
    """The ``Assumptions.gains`` of one point of a space.

    Parameters
    ----------
    controller : {"pid", "stsmc", "istsmc"}
    values : sequence of float
        The value of each gain of ``SPACES[controller]``, in order, in its unit.

    Returns
    -------
    tuple of (str, str, value)
        ``(controller, setting, value)``: the PID's ``kp``, ``ki``, ``kd`` per joint; the
        sliding-mode laws' ``c = (ω³, 3ω², 3ω)``, ``k1``, ``k2`` and ISTSMC's ``lam``.
    """
    v = dict(zip((g.name for g in SPACES[controller]), (float(x) for x in values)))
    if controller == "pid":
        return tuple((controller, k, (v[f"{k}1"], v[f"{k}2"])) for k in ("kp", "ki", "kd"))
    w = v.pop("omega")
    return ((controller, "c", (w**3, 3.0 * w**2, 3.0 * w)),
            *((controller, k, x) for k, x in v.items()))


def run_cost(res, T: float, torque_weight: float = TORQUE_WEIGHT) -> tuple:
    """The cost of one run, and the part of its horizon it survived.

    Parameters
    ----------
    res : SimulationResult
        One run of ``T`` seconds.
    T : float
        Its horizon [s].
    torque_weight : float
        [deg per N·m/s].

    Returns
    -------
    (float, float)
        For a finished run, ``min(E + torque_weight·V, COST_CAP)`` with ``E`` the mean of
        ``|e1| + |e2|`` over the horizon, ``Ts·Σ(|e1| + |e2|)/T`` [deg], and ``V`` the total
        variation of both commanded torques per second, ``Σ|Δτ|/T`` [N·m/s]; and 1. For a
        lost or diverged run, ``LOST_BASE + LOST_SLOPE·(1 − t_stop/T)`` and ``t_stop/T``.
    """
    if not res.ok:
        survived = min(1.0, max(0.0, float(res.stopped_at) / T))
        return LOST_BASE + LOST_SLOPE * (1.0 - survived), survived
    Ts = res.meta["Ts"]
    E = math.degrees(Ts * float(np.abs(res.error).sum()) / T)
    V = float(np.abs(np.diff(res.tau, axis=0)).sum()) / T
    return min(E + torque_weight * V, COST_CAP), 1.0


def limit_excess(res) -> float:
    """How far a finished run goes beyond the platform's limits, relative to them.

    The plausibility check's measures, over the whole run: the largest commanded torque
    ``|τ|`` (before any saturation, as the check reads it), motor speed ``|θ̇|`` and spring
    wind-up ``|θ − q|``, each against its limit of :data:`LIMITS`.

    Parameters
    ----------
    res : SimulationResult
        A finished run.

    Returns
    -------
    float
        ``max(0, max_i(peak_i / limit_i) − 1)``: 0 within every limit, 0.5 for a peak half
        as large again as its limit.
    """
    peaks = (float(np.max(np.abs(res.tau))), float(np.max(np.abs(res.dtheta))),
             float(np.max(np.abs(res.theta - res.q))))
    return max(0.0, max(p / lim for p, (_, lim, _) in zip(peaks, LIMITS)) - 1.0)
