"""Lemmas 1–4 of the paper, sampled, and Lemma 4's constants maximized on the homogeneous sphere.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from flexexo.analysis.lyapunov.homogeneity import H, V, Vdot, _lam_open, dV_dgamma2, spow

__all__ = ["sample_lemma1", "sample_lemma2", "sample_lemma3", "max_ratio", "lemma4_constants",
           "max_vdot_over_h"]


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
