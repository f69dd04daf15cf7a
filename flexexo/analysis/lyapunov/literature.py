"""The super-twisting algorithm (λ = −1/2) from the literature.

Its published gain conditions as reached (Moreno and Osorio), the feasibility
boundary of the quadratic-Lyapunov LMI in closed form and numerically, and the
worst-case perturbation's half-turn, in closed form and simulated.

    ṡ = −k1⌈s⌋^(1/2) + z,   ż = −k2 sign(s) + ϱ(t),   |ϱ| ≤ L   (Eq. (11) at λ = −1/2, ϱ = φ̇).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import schur

from flexexo import _validation as v
from flexexo.analysis.lyapunov.homogeneity import spow

__all__ = ["moreno_osorio_condition", "sta_lmi_boundary", "sta_lmi_certificate",
           "sta_lmi_boundary_numeric", "STA_PERTURBATIONS", "sta_half_turn",
           "sta_worst_case_boundary", "sta_worst_case_run"]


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
    """Moreno and Osorio's sufficient gain condition for the super-twisting algorithm (2012), as quoted.

    For ``ẋ1 = −k1|x1|^(1/2) sign x1 + x2 + ϱ1``, ``ẋ2 = −k2 sign x1 + ϱ2`` with
    ``|ϱ1| ≤ δ1|x1|^(1/2)`` and ``|ϱ2| ≤ δ2``, finite-time convergence if

        k1 > 2δ1,   k2 > k1 (5δ1 k1 + 6δ2 + 4(δ1 + δ2/k1)²) / (2(k1 − 2δ1)).

    The primary source is Moreno and Osorio, "Strict Lyapunov functions for the
    super-twisting algorithm", IEEE Trans. Automatic Control 57(4):1035–1040, 2012
    (doi:10.1109/TAC.2012.2186179), the journal version of the Lyapunov approach of their
    conference paper (IEEE CDC 2008, pp. 2856–2861). The formula above is as Eq. (11) of
    Guo et al. (J. Phys.: Conf. Ser. 3043, 012119, 2025) quotes it from them: the journal's
    own text could not be read for this package, so the formula has not been compared with
    it. What is checked (``tests/test_lyapunov.py``): the reduction, with ϱ1 = 0 and
    δ2 = L, to ``k2 > 3L + 2L²/k1²`` (this module's); that the condition is homogeneous
    (k1 and δ1 per √L, k2 per L leave it unchanged), as any condition for this loop must be;
    that every gain pair it admits is also admitted by the quadratic-Lyapunov LMI
    (:func:`sta_lmi_boundary`), as a condition derived from a quadratic Lyapunov function
    must be; and that every such pair rejects the worst-case perturbation
    (:func:`sta_half_turn` below 1).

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
