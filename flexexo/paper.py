"""What the paper prints: its tables and its claims, as data.

Keeping the paper's own numbers in one place lets every chapter set them
beside what the simulation computes, and lets a test check that no chapter
types them again.
"""
from __future__ import annotations

from flexexo.model.params import TABLE1

__all__ = ["TABLE1", "TABLE2", "ERRATA", "FINDINGS", "SEVERITY", "surface_gains", "FAST_SURFACE_TIME",
           "CASE4_REVERSALS_PRINTED", "SURFACE_READINGS", "DEFAULT_SURFACE_READING"]

#: The readings of Table 2's surface gains that :func:`surface_gains` knows.
SURFACE_READINGS = ("triple_pole", "literal", "fast_triple_pole")
#: The reproduction's reading, used wherever a reading is not given: the printed
#: c1 with a Hurwitz surface (the printed c2 = c3 = 1 are unstable, see the errata).
DEFAULT_SURFACE_READING = "triple_pole"

#: Table 2 of the paper, as printed (units not stated there).
TABLE2 = {
    "pid": {"kp": (0.15, 2.0), "ki": (1.0, 15.0), "kd": (0.001, 0.005)},
    "stsmc": {"c1": 50.0, "c2": 1.0, "c3": 1.0, "k1": 40.0, "k2": 200.0},
    "istsmc": {"c1": 50.0, "c2": 1.0, "c3": 1.0, "k1": 40.0, "k2": 200.0, "lam": -0.3},
}

#: Discrepancies between the printed equations and the derivation. Each entry
#: names the notebook whose cells demonstrate it and, where given, the section
#: (a label of that notebook) that does.
ERRATA = [
    {"id": "d2-Cqdot", "severity": "notation", "where": "Eq. (5), d2",
     "printed": "M⁻¹(q)(C(q, q̇) + G(q) + w1)",
     "finding": "C must multiply q̇: the derived d2 contains M⁻¹(C q̇ + G + w1); "
                "the printed term adds a matrix to vectors.",
     "shown_in": "notebooks/01_model"},
    {"id": "w-sides", "severity": "notation", "where": "text after Eq. (5)",
     "printed": "w1, w2 are the external disturbance on the motor side and joint side",
     "finding": "w1 enters the link equation (through d1) and w2 the motor equation: "
                "the sides are swapped in the text.",
     "shown_in": "notebooks/01_model"},
    {"id": "eq8-ddot-d1", "severity": "notation", "where": "Eq. (8)",
     "printed": "τ = J(… + q̇_d⁽⁴⁾ − u_m − d2 − ḋ1)",
     "finding": "ė4 contains d̈1, not ḋ1 (Eq. (9) has d̈1), and q̇_d⁽⁴⁾ should read q_r⁽⁴⁾.",
     "shown_in": "notebooks/01_model"},
    {"id": "eq8-exponent", "severity": "result", "where": "Eq. (8)",
     "printed": "u_m = −k1 |s|^1 sign(s) + z_m",
     "finding": "the super-twisting algorithm uses |s|^(1/2); with |s|^1 the law is a "
                "linear term plus a switching integral. Eq. (9) at λ = −1/2 gives |s|^(1/2).",
     "shown_in": "notebooks/01_model"},
    {"id": "eq9-implicit", "severity": "proof", "where": "Eq. (9)",
     "printed": "τ = J(c1 ė1 + c2 ė2 + c3 ė3 + q_d⁽⁴⁾ − u_m − d2 − d̈1)",
     "finding": "d̈1 depends on τ (through θ̈ and q⁽⁴⁾), so the law is implicit in τ; "
                "solving it gives τ = J K⁻¹ M (c1 ė1 + c2 ė2 + c3 ė3 + q_r⁽⁴⁾ − b − u_m).",
     "shown_in": "notebooks/01_model"},
    {"id": "surface-hurwitz", "severity": "result", "where": "Eq. (6) with Table 2",
     "printed": "s = c1 e1 + c2 e2 + c3 e3 + e4 with c1 = 50, c2 = 1, c3 = 1",
     "finding": "on s = 0 the error obeys e⁽³⁾ + c3 ë + c2 ė + c1 e = 0, whose polynomial "
                "p³ + p² + p + 50 is not Hurwitz (c3·c2 < c1): the sliding surface is unstable.",
     "shown_in": "notebooks/01_model"},
    {"id": "assumption1-lower", "severity": "notation", "where": "Assumption 1",
     "printed": "flexible lower limb exoskeleton",
     "finding": "the paper is about an upper-limb exoskeleton.",
     "shown_in": "notebooks/01_model"},
    {"id": "pid-unstable", "severity": "result", "where": "Table 2, PID",
     "printed": "kp1 = 0.15, ki1 = 1, kd1 = 0.001; kp2 = 2, ki2 = 15, kd2 = 0.005",
     "finding": "on the flexible arm of Table 1 (springs read as N·m/rad), no reading of these gains "
                "scanned (units, feedback on q or θ, gravity compensation, parallel or ideal form, "
                "gear ratio, sign, plane; two equilibria) gives a stable linearized sampled loop, and "
                "the simulated runs are lost within seconds even with exact sensors; the paper's PID "
                "tracks with 11 % overshoot.",
     "shown_in": "notebooks/22_errata"},
    {"id": "reversal-times", "severity": "notation", "where": "Case 4 text",
     "printed": "At 4 s and 10 s, the joint trajectories are reversed",
     "finding": "q_r = A sin(0.5 t) reverses at t = π, 3π, … ≈ 3.14 s and 9.42 s.",
     "shown_in": "notebooks/22_errata"},
    {"id": "surface-needs-model", "severity": "result", "where": "Eqs. (6), (9)",
     "printed": "e3 = q̈_r − x3 − d1, e4 = q_r⁽³⁾ − x4 − ḋ1",
     "finding": "s itself needs d1 and ḋ1, i.e. q̈ and q⁽³⁾ from the model: a model error biases "
                "the surface, and the reaching law cannot remove that bias.",
     "shown_in": "notebooks/21_assumptions"},
    {"id": "lemma2-exponent", "severity": "proof", "where": "Lemma 2",
     "printed": "… ≤ g(2^(g−2) + 2)(|a − b|^h + |a − b||b|^(g−1))",
     "finding": "h is not defined in Lemma 2; with |a − b|^g the inequality holds on every sampled "
                "point, with an unrelated h in (0, 1] it fails.",
     "shown_in": "notebooks/30_stability"},
    {"id": "lemma3-exponent", "severity": "proof", "where": "Lemma 3",
     "printed": "… + β/(α+β) h(a, b)^(α/β) |b|^(α+β)",
     "finding": "the weighted Young inequality needs h^(−α/β); as printed it fails for h < 1.",
     "shown_in": "notebooks/30_stability"},
    {"id": "V-power", "severity": "proof", "where": "text before Eq. (29), Eq. (29)",
     "printed": "V^((2+λ)/λ)(γ1, γ2) and H are homogeneous of degree 2 + λ",
     "finding": "V has degree 2, so V^((2+λ)/λ) has degree 2(2+λ)/λ < 0; the power that matches H "
                "is V^((2+λ)/2), which Eq. (29)'s last step uses.",
     "shown_in": "notebooks/30_stability"},
    {"id": "P2-coefficient", "severity": "proof", "where": "Eq. (17) against Eq. (30)",
     "printed": "P2 = (1+2λ)/2 |γ2|^(2/(1+λ)) in (17), (1+λ)/2 |γ2|^(2/(1+λ)) in (30)",
     "finding": "the two differ; with (17)'s coefficient, V̇ is positive somewhere on the "
                "homogeneous sphere for λ = −0.45, k1 = 40, k2 = 200, so V is not a Lyapunov "
                "function there; with (30)'s it is. Eq. (30)'s own step P2 ≤ V fails for the V of "
                "(17), whose P2 is the smaller.",
     "shown_in": "notebooks/30_stability"},
    {"id": "eq16-lemma", "severity": "proof", "where": "Eqs. (14), (16)",
     "printed": "η4 = −η1 + γ2^(1/(1+λ)) sign(γ2); \"According to Lemma 4\": "
                "|η4| ≤ ζ(|η1|^(1/(1+λ)) + |η1||z2|^(−λ/(1+λ)))",
     "finding": "as printed (16) fails: where η1 = 0 its right side vanishes while |η4| = |γ1|. "
                "ζ = (2^((−1−2λ)/(1+λ)) + 2)/(1+λ) is Lemma 2's constant g(2^(g−2) + 2) at "
                "g = 1/(1+λ), not one of Lemma 4. With η4 = ⌈γ2⌋^(1/(1+λ)) − γ1 (P1 = η4²/2) and "
                "|γ2| in place of |z2| it is Lemma 2 with a = ⌈γ1⌋^(1+λ), b = γ2 and holds at every "
                "sampled point; with |z2| = k1|γ2| it holds for k1 ≥ 1 and fails for some k1 < 1.",
     "shown_in": "notebooks/30_stability", "section": "proof-steps"},
    {"id": "eq19-coefficients", "severity": "proof", "where": "Eq. (19); Eqs. (22)–(25)",
     "printed": "Ṗ2 ≤ −2|η2|^((2+λ)/(1+2λ)) − (k2/k1)|η2|^((1−λ)/(1+2λ)) sign(η2) η3 "
                "+ ∂P2/∂η2 · φ̇/k1",
     "finding": "with the P2 of (17) both terms of Ṗ2 carry ((1+2λ)/(1+λ))·k2/k1 and (19) fails for "
                "every gain; with the P2 of (30) Ṗ2 = −(k2/k1)|η2|^((2+λ)/(1+2λ)) − "
                "(k2/k1)|η2|^((1−λ)/(1+2λ)) sign(η2) η3 + (∂P2/∂γ2)φ̇/k1 exactly, so the printed −2 "
                "needs k2 ≥ 2k1, a gain condition the proof does not state (Table 2 meets it). The "
                "perturbation term must be ∂P2/∂γ2: taken as the derivative with respect to η2 it "
                "lacks dη2/dγ2 and (19) fails; likewise ∂P1/∂η2 in (22) and ∂V1/∂γ2 in (23)–(25) "
                "are derivatives of P1 and V with respect to γ2.",
     "shown_in": "notebooks/30_stability", "section": "proof-steps"},
    {"id": "eq20-eq22-epsilons", "severity": "proof", "where": "Eqs. (20), (22)",
     "printed": "where ε1 > 0 … where ε2 > 0, ε3 > 0",
     "finding": "neither step holds for every positive ε: the second step of (20) (Lemma 3) needs "
                "ε1 ≥ (q/(2p))(2Kp)^(1/q) with K = (k2/k1)2^(−λ/(1+λ)), p = (1−λ)/(2+λ), "
                "q = (1+2λ)/(2+λ), and (22) needs ε2 + ε3 at least the largest value of a ratio of "
                "degree 0 on the homogeneous sphere; both grow without bound as λ → −1/2.",
     "shown_in": "notebooks/30_stability", "section": "proof-steps"},
    {"id": "eq24-k1-condition", "severity": "proof", "where": "text before Eq. (24), with Table 2",
     "printed": "In selecting k1, make k1 ≥ 2^(−λ/(1+λ))(ε1 + ε2 + ε3 + 1)",
     "finding": "with the least ε1 and ε2 + ε3 that (20) and (22) allow, Table 2's k1 = 40, k2 = 200 "
                "do not meet the condition at any λ of Case 3 (the least k1 that does with k2 = 200 "
                "is in the section). Eq. (24) itself, V̇ ≤ −H, holds for Table 2's gains with the V "
                "of (30) (max V̇/H ≤ −1 on the homogeneous sphere): the conclusion is true for those "
                "gains, the printed argument does not establish it for them.",
     "shown_in": "notebooks/30_stability", "section": "proof-gains"},
    {"id": "eq25-c2", "severity": "proof", "where": "Eqs. (11), (25)",
     "printed": "φ̇(t) = −d2 − c2d1; V̇ ≤ −H + |∂V1/∂γ2|·(μ1 + μ2)/k1",
     "finding": "(12) needs φ = −d2 − c2d1, not φ̇; then Assumption 1 bounds |φ̇| by "
                "μ2 + |c2|μ1, which is at most μ1 + μ2 only if |c2| ≤ 1: true for Table 2's c2 = 1, "
                "false for the Hurwitz reading of the surface that the simulations use. Derived as "
                "the residual of the law's cancellation, φ = c2(â − a) + c3(ĵ − dâ/dt) + "
                "(Âτ + b̂ − dĵ/dt) has a third, jerk-level term weighted by c3 that (11) lacks, "
                "whose derivative Assumption 1 does not bound.",
     "shown_in": "notebooks/30_stability", "section": "proof-steps"},
    {"id": "eq28-minus-lambda", "severity": "proof", "where": "after Eq. (28)",
     "printed": "V̇(γ1, γ2) < −λH(γ1, γ2) < 0",
     "finding": "λ < 0 makes −λH positive, so the printed chain is false at every point. What (26) "
                "and (28) give is V̇ ≤ −σH outside D1 (there (α(μ1+μ2)/k1)H^((1−λ)/(2+λ)) ≤ (1−σ)H), "
                "which holds at every sampled point outside D1 for the V of (30) and Table 2's gains.",
     "shown_in": "notebooks/30_stability", "section": "proof-steps"},
    {"id": "theorem1-vanishing", "severity": "result", "where": "Theorem 1, Remark 1, contribution 3",
     "printed": "z1 and z2 converge to the infinitesimal range in finite time",
     "finding": "for λ > −1/2 and a perturbation whose derivative does not vanish, s does not "
                "converge to zero: under a constant φ̇ = ℓ the one equilibrium of Eq. (11) is "
                "s* = ⌈ℓ/k2⌋^(1/(1+2λ)) ≠ 0 (locally stable), and runs with a slowly varying φ̇ "
                "settle near it. With Table 2's gains, the simulated λ = −1/2 (STSMC) runs reach "
                "s = 0 for the perturbations tried whose derivative bound L stays below k2.",
     "shown_in": "notebooks/30_stability"},
    {"id": "theorem1-z-factor", "severity": "result", "where": "Theorem 1 (Eq. 10), Eq. (32)",
     "printed": "|z2| ≤ (1/k1) β^((1+λ)/(2+λ)) (2/(1+λ))^((1+λ)/2) (α(μ1+μ2)/(k1(1−σ)))^((1+λ)/(1+2λ))",
     "finding": "Eq. (30) bounds |γ2|, and γ2 = z2/k1, so |z2| = k1|γ2|: the factor is k1, not 1/k1, "
                "and the printed bound is k1² too small. With Table 2's gains, the V of Eq. (30) and "
                "φ̇ = L sin 2t, the simulated ultimate |z| exceeds the printed bound in every resolved "
                "run at λ = −0.3 and −0.1; with the factor k1 the bound holds in every run.",
     "shown_in": "notebooks/30_stability"},
    {"id": "spring-unit", "severity": "result", "where": "Table 1",
     "printed": "spring rate (N.m) 2",
     "finding": "a stiffness has units of N·m per angle, and Table 1 names none. Read per radian "
                "the springs wind up almost a full turn to hold the arm, beyond the plausibility check's half turn; the ladder reads them per "
                "degree, like Table 2's PID gains (the assumptions chapter's base choice).",
     "shown_in": "notebooks/21_assumptions"},
]

#: Entries of :data:`ERRATA` that are not discrepancies in the paper's text but findings of
#: the reproduction (a property of the printed numbers on the simulated platform) or readings
#: of text that is incomplete rather than wrong. Every other entry contradicts the printed
#: sentence it quotes.
FINDINGS = {
    "pid-unstable": "a result of the reproduction: the paper reports the PID tracking",
    "surface-needs-model": "a property of the printed law, which the paper does not claim otherwise",
    "eq25-c2": "holds for the printed c2 = 1; fails only for the reproduction's Hurwitz reading",
    "eq20-eq22-epsilons": "the usual 'for a suitable ε', stated as 'ε > 0'",
    "spring-unit": "notation: a unit without an angle; what matters is the magnitude it implies",
}


#: What each erratum's severity means (the key ``severity`` of every entry of :data:`ERRATA`).
SEVERITY = {
    "result": "changes a result of the paper as printed: a law that cannot run as printed, a "
              "platform number that decides the verdicts, or a conclusion or bound that is false",
    "proof": "a step of a derivation fails as printed; what it serves holds once it is repaired "
             "(for Table 2's gains where that matters)",
    "notation": "a typo or a wording; no result depends on it",
}


#: Section 4, Case 4: "At 4 s and 10 s, the joint trajectories are reversed" [s], as printed
#: (the sines reverse at π and 3π; see the erratum ``reversal-times``).
CASE4_REVERSALS_PRINTED = (4.0, 10.0)


def surface_gains(reading: str = DEFAULT_SURFACE_READING) -> tuple:
    """Surface gains (c1, c2, c3) under a stated reading of Table 2.

    Parameters
    ----------
    reading : {"literal", "triple_pole", "fast_triple_pole"}
        ``"literal"``: c1 = 50, c2 = 1, c3 = 1 as printed. On s = 0 the error
        obeys ``e⁽³⁾ + c3 ë + c2 ė + c1 e = 0``, and ``p³ + p² + p + 50`` has
        roots with positive real part: the surface is unstable.
        ``"triple_pole"``: keep the printed c1 = 50, the gain the text says
        sets the convergence speed, and choose c2, c3 so that the polynomial
        is ``(p + a)³`` with ``a³ = c1``. Among real-rooted Hurwitz cubics with
        the same constant term c1 (the product of the root magnitudes), equal
        roots make the slowest root as fast as possible.
        ``"fast_triple_pole"``: a triple pole ``(p + a)³`` placed so that the
        surface alone, from an error at rest, stays within 5 % of it after the
        paper's 0.3 s (Case 1's ISTSMC): ``a = x/0.3`` with
        ``(1 + x + x²/2)e⁻ˣ = 0.05`` (x ≈ 6.30, a ≈ 21.0 rad/s). Not a reading
        of Table 2 but an attribution: whether the tracking time is set by the
        surface or by the reaching law.

    Returns
    -------
    tuple of float

    Examples
    --------
    >>> [round(c, 1) for c in surface_gains("fast_triple_pole")]
    [9242.5, 1321.2, 63.0]
    """
    if reading == "literal":
        g = TABLE2["istsmc"]
        return (g["c1"], g["c2"], g["c3"])
    if reading == "triple_pole":
        a = TABLE2["istsmc"]["c1"] ** (1.0 / 3.0)
        return (a**3, 3 * a**2, 3 * a)
    if reading == "fast_triple_pole":
        a = _FAST_X / FAST_SURFACE_TIME
        return (a**3, 3 * a**2, 3 * a)
    raise ValueError(f"reading: expected 'literal', 'triple_pole' or 'fast_triple_pole', got {reading!r}")


#: Case 1's ISTSMC tracking time, Section 4 ("can track the upper signal after 0.3 s") [s].
FAST_SURFACE_TIME = 0.3


def _five_percent_time() -> float:
    """x with (1 + x + x²/2)·e⁻ˣ = 0.05: a triple pole's error falls to 5 % at t = x/a."""
    import math

    lo, hi = 1.0, 20.0
    for _ in range(200):  # bisection: the left side decreases in x
        mid = 0.5 * (lo + hi)
        if (1 + mid + mid * mid / 2) * math.exp(-mid) > 0.05:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


_FAST_X = _five_percent_time()
