"""Sampled-data accuracy of the generalized super-twisting loop on the sliding variable.

The controller of :class:`flexexo.ISTSMC`, sampled as the paper runs it,
closes the loop on the scalar sliding dynamics

    ṡ(t) = u_k + ρ(t)  on [t_k, t_k + Ts),   u_k = −k1⌈s_k⌋^(1+λ) + z_k,
    z_{k+1} = z_k − Ts·k2⌈s_k⌋^(1+2λ),

with ``⌈a⌋^p = |a|^p sign(a)`` and ``t_k = k·Ts``: the controller reads
``s_k = s(t_k)``, its output is held (zero-order hold) and its integral state
is advanced by explicit Euler. The perturbation ``ρ(t) = (L/ω)(1 − cos ωt)``
has the derivative ``ρ̇ = L sin ωt``, the ``φ̇`` of the stability chapter
(``z + ρ`` is the ``z_m`` of Eq. (11)). Between samples the plant is integrated
exactly, in closed form; the only approximation is that suprema over
continuous time are taken at ``substeps`` points per sample interval.
``discretization="implicit"`` or ``"proper"`` replaces the explicit Euler
law by one of the implicit laws of :mod:`flexexo.control.discretization`, the same
update the controllers compile.

Homogeneity predicts the accuracy orders. With the weights ``(1, 1+λ)`` of
``(s, z)`` the unperturbed loop is homogeneous of degree λ, time having the
weight ``−λ``; the sampled loop with period Ts, dilated by
``(s, z) → (κ s, κ^(1+λ) z)``, is the sampled loop with period ``κ^(−λ) Ts``.
So an attractor of the sampled loop scales as ``sup|s| ∝ Ts^(−1/λ)`` and
``sup|ṡ| ∝ Ts^(−(1+λ)/λ)`` (:func:`predicted_orders`): the weights in the
normalization of degree −1. At λ = −1/2 these are Levant's ``|s| = O(Ts²)``,
``|ṡ| = O(Ts)`` of the super-twisting algorithm. A perturbation with
``|ρ̇| ≤ L`` keeps its class under the dilation only when ``1 + 2λ = 0``; for
λ > −1/2 the error tends, as Ts → 0, to the continuous-time ultimate bound
that the perturbation leaves, not to zero.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexexo import _validation as v
from flexexo.control.discretization import DISCRETIZATIONS, update, update_function

__all__ = ["SampledSup", "AccuracyOrders", "sampled_sup", "accuracy_orders", "predicted_orders",
           "fit_order"]


def _lams(lam) -> np.ndarray:
    lam = v.all_finite(v.as_array(lam, "lam"), "lam")
    if np.any(lam < -0.5) or np.any(lam >= 0):
        raise ValueError(f"lam: expected values in [-1/2, 0), got {lam.tolist()}")
    return lam


@dataclass(frozen=True)
class SampledSup:
    """Suprema of ``|s|`` and ``|ṡ|`` over time windows of one sampled run.

    Attributes
    ----------
    s_max : numpy.ndarray, shape (n_windows, ...)
        ``sup |s(t)|`` over each window, for each ``(λ, L)`` of the
        broadcast shape ``...`` [units of s].
    sdot_max : numpy.ndarray, shape (n_windows, ...)
        ``sup |ṡ(t)|`` over each window [units of s per second].
    windows : tuple of (float, float)
        The windows ``(t0, t1)`` [s].
    Ts : float
        Sample time [s].
    """

    s_max: np.ndarray
    sdot_max: np.ndarray
    windows: tuple
    Ts: float


@dataclass(frozen=True)
class AccuracyOrders:
    """Measured accuracy orders: ``sup|s|`` and ``sup|ṡ|`` against Ts, fitted on a log-log scale.

    Attributes
    ----------
    Ts : numpy.ndarray, shape (n,)
        The sample times [s].
    lam, L : numpy.ndarray
        λ and the perturbation-derivative amplitude, broadcast to one shape ``...``.
    s_max, sdot_max : numpy.ndarray, shape (n, ...)
        ``sup|s|`` and ``sup|ṡ|`` over the measurement window, per Ts.
    order_s, order_sdot : numpy.ndarray, shape ``...``
        Least-squares slopes of ``log sup|s|`` and ``log sup|ṡ|`` against ``log Ts``.
    predicted_s, predicted_sdot : numpy.ndarray, shape ``...``
        The orders :func:`predicted_orders` gives for the unperturbed loop.
    """

    Ts: np.ndarray
    lam: np.ndarray
    L: np.ndarray
    s_max: np.ndarray
    sdot_max: np.ndarray
    order_s: np.ndarray
    order_sdot: np.ndarray
    predicted_s: np.ndarray
    predicted_sdot: np.ndarray


def predicted_orders(lam):
    """Accuracy orders that homogeneity gives the unperturbed sampled loop: ``(−1/λ, −(1+λ)/λ)``.

    ``sup|s| ∝ Ts^(−1/λ)`` and ``sup|ṡ| ∝ Ts^(−(1+λ)/λ)``: at λ = −1/2, the
    orders 2 and 1 of the super-twisting algorithm; larger as λ → 0. With a
    perturbation of bounded derivative they hold at λ = −1/2 only (see the
    module's description).

    Parameters
    ----------
    lam : float or array_like
        λ, each in [−1/2, 0).

    Returns
    -------
    order_s, order_sdot : numpy.ndarray
        Shaped like ``lam``.

    Examples
    --------
    >>> [o.tolist() for o in predicted_orders([-0.5, -0.25])]
    [[2.0, 4.0], [1.0, 3.0]]
    """
    lam = _lams(lam)
    return -1.0 / lam, -(1.0 + lam) / lam


def fit_order(Ts, values):
    """Least-squares slope of ``log values`` against ``log Ts``, along the first axis.

    Parameters
    ----------
    Ts : (n,) array_like
        Sample times, positive, at least two distinct.
    values : (n, ...) array_like
        Positive values, one row per sample time.

    Returns
    -------
    numpy.ndarray, shape ``values.shape[1:]``
        The fitted exponents p of ``values ≈ C·Ts^p``.

    Raises
    ------
    ValueError
        If a sample time or a value is not positive, or the shapes disagree.
    """
    Ts = v.all_finite(v.as_array(Ts, "Ts"), "Ts")
    values = v.as_array(values, "values")
    if Ts.ndim != 1 or len(np.unique(Ts)) < 2 or np.any(Ts <= 0):
        raise ValueError(f"Ts: expected a vector of two or more distinct positive times, got {Ts.tolist()}")
    if values.shape[:1] != Ts.shape:
        raise ValueError(f"values: expected a first axis of length {len(Ts)}, got shape {values.shape}")
    if not np.all(values > 0):
        raise ValueError("values: expected positive values (a logarithm is fitted), got "
                         f"{values.min()!r} as the smallest")
    x = np.log(Ts) - np.log(Ts).mean()
    y = np.log(values)
    x = x.reshape((-1,) + (1,) * (y.ndim - 1))
    return np.sum(x * (y - y.mean(axis=0)), axis=0) / np.sum(x**2)


def _law(discretization, Ts, k1, k2, lam):
    """``(s, z) -> (u, z_next)`` of the sampled law, elementwise over the shape of ``lam``."""
    if discretization == "euler":
        return lambda s, z: update("euler", s, z, Ts, k1, k2, lam)
    f = update_function(discretization, Ts, k1, k2, lam.ravel())  # one graph, one λ per entry

    def step(s, z):
        u, z_next = f(s.ravel(), z.ravel())
        return np.asarray(u).reshape(lam.shape), np.asarray(z_next).reshape(lam.shape)
    return step


def sampled_sup(lam, Ts, k1, k2, L=0.0, omega=2.0, T=16.0, s0=1.0, substeps=4, windows=None,
                discretization="euler"):
    """Run the sampled loop and return the suprema of ``|s|`` and ``|ṡ|`` over time windows.

    All ``(λ, L)`` pairs run at once (numpy broadcasting), from ``s = s0``,
    ``z = 0``, for ``round(T/Ts)`` samples. Within each sample interval the
    exact solution is evaluated at ``substeps`` equally spaced points (the
    interval's end included, ``ṡ`` also at its start): the suprema are those
    of the continuous-time signals up to that resolution.

    Parameters
    ----------
    lam : float or array_like
        λ, each in [−1/2, 0); λ = −1/2 is the super-twisting algorithm.
    Ts : float
        Sample time [s], positive.
    k1, k2 : float
        Gains of the law, positive.
    L : float or array_like
        Amplitude of the perturbation's derivative ``ρ̇ = L sin ωt``, each
        non-negative; broadcast with ``lam``.
    omega : float
        Angular frequency of the perturbation [rad/s], positive.
    T : float
        Duration of the run [s]; at least two samples.
    s0 : float
        Initial sliding variable; ``z`` starts at zero.
    substeps : int
        Points per sample interval at which the suprema are taken, >= 1.
    windows : sequence of (float, float), optional
        Time windows ``(t0, t1)``, ``0 <= t0 < t1 <= T``, over which the suprema
        are taken; ``((T/2, T),)`` by default. A sample interval counts when it
        lies in the window.
    discretization : {"euler", "implicit", "proper"}
        How the controller samples its law (see
        :mod:`flexexo.control.discretization`); ``"euler"``, the paper's, by default.
        The plant is integrated exactly between samples whatever the law.

    Returns
    -------
    SampledSup

    Raises
    ------
    ValueError
        If an argument is outside the ranges above.

    Examples
    --------
    Halving the sample time of the super-twisting loop divides ``sup|s|`` by 2²:

    >>> a, b = (sampled_sup(-0.5, ts, 40.0, 200.0, T=8.0).s_max[0] for ts in (0.01, 0.005))
    >>> round(float(a / b), 3)
    4.0
    """
    lam = _lams(lam)
    L = v.all_finite(v.as_array(L, "L"), "L")
    if np.any(L < 0):
        raise ValueError(f"L: expected non-negative amplitudes, got {L.tolist()}")
    Ts, k1, k2 = v.positive(Ts, "Ts"), v.positive(k1, "k1"), v.positive(k2, "k2")
    omega, T, s0 = v.positive(omega, "omega"), v.positive(T, "T"), v.finite(s0, "s0")
    if isinstance(substeps, (bool, np.bool_)) or int(substeps) != substeps or substeps < 1:
        raise ValueError(f"substeps: expected an integer >= 1, got {substeps!r}")
    n = int(round(T / Ts))
    if n < 2:
        raise ValueError(f"T: expected at least two samples of Ts = {Ts!r}, got T = {T!r}")
    v.choice(discretization, "discretization", set(DISCRETIZATIONS))
    windows = ((T / 2, T),) if windows is None else tuple(tuple(map(float, w)) for w in windows)
    if not windows or any(len(w) != 2 or not (0 <= w[0] < w[1] <= T) for w in windows):
        raise ValueError(f"windows: expected pairs (t0, t1) with 0 <= t0 < t1 <= T = {T!r}, got {windows!r}")
    # sample interval k, [k·Ts, (k+1)·Ts], counts in window (t0, t1) when it lies inside it
    spans = [(math.ceil(t0 / Ts - 1e-9), math.floor(t1 / Ts + 1e-9)) for t0, t1 in windows]

    lam, L = np.broadcast_arrays(lam, L)
    amp = L / omega                                  # ρ(t) = amp·(1 − cos ωt)
    s, z = np.full(lam.shape, s0), np.zeros(lam.shape)
    s_max = np.zeros((len(windows),) + lam.shape)
    sdot_max = np.zeros_like(s_max)
    tau = Ts * np.arange(1, substeps + 1) / substeps
    law = _law(discretization, Ts, k1, k2, lam)
    first = min(k0 for k0, _ in spans)
    for k in range(n):
        t = k * Ts
        u, z_next = law(s, z)
        if k >= first:
            # exact: s(t + τ) = s_k + τ u_k + ∫ρ, ṡ(t + τ) = u_k + ρ(t + τ)
            s_in = s[..., None] + tau * u[..., None] + amp[..., None] * (
                tau - 2.0 / omega * np.cos(omega * (t + tau / 2)) * np.sin(omega * tau / 2))
            rho = amp[..., None] * (1.0 - np.cos(omega * (t + np.concatenate([[0.0], tau]))))
            a_s, a_d = np.abs(s_in).max(axis=-1), np.abs(u[..., None] + rho).max(axis=-1)
            for w, (k_start, k_end) in enumerate(spans):
                if k_start <= k < k_end:
                    s_max[w] = np.maximum(s_max[w], a_s)
                    sdot_max[w] = np.maximum(sdot_max[w], a_d)
        z = z_next  # computed from s_k, before s moves on
        s = s + Ts * u + amp * (Ts - 2.0 / omega * np.cos(omega * (t + Ts / 2)) * np.sin(omega * Ts / 2))
    return SampledSup(s_max, sdot_max, windows, Ts)


def accuracy_orders(lam, Ts, k1, k2, L=0.0, **kwargs) -> AccuracyOrders:
    """Measured accuracy orders of ``sup|s|`` and ``sup|ṡ|`` against the sample time.

    Runs :func:`sampled_sup` at each sample time and fits the log-log slopes
    (:func:`fit_order`) over its measurement window.

    Parameters
    ----------
    lam : float or array_like
        λ, each in [−1/2, 0).
    Ts : (n,) array_like
        Sample times [s], positive, at least two distinct.
    k1, k2 : float
        Gains of the law, positive.
    L : float or array_like
        Amplitude of the perturbation's derivative, broadcast with ``lam``.
    **kwargs
        Passed to :func:`sampled_sup` (``omega``, ``T``, ``s0``,
        ``substeps``, one window as ``windows``).

    Returns
    -------
    AccuracyOrders

    Raises
    ------
    ValueError
        If an argument is outside its range, or ``windows`` names more than one window.
    """
    Ts = v.all_finite(v.as_array(Ts, "Ts"), "Ts")
    if Ts.ndim != 1 or len(np.unique(Ts)) < 2:
        raise ValueError(f"Ts: expected a vector of two or more distinct sample times, got {Ts.tolist()}")
    if kwargs.get("windows") is not None and len(kwargs["windows"]) != 1:
        raise ValueError(f"windows: expected one window, got {kwargs['windows']!r}")
    runs = [sampled_sup(lam, ts, k1, k2, L, **kwargs) for ts in Ts]
    s_max = np.stack([r.s_max[0] for r in runs])
    sdot_max = np.stack([r.sdot_max[0] for r in runs])
    lam_b, L_b = np.broadcast_arrays(_lams(lam), v.as_array(L, "L"))
    ps, pd = predicted_orders(lam_b)
    return AccuracyOrders(Ts, lam_b, L_b, s_max, sdot_max, fit_order(Ts, s_max),
                          fit_order(Ts, sdot_max), ps, pd)
