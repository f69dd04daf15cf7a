"""The implicit discretizations of the sliding-mode law: their defining properties.

On the scalar sliding dynamics (``flexexo.analysis.sampling``, exact between samples):
without perturbation the implicit laws land ``s`` on zero in finitely many
samples and keep it there, where explicit Euler chatters with an amplitude
of order ``Ts²``; the proper law rejects a constant perturbation exactly and
leaves ``r·Ts²`` of a ramp, while the implicit law keeps ``Ts·φ`` of a
constant one. The unrolled solver reaches round-off over wide ranges. In
the closed loop of Case 4 every discretization runs, the compiled and Python
loops agree, and the implicit laws' torque does not chatter where explicit
Euler's does.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import flexexo as fx
from flexexo.control import discretization as dz
from flexexo.analysis import metrics, sampling
from flexexo.paper import TABLE2
from flexexo.reproduction.scenarios import sine_reference

K1, K2 = TABLE2["stsmc"]["k1"], TABLE2["stsmc"]["k2"]
EPS = np.finfo(float).eps


def _run(disc, lam, Ts, n, s0=1.0, perturbation=lambda t0, t1: 0.0):
    """Scalar loop ṡ = u + φ(t) under ZOH; ``perturbation(t0, t1)`` is ∫φ over the interval."""
    s, z, out = s0, 0.0, []
    for k in range(n):
        u, z_next = dz.update(disc, s, z, Ts, K1, K2, lam)
        s = s + Ts * float(u) + perturbation(k * Ts, (k + 1) * Ts)
        z = float(z_next)
        out.append(s)
    return np.array(out)


# ------------------------------------------------------------------ scalar system, no perturbation

@pytest.mark.parametrize("disc", ["implicit", "proper"])
@pytest.mark.parametrize("Ts", [0.001, 0.01, 0.02])
def test_super_twisting_reaches_zero_in_finitely_many_steps(disc, Ts):
    s = _run(disc, -0.5, Ts, int(round(4.0 / Ts)))
    nonzero = np.flatnonzero(s != 0.0)
    assert nonzero.size and nonzero[-1] < len(s) // 4, "s must be exactly 0 from some sample on"
    assert np.all(s[nonzero[-1] + 1:] == 0.0)
    # ... and then the held value is zero too: no chattering at all
    sup = sampling.sampled_sup(-0.5, Ts, K1, K2, T=4.0, discretization=disc)
    assert sup.s_max[0] == 0.0 and sup.sdot_max[0] == 0.0


def test_explicit_euler_chatters_with_amplitude_of_order_ts_squared():
    amp = {ts: float(sampling.sampled_sup(-0.5, ts, K1, K2, T=4.0).s_max[0]) for ts in (0.01, 0.005)}
    assert amp[0.01] > 1e-3                      # well above round-off: it chatters
    assert amp[0.01] / amp[0.005] == pytest.approx(4.0, rel=0.05)


@pytest.mark.parametrize("disc", ["implicit", "proper"])
@pytest.mark.parametrize("lam", [-0.45, -0.3, -0.1])
def test_generalized_law_converges_to_zero_where_euler_does_not(disc, lam):
    # λ in (−½, 0): no dead zone, so convergence is superlinear rather than in one step,
    # and it reaches zero (underflow) in a few hundred samples of 10 ms
    implicit = sampling.sampled_sup(lam, 0.01, K1, K2, T=8.0, discretization=disc)
    euler = sampling.sampled_sup(lam, 0.01, K1, K2, T=8.0)
    assert implicit.s_max[0] < 1e-300 and implicit.sdot_max[0] < 1e-300
    assert euler.s_max[0] > 1e-9


# ------------------------------------------------------------------ scalar system, perturbed

@pytest.mark.parametrize("Ts", [0.002, 0.01])
def test_proper_law_rejects_a_constant_perturbation_and_leaves_r_ts_squared_of_a_ramp(Ts):
    n = int(round(3.0 / Ts))
    const = _run("proper", -0.5, Ts, n, perturbation=lambda t0, t1: 3.0 * (t1 - t0))
    assert np.all(const[n // 2:] == pytest.approx(0.0, abs=1e-12))
    r = 2.0  # φ = 1 + r t
    ramp = _run("proper", -0.5, Ts, n, perturbation=lambda t0, t1: (t1 - t0) + r * (t1**2 - t0**2) / 2)
    np.testing.assert_allclose(ramp[n // 2:], r * Ts**2, rtol=1e-6)


def test_proper_law_is_explicit_euler_outside_its_dead_zone_when_k1_is_twice_root_k2(rng):
    # Remark 3.3 of arXiv 2406.16094v1 as transcribed; with k1 = 2√k2 the equation for ζ is
    # (√ζ + Ts√k2)² = |s|, so √ζ = √|s| − Ts√k2 and u = −k1√|s|·sign(s) + z, explicit Euler's
    Ts, k2 = 0.01, 200.0
    k1 = 2.0 * math.sqrt(k2)
    s = rng.choice([-1.0, 1.0], 500) * Ts**2 * k2 * 10 ** rng.uniform(1e-3, 6, 500)
    z = rng.normal(0.0, 10.0, 500)
    for a, b in zip(dz.update("proper", s, z, Ts, k1, k2, -0.5), dz.update("euler", s, z, Ts, k1, k2, -0.5)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    # ... and not with Table 2's gains
    assert not np.allclose(dz.update("proper", s, z, Ts, K1, K2, -0.5)[0], dz.update("euler", s, z, Ts, K1, K2, -0.5)[0])


@pytest.mark.parametrize("Ts", [0.002, 0.01])
def test_implicit_law_keeps_ts_times_a_constant_perturbation(Ts):
    # the restriction of the implicit law that the proper one removes: s_k = Ts·φ
    n = int(round(3.0 / Ts))
    s = _run("implicit", -0.5, Ts, n, perturbation=lambda t0, t1: 3.0 * (t1 - t0))
    np.testing.assert_allclose(s[n // 2:], 3.0 * Ts, rtol=1e-9)


def test_perturbed_accuracy_ranks_the_laws_as_the_analysis_says():
    # the sine perturbation of the sampling chapter, L = 50: proper ~ L·Ts²/2,
    # Euler ~ Levant's O(Ts²) with a larger constant, implicit ~ Ts·max|ρ|
    sup = {d: float(sampling.sampled_sup(-0.5, 0.01, K1, K2, L=50.0, T=8.0, discretization=d).s_max[0])
           for d in dz.DISCRETIZATIONS}
    assert sup["proper"] < sup["euler"] < sup["implicit"]
    assert sup["proper"] <= 50.0 * 0.01**2
    assert sup["implicit"] == pytest.approx(0.01 * 2 * 50.0 / 2.0, rel=0.01)


# ------------------------------------------------------------------ the unrolled solver

def _random_problems(rng, lam, n=20000, exponent=None):
    lam = np.broadcast_to(lam, (n,))
    p = 1.0 + lam if exponent is None else np.broadcast_to(exponent, (n,))
    q = 1.0 + 2.0 * lam
    h, k1, k2 = 10 ** rng.uniform(-4, -1, n), 10 ** rng.uniform(-1, 4, n), 10 ** rng.uniform(-1, 5, n)
    a, b = h * k1, h * h * k2
    x = 10 ** rng.uniform(-290, 3, n)              # roots over the whole normal range
    return x + a * x**p + b * x**q, a, p, b, q


def _residual(x, c, a, p, b, q):
    return np.abs(x + a * x**p + b * x**q - c) / c


@pytest.mark.parametrize("lam", [-0.499999, -0.4999, -0.499, -0.49, -0.45, -0.3, -0.1, -0.01])
def test_solver_residual_is_at_round_off(rng, lam):
    c, a, p, b, q = _random_problems(rng, lam)
    x = dz.monotone_root(c, a, p, b, q)
    assert _residual(x, c, a, p, b, q).max() < 8 * EPS
    # the count keeps a margin: two steps fewer reach round-off too
    fewer = dz.monotone_root(c, a, p, b, q, iterations=dz.newton_iterations([p[0], q[0]]) - 2)
    assert _residual(fewer, c, a, p, b, q).max() < 8 * EPS
    # ... and the iterations do the work: none at all leaves a large residual
    assert _residual(dz.monotone_root(c, a, p, b, q, iterations=0), c, a, p, b, q).max() > 1e-4


# λ typed as a decimal and q = 1 + 2λ computed from it, as a controller does: q lands a few
# units of round-off beside 0.02·10⁻ⁿ, which must count as n decades, not n + 1.
@pytest.mark.parametrize("lam, decades", [
    (-0.45, 0), (-0.49, 0),                                   # q ≥ FLAT_EXPONENT
    (-0.499, 1), (-0.4999, 2), (-0.49999, 3), (-0.499999, 4), (-0.4999999, 5), (-0.49999999, 6),
    (-0.491, 1), (-0.4995, 2), (-0.49995, 3),                 # part of a decade, rounded up
])
def test_newton_iterations_two_more_per_decade_below_the_flat_exponent(lam, decades):
    assert dz.newton_iterations([1.0 + lam, 1.0 + 2.0 * lam]) == dz.NEWTON_ITERATIONS + 2 * decades


def test_solver_with_other_proportional_exponents(rng):
    lam = rng.uniform(-0.49, -0.01, 20000)
    for exponent in (0.05, 0.5, 1.0, 1.5):
        c, a, p, b, q = _random_problems(rng, lam, exponent=exponent)
        assert _residual(dz.monotone_root(c, a, p, b, q), c, a, p, b, q).max() < 8 * EPS


@pytest.mark.parametrize("p", [0.5, 1.0, 0.7])
def test_solver_at_lambda_minus_half_closed_forms(rng, p):
    # λ = −½: the set-valued term is removed before solving (b = 0), x + a·x^p = c;
    # c from 1e-100 on keeps the root (about (c/a)² for a small c) a normal double
    c, a = 10 ** rng.uniform(-100, 4, 5000), 10 ** rng.uniform(-5, 3, 5000)
    x = dz.monotone_root(c, a, p, 0.0, 0.0)
    assert (np.abs(x + a * x**p - c) / c).max() < 8 * EPS
    assert dz.monotone_root(0.0, 1.0, p, 0.0, 0.0) == 0.0


def test_solver_and_update_refuse_bad_arguments():
    for args, name in (((-1.0, 1.0, 0.5, 1.0, 0.4), "c"), ((1.0, 0.0, 0.5, 1.0, 0.4), "a"),
                       ((1.0, 1.0, 0.0, 1.0, 0.4), "p"), ((1.0, 1.0, 0.5, 0.0, 0.4), "b"),
                       ((1.0, 1.0, 0.5, 1.0, -0.1), "q"), ((np.nan, 1.0, 0.5, 1.0, 0.4), "c")):
        with pytest.raises(ValueError, match=f"^{name}:"):
            dz.monotone_root(*args)
    with pytest.raises(ValueError, match="^iterations:"):
        dz.monotone_root(1.0, 1.0, 0.5, 1.0, 0.4, iterations=1.5)
    with pytest.raises(ValueError, match="^lam:"):
        dz.update("implicit", 1.0, 0.0, 0.01, K1, K2, -0.6)
    with pytest.raises(ValueError, match="^Ts:"):
        dz.update("implicit", 1.0, 0.0, 0.0, K1, K2, -0.5)
    with pytest.raises(ValueError, match="^exponents:"):
        dz.newton_iterations([-0.1])


def test_compiled_update_equals_the_numpy_one(rng):
    s, z = rng.normal(0, 1, 50) * 10 ** rng.uniform(-12, 1, 50), rng.normal(0, 5, 50)
    lams = rng.choice([-0.5, -0.45, -0.3, -0.1], 50)
    for disc in dz.DISCRETIZATIONS:
        f = dz.update_function(disc, 0.01, K1, K2, lams)
        u, zn = (np.asarray(o).ravel() for o in f(s, z))
        u_np, zn_np = dz.update(disc, s, z, 0.01, K1, K2, lams)
        np.testing.assert_allclose(u, u_np, rtol=1e-13, atol=1e-300)
        np.testing.assert_allclose(zn, zn_np, rtol=1e-13, atol=1e-300)


def test_implicit_update_satisfies_its_defining_equations(rng):
    # s̃ = s + Ts·u is the point where the law was evaluated
    Ts, lam = 0.01, -0.3
    s, z = rng.normal(0, 1, 200), rng.normal(0, 5, 200)
    u, z_next = dz.update("implicit", s, z, Ts, K1, K2, lam)
    pred = s + Ts * u
    spow = lambda x, e: np.abs(x) ** e * np.sign(x)
    np.testing.assert_allclose(u, -K1 * spow(pred, 1 + lam) + z_next, atol=1e-12)
    np.testing.assert_allclose(z_next, z - Ts * K2 * spow(pred, 1 + 2 * lam), atol=1e-12)


# ------------------------------------------------------------------ the controllers

@pytest.fixture(scope="module")
def case4_runs():
    p, ref = fx.Params.paper(), sine_reference()
    out = {}
    for cls in (fx.STSMC, fx.ISTSMC):
        for disc in dz.DISCRETIZATIONS:
            for Ts in (0.001, 0.01, 0.02):
                out[cls.kind, disc, Ts] = fx.simulate(p, cls.paper(p, Ts=Ts, discretization=disc), ref, T=10.0)
    return out


def test_every_discretization_runs_the_closed_loop_of_case_4(case4_runs):
    for (kind, disc, Ts), res in case4_runs.items():
        assert res.ok, (kind, disc, Ts, res.message)
        late = res.t >= 2.0
        assert np.degrees(np.abs(res.error[late]).max()) < 0.5, (kind, disc, Ts)


def test_implicit_torque_does_not_chatter_where_euler_does(case4_runs):
    chat = {key: metrics.chattering_index(r.t, r.tau[:, 0], 2.0, 10.0) for key, r in case4_runs.items()}
    for kind in ("stsmc", "istsmc"):
        assert chat[kind, "euler", 0.02] > 2.0 * chat[kind, "euler", 0.001]   # Euler's grows with Ts
        for disc in ("implicit", "proper"):
            assert chat[kind, disc, 0.02] < 0.5 * chat[kind, "euler", 0.02]
            # no sampling chattering left: the torque varies as the smooth one does, whatever Ts
            assert chat[kind, disc, 0.02] == pytest.approx(chat[kind, disc, 0.001], rel=0.02)


@pytest.mark.parametrize("disc", ["implicit", "proper"])
@pytest.mark.parametrize("cls", [fx.STSMC, fx.ISTSMC])
def test_compiled_and_python_loops_agree(cls, disc):
    p, ref = fx.Params.paper(), sine_reference()
    a = fx.simulate(p, cls.paper(p, discretization=disc), ref, T=1.5)
    b = fx.simulate(p, cls.paper(p, discretization=disc), ref, T=1.5, method="python")
    assert np.abs(a.x - b.x).max() < 1e-10 and np.abs(a.tau - b.tau).max() < 1e-10


def test_discretization_is_part_of_the_structure_and_of_the_settings():
    p = fx.Params.paper()
    ctrl = {d: fx.STSMC.paper(p, discretization=d) for d in dz.DISCRETIZATIONS}
    assert len({c.structure() for c in ctrl.values()}) == len(dz.DISCRETIZATIONS)
    assert all(c.structure()[-1] == d and c.settings()["discretization"] == d for d, c in ctrl.items())
    assert fx.STSMC.paper(p).discretization == fx.ISTSMC.paper(p).discretization == "euler"
    # and the laws differ: one measurement, three torques
    y, r = np.array([0.01, -0.02, 0, 0, 0.02, -0.01, 0, 0]), np.zeros(10)
    taus = [tuple(c.step(0.0, y, r)) for c in ctrl.values()]
    assert len(set(taus)) == len(taus)


@pytest.mark.parametrize("bad", ["backward", "Implicit", "", None, ["implicit"], 1])
def test_bad_discretization_names_are_refused(bad):
    p = fx.Params.paper()
    for make in (lambda: fx.STSMC.paper(p, discretization=bad),
                 lambda: fx.ISTSMC.paper(p, discretization=bad),
                 lambda: sampling.sampled_sup(-0.5, 0.01, K1, K2, T=1.0, discretization=bad),
                 lambda: dz.update(bad, 1.0, 0.0, 0.01, K1, K2, -0.5),
                 lambda: dz.update_function(bad, 0.01, K1, K2, -0.5)):
        with pytest.raises(ValueError, match="^discretization: expected one of"):
            make()


def test_public_docstrings_document_their_parameters(load_module):
    # the checker of tests/test_docstrings.py, applied to this module
    checks = load_module("tests/test_docstrings.py", "_docstring_checks")
    problems = [pr for name in dz.__all__ if callable(getattr(dz, name))
                for pr in checks.check_function(getattr(dz, name), f"flexexo.control.discretization.{name}")]
    assert not problems, "\n".join(problems)
    assert math.isclose(dz.NEWTON_ITERATIONS, 8)
