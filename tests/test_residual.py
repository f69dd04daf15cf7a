"""φ of Eq. (11) as the residual of an imperfect cancellation: the symbolic derivation, the
numeric function built from the generated model, and their agreement with an independent path
(the sliding variable differentiated along the plant by central differences)."""
import numpy as np
import pytest
import sympy as sp

import flexexo as fx
from flexexo.model import dynamics as model, symbolic
from flexexo.reproduction import reproduce, scenarios
from flexexo.paper import surface_gains
from flexexo.reproduction.cases import FAULT_GAIN, fault_perturbation

C = np.array(surface_gains())


@pytest.fixture(scope="module")
def derived():
    d = symbolic.derive()
    return d, symbolic.cancellation_residual(d)


def test_the_derived_residual_is_the_sum_of_its_three_levels(derived):
    d, cr = derived
    assert symbolic.is_zero(cr.phi - cr.phi_closed.subs(dict(zip(d.tau, cr.tau))))


def test_the_residual_vanishes_when_the_model_is_the_plant(derived):
    d, cr = derived
    o = cr.opaque
    exact = {**dict(zip(o["a_hat"], o["a"])), **dict(zip(o["da_hat"], o["j_hat"])),
             **dict(zip(o["dj_hat"], o["A_hat"] * d.tau + o["b_hat"]))}
    assert symbolic.is_zero(cr.phi_closed.subs(exact))


def test_a_torque_delivered_with_a_gain_leaves_minus_a_times_the_excess(derived):
    d, cr = derived
    o, g = cr.opaque, sp.Symbol("g", positive=True)
    G = sp.diag(1, g)  # Case 2: motor 2 delivers g·τ2
    faulted = {**dict(zip(o["a_hat"], o["a"])), **dict(zip(o["da_hat"], o["j_hat"])),
               **dict(zip(o["dj_hat"], o["A_hat"] * G * d.tau + o["b_hat"]))}
    assert symbolic.is_zero(cr.phi_closed.subs(faulted) + o["A_hat"] * (G - sp.eye(2)) * d.tau)


def _states(rng, n, p):
    """States near the arm's working range, motors wound up to hold it."""
    q = rng.uniform(-0.5, 0.5, (n, 2))
    x = np.zeros((n, 8))
    x[:, 0:2], x[:, 2:4] = q, rng.uniform(-1, 1, (n, 2))
    for i in range(n):
        x[i, 4:6] = q[i] + fx.gravity_vector(q[i], p) / np.array([p.K1, p.K2]) + rng.uniform(-0.01, 0.01, 2)
    x[:, 6:8] = x[:, 2:4] + rng.uniform(-0.5, 0.5, (n, 2))
    return x


@pytest.mark.parametrize("links", ["point_mass", "rigid_body"])
def test_the_numeric_residual_is_zero_for_the_exact_model(links):
    p = fx.Params.paper(spring="per_degree", links=links)
    rng = np.random.default_rng(1)
    x, tau = _states(rng, 20, p), rng.uniform(-5, 5, (20, 2))
    phi = model.cancellation_residual(x, tau, C, p, p)
    scale = np.array([np.abs(model.linearization(xi, p)[1]).max() for xi in x])
    assert np.all(np.abs(phi).max(axis=1) <= 1e-12 * scale + 1e-9)


def test_the_residual_agrees_with_the_sliding_variable_differentiated_along_the_plant():
    """dŝ/dt − u_m by central differences of the generated ŝ, with the generated torque law."""
    m = fx.Params.paper(spring="per_degree")
    plant = fx.Params.paper(spring="per_degree", links="rigid_body").replace(m2=1.1 * m.m2, K1=0.9 * m.K1)
    rng = np.random.default_rng(2)
    for x in _states(rng, 6, m):
        r = rng.uniform(-1, 1, 12)             # q_r … q_r⁽⁵⁾: r[2k:2k+2] is the k-th derivative
        u_m = rng.uniform(-50, 50, 2)
        tau = model.equivalent_control(x, r[:10], C, u_m, m)
        delivered = tau * np.array([1.0, 1.5])
        xdot = fx.plant_rhs(x, delivered, plant)
        h = 1e-5
        s = [model.sliding_variable(x + k * h * xdot, r[:8] + k * h * r[2:10], C, m) for k in (-1, 1)]
        sdot = (s[1] - s[0]) / (2 * h)
        phi = model.cancellation_residual(x, tau, C, plant, m, delivered=delivered)
        np.testing.assert_allclose(sdot - u_m, phi, rtol=1e-6, atol=1e-6 * np.abs(sdot).max())


def test_case2_fault_perturbation_is_the_residual_of_the_faulted_drive():
    """The closed form −A(g − I)τ of Case 2's chapter against the general residual."""
    a = scenarios.AS_DESIGNED
    ref = scenarios.sine_reference()
    run = fx.simulate(a.plant(), a.istsmc(), ref, 1.0, x0=a.start(ref, 0))
    d = fault_perturbation(run, a.model(), "gain")
    phi = model.cancellation_residual(run.x, run.tau, a.istsmc().c, a.model(), a.model(),
                                      delivered=run.tau * np.array([1.0, FAULT_GAIN]))
    np.testing.assert_allclose(phi, d, rtol=1e-9, atol=1e-9 * np.abs(d).max())


@pytest.mark.parametrize("kw, msg", [
    ({"x": np.zeros(7)}, r"x: expected shape \(8,\) or \(N, 8\), got shape \(7,\)"),
    ({"tau": np.zeros(3)}, r"tau: expected shape \(2,\), got shape \(3,\)"),
    ({"delivered": np.zeros((2, 2))}, r"delivered: expected the shape of tau"),
    ({"tau": [np.nan, 0.0]}, "tau: expected finite numbers"),
    ({"c": [1.0, 2.0]}, "c:"),
])
def test_the_residual_refuses_bad_input_naming_the_argument(kw, msg):
    p = fx.Params.paper(spring="per_degree")
    args = {"x": np.zeros(8), "tau": np.zeros(2), "c": C, "plant": p, "model": p, **kw}
    with pytest.raises(ValueError, match=msg):
        model.cancellation_residual(**args)
