"""Stability analysis: degree fits, the lemmas and the proof's steps, ultimate bounds, the STA's conditions."""
import math

import numpy as np
import pytest

from flexexo.analysis import lyapunov as L

K1, K2 = 40.0, 200.0
DEGREE_TOL = 1e-9


@pytest.fixture
def pts(rng):
    return rng.normal(0, 1, (2, 300))


@pytest.mark.parametrize("lam", [-0.45, -0.3, -0.1])
def test_closed_loop_is_homogeneous_of_degree_lambda(lam, pts):
    for deg, res in L.fit_field_degree(lambda g: L.vector_field(g, lam, K1, K2), L.weights(lam), pts):
        assert abs(deg - lam) < DEGREE_TOL and res < 1e-9


@pytest.mark.parametrize("lam", [-0.45, -0.3, -0.1])
def test_degrees_used_by_the_proof(lam, pts):
    w = L.weights(lam)
    assert L.fit_degree(lambda g: L.V(g, lam), w, pts)[0] == pytest.approx(2.0, abs=DEGREE_TOL)
    assert L.fit_degree(lambda g: L.H(g, lam), w, pts)[0] == pytest.approx(2 + lam, abs=DEGREE_TOL)
    assert L.fit_degree(lambda g: L.dV_dgamma2(g, lam), w, pts)[0] == pytest.approx(1 - lam, abs=DEGREE_TOL)
    assert L.fit_degree(lambda g: L.Vdot(g, lam, K1, K2), w, pts)[0] == pytest.approx(2 + lam, abs=1e-6)


def test_degree_fit_detects_the_printed_power(pts):
    lam = -0.3
    deg, _ = L.fit_degree(lambda g: L.V(g, lam) ** ((2 + lam) / lam), L.weights(lam), pts)
    assert deg == pytest.approx(2 * (2 + lam) / lam, rel=1e-9)
    assert abs(deg - (2 + lam)) > 1


def test_fit_rejects_nonhomogeneous(pts):
    _, res = L.fit_degree(lambda g: g[0] ** 2 + g[1], L.weights(-0.3), pts)
    assert res > 0.1


def test_dV_dgamma2_matches_finite_differences(rng):
    lam = -0.3
    g = rng.normal(0, 1, (2, 50))
    h = 1e-6
    fd = (L.V(g + [[0], [h]], lam) - L.V(g - [[0], [h]], lam)) / (2 * h)
    np.testing.assert_allclose(L.dV_dgamma2(g, lam), fd, rtol=1e-5, atol=1e-7)


def test_lemma1_holds(rng):
    ratio, _ = L.sample_lemma1(rng)
    assert ratio <= 1 + 1e-9


def test_lemma2_holds_with_exponent_g_only(rng):
    assert L.sample_lemma2(rng, exponent="g")[0] <= 1
    assert L.sample_lemma2(rng, exponent="h")[0] > 1


def test_lemma3_printed_fails_at_reported_point(rng):
    ratio, pt = L.sample_lemma3(rng, printed=True)
    assert ratio > 1
    a, b, al, be, h = pt["a"], pt["b"], pt["alpha"], pt["beta"], pt["h"]
    lhs = abs(a) ** al * abs(b) ** be
    rhs = al / (al + be) * h * abs(a) ** (al + be) + be / (al + be) * h ** (al / be) * abs(b) ** (al + be)
    assert lhs > rhs
    assert L.sample_lemma3(rng, printed=False)[0] <= 1 + 1e-9


def test_eq17_coefficient_fails_at_minus_045():
    lam = -0.45
    r17 = L.max_ratio(lambda g: L.Vdot(g, lam, K1, K2), lambda g: L.H(g, lam), lam)
    r30 = L.max_ratio(lambda g: L.Vdot(g, lam, K1, K2, coef=(1 + lam) / 2), lambda g: L.H(g, lam), lam)
    assert r17 > 0 > r30


def test_ultimate_bounds_against_balance_and_theorem():
    lams = np.array([-0.5, -0.3, -0.1])
    s, _ = L.ultimate_bounds(lams, K1, K2, 50.0, T=6.0)
    assert s[0] < 1e-4                           # Table 2's STSMC gains reject this L < k2
    bal = L.balance_scaling(lams[1:], K2, 50.0)
    # For λ > −1/2 the ultimate |s| is the balance scale (L/k2)^(1/(1+2λ)) times a prefactor
    # just under 1, which tends to 1 as ω/r → 0 (test below): measured 0.95088 (λ = −0.3) and
    # 0.94212 (λ = −0.1). Halving the RK step or running 10 s instead of 6 s moves them by
    # < 1e-8; the margin is 0.1 %, so a change of the balance exponent, of the gains or of the
    # integrator's treatment of ⌈s⌋ fails.
    np.testing.assert_allclose(s[1:] / bal, [0.95088, 0.94212], rtol=1e-3)
    for lam, sv in zip(lams[1:], s[1:]):
        a, b = L.lemma4_constants(lam)
        assert L.theorem1_bound(lam, K1, 50.0, a, b)[0] >= sv


def test_bad_lambda():
    with pytest.raises(ValueError, match=r"lam: expected a value in \[-1/2, 0\), got 0.2"):
        L.weights(0.2)


@pytest.mark.parametrize("call", [
    lambda: L.H(np.ones((2, 3)), -0.5),
    lambda: L.lemma4_constants(-0.5),
    lambda: L.theorem1_bound(-0.5, K1, 50.0, 1.0, 1.0),
    lambda: L.balance_scaling(-0.5, K2, 50.0),
], ids=["H", "lemma4_constants", "theorem1_bound", "balance_scaling"])
def test_super_twisting_case_is_refused_where_the_exponents_are_infinite(call):
    # At λ = −1/2 the exponents (2+λ)/(1+2λ) of H and 1/(1+2λ) of Theorem 1 are infinite.
    with pytest.raises(ValueError, match=r"lam: expected a value in \(-1/2, 0\).*1\+2λ.*got -0.5"):
        call()


def test_balance_conjecture_at_minus_045_and_where_it_fails():
    """λ = −0.45: the balance where ω/r is small, an integrator floor, and a fast perturbation."""
    lam, Ls = -0.45, np.array([10.0, 50.0, 150.0])
    s1, _ = L.ultimate_bounds(lam, K1, K2, Ls, T=4.0, h=1e-4)
    s2, _ = L.ultimate_bounds(lam, K1, K2, Ls, T=4.0, h=5e-5)
    ratio = s2 / L.balance_scaling(lam, K2, Ls)
    w_r = 2.0 / L.quasi_static_rate(lam, K1, K2, Ls)
    # L = 10: the run sits on the integrator's floor, which shrinks as h^(−1/λ) (homogeneity).
    assert s1[0] / s2[0] == pytest.approx(2 ** (-1 / lam), rel=0.02)
    # L = 50: resolved (halving h changes nothing), ω/r ≈ 0.004, and the balance holds.
    assert s1[1] / s2[1] == pytest.approx(1.0, abs=1e-6)
    assert w_r[1] < 0.01 and ratio[1] == pytest.approx(1.0, abs=1e-3)
    # L = 150: resolved, but the perturbation is not slow against r, and |s| stays well below.
    assert s1[2] / s2[2] == pytest.approx(1.0, abs=1e-6)
    assert w_r[2] > 0.3 and ratio[2] < 0.8


def test_quasi_static_rate_is_the_slow_eigenvalue_of_the_linearized_loop():
    for lam, Lv in ((-0.45, 50.0), (-0.3, 10.0), (-0.1, 300.0)):
        s_star = float(L.balance_scaling(lam, K2, Lv))
        z_star = K1 * s_star ** (1 + lam)

        def f(x):   # Eq. (11) with the constant perturbation derivative φ̇ = L
            return np.array([-K1 * L.spow(x[0], 1 + lam) + x[1], -K2 * L.spow(x[0], 1 + 2 * lam) + Lv])

        x0, e = np.array([s_star, z_star]), 1e-7 * np.array([s_star, z_star])
        J = np.column_stack([(f(x0 + d) - f(x0 - d)) / (2 * d[i]) for i, d in enumerate(np.diag(e))])
        assert np.allclose(f(x0), 0.0, atol=1e-9 * z_star)
        slow = np.min(-np.linalg.eigvals(J).real)
        assert float(L.quasi_static_rate(lam, K1, K2, Lv)) == pytest.approx(slow, rel=1e-5)


def test_theorem1_bound_over_balance_depends_on_lambda_not_on_L():
    Ls = np.array([1.0, 10.0, 50.0, 300.0, 3000.0])
    over = {}
    for lam in (-0.3, -0.1):
        a, b = L.lemma4_constants(lam)
        bound = np.array([L.theorem1_bound(lam, K1, Lv, a, b)[0] for Lv in Ls])
        over[lam] = bound / L.balance_scaling(lam, K2, Ls)
        np.testing.assert_allclose(over[lam], over[lam][0], rtol=1e-12)
    assert over[-0.3][0] > 10 * over[-0.1][0]


EQ30 = {lam: (1 + lam) / 2 for lam in (-0.45, -0.3, -0.1)}


@pytest.mark.parametrize("lam", [-0.45, -0.3, -0.1])
def test_eq30_V_certifies_eq24_and_its_constants_bound_what_they_claim(lam, rng):
    """With Eq. (30)'s P2, V̇ ≤ −H holds for Table 2's gains; α and β are maxima over all points."""
    coef = EQ30[lam]
    assert L.max_vdot_over_h(lam, K1, K2, coef) <= -1
    alpha, beta = L.lemma4_constants(lam, coef)
    assert (alpha, beta) != pytest.approx(L.lemma4_constants(lam))      # another V, other constants
    g = rng.normal(0, 1, (2, 4000)) * rng.lognormal(0, 2, 4000)         # all scales
    Hg = L.H(g, lam)
    r_alpha = np.abs(L.dV_dgamma2(g, lam, coef)) / Hg ** ((1 - lam) / (2 + lam))
    r_beta = L.V(g, lam, coef) ** ((2 + lam) / 2) / Hg
    assert r_alpha.max() <= alpha * (1 + 1e-9) and r_alpha.max() > 0.97 * alpha
    assert r_beta.max() <= beta * (1 + 1e-9) and r_beta.max() > 0.97 * beta


def test_printed_z_bound_is_violated_and_the_derived_one_holds():
    """Eq. (32) prints 1/k1 where |z2| = k1|γ2| gives k1: the printed bound is k1² too small."""
    lam, Lv = -0.3, 50.0
    alpha, beta = L.lemma4_constants(lam, EQ30[lam])
    _, z_printed = L.theorem1_bound(lam, K1, Lv, alpha, beta)
    s_bound, z_derived = L.theorem1_bound(lam, K1, Lv, alpha, beta, z_factor="derived")
    s_sim, z_sim = L.ultimate_bounds(lam, K1, K2, Lv, T=6.0)
    assert z_derived / z_printed == pytest.approx(K1**2)
    assert z_printed < z_sim < z_derived and s_sim < s_bound
    with pytest.raises(ValueError, match="z_factor: expected 'printed' or 'derived', got 'k1'"):
        L.theorem1_bound(lam, K1, Lv, alpha, beta, z_factor="k1")


def test_convergence_time_bound_scales_as_v0_to_minus_lambda_over_two():
    """``2β V0^(−λ/2) / (−λ c)`` by hand: λ = −0.3, V0 = 1, β = 2, c = 0.5 gives 80/3 s; four
    times the energy multiplies it by 4^(0.15), and V0 = 0 (at the origin) gives 0."""
    assert L.convergence_time_bound(-0.3, 1.0, 2.0, decay=0.5) == pytest.approx(80 / 3, rel=1e-12)
    for lam in (-0.45, -0.3, -0.1):
        ratio = L.convergence_time_bound(lam, 4.0 * 0.7, 1.3) / L.convergence_time_bound(lam, 0.7, 1.3)
        assert ratio == pytest.approx(4.0 ** (-lam / 2), rel=1e-12)
    assert L.convergence_time_bound(-0.3, 0.0, 2.0) == 0.0
    # linear in β and in 1/c
    assert L.convergence_time_bound(-0.3, 2.0, 6.0, decay=0.25) == pytest.approx(
        12 * L.convergence_time_bound(-0.3, 2.0, 1.0, decay=0.5), rel=1e-12)


def test_convergence_time_bound_holds_and_the_simulated_time_is_settled():
    lams = np.array([-0.45, -0.3, -0.1])
    t10, last10 = L.convergence_time(lams, K1, K2, decades=10)
    t8, _ = L.convergence_time(lams, K1, K2, decades=8)
    np.testing.assert_allclose(t10, t8, rtol=0.01)         # the geometric tail is reached
    assert np.all(t10 > last10)
    for lam, t in zip(lams, t10):
        coef = EQ30[lam]
        V0 = float(L.V(np.array([1.0, 0.0]), lam, coef))
        _, beta = L.lemma4_constants(lam, coef)
        bound = L.convergence_time_bound(lam, V0, beta, decay=-L.max_vdot_over_h(lam, K1, K2, coef))
        assert t < bound < 20 * t


# ------------------------------------------------------------------ the lemmas where the proof applies them

@pytest.fixture
def wide(rng):
    """Points over six decades of γ1, γ2, all of λ's range and four decades of the gains."""
    return L.proof_points(rng, 20000)


@pytest.fixture
def table2(rng):
    return {lam: L.proof_points(rng, 20000, lam=lam, k1=K1, k2=K2) for lam in (-0.45, -0.3, -0.1)}


def _holds(key, pts, **kw):
    return L.check_proof_step(key, pts, **kw).holds


@pytest.mark.parametrize("key", ["eq15", "eq16-lemma2", "eq20-first", "eq20-second", "eq30-V30"])
def test_steps_that_hold_over_all_gains(key, wide):
    check = L.check_proof_step(key, wide)
    assert check.holds and check.n > 19990, check


@pytest.mark.parametrize("key", ["eq16-printed", "eq19-P2-eq17", "eq19-d-eta2", "eq28-printed", "eq30-V17"])
def test_steps_that_fail_as_printed_even_with_table2_gains(key, table2):
    assert not any(_holds(key, pts) for pts in table2.values())


def _failing(key, pts):
    return L.proof_step_margin(key, pts) > 1e-9


def test_each_printed_step_fails_where_its_flaw_says(table2):
    """Where each printed step fails, at Table 2's gains, for λ = −0.45, −0.3, −0.1:

    * after Eq. (28), "−λH < 0": everywhere (−λ > 0 and H > 0 off the origin);
    * Eq. (30) with the V of Eq. (17): exactly where P1 < (−λ/2)|γ2|^(2/(1+λ)), the gap
      between the two coefficients of P2, (1+λ)/2 − (1+2λ)/2;
    * Eq. (19) with ∂P2/∂η2 as printed: only in the perturbation term, so nowhere with
      φ̇ = 0; Eq. (19) with the P2 of Eq. (17) fails with φ̇ = 0 too;
    * Eq. (16) as printed, for λ = −0.3 and −0.1: only near η1 = 0, where its right side
      vanishes (|η1| at most 0.2·max(|γ1|^(1+λ), |γ2|), where fewer than 3 % of the points
      lie); at λ = −0.45 its failures spread farther (up to about 1.1)."""
    for lam, pts in table2.items():
        assert np.all(_failing("eq28-printed", pts)), lam
        g = np.array([pts["g1"], pts["g2"]])
        gap = L.P1(g, lam) < -lam / 2 * np.abs(pts["g2"]) ** (2 / (1 + lam))
        assert gap.any() and not gap.all()
        np.testing.assert_array_equal(_failing("eq30-V17", pts), gap, err_msg=str(lam))
        still = dict(pts, phidot=np.zeros_like(pts["phidot"]))
        assert _failing("eq19-d-eta2", pts).any() and not _failing("eq19-d-eta2", still).any(), lam
        assert _failing("eq19-P2-eq17", still).any(), lam
        bad = _failing("eq16-printed", pts)
        eta1 = pts["g2"] - L.spow(pts["g1"], 1 + lam)
        near = np.abs(eta1) / np.maximum(np.abs(pts["g1"]) ** (1 + lam), np.abs(pts["g2"]))
        edge = 1.1 if lam == -0.45 else 0.2
        assert bad.any() and np.all(near[bad] <= edge), lam
        if lam != -0.45:
            assert np.mean(near <= edge) < 0.03, lam


def test_eq15_fails_when_its_constant_shrinks(wide):
    lhs, rhs = L.proof_step_sides("eq15", wide)
    assert np.all(lhs <= rhs * (1 + 1e-9) + 1e-300)
    assert np.any(lhs > 0.97 * rhs)                 # the constant 2^(−λ/(1+λ)) of Lemma 1 is nearly reached


def test_eq16_printed_fails_where_eta1_vanishes():
    """On η1 = 0 (γ2 = ⌈γ1⌋^(1+λ)) the right side of (16) is 0, the printed |η4| = |γ1|."""
    lam, g1 = -0.3, np.array([0.5, -2.0, 7.0])
    pts = {"g1": g1, "g2": L.spow(g1, 1 + lam), "lam": np.full(3, lam), "k1": np.full(3, K1),
           "k2": np.full(3, K2), "phidot": np.zeros(3)}
    lhs, rhs = L.proof_step_sides("eq16-printed", pts)
    np.testing.assert_allclose(lhs, np.abs(g1))
    np.testing.assert_allclose(rhs, 0.0, atol=1e-12)
    lhs, rhs = L.proof_step_sides("eq16-eta4", pts)
    np.testing.assert_allclose(lhs, 0.0, atol=1e-12)


def test_eq16_with_z2_fails_only_for_k1_below_one(wide):
    rel = L.proof_step_margin("eq16-eta4", wide)
    bad = rel > 1e-9
    assert bad.any() and np.all(wide["k1"][bad] < 1)


def test_eq19_needs_the_p2_of_eq30_and_k2_at_least_2k1(wide, table2):
    rel = L.proof_step_margin("eq19-P2-eq30", wide)
    ratio = wide["k2"] / wide["k1"]
    assert np.all(rel[ratio >= 2] <= 1e-9)
    assert np.any(rel[ratio < 1.9] > 1e-3)
    assert all(_holds("eq19-P2-eq30", pts) for pts in table2.values())       # k2/k1 = 5


def test_eps1_min_is_the_least_epsilon_of_eq20(wide):
    e = L.eps1_min(wide["lam"], wide["k1"], wide["k2"])
    assert _holds("eq20-second", wide, eps1=e * (1 + 1e-9))
    assert not _holds("eq20-second", wide, eps1=0.9 * e)


@pytest.mark.parametrize("lam", [-0.45, -0.3, -0.1])
def test_eps23_min_is_the_least_epsilon_of_eq22(lam, table2):
    pts = table2[lam]
    e23 = L.eps23_min(lam, K1, K2)
    assert e23 > 0
    assert _holds("eq22", pts, eps23=e23 * 1.001)
    # the maximum sits on the homogeneous sphere: its point, dilated, must be in the sample's reach
    dense = L.proof_points(np.random.default_rng(1), 200000, lam=lam, k1=K1, k2=K2, scale=1.0)
    assert not _holds("eq22", dense, eps23=0.95 * e23)


@pytest.mark.parametrize("lam", [-0.45, -0.3, -0.1])
def test_the_chain_19_to_24_holds_at_table2_with_the_least_epsilons(lam, table2):
    for key in ("eq19-P2-eq30", "eq20-second", "eq21", "eq22", "eq23", "eq24", "eq28-derived"):
        assert _holds(key, table2[lam]), key


@pytest.mark.parametrize("lam, k1_min", [(-0.45, 375.8), (-0.3, 97.41), (-0.1, 41.17)])
def test_table2_k1_does_not_meet_the_condition_of_eq24(lam, k1_min):
    required, e1, e23 = L.proof_gain_condition(lam, K1, K2)
    assert required > K1
    assert required == pytest.approx(2 ** (-lam / (1 + lam)) * (e1 + e23 + 1))
    found = L.proof_k1_min(lam, K2)
    assert found == pytest.approx(k1_min, rel=1e-3)
    assert L.proof_gain_condition(lam, found, K2)[0] <= found
    assert L.proof_gain_condition(lam, 0.99 * found, K2)[0] > 0.99 * found
    assert all(L.proof_gain_condition(lam, k, K2)[0] <= k for k in (2 * found, 10 * found))


def test_eq25_needs_c2_at_most_one(wide):
    assert _holds("eq25", wide, c2=1.0) and _holds("eq25", wide, c2=-1.0)
    assert not _holds("eq25", wide, c2=1.2)


def test_proof_steps_refuse_bad_input(wide):
    with pytest.raises(ValueError, match="key: expected one of .*got 'eq99'"):
        L.proof_step_sides("eq99", wide)
    with pytest.raises(ValueError, match="points: the least ε2 \\+ ε3 needs points of one lam"):
        L.proof_step_sides("eq22", wide)
    with pytest.raises(ValueError, match="n: expected an integer >= 1, got 0"):
        L.proof_points(np.random.default_rng(0), 0)


# ------------------------------------------------------------------ the super-twisting algorithm

def test_moreno_osorio_condition_as_quoted_and_reduced():
    k1, Lv = 40.0, 50.0
    assert L.moreno_osorio_condition(k1, 3 * Lv + 2 * Lv**2 / k1**2 + 1e-9, Lv)
    assert not L.moreno_osorio_condition(k1, 3 * Lv + 2 * Lv**2 / k1**2 - 1e-9, Lv)
    # with δ1 > 0 the quoted form: k1 > 2δ1 and k2 > k1(5δ1k1 + 6δ2 + 4(δ1 + δ2/k1)²)/(2(k1 − 2δ1))
    d1 = 3.0
    bound = k1 * (5 * d1 * k1 + 6 * Lv + 4 * (d1 + Lv / k1) ** 2) / (2 * (k1 - 2 * d1))
    assert L.moreno_osorio_condition(k1, bound * 1.0001, Lv, d1)
    assert not L.moreno_osorio_condition(k1, bound * 0.9999, Lv, d1)
    assert not L.moreno_osorio_condition(5.0, 1e9, Lv, delta1=2.5)
    # Table 2's gains meet it only for L below the root of L²/800 + 3L − 200 = 0
    root = (-2400 + math.sqrt(2400**2 + 4 * 160000)) / 2
    assert L.moreno_osorio_condition(K1, K2, root - 1e-6)
    assert not L.moreno_osorio_condition(K1, K2, root + 1e-6)


def test_moreno_osorio_condition_is_homogeneous(rng):
    """Measured in units of L (k1 and δ1 per √L, k2 per L) the loop is the same, so any gain
    condition for it must be: the condition at L equals the one at L = 1 in scaled gains."""
    a, b, d = 10 ** rng.uniform(-0.7, 1.0, 300), 10 ** rng.uniform(-0.3, 2.0, 300), rng.uniform(0, 0.6, 300)
    unit = L.moreno_osorio_condition(a, b, 1.0, 0.0)
    assert 30 < unit.sum() < 270                     # both sides of the boundary are sampled
    for Lv in (0.01, 7.0, 199.0):
        r = math.sqrt(Lv)
        assert np.array_equal(L.moreno_osorio_condition(a * r, b * Lv, Lv), unit)
        for ai, bi, di in zip(a[:40], b[:40], d[:40]):   # δ1 > 0, scaled with √L like k1
            assert (bool(L.moreno_osorio_condition(ai * r, bi * Lv, Lv, di * r))
                    == bool(L.moreno_osorio_condition(ai, bi, 1.0, di)))


@pytest.mark.parametrize("k1, Lv", [(40.0, 50.0), (40.0, 199.0), (1.0, 1.0), (0.5, 1.0), (1.9, 1.0),
                                    (2.1, 1.0), (10.0, 100.0), (5.0, 30.0), (0.3, 7.0)])
def test_lmi_boundary_matches_its_closed_form(k1, Lv):
    closed = float(L.sta_lmi_boundary(k1, Lv))
    assert L.sta_lmi_boundary_numeric(k1, Lv) == pytest.approx(closed, rel=1e-9)
    P, top = L.sta_lmi_certificate(k1, closed * 1.001, Lv)
    assert top < 0 and np.all(np.linalg.eigvalsh(P) > 0)
    assert L.sta_lmi_certificate(k1, closed * 0.999, Lv) is None


def test_lmi_closed_form_branches():
    assert float(L.sta_lmi_boundary(40.0, 200.0)) == 200.0          # k1 ≥ 2√L: the necessary k2 > L
    assert float(L.sta_lmi_boundary(1.0, 1.0)) == pytest.approx(1 / 8 + 2)
    a = np.linspace(0.1, 6, 200)
    b = L.sta_lmi_boundary(a, 1.0)
    assert np.all(b >= 1) and np.all(np.diff(b[a < 2]) < 0)          # continuous, meets b = 1 at a = 2


def test_worst_case_half_turn_agrees_with_the_simulation():
    for a, b in ((1.5, 1.1), (1.0, 2.0), (0.5, 8.2), (3.0, 1.01)):
        Lv = 7.0
        k1, k2 = a * math.sqrt(Lv), b * Lv
        t, z = L.sta_worst_case_run(k1, k2, Lv, z0=2.0, half_turns=4)
        np.testing.assert_allclose(-z[1:] / z[:-1], L.sta_half_turn(k1, k2, Lv), rtol=1e-6)
        assert np.all(np.diff(t) > 0)
        assert L.sta_half_turn(a, b, 1.0) == pytest.approx(L.sta_half_turn(k1, k2, Lv), rel=1e-12)


def test_worst_case_is_the_worst_of_the_bang_bang_perturbations():
    for a in (0.3, 0.7, 1.0, 1.5, 3.0):
        for b in (1.05, 1.5, 3.0, 10.0):
            q = {p: L.sta_half_turn(a, b, 1.0, p) for p in L.STA_PERTURBATIONS}
            assert all(q["worst"] >= x for x in q.values()), (a, b, q)


@pytest.mark.parametrize("a", [0.2, 0.5, 0.8, 1.0])
def test_just_inside_the_worst_case_boundary_converges_and_just_outside_diverges(a):
    Lv = 3.0
    k1 = a * math.sqrt(Lv)
    k2 = L.sta_worst_case_boundary(k1, Lv)
    assert k2 > 1.05 * Lv
    assert L.sta_half_turn(k1, k2, Lv) == pytest.approx(1.0, abs=1e-8)
    _, z_in = L.sta_worst_case_run(k1, 1.02 * k2, Lv, half_turns=6)
    _, z_out = L.sta_worst_case_run(k1, 0.98 * k2, Lv, half_turns=6)
    assert np.all(np.diff(np.abs(z_in)) < 0) and np.all(np.diff(np.abs(z_out)) > 0)
    # and it converges above, up to large k2 (one crossing)
    assert all(L.sta_half_turn(k1, k2 * f, Lv) < 1 for f in (1.01, 1.5, 3, 10, 100))


def test_for_large_k1_the_worst_case_boundary_is_the_necessary_k2_equal_L():
    assert L.sta_worst_case_boundary(2.0, 1.0) == 1.0
    assert L.sta_half_turn(2.0, 1.0 + 1e-6, 1.0) < 1
    assert math.isinf(L.sta_half_turn(2.0, 0.999, 1.0))                 # k2 < L: s grows for ever


def test_the_cited_conditions_lie_inside_the_exact_worst_case_region(rng):
    a = 10 ** rng.uniform(-0.7, 1.0, 400)
    b = 10 ** rng.uniform(-0.3, 2.0, 400)
    q = np.array([L.sta_half_turn(x, y, 1.0) for x, y in zip(a, b)])
    lmi = b > L.sta_lmi_boundary(a, 1.0)
    mo = L.moreno_osorio_condition(a, b, 1.0)
    assert mo.sum() > 50 and lmi.sum() > 100
    assert np.all(lmi[mo])                           # the quoted condition implies the LMI
    for cond in (mo, lmi):
        assert np.all(q[cond] < 1)
    assert np.any(q[~lmi] < 1)                       # the LMI is conservative where k1 < 2√L


def test_levant_setting_is_stable_but_not_proven_by_the_lmi_or_moreno_osorio():
    Lv = 10.0
    k1, k2 = 1.5 * math.sqrt(Lv), 1.1 * Lv
    assert k2 < float(L.sta_lmi_boundary(k1, Lv)) and not L.moreno_osorio_condition(k1, k2, Lv)
    assert L.sta_half_turn(k1, k2, Lv) < 1


def test_table2_stsmc_gains_reject_every_L_below_k2():
    for Lv in (1.0, 50.0, 150.0, 199.0):
        assert K2 > float(L.sta_lmi_boundary(K1, Lv)) and L.sta_lmi_certificate(K1, K2, Lv) is not None
        assert L.sta_half_turn(K1, K2, Lv) < 1
    assert math.isinf(L.sta_half_turn(K1, K2, 201.0))


def test_sta_functions_refuse_bad_input():
    with pytest.raises(ValueError, match="k1: expected positive finite values"):
        L.moreno_osorio_condition(-1.0, 2.0, 1.0)
    with pytest.raises(ValueError, match="L: expected non-negative finite values"):
        L.sta_lmi_boundary(1.0, -1.0)
    with pytest.raises(ValueError, match="perturbation: expected one of .*got 'random'"):
        L.sta_half_turn(1.0, 2.0, 1.0, "random")
    with pytest.raises(ValueError, match="half_turns: expected an integer >= 1, got 0"):
        L.sta_worst_case_run(1.0, 2.0, 1.0, half_turns=0)


@pytest.mark.parametrize("lam", [-0.45, -0.3, -0.1])
@pytest.mark.parametrize("eq", ["eq17", "eq30"])
def test_vdot_over_h_on_sphere_is_the_analytic_ratio_on_the_sphere(lam, eq):
    """The curve against ∇V·f / H written out by hand, its points on the sphere, its top the maximum."""
    coef = (1 + 2 * lam) / 2 if eq == "eq17" else (1 + lam) / 2
    phi, ratio = L.vdot_over_h_on_sphere(lam, K1, K2, coef if eq == "eq30" else None, n=1441)
    assert phi.shape == ratio.shape == (1441,) and phi[0] == 0 and phi[-1] == pytest.approx(2 * math.pi)
    g1, g2 = L.sphere_points(lam, phi)
    assert np.abs(g1) ** 2 + np.abs(g2) ** (2 / (1 + lam)) == pytest.approx(1.0, abs=1e-12)
    r = 1 / (1 + lam)
    sg2 = np.sign(g2) * np.abs(g2) ** r                               # ⌈γ2⌋^r
    dV1 = g1 - sg2                                                   # ∂V/∂γ1
    dV2 = -(g1 - sg2) * r * np.abs(g2) ** (r - 1) + 2 * coef * r * np.sign(g2) * np.abs(g2) ** (2 * r - 1)
    f1 = K1 * (g2 - np.sign(g1) * np.abs(g1) ** (1 + lam))
    f2 = -(K2 / K1) * np.sign(g1) * np.abs(g1) ** (1 + 2 * lam)
    eta1 = g2 - np.sign(g1) * np.abs(g1) ** (1 + lam)
    eta2 = np.abs(g2) ** ((1 + 2 * lam) / (1 + lam))
    H = np.abs(eta1) ** ((2 + lam) / (1 + lam)) + eta2 ** ((2 + lam) / (1 + 2 * lam))
    expected = (dV1 * f1 + dV2 * f2) / H
    assert ratio == pytest.approx(expected, rel=1e-9, abs=1e-12)
    off_axis = np.abs(np.sin(phi)) > 1e-2     # Vdot's central differences are not exact at γ2 = 0
    numeric = L.Vdot(np.array([g1, g2]), lam, K1, K2, coef) / L.H(np.array([g1, g2]), lam)
    assert ratio[off_axis] == pytest.approx(numeric[off_axis], rel=1e-4, abs=1e-6)
    assert ratio.max() == pytest.approx(L.max_vdot_over_h(lam, K1, K2, coef), abs=1e-2)
    # the sign the chapter's figure shows: only Eq. (17)'s V at λ = −0.45 rises above zero
    assert (ratio.max() > 0) == (eq == "eq17" and lam == -0.45)
