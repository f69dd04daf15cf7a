"""Sine and cosine as arithmetic: the same floats in every path of the package.

libm's ``sin`` and ``cos`` are calls that differ between libraries and that no
compiler vectorizes without changing their results. The model's Functions
(:mod:`flexexo.model.codegen`) therefore compute sine and cosine with additions,
multiplications, ``floor`` and selections only: Cody–Waite reduction by π/2
in three parts, then the fdlibm kernel polynomials. CasADi's virtual machine,
its generated C, scalar or rewritten over vector lanes (:mod:`flexexo.sim.lanes`),
and the Python reference loop all evaluate these operations in the same order
and give the same float, so a run gives bit for bit the same result compiled
or not, alone or in a batch. Against libm the two functions differ by at most
two units in the last place for ``|x| ≤ 2¹⁹·π`` (tested), which covers every
angle inside the divergence bounds (at most :data:`MAX_ANGLE_BOUND`).

Examples
--------
>>> import casadi as ca, math
>>> x = ca.SX.sym("x")
>>> f = ca.Function("f", [x], [sin(x), cos(x)])
>>> [abs(float(v) - ref(0.5)) <= 2 * math.ulp(ref(0.5)) for v, ref in zip(f(0.5), (math.sin, math.cos))]
[True, True]
"""
from __future__ import annotations

import casadi as ca

__all__ = ["MAX_ANGLE_BOUND", "sin", "cos", "sincos"]

#: rad: the largest angle bound a run may set, inside which the sine and cosine are accurate.
MAX_ANGLE_BOUND = 1e6

_2_OVER_PI = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e+00   # first 33 bits of π/2: n·_PIO2_1 is exact for |n| < 2²⁰
_PIO2_2 = 6.07710050630396597660e-11   # next 33 bits
_PIO2_3 = 2.02226624879595063154e-21   # π/2 − _PIO2_1 − _PIO2_2
_S = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
      2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_C = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
      -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)


def _reduce(x):
    """``x = n·π/2 + y`` with ``|y| ≲ π/4``, and the quadrant ``q = n − 4·round(n/4)`` in {−2, …, 1}."""
    n = ca.floor(x * _2_OVER_PI + 0.5)
    q = n - 4.0 * ca.floor(n * 0.25 + 0.5)
    return ((x - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_3, q


def _ksin(y):  # fdlibm __kernel_sin, |y| ≲ π/4
    S1, S2, S3, S4, S5, S6 = _S
    z = y * y
    return y + (z * y) * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))


def _kcos(y):  # fdlibm __kernel_cos, |y| ≲ π/4
    C1, C2, C3, C4, C5, C6 = _C
    z = y * y
    r = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + z * r)


def _odd(q):
    return ca.logic_or(q == 1.0, q == -1.0)


def sincos(x):
    """``(sin(x), cos(x))`` of a CasADi expression, from one reduction and one pair of kernels.

    :func:`sin` and :func:`cos` are its two halves; where both are needed, as
    in the model's Functions, one call instead of two takes 99 operations
    instead of 149, with the same floats.

    Parameters
    ----------
    x : casadi.SX or casadi.MX
        Angle [rad].

    Returns
    -------
    (casadi.SX, casadi.SX) or (casadi.MX, casadi.MX)
    """
    y, q = _reduce(x)
    ks, kc, odd = _ksin(y), _kcos(y), _odd(q)
    vs, vc = ca.if_else(odd, kc, ks), ca.if_else(odd, ks, kc)
    return (ca.if_else(ca.logic_or(q == -2.0, q == -1.0), -vs, vs),
            ca.if_else(ca.logic_or(q == 1.0, q == -2.0), -vc, vc))


def sin(x):
    """``sin(x)`` of a CasADi expression, from arithmetic alone (see the module's docstring).

    Parameters
    ----------
    x : casadi.SX or casadi.MX
        Angle [rad].

    Returns
    -------
    casadi.SX or casadi.MX
    """
    return sincos(x)[0]


def cos(x):
    """``cos(x)`` of a CasADi expression, from arithmetic alone (see the module's docstring).

    Parameters
    ----------
    x : casadi.SX or casadi.MX
        Angle [rad].

    Returns
    -------
    casadi.SX or casadi.MX
    """
    return sincos(x)[1]
