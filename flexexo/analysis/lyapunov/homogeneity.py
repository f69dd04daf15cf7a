"""The closed loop on the sliding variable, Eq. (13), and its homogeneity.

In the coordinates ``γ1 = s``, ``γ2 = z / k1``:

    γ̇1 = k1 (γ2 − ⌈γ1⌋^(1+λ)),   γ̇2 = −(k2/k1) ⌈γ1⌋^(1+2λ) + φ̇(t)/k1,

with ``⌈a⌋^p = |a|^p sign(a)``: the vector field, the Lyapunov function
V = P1 + P2 of Eqs. (14)–(17) and its derivative, H of Eq. (24), and
homogeneity degrees fitted from dilated points.
"""
from __future__ import annotations

import math

import numpy as np

from flexexo import _validation as v

__all__ = ["spow", "vector_field", "V", "P1", "P2", "H", "dV_dgamma2", "Vdot", "fit_degree",
           "fit_field_degree", "weights"]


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
