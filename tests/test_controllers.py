"""Controllers: equivalences, the sliding dynamics they impose, bad input."""
import math

import numpy as np
import pytest

import flexexo as fx
from flexexo.sim import closed_loop
from flexexo.paper import TABLE2, surface_gains

C_TRIPLE = surface_gains("triple_pole")


def _reaching_law_ode(s0, t, k1=40.0, k2=200.0, lam=-0.3, h=1e-5):
    """ṡ = −k1|s|^(1+λ)sign s + z, ż = −k2|s|^(1+2λ)sign s, by fine fixed-step RK4."""
    def f(y):
        sg = np.sign(y[0])
        return np.array([-k1 * abs(y[0]) ** (1 + lam) * sg + y[1],
                         -k2 * abs(y[0]) ** (1 + 2 * lam) * sg])
    y, out, now = np.array([s0, 0.0]), [], 0.0
    for target in t:
        while now < target - 1e-12:
            dt = min(h, target - now)
            k1_ = f(y); k2_ = f(y + dt / 2 * k1_); k3_ = f(y + dt / 2 * k2_); k4_ = f(y + dt * k3_)
            y = y + dt / 6 * (k1_ + 2 * k2_ + 2 * k3_ + k4_)
            now += dt
        out.append(y.copy())
    return np.array(out).T


def _sine():
    return fx.Reference(fx.Sine(math.radians(-15), 0.5), fx.Sine(math.radians(20), 0.5))


def test_surface_gains_readings():
    assert surface_gains("literal") == (50.0, 1.0, 1.0)
    c1, c2, c3 = surface_gains("triple_pole")
    roots = np.roots([1, c3, c2, c1])
    np.testing.assert_allclose(roots.real, -(50 ** (1 / 3)), rtol=1e-4)
    assert c1 == pytest.approx(50.0)


@pytest.mark.parametrize("make", [
    lambda p: fx.ISTSMC(C_TRIPLE, 40, 200, -0.5, 0.01, p),
    lambda p: fx.STSMC(C_TRIPLE, 40, 200, 0.01, p),
], ids=["ISTSMC(-1/2)", "STSMC"])
def test_super_twisting_at_minus_half_is_eq8_step_by_step(paper_params, make):
    """Eq. (8)/(9) at λ = −½, written here: u_m = −k1|s|^½ sign s + z, z⁺ = z − Ts k2 sign s
    (explicit Euler), and the documented torque τ = J K⁻¹ M (… − u_m), i.e.
    equivalent_control(y, r, c, u_m); stepped on a closed loop's measurements (coarse
    encoders, differenced rates), every sample's torque and z agree."""
    ctrl = make(paper_params)
    sensor = fx.Sensor(counts_per_rev=(4096, 4096, 2000 * 30, 2000 * 30), velocity="difference")
    run = fx.simulate(paper_params, ctrl, _sine(), 1.0, sensor=sensor)
    assert run.ok and np.any(run.y != run.x)
    k1, k2, Ts = 40.0, 200.0, 0.01
    z = np.zeros(2)
    tau = np.empty_like(run.tau)
    zs = np.empty((len(run.t), 2))
    for i, (y, r) in enumerate(zip(run.y, run.ref)):
        s = fx.sliding_variable(y, r, C_TRIPLE, paper_params)
        u_m = -k1 * np.sqrt(np.abs(s)) * np.sign(s) + z
        tau[i] = fx.equivalent_control(y, r, C_TRIPLE, u_m, paper_params)
        zs[i] = z
        z = z - Ts * k2 * np.sign(s)
    scale = np.maximum(1.0, np.abs(tau))
    assert np.max(np.abs(run.tau - tau) / scale) < 1e-9
    np.testing.assert_allclose(run.diag[:, 2:4], zs, rtol=1e-9, atol=1e-9)
    # the same torques from the controller stepped alone on the recorded inputs
    alone = fx.replay_python(make(paper_params), run.y, run.ref)
    assert np.max(np.abs(alone - tau) / scale) < 1e-9


def test_stsmc_paper_exponent_differs(paper_params):
    """Eq. (8) as printed (|s|^1) and the standard law (|s|^(1/2)) differ only in u_m.

    At the first sample z = 0, so u_m = −k1|s|^e·sign s, and the torque
    τ = J K⁻¹ M (… − u_m) is affine in u_m: the two torques must differ by exactly
    −J K⁻¹ M(q) (u_m(½) − u_m(1)), at the same s. Any other difference fails.
    """
    a = fx.STSMC(C_TRIPLE, 40, 200, 0.01, paper_params)
    b = fx.STSMC(C_TRIPLE, 40, 200, 0.01, paper_params, paper_exponent=True)
    assert a.proportional_exponent == 0.5 and b.proportional_exponent == 1.0
    y, r = np.zeros(8), np.zeros(10)
    r[1] = 0.1
    ta, tb = a.step(0, y, r), b.step(0, y, r)
    s = a.diagnostics[0:2]
    np.testing.assert_array_equal(b.diagnostics[0:2], s)      # same surface, same s
    np.testing.assert_allclose(s, fx.sliding_variable(y, r, C_TRIPLE, paper_params), rtol=1e-14)
    assert np.all(np.abs(np.abs(s) - 1) > 0.5)              # |s|^½ and |s| are far apart here
    k1 = 40.0
    um_half = -k1 * np.sqrt(np.abs(s)) * np.sign(s)
    um_one = -k1 * np.abs(s) * np.sign(s)
    J = np.diag([paper_params.J1, paper_params.J2])
    K_inv = np.diag([1 / paper_params.K1, 1 / paper_params.K2])
    M = fx.mass_matrix(y[0:2], paper_params)
    expected = -J @ K_inv @ M @ (um_half - um_one)
    assert np.abs(expected).min() > 1.0                       # a difference of several N·m
    np.testing.assert_allclose(ta - tb, expected, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("Ts", [1e-3, 5e-4])
def test_sliding_variable_follows_reaching_law(paper_params, Ts):
    """Perfect model, no disturbance: s obeys ṡ = u_m, an O(Ts) sampling error aside."""
    lam, k1, k2 = -0.3, 40.0, 200.0
    ctrl = fx.ISTSMC(C_TRIPLE, k1, k2, lam, Ts, paper_params)
    ref = fx.Reference(fx.Constant(0.0), fx.Constant(0.05))
    res = fx.simulate(paper_params, ctrl, ref, 0.3, x0=fx.rest_state([0, 0], paper_params))
    s = res.s[:, 1]
    ode = _reaching_law_ode(s[0], res.t[res.t <= 0.3], k1, k2, lam)
    err = np.abs(s[res.t <= 0.3] - ode[0]).max() / abs(s[0])
    assert err < 10 * Ts, f"max |s − s_ode| / |s0| = {err:.2e}"
    assert np.abs(res.s[:, 0]).max() < 1e-4 * abs(s[0])  # joint 1 stays on its surface


def test_sliding_error_is_first_order_in_Ts(paper_params):
    errs = []
    for Ts in (2e-3, 1e-3):
        ctrl = fx.ISTSMC(C_TRIPLE, 40, 200, -0.3, Ts, paper_params)
        ref = fx.Reference(fx.Constant(0.0), fx.Constant(0.05))
        res = fx.simulate(paper_params, ctrl, ref, 0.3, x0=fx.rest_state([0, 0], paper_params))
        ode = _reaching_law_ode(res.s[0, 1], res.t)
        errs.append(np.abs(res.s[:, 1] - ode[0]).max())
    assert 1.6 < errs[0] / errs[1] < 2.5


def test_pid_first_steps_by_hand():
    pid = fx.PID(kp=[2.0, 3.0], ki=[1.0, 0.5], kd=[0.1, 0.2], Ts=0.01, Tf=0.02)
    y = np.zeros(8)
    r = np.zeros(10)
    r[0:2] = [0.1, -0.2]
    u0 = pid.step(0.0, y, r)
    # first sample: no derivative kick, integral still zero
    np.testing.assert_allclose(u0, [2.0 * 0.1, 3.0 * -0.2], rtol=1e-15)
    y[0:2] = [0.05, -0.1]
    u1 = pid.step(0.01, y, r)
    e1 = np.array([0.05, -0.1])
    integ = 0.01 * np.array([0.1, -0.2])
    d = (0.0 + (e1 - np.array([0.1, -0.2]))) / (0.02 + 0.01)
    np.testing.assert_allclose(u1, [2, 3] * e1 + [1, 0.5] * integ + [0.1, 0.2] * d, rtol=1e-14)


def test_pid_anti_windup_holds_integral():
    pid = fx.PID(kp=10.0, ki=100.0, kd=0.0, Ts=0.01, tau_max=1.0)
    y, r = np.zeros(8), np.zeros(10)
    r[0:2] = 1.0
    for k in range(50):
        u = pid.step(k * 0.01, y, r)
    assert np.all(u == 1.0)
    assert np.all(pid.state[0:2] == 0.0)  # never integrated while saturated


def test_pid_paper_units():
    deg = fx.PID.paper(units="degree")
    rad = fx.PID.paper(units="radian")
    np.testing.assert_allclose(deg.kp, np.array(TABLE2["pid"]["kp"]) * 180 / math.pi)
    np.testing.assert_allclose(rad.kp, TABLE2["pid"]["kp"])


@pytest.mark.parametrize("lam", [-0.6, 0.0, 0.1, float("nan")])
def test_lambda_out_of_range(paper_params, lam):
    with pytest.raises(ValueError, match="lam: expected"):
        fx.ISTSMC(C_TRIPLE, 40, 200, lam, 0.01, paper_params)


@pytest.mark.parametrize("kw, msg", [({"k1": -1.0}, "k1: expected a positive number"),
                                     ({"k2": 0.0}, "k2: expected a positive number"),
                                     ({"Ts": 0.0}, "Ts: expected a positive number"),
                                     ({"Ts": -0.01}, "Ts: expected a positive number"),
                                     ({"c": [1, 2]}, r"c: expected shape \(3,\), got shape \(2,\)"),
                                     ({"c": [1, -2, 3]}, "c: expected positive surface gains")])
def test_bad_controller_arguments(paper_params, kw, msg):
    args = {"c": C_TRIPLE, "k1": 40, "k2": 200, "lam": -0.3, "Ts": 0.01, "model": paper_params}
    args.update(kw)
    with pytest.raises(ValueError, match=msg):
        fx.ISTSMC(**args)


def test_bad_pid_gains():
    with pytest.raises(ValueError, match="kp: expected non-negative gains"):
        fx.PID(kp=[-1, 1], ki=0, kd=0, Ts=0.01)


@pytest.mark.parametrize("bad, msg", [
    ("abc", r"kp: expected a real array of shape \(\) or \(2,\), got 'abc'"),
    ("1.0", r"kp: expected a real array of shape \(\) or \(2,\), got '1.0'"),
    (np.ones((2, 2)), r"kp: expected one gain or one per joint, shape \(\) or \(2,\), got shape \(2, 2\)"),
    ([1.0], r"kp: expected one gain or one per joint, shape \(\) or \(2,\), got shape \(1,\)"),
    ([1.0, 2.0, 3.0], r"kp: expected one gain or one per joint, shape \(\) or \(2,\), got shape \(3,\)"),
    ([1.0, math.nan], r"kp: expected finite values, got \[1.0, nan\]"),
])
def test_pid_gains_of_the_wrong_kind_name_the_gain(bad, msg):
    """A gain of the wrong shape failed in numpy's broadcasting and a string in its conversion,
    neither naming the gain; a (1,) gain was taken for both joints."""
    for name in ("kp", "ki", "kd"):
        kw = {"kp": 1.0, "ki": 0.0, "kd": 0.0, name: bad}
        with pytest.raises(ValueError, match="^" + msg.replace("kp", name)):
            fx.PID(Ts=0.01, **kw)


def test_pid_gains_scalar_or_per_joint():
    pid = fx.PID(kp=2.0, ki=np.array([1.0, 3.0]), kd=np.float64(0.5), Ts=0.01)
    assert pid.kp.tolist() == [2.0, 2.0] and pid.ki.tolist() == [1.0, 3.0]
    assert pid.kd.tolist() == [0.5, 0.5]


@pytest.mark.parametrize("cls", [fx.STSMC, fx.ISTSMC])
@pytest.mark.parametrize("bad", ["bogus", None, ["literal"]])
def test_paper_surface_names_the_argument(paper_params, cls, bad):
    """The message used to name paper.surface_gains' own argument, ``reading``."""
    with pytest.raises(ValueError, match=r"^surface: expected one of \['fast_triple_pole', 'literal', 'triple_pole'\]"):
        cls.paper(paper_params, surface=bad)


def test_model_must_be_params():
    with pytest.raises(ValueError, match="model: expected a flexexo.Params, got dict"):
        fx.ISTSMC(C_TRIPLE, 40, 200, -0.3, 0.01, {})


def test_step_rejects_wrong_shapes(paper_params):
    ctrl = fx.ISTSMC(C_TRIPLE, 40, 200, -0.3, 0.01, paper_params)
    with pytest.raises(ValueError, match=r"y: expected shape \(8,\)"):
        ctrl.step(0.0, np.zeros(4), np.zeros(10))
    with pytest.raises(ValueError, match=r"r: expected shape \(10,\)"):
        ctrl.step(0.0, np.zeros(8), np.zeros(8))


@pytest.mark.parametrize("kind", ["pid", "istsmc", "istsmc-implicit"])
def test_one_compiled_loop_serves_every_sample_time(paper_params, kind):
    """Ts is a run-time input (the law's last constant, read by the law, the rate
    estimator and the integration): runs at three sample times compile one loop, and each
    gives bit for bit what the Python loop gives at its own Ts (where Ts is a float)."""
    from flexexo.sim import simulation

    ref = fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5))
    sensor = fx.Sensor(counts_per_rev=65536, velocity="difference")

    def make(Ts):
        if kind == "pid":
            return fx.PID(20.0, 5.0, 1.0, Ts=Ts, Tf=0.02, gravity=paper_params)
        extra = {"discretization": "implicit"} if kind.endswith("implicit") else {}
        return fx.ISTSMC(surface_gains("triple_pole"), 40.0, 200.0, -0.3, Ts, paper_params, **extra)

    ctrls = [make(Ts) for Ts in (0.01, 0.004, 0.0125)]
    assert len({c.structure() for c in ctrls}) == 1
    assert len({id(c.law) for c in ctrls}) == 1
    assert [c.constants()[-1] for c in ctrls] == [0.01, 0.004, 0.0125]
    closed_loop._clear_caches()
    for c in ctrls:
        compiled = fx.simulate(paper_params, c, ref, T=0.5, sensor=sensor)
        python = fx.simulate(paper_params, c, ref, T=0.5, sensor=sensor, method="python")
        assert compiled.status == "ok" and compiled.t.size == round(0.5 / c.Ts)
        for k in ("x", "tau", "diag"):
            np.testing.assert_array_equal(getattr(compiled, k), getattr(python, k), err_msg=k)
    assert len(closed_loop._HORIZONS) == 1


def test_one_compiled_loop_serves_every_lambda_of_the_explicit_law(paper_params):
    """λ and p are run-time inputs of the explicit law: a sweep over λ compiles one loop,
    and each run's integral state follows z⁺ = z − Ts·k2·⌈s⌋^(1+2λ) of its own λ (computed
    here in numpy from the recorded s and z)."""
    from flexexo.sim import simulation

    ref = fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5))
    lams = (-0.45, -0.3, -0.1)
    ctrls = [fx.ISTSMC(surface_gains("triple_pole"), 40.0, 200.0, lam, 0.01, paper_params)
             for lam in lams]
    assert len({c.structure() for c in ctrls}) == 1
    closed_loop._clear_caches()
    runs = [fx.simulate(paper_params, c, ref, T=1.0) for c in ctrls]
    assert len(closed_loop._HORIZONS) == 1
    for lam, c, res in zip(lams, ctrls, runs):
        s, z = res.diag[:, 0:2], res.diag[:, 2:4]
        want = z[:-1] - c.Ts * c.k2 * np.abs(s[:-1]) ** (1 + 2 * lam) * np.sign(s[:-1])
        np.testing.assert_allclose(z[1:], want, rtol=1e-13, atol=1e-13)
    assert not np.allclose(runs[0].tau, runs[2].tau)
    # the implicit laws are still built for their λ
    imp = [fx.ISTSMC(surface_gains("triple_pole"), 40.0, 200.0, lam, 0.01, paper_params,
                     discretization="implicit") for lam in lams[:2]]
    assert imp[0].structure() != imp[1].structure()
