"""Lemmas 1–4 of the paper, sampled, and Lemma 4's constants maximized on the homogeneous sphere.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from flexexo.analysis.lyapunov.homogeneity import (H, V, Vdot, _lam_open, dV_dgamma2, spow,
                                                   vector_field)

__all__ = ["sample_lemma1", "sample_lemma2", "sample_lemma3", "max_ratio", "lemma4_constants",
           "max_vdot_over_h", "sphere_points", "vdot_over_h_on_sphere"]


def sample_lemma1(rng, n=20000, h=None):
    """Lemma 1: ``|⌈a⌋^h − ⌈b⌋^h| ≤ 2^(1−h)|a − b|^h``, 0 < h ≤ 1. Returns the worst ratio lhs/rhs and its point.

    ``a`` and ``b`` are drawn from N(0, 3²).

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the random points.
    n : int
        Number of points.
    h : float, optional
        The exponent, in (0, 1] (not checked); drawn uniformly in
        [0.01, 1) for each point by default.

    Returns
    -------
    ratio : float
        Largest lhs/rhs over the points; <= 1 where the lemma holds.
    point : dict
        ``{"a", "b", "h"}`` of that point.
    """
    a, b = rng.normal(0, 3, n), rng.normal(0, 3, n)
    h = rng.uniform(0.01, 1.0, n) if h is None else np.full(n, h)
    lhs = np.abs(spow(a, h) - spow(b, h))
    rhs = 2 ** (1 - h) * np.abs(a - b) ** h
    ratio = lhs / rhs
    i = int(np.argmax(ratio))
    return float(ratio[i]), {"a": float(a[i]), "b": float(b[i]), "h": float(h[i])}


def sample_lemma2(rng, n=20000, exponent="g"):
    """Lemma 2 with ``|a−b|^p``, p = g (the consistent reading) or the printed h.

    ``|⌈a⌋^g − ⌈b⌋^g| ≤ g(2^(g−2) + 2)(|a − b|^p + |a − b||b|^(g−1))`` for g ≥ 1.
    With ``exponent="h"`` the printed symbol h, undefined in the lemma, is drawn in (0, 1].

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the random points.
    n : int
        Number of points.
    exponent : {"g", "h"}
        ``p = g`` or the printed h, drawn uniformly in [0.01, 1); any value
        other than ``"g"`` is taken as ``"h"``.

    Returns
    -------
    ratio : float
        Largest lhs/rhs over the points (``g`` uniform in [1, 4), ``a``,
        ``b`` from N(0, 3²)); <= 1 where the lemma holds.
    point : dict
        ``{"a", "b", "g", "p"}`` of that point.
    """
    a, b = rng.normal(0, 3, n), rng.normal(0, 3, n)
    g = rng.uniform(1.0, 4.0, n)
    p = g if exponent == "g" else rng.uniform(0.01, 1.0, n)
    lhs = np.abs(spow(a, g) - spow(b, g))
    rhs = g * (2 ** (g - 2) + 2) * (np.abs(a - b) ** p + np.abs(a - b) * np.abs(b) ** (g - 1))
    ratio = lhs / rhs
    i = int(np.argmax(ratio))
    return float(ratio[i]), {"a": float(a[i]), "b": float(b[i]), "g": float(g[i]), "p": float(p[i])}


def sample_lemma3(rng, n=20000, printed=True):
    """Lemma 3 (weighted Young inequality), printed with ``h^(α/β)`` or corrected ``h^(−α/β)``.

    ``|a|^α |b|^β ≤ α/(α+β) h |a|^(α+β) + β/(α+β) h^(±α/β) |b|^(α+β)``.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the random points.
    n : int
        Number of points.
    printed : bool
        True for the printed exponent ``α/β``, False for ``−α/β``.

    Returns
    -------
    ratio : float
        Largest lhs/rhs over the points (α, β uniform in [0.1, 3),
        ``log h`` uniform in [−3, 3), ``a``, ``b`` from N(0, 3²)); <= 1
        where the inequality holds.
    point : dict
        ``{"a", "b", "alpha", "beta", "h"}`` of that point.
    """
    a, b = rng.normal(0, 3, n), rng.normal(0, 3, n)
    al, be = rng.uniform(0.1, 3, n), rng.uniform(0.1, 3, n)
    h = np.exp(rng.uniform(-3, 3, n))
    expo = al / be if printed else -al / be
    lhs = np.abs(a) ** al * np.abs(b) ** be
    rhs = al / (al + be) * h * np.abs(a) ** (al + be) + be / (al + be) * h ** expo * np.abs(b) ** (al + be)
    ratio = lhs / rhs
    i = int(np.argmax(ratio))
    return float(ratio[i]), {"a": float(a[i]), "b": float(b[i]), "alpha": float(al[i]),
                             "beta": float(be[i]), "h": float(h[i])}


def _sphere(lam, phi):
    """Points of the homogeneous unit sphere ``|γ1|^2 + |γ2|^(2/(1+λ)) = 1``."""
    c, s = np.cos(phi), np.sin(phi)
    return np.array([c, spow(s, 1 + lam)])


def sphere_points(lam, phi):
    """Points of the homogeneous unit sphere ``|γ1|² + |γ2|^(2/(1+λ)) = 1``, by angle.

    The angle is that of the unit circle in the weighted coordinates
    ``(γ1, ⌈γ2⌋^(1/(1+λ)))``: ``γ1 = cos φ``, ``γ2 = ⌈sin φ⌋^(1+λ)``. Every
    point other than the origin is the dilation of exactly one of them.

    Parameters
    ----------
    lam : float
        λ, in [−1/2, 0) for the paper's analysis (not checked here).
    phi : array_like
        Angles [rad], any shape.

    Returns
    -------
    numpy.ndarray, shape ``(2,) + phi.shape``
        ``(γ1, γ2)`` at each angle (dimensionless, like ``s`` and ``z/k1``
        on the unit sphere).

    Examples
    --------
    >>> sphere_points(-0.3, [0.0, np.pi / 2]).round(12).tolist()
    [[1.0, 0.0], [0.0, 1.0]]
    """
    return _sphere(lam, np.asarray(phi, dtype=float))


def vdot_over_h_on_sphere(lam, k1, k2, coef=None, n=721):
    """``V̇/H`` along the homogeneous unit sphere, by angle (the curve whose maximum decides Eq. (24)).

    ``V̇/H`` has degree 0, so its values on the sphere are all its values:
    ``V`` decreases everywhere if and only if the curve stays below 0, and
    Eq. (24), ``V̇ ≤ −H``, holds if and only if it stays at or below −1.
    Its maximum is :func:`max_vdot_over_h` (which refines it locally).

    Parameters
    ----------
    lam : float
        λ in (−1/2, 0).
    k1, k2 : float
        Reaching-law gains, positive.
    coef : float, optional
        Coefficient c of ``P2``; Eq. (17)'s ``(1+2λ)/2`` by default, Eq. (30)'s
        is ``(1+λ)/2``.
    n : int
        Number of angles, evenly spaced over [0, 2π] (both ends included).

    Returns
    -------
    phi : numpy.ndarray, shape (n,)
        Angles [rad] of :func:`sphere_points`.
    ratio : numpy.ndarray, shape (n,)
        ``V̇/H`` at those points (dimensionless; ``V̇ = ∇V·f`` along Eq. (13)
        without perturbation, with the gradient in closed form, so exact also
        on the axis ``γ2 = 0``, where the central differences of
        :func:`~flexexo.analysis.lyapunov.Vdot` are not).

    Raises
    ------
    ValueError
        If ``lam`` is outside (−1/2, 0).

    Examples
    --------
    >>> phi, r = vdot_over_h_on_sphere(-0.3, 40.0, 200.0, coef=0.35, n=181)
    >>> phi.shape, bool(r.max() <= -1)
    ((181,), True)
    """
    lam = _lam_open(lam)
    phi = np.linspace(0.0, 2 * np.pi, int(n))
    g = _sphere(lam, phi)
    f = vector_field(g, lam, k1, k2)
    vdot = (g[0] - spow(g[1], 1 / (1 + lam))) * f[0] + dV_dgamma2(g, lam, coef) * f[1]
    return phi, vdot / H(g, lam)


def max_ratio(num, den, lam, n=20001):
    """``max num/den`` over the homogeneous unit sphere (both of the same degree), refined locally.

    The sphere ``|γ1|² + |γ2|^(2/(1+λ)) = 1`` is sampled at ``n`` angles; the
    best is refined by Nelder–Mead.

    Parameters
    ----------
    num, den : callable
        ``f(g) -> values`` for points ``g`` of shape (2, m) (and (2,)).
    lam : float
        λ, in [−1/2, 0) for the paper's analysis (not checked here).
    n : int
        Number of sample angles on the sphere.

    Returns
    -------
    float
        The largest ratio found (non-finite ratios are skipped).
    """
    phi = np.linspace(0, 2 * np.pi, n)
    vals = num(_sphere(lam, phi)) / den(_sphere(lam, phi))
    vals = np.where(np.isfinite(vals), vals, -np.inf)
    i = int(np.argmax(vals))
    res = minimize(lambda x: -(num(_sphere(lam, x[0])) / den(_sphere(lam, x[0]))),
                   [phi[i]], method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-14})
    best = max(vals[i], -res.fun)
    return float(best)


def lemma4_constants(lam, coef=None):
    """α of Eq. (27) and β of Eq. (29) (with the consistent power ``V^((2+λ)/2)``).

    Parameters
    ----------
    lam : float
        λ in (−1/2, 0).
    coef : float, optional
        Coefficient c of ``P2`` in the V the constants are for; Eq. (17)'s
        ``(1+2λ)/2`` by default, Eq. (30)'s is ``(1+λ)/2``.

    Returns
    -------
    alpha : float
        ``max |∂V/∂γ2| / H^((1−λ)/(2+λ))`` on the homogeneous sphere.
    beta : float
        ``max V^((2+λ)/2) / H`` on the homogeneous sphere.

    Raises
    ------
    ValueError
        If ``lam`` is outside (−1/2, 0), where :func:`H` is not defined.
    """
    lam = _lam_open(lam)
    alpha = max_ratio(lambda g: np.abs(dV_dgamma2(g, lam, coef)),
                      lambda g: H(g, lam) ** ((1 - lam) / (2 + lam)), lam)
    beta = max_ratio(lambda g: V(g, lam, coef) ** ((2 + lam) / 2), lambda g: H(g, lam), lam)
    return alpha, beta


def max_vdot_over_h(lam, k1, k2, coef=None):
    """``max V̇/H`` on the homogeneous sphere, hence everywhere (both have degree 2 + λ).

    The proof needs Eq. (24), ``V̇ ≤ −H`` without perturbation: it holds for
    this V and these gains if and only if the value is at most −1; V decreases
    everywhere if and only if it is negative. The decay constant of
    ``V̇ ≤ −c·H`` is minus this value.

    Parameters
    ----------
    lam : float
        λ in (−1/2, 0).
    k1, k2 : float
        Reaching-law gains, positive.
    coef : float, optional
        Coefficient c of ``P2``; Eq. (17)'s ``(1+2λ)/2`` by default, Eq. (30)'s
        is ``(1+λ)/2``.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If ``lam`` is outside (−1/2, 0).
    """
    lam = _lam_open(lam)
    return max_ratio(lambda g: Vdot(g, lam, k1, k2, coef), lambda g: H(g, lam), lam)
