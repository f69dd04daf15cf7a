"""Discretizations of the (generalized) super-twisting law: explicit Euler, implicit, proper implicit.

The sliding-mode controllers of :mod:`flexexo.control.supertwisting` make the nominal
sliding dynamics ``ṡ = u`` and choose, once per sample of period ``h = Ts``,
the value ``u`` held until the next sample and the next integral state. Write
``⌈a⌋^e = |a|^e·sign(a)``, ``p = 1 + λ`` (the proportional exponent, or the
one given), ``q = 1 + 2λ`` and ``Sgn`` for the set-valued sign (``Sgn(0) =
[−1, 1]``), which replaces ``⌈·⌋^q`` when ``λ = −½``. The continuous law is
``u = −k1⌈s⌋^p + z``, ``ż = −k2⌈s⌋^q``. Per sample, from ``s = s_k`` and
``z = z_k``:

``"euler"`` (explicit Euler, as the paper)
    ``u = −k1⌈s⌋^p + z``, ``z⁺ = z − h·k2⌈s⌋^q``.

``"implicit"`` (implicit Euler on the nominal ``ṡ = u``)
    The controller predicts ``s̃ = s + h·u`` and evaluates the law at the
    prediction: ``u = −k1⌈s̃⌋^p + z⁺``, ``z⁺ = z − h·k2⌈s̃⌋^q``. Eliminating
    ``u`` and ``z⁺``:

        ``s̃ + h·k1⌈s̃⌋^p + h²·k2⌈s̃⌋^q = w``,  ``w = s + h·z``.

    At ``λ = −½`` (``⌈s̃⌋^q`` set-valued) this is the implicit super-twisting
    discretization of Brogliato, Polyakov and Efimov (IEEE TAC 65(8), 2020,
    after Acary and Brogliato's implicit Euler for sliding modes), whose
    update has three cases: ``|w| ≤ h²k2`` gives ``s̃ = 0``, ``u = z⁺ =
    −s/h``; otherwise ``sign(s̃) = sign(w)``, ``z⁺ = z − h·k2·sign(w)`` and
    ``√|s̃| = 2δ/(h·k1 + √(h²k1² + 4δ))`` with ``δ = |w| − h²k2`` (the
    quadratic's root, written without cancellation). For ``λ`` in (−½, 0)
    the left side is continuous and strictly increasing in ``s̃``, so the
    equation has one root, of the sign of ``w``, which
    :func:`monotone_root` finds.

``"proper"`` (Seeber and Andritsch's proper implicit discretization)
    With ``ζ`` the controller's prediction of the next sliding variable,

        ``ζ + h·k1⌈ζ⌋^p + h²·k2⌈ζ⌋^q = s``,
        ``z⁺ = z − h·k2⌈ζ⌋^q``,  ``u = −k1⌈ζ⌋^p + 2z⁺ − z``.

    At ``λ = −½`` and ``p = ½`` this is the law of their Eqs. (11a), (12)
    and (13) (arXiv 2406.16094v1; see the book's discretization chapter for
    how it was read), with the three cases ``|s| ≤ h²k2``: ``ζ = 0``,
    ``z⁺ = z − s/h``, ``u = z − 2s/h``; otherwise as above with ``s`` in
    place of ``w``. The same equations for ``λ`` in (−½, 0) are this
    project's extension, not theirs.

The monotone scalar equation ``x + a·x^p + b·x^q = c`` (``x ≥ 0``, ``c ≥ 0``,
``a, b ≥ 0``) is solved by :func:`newton_iterations` Newton steps on
``log(x + a·x^p + b·x^q) − log c`` in the variable ``log x`` (a convex,
increasing function, so that the steps from the upper bracket below descend
monotonically to the root), each kept in a bracket, then one Newton step on
``x`` itself. Every step is written with ``where``/``if_else``, so the same
code builds the CasADi graph of a controller (compiled with the loop) and
evaluates on numpy arrays.
"""
from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np

from flexexo import _validation as v

__all__ = ["DISCRETIZATIONS", "NEWTON_ITERATIONS", "FLAT_EXPONENT", "newton_iterations",
           "monotone_root", "update", "update_function"]

#: The discretizations of the sliding-mode law (see the module's description).
DISCRETIZATIONS = ("euler", "implicit", "proper")

#: Newton steps on the logarithm when every exponent is at least :data:`FLAT_EXPONENT`;
#: see :func:`newton_iterations`.
NEWTON_ITERATIONS = 8
#: Below this exponent a term is "flat" and :func:`newton_iterations` adds steps (λ = −0.49 for q).
FLAT_EXPONENT = 0.02
# An exponent less than this many decades beyond a whole number of decades below
# FLAT_EXPONENT counts as that whole number. q = 1 + 2λ carries the rounding error of λ
# (about 1e-16) into a q near zero, relative error about 1e-16/q: λ = −0.499999 gives
# q = 2e-6·(1 − 2.7e-11), 1.2e-11 decades past four. One ppm of q (4.3e-7 decades) covers
# that down to q near 1e-10, and a q within it needs the same steps as the whole number.
_DECADE_TOL = 4.3e-7


def newton_iterations(exponents) -> int:
    """Newton steps that :func:`monotone_root` takes for these exponents.

    :data:`NEWTON_ITERATIONS` when the smallest positive exponent is at least
    :data:`FLAT_EXPONENT`, and two more per decade (or part of a decade, rounded up)
    below: a term ``b·x^q`` with a small ``q`` is nearly flat (it tends to the
    set-valued sign of ``λ = −½`` as ``q = 1 + 2λ → 0``), and the steps from the upper
    bracket take longer to reach its root. An exponent within one part per million of a
    whole number of decades below counts as that number, so that ``q = 1 + 2λ``
    computed from a decimal λ (``λ = −0.499999`` gives ``q`` 2.7e-11 below ``2e-6``)
    is not charged a decade for its round-off. The count keeps a margin of two over
    the steps that reached round-off in the tests (three at λ = −0.3, six at
    λ = −0.49, fourteen at λ = −0.499999).

    Parameters
    ----------
    exponents : float or array_like
        The exponents ``p`` and ``q`` of the equation, non-negative; zeros
        (the set-valued term of λ = −½, removed before solving) are ignored.

    Returns
    -------
    int
        The count for the smallest positive exponent.

    Raises
    ------
    ValueError
        If an exponent is negative or not finite.

    Examples
    --------
    >>> newton_iterations([0.7, 0.4]), newton_iterations([0.5005, 2e-3])
    (8, 10)
    >>> newton_iterations([1 - 0.499999, 1 - 2 * 0.499999])
    16
    """
    e = v.all_finite(v.as_array(exponents, "exponents"), "exponents")
    if np.any(e < 0):
        raise ValueError(f"exponents: expected non-negative exponents, got {e.tolist()}")
    e = e[e > 0]
    if e.size == 0 or e.min() >= FLAT_EXPONENT:
        return NEWTON_ITERATIONS
    decades = math.log10(FLAT_EXPONENT / float(e.min()))
    return NEWTON_ITERATIONS + 2 * math.ceil(decades - _DECADE_TOL)


class _Numpy:
    """numpy's functions under the names the solver uses."""

    exp, log, sqrt, fabs, sign, fmax, fmin = (np.exp, np.log, np.sqrt, np.abs, np.sign,
                                              np.maximum, np.minimum)
    where, both = staticmethod(np.where), staticmethod(np.logical_and)

    @staticmethod
    def power(x, e):
        return np.power(x, e)


class _Casadi:
    """CasADi's functions under the same names; a condition known in Python selects statically."""

    exp, log, sqrt, fabs, sign, fmax, fmin, power = (ca.exp, ca.log, ca.sqrt, ca.fabs, ca.sign,
                                                     ca.fmax, ca.fmin, ca.power)

    @staticmethod
    def where(cond, a, b):
        if isinstance(cond, (bool, np.bool_)):
            return a if cond else b
        return ca.if_else(cond, a, b)

    @staticmethod
    def both(a, b):
        return ca.logic_and(a, b)


def _spow(xp, x, e):
    """``⌈x⌋^e = |x|^e·sign(x)``."""
    return xp.power(xp.fabs(x), e) * xp.sign(x)


def _root(xp, c, a, p, b, q, iterations):
    """Root of ``x + a·x^p + b·x^q = c`` (``b`` may be 0 where ``q`` is): ``x`` and ``log x``.

    ``log x`` is returned because a root below the smallest double still has
    representable powers (``x^q`` of ``x = 1e-330``); 0 where ``c = 0``.
    """
    ok = c > 0
    cs = xp.where(ok, c, 1.0)                     # no log(0) in the branch that is not taken
    lc = xp.log(cs)
    terms = [(0.0, 1.0), (xp.log(a), p)]          # (log coefficient, exponent)
    if not (isinstance(b, (int, float)) and b == 0):
        terms.append((xp.log(b), q))
    n = float(len(terms))
    # each term alone reaches c at t_i; at the root the largest term is at least c/n
    hi = lo = None
    for la, e in terms:
        t_hi, t_lo = (lc - la) / e, (lc - math.log(n) - la) / e
        hi = t_hi if hi is None else xp.fmin(hi, t_hi)
        lo = t_lo if lo is None else xp.fmin(lo, t_lo)
    t = hi
    for _ in range(iterations):
        m = [la + e * t for la, e in terms]
        top = m[0]
        for mi in m[1:]:
            top = xp.fmax(top, mi)
        w = [xp.exp(mi - top) for mi in m]
        total = sum(w[1:], w[0])
        slope = sum((e * wi for (_, e), wi in zip(terms[1:], w[1:])), terms[0][1] * w[0]) / total
        t = xp.fmin(xp.fmax(t - (top + xp.log(total) - lc) / slope, lo), hi)
    x = xp.exp(t)
    # one Newton step on x itself removes the error that exp(t) carries (|t| times eps)
    g = x + a * xp.power(x, p) + b * xp.power(x, q) - cs
    dg = 1.0 + a * p * xp.power(x, p - 1.0)
    if not (isinstance(b, (int, float)) and b == 0):
        dg = dg + xp.where(b > 0, b * q * xp.power(x, q - 1.0), 0.0)
    step = g / dg
    normal = x > 1e-300                           # below, x has lost digits; keep t as it is
    x = xp.where(xp.both(normal, xp.fabs(step) < x), x - step, x)
    t = xp.where(normal, xp.log(x), t)
    # closed forms where the equation is a quadratic in √x or linear (b = 0: λ = −½)
    half = 2.0 * cs / (a + xp.sqrt(a * a + 4.0 * cs))
    lin = cs / (1.0 + a)
    x = xp.where((q == 0) & (p == 0.5), half * half, xp.where((q == 0) & (p == 1.0), lin, x))
    t = xp.where((q == 0) & (p == 0.5), 2.0 * xp.log(half), xp.where((q == 0) & (p == 1.0), xp.log(lin), t))
    return xp.where(ok, x, 0.0), xp.where(ok, t, 0.0)


def monotone_root(c, a, p, b, q, iterations: int | None = None) -> np.ndarray:
    """Solve ``x + a·x^p + b·x^q = c`` for ``x ≥ 0``, elementwise, as the controllers do.

    The left side is continuous and strictly increasing in ``x`` for positive
    exponents, so there is one root. It is found by ``iterations`` bracketed
    Newton steps on the logarithm of the left side in the variable ``log x``
    and one Newton step on ``x`` (see the module's description); where
    ``q = 0`` (``λ = −½``) the caller has removed the set-valued term
    (``b = 0``) and ``p = ½`` or ``p = 1`` are solved in closed form.

    Parameters
    ----------
    c : array_like
        Right side, non-negative (0 gives ``x = 0``).
    a, b : array_like
        Coefficients, ``a`` positive, ``b`` positive, or 0 where ``q = 0``.
    p, q : array_like
        Exponents, ``p`` positive, ``q`` non-negative.
    iterations : int, optional
        Newton steps on the logarithm, >= 0; by default
        :func:`newton_iterations` of ``p`` and ``q``, the count the
        controllers use.

    Returns
    -------
    numpy.ndarray
        The root, broadcast to the shape of the arguments.

    Raises
    ------
    ValueError
        If an argument is not finite or out of its range, or ``iterations``
        is not a non-negative integer.

    Examples
    --------
    >>> x = monotone_root(2.0, 0.5, 0.7, 0.1, 0.4)
    >>> round(float(x + 0.5 * x**0.7 + 0.1 * x**0.4), 12)
    2.0
    """
    args = {n: v.all_finite(v.as_array(val, n), n) for n, val in
            (("c", c), ("a", a), ("p", p), ("b", b), ("q", q))}
    for n, bad in (("c", args["c"] < 0), ("a", args["a"] <= 0), ("p", args["p"] <= 0),
                   ("b", args["b"] < 0), ("q", args["q"] < 0),
                   ("b", (args["b"] == 0) != (args["q"] == 0))):
        if np.any(bad):
            raise ValueError(f"{n}: expected c >= 0, a > 0, p > 0, q >= 0 and b > 0 exactly where "
                             f"q > 0, got {n} = {args[n].tolist()}")
    if iterations is None:
        iterations = newton_iterations(np.concatenate([args["p"].ravel(), args["q"].ravel()]))
    if isinstance(iterations, (bool, np.bool_)) or int(iterations) != iterations or iterations < 0:
        raise ValueError(f"iterations: expected an integer >= 0, got {iterations!r}")
    c, a, p, b, q = np.broadcast_arrays(*args.values())
    with np.errstate(all="ignore"):               # the branches not taken may divide by zero
        return np.asarray(_root(_Numpy, c, a, p, b, q, int(iterations))[0], dtype=float)


def _update(xp, discretization, s, z, Ts, k1, k2, lam, exponent):
    p = 1.0 + lam if exponent is None else exponent
    q = 1.0 + 2.0 * lam
    h = Ts
    if discretization == "euler":
        sel = xp.where(q == 0, xp.sign(s), _spow(xp, s, q))
        return -k1 * _spow(xp, s, p) + z, z - h * k2 * sel
    c = s + h * z if discretization == "implicit" else s
    a, b = h * k1, h * h * k2
    mag, sgn = xp.fabs(c), xp.sign(c)
    # λ = −½: the set-valued term is a dead zone of half-width h²k2 around c = 0
    inside = xp.where(q == 0, mag <= b, False)
    rhs = xp.where(q == 0, xp.fmax(mag - b, 0.0), mag)
    _, t = _root(xp, rhs, a, p, xp.where(q == 0, 0.0, b), q, newton_iterations(np.append(p, q)))
    # the powers of the root from its logarithm: exact even where the root underflows
    x_p, x_q = (xp.where(rhs > 0, xp.exp(e * t), 0.0) for e in (p, q))
    z_next = z - h * k2 * sgn * xp.where(q == 0, 1.0, x_q)
    u = -k1 * sgn * x_p + z_next
    if discretization == "implicit":
        return xp.where(inside, -s / h, u), xp.where(inside, -s / h, z_next)
    return xp.where(inside, z - 2.0 * s / h, u + z_next - z), xp.where(inside, z - s / h, z_next)


def _check(discretization, Ts, lam, exponent, arrays=False):
    v.choice(discretization, "discretization", set(DISCRETIZATIONS))
    if not isinstance(Ts, (ca.SX, ca.MX)):  # a symbol is an input of a controller's graph
        v.positive(Ts, "Ts")
    if arrays:
        lam = v.all_finite(v.as_array(lam, "lam"), "lam")
        bad = np.any((lam < -0.5) | (lam >= 0.0))
    else:  # one λ: the exponents shape the graph
        lam = v.finite(lam, "lam")
        bad = not (-0.5 <= lam < 0.0)
    if bad:
        raise ValueError(f"lam: expected values in [-1/2, 0), got {np.asarray(lam).tolist()!r}")
    return lam, None if exponent is None else v.positive(exponent, "exponent")


def update(discretization: str, s, z, Ts: float, k1, k2, lam, exponent: float | None = None):
    """One sample of the law: the value ``u`` to hold and the next integral state.

    Parameters
    ----------
    discretization : {"euler", "implicit", "proper"}
        See the module's description.
    s, z : array_like or casadi.SX
        Sliding variable and integral state at the sample (any broadcastable
        shapes; CasADi symbols build the controller's graph).
    Ts : float or casadi.SX
        Sample time [s], positive (a CasADi symbol builds a graph with the
        sample time as an input, as the controllers' laws do).
    k1, k2 : array_like or casadi.SX
        Gains of the law, positive.
    lam : float or array_like
        λ in [−1/2, 0); with numpy inputs also an array broadcastable with
        ``s`` (one λ per entry), with CasADi inputs one number.
    exponent : float, optional
        The proportional exponent ``p``; ``1 + λ`` by default.

    Returns
    -------
    u, z_next
        The value held until the next sample (``ṡ = u`` for the nominal
        model) and the next integral state, numpy arrays (or CasADi
        expressions).

    Raises
    ------
    ValueError
        If ``discretization`` is unknown or ``Ts``, ``lam`` or ``exponent``
        is out of its range.

    Examples
    --------
    Inside the dead zone the implicit law lands the nominal ``s`` on zero:

    >>> u, z_next = update("implicit", 1e-4, 0.0, 0.01, 40.0, 200.0, -0.5)
    >>> float(1e-4 + 0.01 * u), float(z_next)
    (0.0, -0.01)
    """
    symbolic = any(isinstance(x, (ca.SX, ca.MX)) for x in (s, z, Ts, k1, k2))
    lam, exponent = _check(discretization, Ts, lam, exponent, arrays=not symbolic)
    if symbolic:
        h = Ts if isinstance(Ts, (ca.SX, ca.MX)) else float(Ts)
        return _update(_Casadi, discretization, s, z, h, k1, k2, lam, exponent)
    s, z, k1, k2 = (v.as_array(val, n) for n, val in (("s", s), ("z", z), ("k1", k1), ("k2", k2)))
    with np.errstate(all="ignore"):
        u, z_next = _update(_Numpy, discretization, s, z, float(Ts), k1, k2, lam, exponent)
    return np.asarray(u, dtype=float), np.asarray(z_next, dtype=float)


@functools.lru_cache(maxsize=64)
def _update_function(discretization, Ts, k1, k2, lams, exponent):
    s, z = ca.SX.sym("s", len(lams)), ca.SX.sym("z", len(lams))
    parts = [_update(_Casadi, discretization, s[i], z[i], Ts, k1, k2, lam, exponent)
             for i, lam in enumerate(lams)]
    u, z_next = ca.vertcat(*(a for a, _ in parts)), ca.vertcat(*(b for _, b in parts))
    return ca.Function(f"{discretization}_update", [s, z], [u, z_next], ["s", "z"], ["u", "z_next"])


def update_function(discretization: str, Ts: float, k1: float, k2: float, lam,
                    exponent: float | None = None) -> ca.Function:
    """The update of :func:`update` as one CasADi Function over channels, for fast repeated calls.

    The same graph as the controllers' (the gains here are numbers), built
    once per argument set and cached.

    Parameters
    ----------
    discretization : {"euler", "implicit", "proper"}
        See the module's description.
    Ts : float
        Sample time [s], positive.
    k1, k2 : float
        Gains of the law, positive.
    lam : float or sequence of float
        λ in [−1/2, 0), one per channel (a number: one channel).
    exponent : float, optional
        The proportional exponent; ``1 + λ`` by default.

    Returns
    -------
    casadi.Function
        ``f(s, z) -> (u, z_next)``, each with one entry per channel.

    Raises
    ------
    ValueError
        If an argument is out of its range.
    """
    lams = v.as_array(lam, "lam")
    if lams.ndim > 1 or lams.size == 0:
        raise ValueError(f"lam: expected a number or a sequence of numbers, got shape {lams.shape}")
    lams = tuple(float(_check(discretization, Ts, x, exponent)[0]) for x in lams.ravel())
    return _update_function(discretization, float(Ts), v.positive(k1, "k1"), v.positive(k2, "k2"),
                            lams, None if exponent is None else float(exponent))
