"""When a run has lost the arm: a physical criterion, beside the numerical bounds.

The simulator's ``bounds`` (50 rad, 500 rad/s) catch numerics: a state that
goes non-finite or runs away. An arm is lost long before that. A run whose
joint has turned past its range, whose tracking error stays far beyond any
motion the task asks for, or whose drive stays pinned at its torque limit has
not done what a run is for, whatever its numbers. :class:`LossCriterion`
states when, with its reasons; :func:`first_loss` finds the first sample at
which a run is lost, and :func:`loss_measures` gives the quantities the
criterion reads, so that a table can show how near a finished run came.

The limits were fixed, with their reasons, before any verdict under them was
computed (after the verdicts of a ladder without them had been seen):

* **joint range** ±π rad: an upper-limb joint (shoulder flexion, elbow)
  moves through well under a half-turn either way from its zero; a link past
  ±π has turned over, which no arm strapped into the exoskeleton allows. It
  is the most lenient range any reading of the platform could have.
* **tracking error** above 1 rad (57°) for 0.5 s: the paper's
  references move by 15° and 20°; an error of almost three times the larger
  amplitude, held for half a second (fifty samples at Ts = 0.01 s), is an
  arm that does not follow its reference, not a transient.
* **drive pinned at its limit** for 1 s: a commanded torque at or
  beyond the drive's limit on one joint, without a break, for a second. A
  DC drive gives its peak torque only briefly, and a loop held in saturation
  that long has lost its authority over the arm. Without a torque limit this
  part never applies.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["LossCriterion", "Loss", "first_loss", "loss_measures", "DEFAULT_LOSS"]


def _limit(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name}: expected a positive number, got {value!r}")
    value = float(value)
    if not value > 0.0 or math.isnan(value):
        raise ValueError(f"{name}: expected a positive number, got {value!r}")
    return value


@dataclass(frozen=True)
class LossCriterion:
    """When a run has lost the arm (see the module's text for the reasons).

    Attributes
    ----------
    joint_range : float
        A joint angle beyond ``±joint_range`` [rad] loses the arm at once.
    error_limit : float
        A tracking error ``|q_r − q|`` above this [rad] on either joint ...
    error_time : float
        ... held this long without a break [s] loses the arm (measured
        between sample times: the 51st sample of an unbroken stretch at
        Ts = 0.01 s).
    torque_time : float
        A commanded torque at or beyond the drive limit on either joint held
        this long without a break [s] loses the arm; never without a limit.
    """

    joint_range: float = math.pi
    error_limit: float = 1.0
    error_time: float = 0.5
    torque_time: float = 1.0

    def __post_init__(self):
        for name in ("joint_range", "error_limit", "error_time", "torque_time"):
            object.__setattr__(self, name, _limit(getattr(self, name), name))

    def describe(self) -> dict:
        """The limits as a plain dict (for a run's ``meta``).

        Returns
        -------
        dict
            ``{field name: value}``.
        """
        return asdict(self)


#: The criterion :func:`flexexo.sim.simulation.simulate` applies unless told otherwise.
DEFAULT_LOSS = LossCriterion()


@dataclass(frozen=True)
class Loss:
    """Where and why a run lost the arm.

    Attributes
    ----------
    index : int
        The sample at which the loss is declared: the run keeps the samples
        before it.
    t : float
        Its time [s].
    reason : str
        What was exceeded, e.g. ``"|e2| > 1 rad for 0.5 s (since t = 5.66 s)"``.
    since : float
        When the stretch that lost the arm began [s] (``t`` for the joint
        range).
    """

    index: int
    t: float
    reason: str
    since: float


def _first_long_run(flags: np.ndarray, t: np.ndarray, longer_than: float):
    """First (declared index, start index) where ``flags`` has held without a break for
    ``longer_than`` seconds, measured between sample times; None if never."""
    if not flags.any():
        return None
    idx = np.flatnonzero(flags)
    # Starts of the unbroken stretches of true flags, and the start of each index's stretch.
    starts = np.r_[True, np.diff(idx) > 1]
    start_of = np.maximum.accumulate(np.where(starts, idx, 0))
    long = t[idx] - t[start_of] >= longer_than - 1e-9 * max(1.0, longer_than)  # t = k·Ts rounds
    if not long.any():
        return None
    k = int(np.argmax(long))
    return int(idx[k]), int(start_of[k])


def first_loss(t, q, error, tau, tau_max, criterion: LossCriterion = DEFAULT_LOSS):
    """The first sample at which a run has lost the arm, or None.

    Parameters
    ----------
    t : (N,) array_like
        Sample times [s], increasing.
    q, error : (N, 2) array_like
        Joint angles and tracking errors ``q_r − q`` [rad].
    tau : (N, 2) array_like
        Commanded torques [N·m].
    tau_max : float or (2,) array_like
        Drive limits [N·m]; inf for none.
    criterion : LossCriterion

    Returns
    -------
    Loss or None
        The earliest of the criterion's three events (the joint range, the
        error held, the torque pinned), or None if none happens.

    Examples
    --------
    >>> t = np.arange(0.0, 2.0, 0.01)
    >>> e = np.zeros((t.size, 2)); e[t >= 1.0, 1] = 1.2
    >>> first_loss(t, np.zeros_like(e), e, np.zeros_like(e), np.inf).reason
    '|e2| > 1 rad for 0.5 s (since t = 1 s)'
    """
    t = np.asarray(t, dtype=float)
    q, error, tau = (np.asarray(a, dtype=float).reshape(len(t), 2) for a in (q, error, tau))
    limit = np.broadcast_to(np.asarray(tau_max, dtype=float), (2,))
    found = []
    for j in (0, 1):
        out = np.flatnonzero(~(np.abs(q[:, j]) <= criterion.joint_range))
        if out.size:
            k = int(out[0])
            found.append((k, k, f"|q{j + 1}| > {criterion.joint_range:.4g} rad (the joint's range)"))
        hit = _first_long_run(np.abs(error[:, j]) > criterion.error_limit, t, criterion.error_time)
        if hit is not None:
            found.append((*hit, f"|e{j + 1}| > {criterion.error_limit:g} rad for "
                                  f"{criterion.error_time:g} s (since t = {t[hit[1]]:.4g} s)"))
        if math.isfinite(limit[j]):
            hit = _first_long_run(np.abs(tau[:, j]) >= limit[j], t, criterion.torque_time)
            if hit is not None:
                found.append((*hit, f"|τ{j + 1}| at the drive limit {limit[j]:g} N·m for "
                                      f"{criterion.torque_time:g} s (since t = {t[hit[1]]:.4g} s)"))
    if not found:
        return None
    k, k0, why = min(found, key=lambda f: f[0])
    return Loss(k, float(t[k]), why, float(t[k0]))


def _longest(flags: np.ndarray, t: np.ndarray, dt: float) -> float:
    """Longest unbroken stretch of true ``flags`` [s], counted in samples of ``dt``."""
    if not flags.any():
        return 0.0
    idx = np.flatnonzero(flags)
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.r_[idx[0], idx[breaks + 1]]
    ends = np.r_[idx[breaks], idx[-1]]
    return float(np.max(t[ends] - t[starts]) + dt)


def loss_measures(t, q, theta, error, tau, tau_max,
                  criterion: LossCriterion = DEFAULT_LOSS) -> dict:
    """How near a run came to each limit of ``criterion``, and its largest spring wind-up.

    Parameters
    ----------
    t : (N,) array_like
        Sample times [s], evenly spaced.
    q, theta, error, tau : (N, 2) array_like
        Joint angles, motor angles, tracking errors [rad] and commanded
        torques [N·m].
    tau_max : float or (2,) array_like
        Drive limits [N·m]; inf for none.
    criterion : LossCriterion

    Returns
    -------
    dict
        ``max_abs_q_rad`` (largest ``|q|`` of either joint) [rad],
        ``longest_error_over_s`` (longest unbroken time with ``|e| >
        error_limit`` on either joint) [s], ``longest_pinned_s`` (the same
        for the torque at its limit; 0 without one) [s] and
        ``max_windup_rad`` (largest ``|θ − q|``) [rad]; NaN for an empty
        record.
    """
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return {k: math.nan for k in ("max_abs_q_rad", "longest_error_over_s",
                                      "longest_pinned_s", "max_windup_rad")}
    q, theta, error, tau = (np.asarray(a, dtype=float).reshape(len(t), 2)
                            for a in (q, theta, error, tau))
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    limit = np.broadcast_to(np.asarray(tau_max, dtype=float), (2,))
    over = max(_longest(np.abs(error[:, j]) > criterion.error_limit, t, dt) for j in (0, 1))
    pinned = max((_longest(np.abs(tau[:, j]) >= limit[j], t, dt) if math.isfinite(limit[j]) else 0.0)
                 for j in (0, 1))
    return {"max_abs_q_rad": float(np.max(np.abs(q))), "longest_error_over_s": over,
            "longest_pinned_s": pinned, "max_windup_rad": float(np.max(np.abs(theta - q)))}
