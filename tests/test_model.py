"""Numeric model: Table 1, physics, and bad input."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import flexexo
from flexexo.paper import TABLE1

ENERGY_RTOL = 1e-8

#: Table 1 of Zhang, Zhang and Sun, "An Improved Super-Twisting Sliding Mode for Flexible
#: Upper-Limb Exoskeleton", Actuators 2023, 12(1), 32, typed here from the paper, independently
#: of flexexo.model.params.TABLE1, in SI units: spring rate (printed "2 N.m", read as N·m/rad),
#: motor inertias J [kg·m²], joint masses m [kg], lengths l [m], joint moments of inertia
#: [kg·m²] and the sampling time [s].
PAPER_TABLE1 = {"spring_rate": 2, "J1": 1.42e-2, "J2": 1.08e-2, "m1": 1.8, "m2": 1.1,
                "l1": 0.35, "l2": 0.23, "I1_joint": 0.11, "I2_joint": 0.016, "Ts": 0.01}


def test_paper_params_follow_table1(paper_params):
    """Params.paper() carries the paper's printed Table 1 (not just flexexo's copy of it):
    a mistyped entry in flexexo's table fails here."""
    p, t = paper_params, PAPER_TABLE1
    assert (p.m1, p.m2, p.l1, p.l2, p.J1, p.J2) == (t["m1"], t["m2"], t["l1"], t["l2"],
                                                  t["J1"], t["J2"])
    assert p.K1 == p.K2 == t["spring_rate"]
    assert (p.lc1, p.lc2, p.I1, p.I2) == (p.l1, p.l2, 0.0, 0.0)  # the printed point-mass model
    # flexexo's copy of the table, entry by entry, and the sampling time the controllers use
    for key in ("spring_rate", "J1", "J2", "m1", "m2", "l1", "l2", "Ts"):
        assert TABLE1[key] == t[key], key
    assert (TABLE1["I1_table"], TABLE1["I2_table"]) == (t["I1_joint"], t["I2_joint"])
    assert flexexo.ISTSMC.paper(p).Ts == flexexo.STSMC.paper(p).Ts == t["Ts"]
    assert flexexo.PID.paper().Ts == t["Ts"]


def test_rigid_body_variant_reproduces_table_inertias():
    """The rigid-body reading: Table 1's inertias are about the joint axis, the centre of
    mass at mid-link, so by the parallel-axis theorem, worked by hand,
    I1 = 0.11 − 1.8·0.175² = 0.11 − 0.055125 = 0.054875 kg·m² and
    I2 = 0.016 − 1.1·0.115² = 0.016 − 0.0145475 = 0.0014525 kg·m²."""
    p = flexexo.Params.paper(links="rigid_body")
    assert (p.lc1, p.lc2) == pytest.approx((0.175, 0.115), rel=1e-15)
    assert p.I1 == pytest.approx(0.054875, rel=1e-12)
    assert p.I2 == pytest.approx(0.0014525, rel=1e-12)
    # and back to the printed joint inertias
    assert p.I1 + p.m1 * p.lc1 ** 2 == pytest.approx(PAPER_TABLE1["I1_joint"], rel=1e-14)
    assert p.I2 + p.m2 * p.lc2 ** 2 == pytest.approx(PAPER_TABLE1["I2_joint"], rel=1e-14)


def test_params_vector_round_trip(paper_params):
    assert flexexo.Params.from_vector(paper_params.to_vector()) == paper_params


def test_mass_matrix_positive_definite(rng, paper_params):
    for q in rng.uniform(-np.pi, np.pi, (50, 2)):
        M = flexexo.mass_matrix(q, paper_params)
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-15)
        assert np.linalg.eigvalsh(M).min() > 0


def test_static_equilibrium_balances_gravity(paper_params):
    q = np.array([0.2, -0.4])
    G = flexexo.gravity_vector(q, paper_params)
    K = np.array([paper_params.K1, paper_params.K2])
    theta = q + G / K
    x = np.concatenate([q, [0, 0], theta, [0, 0]])
    np.testing.assert_allclose(flexexo.plant_rhs(x, K * (theta - q), paper_params), 0, atol=1e-12)


@pytest.mark.parametrize("links", ["point_mass", "rigid_body"])
@pytest.mark.parametrize("q", [(0.0, 0.0), (0.3, 0.7)])
def test_external_torques_accelerate_the_arm_at_rest_by_the_inverse_mass_matrix(links, q):
    """At rest in the horizontal plane with the springs relaxed (θ = q), only w acts:
    q̈ = M(q)⁻¹ (w1, w2) and θ̈ = J⁻¹ (w3, w4), M written out by hand for two links with
    centres of mass at lc1, lc2 and inertias I1, I2 about them."""
    p = flexexo.Params.paper(links=links, plane="horizontal")
    assert p.g == 0.0
    c2 = np.cos(q[1])
    m11 = p.I1 + p.I2 + p.m1 * p.lc1**2 + p.m2 * (p.l1**2 + p.lc2**2 + 2 * p.l1 * p.lc2 * c2)
    m12 = p.I2 + p.m2 * (p.lc2**2 + p.l1 * p.lc2 * c2)
    m22 = p.I2 + p.m2 * p.lc2**2
    det = m11 * m22 - m12**2
    x = np.array([q[0], q[1], 0.0, 0.0, q[0], q[1], 0.0, 0.0])
    for w1, w2 in ((1.0, 0.0), (0.0, 1.0), (0.7, -1.3)):
        f = flexexo.plant_rhs(x, [0.0, 0.0], p, w=(w1, w2, 0.0, 0.0))
        ddq = np.array([m22 * w1 - m12 * w2, m11 * w2 - m12 * w1]) / det
        np.testing.assert_allclose(f[2:4], ddq, rtol=1e-12)
        np.testing.assert_array_equal(f[[0, 1, 4, 5]], 0.0)   # at rest
        np.testing.assert_allclose(f[6:8], 0.0, atol=1e-15)   # the motors feel nothing
    f = flexexo.plant_rhs(x, [0.0, 0.0], p, w=(0.0, 0.0, 0.5, -0.2))
    np.testing.assert_allclose(f[6:8], [0.5 / p.J1, -0.2 / p.J2], rtol=1e-12)
    np.testing.assert_allclose(f[2:4], 0.0, atol=1e-15)


@pytest.mark.parametrize("links", ["point_mass", "rigid_body"])
def test_energy_conserved_without_damping(links):
    p = flexexo.Params.paper(links=links).replace(B1=0.0, B2=0.0)
    x0 = np.array([0.3, -0.5, 0.5, -1.0, 0.6, -0.2, 0.0, 1.0])
    E0 = flexexo.energy(x0, p)
    sol = solve_ivp(lambda t, x: flexexo.plant_rhs(x, [0.0, 0.0], p), (0, 5), x0,
                    method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True)
    E = np.array([flexexo.energy(x, p) for x in sol.sol(np.linspace(0, 5, 201)).T])
    drift = np.max(np.abs(E - E0)) / abs(E0)
    assert drift < ENERGY_RTOL, f"relative energy drift {drift:.2e}"
    assert np.ptp(sol.y[0]) > 0.1  # the arm really moved


def test_energy_dissipated_with_damping():
    p = flexexo.Params.paper()
    x0 = np.array([0.3, -0.5, 0.5, -1.0, 0.6, -0.2, 0.0, 1.0])
    sol = solve_ivp(lambda t, x: flexexo.plant_rhs(x, [0.0, 0.0], p), (0, 2), x0,
                    method="DOP853", rtol=1e-10, atol=1e-12)
    E = [flexexo.energy(x, p) for x in sol.y.T]
    assert np.all(np.diff(E) <= 1e-9)


@pytest.mark.parametrize("field", ["m1", "m2", "l1", "l2", "J1", "J2", "K1", "K2", "lc1"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_nonpositive_physical_constants_rejected(paper_params, field, value):
    with pytest.raises(ValueError, match=f"Params.{field}: expected a positive number, got {value}"):
        paper_params.replace(**{field: value})


@pytest.mark.parametrize("field", ["I1", "B2", "g"])
def test_negative_optional_constants_rejected(paper_params, field):
    with pytest.raises(ValueError, match=f"Params.{field}: expected a non-negative number"):
        paper_params.replace(**{field: -0.1})


def test_nonfinite_param_rejected(paper_params):
    with pytest.raises(ValueError, match="Params.m1: expected a finite number, got nan"):
        paper_params.replace(m1=float("nan"))


def test_unknown_param_rejected(paper_params):
    with pytest.raises(ValueError, match=r"unknown field\(s\) \['mass'\]"):
        paper_params.replace(mass=1.0)


def test_bad_paper_option():
    with pytest.raises(ValueError, match=r"plane: expected one of \['horizontal', 'vertical'\], got 'tilted'"):
        flexexo.Params.paper(plane="tilted")


def test_wrong_shapes_rejected(paper_params):
    with pytest.raises(ValueError, match=r"x: expected shape \(8,\), got shape \(7,\)"):
        flexexo.plant_rhs(np.zeros(7), [0, 0], paper_params)
    with pytest.raises(ValueError, match=r"tau: expected shape \(2,\), got shape \(2, 1\)"):
        flexexo.plant_rhs(np.zeros(8), [[0], [0]], paper_params)
    with pytest.raises(ValueError, match=r"q: expected shape \(2,\), got shape \(3,\)"):
        flexexo.mass_matrix([0, 0, 0], paper_params)


def test_nonfinite_input_rejected(paper_params):
    with pytest.raises(ValueError, match=r"dq: expected finite values, got \[inf, 0.0\]"):
        flexexo.coriolis_matrix([0, 0], [np.inf, 0], paper_params)


def test_params_type_checked():
    with pytest.raises(ValueError, match="p: expected a flexexo.Params, got dict"):
        flexexo.gravity_vector([0, 0], {"m1": 1})


def test_jacobians_match_finite_differences(paper_params, rng):
    x = rng.normal(0, 0.5, 8)
    tau = rng.normal(0, 1.0, 2)
    A, B = flexexo.model.dynamics.jacobians(x, tau, paper_params)
    h = 1e-6
    for j in range(8):
        e = np.zeros(8)
        e[j] = h
        fd = (flexexo.plant_rhs(x + e, tau, paper_params) - flexexo.plant_rhs(x - e, tau, paper_params)) / (2 * h)
        np.testing.assert_allclose(A[:, j], fd, rtol=1e-6, atol=1e-6)
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        fd = (flexexo.plant_rhs(x, tau + e, paper_params) - flexexo.plant_rhs(x, tau - e, paper_params)) / (2 * h)
        np.testing.assert_allclose(B[:, j], fd, rtol=1e-6, atol=1e-8)


def test_state_space_in_python_control(paper_params):
    """At rest at q = 0 the horizontal arm's linearization is a python-control system whose
    poles are those of A; the undamped spring-link modes sit near the imaginary axis."""
    control = pytest.importorskip("control")
    p = paper_params.replace(g=0.0)
    x0 = flexexo.rest_state([0.0, 0.0], p)
    sys = flexexo.model.dynamics.state_space(x0, [0.0, 0.0], p)
    assert isinstance(sys, control.StateSpace)
    assert sys.input_labels == ["tau1", "tau2"] and sys.output_labels == ["q1", "q2"]
    A, _ = flexexo.model.dynamics.jacobians(x0, [0.0, 0.0], p)
    np.testing.assert_allclose(np.sort_complex(sys.poles()), np.sort_complex(np.linalg.eigvals(A)))
    assert np.all(sys.poles().real <= 1e-9)  # a passive arm: no unstable pole


def test_every_parameter_is_described_with_its_unit_and_source():
    import dataclasses

    from flexexo.model.params import PARAM_INFO, PARAM_NAMES, Params
    assert tuple(PARAM_INFO) == PARAM_NAMES == tuple(f.name for f in dataclasses.fields(Params))
    assert all(len(v) == 3 and all(isinstance(x, str) and x for x in v) for v in PARAM_INFO.values())
