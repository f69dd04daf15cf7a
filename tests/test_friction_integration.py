"""The integration between samples with motor friction: Cooper and Verner's eighth-order steps.

* the tableau satisfies every order condition up to order 8, and the steps
  converge at order 8 on the friction plant while a motor's rate passes
  through zero;
* the eighth-order steps (9 per sample, the default with friction) agree with
  a fine classical reference at least as well as the 80 classical steps that
  were the default before, and to :data:`ACCURACY`;
* without friction the default keeps its classical steps, bit for bit;
* the compiled loop, CasADi's virtual machine and the Python loop agree.
"""
import functools
import math

import casadi as ca
import numpy as np
import pytest

import flexexo as fx
from flexexo.sim import sample_graph as sg
from flexexo.reproduction import assumptions, scenarios
from flexexo.model.dynamics import casadi_function
from flexexo.sim.sample_graph import integrate_zoh

#: rad: the eighth-order steps' largest joint-angle error over a 5-s friction run, against the reference.
ACCURACY = 1e-9
#: Observed order of one halving of the step: 8 within this.
ORDER_TOL = 1.5
#: Observed order over two halvings (the mean of both): 8 within this.
ORDER_TOL_2 = 1.0
#: rad, rad/s: compiled, VM and Python loops agree to this.
PATH_TOL = 1e-12
#: Classical steps per sample of the fine reference.
REFERENCE_STEPS = 2560

FRICTION = scenarios.FRICTION_AS_REVISED  # the rung the revision was measured on
SINES = fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5))


def _run(make, ref, T, **kw):
    return fx.simulate(FRICTION.plant(), make(), ref, T, **{**FRICTION.sim_kwargs(0), **kw})


# --------------------------------------------------------------------------- order

@functools.lru_cache(maxsize=None)
def _trees(order):
    """Rooted trees with ``order`` nodes, each a sorted tuple of its subtrees."""
    if order == 1:
        return ((),)

    def canon(t):
        return tuple(sorted(canon(c) for c in t))

    def grown(t):  # t with one more leaf, attached to each of its nodes in turn
        yield t + ((),)
        for i, c in enumerate(t):
            for g in grown(c):
                yield t[:i] + (g,) + t[i + 1:]

    return tuple(sorted({canon(g) for t in _trees(order - 1) for g in grown(t)}))


def _size(t):
    return 1 + sum(_size(c) for c in t)


def _gamma(t):
    return _size(t) * math.prod(_gamma(c) for c in t)


def _condition_errors(order):
    A = np.zeros((len(sg._RK8_B),) * 2)
    for i, row in enumerate(sg._RK8_A):
        A[i, :len(row)] = row
    b = np.array(sg._RK8_B)

    def weights(t):
        w = np.ones(len(b))
        for c in t:
            w = w * (A @ weights(c))
        return w

    return [abs(b @ weights(t) - 1.0 / _gamma(t)) for t in _trees(order)]


def test_tableau_has_order_eight():
    counts = [len(_trees(p)) for p in range(1, 10)]
    assert counts == [1, 1, 2, 4, 9, 20, 48, 115, 286]  # rooted trees, OEIS A000081
    for p in range(1, 9):
        assert max(_condition_errors(p)) < 1e-14, p
    assert max(_condition_errors(9)) > 1e-6  # and not of order 9


def _held(integrator, n, x0, tau, Ts):
    fv = np.concatenate([assumptions.PLATFORM_FRICTION.vector()] * 2)
    step = sg.zoh_step(Ts, n, friction=True, integrator=integrator)
    return np.array(step(x0, tau, np.zeros(4), fx.Params.paper().to_vector(), fv)).ravel()


def _through_zero():
    """A held torque over 0.02 s under which both motors' rates pass through zero."""
    p = fx.Params.paper()
    x0 = fx.rest_state([0.0, 0.3], p)
    x0[6:8] = [-0.2, 0.1]
    tau = fx.gravity_vector([0.0, 0.3], p) + np.array([0.5, -0.2])
    return x0, tau, 0.02


def test_eighth_order_on_the_friction_plant():
    """Halving the step divides the error by about 2⁸, while the friction's smoothed sign
    switches (both motors' rates cross zero); classical steps on the same problem, by 2⁴."""
    x0, tau, Ts = _through_zero()
    end = _held("rk8", 256, x0, tau, Ts)
    assert end[6] > 0 > x0[6] and end[7] < 0 < x0[7]
    err = {n: np.abs(_held("rk8", n, x0, tau, Ts) - end).max() for n in (8, 16, 32)}
    orders = [math.log2(err[n] / err[2 * n]) for n in (8, 16)]
    assert all(abs(o - 8) <= ORDER_TOL for o in orders), orders
    assert abs(sum(orders) / 2 - 8) <= ORDER_TOL_2, orders
    err4 = {n: np.abs(_held("rk4", n, x0, tau, Ts) - end).max() for n in (32, 64, 128)}
    orders4 = [math.log2(err4[n] / err4[2 * n]) for n in (32, 64)]
    assert all(abs(o - 4) <= 0.5 for o in orders4), orders4


# --------------------------------------------------------------------------- accuracy

@pytest.mark.parametrize("make, ref", [(FRICTION.istsmc, SINES),
                                       (FRICTION.istsmc, scenarios.step_reference(FRICTION))],
                         ids=["sines", "step"])
def test_rk8_as_accurate_as_80_classical_steps(make, ref):
    """Over 5 s of the friction rung (ISTSMC), against 2560 classical steps per sample: the
    closed loop's joint angles to ACCURACY, and both they and the replayed states (the test
    suite's measure of the integration) no worse than with the 80 classical steps that were
    the default before them."""
    fine = _run(make, ref, 5.0, integrator="rk4", substeps=REFERENCE_STEPS)
    new = _run(make, ref, 5.0)
    old = _run(make, ref, 5.0, integrator="rk4")
    assert (new.meta["integrator"], new.meta["substeps"]) == ("rk8", 9)
    assert (old.meta["integrator"], old.meta["substeps"]) == ("rk4", 80)
    e_new = np.abs(new.x[:, 0:2] - fine.x[:, 0:2]).max()
    e_old = np.abs(old.x[:, 0:2] - fine.x[:, 0:2]).max()
    assert e_new <= ACCURACY and e_new <= e_old, (e_new, e_old)
    k = len(fine.t) - 1
    replay = {i: integrate_zoh(FRICTION.plant(), fine.x[0], fine.tau_applied[:k], 0.01, n,
                               FRICTION.friction, i) for i, n in ((None, None), ("rk4", None))}
    d = {i: np.abs(r - fine.x).max() for i, r in replay.items()}
    assert d[None] <= d["rk4"], d


# --------------------------------------------------------------------------- unchanged

def test_without_friction_the_classical_steps_bit_for_bit(paper_params, rng):
    """The step without friction is the classical Runge–Kutta graph it always was, and
    runs without friction take it by default."""
    Ts, n = 0.01, sg.DEFAULT_SUBSTEPS["smooth"]
    assert sg.DEFAULT_INTEGRATOR["smooth"] == "rk4" and n == 5
    x, tau, w = ca.SX.sym("x", 8), ca.SX.sym("tau", 2), ca.SX.sym("w", 4)
    p, fr = ca.SX.sym("p", sg.N_P), ca.SX.sym("fric", 10)
    plant = casadi_function("plant_rhs")
    f = lambda xs: plant(xs, tau, w, p)  # noqa: E731
    h, xk = Ts / n, x
    for _ in range(n):
        k1 = f(xk)
        k2 = f(xk + h / 2 * k1)
        k3 = f(xk + h / 2 * k2)
        k4 = f(xk + h * k3)
        xk = xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    want = ca.Function("substep", [x, tau, w, p, fr], [xk])
    got = sg.zoh_step(Ts)
    assert got.n_instructions() == want.n_instructions()
    for _ in range(20):
        args = [rng.uniform(-1, 1, 8), rng.uniform(-5, 5, 2), rng.uniform(-1, 1, 4),
                paper_params.to_vector(), np.zeros(10)]
        assert np.array_equal(np.array(got(*args)), np.array(want(*args)))

    smooth = scenarios.SENSING_AS_REVISED
    for kw in ({}, {"compile": False}):
        a = fx.simulate(smooth.plant(), smooth.istsmc(), SINES, 2.0, **smooth.sim_kwargs(0), **kw)
        b = fx.simulate(smooth.plant(), smooth.istsmc(), SINES, 2.0,
                        **{**smooth.sim_kwargs(0), "integrator": "rk4"}, substeps=5, **kw)
        assert (a.meta["integrator"], a.meta["substeps"]) == ("rk4", 5)
        for name in ("x", "y", "tau", "tau_applied", "diag"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_with_friction_the_default_is_9_eighth_order_steps():
    """Without ``integrator`` a friction run takes Cooper and Verner's 9 steps (the default
    since the revision told in the assumptions chapter); the 80 classical steps, the
    default before, on request, and the run says so."""
    assert sg.DEFAULT_INTEGRATOR["friction"] == "rk8" and sg.DEFAULT_SUBSTEPS["friction"] == 9
    default = _run(FRICTION.istsmc, SINES, 0.5)
    named = _run(FRICTION.istsmc, SINES, 0.5, integrator="rk8", substeps=9)
    # every run names its integration: a saved result from before the default changed
    # (80 classical steps) cannot be taken for one of now
    assert (default.meta["integrator"], default.meta["substeps"]) == ("rk8", 9)
    assert named.meta == default.meta
    assert np.array_equal(default.x, named.x)
    rk4 = _run(FRICTION.istsmc, SINES, 0.5, integrator="rk4")
    assert (rk4.meta["integrator"], rk4.meta["substeps"]) == ("rk4", 80)
    # a scenario can name the integrator (the revision's rerun of the old numbers does)
    old = FRICTION.replace(integrator="rk4")
    again = fx.simulate(old.plant(), old.istsmc(), SINES, 0.5, **old.sim_kwargs(0))
    assert np.array_equal(again.x, rk4.x)
    with pytest.raises(ValueError, match=r"integrator: expected None or one of \['rk4', 'rk8'\], got 'bogus'"):
        FRICTION.replace(integrator="bogus")


def test_unknown_integrator_is_refused(paper_params):
    ctrl = fx.ISTSMC.paper(paper_params)
    with pytest.raises(ValueError, match=r"integrator: expected one of \['rk4', 'rk8'\]"):
        fx.simulate(paper_params, ctrl, SINES, 0.1, integrator="euler")
    with pytest.raises(ValueError, match="integrator"):
        sg.zoh_step(0.01, integrator="RK8")


# --------------------------------------------------------------------------- paths

def test_compiled_vm_and_python_agree():
    """The same eighth-order steps on the three paths: a second of the friction rung."""
    runs = [_run(FRICTION.istsmc, SINES, 1.0, integrator="rk8", **kw)
            for kw in ({}, {"compile": False}, {"method": "python"})]
    assert all(r.meta["substeps"] == 9 for r in runs)
    for other in runs[1:]:
        for name in ("x", "tau_applied"):
            diff = np.abs(getattr(runs[0], name) - getattr(other, name)).max()
            assert diff <= PATH_TOL, (other.meta["method"], name, diff)


@pytest.mark.slow
def test_quick_benchmark_runs(capsys, load_module):
    """The benchmark's smoke run runs end to end and judges accuracy only (exit 0)."""
    bench = load_module("benchmarks/bench_friction.py")
    assert bench.main(["--quick"]) == 0
    out = capsys.readouterr().out
    assert "at least as accurate" in out and "targets met" not in out
