"""Theorem 1: its bound on the convergence time, and what simulating Eq. (13) gives.

The bound as printed and its convergence-time corollary; the convergence time
and the ultimate bounds of the unperturbed and perturbed loop from simulation;
the quasi-static balance of a constant perturbation.
"""
from __future__ import annotations

import math

import numpy as np

from flexexo import _validation as v
from flexexo.analysis.lyapunov.homogeneity import V, _lam, _lam_open, spow

__all__ = ["theorem1_bound", "convergence_time_bound", "convergence_time", "ultimate_bounds",
           "balance_scaling", "quasi_static_rate"]


def theorem1_bound(lam, k1, mu, alpha, beta, sigma=0.0, decay=1.0, z_factor="printed"):
    """Theorem 1's bounds on ``|z1| = |s|`` and ``|z2| = |z|``, Eqs. (32)–(33).

    Parameters
    ----------
    lam : float
        λ in (−1/2, 0).
    k1 : float
        Reaching-law gain, positive.
    mu : float
        Bound on the perturbation's derivative, ``|φ̇| <= mu``.
    alpha, beta : float
        Constants of Lemma 4, see :func:`lemma4_constants`.
    sigma : float
        The fraction σ in [0, 1) of Theorem 1.
    decay : float
        The c of ``V̇ ≤ −c·H`` without perturbation; Eq. (24) has c = 1, and
        ``−max_vdot_over_h`` is the largest c that holds. It divides
        ``α(μ1 + μ2)/(k1(1−σ))`` wherever that appears.
    z_factor : {"printed", "derived"}
        ``"printed"``: Eq. (32)'s factor ``1/k1``. ``"derived"``: ``k1``, which
        follows from Eq. (30) with ``γ2 = z2/k1`` (``|z2| = k1|γ2|``).

    Returns
    -------
    s_bound : float
        Bound on ``|s|``.
    z_bound : float
        Bound on ``|z|``.

    Raises
    ------
    ValueError
        If ``lam`` is outside (−1/2, 0); at λ = −1/2 the exponent
        ``1/(1+2λ)`` is infinite.
    """
    lam = _lam_open(lam)
    factor = {"printed": 1 / k1, "derived": k1}.get(z_factor)
    if factor is None:
        raise ValueError(f"z_factor: expected 'printed' or 'derived', got {z_factor!r}")
    base = alpha * mu / (v.positive(decay, "decay") * k1 * (1 - sigma))
    s_bound = (beta ** (1 / (2 + lam)) * (2 / (1 + lam)) ** 0.5 * base ** (1 / (1 + 2 * lam))
               + 2 ** 0.5 * beta ** (1 / (2 + lam)) * base ** (1 / (1 + 2 * lam)))
    z_bound = factor * beta ** ((1 + lam) / (2 + lam)) * (2 / (1 + lam)) ** ((1 + lam) / 2) \
        * base ** ((1 + lam) / (1 + 2 * lam))
    return s_bound, z_bound


def convergence_time_bound(lam, V0, beta, decay=1.0):
    """Upper bound on the time to reach the origin without perturbation: ``2β V0^(−λ/2) / (−λ c)``.

    From ``V̇ ≤ −c·H`` and ``V^((2+λ)/2) ≤ β H`` (Lemma 4), ``V̇ ≤ −(c/β) V^((2+λ)/2)``;
    then ``d(V^(−λ/2))/dt ≤ λc/(2β)``, and ``V^(−λ/2)`` reaches zero within
    the time returned.

    Parameters
    ----------
    lam : float
        λ in (−1/2, 0).
    V0 : float
        V at the initial point, non-negative.
    beta : float
        β of :func:`lemma4_constants`, for the same V.
    decay : float
        The c of ``V̇ ≤ −c·H``; Eq. (24) has c = 1.

    Returns
    -------
    float
        The bound [s].

    Raises
    ------
    ValueError
        If ``lam`` is outside (−1/2, 0), or ``beta``, ``decay`` are not positive.
    """
    lam = _lam_open(lam)
    V0 = v.nonnegative(V0, "V0")
    return 2 * v.positive(beta, "beta") * V0 ** (-lam / 2) / (-lam * v.positive(decay, "decay"))


def convergence_time(lam, k1, k2, s0=1.0, h=1e-4, decades=8, coef=None, T_max=20.0):
    """Simulated time for Eq. (11) without perturbation to reach the origin, from ``s = s0``, ``z = 0``.

    Classical Runge–Kutta with the fixed step ``h`` records the times ``t_n``
    at which V first falls below ``V0·10^(−n)``, n = 1 … ``decades``. The time
    to the origin is homogeneous of degree −λ, so once the trajectory has
    become self-similar the steps ``t_n − t_(n−1)`` shrink by ``q = 10^(λ/2)``;
    the rest of the way is added as the geometric tail
    ``(t_N − t_(N−1))·q/(1−q)`` (V itself never reaches zero under a fixed step).

    Parameters
    ----------
    lam : float or array_like
        λ, each in (−1/2, 0).
    k1, k2 : float
        Reaching-law gains, positive.
    s0 : float
        Initial sliding variable, not zero.
    h : float
        Runge–Kutta step [s].
    decades : int
        Number of decades of V followed, >= 2; keep ``V0·10^(−decades)``
        above the integrator's floor (it scales as ``h^(−2/λ)``).
    coef : float, optional
        Coefficient c of ``P2`` in the V that is followed; Eq. (17)'s by default.
    T_max : float
        Longest time simulated [s].

    Returns
    -------
    t_origin : numpy.ndarray
        The estimated time to the origin [s], shaped like ``lam``.
    t_last : numpy.ndarray
        ``t_N``, the time V falls below ``V0·10^(−decades)`` [s] (a lower bound).

    Raises
    ------
    ValueError
        If an argument is outside its range, or a run has not fallen the
        ``decades`` within ``T_max``.
    """
    lam = np.asarray(lam, dtype=float)
    for x in lam.ravel():
        _lam_open(x)
    if isinstance(decades, bool) or int(decades) != decades or decades < 2:
        raise ValueError(f"decades: expected an integer >= 2, got {decades!r}")
    s0, h, T_max = v.finite(s0, "s0"), v.positive(h, "h"), v.positive(T_max, "T_max")
    if s0 == 0:
        raise ValueError("s0: expected a non-zero initial value, got 0.0")
    k1, k2 = v.positive(k1, "k1"), v.positive(k2, "k2")
    s, z = np.full(lam.shape, s0), np.zeros(lam.shape)

    def measure(s, z):
        return V(np.array([s, z / k1]), lam, coef)

    levels = measure(s, z)[..., None] * 10.0 ** -np.arange(1, int(decades) + 1)
    times = np.full(levels.shape, np.nan)

    def f(t, s, z):
        return -k1 * spow(s, 1 + lam) + z, -k2 * spow(s, 1 + 2 * lam)

    log_prev = np.log(measure(s, z))[..., None]
    for i in range(1, int(round(T_max / h)) + 1):
        s, z = _rk4(f, (i - 1) * h, s, z, h)
        with np.errstate(divide="ignore", invalid="ignore"):   # V = 0 exactly; runs already done
            log_now = np.broadcast_to(np.log(measure(s, z))[..., None], levels.shape)
            # the crossing within the step, linear in log V (a step is short against a decade)
            frac = (np.broadcast_to(log_prev, levels.shape) - np.log(levels)) / (log_prev - log_now)
        new = np.isnan(times) & (log_now <= np.log(levels))
        times[new] = ((i - 1 + np.clip(frac, 0.0, 1.0)) * h)[new]
        log_prev = log_now[..., :1]
        if not np.isnan(times[..., -1]).any():
            break
    else:
        raise ValueError(f"T_max: V has not fallen {decades} decades within {T_max!r} s")
    q = 10.0 ** (lam / 2)
    t_last = times[..., -1]
    return t_last + (t_last - times[..., -2]) * q / (1 - q), t_last


def _rk4(f, t, s, z, h):
    """One classical Runge–Kutta step of ``(ṡ, ż) = f(t, s, z)``."""
    a1, b1 = f(t, s, z)
    a2, b2 = f(t + h / 2, s + h / 2 * a1, z + h / 2 * b1)
    a3, b3 = f(t + h / 2, s + h / 2 * a2, z + h / 2 * b2)
    a4, b4 = f(t + h, s + h * a3, z + h * b3)
    return s + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4), z + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)


def ultimate_bounds(lam, k1, k2, L, omega=2.0, T=10.0, h=1e-4, s0=1.0):
    """Largest ``|s|`` and ``|z|`` over the second half of a run of Eq. (11) with φ̇ = L·sin(ωt).

    ``lam`` and ``L`` may be arrays (broadcast together): all runs are
    integrated at once by classical Runge–Kutta with the fixed step ``h``,
    so the non-smooth right-hand side is handled the same way for every λ.
    The run is ``ṡ = −k1⌈s⌋^(1+λ) + z``, ``ż = −k2⌈s⌋^(1+2λ) + L sin(ωt)``,
    from ``s = s0``, ``z = 0``.

    Parameters
    ----------
    lam : float or array_like
        λ, each in [−1/2, 0).
    k1, k2 : float
        Reaching-law gains.
    L : float or array_like
        Amplitude of the perturbation φ̇.
    omega : float
        Angular frequency of the perturbation [rad/s].
    T : float
        Duration of the run [s]; the maxima are taken for ``t >= T/2``.
    h : float
        Runge–Kutta step [s]; ``round(T/h)`` steps.
    s0 : float
        Initial ``s``.

    Returns
    -------
    s_max, z_max : numpy.ndarray
        Shaped like ``broadcast(lam, L)``.
    """
    lam, L = np.broadcast_arrays(np.asarray(lam, dtype=float), np.asarray(L, dtype=float))
    for x in lam.ravel():
        _lam(x)
    n = int(round(T / h))
    s = np.full(lam.shape, float(s0))
    z = np.zeros(lam.shape)
    smax, zmax = np.zeros(lam.shape), np.zeros(lam.shape)
    p1, p2 = 1 + lam, 1 + 2 * lam

    def f(t, s, z):
        sg, a = np.sign(s), np.abs(s)
        return -k1 * a ** p1 * sg + z, -k2 * a ** p2 * sg + L * math.sin(omega * t)

    for i in range(n):
        t = i * h
        s, z = _rk4(f, t, s, z, h)
        if t >= T / 2:
            np.maximum(smax, np.abs(s), out=smax)
            np.maximum(zmax, np.abs(z), out=zmax)
    return smax, zmax


def balance_scaling(lam, k2, L):
    """The equilibrium ``|s| = (L/k2)^(1/(1+2λ))`` of Eq. (11) under a constant perturbation derivative.

    With ``φ̇ ≡ ℓ`` constant, ``ż = 0`` in Eq. (11) needs ``k2⌈s⌋^(1+2λ) = ℓ``,
    so the one equilibrium is ``s* = ⌈ℓ/k2⌋^(1/(1+2λ))``, with ``z* = k1⌈s*⌋^(1+λ)``
    from ``ṡ = 0``. Linearized there, the loop has the trace ``−k1(1+λ)|s*|^λ < 0``
    and the determinant ``k2(1+2λ)|s*|^(2λ) > 0``: the equilibrium is locally
    exponentially stable for every λ in (−1/2, 0). When φ̇ varies slowly against
    the slow rate of that linearization (:func:`quasi_static_rate`), ``s``
    follows ``s*(t)`` and the ultimate ``|s|`` approaches this value at ``ℓ = L``.
    That last step is a frozen-time argument, not a proof: a conjecture that
    the stability chapter tests by simulation.

    Parameters
    ----------
    lam : float or array_like
        λ, each in (−1/2, 0).
    k2 : float
        Integral gain, positive.
    L : float or array_like
        Amplitude of the perturbation φ̇.

    Returns
    -------
    numpy.ndarray
        Shaped like ``broadcast(lam, L)``.

    Raises
    ------
    ValueError
        If a ``lam`` is outside (−1/2, 0); at λ = −1/2 the exponent
        ``1/(1+2λ)`` is infinite.
    """
    lam = np.asarray(lam, dtype=float)
    for x in lam.ravel():
        _lam_open(x)
    return (np.asarray(L, dtype=float) / k2) ** (1 / (1 + 2 * lam))


def quasi_static_rate(lam, k1, k2, L):
    """Slow rate [1/s] of Eq. (11) linearized at the equilibrium of :func:`balance_scaling`.

    The linearization ``[[−a, 1], [−b, 0]]`` with ``a = k1(1+λ)|s*|^λ`` and
    ``b = k2(1+2λ)|s*|^(2λ)`` has the eigenvalues ``(−a ± √(a² − 4b))/2``;
    this is the smaller decay rate, ``(a − √(a² − 4b))/2`` when real, else
    ``a/2``. ``a²/b = k1²(1+λ)²/(k2(1+2λ))`` does not depend on L, so the rate
    scales as ``|s*|^λ``, and the factor ``1+2λ`` of ``b`` makes it slow as
    λ → −1/2. A perturbation of angular frequency ω is slow when ``ω`` is small
    against this rate.

    Parameters
    ----------
    lam : float or array_like
        λ, each in (−1/2, 0).
    k1, k2 : float
        Reaching-law gains, positive.
    L : float or array_like
        Amplitude of the perturbation φ̇, positive.

    Returns
    -------
    numpy.ndarray
        Shaped like ``broadcast(lam, L)``.

    Raises
    ------
    ValueError
        If a ``lam`` is outside (−1/2, 0).
    """
    lam, L = np.broadcast_arrays(np.asarray(lam, dtype=float), np.asarray(L, dtype=float))
    s_star = balance_scaling(lam, k2, L)
    a = k1 * (1 + lam) * s_star ** lam
    b = k2 * (1 + 2 * lam) * s_star ** (2 * lam)
    disc = a**2 - 4 * b
    return np.where(disc >= 0, (a - np.sqrt(np.maximum(disc, 0.0))) / 2, a / 2)
