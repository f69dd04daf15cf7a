"""Rate estimators: Levant's differentiator and the filtered backward difference.

Levant's differentiator is checked against its published properties
(Levant 2003; Livne and Levant 2014): exactness on polynomials of its order
in continuous time, the sampled accuracy orders in Ts and in the noise level,
and agreement of the numpy and CasADi paths.
"""
import dataclasses
import math
import re

import casadi as ca
import numpy as np
import pytest

from flexexo.control.differentiators import (LEVANT_LAMBDAS, FilteredDifference, LevantDifferentiator,
                                             estimate)


# --------------------------------------------------------------------------- helpers

def _poly_derivatives(a, t, count):
    """``[f, f', ..., f^(count-1)]`` at ``t`` for ``f(t) = sum_j a[:, j] t^j / j!``."""
    deg = a.shape[1] - 1
    return [sum(a[:, j] * t ** (j - i) / math.factorial(j - i) for j in range(i, deg + 1))
            for i in range(count)]


def _sine_derivative(t, i):
    return np.sin(t + i * np.pi / 2)


def _steady_max_errors(est, Ts, N, noise=None):
    """Max |z_i(t_k) - f^(i)(t_k)| over the second half of N samples of f = sin t.

    ``Ts`` is an array (one channel per sample time); ``noise(k, f)`` returns
    the measurement from the true value. Also checks that the returned rate
    is the estimate z_1 of the same sample.
    """
    Ts = np.asarray(Ts, dtype=float)
    z = est.initial_state(_sine_derivative(0 * Ts, 0))
    err = np.zeros((est.order + 1, Ts.size))
    for k in range(N):
        t = k * Ts
        f = _sine_derivative(t, 0)
        y = f if noise is None else noise(k, f)
        zk = est.derivatives(z)
        z, rate = est.update(z, y, Ts)
        assert rate is zk[1]
        if k >= N // 2:
            for i in range(est.order + 1):
                err[i] = np.maximum(err[i], np.abs(zk[i] - _sine_derivative(t, i)))
    return err


def _slope(x, y):
    return np.polyfit(np.log(x), np.log(y), 1)[0]


class _PlainEuler(LevantDifferentiator):
    """Explicit Euler of the same inclusion, without the Taylor terms (a negative control)."""

    def update(self, z, y, Ts, xp=np):
        rhs = self.continuous_rhs(z, y, xp)
        return [zi + Ts * ri for zi, ri in zip(z, rhs)], z[1]


# ------------------------------------------------------------- continuous-time exactness

@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_exact_tracking_set_is_invariant(n, rng):
    """On z = (f, ..., f^(n)) the inclusion reproduces (f', ..., f^(n+1)): no step involved.

    For polynomials f of degree n+1 with f^(n+1) = c, |c| <= L (c = ±L
    included), at the exact derivatives: (i) ``continuous_rhs`` returns
    f^(i+1) for i < n to 1e-12 and 0 for the last component, whose Filippov
    set at a zero argument is [-λ0 L, λ0 L] and contains c, so
    t -> (f(t), ..., f^(n)(t)) is a Filippov solution and the exact-tracking
    set is invariant; (ii) the error σ = z - (f, ..., f^(n)) at any z obeys
    the autonomous inclusion σ' = continuous_rhs(σ, 0) - c e_n, which the
    next test integrates (translation identity, to 1e-10).
    """
    L = 2.5
    d = LevantDifferentiator(order=n, L=L)
    c = np.array([-1.0, -0.4, 0.0, 0.7, 1.0]) * L
    a = np.column_stack([rng.uniform(-2, 2, (c.size, n + 1)), c])
    assert d.gains[n] == pytest.approx(LEVANT_LAMBDAS[0] * L)
    for t in (0.0, 0.37, 2.0):
        fd = _poly_derivatives(a, t, n + 2)
        rhs = d.continuous_rhs(fd[:n + 1], fd[0])
        for i in range(n):
            np.testing.assert_allclose(rhs[i], fd[i + 1], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(rhs[n], 0.0)
        assert np.all(np.abs(fd[n + 1]) <= d.gains[n])  # f^(n+1) in the Filippov set
        sigma = [rng.uniform(-1, 1, c.size) for _ in range(n + 1)]
        moved = d.continuous_rhs([fd[i] + sigma[i] for i in range(n + 1)], fd[0])
        error_rhs = d.continuous_rhs(sigma, np.zeros(c.size))
        for i in range(n):
            np.testing.assert_allclose(moved[i] - fd[i + 1], error_rhs[i], rtol=1e-10, atol=1e-10)
        np.testing.assert_array_equal(moved[n], error_rhs[n])


def _reach_times(d, c, sigma0, eta, threshold, stop_norm):
    """Integrate σ' = continuous_rhs(σ, 0) - c e_n by explicit Euler with a self-similar step.

    The step is h = eta * ||σ||, with ||σ|| = max_i (|σ_i|/L)^(1/(n+1-i)) [s]
    the homogeneous norm. The inclusion is homogeneous of degree -1, so every
    step is the same relative step at every scale: the run follows the
    continuous solution down to ||σ|| = stop_norm (far below the threshold)
    with no step-size floor. Returns, per channel, the last time at which
    max_i |σ_i| exceeded ``threshold`` and the final norm.
    """
    n, L = d.order, d.L
    s = [x.copy() for x in sigma0]
    t = np.zeros(c.size)
    last_above = np.zeros(c.size)
    for _ in range(200_000):
        norm = np.max([(np.abs(s[i]) / L) ** (1.0 / (n + 1 - i)) for i in range(n + 1)], axis=0)
        if np.all(norm <= stop_norm):
            break
        above = np.max(np.abs(s), axis=0) > threshold
        last_above = np.where(above, t, last_above)
        h = eta * norm
        rhs = d.continuous_rhs(s, np.zeros(c.size))
        rhs[n] = rhs[n] - c
        s = [si + h * ri for si, ri in zip(s, rhs)]
        t = t + h
    else:
        raise AssertionError("the self-similar integration did not converge")
    return last_above, norm


@pytest.mark.parametrize("n", [1, 2, 3])
def test_exact_on_polynomials_in_continuous_time(n, rng):
    """The rate estimator is exact (to 1e-9) on polynomials of its order in continuous time.

    What is tested, exactly: f is a polynomial of degree n+1 with
    f^(n+1) = c in {±L, ±L/2, 0} (L = 2), and the differentiator starts from
    ``initial_state(f(0))`` (all derivative estimates 0, so the initial errors
    are -f^(i)(0), up to 1 in size). The error σ obeys the autonomous inclusion
    checked in the previous test; it is integrated by explicit Euler with
    a step proportional to its homogeneous norm (relative steps eta = 0.04,
    0.02, 0.01, run side by side as channels), until the norm is 1e-15 s, so
    the whole approach to the exact-tracking set is resolved at every scale
    and no fixed step leaves a chattering floor. Asserted: for every channel
    and every eta, max_i |z_i - f^(i)| <= 1e-9 for all t >= T_c = 25 s (from
    there on the invariant set of the previous test carries it); and the
    time after which the error stays below 1e-9 does not depend on the
    step: the three values of eta give it within 20 % of each other
    (Richardson-style check; measured spread <= 13 %).
    """
    L, Tc = 2.0, 25.0
    d = LevantDifferentiator(order=n, L=L)
    c = np.array([1.0, -1.0, 0.5, -0.5, 0.0]) * L
    a = np.column_stack([rng.uniform(-1, 1, (c.size, n + 1)), c])
    f0 = _poly_derivatives(a, 0.0, n + 1)
    z0 = d.initial_state(f0[0])
    sigma0 = [z0[i] - f0[i] for i in range(n + 1)]
    etas = np.array([0.04, 0.02, 0.01])
    rows = len(etas)
    reach, _ = _reach_times(d, np.tile(c, rows), [np.tile(s, rows) for s in sigma0],
                          np.repeat(etas, c.size), threshold=1e-9, stop_norm=1e-15)
    reach = reach.reshape(rows, c.size)
    assert np.all(reach <= Tc), reach
    assert np.all(reach.max(axis=0) <= 1.2 * reach.min(axis=0)), reach


# ---------------------------------------------------------------- sampled accuracy

TS_GRID = np.geomspace(1e-3, 2e-2, 6)


@pytest.mark.parametrize("n, N", [(1, 12_000), (2, 12_000), (3, 20_000)])
def test_sampled_accuracy_order_in_Ts(n, N):
    """|z_i - f^(i)| = O(L Ts^(n+1-i)) in steady state (Livne and Levant 2014).

    f = sin t, L = 1 >= |f^(n+1)|, Ts from 1e-3 to 2e-2 (6 values, one channel
    each), N samples from ``initial_state`` (enough for the transient at
    Ts = 1e-3); the maximum error over the second half is fitted in log-log:
    slope within ±0.2 of n+1-i for every i.
    """
    err = _steady_max_errors(LevantDifferentiator(order=n, L=1.0), TS_GRID, N)
    for i in range(n + 1):
        assert _slope(TS_GRID, err[i]) == pytest.approx(n + 1 - i, abs=0.2), (i, err[i])


def test_plain_euler_would_fail_the_accuracy_order():
    """Negative control: without the Taylor terms the order-2 rate error is O(Ts), not O(Ts²)."""
    err = _steady_max_errors(_PlainEuler(order=2, L=1.0), TS_GRID, 12_000)
    assert _slope(TS_GRID, err[1]) < 1.5


@pytest.mark.parametrize("n, eps", [(1, np.geomspace(1e-3, 1e-1, 5)),
                                    (2, np.geomspace(1e-4, 1e-2, 5))])
@pytest.mark.parametrize("kind", ["uniform", "quantized"])
def test_noise_accuracy_order_in_epsilon(n, eps, kind):
    """|z_i - f^(i)| = O(L^(i/(n+1)) eps^((n+1-i)/(n+1))) under noise of size eps (Levant 2003).

    f = sin t, L = 1, Ts = 1e-3 (so that L Ts^(n+1) << eps), one channel per
    eps; the measurement is f plus seeded uniform noise in [-eps, eps], or f
    quantized to a step eps (an encoder). Maximum error over the second half
    of 12 000 samples; log-log slope in eps within ±0.2 of (n+1-i)/(n+1).
    """
    table = np.random.default_rng(7).uniform(-1.0, 1.0, (12_000, eps.size)) * eps

    def noise(k, f):
        return f + table[k] if kind == "uniform" else np.round(f / eps) * eps

    err = _steady_max_errors(LevantDifferentiator(order=n, L=1.0), np.full(eps.size, 1e-3),
                             12_000, noise)
    for i in range(n + 1):
        assert _slope(eps, err[i]) == pytest.approx((n + 1 - i) / (n + 1), abs=0.2), (i, err[i])


def test_first_sample_and_estimate_shapes(rng):
    """``estimate`` keeps the shape; sample 0 gives rate 0; sample k uses y up to k-1 only."""
    d = LevantDifferentiator(order=2, L=3.0)
    y = rng.normal(size=(50, 3))
    rates = estimate(d, y, 0.01)
    assert rates.shape == y.shape
    np.testing.assert_array_equal(rates[0], 0.0)
    changed = y.copy()
    changed[20:] += 1.0
    moved = estimate(d, changed, 0.01)
    np.testing.assert_array_equal(moved[:21], rates[:21])
    assert np.all(moved[21] != rates[21])
    np.testing.assert_array_equal(estimate(d, y[:, 1], 0.01), rates[:, 1])


# ---------------------------------------------------------------- FilteredDifference

def test_filtered_difference_without_filter_is_the_backward_difference(rng):
    y = np.cumsum(rng.normal(size=(200, 4)), axis=0)
    rates = estimate(FilteredDifference(Tf=0.0), y, 0.01)
    np.testing.assert_array_equal(rates[1:], (y[1:] - y[:-1]) / 0.01)
    np.testing.assert_array_equal(rates[0], 0.0)


def test_filtered_difference_on_a_ramp_converges_to_the_slope():
    """y = c t + b: r_k = c (1 - α^k) with α = exp(-Ts/Tf), so r -> c."""
    Ts, Tf, c = 0.01, 0.05, -1.7
    k = np.arange(400)
    rates = estimate(FilteredDifference(Tf=Tf), c * k * Ts + 0.3, Ts)
    alpha = math.exp(-Ts / Tf)
    np.testing.assert_allclose(rates, c * (1 - alpha ** k), rtol=1e-9, atol=1e-12)
    assert rates[-1] == pytest.approx(c, rel=1e-12)


@pytest.mark.parametrize("Tf", [0.0, 0.02, 0.1])
def test_filtered_difference_steady_lag_on_a_rate_ramp(Tf):
    """y = a t²/2: in steady state r_k = a (t_k - lag), lag = Ts/2 + Ts α/(1-α)."""
    Ts, acc = 0.01, 2.5
    t = np.arange(3000) * Ts
    rates = estimate(FilteredDifference(Tf=Tf), acc * t ** 2 / 2, Ts)
    alpha = math.exp(-Ts / Tf) if Tf > 0 else 0.0
    lag = Ts / 2 + Ts * alpha / (1 - alpha)
    # y reaches ~1e3, so differencing it loses ~1e-11 s of the lag to rounding
    np.testing.assert_allclose(t[-500:] - rates[-500:] / acc, lag, rtol=1e-7)
    if Tf > 0:
        assert lag == pytest.approx(Tf + Ts ** 2 / (12 * Tf), rel=1e-3)


# ---------------------------------------------------------------- CasADi path

ESTIMATORS = [LevantDifferentiator(order=1, L=4.0), LevantDifferentiator(order=2, L=4.0),
              LevantDifferentiator(order=3, L=4.0, lambdas=(1.2, 1.6, 2.2, 3.5)),
              FilteredDifference(Tf=0.0), FilteredDifference(Tf=0.03)]


@pytest.mark.parametrize("est", ESTIMATORS, ids=repr)
@pytest.mark.parametrize("sym", [ca.SX, ca.MX], ids=["SX", "MX"])
def test_casadi_path_matches_numpy(est, sym, rng):
    """A ``ca.Function`` of one step, strung over a seeded random 4-channel signal.

    Built from ``update(..., xp=casadi)`` on SX or MX (4, 1) columns, with
    the initial state also built symbolically; it must equal the numpy path
    (``estimate``) to 1e-12 at every sample (measured: <= 2e-15).
    """
    Ts, N = 0.01, 300
    y = sym.sym("y", 4)
    z = [sym.sym(f"z{i}", 4) for i in range(est.n_state)]
    z_next, rate = est.update(z, y, Ts, xp=ca)
    step = ca.Function("step", [*z, y], [*z_next, rate])
    y0 = sym.sym("y0", 4)
    init = ca.Function("init", [y0], est.initial_state(y0, xp=ca))

    t = np.arange(N) * Ts
    signal = np.sin(np.outer(t, [1.0, 2.0, 0.5, 3.0])) + 0.01 * rng.normal(size=(N, 4))
    expected = estimate(est, signal, Ts)
    zs = init(signal[0])
    zs = list(zs) if isinstance(zs, (list, tuple)) else [zs]
    got = np.empty_like(signal)
    for k in range(N):
        out = step(*zs, signal[k])
        zs, got[k] = list(out[:-1]), np.asarray(out[-1]).ravel()
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


# ---------------------------------------------------------------- bad inputs

@pytest.mark.parametrize("kwargs, name", [
    (dict(order=0, L=1.0), "order"),
    (dict(order=1.5, L=1.0), "order"),
    (dict(order=True, L=1.0), "order"),
    (dict(order="2", L=1.0), "order"),
    (dict(order=2, L=0.0), "L"),
    (dict(order=2, L=-1.0), "L"),
    (dict(order=2, L=float("nan")), "L"),
    (dict(order=6, L=1.0), "lambdas"),
    (dict(order=2, L=1.0, lambdas=(1.1, 1.5)), "lambdas"),
    (dict(order=1, L=1.0, lambdas=(1.1, -1.5)), "lambdas[1]"),
])
def test_levant_rejects_bad_arguments(kwargs, name):
    with pytest.raises(ValueError, match=rf"^{re.escape(name)}: expected .* got "):
        LevantDifferentiator(**kwargs)


@pytest.mark.parametrize("L, shape", [(np.ones((2, 2)), r"\(2, 2\)"), (np.ones((2, 1)), r"\(2, 1\)"),
                                      ([[1.0, 2.0]], r"\(1, 2\)")])
def test_levant_rejects_a_2d_bound(L, shape):
    """One bound per channel is a 1-D sequence; a (2, 1) array was read as two bounds."""
    with pytest.raises(ValueError, match=rf"^L: expected a positive number or a 1-D sequence of them "
                                         rf"\(one per channel\), got shape {shape}"):
        LevantDifferentiator(order=2, L=L)


def test_levant_bound_as_a_string_or_a_0d_array():
    with pytest.raises(ValueError, match=r"^L: expected a real number, got 'abc'"):
        LevantDifferentiator(order=2, L="abc")
    assert LevantDifferentiator(order=2, L=np.array(3.0)).L == 3.0
    assert LevantDifferentiator(order=2, L=np.array([1.0, 2.0])).L == (1.0, 2.0)


def test_filtered_difference_rejects_negative_Tf():
    with pytest.raises(ValueError, match=r"^Tf: expected a non-negative number, got -0.1"):
        FilteredDifference(Tf=-0.1)


@pytest.mark.parametrize("y", [np.zeros((3, 2, 2)), np.float64(1.0), np.zeros(0), np.zeros((4, 0)),
                               [[1.0, np.nan]], "abc"])
def test_estimate_rejects_bad_signals(y):
    with pytest.raises(ValueError, match=r"^y: expected"):
        estimate(FilteredDifference(), y, 0.01)


def test_estimate_rejects_bad_sample_time():
    with pytest.raises(ValueError, match=r"^Ts: expected a positive number"):
        estimate(FilteredDifference(), np.zeros(5), 0.0)


def test_estimators_are_frozen_and_state_length_checked():
    d = LevantDifferentiator(order=2, L=1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.L = 2.0
    assert d.lambdas == (1.1, 1.5, 2.0) and d.n_state == 3
    with pytest.raises(ValueError, match=r"^z: expected a list of 3 state entries, got 2"):
        d.update([np.zeros(1), np.zeros(1)], np.zeros(1), 0.01)


def test_per_channel_bounds_equal_separate_differentiators():
    """L as a tuple runs each channel with its own bound, on both the numpy and CasADi paths."""
    import casadi as ca
    from flexexo.control.differentiators import LevantDifferentiator, estimate

    t = np.arange(0.0, 5.0, 0.01)
    y = np.column_stack([np.sin(t), 3 * np.sin(2 * t)])
    both = LevantDifferentiator(order=2, L=(1.0, 30.0))
    sep = [estimate(LevantDifferentiator(order=2, L=L), y[:, j], 0.01) for j, L in enumerate((1.0, 30.0))]
    np.testing.assert_array_equal(estimate(both, y, 0.01), np.column_stack(sep))
    ys = ca.SX.sym("y", 2)
    zs = [ca.SX.sym(f"z{i}", 2) for i in range(3)]
    zn, rate = both.update(zs, ys, 0.01, xp=ca)
    f = ca.Function("f", [ys, *zs], [rate, *zn])
    z = both.initial_state(y[0])
    for k in range(50):
        out = f(y[k], *z)
        zn_np, rate_np = both.update(z, y[k], 0.01)
        np.testing.assert_allclose(np.array(out[0]).ravel(), rate_np, rtol=0, atol=1e-12)
        z = zn_np
    with pytest.raises(ValueError, match=r"L\[1\]: expected a positive number"):
        LevantDifferentiator(order=1, L=(1.0, -2.0))
