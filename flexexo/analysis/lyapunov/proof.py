"""Each step of the proof of Theorem 1 where a lemma is applied, Eqs. (15)–(28), sampled as printed.

A registry of the steps (``PROOF_STEPS``), each inequality's two sides at
sampled points, its margin, the region where it fails, and the gain
conditions that the proof's steps need (ε1, ε23, the smallest k1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexexo import _validation as v
from flexexo.analysis.lyapunov.homogeneity import V, _lam_open, spow
from flexexo.analysis.lyapunov.lemmas import lemma4_constants, max_ratio

__all__ = ["ProofStep", "StepCheck", "PROOF_STEPS", "proof_points", "proof_step_sides",
           "proof_step_margin", "check_proof_step", "eps1_min", "eps23_min",
           "proof_gain_condition", "proof_k1_min"]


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
        The ``key`` of a :class:`ProofStep` of ``PROOF_STEPS``.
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
        The ``key`` of a :class:`ProofStep` of ``PROOF_STEPS``.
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
