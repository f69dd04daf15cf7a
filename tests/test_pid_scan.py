"""PID readings of Table 2: the linearized sampled loop, its agreement with the
nonlinear loop, the PID's new options and their cache key."""
import itertools
import math

import numpy as np
import pytest

import flexexo as fx
from flexexo.analysis import pid_scan as ps
from flexexo.paper import TABLE2

Q20 = np.array([0.0, math.radians(20.0)])


def _stable_pid(plant):
    """A PID that the scan's machinery finds stable on the point-mass arm at (0, 20°).

    Motor-side (collocated) feedback with gravity compensation and a
    derivative gain some 300 times Table 2's kd1; no reading of Table 2 is
    stable, so the stable side of the agreement test needs its own gains.
    """
    return fx.PID([0.32, 2.7], [0.025, 4.1], [1.5, 0.14], Ts=0.01, feedback="motor",
                  model=plant, gravity=plant)


def _linear_vs_simulated(plant, pid, q_eq, n, rng, size=1e-7):
    """Simulate from a perturbed equilibrium and predict the same run with Φᵏ."""
    eq = ps.equilibrium(plant, pid, q_eq)
    assert np.all(eq.xc == 0.0)  # simulate() starts the integral at 0: no load left to it
    phi = ps.sampled_loop_matrix(plant, pid, q_eq)
    x0 = eq.x + size * rng.standard_normal(8)
    ref = fx.Reference(fx.Constant(eq.r[0]), fx.Constant(eq.r[1]))
    res = fx.simulate(plant, pid, ref, n * pid.Ts, x0=x0, substeps=5, compile=False)
    # The simulator starts the PID from its first measurement (no derivative kick).
    z = np.concatenate([x0 - eq.x, pid.initial_state(x0, eq.r) - eq.xc])
    pred = np.empty((n, 8))
    for k in range(n):
        pred[k] = z[:8]
        z = phi @ z
    return res, res.x - eq.x, pred[:len(res.x)], ps.spectral_radius(phi)


def _envelope_rate(dev):
    """Per-sample growth factor of the deviation's envelope over the second half."""
    nrm = np.linalg.norm(dev, axis=1)
    n, w = len(nrm), len(nrm) // 10
    return (nrm[n - w:].max() / nrm[n // 2 - w:n // 2].max()) ** (1.0 / (n - n // 2))


# (a) linear prediction against the nonlinear closed loop -----------------------

@pytest.mark.parametrize("which, n", [("stable", 1500), ("table2", 700)])
def test_linearization_predicts_simulation(which, n, rng):
    plant = fx.Params.paper()
    pid = _stable_pid(plant) if which == "stable" else fx.PID.paper(
        units="radian", feedback="motor", model=plant, gravity=plant)
    res, sim, pred, rho = _linear_vs_simulated(plant, pid, Q20, n, rng)
    assert res.ok and len(sim) == n
    assert (rho < 1.0) == (which == "stable")
    # the whole run follows Φᵏ z0 (to second-order terms in the perturbation)
    assert np.abs(sim - pred).max() < 5e-3 * np.abs(pred).max()
    # and its envelope grows or decays at the rate ρ of the dominant eigenvalue
    rate = _envelope_rate(sim)
    assert (rate < 1.0) == (rho < 1.0)
    assert abs(rate - rho) < 1e-3, (rate, rho)


def test_fast_instability_of_table2_degree_reading(rng):
    """The project's baseline reading: ρ far above 1, and the run leaves as predicted.

    Horizontal plane: the simulator starts the integral at zero, which is the
    equilibrium's only when no gravity load is left to the integrator.
    """
    plant = fx.Params.paper(links="rigid_body", plane="horizontal")
    pid = fx.PID.paper()
    res, sim, pred, rho = _linear_vs_simulated(plant, pid, np.zeros(2), 25, rng, size=1e-9)
    assert rho > 1.2
    np.testing.assert_allclose(sim, pred, atol=1e-6 * np.abs(pred).max())
    assert np.linalg.norm(sim[-1]) > 10 * np.linalg.norm(sim[0])


# (b) the Jacobian against central finite differences -----------------------------

@pytest.mark.parametrize("reading, scale", [
    (("degree", "joint", "none", "parallel", "vertical"), 1.0),
    (("radian", "motor", "point_mass", "ideal", "vertical"), -30.0),
    (("degree", "motor", "none", "parallel", "horizontal"), 30.0),
    (("radian", "joint", "point_mass", "ideal", "vertical"), -1.0),
])
def test_jacobian_matches_finite_differences(reading, scale):
    plant = fx.Params.paper(links="rigid_body", plane=reading[-1])
    pid = ps.pid_for_reading(*reading)
    eq = ps.equilibrium(plant, pid, Q20, gain_scale=scale)
    assert eq.residual < 1e-10
    F = ps.sample_map(pid)
    k, p = ps.gain_scaled_constants(pid, scale), plant.to_vector()
    h = 1e-6
    fd = np.empty((14, 14))
    for j in range(14):
        dz = np.zeros(14)
        dz[j] = h
        fd[:, j] = (np.array(F(eq.z + dz, eq.r, k, p)).ravel()
                    - np.array(F(eq.z - dz, eq.r, k, p)).ravel()) / (2 * h)
    jac = ps.sampled_loop_matrix(plant, pid, Q20, gain_scale=scale)
    np.testing.assert_allclose(jac, fd, atol=1e-6 * np.abs(jac).max(), rtol=1e-6)
    # the exact (matrix exponential) discretization agrees to Runge–Kutta's error
    exact = ps.sampled_loop_matrix(plant, pid, Q20, gain_scale=scale, method="exact")
    assert abs(ps.spectral_radius(exact) - ps.spectral_radius(jac)) < 1e-5 * ps.spectral_radius(jac)


# (c) defaults reproduce the parallel PID bit for bit -----------------------------

@pytest.mark.parametrize("Tf", [0.01, 0.0, 0.03])
def test_default_pid_is_hand_computed_parallel_pid(Tf, rng):
    kp, ki, kd, Ts = np.array([2.0, 3.0]), np.array([1.0, 0.5]), np.array([0.1, 0.2]), 0.01
    pid = fx.PID(kp, ki, kd, Ts=Ts, Tf=Tf)
    assert pid.constants().tolist() == [*kp, *ki, *kd, Ts]
    Y, R = rng.normal(size=(6, 8)), rng.normal(size=(6, 10))
    integ, dfilt, e_prev = np.zeros(2), np.zeros(2), R[0, 0:2] - Y[0, 0:2]
    for k in range(6):
        e = R[k, 0:2] - Y[k, 0:2]
        dfilt = (Tf * dfilt + (e - e_prev)) / (Tf + Ts)
        u = kp * e + ki * integ + kd * dfilt
        np.testing.assert_array_equal(pid.step(k * Ts, Y[k], R[k]), u)
        integ, e_prev = integ + Ts * e, e
        np.testing.assert_array_equal(pid.state, np.concatenate([integ, dfilt, e_prev]))


def test_paper_defaults_unchanged():
    deg = fx.PID.paper()
    s = 180 / math.pi
    for name in ("kp", "ki", "kd"):
        np.testing.assert_array_equal(getattr(deg, name), np.array(TABLE2["pid"][name]) * s)
    assert (deg.feedback, deg.form, deg.gravity, deg.model) == ("joint", "parallel", None, None)
    ideal = fx.PID.paper(form="ideal")  # ki = 1/Ti [1/s], kd = Td [s] carry no angle unit
    np.testing.assert_array_equal(ideal.kp, deg.kp)
    np.testing.assert_array_equal(ideal.ki, TABLE2["pid"]["ki"])
    np.testing.assert_array_equal(ideal.kd, TABLE2["pid"]["kd"])


def test_new_options_act_as_documented():
    p = fx.Params.paper()
    y, r = np.zeros(8), np.zeros(10)
    y[0:2], y[4:6], r[0:2] = [0.1, -0.2], [3.0, 1.0], [0.3, 0.1]
    G = fx.gravity_vector(y[0:2], p)
    theta_r = r[0:2] + fx.gravity_vector(r[0:2], p) / np.array([p.K1, p.K2])
    kp, ki, kd = np.array([2.0, 3.0]), np.array([4.0, 5.0]), np.array([0.5, 0.25])
    cases = {
        "gravity": (dict(gravity=p), kp * (r[0:2] - y[0:2]) + G),
        "motor": (dict(feedback="motor", model=p), kp * (theta_r - y[4:6])),
    }
    for name, (kw, want) in cases.items():
        np.testing.assert_allclose(fx.PID(kp, ki, kd, Ts=0.01, **kw).step(0.0, y, r), want,
                                   rtol=1e-13, err_msg=name)
    # second step: the integral enters as ki·I (parallel) or kp·ki·I (ideal)
    for form, factor in (("parallel", ki), ("ideal", kp * ki)):
        pid = fx.PID(kp, ki, 0.0, Ts=0.01, form=form)
        pid.step(0.0, y, r)
        e = r[0:2] - y[0:2]
        np.testing.assert_allclose(pid.step(0.01, y, r), kp * e + factor * 0.01 * e, rtol=1e-13)


# (d) the cache key follows every option ------------------------------------------

def test_structure_differs_for_every_option():
    p, h = fx.Params.paper(), fx.Params.paper(plane="horizontal")
    keys = set()
    for fb, grav, form in itertools.product(("joint", "motor"), (None, p), ("parallel", "ideal")):
        pid = fx.PID(1.0, 1.0, 0.1, Ts=0.01, feedback=fb, gravity=grav, form=form,
                     model=p if fb == "motor" else None)
        keys.add(pid.structure())
        assert pid.settings()["feedback"] == fb and pid.settings()["form"] == form
    assert len(keys) == 8
    # A model's values are inputs of the law (like the sliding-mode controllers' model):
    # same graph, different constants, and the simulator must not reuse stale numbers.
    a = fx.PID(1.0, 1.0, 0.1, Ts=0.01, gravity=p, feedback="motor", model=p)
    b = fx.PID(1.0, 1.0, 0.1, Ts=0.01, gravity=h, feedback="motor", model=h)
    assert a.structure() == b.structure() and a.settings() != b.settings()
    assert not np.array_equal(a.constants(), b.constants())
    ref = fx.Reference(fx.Constant(0.0), fx.Constant(0.1))
    x0 = fx.rest_state([0.0, 0.0], p)
    ta = fx.simulate(p, a, ref, 0.03, x0=x0, compile=False).tau
    tb = fx.simulate(p, b, ref, 0.03, x0=x0, compile=False).tau
    assert np.abs(ta - tb).min() > 1.0


# (e) bad option values -----------------------------------------------------------

@pytest.mark.parametrize("kw, msg", [
    ({"feedback": "link"}, r"feedback: expected one of \['joint', 'motor'\], got 'link'"),
    ({"form": "series"}, r"form: expected one of \['ideal', 'parallel'\], got 'series'"),
    ({"gravity": "point_mass"}, "gravity: expected a flexexo.Params or None, got str"),
    ({"feedback": "motor"}, "model: expected a flexexo.Params with feedback='motor', got NoneType"),
    ({"model": fx.Params.paper()}, "model: expected None with feedback='joint'"),
])
def test_bad_pid_options(kw, msg):
    with pytest.raises(ValueError, match=msg):
        fx.PID(1.0, 1.0, 0.1, Ts=0.01, **kw)
    with pytest.raises(ValueError, match=msg):
        fx.PID.paper(**kw)


@pytest.mark.parametrize("call, msg", [
    (lambda: ps.scan(sign=[2.0]), "sign: expected 1 or -1, got 2.0"),
    (lambda: ps.scan(form=["series"]), "form: expected one of"),
    (lambda: ps.scan(gear=[]), "gear: expected at least one value"),
    (lambda: ps.scan(plant_links="beam"), "plant_links: expected one of"),
    (lambda: ps.sampled_loop_matrix(fx.Params.paper(), fx.PID.paper(), [0, 0], method="euler"),
     "method: expected one of"),
    (lambda: ps.sampled_loop_matrix(fx.Params.paper(), fx.PID.paper(), [0, 0], substeps=0),
     "substeps: expected a positive integer"),
    (lambda: ps.equilibrium(fx.Params.paper(), fx.PID(1.0, 0.0, 0.0, Ts=0.01), [0, 0]),
     "pid: expected an integral gain that can hold the load"),
    (lambda: ps.spectral_radius(np.ones((2, 3))), r"matrix: expected a finite square matrix"),
])
def test_bad_scan_arguments(call, msg):
    with pytest.raises(ValueError, match=msg):
        call()


# the scan itself -----------------------------------------------------------------

def test_scan_covers_the_full_product():
    rows = ps.scan()
    readings = {(r.units, r.feedback, r.gravity, r.form, r.gear, r.sign, r.plane) for r in rows}
    assert len(readings) == 2 ** 7 and len(rows) == 2 ** 8
    assert {r.q_eq_deg for r in rows} == {(0.0, 0.0), (0.0, 20.0)}
    assert all(r.stable == (r.rho < 1.0) for r in rows)
    table = ps.as_table(rows)
    assert set(table[0]) >= {"units", "feedback", "gravity", "form", "gear", "sign", "plane",
                             "q_eq_deg", "rho", "stable"}
    # The result the book reports: no reading of Table 2's PID is stable.
    assert not any(r.stable for r in rows)


def test_the_sample_map_takes_its_sample_time_from_the_constants():
    """The law reads Ts from the last constant; so does the map's integration, so a map
    given another PID's constants runs that PID's loop, not a mix of two sample times."""
    pa, pb = fx.PID.paper(Ts=0.01), fx.PID.paper(Ts=0.005)
    z = np.concatenate([[0.1, -0.2, 0.3, 0.1], np.zeros(4), np.zeros(6)])
    r, pv = np.zeros(10), fx.Params.paper().to_vector()
    got = np.array(ps.sample_map(pa)(z, r, pb.constants(), pv))
    want = np.array(ps.sample_map(pb)(z, r, pb.constants(), pv))
    assert np.array_equal(got, want)
