"""Performance measures of a tracking run.

All functions take sample times ``t`` [s] and a signal sampled on them; the
angles are in rad, torques in N·m. Each definition is written out in its
docstring, since the paper names these quantities without defining them.
"""
from __future__ import annotations

import numpy as np

from flexexo import _validation as v

__all__ = ["overshoot", "rise_time", "settling_time", "time_to_track", "steady_state_error",
           "rmse", "max_abs", "reversal_errors", "flat_tops", "recovery_time", "chattering_index",
           "high_frequency_fraction"]


#: Slack [s] on comparisons of a time with the sample times (their rounding).
_SLACK = 1e-12


def _series(t, y, name="y"):
    t = v.as_array(t, "t")
    y = v.as_array(y, name)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t: expected a 1-D array of at least 2 times, got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("t: expected finite values")
    if y.shape != t.shape:
        raise ValueError(f"{name}: expected shape {t.shape} like t, got shape {y.shape}")
    if not np.all(np.isfinite(y)):
        raise ValueError(f"{name}: expected finite values")
    if np.any(np.diff(t) <= 0):
        raise ValueError("t: expected strictly increasing times")
    return t, y


def _start(t, value, name):
    """``value`` [s] as a finite time at or before the last sample (``t[0]`` if None)."""
    start = v.finite_or(value, name, float(t[0]))
    if start > t[-1] + _SLACK:
        raise ValueError(f"{name}: expected a time at or before the last sample "
                         f"t[-1] = {t[-1]} s, got {start}")
    return start


def _window(t, t0, t1, min_samples=1):
    """Mask of the samples in ``[t0, t1]`` (the whole record by default), at least ``min_samples``."""
    lo = _start(t, t0, "t0")
    hi = v.finite_or(t1, "t1", float(t[-1]))
    if hi < max(lo, t[0]) - _SLACK:
        first = "t0" if lo > t[0] else "the first sample"
        raise ValueError(f"t1: expected a time at or after {first} = {max(lo, t[0])} s, got {hi}")
    mask = (t >= lo - _SLACK) & (t <= hi + _SLACK)
    count = int(mask.sum())
    if count < min_samples:
        given = ", ".join(n for n, val in (("t0", t0), ("t1", t1)) if val is not None)
        raise ValueError(f"{given}: expected at least {min_samples} sample{'s' if min_samples > 1 else ''}"
                         f" in [{lo}, {hi}], got {count}")
    return mask


def _step(y, target, y0):
    """``(target, y0)`` as finite numbers (``y0 = y[0]`` if None) with ``target != y0``."""
    target = v.finite(target, "target")
    y0 = v.finite_or(y0, "y0", float(y[0]))
    if target == y0:
        raise ValueError(f"target: expected a value different from y0 = {y0} (no step), got {target}")
    return target, y0


def overshoot(t, y, target: float, y0: float | None = None) -> float:
    """Largest excursion beyond ``target``, in % of the step ``target − y0``.

    ``y0`` defaults to ``y[0]``. Returns 0 if ``y`` never passes the target.

    Parameters
    ----------
    t : (N,) array_like
        Sample times [s], strictly increasing, N >= 2.
    y : (N,) array_like
        The response, e.g. a joint angle [rad].
    target : float
        Final value of the step [unit of ``y``].
    y0 : float, optional
        Value before the step; ``y[0]`` by default.

    Returns
    -------
    float
        ``max(0, max((y − target)·sign(target − y0))) / |target − y0|`` [%].

    Raises
    ------
    ValueError
        If ``target == y0``, if ``target`` or ``y0`` is not a finite real
        number, or ``t``, ``y`` are not finite 1-D arrays of one shape with
        increasing ``t``.

    Examples
    --------
    >>> round(overshoot([0.0, 1.0, 2.0, 3.0], [0.0, 1.1, 0.95, 1.0], target=1.0), 6)
    10.0
    """
    t, y = _series(t, y)
    target, y0 = _step(y, target, y0)
    step = target - y0
    beyond = (y - target) * np.sign(step)
    return float(max(0.0, beyond.max()) / abs(step) * 100.0)


def rise_time(t, y, target: float, y0: float | None = None, lo: float = 0.1,
              hi: float = 0.9) -> float:
    """Time to go from ``lo`` to ``hi`` of the step (10 % to 90 % by default) [s]; inf if never.

    Measured between the first samples at which ``(y − y0)/(target − y0)``
    reaches ``lo`` and ``hi`` (no interpolation between samples).

    Parameters
    ----------
    t : (N,) array_like
        Sample times [s], strictly increasing, N >= 2.
    y : (N,) array_like
        The response [any unit].
    target : float
        Final value of the step [unit of ``y``]; must differ from ``y0``.
    y0 : float, optional
        Value before the step; ``y[0]`` by default.
    lo, hi : float
        Fractions of the step that start and end the rise, with
        ``0 <= lo < hi <= 1``.

    Returns
    -------
    float
        Rise time [s]; ``inf`` if either fraction is never reached.

    Raises
    ------
    ValueError
        If ``target == y0`` (there is no step to rise through), if
        ``target``, ``y0``, ``lo`` or ``hi`` is not a finite real number, if
        ``lo < hi`` within [0, 1] does not hold, or ``t``, ``y`` are not
        finite 1-D arrays of one shape with increasing ``t``.
    """
    t, y = _series(t, y)
    target, y0 = _step(y, target, y0)
    lo, hi = v.finite(lo, "lo"), v.finite(hi, "hi")
    if not 0.0 <= lo < 1.0:
        raise ValueError(f"lo: expected a fraction of the step in [0, 1), got {lo}")
    if not lo < hi <= 1.0:
        raise ValueError(f"hi: expected a fraction of the step in (lo, 1] = ({lo}, 1], got {hi}")
    frac = (y - y0) / (target - y0)
    i_lo = np.flatnonzero(frac >= lo)
    i_hi = np.flatnonzero(frac >= hi)
    if not i_lo.size or not i_hi.size:
        return float("inf")
    return float(t[i_hi[0]] - t[i_lo[0]])


def _stays_within(t, e_abs, tol, t_from):
    """First time ≥ t_from after which |e| <= tol until the end; inf if never."""
    after = t >= t_from - _SLACK
    outside = np.flatnonzero(after & (e_abs > tol))
    if not outside.size:
        return float(t[np.flatnonzero(after)[0]])
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < t.size else float("inf")


def settling_time(t, y, target: float, band: float = 0.02, y0: float | None = None,
                  t_start: float | None = None) -> float:
    """Time from ``t_start`` after which ``|y − target| <= band·|target − y0|`` for good [s].

    Parameters
    ----------
    t : (N,) array_like
        Sample times [s], strictly increasing, N >= 2.
    y : (N,) array_like
        The response [any unit].
    target : float
        Final value [unit of ``y``].
    band : float
        Half-width of the band, as a fraction of the step ``|target − y0|``;
        positive (2 % by default).
    y0 : float, optional
        Value before the step; ``y[0]`` by default.
    t_start : float, optional
        Time the step starts [s]; ``t[0]`` by default.

    Returns
    -------
    float
        Time [s] from ``t_start`` to the first sample after which ``y``
        stays in the band to the end; ``inf`` if the last sample is outside.

    Raises
    ------
    ValueError
        If ``t_start`` lies after the last sample; if ``target``, ``y0`` or
        ``t_start`` is not a finite real number, ``target`` equals ``y0`` (no
        step, so no band), ``band`` is not positive, or
        ``t``, ``y`` are not finite 1-D arrays of one shape with increasing
        ``t``.
    """
    t, y = _series(t, y)
    target, y0 = _step(y, target, y0)  # no step, no band: refused
    t_start = _start(t, t_start, "t_start")
    tol = v.positive(band, "band") * abs(target - y0)
    return _stays_within(t, np.abs(y - target), tol, t_start) - t_start


def time_to_track(t, error, tol: float, t_start: float | None = None) -> float:
    """The paper's "tracks the signal after …": time from ``t_start`` after which ``|e| <= tol`` for good [s].

    inf if the error never stays inside the band until the end of the run.

    Parameters
    ----------
    t : (N,) array_like
        Sample times [s], strictly increasing, N >= 2.
    error : (N,) array_like
        Tracking error ``e = q_r − q`` of one joint [rad].
    tol : float
        Error bound [rad], positive.
    t_start : float, optional
        Where to start counting [s]; ``t[0]`` by default.

    Returns
    -------
    float
        Time [s] from ``t_start`` to the first sample after which
        ``|e| <= tol`` until the end; ``inf`` if the last sample is outside.

    Raises
    ------
    ValueError
        If ``t_start`` lies after the last sample or is not a finite real
        number, ``tol`` is not positive, or ``t``, ``error`` are not finite
        1-D arrays of one shape with increasing ``t``.

    Examples
    --------
    >>> float(time_to_track([0.0, 1.0, 2.0, 3.0], [0.5, 0.2, 0.01, 0.0], tol=0.05))
    2.0
    """
    t, e = _series(t, error, "error")
    return _track(t, e, tol, _start(t, t_start, "t_start"))


def _track(t, e, tol, t_start):
    return _stays_within(t, np.abs(e), v.positive(tol, "tol"), t_start) - t_start


def steady_state_error(t, error, window: float) -> float:
    """Mean of ``|e|`` over the last ``window`` seconds [rad].

    Parameters
    ----------
    t : (N,) array_like
        Sample times [s], strictly increasing, N >= 2.
    error : (N,) array_like
        Tracking error ``e = q_r − q`` of one joint [rad].
    window : float
        Length of the final stretch averaged over [s], positive.

    Returns
    -------
    float
        Mean ``|e|`` over the samples with ``t >= t[-1] − window`` [rad].

    Raises
    ------
    ValueError
        If ``window`` is not positive or is longer than the record, or ``t``,
        ``error`` are not finite 1-D arrays of one shape with increasing ``t``.
    """
    t, e = _series(t, error, "error")
    window = v.positive(window, "window")
    if window > t[-1] - t[0] + _SLACK:
        raise ValueError(f"window: expected at most the record's length {t[-1] - t[0]} s, "
                         f"got {window}")
    mask = t >= t[-1] - window - _SLACK
    return float(np.mean(np.abs(e[mask])))


def rmse(t, error, t0: float | None = None, t1: float | None = None) -> float:
    """Root mean square of the error over ``[t0, t1]`` [rad].

    Parameters
    ----------
    t : (N,) array_like
        Sample times [s], strictly increasing, N >= 2.
    error : (N,) array_like
        Tracking error ``e = q_r − q`` of one joint [rad].
    t0, t1 : float, optional
        Window [s], ends included; the whole run by default.

    Returns
    -------
    float
        RMS of the samples in the window (not weighted by the time steps)
        [rad].

    Raises
    ------
    ValueError
        If no sample lies in the window (``t0`` after the last sample, ``t1``
        before the first or before ``t0``, or both between two samples), if
        ``t0`` or ``t1`` is not a finite real number, or ``t``, ``error``
        are not finite 1-D arrays of one shape with increasing ``t``.
    """
    t, e = _series(t, error, "error")
    m = _window(t, t0, t1)
    return float(np.sqrt(np.mean(e[m] ** 2)))


def max_abs(t, error, t0: float | None = None, t1: float | None = None) -> float:
    """Largest ``|e|`` over ``[t0, t1]`` [rad].

    Parameters
    ----------
    t : (N,) array_like
        Sample times [s], strictly increasing, N >= 2.
    error : (N,) array_like
        Tracking error ``e = q_r − q`` of one joint [rad].
    t0, t1 : float, optional
        Window [s], ends included; the whole run by default.

    Returns
    -------
    float
        [rad].

    Raises
    ------
    ValueError
        As :func:`rmse`: no sample in the window, a bad ``t0``, ``t1``,
        ``t`` or ``error``.
    """
    t, e = _series(t, error, "error")
    return float(np.max(np.abs(e[_window(t, t0, t1)])))


def reversal_errors(t, error, ref_velocity, half_width: float = 0.25):
    """The "commutation error": largest ``|e|`` near each reversal of the reference.

    A reversal is a sign change of the reference velocity ``q̇_r``; around
    each, the largest ``|e|`` within ``± half_width`` seconds is taken.
    Samples where ``q̇_r`` is exactly 0 have no direction: a reversal is a
    change of sign between two samples with a direction, with only zeros
    between them, if any. Stopping and going on the same way, starting from
    rest and coming to rest at the end are no reversals.

    Parameters
    ----------
    t : (N,) array_like
        Sample times [s], strictly increasing, N >= 2.
    error : (N,) array_like
        Tracking error ``e = q_r − q`` of one joint [rad].
    ref_velocity : (N,) array_like
        Reference velocity ``q̇_r`` of the same joint [rad/s].
    half_width : float
        Half-width of the window around each reversal [s], positive.

    Returns
    -------
    times : numpy.ndarray
        Reversal instants [s]: between two consecutive samples, the zero of
        the straight line through them; across samples where ``q̇_r = 0``,
        the middle of that stretch of rest.
    errors : numpy.ndarray
        Largest ``|e|`` near each [rad].

    Raises
    ------
    ValueError
        If ``half_width`` is not positive or leaves a window without a
        sample, or ``t``, ``error``, ``ref_velocity`` are not finite 1-D
        arrays of one shape with increasing ``t``.
    """
    t, e = _series(t, error, "error")
    _, dr = _series(t, ref_velocity, "ref_velocity")
    hw = v.positive(half_width, "half_width")
    times, _ = _reversals(t, dr)
    errs = [np.max(np.abs(e[_near(t, tr, hw)])) for tr in times]
    return times, np.array(errs)


def _reversals(t, dr):
    """Reversal instants of a velocity ``dr`` [s], and the sign it has after each (+1, −1)."""
    sign = np.sign(dr)
    moving = np.flatnonzero(sign)
    flips = np.flatnonzero(sign[moving[:-1]] != sign[moving[1:]])
    i, j = moving[flips], moving[flips + 1]  # the last sample before each reversal, the first after
    times = np.where(j == i + 1, t[i] - dr[i] * (t[j] - t[i]) / (dr[j] - dr[i]),
                     (t[i + 1] + t[j - 1]) / 2)
    return times, sign[j]


def _near(t, tr, hw):
    """The samples within ``hw`` [s] of the reversal at ``tr`` [s]; refuses an empty window."""
    near = np.abs(t - tr) <= hw
    if not near.any():
        raise ValueError(f"half_width: expected a window holding at least one sample around "
                         f"the reversal at {tr} s, got {hw}")
    return near


def _dwell(t, y, top: bool, band: float) -> float:
    """How long [s] ``y`` stays within ``band`` of its extreme, around the extreme's sample.

    The extreme is the largest sample (``top``) or the smallest; the stretch is the
    unbroken run of samples within ``band`` of it that holds it, from its first to its last
    sample.
    """
    k = int(np.argmax(y) if top else np.argmin(y))
    inside = np.abs(y - y[k]) <= band
    lo, hi = k, k
    while lo > 0 and inside[lo - 1]:
        lo -= 1
    while hi < len(y) - 1 and inside[hi + 1]:
        hi += 1
    return float(t[hi] - t[lo])


def flat_tops(t, angle, ref, ref_velocity, band: float, half_width: float = 1.0):
    """The "flat top" at each reversal: how much longer the joint dwells at its extreme than
    the reference does.

    At a reversal of the reference (a sign change of ``q̇_r``, found as in
    :func:`reversal_errors`) the reference passes an extreme (a maximum where
    ``q̇_r`` turns negative, a minimum where it turns positive). Within
    ``± half_width`` of the reversal, the *dwell* of a signal is the time it
    stays within ``band`` of its own extreme there: the unbroken stretch of
    samples, around the extreme's sample, whose distance from it is at most
    ``band``. A joint that follows the reference, even late or with a smaller
    amplitude, dwells about as long as it; one that stops at the extreme
    before turning back (the plateau the paper calls a flat top, Section 4,
    Case 4) dwells longer. The measure is the joint's dwell minus the
    reference's, per reversal; a stretch that reaches the window's edge is
    cut there.

    Parameters
    ----------
    t : (N,) array_like
        Sample times [s], strictly increasing, N >= 2.
    angle, ref : (N,) array_like
        The joint's angle ``q`` and its reference ``q_r`` [rad].
    ref_velocity : (N,) array_like
        The reference velocity ``q̇_r`` [rad/s].
    band : float
        Distance from the extreme that still counts as at it [rad], positive.
    half_width : float
        Half-width of the window around each reversal [s], positive.

    Returns
    -------
    times : numpy.ndarray
        Reversal instants [s], as :func:`reversal_errors` gives them.
    excess : numpy.ndarray
        The joint's dwell minus the reference's at each [s].

    Raises
    ------
    ValueError
        If ``band`` or ``half_width`` is not positive, a window holds no
        sample, or the signals are not finite 1-D arrays of the shape of an
        increasing ``t``.

    Examples
    --------
    A joint that stops for 0.4 s at the top of a sine of 0.5 rad/s dwells
    0.4 s longer than the sine:

    >>> t = np.arange(0.0, 2 * np.pi, 0.01)
    >>> ref = np.sin(0.5 * t)                    # its top at t = π
    >>> q = np.where(t < np.pi, np.sin(0.5 * t), np.sin(0.5 * np.maximum(t - 0.4, np.pi)))
    >>> _, excess = flat_tops(t, q, ref, 0.5 * np.cos(0.5 * t), band=1e-3)
    >>> round(float(excess[0]), 2)
    0.4
    """
    t, q = _series(t, angle, "angle")
    _, r = _series(t, ref, "ref")
    _, dr = _series(t, ref_velocity, "ref_velocity")
    d = v.positive(band, "band")
    hw = v.positive(half_width, "half_width")
    times, after = _reversals(t, dr)
    excess = []
    for tr, s in zip(times, after):
        near = _near(t, tr, hw)
        top = bool(s < 0)  # the velocity turns negative after a maximum
        excess.append(_dwell(t[near], q[near], top, d) - _dwell(t[near], r[near], top, d))
    return times, np.array(excess)


def recovery_time(t, error, t_disturbance: float, tol: float) -> float:
    """Time after ``t_disturbance`` until ``|e| <= tol`` for good [s]; inf if never.

    Parameters
    ----------
    t : (N,) array_like
        Sample times [s], strictly increasing, N >= 2.
    error : (N,) array_like
        Tracking error ``e = q_r − q`` of one joint [rad].
    t_disturbance : float
        Time of the disturbance or fault [s].
    tol : float
        Error bound [rad], positive.

    Returns
    -------
    float
        :func:`time_to_track` from ``t_disturbance`` [s].

    Raises
    ------
    ValueError
        If ``t_disturbance`` lies after the last sample or is not a finite
        real number (None included), ``tol`` is not positive, or ``t``,
        ``error`` are not finite 1-D arrays of one shape with increasing
        ``t``.
    """
    t, e = _series(t, error, "error")
    if t_disturbance is None:  # no default here: None would silently mean t[0]
        raise ValueError("t_disturbance: expected a real number, got None")
    return _track(t, e, tol, _start(t, t_disturbance, "t_disturbance"))


def chattering_index(t, tau, t0: float | None = None, t1: float | None = None) -> float:
    """Total variation of the torque per second over ``[t0, t1]`` [N·m/s].

    ``Σ |τ_{k+1} − τ_k| / (t1 − t0)``: a smooth torque that follows a slow
    reference scores its own slope; switching between samples adds
    ``2·amplitude`` per period.

    Parameters
    ----------
    t : (N,) array_like
        Sample times [s], strictly increasing, N >= 2.
    tau : (N,) array_like
        Torque of one joint [N·m].
    t0, t1 : float, optional
        Window [s], ends included; the whole run by default.

    Returns
    -------
    float
        [N·m/s], over the samples in the window (``t1 − t0`` is the time
        between the first and last of them).

    Raises
    ------
    ValueError
        If fewer than 2 samples lie in the window (the variation per second
        of one sample is 0/0), or as :func:`rmse` for a bad ``t0``, ``t1``,
        ``t`` or ``tau``.
    """
    t, u = _series(t, tau, "tau")
    m = _window(t, t0, t1, min_samples=2)
    tm, um = t[m], u[m]
    return float(np.sum(np.abs(np.diff(um))) / (tm[-1] - tm[0]))


def high_frequency_fraction(t, tau, cutoff: float) -> float:
    """Fraction of the torque's power (mean removed) above ``cutoff`` [Hz].

    Parameters
    ----------
    t : (N,) array_like
        Sample times [s], uniformly spaced, N >= 2.
    tau : (N,) array_like
        Torque of one joint [N·m].
    cutoff : float
        Frequency [Hz], positive.

    Returns
    -------
    float
        In [0, 1]: the periodogram's power above ``cutoff`` over its total;
        0 for a constant torque.

    Raises
    ------
    ValueError
        If ``cutoff`` is not positive (checked for every torque, even a
        constant one), ``t`` is not uniformly spaced, or ``t``, ``tau`` are
        not finite 1-D arrays of one shape with increasing ``t``.
    """
    t, u = _series(t, tau, "tau")
    cutoff = v.positive(cutoff, "cutoff")
    dt = np.diff(t)
    if not np.allclose(dt, dt[0], rtol=1e-9):
        raise ValueError("t: expected uniform sampling")
    spec = np.abs(np.fft.rfft(u - u.mean())) ** 2
    freq = np.fft.rfftfreq(u.size, dt[0])
    total = spec.sum()
    return float(spec[freq > cutoff].sum() / total) if total > 0 else 0.0
