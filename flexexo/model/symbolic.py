"""Symbolic model of the flexible two-link arm (sympy).

Everything here returns sympy expressions and symbol lists; numbers enter only
through the generated code and :class:`flexexo.Params`. The derivation follows
Section 2 of the paper:

* :func:`derive` — M(q), C(q, q̇), G(q) by Euler–Lagrange for two rigid links
  (the paper's point masses are the case ``lc = l``, ``I = 0``), the flexible
  joint model of Eq. (3), and the exact fourth-order relation
  ``q⁽⁴⁾ = A(q) τ + b(x)`` with ``A = M⁻¹ K J⁻¹``;
* :func:`paper_matrices` — M, C, G as printed in Section 2.2;
* :func:`state_transformation` — Eqs. (4)–(5) and d1, d2 derived and printed;
* :func:`sliding_surface` — Eqs. (6)–(7) and the explicit control law that
  makes ``ṡ = u_m``.

This module imports sympy; the package's run-time path does not.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp

from flexexo.model.params import PARAM_NAMES

__all__ = ["Derivation", "derive", "paper_matrices", "state_transformation",
           "sliding_surface", "cancellation_residual", "CancellationResidual", "is_zero",
           "hurwitz_cubic", "latex"]


_LATEX_NAMES = {"dq1": r"\dot q_1", "dq2": r"\dot q_2", "theta1": r"\theta_1",
                "theta2": r"\theta_2", "dtheta1": r"\dot\theta_1", "dtheta2": r"\dot\theta_2",
                "lc1": "l_{c1}", "lc2": "l_{c2}", "tau1": r"\tau_1", "tau2": r"\tau_2"}


def latex(expr) -> str:
    """LaTeX of an expression with the model's symbols typeset as in the paper.

    Parameters
    ----------
    expr : sympy.Basic
        Expression or matrix in the symbols of :func:`derive`.

    Returns
    -------
    str
        ``sympy.latex`` with e.g. ``dq1`` as ``\\dot q_1`` and ``theta1``
        as ``\\theta_1``.

    Examples
    --------
    >>> d = derive()
    >>> print(latex(d.dq[0] + d.theta[1]))
    \\dot q_1 + \\theta_2
    """
    names = {s: _LATEX_NAMES[s.name] for s in expr.free_symbols if s.name in _LATEX_NAMES}
    return sp.latex(expr, symbol_names=names)


def is_zero(expr) -> bool:
    """True if ``expr`` (scalar or matrix) simplifies to exactly zero.

    Parameters
    ----------
    expr : sympy.Expr or sympy.MatrixBase
        Scalar expression, or a matrix checked entry by entry.

    Returns
    -------
    bool
        ``True`` if sympy simplifies it (after expanding products and
        trigonometric functions) to 0; ``False`` means not proved zero.

    Examples
    --------
    >>> q1 = derive().q[0]
    >>> is_zero(sp.sin(q1)**2 + sp.cos(q1)**2 - 1)
    True
    """
    if isinstance(expr, sp.MatrixBase):
        return all(is_zero(e) for e in expr)
    return sp.simplify(sp.expand_trig(sp.expand(expr))) == 0


@dataclass(frozen=True)
class Derivation:
    """Symbols and expressions of the flexible-joint model.

    Attributes
    ----------
    q, dq, theta, dtheta : sympy.Matrix (2×1)
        Joint angles, joint rates, motor angles, motor rates.
    x : sympy.Matrix (8×1)
        State in flexexo's order ``[q1, q2, q̇1, q̇2, θ1, θ2, θ̇1, θ̇2]``.
    tau : sympy.Matrix (2×1)
        Motor torques.
    w : sympy.Matrix (4×1)
        External torques ``[w_q1, w_q2, w_m1, w_m2]``: joint side, then motor side.
    p : sympy.Matrix (15×1)
        Parameters in the order of :data:`flexexo.model.params.PARAM_NAMES`.
    M, C, G : sympy.Matrix
        Inertia (2×2), Coriolis (2×2, Christoffel form) and gravity (2×1).
    kinetic, potential, energy : sympy.Expr
        Link kinetic and potential energy, and total energy including motors
        and springs.
    K, J, B : sympy.Matrix (2×2)
        Diagonal stiffness, motor inertia and motor damping.
    f : sympy.Matrix (8×1)
        Right-hand side ``ẋ = f(x, τ, w)`` of Eq. (3).
    accel, jerk : sympy.Matrix (2×1)
        q̈ and q⁽³⁾ as functions of the state (independent of τ).
    A : sympy.Matrix (2×2)
        ∂q⁽⁴⁾/∂τ obtained by differentiation.
    b : sympy.Matrix (2×1)
        q⁽⁴⁾ at τ = 0, w = 0.
    """

    q: sp.Matrix
    dq: sp.Matrix
    theta: sp.Matrix
    dtheta: sp.Matrix
    x: sp.Matrix
    tau: sp.Matrix
    w: sp.Matrix
    p: sp.Matrix
    M: sp.Matrix
    C: sp.Matrix
    G: sp.Matrix
    kinetic: sp.Expr
    potential: sp.Expr
    energy: sp.Expr
    K: sp.Matrix
    J: sp.Matrix
    B: sp.Matrix
    f: sp.Matrix
    accel: sp.Matrix
    jerk: sp.Matrix
    A: sp.Matrix
    b: sp.Matrix

    def param(self, name: str) -> sp.Symbol:
        """The symbol of the parameter called ``name``.

        Parameters
        ----------
        name : str
            One of :data:`flexexo.model.params.PARAM_NAMES`, e.g. ``"K1"``.

        Returns
        -------
        sympy.Symbol

        Raises
        ------
        ValueError
            If ``name`` is not a parameter name.
        """
        return self.p[PARAM_NAMES.index(name)]


def _param_symbols():
    # Masses, lengths, inertias of the motors and stiffnesses are positive; the
    # link inertias, gravity and damping may be zero. (Passing positive=False
    # together with nonnegative=True would tell sympy the symbol IS zero.)
    nonneg = ("I1", "I2", "g", "B1", "B2")
    return sp.Matrix([sp.Symbol(n, nonnegative=True, real=True) if n in nonneg
                      else sp.Symbol(n, positive=True, real=True) for n in PARAM_NAMES])


def _christoffel_coriolis(M, q, dq):
    """C(q, q̇) from the Christoffel symbols of M; makes Ṁ − 2C skew-symmetric."""
    n = len(q)
    C = sp.zeros(n, n)
    for k in range(n):
        for j in range(n):
            C[k, j] = sum(sp.Rational(1, 2) * (sp.diff(M[k, j], q[i]) + sp.diff(M[k, i], q[j])
                                                - sp.diff(M[i, j], q[k])) * dq[i]
                          for i in range(n))
    return C.applyfunc(sp.simplify)


def _time_derivative(expr, x, xdot):
    """d/dt of an expression of the state along ẋ."""
    return expr.jacobian(x) * xdot


@functools.lru_cache(maxsize=None)
def derive() -> Derivation:
    """Derive the flexible two-link model symbolically (cached).

    Returns
    -------
    Derivation
        All symbols and expressions; see its attributes.

    Notes
    -----
    Angles are measured from the horizontal, as the printed G(q) implies
    (``cos q1`` for the gravity torque). Link i is a rigid body of mass
    ``mi`` with its centre at ``lci`` along the link and inertia ``Ii`` about
    that centre; gravity ``g`` acts along −y.
    """
    q = sp.Matrix(sp.symbols("q1 q2", real=True))
    dq = sp.Matrix(sp.symbols("dq1 dq2", real=True))
    th = sp.Matrix(sp.symbols("theta1 theta2", real=True))
    dth = sp.Matrix(sp.symbols("dtheta1 dtheta2", real=True))
    tau = sp.Matrix(sp.symbols("tau1 tau2", real=True))
    w = sp.Matrix(sp.symbols("w_q1 w_q2 w_m1 w_m2", real=True))
    p = _param_symbols()
    P = dict(zip(PARAM_NAMES, p))
    x = sp.Matrix([*q, *dq, *th, *dth])

    # Centres of mass and angular rates of the two links.
    q1, q2 = q
    r1 = sp.Matrix([P["lc1"] * sp.cos(q1), P["lc1"] * sp.sin(q1)])
    r2 = sp.Matrix([P["l1"] * sp.cos(q1) + P["lc2"] * sp.cos(q1 + q2),
                    P["l1"] * sp.sin(q1) + P["lc2"] * sp.sin(q1 + q2)])
    v1, v2 = r1.jacobian(q) * dq, r2.jacobian(q) * dq
    om1, om2 = dq[0], dq[0] + dq[1]
    kinetic = (P["m1"] * (v1.T * v1)[0] + P["m2"] * (v2.T * v2)[0]
               + P["I1"] * om1**2 + P["I2"] * om2**2) / 2
    kinetic = sp.simplify(sp.trigsimp(sp.expand(kinetic)))
    potential = P["g"] * (P["m1"] * r1[1] + P["m2"] * r2[1])

    M = sp.hessian(kinetic, dq).applyfunc(lambda e: sp.trigsimp(sp.simplify(e)))
    C = _christoffel_coriolis(M, q, dq)
    G = sp.Matrix([potential]).jacobian(q).T.applyfunc(sp.simplify)

    K = sp.diag(P["K1"], P["K2"])
    J = sp.diag(P["J1"], P["J2"])
    B = sp.diag(P["B1"], P["B2"])
    spring = K * (th - q)

    # Eq. (3): M q̈ + C q̇ + G = K(θ − q) + w_q ;  J θ̈ + B θ̇ + K(θ − q) = τ + w_m
    Minv = M.inv()
    ddq = Minv * (spring - C * dq - G + w[:2, :])
    ddth = J.inv() * (tau + w[2:, :] - B * dth - spring)
    f = sp.Matrix([*dq, *ddq, *dth, *ddth])

    energy = (kinetic + potential + (dth.T * J * dth)[0] / 2
              + ((th - q).T * K * (th - q))[0] / 2)

    # Exact linearization: q̈ and q⁽³⁾ do not depend on τ; q⁽⁴⁾ is affine in τ.
    free = {**{wi: 0 for wi in w}}
    f0 = f.subs(free)
    accel = ddq.subs(free)
    jerk = _time_derivative(accel, x, f0)
    snap = _time_derivative(jerk, x, f0)
    A = snap.jacobian(tau)
    b = snap.subs({t: 0 for t in tau})
    return Derivation(q=q, dq=dq, theta=th, dtheta=dth, x=x, tau=tau, w=w, p=p,
                      M=M, C=C, G=G, kinetic=kinetic, potential=potential,
                      energy=energy, K=K, J=J, B=B, f=f, accel=accel, jerk=jerk,
                      A=A, b=b)


def paper_matrices(d: Derivation | None = None):
    """M, C, G exactly as printed in Section 2.2 of the paper.

    Parameters
    ----------
    d : Derivation, optional
        The model of :func:`derive`; derived (and cached) if not given.

    Returns
    -------
    M, C, G : sympy.Matrix
        In the symbols of :func:`derive`.
    """
    d = d or derive()
    m1, m2, l1, l2, g = (d.param(n) for n in ("m1", "m2", "l1", "l2", "g"))
    q1, q2 = d.q
    dq1, dq2 = d.dq
    c2, s2 = sp.cos(q2), sp.sin(q2)
    M = sp.Matrix([[(m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2,
                    m2 * l2**2 + m2 * l1 * l2 * c2],
                   [m2 * l2**2 + m2 * l1 * l2 * c2, m2 * l2**2]])
    C = sp.Matrix([[-m2 * l1 * l2 * dq2 * s2, -m2 * l1 * l2 * (dq1 + dq2) * s2],
                   [m2 * l1 * l2 * dq1 * s2, 0]])
    G = sp.Matrix([(m1 + m2) * l1 * g * sp.cos(q1) + m2 * l2 * g * sp.cos(q1 + q2),
                   m2 * l2 * g * sp.cos(q1 + q2)])
    return M, C, G


def point_mass_substitution(d: Derivation | None = None) -> dict:
    """Substitution ``lci -> li, Ii -> 0`` that gives the paper's point-mass links."""
    d = d or derive()
    return {d.param("lc1"): d.param("l1"), d.param("lc2"): d.param("l2"),
            d.param("I1"): 0, d.param("I2"): 0}


@dataclass(frozen=True)
class StateTransformation:
    """Eqs. (4)–(5): states x1..x4 and the lumped disturbances d1, d2.

    ``w1`` is a load torque on the joint side (it enters the link equation as
    ``M q̈ + C q̇ + G + w1 = K(θ − q)``, as the printed d1 requires) and ``w2``
    an acceleration disturbance on the motor side (``θ̈ = J⁻¹(τ − Bθ̇ −
    K(θ − q)) − w2``, as the printed d2 requires).

    Attributes
    ----------
    w1, w2 : sympy.Matrix (2×1)
        The disturbance symbols.
    d1, d2 : sympy.Matrix (2×1)
        Derived: what makes ``ẋ2 = x3 + d1`` and ``ẋ4 = J⁻¹τ + d2`` hold.
    d1_printed, d2_printed : sympy.Matrix (2×1)
        As printed (``d2_printed`` with the printed ``C`` read as ``C·[1, 1]ᵀ``).
    d2_printed_corrected : sympy.Matrix (2×1)
        The printed d2 with ``C q̇`` in place of ``C``.
    xdot2_residual, xdot4_residual : sympy.Matrix (2×1)
        ``ẋ2 − (x3 + d1)`` and ``ẋ4 − (J⁻¹τ + d2)``; zero by construction.
    """

    w1: sp.Matrix
    w2: sp.Matrix
    d1: sp.Matrix
    d2: sp.Matrix
    d1_printed: sp.Matrix
    d2_printed: sp.Matrix
    d2_printed_corrected: sp.Matrix
    xdot2_residual: sp.Matrix
    xdot4_residual: sp.Matrix


def state_transformation(d: Derivation | None = None) -> StateTransformation:
    """Derive d1 and d2 of Eqs. (4)–(5) and set them beside the printed ones.

    With ``x1 = q``, ``x2 = q̇``, ``x3 = θ − q``, ``x4 = θ̇ − q̇``, the model
    becomes ``ẋ2 = x3 + d1`` and ``ẋ4 = J⁻¹τ + d2``; d1 and d2 are whatever
    makes these identities hold.

    Parameters
    ----------
    d : Derivation, optional
        The model of :func:`derive`; derived (and cached) if not given.

    Returns
    -------
    StateTransformation
        Derived and printed d1, d2, and the residuals of the identities.
    """
    d = d or derive()
    w1 = sp.Matrix(sp.symbols("w1_1 w1_2", real=True))
    w2 = sp.Matrix(sp.symbols("w2_1 w2_2", real=True))
    Minv, Jinv = d.M.inv(), d.J.inv()
    x3 = d.theta - d.q
    ddq = Minv * (d.K * x3 - d.C * d.dq - d.G - w1)
    ddth = Jinv * (d.tau - d.B * d.dtheta - d.K * x3) - w2
    d1 = ddq - x3
    d2 = (ddth - ddq) - Jinv * d.tau
    eye = sp.eye(2)
    d1_printed = (Minv * d.K - eye) * x3 - Minv * (d.C * d.dq + d.G + w1)
    # As printed: "+ M⁻¹(q)(C(q, q̇) + G(q) + w1)", a matrix added to vectors.
    # Read with C standing alone it cannot be evaluated; the closest literal
    # reading multiplies C by the vector of ones.
    ones = sp.Matrix([1, 1])
    d2_printed = (-Jinv * d.B * d.dtheta - (Jinv * d.K + Minv * d.K) * x3
                  + Minv * (d.C * ones + d.G + w1) - w2)
    d2_printed_corrected = (-Jinv * d.B * d.dtheta - (Jinv * d.K + Minv * d.K) * x3
                            + Minv * (d.C * d.dq + d.G + w1) - w2)
    return StateTransformation(
        w1=w1, w2=w2, d1=d1, d2=d2, d1_printed=d1_printed, d2_printed=d2_printed,
        d2_printed_corrected=d2_printed_corrected,
        xdot2_residual=ddq - (x3 + d1), xdot4_residual=(ddth - ddq) - (Jinv * d.tau + d2))


@dataclass(frozen=True)
class SlidingSurface:
    """Eqs. (6)–(7) in error coordinates, and the control laws.

    Attributes
    ----------
    c : sympy.Matrix (3×1)
        Surface gains c1, c2, c3.
    ref : sympy.Matrix (10×1)
        ``[q_r, q̇_r, q̈_r, q_r⁽³⁾, q_r⁽⁴⁾]`` stacked per derivative (2 each).
    u_m : sympy.Matrix (2×1)
        Output of the reaching law.
    e : list of sympy.Matrix
        e1..e4 of Eq. (6): ``q_r − q``, ``q̇_r − q̇``, ``q̈_r − q̈``, ``q_r⁽³⁾ − q⁽³⁾``.
    s : sympy.Matrix (2×1)
        The sliding variable, Eq. (6).
    sdot : sympy.Matrix (2×1)
        ṡ along the plant with torque τ, Eq. (7).
    tau_explicit : sympy.Matrix (2×1)
        ``τ = J K⁻¹ M (c1 ė1 + c2 ė2 + c3 ė3 + q_r⁽⁴⁾ − b − u_m)``, which makes ṡ = u_m.
    eq9_residual : sympy.Matrix (2×1)
        Eq. (9) read literally, as ``τ − J(…(τ)…)``; it is implicit in τ
        through d̈1.
    opaque : tuple of sympy.Matrix
        The symbols standing for q̈, q⁽³⁾ and b(x).
    substitution : dict
        Maps the opaque symbols to the model's expressions.
    """

    c: sp.Matrix
    ref: sp.Matrix
    u_m: sp.Matrix
    e: list
    s: sp.Matrix
    sdot: sp.Matrix
    tau_explicit: sp.Matrix
    eq9_residual: sp.Matrix
    opaque: tuple
    substitution: dict


def sliding_surface(d: Derivation | None = None) -> SlidingSurface:
    """Build the sliding variable, its derivative and the control laws.

    q̈, q⁽³⁾ and b(x) enter as opaque symbols (``opaque``), so that the
    identities about the control law are proved for any plant of the form
    ``q⁽⁴⁾ = A τ + b``; ``substitution`` replaces them by the model's
    expressions.

    Parameters
    ----------
    d : Derivation, optional
        The model of :func:`derive`; derived (and cached) if not given.

    Returns
    -------
    SlidingSurface
        Symbols, sliding variable, ṡ and the control laws; see its attributes.
    """
    d = d or derive()
    c = sp.Matrix(sp.symbols("c1 c2 c3", real=True))
    ref = sp.Matrix(sp.symbols("qr1 qr2 dqr1 dqr2 ddqr1 ddqr2 d3qr1 d3qr2 d4qr1 d4qr2",
                               real=True))
    u_m = sp.Matrix(sp.symbols("u_m1 u_m2", real=True))
    a_ = sp.Matrix(sp.symbols("a1 a2", real=True))      # stands for q̈(x)
    j_ = sp.Matrix(sp.symbols("j1 j2", real=True))      # stands for q⁽³⁾(x)
    b_ = sp.Matrix(sp.symbols("b1 b2", real=True))      # stands for b(x)
    r = [ref[2 * k:2 * k + 2, :] for k in range(5)]
    e = [r[0] - d.q, r[1] - d.dq, r[2] - a_, r[3] - j_]
    s = c[0] * e[0] + c[1] * e[1] + c[2] * e[2] + e[3]
    snap = d.A * d.tau + b_
    edot = [e[1], e[2], e[3], r[4] - snap]
    sdot = c[0] * edot[0] + c[1] * edot[1] + c[2] * edot[2] + edot[3]
    v = c[0] * e[1] + c[1] * e[2] + c[2] * e[3] + r[4]
    tau_explicit = d.J * d.K.inv() * d.M * (v - b_ - u_m)
    # Eq. (9) literally: τ = J(c1 ė1 + c2 ė2 + c3 ė3 + q_d⁽⁴⁾ − u_m − d2 − d̈1),
    # with d2 = ẋ4 − J⁻¹τ and d̈1 = q⁽⁴⁾ − ẍ3 = q⁽⁴⁾ − (θ̈ − q̈) along the plant.
    ddth = d.J.inv() * (d.tau - d.B * d.dtheta - d.K * (d.theta - d.q))
    d2 = (ddth - a_) - d.J.inv() * d.tau
    dd1 = snap - (ddth - a_)
    eq9_residual = d.tau - d.J * (v - u_m - d2 - dd1)
    subs = {**dict(zip(a_, d.accel)), **dict(zip(j_, d.jerk)), **dict(zip(b_, d.b))}
    return SlidingSurface(c=c, ref=ref, u_m=u_m, e=e, s=s, sdot=sdot,
                          tau_explicit=tau_explicit, eq9_residual=eq9_residual,
                          opaque=(a_, j_, b_), substitution=subs)


@dataclass(frozen=True)
class CancellationResidual:
    """Eq. (11)'s φ, derived: what the law's cancellation leaves in ṡ.

    The controller computes its sliding variable ``ŝ`` and its torque from its
    model: ``â``, ``ĵ`` stand for the model's q̈ and q⁽³⁾ at the state it
    uses, ``Â``, ``b̂`` for the model's ``q⁽⁴⁾ = Âτ + b̂``. Along the plant,
    ``a`` is the true q̈, and ``da``, ``dj`` the time derivatives of ``â``,
    ``ĵ`` (so ``da = ĵ`` and ``dj = Aτ + b`` when the model is the plant).
    With the torque ``τ̂`` of ``SlidingSurface.tau_explicit`` for the
    model, ``dŝ/dt = u_m + φ`` exactly, whatever the reference.

    Attributes
    ----------
    opaque : dict
        Name -> symbols: ``a``, ``a_hat``, ``j_hat``, ``da_hat``, ``dj_hat``
        (2×1 each), ``A_hat`` (2×2), ``b_hat`` (2×1).
    tau : sympy.Matrix (2×1)
        The torque the law commands for the model (depends on u_m and the reference).
    sdot : sympy.Matrix (2×1)
        ``dŝ/dt`` along the plant.
    phi : sympy.Matrix (2×1)
        ``dŝ/dt − u_m``, derived.
    phi_closed : sympy.Matrix (2×1)
        ``c2(â − a) + c3(ĵ − dâ) + (Âτ + b̂ − dĵ)`` with τ the symbols
        ``Derivation.tau``: the residual per level (acceleration, jerk,
        snap), in which neither the reference nor ``u_m`` appears once the
        commanded torque is given; equal to ``phi`` at ``τ = tau``.
    """

    opaque: dict
    tau: sp.Matrix
    sdot: sp.Matrix
    phi: sp.Matrix
    phi_closed: sp.Matrix


def cancellation_residual(d: Derivation | None = None) -> CancellationResidual:
    """Derive φ of Eq. (11) as the residual of an imperfect cancellation.

    Eq. (11) writes ``ṡ = −k1⌈s⌋^(1+λ) + z_m + φ`` with ``φ̇ = −d2 − c2 d1``.
    Here φ is defined as what is left of ``dŝ/dt`` once the law's torque,
    computed for the controller's model, has cancelled what that model
    predicts; Assumption 1's ``μ1 + μ2`` is then a bound on ``|φ̇|``
    (Eq. 25).

    Parameters
    ----------
    d : Derivation, optional
        The model of :func:`derive`, for the symbols of the state and torque.

    Returns
    -------
    CancellationResidual
    """
    d = d or derive()
    ss = sliding_surface(d)
    c, r, u_m = ss.c, ss.ref, ss.u_m
    sym = lambda name, n=2: sp.Matrix(sp.symbols(" ".join(f"{name}{i + 1}" for i in range(n)),  # noqa: E731
                                                 real=True))
    a, a_hat, j_hat, da_hat, dj_hat, b_hat = (sym(n) for n in ("a", "ahat", "jhat", "dahat",
                                                               "djhat", "bhat"))
    A_hat = sp.Matrix(2, 2, sp.symbols("Ahat11 Ahat12 Ahat21 Ahat22", real=True))
    rr = [r[2 * k:2 * k + 2, :] for k in range(5)]
    e1, e2 = rr[0] - d.q, rr[1] - d.dq
    # ŝ = c1 e1 + c2 e2 + c3 (q̈_r − â) + (q_r⁽³⁾ − ĵ), differentiated along the plant
    sdot = c[0] * e2 + c[1] * (rr[2] - a) + c[2] * (rr[3] - da_hat) + (rr[4] - dj_hat)
    v_hat = c[0] * e2 + c[1] * (rr[2] - a_hat) + c[2] * (rr[3] - j_hat) + rr[4]
    tau = A_hat.inv() * (v_hat - b_hat - u_m)  # the explicit form of Eq. (9) for the model
    phi = (sdot - u_m).applyfunc(sp.simplify)
    # per level, with the commanded torque as the symbol d.tau
    phi_closed = c[1] * (a_hat - a) + c[2] * (j_hat - da_hat) + (A_hat * d.tau + b_hat - dj_hat)
    return CancellationResidual(
        opaque={"a": a, "a_hat": a_hat, "j_hat": j_hat, "da_hat": da_hat, "dj_hat": dj_hat,
                "A_hat": A_hat, "b_hat": b_hat},
        tau=tau, sdot=sdot, phi=phi, phi_closed=phi_closed)


def hurwitz_cubic(c1, c2, c3):
    """Routh–Hurwitz test of ``p³ + c3 p² + c2 p + c1`` (the surface s = 0).

    On s = 0 the error obeys ``e⁽³⁾ + c3 ë + c2 ė + c1 e = 0``; it decays
    only if this polynomial is Hurwitz: all of c1, c2, c3 > 0 and c3·c2 > c1.

    Parameters
    ----------
    c1, c2, c3 : float or sympy.Expr
        Surface gains [1/s³, 1/s², 1/s]; symbolic gains must compare to a
        definite truth value.

    Returns
    -------
    bool
        True if the cubic is Hurwitz.

    Examples
    --------
    >>> hurwitz_cubic(50, 1, 1), hurwitz_cubic(50, 3 * 50 ** (2 / 3), 3 * 50 ** (1 / 3))
    (False, True)
    """
    return bool(c1 > 0 and c2 > 0 and c3 > 0 and c3 * c2 > c1)
