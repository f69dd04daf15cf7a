"""Numerical checks of the paper's stability analysis (Section 3).

The closed loop on the sliding variable, Eq. (13), in the coordinates
``γ1 = s``, ``γ2 = z / k1``:

    γ̇1 = k1 (γ2 − ⌈γ1⌋^(1+λ)),   γ̇2 = −(k2/k1) ⌈γ1⌋^(1+2λ) + φ̇(t)/k1,

with ``⌈a⌋^p = |a|^p sign(a)``. Everything here is numeric (numpy/scipy):
homogeneity degrees fitted from dilated points, the lemmas sampled, each step
of the proof where a lemma is applied (Eqs. 15–28) sampled as printed, the
constants of Lemma 4 maximized on the homogeneous sphere, Theorem 1's bound,
and the ultimate bounds that simulation gives. For λ = −1/2, the
super-twisting algorithm: its published gain conditions (as reached), the
feasibility boundary of the quadratic-Lyapunov LMI in closed form, and the
worst-case perturbation's half-turn, in closed form and simulated.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import schur
from scipy.optimize import minimize

from flexexo import _validation as v

__all__ = ["spow", "vector_field", "V", "P1", "P2", "H", "dV_dgamma2", "Vdot", "fit_degree",
           "fit_field_degree", "weights", "sample_lemma1", "sample_lemma2", "sample_lemma3",
           "max_ratio", "lemma4_constants", "max_vdot_over_h", "theorem1_bound",
           "convergence_time_bound", "convergence_time", "ultimate_bounds", "balance_scaling",
           "quasi_static_rate", "ProofStep", "StepCheck", "PROOF_STEPS", "proof_points",
           "proof_step_sides", "proof_step_margin", "check_proof_step", "eps1_min", "eps23_min",
           "proof_gain_condition", "proof_k1_min", "moreno_osorio_condition", "sta_lmi_boundary",
           "sta_lmi_certificate", "sta_lmi_boundary_numeric", "STA_PERTURBATIONS", "sta_half_turn",
           "sta_worst_case_boundary", "sta_worst_case_run"]


def _lam(lam):
    lam = v.finite(lam, "lam")
    if not (-0.5 <= lam < 0):
        raise ValueError(f"lam: expected a value in [-1/2, 0), got {lam!r}")
    return lam


def _lam_open(lam):
    """λ for what divides by 1 + 2λ: H of Eq. (24), Lemma 4's constants, Theorem 1, the balance."""
    lam = v.finite(lam, "lam")
    if not (-0.5 < lam < 0):
        # The paper itself states λ in (−1/2, 0) after Eq. (9); at −1/2 these are not defined,
        # and a limit λ → −1/2 of Theorem 1's bounds is no statement about the super-twisting loop.
        why = (" (at λ = −1/2, the super-twisting algorithm, the exponents (2+λ)/(1+2λ) of H "
               "in Eq. (24) and 1/(1+2λ) of Theorem 1 are infinite: that case needs another "
               "Lyapunov function, see sta_lmi_boundary)") if lam == -0.5 else ""
        raise ValueError(f"lam: expected a value in (-1/2, 0){why}, got {lam!r}")
    return lam


def spow(a, p):
    """``⌈a⌋^p = |a|^p · sign(a)``.

    Parameters
    ----------
    a : array_like
        Base, any shape.
    p : float or array_like
        Exponent, broadcast with ``a``.

    Returns
    -------
    numpy.ndarray
        Elementwise ``|a|^p·sign(a)``, with ``⌈0⌋^p = 0``.

    Examples
    --------
    >>> spow([-4.0, 0.0, 9.0], 0.5).tolist()
    [-2.0, 0.0, 3.0]
    """
    a = np.asarray(a, dtype=float)
    return np.abs(a) ** p * np.sign(a)


def weights(lam: float):
    """Dilation weights ``(1, 1 + λ)`` of ``(γ1, γ2)``.

    Parameters
    ----------
    lam : float
        λ in [−1/2, 0).

    Returns
    -------
    numpy.ndarray, shape (2,)

    Raises
    ------
    ValueError
        If ``lam`` is outside [−1/2, 0).
    """
    return np.array([1.0, 1.0 + _lam(lam)])


def vector_field(g, lam, k1, k2):
    """Right-hand side of Eq. (13) without perturbation; ``g`` of shape (2, …).

    Parameters
    ----------
    g : (2, ...) array_like
        Points ``(γ1, γ2) = (s, z/k1)``, one per trailing index.
    lam : float
        λ, in [−1/2, 0) for the paper's analysis (not checked here).
    k1, k2 : float
        Reaching-law gains, positive.

    Returns
    -------
    numpy.ndarray, shape like ``g``
        ``(γ̇1, γ̇2) = (k1(γ2 − ⌈γ1⌋^(1+λ)), −(k2/k1)⌈γ1⌋^(1+2λ))``.
    """
    g1, g2 = g
    return np.array([k1 * (g2 - spow(g1, 1 + lam)), -(k2 / k1) * spow(g1, 1 + 2 * lam)])


def P1(g, lam, coef=None):
    """``½(γ1 − ⌈γ2⌋^(1/(1+λ)))²`` of Eq. (17).

    Parameters
    ----------
    g : (2, ...) array_like
        Points ``(γ1, γ2) = (s, z/k1)``, one per trailing index.
    lam : float
        λ, in [−1/2, 0) for the paper's analysis (not checked here).
    coef : float, optional
        Ignored: accepted so that ``P1``, ``P2`` and ``V`` share one signature.

    Returns
    -------
    numpy.ndarray, shape ``g.shape[1:]``
    """
    g1, g2 = g
    return 0.5 * (g1 - spow(g2, 1 / (1 + lam))) ** 2


def P2(g, lam, coef=None):
    """``c · |γ2|^(2/(1+λ))``; Eq. (17) prints ``c = (1+2λ)/2``, Eq. (30) ``(1+λ)/2``.

    Parameters
    ----------
    g : (2, ...) array_like
        Points ``(γ1, γ2) = (s, z/k1)``, one per trailing index.
    lam : float
        λ, in [−1/2, 0) for the paper's analysis (not checked here).
    coef : float, optional
        Coefficient c of ``P2``; Eq. (17)'s ``(1+2λ)/2`` by default, Eq. (30)'s
        is ``(1+λ)/2``.

    Returns
    -------
    numpy.ndarray, shape ``g.shape[1:]``
    """
    coef = (1 + 2 * lam) / 2 if coef is None else coef
    return coef * np.abs(g[1]) ** (2 / (1 + lam))


def V(g, lam, coef=None):
    """Lyapunov function of Eq. (17).

    ``V = P1 + P2``, homogeneous of degree 2 under :func:`weights`.

    Parameters
    ----------
    g : (2, ...) array_like
        Points ``(γ1, γ2) = (s, z/k1)``, one per trailing index.
    lam : float
        λ, in [−1/2, 0) for the paper's analysis (not checked here).
    coef : float, optional
        Coefficient c of ``P2``; Eq. (17)'s ``(1+2λ)/2`` by default, Eq. (30)'s
        is ``(1+λ)/2``.

    Returns
    -------
    numpy.ndarray, shape ``g.shape[1:]``
    """
    return P1(g, lam) + P2(g, lam, coef)


def _eta(g, lam):
    g1, g2 = g
    eta1 = -spow(g1, 1 + lam) + g2
    eta2 = -spow(g2, (1 + 2 * lam) / (1 + lam))
    return eta1, eta2


def H(g, lam):
    """``|η1|^((2+λ)/(1+λ)) + |η2|^((2+λ)/(1+2λ))`` of Eq. (24).

    With ``η1 = γ2 − ⌈γ1⌋^(1+λ)`` and ``η2 = −⌈γ2⌋^((1+2λ)/(1+λ))``.

    Parameters
    ----------
    g : (2, ...) array_like
        Points ``(γ1, γ2) = (s, z/k1)``, one per trailing index.
    lam : float
        λ in (−1/2, 0).

    Returns
    -------
    numpy.ndarray, shape ``g.shape[1:]``

    Raises
    ------
    ValueError
        If ``lam`` is outside (−1/2, 0); at λ = −1/2 the exponent
        ``(2+λ)/(1+2λ)`` is infinite.
    """
    lam = _lam_open(lam)
    e1, e2 = _eta(g, lam)
    return np.abs(e1) ** ((2 + lam) / (1 + lam)) + np.abs(e2) ** ((2 + lam) / (1 + 2 * lam))


def dV_dgamma2(g, lam, coef=None):
    """∂V/∂γ2, analytically.

    Parameters
    ----------
    g : (2, ...) array_like
        Points ``(γ1, γ2) = (s, z/k1)``, one per trailing index.
    lam : float
        λ, in [−1/2, 0) for the paper's analysis (not checked here).
    coef : float, optional
        Coefficient c of ``P2``; Eq. (17)'s ``(1+2λ)/2`` by default, Eq. (30)'s
        is ``(1+λ)/2``.

    Returns
    -------
    numpy.ndarray, shape ``g.shape[1:]``
    """
    coef = (1 + 2 * lam) / 2 if coef is None else coef
    g1, g2 = g
    r = 1 / (1 + lam)
    d_p1 = -(g1 - spow(g2, r)) * r * np.abs(g2) ** (r - 1)
    d_p2 = coef * 2 * r * spow(g2, 2 * r - 1)
    return d_p1 + d_p2


def Vdot(g, lam, k1, k2, coef=None, h=1e-7):
    """V̇ along Eq. (13) without perturbation (central differences of V).

    Parameters
    ----------
    g : (2, ...) array_like
        Points ``(γ1, γ2) = (s, z/k1)``, one per trailing index.
    lam : float
        λ, in [−1/2, 0) for the paper's analysis (not checked here).
    k1, k2 : float
        Reaching-law gains, positive.
    coef : float, optional
        Coefficient c of ``P2``; Eq. (17)'s ``(1+2λ)/2`` by default, Eq. (30)'s
        is ``(1+λ)/2``.
    h : float
        Relative step of the central differences: ``h·max(1, |γi|)``.

    Returns
    -------
    numpy.ndarray, shape ``g.shape[1:]``
        ``∇V · f`` with ``f`` from :func:`vector_field`.
    """
    f = vector_field(g, lam, k1, k2)
    g = np.asarray(g, dtype=float)
    out = 0.0
    for i in range(2):
        e = np.zeros_like(g)
        e[i] = h * np.maximum(1.0, np.abs(g[i]))
        out = out + (V(g + e, lam, coef) - V(g - e, lam, coef)) / (2 * e[i]) * f[i]
    return out


def fit_degree(fun, w, points, ks=(0.5, 0.8, 1.25, 2.0, 4.0)):
    """Least-squares homogeneity degree of a scalar function.

    Fits ``j`` in ``log|f(Δ_k x)| − log|f(x)| = j log k`` over the given
    points and dilation factors, with ``Δ_k x = (k^{w_1} x_1, …)``.

    Parameters
    ----------
    fun : callable
        ``fun(points) -> (m,)`` values, vectorized over the points.
    w : (d,) array_like
        Dilation weights, e.g. :func:`weights`.
    points : (d, m) array_like
        Points, one per column; those where ``|fun| <= 1e-12`` are skipped.
    ks : sequence of float
        Dilation factors, positive and not 1.

    Returns
    -------
    degree : float
    residual : float
        Largest deviation of a single ratio from the fitted degree.
    """
    points = np.asarray(points, dtype=float)
    w = np.asarray(w, dtype=float)[:, None]
    base = np.abs(fun(points))
    keep = base > 1e-12
    xs, ys = [], []
    for k in ks:
        val = np.abs(fun(points * k ** w))
        xs.append(np.full(keep.sum(), math.log(k)))
        ys.append(np.log(val[keep]) - np.log(base[keep]))
    x, y = np.concatenate(xs), np.concatenate(ys)
    j = float(np.dot(x, y) / np.dot(x, x))
    return j, float(np.max(np.abs(y - j * x) / np.abs(x)))


def fit_field_degree(field, w, points, ks=(0.5, 0.8, 1.25, 2.0, 4.0)):
    """Degree ``d`` of a vector field: ``f_i(Δ_k x) = k^{d + w_i} f_i(x)``, fitted per component.

    Parameters
    ----------
    field : callable
        ``field(points) -> (d, m)``, vectorized over the points.
    w : (d,) array_like
        Dilation weights, e.g. :func:`weights`.
    points : (d, m) array_like
        Points, one per column.
    ks : sequence of float
        Dilation factors, positive and not 1.

    Returns
    -------
    list of (float, float)
        Per component ``i``, the fitted degree ``d`` (the degree of ``f_i``
        minus ``w_i``) and the residual of :func:`fit_degree`.
    """
    w = np.asarray(w, dtype=float)
    out = []
    for i in range(len(w)):
        j, res = fit_degree(lambda p: field(p)[i], w, points, ks)
        out.append((j - w[i], res))
    return out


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


# --------------------------------------------------------------------------------------------
# The lemmas where the proof applies them: Eqs. (15)-(28), each inequality as printed, sampled.

def _coef17(lam):
    """The P2 coefficient of Eq. (17)."""
    return (1 + 2 * lam) / 2


def _coef30(lam):
    """The P2 coefficient of Eq. (30)."""
    return (1 + lam) / 2


@dataclass(frozen=True)
class ProofStep:
    """One inequality of the proof of Theorem 1, in one reading.

    Attributes
    ----------
    key : str
        Name used by :func:`proof_step_sides` and :func:`check_proof_step`.
    where : str
        The equation of the paper, e.g. ``"Eq. (15)"``.
    uses : str
        What the paper says it follows from ("Lemma 1", "(19) and (20)", ...).
    statement : str
        The inequality checked, ``lhs ≤ rhs``, in this reading.
    reading : str
        ``"as printed"``, or what is read differently from the print and why.
    """

    key: str
    where: str
    uses: str
    statement: str
    reading: str


def _etas(p):
    """η1…η3 of Eq. (14), η4 as printed and corrected, and the exponents the proof uses."""
    g1, g2, lam = p["g1"], p["g2"], p["lam"]
    r, h = 1 / (1 + lam), (1 + 2 * lam) / (1 + lam)
    e1 = -spow(g1, 1 + lam) + g2
    e2 = -spow(g2, h)
    e3 = -spow(g1, 1 + 2 * lam) + spow(g2, h)
    return {"e1": e1, "e2": e2, "e3": e3,
            "e4_printed": -e1 + spow(g2, r),       # Eq. (14) as printed
            "e4": spow(g2, r) - g1,                  # the argument of P1, up to sign
            # |η2|^((2+λ)/(1+2λ)) = |γ2|^((2+λ)/(1+λ)) and |η1|^((2+λ)/(1+λ)): the two terms of H
            "u": np.abs(g2) ** ((2 + lam) / (1 + lam)), "w": np.abs(e1) ** ((2 + lam) / (1 + lam))}


def _rates(p):
    """γ̇1, γ̇2 of Eq. (13) with the perturbation ``phidot``."""
    g1, g2, lam, k1, k2 = p["g1"], p["g2"], p["lam"], p["k1"], p["k2"]
    return (k1 * (g2 - spow(g1, 1 + lam)),
            -(k2 / k1) * spow(g1, 1 + 2 * lam) + p["phidot"] / k1)


def _dP1(p):
    """(∂P1/∂γ1, ∂P1/∂γ2), analytically."""
    g1, g2, lam = p["g1"], p["g2"], p["lam"]
    r = 1 / (1 + lam)
    e = g1 - spow(g2, r)
    return e, -e * r * np.abs(g2) ** (r - 1)


def _dP2(p, coef):
    """∂P2/∂γ2 for ``P2 = coef·|γ2|^(2/(1+λ))``."""
    lam = p["lam"]
    return coef * 2 / (1 + lam) * spow(p["g2"], (1 - lam) / (1 + lam))


def _Pdot1(p):
    d1, d2 = _dP1(p)
    g1dot, g2dot = _rates(p)
    return d1 * g1dot + d2 * g2dot


def _Pdot2(p, coef):
    return _dP2(p, coef) * _rates(p)[1]


def _zeta16(lam):
    """ζ of Eq. (16): Lemma 2's constant g(2^(g−2) + 2) at g = 1/(1+λ)."""
    return (2 ** ((-1 - 2 * lam) / (1 + lam)) + 2) / (1 + lam)


def _eq16(p, e4, second):
    lam, e = p["lam"], _etas(p)["e1"]
    return np.abs(e4), _zeta16(lam) * (np.abs(e) ** (1 / (1 + lam))
                                       + np.abs(e) * np.abs(second) ** (-lam / (1 + lam)))


def _eq19(p, coef, d_eta2=False):
    lam, k1, k2 = p["lam"], p["k1"], p["k2"]
    e = _etas(p)
    if d_eta2:   # ∂P2/∂η2 taken literally: P2 = coef·|η2|^(2/(1+2λ))
        dpert = coef * 2 / (1 + 2 * lam) * spow(e["e2"], (1 - 2 * lam) / (1 + 2 * lam))
    else:
        dpert = _dP2(p, coef)
    rhs = (-2 * e["u"] - (k2 / k1) * np.abs(e["e2"]) ** ((1 - lam) / (1 + 2 * lam)) * np.sign(e["e2"])
           * e["e3"] + dpert * p["phidot"] / k1)
    return _Pdot2(p, coef), rhs


def _eq20_middle(p):
    lam, k1, k2 = p["lam"], p["k1"], p["k2"]
    e = _etas(p)
    return ((k2 / k1) * np.abs(e["e2"]) ** ((1 - lam) / (1 + 2 * lam)) * 2 ** (-lam / (1 + lam))
            * np.abs(e["e1"]) ** ((1 + 2 * lam) / (1 + lam)))


def _eq20_first(p):
    lam, k1, k2 = p["lam"], p["k1"], p["k2"]
    e = _etas(p)
    return ((k2 / k1) * np.abs(e["e2"]) ** ((1 - lam) / (1 + 2 * lam)) * np.sign(e["e2"]) * e["e3"],
            _eq20_middle(p))


def _single(p, name, what):
    vals = np.unique(np.asarray(p[name], dtype=float))
    if vals.size != 1:
        raise ValueError(f"points: {what} needs points of one {name}, got {vals.size} values")
    return float(vals[0])


def _eps(p, key, default):
    """The ε given, or the least one the step allows (ε2 + ε3 needs one λ and one pair of gains)."""
    val = p.get(key)
    if val is not None:
        return val
    if default is eps1_min:
        return eps1_min(p["lam"], p["k1"], p["k2"])
    return default(*(_single(p, name, "the least ε2 + ε3") for name in ("lam", "k1", "k2")))


def _eq20_second(p):
    e = _etas(p)
    return _eq20_middle(p), 0.5 * e["u"] + _eps(p, "eps1", eps1_min) * e["w"]


def _eq21(p):
    e, coef = _etas(p), _coef30(p["lam"])
    return _Pdot2(p, coef), (-1.5 * e["u"] + _eps(p, "eps1", eps1_min) * e["w"]
                             + _dP2(p, coef) * p["phidot"] / p["k1"])


def _k1_term(p):
    return p["k1"] * 2 ** (p["lam"] / (1 + p["lam"]))


def _eq22(p):
    e = _etas(p)
    eps23 = _eps(p, "eps23", eps23_min)
    return _Pdot1(p), (0.5 * e["u"] + (eps23 - _k1_term(p)) * e["w"]
                       + _dP1(p)[1] * p["phidot"] / p["k1"])


def _Vdot_exact(p, coef):
    return _Pdot1(p) + _Pdot2(p, coef)


def _dV2(p, coef):
    return _dP1(p)[1] + _dP2(p, coef)


def _eq23(p):
    e, coef = _etas(p), _coef30(p["lam"])
    eps = _eps(p, "eps1", eps1_min) + _eps(p, "eps23", eps23_min)
    return _Vdot_exact(p, coef), (-e["u"] + (eps - _k1_term(p)) * e["w"]
                                  + _dV2(p, coef) * p["phidot"] / p["k1"])


def _eq24(p):
    q = dict(p, phidot=np.zeros_like(p["g1"]))
    e = _etas(p)
    return _Vdot_exact(q, _coef30(p["lam"])), -(e["u"] + e["w"])


def _eq25(p):
    # φ = −d2 − c2·d1, so |φ̇| = |ḋ2 + c2 ḋ1| with |ḋ1| ≤ μ1, |ḋ2| ≤ μ2 (Assumption 1)
    c2 = p.get("c2", 1.0)
    return np.abs(p["mu2"] * p["u2"] + c2 * p["mu1"] * p["u1"]), p["mu1"] + p["mu2"]


def _eq28_derived(p):
    """V̇ ≤ −σH outside D1, for the V of Eq. (30), |φ̇| ≤ μ (NaN inside D1)."""
    lam = _single(p, "lam", "the check after Eq. (28), whose α is a constant of λ,")
    coef, sigma, mu = _coef30(lam), p.get("sigma", 0.5), p.get("mu", 1.0)
    alpha, _ = lemma4_constants(lam, coef)
    e = _etas(p)
    Hp = e["u"] + e["w"]
    q = dict(p, phidot=np.clip(p["phidot"], -mu, mu))
    lhs = _Vdot_exact(q, coef)
    outside = Hp >= (alpha * mu / (p["k1"] * (1 - sigma))) ** ((2 + lam) / (1 + 2 * lam))
    return np.where(outside, lhs, np.nan), np.where(outside, -sigma * Hp, np.nan)


def _eq28_printed(p):
    e = _etas(p)
    return -p["lam"] * (e["u"] + e["w"]), np.zeros_like(p["g1"])


def _eq30(p, coef):
    lam = p["lam"]
    g = np.array([p["g1"], p["g2"]])
    return (1 + lam) / 2 * np.abs(p["g2"]) ** (2 / (1 + lam)), V(g, lam, coef(lam))


_STEP_FUNCS = {
    "eq15": lambda p: (np.abs(_etas(p)["e3"]), 2 ** (-p["lam"] / (1 + p["lam"]))
                       * np.abs(_etas(p)["e1"]) ** ((1 + 2 * p["lam"]) / (1 + p["lam"]))),
    "eq16-printed": lambda p: _eq16(p, _etas(p)["e4_printed"], p["k1"] * p["g2"]),
    "eq16-eta4": lambda p: _eq16(p, _etas(p)["e4"], p["k1"] * p["g2"]),
    "eq16-lemma2": lambda p: _eq16(p, _etas(p)["e4"], p["g2"]),
    "eq19-P2-eq17": lambda p: _eq19(p, _coef17(p["lam"])),
    "eq19-P2-eq30": lambda p: _eq19(p, _coef30(p["lam"])),
    "eq19-d-eta2": lambda p: _eq19(p, _coef30(p["lam"]), d_eta2=True),
    "eq20-first": _eq20_first,
    "eq20-second": _eq20_second,
    "eq21": _eq21,
    "eq22": _eq22,
    "eq23": _eq23,
    "eq24": _eq24,
    "eq25": _eq25,
    "eq28-printed": _eq28_printed,
    "eq28-derived": _eq28_derived,
    "eq30-V17": lambda p: _eq30(p, _coef17),
    "eq30-V30": lambda p: _eq30(p, _coef30),
}

_H2 = "|η2|^((2+λ)/(1+2λ))"
_H1 = "|η1|^((2+λ)/(1+λ))"
_EQ19 = ("Eq. (19)", "the derivative of P2 along Eq. (13)")
_S19 = f"Ṗ2 ≤ −2{_H2} − (k2/k1)|η2|^((1−λ)/(1+2λ)) sign(η2) η3 + "
#: The steps checked, in the order of the proof.
PROOF_STEPS = (
    ProofStep("eq15", "Eq. (15)", "Lemma 1, 0 < (1+2λ)/(1+λ) < 1",
              "|η3| ≤ 2^(−λ/(1+λ)) |η1|^((1+2λ)/(1+λ))", "as printed"),
    ProofStep("eq16-printed", "Eq. (16)", "Lemma 4 (as printed)",
              "|η4| ≤ ζ(|η1|^(1/(1+λ)) + |η1||z2|^(−λ/(1+λ)))",
              "as printed: η4 = −η1 + ⌈γ2⌋^(1/(1+λ)) (Eq. 14), z2 = k1γ2"),
    ProofStep("eq16-eta4", "Eq. (16)", "Lemma 2 with g = 1/(1+λ)",
              "|⌈γ2⌋^(1/(1+λ)) − γ1| ≤ ζ(|η1|^(1/(1+λ)) + |η1||z2|^(−λ/(1+λ)))",
              "η4 = ⌈γ2⌋^(1/(1+λ)) − γ1, the argument of P1; z2 = k1γ2 as printed"),
    ProofStep("eq16-lemma2", "Eq. (16)", "Lemma 2 with g = 1/(1+λ)",
              "|⌈γ2⌋^(1/(1+λ)) − γ1| ≤ ζ(|η1|^(1/(1+λ)) + |η1||γ2|^(−λ/(1+λ)))",
              "η4 as above and γ2 in place of z2: Lemma 2 with a = ⌈γ1⌋^(1+λ), b = γ2"),
    ProofStep("eq19-P2-eq17", *_EQ19, f"{_S19}(∂P2/∂γ2) φ̇/k1",
              "P2 of Eq. (17), (1+2λ)/2 |γ2|^(2/(1+λ)); ∂P2/∂η2 read as ∂P2/∂γ2"),
    ProofStep("eq19-P2-eq30", *_EQ19, f"{_S19}(∂P2/∂γ2) φ̇/k1",
              "P2 of Eq. (30), (1+λ)/2 |γ2|^(2/(1+λ)); ∂P2/∂η2 read as ∂P2/∂γ2"),
    ProofStep("eq19-d-eta2", *_EQ19, f"{_S19}(∂P2/∂η2) φ̇/k1",
              "P2 of Eq. (30), ∂P2/∂η2 as printed (P2 as a function of η2)"),
    ProofStep("eq20-first", "Eq. (20), first step", "Eq. (15)",
              "(k2/k1)|η2|^((1−λ)/(1+2λ)) sign(η2) η3 ≤ (k2/k1)|η2|^((1−λ)/(1+2λ)) "
              "2^(−λ/(1+λ)) |η1|^((1+2λ)/(1+λ))", "as printed"),
    ProofStep("eq20-second", "Eq. (20), second step", "Lemma 3 (Young)",
              f"(k2/k1)|η2|^((1−λ)/(1+2λ)) 2^(−λ/(1+λ)) |η1|^((1+2λ)/(1+λ)) ≤ ½{_H2} + ε1{_H1}",
              "as printed, with the ε1 given (default: the least that works, eps1_min)"),
    ProofStep("eq21", "Eq. (21)", "(19) and (20)",
              f"Ṗ2 ≤ −(3/2){_H2} + ε1{_H1} + (∂P2/∂γ2) φ̇/k1",
              "P2 of Eq. (30), ε1 as in (20)"),
    ProofStep("eq22", "Eq. (22)", "\"the same reason\"",
              f"Ṗ1 ≤ ½{_H2} + (ε2 + ε3 − k1 2^(λ/(1+λ))){_H1} + (∂P1/∂γ2) φ̇/k1",
              "as printed, with the ε2 + ε3 given (default: the least that works, eps23_min)"),
    ProofStep("eq23", "Eq. (23)", "(18), (21) and (22)",
              f"V̇ ≤ −{_H2} + (ε1 + ε2 + ε3 − k1 2^(λ/(1+λ))){_H1} + (∂V/∂γ2) φ̇/k1",
              "V of Eq. (30); ∂V1/∂γ2 read as ∂V/∂γ2"),
    ProofStep("eq24", "Eq. (24)", "(23) and k1 ≥ 2^(−λ/(1+λ))(ε1 + ε2 + ε3 + 1)",
              "V̇ ≤ −H without perturbation", "V of Eq. (30)"),
    ProofStep("eq25", "Eq. (25)", "Assumption 1",
              "|φ̇| = |ḋ2 + c2 ḋ1| ≤ μ1 + μ2",
              "φ = −d2 − c2d1 (Eq. 11), |ḋ1| ≤ μ1, |ḋ2| ≤ μ2; the c2 given (Table 2: 1)"),
    ProofStep("eq28-printed", "after Eq. (28)", "(26) and (28)",
              "−λH < 0 (the printed 'V̇ < −λH < 0')", "as printed"),
    ProofStep("eq28-derived", "after Eq. (28)", "(26), (27) and (28)",
              "V̇ ≤ −σH outside D1, for every |φ̇| ≤ μ", "the bound that (26) and (28) give; "
              "V of Eq. (30), α of Lemma 4 for it, points of one λ"),
    ProofStep("eq30-V17", "Eq. (30)", "P1 ≥ 0",
              "(1+λ)/2 |γ2|^(2/(1+λ)) ≤ V", "V of Eq. (17)"),
    ProofStep("eq30-V30", "Eq. (30)", "P1 ≥ 0",
              "(1+λ)/2 |γ2|^(2/(1+λ)) ≤ V", "V with the P2 of Eq. (30)"),
)


@dataclass(frozen=True)
class StepCheck:
    """Verdict on one :class:`ProofStep` over sampled points.

    Attributes
    ----------
    step : ProofStep
        The inequality checked.
    holds : bool
        Whether ``lhs ≤ rhs`` at every finite point, up to rounding (``worst ≤ 1e-9``).
    worst : float
        The largest ``(lhs − rhs)/max(|lhs|, |rhs|)`` (:func:`proof_step_margin`), in [−2, 2]:
        > 0 where the inequality fails.
    point : dict
        ``γ1, γ2, λ, k1, k2, φ̇`` at the worst point.
    n : int
        Number of points where both sides are finite (points the step excludes, such as those
        inside D1 for ``eq28-derived``, are not counted).
    """

    step: ProofStep
    holds: bool
    worst: float
    point: dict
    n: int


def proof_points(rng, n=20000, lam=None, k1=None, k2=None, scale=3.0):
    """Random points for :func:`check_proof_step`, spread over many decades.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the points.
    n : int
        Number of points, >= 1.
    lam : float, optional
        One λ in (−1/2, 0) for every point; by default each point draws λ uniformly in
        [−0.49, −0.01] (the exponents of H are infinite at −1/2 and the loop is linear at 0).
    k1, k2 : float, optional
        Gains for every point; by default each is ``10^U(−1, 3)``.
    scale : float
        ``γ1`` and ``γ2`` are ``±10^U(−scale, scale)``, positive.

    Returns
    -------
    dict of numpy.ndarray, each of shape (n,)
        ``g1, g2, lam, k1, k2``; ``phidot`` (``±10^U(−2, 3)``); ``u1, u2`` in [−1, 1] and
        ``mu1, mu2`` (``10^U(−2, 2)``) for the perturbation bound of Eq. (25).

    Raises
    ------
    ValueError
        If an argument is outside its range.
    """
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ValueError(f"n: expected an integer >= 1, got {n!r}")
    n = int(n)
    scale = v.positive(scale, "scale")

    def spread(lo, hi):
        return 10.0 ** rng.uniform(lo, hi, n)

    def sign():
        return rng.choice([-1.0, 1.0], n)

    return {
        "g1": sign() * spread(-scale, scale), "g2": sign() * spread(-scale, scale),
        "lam": rng.uniform(-0.49, -0.01, n) if lam is None else np.full(n, _lam_open(lam)),
        "k1": spread(-1, 3) if k1 is None else np.full(n, v.positive(k1, "k1")),
        "k2": spread(-1, 3) if k2 is None else np.full(n, v.positive(k2, "k2")),
        "phidot": sign() * spread(-2, 3),
        "u1": rng.uniform(-1, 1, n), "u2": rng.uniform(-1, 1, n),
        "mu1": spread(-2, 2), "mu2": spread(-2, 2),
    }


def proof_step_sides(key, points, eps1=None, eps23=None, c2=1.0, sigma=0.5, mu=1.0):
    """Both sides of one inequality of the proof, ``lhs ≤ rhs``, at the given points.

    Parameters
    ----------
    key : str
        The ``key`` of a :class:`ProofStep` of :data:`PROOF_STEPS`.
    points : dict
        As returned by :func:`proof_points`.
    eps1 : float or array_like, optional
        ε1 of Eqs. (20), (21), (23); the least that (20) allows by default (:func:`eps1_min`).
    eps23 : float or array_like, optional
        ε2 + ε3 of Eqs. (22), (23); the least that (22) allows by default (:func:`eps23_min`,
        which needs points of one λ and one pair of gains).
    c2 : float
        Surface gain c2 for Eq. (25).
    sigma : float
        σ in (0, 1) for ``eq28-derived``.
    mu : float
        Bound μ1 + μ2 on ``|φ̇|`` for ``eq28-derived`` (the points' φ̇ is clipped to it). φ̇ has
        the weight 1 + 2λ, so a dilation of the points is a change of μ: the verdict does not
        depend on it, only which of the points fall outside D1.

    Returns
    -------
    lhs, rhs : numpy.ndarray
        Shaped like the points; NaN where a step excludes a point.

    Raises
    ------
    ValueError
        If ``key`` is not a step, or a step that needs points of one λ gets several.
    """
    if key not in _STEP_FUNCS:
        raise ValueError(f"key: expected one of {sorted(_STEP_FUNCS)}, got {key!r}")
    p = dict(points, eps1=eps1, eps23=eps23, c2=c2, sigma=sigma, mu=mu)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        lhs, rhs = _STEP_FUNCS[key](p)
    return np.asarray(lhs, dtype=float), np.asarray(rhs, dtype=float)


def proof_step_margin(key, points, **options):
    """``(lhs − rhs)/max(|lhs|, |rhs|)`` of one step at each point: > 0 where it fails.

    Parameters
    ----------
    key : str
        The ``key`` of a :class:`ProofStep` of :data:`PROOF_STEPS`.
    points : dict
        As returned by :func:`proof_points`.
    **options
        Passed to :func:`proof_step_sides` (``eps1``, ``eps23``, ``c2``, ``sigma``, ``mu``).

    Returns
    -------
    numpy.ndarray
        In [−2, 2]; NaN where a side is not finite or the step excludes the point.
    """
    lhs, rhs = proof_step_sides(key, points, **options)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = (lhs - rhs) / np.maximum(np.maximum(np.abs(lhs), np.abs(rhs)), np.finfo(float).tiny)
    return np.where(np.isfinite(rel), rel, np.nan)


def check_proof_step(key, points, **options):
    """Sample one inequality of the proof: does ``lhs ≤ rhs`` hold at every point?

    Parameters
    ----------
    key, points, **options
        As for :func:`proof_step_margin`.

    Returns
    -------
    StepCheck

    Raises
    ------
    ValueError
        As :func:`proof_step_sides`, or if no point gives finite sides.
    """
    rel = proof_step_margin(key, points, **options)
    ok = np.isfinite(rel)
    if not ok.any():
        raise ValueError(f"points: no point gives finite sides for {key!r}")
    i = int(np.nanargmax(rel))
    step = next(s for s in PROOF_STEPS if s.key == key)
    point = {name: float(points[name][i]) for name in ("g1", "g2", "lam", "k1", "k2", "phidot")}
    return StepCheck(step, bool(rel[i] <= 1e-9), float(rel[i]), point, int(ok.sum()))


def eps1_min(lam, k1, k2):
    """The least ε1 for which the second step of Eq. (20) holds: ``(q/(2p))(2Kp)^(1/q)``.

    With ``u = |η2|^((2+λ)/(1+2λ))`` and ``w = |η1|^((2+λ)/(1+λ))`` the step reads
    ``K u^p w^q ≤ u/2 + ε1 w`` with ``K = (k2/k1)·2^(−λ/(1+λ))``, ``p = (1−λ)/(2+λ)``,
    ``q = (1+2λ)/(2+λ)``, ``p + q = 1``; ``u`` and ``w`` vary independently (η1 takes every
    value for a fixed γ2). Maximizing ``K u^p − u/2`` at ``w = 1`` gives the value returned
    (this chapter's derivation; the proof says only ε1 > 0).

    Parameters
    ----------
    lam : float or array_like
        λ in (−1/2, 0).
    k1, k2 : float or array_like
        Reaching-law gains, positive.

    Returns
    -------
    numpy.ndarray
        Broadcast shape of the arguments.
    """
    lam, k1, k2 = (np.asarray(x, dtype=float) for x in (lam, k1, k2))
    K = (k2 / k1) * 2 ** (-lam / (1 + lam))
    p, q = (1 - lam) / (2 + lam), (1 + 2 * lam) / (2 + lam)
    return q / (2 * p) * (2 * K * p) ** (1 / q)


def eps23_min(lam, k1, k2):
    """The least ε2 + ε3 for which Eq. (22) holds without perturbation (≥ 0).

    ``(Ṗ1 − ½|η2|^((2+λ)/(1+2λ)))/|η1|^((2+λ)/(1+λ)) + k1 2^(λ/(1+λ))`` is homogeneous of
    degree 0, so its largest value on the homogeneous unit sphere (:func:`max_ratio`) is the
    least ε2 + ε3 for which (22) holds everywhere; a negative largest value means any
    ε2, ε3 > 0 do, and 0 is returned.

    Parameters
    ----------
    lam : float
        λ in (−1/2, 0).
    k1, k2 : float
        Reaching-law gains, positive.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If an argument is outside its range.
    """
    lam, k1, k2 = _lam_open(lam), v.positive(k1, "k1"), v.positive(k2, "k2")

    def pts(g):
        g = np.asarray(g, dtype=float)
        return {"g1": g[0], "g2": g[1], "lam": lam, "k1": k1, "k2": k2, "phidot": 0.0 * g[0]}

    def num(g):
        p = pts(g)
        return _Pdot1(p) - 0.5 * _etas(p)["u"] + _k1_term(p) * _etas(p)["w"]

    with np.errstate(divide="ignore", invalid="ignore"):
        best = max_ratio(num, lambda g: _etas(pts(g))["w"], lam)
    return max(best, 0.0)


def proof_gain_condition(lam, k1, k2):
    """The k1 that Eq. (24)'s condition asks for at these gains, with the least ε1, ε2 + ε3.

    ``k1 ≥ 2^(−λ/(1+λ))(ε1 + ε2 + ε3 + 1)`` with ε1 from :func:`eps1_min` (Eq. 20) and
    ε2 + ε3 from :func:`eps23_min` (Eq. 22). Both depend on the gains, so the condition is
    one on the pair (k1, k2): it holds when the returned value is at most ``k1``.

    Parameters
    ----------
    lam : float
        λ in (−1/2, 0).
    k1, k2 : float
        Reaching-law gains, positive.

    Returns
    -------
    required : float
        The right-hand side of the condition.
    eps1 : float
        The least ε1 of Eq. (20).
    eps23 : float
        The least ε2 + ε3 of Eq. (22).

    Raises
    ------
    ValueError
        If an argument is outside its range.
    """
    e23 = eps23_min(lam, k1, k2)
    e1 = float(eps1_min(lam, k1, k2))
    return 2 ** (-lam / (1 + lam)) * (e1 + e23 + 1), e1, e23


def proof_k1_min(lam, k2, k1_max=1e8):
    """The smallest k1 that meets Eq. (24)'s condition (see :func:`proof_gain_condition`) for this k2.

    Found by bisection on ``log k1`` for the first k1 at which ``required(k1) ≤ k1`` on a
    logarithmic grid from ``1e-2`` to ``k1_max``.

    Parameters
    ----------
    lam : float
        λ in (−1/2, 0).
    k2 : float
        Integral gain, positive.
    k1_max : float
        Largest k1 searched.

    Returns
    -------
    float
        The smallest such k1, relative accuracy 1e-6; ``inf`` if none up to ``k1_max``.
    """
    def ok(k1):
        return proof_gain_condition(lam, k1, k2)[0] <= k1

    grid = np.geomspace(1e-2, v.positive(k1_max, "k1_max"), 41)
    good = [k for k in grid if ok(k)]
    if not good:
        return math.inf
    hi = good[0]
    lo = grid[max(int(np.searchsorted(grid, hi)) - 1, 0)]
    if lo == hi:
        return float(hi)
    while hi / lo - 1 > 1e-6:
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return float(hi)


# --------------------------------------------------------------------------------------------
# The super-twisting algorithm (λ = −1/2): published gain conditions, the LMI, the worst case.
#
# ṡ = −k1⌈s⌋^(1/2) + z,  ż = −k2 sign(s) + ϱ(t),  |ϱ| ≤ L  (Eq. (11) at λ = −1/2, ϱ = φ̇).

def _gains(k1, k2, L):
    k1, k2, L = (v.as_array(x, name) for x, name in ((k1, "k1"), (k2, "k2"), (L, "L")))
    for x, name in ((k1, "k1"), (k2, "k2")):
        if not np.all(np.isfinite(x) & (x > 0)):
            raise ValueError(f"{name}: expected positive finite values, got {x.tolist()}")
    if not np.all(np.isfinite(L) & (L >= 0)):
        raise ValueError(f"L: expected non-negative finite values, got {L.tolist()}")
    return k1, k2, L


def moreno_osorio_condition(k1, k2, L, delta1=0.0):
    """Moreno and Osorio's sufficient gain condition for the super-twisting algorithm, as quoted.

    For ``ẋ1 = −k1|x1|^(1/2) sign x1 + x2 + ϱ1``, ``ẋ2 = −k2 sign x1 + ϱ2`` with
    ``|ϱ1| ≤ δ1|x1|^(1/2)`` and ``|ϱ2| ≤ δ2``, finite-time convergence if

        k1 > 2δ1,   k2 > k1 (5δ1 k1 + 6δ2 + 4(δ1 + δ2/k1)²) / (2(k1 − 2δ1)).

    Quoted from Eq. (11) of Guo et al. (J. Phys.: Conf. Ser. 3043, 012119, 2025), which
    attributes it to Moreno and Osorio (IEEE CDC 2008, pp. 2856–2861); Moreno and Osorio's
    own text was not reachable, so this is a secondary quotation. Here ϱ1 = 0 and δ2 = L,
    and the condition reduces to ``k2 > 3L + 2L²/k1²`` (the reduction is this module's).

    Parameters
    ----------
    k1, k2 : float or array_like
        Gains of the super-twisting algorithm, positive.
    L : float or array_like
        The bound δ2 on the perturbation of ż (here φ̇), non-negative.
    delta1 : float
        The bound δ1 of the state-dependent perturbation of ṡ; 0 for the loop of Eq. (11).

    Returns
    -------
    numpy.ndarray of bool
        Broadcast shape of ``k1, k2, L``.

    Examples
    --------
    >>> bool(moreno_osorio_condition(40.0, 200.0, 60.0)), bool(moreno_osorio_condition(40.0, 200.0, 70.0))
    (True, False)
    """
    k1, k2, L = _gains(k1, k2, L)
    d1 = v.nonnegative(delta1, "delta1")
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = k1 * (5 * d1 * k1 + 6 * L + 4 * (d1 + L / k1) ** 2) / (2 * (k1 - 2 * d1))
    return (k1 > 2 * d1) & (k2 > bound)


def sta_lmi_boundary(k1, L):
    """The least k2 for which the quadratic-Lyapunov LMI of the super-twisting loop is feasible.

    With ``ζ = (⌈s⌋^(1/2), z)`` the loop reads ``ζ̇ = |ζ1|⁻¹(Aζ + Bϱ̃)`` with
    ``A = [[−k1/2, 1/2], [−k2, 0]]``, ``B = [0, 1]ᵀ`` and ``ϱ̃ = |ζ1|ϱ``, so ``ϱ̃² ≤ L²ζ1²``.
    ``V = ζᵀPζ`` decreases along every such perturbation if and only if, for some ``P > 0``,

        [[AᵀP + PA + L²CᵀC, PB], [BᵀP, −1]] < 0,   C = [1, 0]

    (S-procedure, lossless for one constraint). By the bounded-real lemma that holds if and
    only if ``L·|G(jω)| < 1`` for all ω, ``G(s) = C(sI − A)⁻¹B = 1/(2s² + k1 s + k2)``, whose
    peak is ``1/k2`` when ``k1² ≥ 4k2`` and ``4/(k1√(8k2 − k1²))`` otherwise. Hence

        feasible  ⇔  k2 > L  and, if k1 < 2√L,  k2 > k1²/8 + 2L²/k1²

    (this module's derivation; :func:`sta_lmi_boundary_numeric` checks it by a Hamiltonian
    eigenvalue test, :func:`sta_lmi_certificate` by an explicit P).

    Parameters
    ----------
    k1 : float or array_like
        Proportional gain, positive.
    L : float or array_like
        Bound on ``|ϱ|``, non-negative.

    Returns
    -------
    numpy.ndarray
        The boundary: the LMI is feasible exactly for ``k2`` above it.
    """
    k1, _, L = _gains(k1, 1.0, L)
    with np.errstate(divide="ignore", invalid="ignore"):
        low = np.where(L > 0, k1**2 / 8 + 2 * L**2 / k1**2, 0.0)
    return np.where(k1 >= 2 * np.sqrt(L), L, low) + 0.0 * k1


def _sta_lmi(k1, k2, L, P):
    A = np.array([[-k1 / 2, 0.5], [-k2, 0.0]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    return np.block([[A.T @ P + P @ A + L**2 * C.T @ C, P @ B], [B.T @ P, -np.eye(1)]])


def _sta_hamiltonian(k1, k2, L, eps=0.0):
    A = np.array([[-k1 / 2, 0.5], [-k2, 0.0]])
    BB = np.array([[0.0, 0.0], [0.0, 1.0]])
    Q = np.array([[L**2, 0.0], [0.0, 0.0]]) + eps * np.eye(2)
    return np.block([[A, BB], [-Q, -A.T]])


def sta_lmi_certificate(k1, k2, L):
    """A P that makes the LMI of :func:`sta_lmi_boundary` negative definite, or None.

    P is the stabilizing solution of the Riccati equation
    ``AᵀP + PA + PBBᵀP + L²CᵀC + εI = 0``, from the stable invariant subspace of its
    Hamiltonian, for ε = L²·10^(−2) … L²·10^(−12) in turn (ε > 0 makes the inequality
    strict); the first P > 0 whose LMI matrix has only negative eigenvalues is returned.

    Parameters
    ----------
    k1, k2 : float
        Gains of the super-twisting algorithm, positive.
    L : float
        Bound on ``|ϱ|``, non-negative.

    Returns
    -------
    tuple of (numpy.ndarray, float) or None
        ``(P, largest eigenvalue of the LMI matrix)``, or None if no ε gives a certificate.
    """
    k1, k2, L = v.positive(k1, "k1"), v.positive(k2, "k2"), v.nonnegative(L, "L")
    for e in range(2, 13):
        eps = max(L, 1.0) ** 2 * 10.0 ** -e
        _, Z, sdim = schur(_sta_hamiltonian(k1, k2, L, eps), sort="lhp")
        if sdim != 2:
            continue
        X1, X2 = Z[:2, :2], Z[2:, :2]
        if abs(np.linalg.det(X1)) < 1e-14:
            continue
        P = X2 @ np.linalg.inv(X1)
        P = (P + P.T) / 2
        if np.linalg.eigvalsh(P).min() <= 0:
            continue
        top = float(np.linalg.eigvalsh(_sta_lmi(k1, k2, L, P)).max())
        if top < 0:
            return P, top
    return None


def sta_lmi_boundary_numeric(k1, L, rtol=1e-13):
    """The LMI's boundary in k2, by bisection on a Hamiltonian eigenvalue test.

    The strict Riccati inequality of :func:`sta_lmi_certificate` has a solution P > 0 (A is
    Hurwitz for k1, k2 > 0) if and only if the Hamiltonian ``[[A, BBᵀ], [−L²CᵀC, −Aᵀ]]`` has
    no eigenvalue on the imaginary axis; the boundary is bisected on ``log k2`` between
    ``1e-9·(1 + L)`` and ``1e9·(1 + L + k1²)``.

    Parameters
    ----------
    k1 : float
        Proportional gain, positive.
    L : float
        Bound on ``|ϱ|``, positive.
    rtol : float
        Relative width at which the bisection stops.

    Returns
    -------
    float
    """
    k1, L = v.positive(k1, "k1"), v.positive(L, "L")

    def on_axis(k2):
        ev = np.linalg.eigvals(_sta_hamiltonian(k1, k2, L))
        return np.min(np.abs(ev.real)) <= 1e-9 * max(1.0, np.abs(ev).max())

    lo, hi = 1e-9 * (1 + L), 1e9 * (1 + L + k1**2)
    while hi / lo - 1 > v.positive(rtol, "rtol"):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if on_axis(mid) else (lo, mid)
    return hi


#: Perturbations of the half-turn: the sign of ``ϱ/L`` relative to ``sign(s)`` while ``|s|``
#: grows and while it shrinks. ``"worst"`` is ``ϱ = L·sign(ṡ)``.
STA_PERTURBATIONS = {"worst": (1.0, -1.0), "sign_s": (1.0, 1.0), "none": (0.0, 0.0),
                     "against": (-1.0, 1.0)}


def _first_zero(M, x0, w):
    """The first τ > 0 with ``w·exp(Mτ)x0 = 0`` for a 2×2 M, in closed form; None if none."""
    tr, det = np.trace(M), np.linalg.det(M)
    disc = tr**2 - 4 * det
    A0, A1 = float(w @ x0), float(w @ M @ x0)
    if disc < 0:                              # e^{ατ}(A cos ωτ + B sin ωτ)
        a, om = tr / 2, math.sqrt(-disc) / 2
        A, B = A0, (A1 - a * A0) / om
        theta = (math.pi / 2 + math.atan2(B, A)) % math.pi
        return (theta if theta > 0 else math.pi) / om
    if disc == 0:                             # e^{ατ}(A0 + τ(A1 − αA0))
        slope = A1 - tr / 2 * A0
        return -A0 / slope if slope * A0 < 0 else None
    r = math.sqrt(disc)
    m1, m2 = (tr + r) / 2, (tr - r) / 2       # C1 e^{m1 τ} + C2 e^{m2 τ}
    C1, C2 = (A1 - m2 * A0) / (m1 - m2), -(A1 - m1 * A0) / (m1 - m2)
    if C1 == 0 or -C2 / C1 <= 0:
        return None
    tau = math.log(-C2 / C1) / (m1 - m2)
    return tau if tau > 0 else None


def _expm2(M, tau):
    """``exp(Mτ)`` of a real 2×2 matrix, in closed form (e^{ατ}[c(τ)I + s(τ)(M − αI)])."""
    a = np.trace(M) / 2
    d2 = a * a - np.linalg.det(M)
    if d2 > 0:
        r = math.sqrt(d2)
        c, s = math.cosh(r * tau), math.sinh(r * tau) / r
    elif d2 < 0:
        r = math.sqrt(-d2)
        c, s = math.cos(r * tau), math.sin(r * tau) / r
    else:
        c, s = 1.0, tau
    return math.exp(a * tau) * (c * np.eye(2) + s * (M - a * np.eye(2)))


def _half_turn(a, b, perturbation):
    """The half-turn ratio of the normalized loop ṡ = −a⌈s⌋^(1/2) + z, ż = −b sign s + r, |r| ≤ 1."""
    c_out, c_in = STA_PERTURBATIONS[perturbation]
    # In ζ = (s^(1/2), z) and the time τ with dt = |ζ1| dτ the loop is linear in each phase.
    x = np.array([0.0, 1.0])
    for c, w in ((c_out, np.array([-a, 1.0])), (c_in, np.array([1.0, 0.0]))):
        M = np.array([[-a / 2, 0.5], [-(b - c), 0.0]])
        tau = _first_zero(M, x, w)
        if tau is None:   # phase 1: s never turns (b ≤ c): it grows for ever; phase 2: no crossing
            return math.inf if w[0] != 1.0 else 0.0
        x = _expm2(M, tau) @ x
    return -float(x[1])


def sta_half_turn(k1, k2, L, perturbation="worst"):
    """Ratio ``|z|`` after to before one half-turn of the super-twisting loop, from ``s = 0``.

    From ``s = 0``, ``z = z0 > 0`` the loop leaves the axis, turns (ṡ = 0) and comes back to
    ``s = 0`` with ``z = −q·z0``. The loop with a perturbation bound L is homogeneous
    (``s → κ²s``, ``z → κz``, ``t → κt`` keeps ``|ϱ| ≤ L``), so q does not depend on ``z0``,
    and with ``a = k1/√L``, ``b = k2/L`` it depends only on ``(a, b)``. Between the switchings
    of ϱ the loop is linear in ``ζ = (⌈s⌋^(1/2), z)`` and the time ``τ`` with ``dt = |ζ1|dτ``,
    so q is computed in closed form (each switching time is the first zero of a sum of two
    exponentials or of a damped sine).

    ``perturbation="worst"`` is ``ϱ = L·sign(ṡ)``: while ``|s|`` grows it pushes s̈ away from
    zero, while ``|s|`` shrinks it pushes s̈ towards it, so in each quadrant of the plane (s, ṡ) it is the
    extreme of the slope ``ds̈/dṡ`` that bounds every admissible trajectory (the comparison
    argument of majorant curves; this module's statement, checked against the other
    perturbations offered). The loop converges for every ``|ϱ| ≤ L`` if ``q < 1`` for it, and
    this ϱ makes it diverge if ``q > 1``.

    Parameters
    ----------
    k1, k2 : float
        Gains, positive.
    L : float
        Perturbation bound, positive.
    perturbation : {"worst", "sign_s", "none", "against"}
        ``ϱ = L sign(ṡ)``, ``L sign(s)``, 0 or ``−L sign(ṡ)``.

    Returns
    -------
    float
        q; ``inf`` if s grows for ever (``k2 ≤ L`` under the worst case), 0 if the loop reaches
        the origin without crossing ``s = 0`` again.
    """
    k1, k2, L = v.positive(k1, "k1"), v.positive(k2, "k2"), v.positive(L, "L")
    v.choice(perturbation, "perturbation", STA_PERTURBATIONS)
    return _half_turn(k1 / math.sqrt(L), k2 / L, perturbation)


def sta_worst_case_boundary(k1, L, b_max=1e4):
    """The least k2 above which the super-twisting loop converges under the worst perturbation.

    Bisection on ``b = k2/L`` for ``sta_half_turn(...) = 1`` above the last ``b`` of a
    logarithmic grid on (1, ``b_max``] where ``q ≥ 1``; if ``q < 1`` on the whole grid the
    boundary is the necessary ``k2 = L`` (for ``k2 < L`` the worst case makes s grow for ever).

    Parameters
    ----------
    k1 : float
        Proportional gain, positive.
    L : float
        Perturbation bound, positive.
    b_max : float
        Largest ``k2/L`` searched.

    Returns
    -------
    float
        The boundary in k2, relative accuracy 1e-10.

    Raises
    ------
    ValueError
        If ``q ≥ 1`` at ``b_max``.
    """
    k1, L = v.positive(k1, "k1"), v.positive(L, "L")
    a = k1 / math.sqrt(L)
    grid = 1 + np.geomspace(1e-6, v.positive(b_max, "b_max") - 1, 60)
    unstable = [b for b in grid if _half_turn(a, b, "worst") >= 1]
    if not unstable:
        return L
    if unstable[-1] == grid[-1]:
        raise ValueError(f"b_max: the worst case still diverges at k2 = {b_max!r}·L")
    lo = unstable[-1]
    hi = grid[int(np.searchsorted(grid, lo)) + 1]
    while hi / lo - 1 > 1e-10:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if _half_turn(a, mid, "worst") >= 1 else (lo, mid)
    return hi * L


def sta_worst_case_run(k1, k2, L, z0=1.0, half_turns=6, perturbation="worst", rtol=1e-11):
    """Simulate the super-twisting loop under a bang-bang perturbation, in the original time.

    Integrates ``ṡ = −k1⌈s⌋^(1/2) + z``, ``ż = −k2 sign(s) + ϱ`` from ``s = 0``, ``z = z0`` by
    DOP853 (scipy), switching ϱ at the events ``ṡ = 0`` and ``s = 0`` located by the integrator
    (so the discontinuity is never stepped over), and records ``z`` and the time at each
    return to ``s = 0``. Independent of the closed form of :func:`sta_half_turn`, which its
    ratios ``−z[n+1]/z[n]`` should equal.

    Parameters
    ----------
    k1, k2 : float
        Gains, positive.
    L : float
        Perturbation bound, non-negative.
    z0 : float
        Initial ``z`` [units of s per second], positive.
    half_turns : int
        Number of returns to ``s = 0`` simulated, >= 1.
    perturbation : {"worst", "sign_s", "none", "against"}
        See :func:`sta_half_turn`.
    rtol : float
        Relative tolerance of the integrator.

    Returns
    -------
    t : numpy.ndarray, shape (half_turns + 1,)
        Times of the returns to ``s = 0`` [s], from 0.
    z : numpy.ndarray, shape (half_turns + 1,)
        ``z`` at those times; its sign alternates.

    Raises
    ------
    ValueError
        If an argument is outside its range, or a phase does not end within ``1e6`` s
        (s grows for ever, or the loop reaches the origin without crossing s = 0).
    """
    k1, k2, L = v.positive(k1, "k1"), v.positive(k2, "k2"), v.nonnegative(L, "L")
    z0 = v.positive(z0, "z0")
    if isinstance(half_turns, bool) or int(half_turns) != half_turns or half_turns < 1:
        raise ValueError(f"half_turns: expected an integer >= 1, got {half_turns!r}")
    c_out, c_in = STA_PERTURBATIONS[v.choice(perturbation, "perturbation", STA_PERTURBATIONS)]
    t, s, z, side = 0.0, 0.0, z0, 1.0
    ts, zs = [t], [z]
    for _ in range(int(half_turns)):
        for c, event in ((c_out, lambda _t, x: x[1] - k1 * spow(x[0], 0.5)),
                         (c_in, lambda _t, x: x[0])):
            def f(_t, x, c=c, side=side):
                return [-k1 * spow(x[0], 0.5) + x[1], -k2 * side + c * side * L]

            event.terminal, event.direction = True, -side
            sol = solve_ivp(f, (t, t + 1e6), [s, z], method="DOP853", rtol=rtol,
                            atol=1e-14 * abs(z), events=event)
            if sol.status != 1:
                raise ValueError(f"k2: the phase did not end within 1e6 s ({sol.message})")
            t, (s, z) = float(sol.t_events[0][0]), sol.y_events[0][0]
        s, side = 0.0, -side
        ts.append(t)
        zs.append(float(z))
    return np.array(ts), np.array(zs)
