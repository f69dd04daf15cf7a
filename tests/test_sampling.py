"""Sampled-data accuracy of the generalized super-twisting loop: orders, homogeneity, limits."""
import numpy as np
import pytest

from flexexo.analysis import lyapunov as Ly
from flexexo.analysis import sampling as S

K1, K2 = 40.0, 200.0
#: One and a half decades of sample times around the paper's 0.01 s.
TS = np.geomspace(1e-3, 3e-2, 6)
ORDER_TOL = 0.2


def test_levant_orders_at_minus_half_with_and_without_perturbation():
    """λ = −1/2: sup|s| = O(Ts²) and sup|ṡ| = O(Ts), also under a perturbation of bounded slope."""
    r = S.accuracy_orders(-0.5, TS, K1, K2, L=[0.0, 50.0])
    assert r.order_s.shape == (2,)
    np.testing.assert_allclose(r.order_s, 2.0, atol=ORDER_TOL)
    np.testing.assert_allclose(r.order_sdot, 1.0, atol=ORDER_TOL)


def test_unperturbed_orders_are_the_homogeneity_weights():
    lam = np.array([-0.45, -0.3, -0.1])
    r = S.accuracy_orders(lam, TS, K1, K2)
    np.testing.assert_allclose(r.order_s, -1 / lam, rtol=1e-3)
    np.testing.assert_allclose(r.order_sdot, -(1 + lam) / lam, rtol=1e-3)
    np.testing.assert_allclose(r.predicted_s, -1 / lam)


def test_sampled_loop_commutes_with_the_dilation():
    """(s, z) → (κs, κ^(1+λ)z) maps the loop sampled at Ts onto the loop sampled at κ^(−λ)Ts."""
    lam, kappa, Ts, T = -0.3, 0.01, 0.01, 8.0
    stretch = kappa ** (-lam)
    a = S.sampled_sup(lam, Ts, K1, K2, T=T, s0=1.0, windows=[(4.0, 8.0)])
    b = S.sampled_sup(lam, stretch * Ts, K1, K2, T=stretch * T, s0=kappa,
                      windows=[(stretch * 4.0, stretch * 8.0)])
    assert b.s_max[0] == pytest.approx(kappa * a.s_max[0], rel=1e-6)
    assert b.sdot_max[0] == pytest.approx(kappa ** (1 + lam) * a.sdot_max[0], rel=1e-6)


def test_perturbed_error_tends_to_the_continuous_time_ultimate_bound():
    """λ = −0.3, L = 50: at a small Ts the exact sampled loop meets the RK4 run of Eq. (11)."""
    fine = S.sampled_sup(-0.3, 2e-4, K1, K2, 50.0, T=6.0).s_max[0]
    rk4, _ = Ly.ultimate_bounds(-0.3, K1, K2, 50.0, T=6.0)
    assert fine == pytest.approx(float(rk4), rel=1e-3)
    # and the perturbation bias is what remains: at λ > −1/2 the fitted order collapses
    r = S.accuracy_orders(-0.2, TS, K1, K2, L=50.0)
    assert abs(float(r.order_s)) < 0.1 < float(r.predicted_s) - 4


def test_suprema_are_settled_and_resolved_within_a_sample():
    lam, L = np.array([-0.5, -0.3]), 50.0
    w = S.sampled_sup(lam, 0.01, K1, K2, L, windows=[(8.0, 12.0), (12.0, 16.0)])
    np.testing.assert_allclose(w.s_max[0], w.s_max[1], rtol=0.01)
    coarse = S.sampled_sup(lam, 0.01, K1, K2, L, substeps=1)
    fine = S.sampled_sup(lam, 0.01, K1, K2, L, substeps=16)
    np.testing.assert_allclose(coarse.s_max, fine.s_max, rtol=1e-3)
    assert np.all(fine.sdot_max >= coarse.sdot_max)


def test_fit_order_recovers_a_power_law():
    Ts = np.array([1e-3, 3e-3, 1e-2])
    vals = np.stack([3.0 * Ts**2.5, 0.1 * Ts**-1.0], axis=1)
    np.testing.assert_allclose(S.fit_order(Ts, vals), [2.5, -1.0])


@pytest.mark.parametrize("call, message", [
    (lambda: S.sampled_sup(-0.3, 0.0, K1, K2), r"Ts: expected a positive number, got 0.0"),
    (lambda: S.sampled_sup(0.2, 0.01, K1, K2), r"lam: expected values in \[-1/2, 0\), got 0.2"),
    (lambda: S.sampled_sup(-0.3, 0.01, K1, K2, L=-1.0), r"L: expected non-negative amplitudes"),
    (lambda: S.sampled_sup(-0.3, 0.01, K1, K2, substeps=0), r"substeps: expected an integer >= 1"),
    (lambda: S.sampled_sup(-0.3, 0.01, K1, K2, T=1.0, windows=[(0.5, 2.0)]), r"windows: expected pairs"),
    (lambda: S.sampled_sup(-0.3, 0.5, K1, K2, T=0.6), r"T: expected at least two samples"),
    (lambda: S.accuracy_orders(-0.3, [0.01], K1, K2), r"Ts: expected a vector of two or more"),
    (lambda: S.fit_order([1e-3, 1e-2], [1.0, 0.0]), r"values: expected positive values"),
])
def test_bad_input_is_refused_with_the_argument_named(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_sup_s_halves_by_the_homogeneity_ratio_at_each_halving_of_ts():
    """Unperturbed, sup|s| scales as Ts^(−1/λ): fitted here with numpy over Ts = 40 ms to
    2.5 ms at λ = −0.4 (order 2.5, not among the λ the orders test uses), and each halving of Ts
    divides it by 2^(−1/λ) = 2^2.5 ≈ 5.66."""
    lam = -0.4
    ts = 0.04 / 2.0 ** np.arange(5)
    s_max = np.array([S.sampled_sup(lam, h, K1, K2).s_max[0] for h in ts])
    slope = np.polyfit(np.log(ts), np.log(s_max), 1)[0]
    assert slope == pytest.approx(-1 / lam, rel=1e-3)
    np.testing.assert_allclose(s_max[:-1] / s_max[1:], 2.0 ** (-1 / lam), rtol=1e-3)
