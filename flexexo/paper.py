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
    {"id": "d2-Cqdot", "severity": "notation", "where": "Eq. (5), $d_2$",
     "printed": r"$M^{-1}(q)\,(C(q, \dot q) + G(q) + w_1)$",
     "finding": r"$C$ must multiply $\dot q$: the derived $d_2$ contains $M^{-1}(C\dot q + G + "
                "w_1)$; the printed term adds a matrix to vectors.",
     "shown_in": "notebooks/01_model"},
    {"id": "w-sides", "severity": "notation", "where": "text after Eq. (5)",
     "printed": "$w_1$, $w_2$ are the external disturbance on the motor side and joint side",
     "finding": "$w_1$ enters the link equation (through $d_1$) and $w_2$ the motor equation: the"
                " sides are swapped in the text.",
     "shown_in": "notebooks/01_model"},
    {"id": "eq8-ddot-d1", "severity": "notation", "where": "Eq. (8)",
     "printed": r"$\tau = J(\dots + \dot q_d^{(4)} - u_m - d_2 - \dot d_1)$",
     "finding": r"$\dot e_4$ contains $\ddot d_1$, not $\dot d_1$ (Eq. (9) has $\ddot d_1$), and "
                r"$\dot q_d^{(4)}$ should read $q_r^{(4)}$.",
     "shown_in": "notebooks/01_model"},
    {"id": "eq8-exponent", "severity": "result", "where": "Eq. (8)",
     "printed": r"$u_m = -k_1\lvert s\rvert^1\operatorname{sign}(s) + z_m$",
     "finding": r"the super-twisting algorithm uses $\lvert s\rvert^{1/2}$; with $\lvert "
                r"s\rvert^1$ the law is a linear term plus a switching integral. Eq. (9) at "
                r"$\lambda = -1/2$ gives $\lvert s\rvert^{1/2}$.",
     "shown_in": "notebooks/01_model"},
    {"id": "eq9-implicit", "severity": "proof", "where": "Eq. (9)",
     "printed": r"$\tau = J(c_1\dot e_1$ $+ c_2\dot e_2 + c_3\dot e_3$ $+ q_d^{(4)} - u_m - d_2 - "
                r"\ddot d_1)$",
     "finding": r"$\ddot d_1$ depends on $\tau$ (through $\ddot\theta$ and $q^{(4)}$), so the law "
                r"is implicit in $\tau$; solving it gives $\tau = JK^{-1}M(c_1\dot e_1$ $+ c_2\dot"
                r" e_2 + c_3\dot e_3$ $+ q_r^{(4)} - b - u_m)$.",
     "shown_in": "notebooks/01_model"},
    {"id": "surface-hurwitz", "severity": "result", "where": "Eq. (6) with Table 2",
     "printed": "$s = c_1e_1 + c_2e_2 + c_3e_3 + e_4$ with $c_1 = 50$, $c_2 = 1$, $c_3 = 1$",
     "finding": r"on $s = 0$ the error obeys $e^{(3)} + c_3\ddot e + c_2\dot e + c_1e = 0$, whose "
                "polynomial $p^3 + p^2 + p + 50$ is not Hurwitz ($c_3c_2 < c_1$): the sliding "
                "surface is unstable.",
     "shown_in": "notebooks/01_model"},
    {"id": "assumption1-lower", "severity": "notation", "where": "Assumption 1",
     "printed": "flexible lower limb exoskeleton",
     "finding": "the paper is about an upper-limb exoskeleton.",
     "shown_in": "notebooks/01_model"},
    {"id": "pid-unstable", "severity": "result", "where": "Table 2, PID",
     "printed": "$k_{p1} = 0.15$, $k_{i1} = 1$, $k_{d1} = 0.001$; $k_{p2} = 2$, $k_{i2} = 15$, "
                "$k_{d2} = 0.005$",
     "finding": "on the flexible arm of Table 1 (springs read as N·m/rad), no reading of these "
                r"gains scanned (units, feedback on $q$ or $\theta$, gravity compensation, "
                "parallel or ideal form, gear ratio, sign, plane; two equilibria) gives a stable "
                "linearized sampled loop, and the simulated runs are lost within seconds even "
                "with exact sensors; the paper's PID tracks with 11 % overshoot.",
     "shown_in": "notebooks/22_errata"},
    {"id": "reversal-times", "severity": "notation", "where": "Case 4 text",
     "printed": "At 4 s and 10 s, the joint trajectories are reversed",
     "finding": r"$q_r = A\sin(0.5t)$ reverses at $t = \pi, 3\pi, \dots$, that is at about 3.14 s "
                "and 9.42 s.",
     "shown_in": "notebooks/22_errata"},
    {"id": "surface-needs-model", "severity": "result", "where": "Eqs. (6), (9)",
     "printed": r"$e_3 = \ddot q_r - x_3 - d_1$, $e_4 = q_r^{(3)} - x_4 - \dot d_1$",
     "finding": r"$s$ itself needs $d_1$ and $\dot d_1$, i.e. $\ddot q$ and $q^{(3)}$ from the "
                "model: a model error biases the surface, and the reaching law cannot remove that"
                " bias.",
     "shown_in": "notebooks/21_assumptions"},
    {"id": "lemma2-exponent", "severity": "proof", "where": "Lemma 2",
     "printed": r"$\dots \le g(2^{g-2} + 2)\bigl(\lvert a - b\rvert^h$ $+ \lvert a - "
                r"b\rvert\,\lvert b\rvert^{g-1}\bigr)$",
     "finding": r"$h$ is not defined in Lemma 2; with $\lvert a - b\rvert^g$ the inequality holds "
                r"on every sampled point, with an unrelated $h \in (0, 1]$ it fails.",
     "shown_in": "notebooks/30_stability"},
    {"id": "lemma3-exponent", "severity": "proof", "where": "Lemma 3",
     "printed": r"$\dots + \frac{\beta}{\alpha+\beta}\,h(a, b)^{\alpha/\beta}\lvert "
                r"b\rvert^{\alpha+\beta}$",
     "finding": r"the weighted Young inequality needs $h^{-\alpha/\beta}$; as printed it fails for"
                " $h < 1$.",
     "shown_in": "notebooks/30_stability"},
    {"id": "V-power", "severity": "proof", "where": "text before Eq. (29), Eq. (29)",
     "printed": r"$V^{(2+\lambda)/\lambda}(\gamma_1, \gamma_2)$ and $H$ are homogeneous of degree "
                r"$2 + \lambda$",
     "finding": r"$V$ has degree 2, so $V^{(2+\lambda)/\lambda}$ has degree $2(2+\lambda)/\lambda "
                r"< 0$; the power that matches $H$ is $V^{(2+\lambda)/2}$, which Eq. (29)'s last "
                "step uses.",
     "shown_in": "notebooks/30_stability"},
    {"id": "P2-coefficient", "severity": "proof", "where": "Eq. (17) against Eq. (30)",
     "printed": r"$P_2 = \frac{1+2\lambda}{2}\lvert\gamma_2\rvert^{2/(1+\lambda)}$ in (17), "
                r"$\frac{1+\lambda}{2}\lvert\gamma_2\rvert^{2/(1+\lambda)}$ in (30)",
     "finding": r"the two differ; with (17)'s coefficient, $\dot V$ is positive somewhere on the "
                r"homogeneous sphere for $\lambda = -0.45$, $k_1 = 40$, $k_2 = 200$, so $V$ is not"
                r" a Lyapunov function there; with (30)'s it is. Eq. (30)'s own step $P_2 \le V$ "
                "fails for the $V$ of (17), whose $P_2$ is the smaller.",
     "shown_in": "notebooks/30_stability"},
    {"id": "eq16-lemma", "severity": "proof", "where": "Eqs. (14), (16)",
     "printed": r"$\eta_4 = -\eta_1 + \gamma_2^{1/(1+\lambda)}\operatorname{sign}(\gamma_2)$; "
                r'"According to Lemma 4": $\lvert\eta_4\rvert \le '
                r"\zeta\bigl(\lvert\eta_1\rvert^{1/(1+\lambda)}$ $+ \lvert\eta_1\rvert\,\lvert "
                r"z_2\rvert^{-\lambda/(1+\lambda)}\bigr)$",
     "finding": r"as printed (16) fails: where $\eta_1 = 0$ its right side vanishes while "
                r"$\lvert\eta_4\rvert = \lvert\gamma_1\rvert$. $\zeta = "
                r"(2^{(-1-2\lambda)/(1+\lambda)}$ $+ 2)/(1+\lambda)$ is Lemma 2's constant "
                r"$g(2^{g-2} + 2)$ at $g = 1/(1+\lambda)$, not one of Lemma 4. With $\eta_4 = "
                r"\lceil\gamma_2\rfloor^{1/(1+\lambda)} - \gamma_1$ ($P_1 = \eta_4^2/2$) and "
                r"$\lvert\gamma_2\rvert$ in place of $\lvert z_2\rvert$ it is Lemma 2 with $a = "
                r"\lceil\gamma_1\rfloor^{1+\lambda}$, $b = \gamma_2$ and holds at every sampled "
                r"point; with $\lvert z_2\rvert = k_1\lvert\gamma_2\rvert$ it holds for $k_1 \ge "
                "1$ and fails for some $k_1 < 1$.",
     "shown_in": "notebooks/30_stability", "section": "proof-steps"},
    {"id": "eq19-coefficients", "severity": "proof", "where": "Eq. (19); Eqs. (22)–(25)",
     "printed": r"$\dot P_2 \le -2\lvert\eta_2\rvert^{\frac{2+\lambda}{1+2\lambda}}$ $- "
                r"\frac{k_2}{k_1}\lvert\eta_2\rvert^{\frac{1-\lambda}{1+2\lambda}}$ "
                r"$\operatorname{sign}(\eta_2)\,\eta_3$ $+ \frac{\partial "
                r"P_2}{\partial\eta_2}\frac{\dot\phi}{k_1}$",
     "finding": r"with the $P_2$ of (17) both terms of $\dot P_2$ carry "
                r"$\frac{1+2\lambda}{1+\lambda}\frac{k_2}{k_1}$ and (19) fails for every gain; "
                r"with the $P_2$ of (30) $\dot P_2 = "
                r"-\frac{k_2}{k_1}\lvert\eta_2\rvert^{\frac{2+\lambda}{1+2\lambda}}$ $- "
                r"\frac{k_2}{k_1}\lvert\eta_2\rvert^{\frac{1-\lambda}{1+2\lambda}}$ "
                r"$\operatorname{sign}(\eta_2)\,\eta_3$ $+ \frac{\partial "
                r"P_2}{\partial\gamma_2}\frac{\dot\phi}{k_1}$ exactly, so the printed $-2$ needs "
                r"$k_2 \ge 2k_1$, a gain condition the proof does not state (Table 2 meets it). "
                r"The perturbation term must be $\partial P_2/\partial\gamma_2$: taken as the "
                r"derivative with respect to $\eta_2$ it lacks $d\eta_2/d\gamma_2$ and (19) fails;"
                r" likewise $\partial P_1/\partial\eta_2$ in (22) and $\partial "
                r"V_1/\partial\gamma_2$ in (23)–(25) are derivatives of $P_1$ and $V$ with respect"
                r" to $\gamma_2$.",
     "shown_in": "notebooks/30_stability", "section": "proof-steps"},
    {"id": "eq20-eq22-epsilons", "severity": "proof", "where": "Eqs. (20), (22)",
     "printed": r"where $\varepsilon_1 > 0$ … where $\varepsilon_2 > 0$, $\varepsilon_3 > 0$",
     "finding": r"neither step holds for every positive $\varepsilon$: the second step of (20) "
                r"(Lemma 3) needs $\varepsilon_1 \ge \frac{q}{2p}(2Kp)^{1/q}$ with $K = "
                r"\frac{k_2}{k_1}2^{-\lambda/(1+\lambda)}$, $p = \frac{1-\lambda}{2+\lambda}$, $q "
                r"= \frac{1+2\lambda}{2+\lambda}$, and (22) needs $\varepsilon_2 + \varepsilon_3$ "
                "at least the largest value of a ratio of degree 0 on the homogeneous sphere; "
                r"both grow without bound as $\lambda \to -1/2$.",
     "shown_in": "notebooks/30_stability", "section": "proof-steps"},
    {"id": "eq24-k1-condition", "severity": "proof", "where": "text before Eq. (24), with Table 2",
     "printed": r"In selecting $k_1$, make $k_1 \ge 2^{-\lambda/(1+\lambda)}(\varepsilon_1 + "
                r"\varepsilon_2 + \varepsilon_3 + 1)$",
     "finding": r"with the least $\varepsilon_1$ and $\varepsilon_2 + \varepsilon_3$ that (20) and"
                " (22) allow, Table 2's $k_1 = 40$, $k_2 = 200$ do not meet the condition at any "
                r"$\lambda$ of Case 3 (the least $k_1$ that does with $k_2 = 200$ is in the "
                r"section). Eq. (24) itself, $\dot V \le -H$, holds for Table 2's gains with the "
                r"$V$ of (30) ($\max \dot V/H \le -1$ on the homogeneous sphere): the conclusion "
                "is true for those gains, the printed argument does not establish it for them.",
     "shown_in": "notebooks/30_stability", "section": "proof-gains"},
    {"id": "eq25-c2", "severity": "proof", "where": "Eqs. (11), (25)",
     "printed": r"$\dot\phi(t) = -d_2 - c_2d_1$; $\dot V \le -H$ $+ \left\lvert\frac{\partial "
                r"V_1}{\partial\gamma_2}\right\rvert\frac{\mu_1 + \mu_2}{k_1}$",
     "finding": r"(12) needs $\phi = -d_2 - c_2d_1$, not $\dot\phi$; then Assumption 1 bounds "
                r"$\lvert\dot\phi\rvert$ by $\mu_2 + \lvert c_2\rvert\mu_1$, which is at most "
                r"$\mu_1 + \mu_2$ only if $\lvert c_2\rvert \le 1$: true for Table 2's $c_2 = 1$, "
                "false for the Hurwitz reading of the surface that the simulations use. Derived "
                r"as the residual of the law's cancellation, $\phi = c_2(\hat a - a)$ $+ "
                r"c_3(\hat\jmath - d\hat a/dt)$ $+ (\hat A\tau + \hat b - d\hat\jmath/dt)$ has a "
                "third, jerk-level term weighted by $c_3$ that (11) lacks, whose derivative "
                "Assumption 1 does not bound.",
     "shown_in": "notebooks/30_stability", "section": "proof-steps"},
    {"id": "eq28-minus-lambda", "severity": "proof", "where": "after Eq. (28)",
     "printed": r"$\dot V(\gamma_1, \gamma_2) < -\lambda H(\gamma_1, \gamma_2) < 0$",
     "finding": r"$\lambda < 0$ makes $-\lambda H$ positive, so the printed chain is false at "
                r"every point. What (26) and (28) give is $\dot V \le -\sigma H$ outside $D_1$ "
                r"(there $\frac{\alpha(\mu_1+\mu_2)}{k_1}H^{(1-\lambda)/(2+\lambda)}$ $\le "
                r"(1-\sigma)H$), which holds at every sampled point outside $D_1$ for the $V$ of "
                "(30) and Table 2's gains.",
     "shown_in": "notebooks/30_stability", "section": "proof-steps"},
    {"id": "theorem1-vanishing", "severity": "result", "where": "Theorem 1, Remark 1, contribution 3",
     "printed": "$z_1$ and $z_2$ converge to the infinitesimal range in finite time",
     "finding": r"for $\lambda > -1/2$ and a perturbation whose derivative does not vanish, $s$ "
                r"does not converge to zero: under a constant $\dot\phi = \ell$ the one "
                r"equilibrium of Eq. (11) is $s^* = \lceil\ell/k_2\rfloor^{1/(1+2\lambda)} \ne 0$ "
                r"(locally stable), and runs with a slowly varying $\dot\phi$ settle near it. With"
                r" Table 2's gains, the simulated $\lambda = -1/2$ (STSMC) runs reach $s = 0$ for "
                "the perturbations tried whose derivative bound $L$ stays below $k_2$.",
     "shown_in": "notebooks/30_stability"},
    {"id": "theorem1-z-factor", "severity": "result", "where": "Theorem 1 (Eq. 10), Eq. (32)",
     "printed": r"$\lvert z_2\rvert \le \frac{1}{k_1}\beta^{\frac{1+\lambda}{2+\lambda}}$ "
                r"$\left(\frac{2}{1+\lambda}\right)^{\frac{1+\lambda}{2}}$ "
                r"$\left(\frac{\alpha(\mu_1+\mu_2)}{k_1(1-\sigma)}\right)^{\frac{1+\lambda}{1+2\lambda}}$",
     "finding": r"Eq. (30) bounds $\lvert\gamma_2\rvert$, and $\gamma_2 = z_2/k_1$, so $\lvert "
                r"z_2\rvert = k_1\lvert\gamma_2\rvert$: the factor is $k_1$, not $1/k_1$, and the "
                "printed bound is $k_1^2$ too small. With Table 2's gains, the $V$ of Eq. (30) "
                r"and $\dot\phi = L\sin 2t$, the simulated ultimate $\lvert z\rvert$ exceeds the "
                r"printed bound in every resolved run at $\lambda = -0.3$ and $-0.1$; with the "
                "factor $k_1$ the bound holds in every run.",
     "shown_in": "notebooks/30_stability"},
    {"id": "spring-unit", "severity": "result", "where": "Table 1",
     "printed": "spring rate (N.m) 2",
     "finding": "a stiffness has units of N·m per angle, and Table 1 names none. Read per radian "
                "the springs wind up almost a full turn to hold the arm, beyond the plausibility "
                "check's half turn; the ladder reads them per degree, like Table 2's PID gains "
                "(the assumptions chapter's base choice).",
     "shown_in": "notebooks/21_assumptions"},
]

#: Entries of :data:`ERRATA` that are not discrepancies in the paper's text but findings of
#: the reproduction (a property of the printed numbers on the simulated platform) or readings
#: of text that is incomplete rather than wrong. Every other entry contradicts the printed
#: sentence it quotes.
FINDINGS = {
    "pid-unstable": "a result of the reproduction: the paper reports the PID tracking",
    "surface-needs-model": "a property of the printed law, which the paper does not claim otherwise",
    "eq25-c2": "holds for the printed $c_2 = 1$; fails only for the reproduction's Hurwitz reading",
    "eq20-eq22-epsilons": r"the usual 'for a suitable $\varepsilon$', stated as '$\varepsilon > 0$'",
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
