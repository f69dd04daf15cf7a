"""Simulator: integration accuracy, both paths, reproducibility, failure reporting."""
import math

import numpy as np
import pytest

import flexexo as fx
from flexexo.paper import surface_gains
from flexexo.sim.sample_graph import DEFAULT_SUBSTEPS, integrate_zoh

#: Halving the Runge–Kutta step must change the state by less than this [rad, rad/s].
INTEGRATION_TOL = 1e-8
#: Compiled and Python loops run the same law; they must agree to round-off.
PATH_TOL = 1e-9

C = surface_gains("triple_pole")


@pytest.fixture
def sine():
    return fx.Reference(fx.Sine(math.radians(-15), 0.5), fx.Sine(math.radians(20), 0.5))


@pytest.fixture
def istsmc(paper_params):
    return fx.ISTSMC(C, 40, 200, -0.3, 0.01, paper_params)


def _torques(paper_params, istsmc, sine, **kw):
    return fx.simulate(paper_params, istsmc, sine, 5.0, **kw)


@pytest.mark.parametrize("friction, key", [(None, "smooth"),
                                           (fx.Friction(Fc=0.05, Fs=0.08, vs=0.1, Fv=0.01), "friction")])
def test_halving_inner_step_changes_little(paper_params, istsmc, sine, friction, key):
    res = _torques(paper_params, istsmc, sine, friction=friction)
    n = DEFAULT_SUBSTEPS[key]
    a = integrate_zoh(paper_params, res.x[0], res.tau_applied, 0.01, n, friction)
    b = integrate_zoh(paper_params, res.x[0], res.tau_applied, 0.01, 2 * n, friction)
    diff = np.abs(a - b).max()
    assert diff < INTEGRATION_TOL, f"halving the step from Ts/{n} changed the state by {diff:.2e}"
    # and the replay reproduces the closed-loop states themselves
    np.testing.assert_allclose(a[:-1], res.x, rtol=0, atol=1e-12)


def test_rk4_is_fourth_order(paper_params, istsmc, sine):
    res = _torques(paper_params, istsmc, sine)
    x = [integrate_zoh(paper_params, res.x[0], res.tau_applied[:200], 0.01, n)[-1] for n in (2, 4, 8)]
    ratio = np.abs(x[0] - x[1]).max() / np.abs(x[1] - x[2]).max()
    assert 12 < ratio < 20  # 2⁴ = 16


def test_compiled_and_python_paths_agree(paper_params, istsmc, sine):
    kw = dict(sensor=fx.Sensor(counts_per_rev=(4096, 4096, 2000 * 30, 2000 * 30),
                               noise_std=1e-4, velocity="difference", seed=7),
              friction=fx.Friction(Fc=0.05, Fs=0.08, vs=0.1, Fv=0.01),
              disturbances=[fx.ActuatorFault(0.5, (1.0, 1.5)),
                            fx.ExternalTorque(0.2, 0.4, (0.1, -0.1, 0.0, 0.05))],
              tau_max=20.0)
    a = fx.simulate(paper_params, istsmc, sine, 1.0, method="compiled", **kw)
    b = fx.simulate(paper_params, istsmc, sine, 1.0, method="python", **kw)
    c = fx.simulate(paper_params, istsmc, sine, 1.0, method="compiled", compile=False, **kw)
    for other in (b, c):
        for name in ("x", "y", "tau", "tau_applied", "diag"):
            diff = np.abs(getattr(a, name) - getattr(other, name)).max()
            assert diff < PATH_TOL, f"{name}: paths differ by {diff:.2e}"


def _eq3(p, x, tau, w):
    """Eq. (3) written here from M, C, G: M q̈ + C q̇ + G = K(θ − q) + w_q,
    J θ̈ + B θ̇ + K(θ − q) = τ + w_m (not through plant_rhs)."""
    q, dq, th, dth = x[0:2], x[2:4], x[4:6], x[6:8]
    K, J, B = np.diag([p.K1, p.K2]), np.diag([p.J1, p.J2]), np.diag([p.B1, p.B2])
    spring = K @ (th - q)
    ddq = np.linalg.solve(fx.mass_matrix(q, p),
                          spring - fx.coriolis_matrix(q, dq, p) @ dq - fx.gravity_vector(q, p) + w[0:2])
    ddth = np.linalg.solve(J, tau + w[2:4] - B @ dth - spring)
    return np.concatenate([dq, ddq, dth, ddth])


@pytest.mark.parametrize("method", ["compiled", "python"])
def test_each_sample_matches_an_independent_integration(paper_params, istsmc, sine, method):
    """From each recorded state, the held torque and the external torque of that sample
    integrated by scipy's DOP853 at rtol = atol = 1e-12 on Eq. (3) written in the test give
    the next recorded state, to 1e-8 (RK4 at Ts/5 is measured within 1.5e-9): the loop's
    Runge–Kutta steps and its coupling of τ and w into the plant are checked against another
    integrator and another right-hand side."""
    from scipy.integrate import solve_ivp

    p = paper_params.replace(B1=0.02, B2=0.01)  # motor damping acts too
    w_on = np.array([0.3, -0.2, 0.1, 0.05])
    res = fx.simulate(p, istsmc, sine, 0.6, method=method,
                      disturbances=[fx.ExternalTorque(0.205, 0.405, tuple(w_on))])
    assert res.ok
    worst = 0.0
    for k in range(len(res.t) - 1):
        w = w_on if 0.205 <= res.t[k] < 0.405 else np.zeros(4)
        tau = res.tau_applied[k]
        sol = solve_ivp(lambda _, x: _eq3(p, x, tau, w), (0.0, 0.01), res.x[k], method="DOP853",
                        rtol=1e-12, atol=1e-12)
        worst = max(worst, float(np.max(np.abs(sol.y[:, -1] - res.x[k + 1]))))
    assert worst < 1e-8, f"a sample differs from the independent integration by {worst:.2e}"


def test_pid_paths_agree(paper_params, sine):
    """Compiled and Python loops run the same PID law: on a loop that stays stable for the
    whole 5-s horizon (500 samples), every recorded array agrees to round-off.

    Table 2's PID diverges on this arm after 32 samples, too few to compare the paths on;
    small gains on the horizontal arm give a stable sampled loop instead (spectral radius
    of its linearization < 1, checked here), which tracks the sines to within about 6°.
    """
    from flexexo.analysis import pid_scan

    p = paper_params.replace(g=0.0)
    pid = fx.PID(kp=1.0, ki=0.01, kd=0.02, Ts=0.01)
    rho = pid_scan.spectral_radius(pid_scan.sampled_loop_matrix(p, pid, [0.0, 0.0]))
    assert rho < 1, f"the chosen PID loop is not stable: spectral radius {rho:.6f}"
    a = fx.simulate(p, pid, sine, 5.0)
    b = fx.simulate(p, pid, sine, 5.0, method="python")
    assert a.status == b.status == "ok"
    assert a.t.size == b.t.size == 500
    assert np.degrees(np.abs(a.error)).max() < 10.0  # measured 6.1°: it runs stably throughout
    for name in ("x", "y", "tau", "tau_applied", "diag"):
        diff = np.abs(getattr(a, name) - getattr(b, name)).max()
        assert diff < PATH_TOL, f"{name}: paths differ by {diff:.2e}"
    # Table 2's gains: both paths stop at the same sample and agree up to it.
    c = fx.simulate(p, fx.PID.paper(), sine, 0.5)
    d = fx.simulate(p, fx.PID.paper(), sine, 0.5, method="python")
    assert c.status == d.status == "diverged" and c.t.size == d.t.size
    assert np.abs(c.x - d.x).max() < PATH_TOL


def test_seeded_runs_are_reproducible(paper_params, istsmc, sine):
    sensor = fx.Sensor(noise_std=1e-3, velocity="difference", seed=3)
    a = fx.simulate(paper_params, istsmc, sine, 2.0, sensor=sensor)
    b = fx.simulate(paper_params, istsmc, sine, 2.0, sensor=sensor)
    c = fx.simulate(paper_params, istsmc, sine, 2.0,
                    sensor=fx.Sensor(noise_std=1e-3, velocity="difference", seed=4))
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.tau, b.tau)
    assert not np.array_equal(a.tau, c.tau)


def test_quantization_is_applied(paper_params, istsmc, sine):
    res = fx.simulate(paper_params, istsmc, sine, 1.0, sensor=fx.Sensor(counts_per_rev=(360,) * 4))
    step = 2 * math.pi / 360
    q = res.y[:, [0, 1, 4, 5]] / step
    np.testing.assert_allclose(q, np.round(q), atol=1e-9)


def test_actuator_fault_scales_torque(paper_params, istsmc, sine):
    res = fx.simulate(paper_params, istsmc, sine, 1.0, disturbances=[fx.ActuatorFault(0.5, (1.0, 1.5))])
    after = res.t >= 0.5
    np.testing.assert_allclose(res.tau_applied[after, 1], 1.5 * res.tau[after, 1], rtol=1e-15)
    np.testing.assert_array_equal(res.tau_applied[~after], res.tau[~after])


def test_divergence_is_reported_with_time(paper_params, sine):
    # loss=None: the numerical bounds alone (the loss criterion would stop the run earlier)
    ctrl = fx.ISTSMC(surface_gains("literal"), 40, 200, -0.3, 0.01, paper_params)
    res = fx.simulate(paper_params, ctrl, sine, 20.0, loss=None)
    assert res.status == "diverged"
    # The message names the first sample outside the bounds: the one right after the last
    # recorded sample, t = len(t)·Ts (the same product as np.arange(n) * Ts in the simulator).
    # A message without the time, or with the last sample inside the bounds, fails here.
    t_bad = res.t.size * 0.01
    assert res.message.startswith(f"diverged at t = {t_bad:.4g} s:"), res.message
    assert "|angle| <= 50.0 rad, |rate| <= 500.0 rad/s" in res.message
    assert 0 < res.t[-1] < 20.0
    for name in ("x", "y", "tau", "diag"):
        assert np.all(np.isfinite(getattr(res, name)))
    assert np.all(np.abs(res.x[:, [0, 1, 4, 5]]) <= 50.0)


def test_python_path_stops_at_divergence(paper_params, sine):
    ctrl = fx.ISTSMC(surface_gains("literal"), 40, 200, -0.3, 0.01, paper_params)
    a = fx.simulate(paper_params, ctrl, sine, 20.0, loss=None)
    b = fx.simulate(paper_params, ctrl, sine, 20.0, method="python", loss=None)
    assert a.status == b.status == "diverged"
    assert a.t[-1] == b.t[-1]


def test_save_load_round_trip(tmp_path, paper_params, istsmc, sine):
    res = fx.simulate(paper_params, istsmc, sine, 1.0, sensor=fx.Sensor(noise_std=1e-4, seed=1))
    path = res.save(tmp_path / "run.npz")
    back = fx.load_result(path)
    for name in ("t", "x", "y", "tau", "tau_applied", "ref", "diag"):
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name))
    assert back.meta == res.meta and back.status == res.status and back.message == res.message
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"]


def test_save_rejects_other_suffix(tmp_path, paper_params, istsmc, sine):
    res = fx.simulate(paper_params, istsmc, sine, 0.1)
    with pytest.raises(ValueError, match="path: expected a file name ending in .npz"):
        res.save(tmp_path / "run.csv")
    assert list(tmp_path.iterdir()) == []


def test_batch_equals_single_runs(paper_params, istsmc, sine, rng):
    plants = [paper_params.replace(m2=paper_params.m2 * f) for f in rng.uniform(0.9, 1.1, 5)]
    batch = fx.simulate_batch(plants, istsmc, sine, 2.0, workers=2)
    for plant, res in zip(plants, batch):
        single = fx.simulate(plant, istsmc, sine, 2.0)
        np.testing.assert_array_equal(res.x, single.x)


@pytest.mark.parametrize("kw, msg", [
    ({"T": 0.005}, "T: expected a horizon of at least one sample time"),
    ({"T": -1.0}, "T: expected a positive number"),
    ({"x0": np.zeros(7)}, r"x0: expected shape \(8,\), got shape \(7,\)"),
    ({"substeps": 0}, "substeps: expected a positive integer"),
    ({"substeps": True}, "substeps: expected a positive integer, got True"),
    ({"compile": "no"}, "compile: expected a bool, got 'no'"),
    ({"compile": None}, "compile: expected a bool, got None"),
    ({"method": "euler"}, r"method: expected one of \['compiled', 'python'\]"),
    ({"tau_max": -1.0}, "tau_max: expected positive limits"),
])
def test_bad_simulate_arguments(paper_params, istsmc, sine, kw, msg):
    args = {"T": 1.0, **kw}
    T = args.pop("T")
    with pytest.raises(ValueError, match=msg):
        fx.simulate(paper_params, istsmc, sine, T, **args)


def test_bad_sensor_and_friction():
    with pytest.raises(ValueError, match="counts_per_rev: expected 4 positive counts"):
        fx.Sensor(counts_per_rev=(0, 1, 1, 1))
    with pytest.raises(ValueError, match=r"velocity: expected one of \['difference', 'exact'\]"):
        fx.Sensor(velocity="kalman")
    with pytest.raises(ValueError, match="Fs: expected Fs >= Fc"):
        fx.Friction(Fc=0.1, Fs=0.05)


@pytest.mark.parametrize("plants, kw, msg", [
    (None, {}, r"^plants: expected a sequence of flexexo.Params, got NoneType$"),
    ("paper", {}, r"^plants: expected a sequence of flexexo.Params, got Params$"),
    ([1.0, "paper"], {}, r"^plants: expected a sequence of flexexo.Params, got float at index 0$"),
    (["paper", None], {}, r"^plants: expected a sequence of flexexo.Params, got NoneType at index 1$"),
    (["paper"], {"compile": "no"}, "^compile: expected a bool, got 'no'"),
    (["paper"], {"compile": None}, "^compile: expected a bool, got None"),
    (["paper"], {"substeps": True}, "^substeps: expected a positive integer, got True"),
    (["paper"], {"scheduler": ""}, "^scheduler: expected a Dask scheduler address"),
    (["paper"], {"workers": 0}, "^workers: expected a positive integer, got 0"),
])
def test_bad_batch_arguments(paper_params, istsmc, sine, plants, kw, msg):
    if plants == "paper":
        plants = paper_params
    elif plants is not None:
        plants = [paper_params if pl == "paper" else pl for pl in plants]
    with pytest.raises(ValueError, match=msg):
        fx.simulate_batch(plants, istsmc, sine, 0.1, workers=kw.pop("workers", 1), **kw)


def test_batch_rejects_unknown_keyword(paper_params, istsmc, sine):
    with pytest.raises(ValueError, match=r"unknown keyword\(s\) \['frcition'\]"):
        fx.simulate_batch([paper_params], istsmc, sine, 1.0, frcition=None)


def test_rest_state_is_equilibrium(paper_params):
    x = fx.rest_state([0.3, -0.2], paper_params)
    G = fx.gravity_vector([0.3, -0.2], paper_params)
    np.testing.assert_allclose(fx.plant_rhs(x, G, paper_params), 0, atol=1e-12)


def test_a_step_at_zero_is_a_step(paper_params):
    """By default a run starts at rest at q_r(0⁻): a step at t0 = 0 is applied, not skipped."""
    step = fx.Reference(fx.Constant(0.0), fx.Step(math.radians(20.0), t0=0.0))
    res = fx.simulate(paper_params, fx.ISTSMC(C, 40, 200, -0.3, 0.01, paper_params), step, 0.5)
    assert res.q[0, 1] == 0.0 and res.x[0, 3] == 0.0
    assert res.q_ref[0, 1] == pytest.approx(math.radians(20.0))
    assert res.error[0, 1] == pytest.approx(math.radians(20.0))


def test_left_limit_of_references():
    s = fx.Step(1.0, t0=0.0)
    assert s.derivatives(0.0)[0] == 1.0 and s.before(0.0)[0] == 0.0
    assert s.before(0.5)[0] == 1.0
    smooth = fx.Step(1.0, t0=0.0, rise=0.2)
    np.testing.assert_array_equal(smooth.before(0.1), smooth.derivatives(0.1))
    sine = fx.Sine(0.3, 0.5, phase=0.2)
    np.testing.assert_array_equal(sine.before(1.0), sine.derivatives(1.0))
    r = fx.Reference(fx.Sine(0.3, 0.5), s)
    assert r.before(0.0).shape == (10,) and r.before(0.0)[1] == 0.0 and r.at(0.0)[1] == 1.0


def test_result_columns_csv_and_pandas(paper_params, tmp_path):
    """Labelled columns carry every recorded array once; CSV round-trips them exactly."""
    ref = fx.Reference(fx.Sine(0.2, 0.5), fx.Constant(0.1))
    res = fx.simulate(paper_params, fx.ISTSMC(C, 40, 200, -0.3, 0.01, paper_params), ref, 0.5)
    cols = res.columns()
    assert len(cols) == 8 + 8 + 2 + 2 + 10 + 4
    np.testing.assert_array_equal(cols["theta2 [rad]"], res.x[:, 5])
    np.testing.assert_array_equal(cols["qr2_d4 [rad/s⁴]"], res.ref[:, 9])
    np.testing.assert_array_equal(cols["diag_s1 [rad/s³]"], res.s[:, 0])
    path = res.to_csv(tmp_path / "run.csv")
    header = path.read_text().splitlines()[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert header[0] == "t [s]" and header[1:] == list(cols)
    np.testing.assert_array_equal(data[:, 0], res.t)
    np.testing.assert_array_equal(data[:, 1:], np.column_stack(list(cols.values())))
    with pytest.raises(ValueError, match=r"path: expected a file name ending in \.csv"):
        res.to_csv(tmp_path / "run.txt")
    pd = pytest.importorskip("pandas")
    df = res.to_pandas()
    assert df.index.name == "t [s]" and list(df.columns) == list(cols)
    assert df.attrs["status"] == "ok"
    np.testing.assert_array_equal(df["q1 [rad]"].to_numpy(), res.q[:, 0])


def test_a_run_the_memory_check_admits_completes_under_an_address_space_limit():
    """Near the limit of RLIMIT_AS: the longest run the check admits completes, a longer one is
    refused up front (the check once assumed 280 bytes per sample, the peak is about 365)."""
    import subprocess
    import sys
    import textwrap

    code = textwrap.dedent('''
        import resource
        import flexexo as fx
        from flexexo.sim import _runs as S
        p = fx.Params.paper()
        c = fx.ISTSMC.paper(model=p)
        ref = fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5))
        fx.simulate(p, c, ref, 1.0)  # everything imported and built before the limit
        with open("/proc/self/statm") as f:
            used = int(f.read().split()[0]) * resource.getpagesize()
        resource.setrlimit(resource.RLIMIT_AS, (used + 2**30, resource.RLIM_INFINITY))
        n = int(0.8 * S._available_memory() / S._PEAK_BYTES_PER_RECORD)  # the check's edge
        r = fx.simulate(p, c, ref, 0.99 * n * 0.01, loss=None)
        print("completed", r.status, len(r.t))
        try:
            fx.simulate(p, c, ref, 1.05 * n * 0.01, loss=None)
        except ValueError as exc:
            print("refused", str(exc).split(";")[0])
    ''')
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.splitlines()
    assert lines[0].startswith("completed ok ")
    assert lines[1] == "refused T: expected a run whose records fit in memory"


def test_stopped_at_is_the_time_the_message_names(paper_params, sine):
    import re

    ctrl = fx.ISTSMC(surface_gains("literal"), 40, 200, -0.3, 0.01, paper_params)
    for kw in ({}, {"loss": None}, {"loss": None, "record_every": 4}):
        r = fx.simulate(paper_params, ctrl, sine, 20.0, **kw)
        assert not r.ok
        named = float(re.search(r"at t = ([0-9.e+-]+) s", r.message).group(1))
        assert r.stopped_at == pytest.approx(named, rel=1e-3), (kw, r.message)
        assert r.stopped_at > r.t[-1]
    assert fx.simulate(paper_params, ctrl, sine, 0.1).stopped_at is None
