"""A batch's plants side by side (:mod:`flexexo.sim.lanes`): the same floats as single runs.

* The model's sine and cosine (:mod:`flexexo.model.trig`) agree with libm's (numpy's)
  to two units in the last place for ``|x| ≤ 2¹⁹·π``, and give the same float on
  CasADi's VM, in scalar C and on vector lanes; so compiled runs equal the VM's
  and the Python loop's, even where runs are chaotic.
* Every statement CasADi writes for the sample graph of each controller kind
  has a lane form, so no kind falls back to running its plants one by one.
* A batch on the lanes equals single runs bit for bit: a plant count that does
  not fill the last group, a run that diverges among others, sensor noise and
  quantization, decimation, friction, faults and each controller kind.
* Without the lanes the batch gives the same results; angle bounds beyond
  the trigonometry's range are refused.
"""
import ctypes
import dataclasses
import re
from pathlib import Path

import casadi as ca

import numpy as np
import pytest

import flexexo as fx
from flexexo import _compile
from flexexo.sim import engine, lanes, simulation
from flexexo.sim import sample_graph
from flexexo.sim import closed_loop
from flexexo.model import trig

pytestmark = pytest.mark.skipif(_compile.find_compiler() is None, reason="no C compiler")

FIELDS = ("t", "x", "y", "tau", "tau_applied", "ref", "diag")


def _trig_function():
    x = ca.SX.sym("x")
    return ca.Function("trig", [x], [trig.sin(x), trig.cos(x)])


_LANE_TRIG_DRIVER = r"""
void flexexo_trig(const double* x, double* s, double* c, long long n) {
  const casadi_real* arg[1];
  casadi_real* res[2];
  long long k;
  for (k = 0; k + FX_LANES <= n; k += FX_LANES) {
    arg[0] = x + k; res[0] = s + k; res[1] = c + k;
    fx_lanes(arg, res);
  }
}
"""


@pytest.fixture(scope="module")
def trig_paths():
    """sin and cos of an array three ways: CasADi's VM, its C (scalar, -O2) and the C
    rewritten over lanes (vectorized, -O3 -march=native)."""
    f = _trig_function()
    src = engine._casadi_source(f)
    scalar = _compile.load_external("trig", src, "flexexo_trig_scalar")
    lane_lib = _compile.compile_c_source(lanes.lane_source(src) + _LANE_TRIG_DRIVER,
                                         "flexexo_trig_lanes", flags=_compile.VECTOR_CFLAGS)
    assert scalar is not None and lane_lib is not None, "the trigonometry did not compile"
    fn = ctypes.CDLL(str(lane_lib)).flexexo_trig
    fn.argtypes = [ctypes.c_void_p] * 3 + [ctypes.c_longlong]

    def vm(x):
        s, c = f.map(len(x))(np.asarray(x, dtype=float).reshape(1, -1))
        return np.array(s).ravel(), np.array(c).ravel()

    def compiled(x):
        s, c = scalar.map(len(x))(np.asarray(x, dtype=float).reshape(1, -1))
        return np.array(s).ravel(), np.array(c).ravel()

    def vector(x):
        x = np.ascontiguousarray(x, dtype=float)
        s, c = np.empty_like(x), np.empty_like(x)
        fn(x.ctypes.data, s.ctypes.data, c.ctypes.data, len(x))
        return s, c
    return vm, compiled, vector


def _arguments():
    rng = np.random.default_rng(2023)
    top = 2**19 * np.pi
    x = np.concatenate([
        rng.uniform(-64.0, 64.0, 200_000), rng.uniform(-top, top, 200_000),
        np.arange(-4096, 4097) * (np.pi / 4),              # quadrant edges
        np.nextafter(np.arange(-64, 65) * (np.pi / 2), np.inf),
        [0.0, -0.0, 5e-324, 1e-300, 1e-8, top]])
    return x[: len(x) // lanes.LANES * lanes.LANES]  # whole lane groups


def test_trig_within_two_ulp_of_libm(trig_paths):
    vm, _, _ = trig_paths
    x = _arguments()
    for got, want in zip(vm(x), (np.sin(x), np.cos(x))):
        ulps = np.abs(got - want) / np.spacing(np.abs(want))
        assert ulps.max() <= 2.0, f"{ulps.max()} ulp at x = {x[np.argmax(ulps)]!r}"
        assert np.mean(got == want) > 0.7  # mostly the same float as libm, not merely close


def test_trig_is_the_same_float_on_the_vm_in_scalar_c_and_on_vector_lanes(trig_paths):
    vm, compiled, vector = trig_paths
    x = np.concatenate([_arguments(), [np.inf, -np.inf, np.nan] + [0.0] * (lanes.LANES - 3)])
    want = vm(x)
    for path in (compiled, vector):
        for a, b in zip(path(x), want):
            np.testing.assert_array_equal(a, b)
    assert all(np.isnan(v[-lanes.LANES:-lanes.LANES + 3]).all() for v in want)


def test_sincos_is_the_same_float_as_sin_and_cos_alone():
    x = ca.SX.sym("x")
    both = ca.Function("both", [x], list(trig.sincos(x)))
    alone = _trig_function()
    xs = np.concatenate([_arguments()[::7], [0.0, -0.0, np.inf, np.nan]]).reshape(1, -1)
    for a, b in zip(both.map(xs.size)(xs), alone.map(xs.size)(xs)):
        assert np.array(a).tobytes() == np.array(b).tobytes()
    # one reduction (two floors) and one pair of kernels serve both
    assert _count(both, ca.OP_FLOOR) == 2 < _count(alone, ca.OP_FLOOR)
    assert both.n_instructions() < 0.7 * alone.n_instructions()  # 99 against 149


def _count(f, op):
    return sum(f.instruction_id(k) == op for k in range(f.n_instructions()))


def test_the_model_reduces_each_distinct_angle_once():
    """The arm's trigonometry has three angles, q1, q2 and q1 + q2 (the model's sines and
    cosines of one angle share their reduction): the plant takes three reductions, the
    mass matrix one (cos q2)."""
    from flexexo.model.dynamics import casadi_function
    assert _count(casadi_function("plant_rhs"), ca.OP_FLOOR) == 2 * 3
    assert _count(casadi_function("equivalent_control"), ca.OP_FLOOR) == 2 * 3
    assert _count(casadi_function("mass_matrix"), ca.OP_FLOOR) == 2 * 1


def test_generated_model_has_no_libm_trigonometry():
    src = (Path(fx.__file__).parent / "model" / "generated" / "model.c").read_text()
    assert not re.search(r"\b(sin|cos)\(", src)


def test_compiled_runs_equal_the_vm_and_the_python_loop_where_runs_are_sensitive():
    """A quantized loop is chaotic: a one-ulp change grows until an encoder count flips and
    the runs part by radians. With libm's sine in the VM and another in the compiled code,
    this run differed by 1.7 rad; every path now computes the same floats."""
    p = fx.Params.paper()
    ctrl = fx.PID(20.0, 5.0, 1.0, Ts=0.01, feedback="motor", model=p, gravity=p)
    sensor = fx.Sensor(counts_per_rev=4096, velocity="difference")
    a = fx.simulate(p, ctrl, SINES, 20.0, sensor=sensor)
    b = fx.simulate(p, ctrl, SINES, 20.0, sensor=sensor, compile=False)
    c = fx.simulate(p, ctrl, SINES, 4.0, sensor=sensor, method="python")
    for k in FIELDS:
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
        np.testing.assert_array_equal(getattr(a, k)[: len(c.t)], getattr(c, k), err_msg=k)


def _kinds(p):
    return {"PID": fx.PID.paper(), "STSMC": fx.STSMC.paper(p), "ISTSMC": fx.ISTSMC.paper(p),
            "ISTSMC-implicit": fx.ISTSMC.paper(p, discretization="implicit")}


@pytest.mark.parametrize("kind", ["PID", "STSMC", "ISTSMC", "ISTSMC-implicit"])
def test_every_controller_kind_has_a_lane_form(kind):
    p = fx.Params.paper()
    ctrl = _kinds(p)[kind]
    sensor = fx.Sensor(velocity="difference")
    # friction with 5 classical steps: a flattened graph holding every kind of statement
    h = closed_loop._horizon(ctrl, 5, True, True, sensor.estimator(), integrator="rk4")
    lanes.lane_source(engine._casadi_source(engine._flattened(h.sample)))  # raises if not
    assert h.lanes() is not None


def _plants(p, m, seed=7):
    rng = np.random.default_rng(seed)
    return [dataclasses.replace(p, m2=p.m2 * f, K1=p.K1 * g, m1=p.m1 * h)
            for f, g, h in rng.uniform(0.9, 1.1, (m, 3))]


def _assert_batch_is_single(plants, ctrl, ref, T, **kw):
    batch = fx.simulate_batch(plants, ctrl, ref, T, workers=2, **kw)
    for i, (plant, res) in enumerate(zip(plants, batch)):
        single = fx.simulate(plant, ctrl, ref, T, **kw)
        assert (res.status, res.message) == (single.status, single.message), i
        for k in FIELDS:
            np.testing.assert_array_equal(getattr(res, k), getattr(single, k), err_msg=f"{k}, plant {i}")
    return batch


SINES = fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5))


def test_batch_on_lanes_equals_single_runs_with_a_diverging_plant():
    p = fx.Params.paper()
    plants = _plants(p, lanes.LANES + 3)  # one full group and three in the last
    plants[5] = dataclasses.replace(p, m2=p.m2 * 3.0)  # Table 2's gains lose this arm
    batch = _assert_batch_is_single(plants, fx.ISTSMC.paper(p), SINES, 3.0)
    statuses = [r.status for r in batch]
    # the others finish, or lose the arm by the physical criterion without diverging
    assert statuses[5] == "diverged" and statuses.count("diverged") == 1


@pytest.mark.parametrize("kind", ["PID", "STSMC", "ISTSMC-implicit"])
def test_batch_on_lanes_equals_single_runs_under_noise_friction_and_faults(kind):
    p = fx.Params.paper()
    sensor = fx.Sensor(counts_per_rev=16384, noise_std=2e-4, velocity="difference",
                       zero_offset=True, seed=5)
    kw = dict(sensor=sensor, friction=fx.Friction(Fc=0.05, Fs=0.08, Fv=0.01), tau_max=30.0,
              disturbances=[fx.ActuatorFault(t=0.5, gain=(0.7, 1.2)),
                            fx.ExternalTorque(0.2, 0.6, (0.5, -0.3, 0.0, 0.0))],
              record_every=3)
    _assert_batch_is_single(_plants(p, 9), _kinds(p)[kind], SINES, 1.0, **kw)


def test_batch_without_lanes_gives_the_same_results(monkeypatch):
    p = fx.Params.paper()
    plants, ctrl = _plants(p, 9), fx.STSMC.paper(p)
    on_lanes = fx.simulate_batch(plants, ctrl, SINES, 1.0, workers=1)
    monkeypatch.setattr(engine.Horizon, "lanes", lambda self: None)
    alone = fx.simulate_batch(plants, ctrl, SINES, 1.0, workers=1)
    for a, b in zip(on_lanes, alone):
        for k in FIELDS:
            np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)


def test_lane_form_refuses_an_unknown_statement():
    src = "static int casadi_f0(const casadi_real** arg, casadi_real** res) {\n  w[0]=1.;\n  return 0;\n}"
    with pytest.raises(ValueError, match="no lane form for the statement 'w\\[0\\]=1.;'"):
        lanes.lane_source(src)


def test_angle_bound_beyond_the_trigonometry_is_refused():
    p = fx.Params.paper()
    with pytest.raises(ValueError, match=r"bounds: expected an angle bound of at most 1e\+06 rad"):
        fx.simulate(p, fx.PID.paper(), SINES, 0.1, bounds=(2e6, 500.0))


@pytest.mark.parametrize("substeps, friction, integrator", [(20, False, "rk4"), (9, True, "rk8")])
def test_a_large_graph_is_not_flattened_but_has_lanes_from_its_parts(substeps, friction, integrator):
    """Flattening a graph of many steps (a looped RK4 or the eighth-order steps) into one C
    function makes its compile time explode (a vectorized build of RK8 x 9 took minutes):
    such graphs keep their own structure for single runs, and their batches run their
    parts on the lanes (tests/test_friction_lanes.py)."""
    p = fx.Params.paper()
    ctrl = fx.ISTSMC.paper(p)
    est = fx.Sensor().estimator()
    sample = sample_graph._sample_function(ctrl, substeps, friction, est,
                                         integrator=integrator)
    assert engine._flattened(sample) is sample
    h = closed_loop._horizon(ctrl, substeps, True, friction, est, integrator=integrator)
    assert h.lanes() is not None
    small = sample_graph._sample_function(ctrl, 5, False, est)
    assert engine._flattened(small) is not small


def test_an_unrolled_graph_too_large_to_flatten_has_no_lanes(monkeypatch):
    """Steps unrolled into one graph have no loop to take apart: beyond the flattening
    limit, such a batch runs its plants one by one."""
    monkeypatch.setattr(engine, "_FLATTEN_MAX", 1000)
    p = fx.Params.paper()
    est = fx.Sensor().estimator()
    sample = sample_graph._sample_function(fx.ISTSMC.paper(p), 5, False, est)
    parts = lambda: sample_graph._sample_parts(fx.ISTSMC.paper(p), 5, False, est)  # noqa: E731
    assert parts() is None and engine._flattened(sample) is sample
    assert engine._lanes_driver(sample, parts) is None


def test_batch_takes_the_integrator_of_single_runs():
    p = fx.Params.paper()
    kw = dict(friction=fx.Friction(Fc=0.05, Fs=0.08, vs=0.1, Fv=0.005), integrator="rk4")
    batch = _assert_batch_is_single(_plants(p, 3), fx.STSMC.paper(p), SINES, 0.5, **kw)
    assert all(r.meta["integrator"] == "rk4" and r.meta["substeps"] == 80 for r in batch)
    default = fx.simulate_batch(_plants(p, 2), fx.STSMC.paper(p), SINES, 0.5, workers=1,
                                friction=kw["friction"])
    assert all((r.meta["integrator"], r.meta["substeps"]) == ("rk8", 9) for r in default)
    with pytest.raises(ValueError, match="integrator"):
        fx.simulate_batch(_plants(p, 2), fx.STSMC.paper(p), SINES, 0.5, integrator="euler")


def _assert_same_runs(got, want, what):
    assert len(got) == len(want), what
    for i, (a, b) in enumerate(zip(got, want)):
        assert (a.status, a.message) == (b.status, b.message), f"{what}, plant {i}"
        for k in FIELDS:
            np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=f"{what}, {k}, plant {i}")


def test_batches_in_two_threads_at_once_keep_their_own_runs():
    """Each call holds its own job: two threads' batches never see each other's runs."""
    import threading

    p = fx.Params.paper()
    plants = _plants(p, 10, seed=3)
    ctrls = {"STSMC": fx.STSMC.paper(p), "PID": fx.PID.paper()}
    singles = {k: [fx.simulate(pl, c, SINES, 0.5) for pl in plants] for k, c in ctrls.items()}
    for attempt in range(3):
        got, errors = {}, []
        barrier = threading.Barrier(len(ctrls))

        def run(kind):
            try:
                barrier.wait()
                got[kind] = fx.simulate_batch(plants, ctrls[kind], SINES, 0.5, workers=1)
            except BaseException as exc:  # reported below, in the test's thread
                errors.append((kind, exc))

        threads = [threading.Thread(target=run, args=(k,)) for k in ctrls]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=120)
        assert not errors, f"attempt {attempt}: {errors!r}"
        for kind in ctrls:
            _assert_same_runs(got[kind], singles[kind], f"attempt {attempt}, {kind}")


def test_a_summary_may_run_a_batch_itself():
    p = fx.Params.paper()
    plants, inner_plants = _plants(p, 3, seed=4), _plants(p, 2, seed=5)
    ctrl = fx.STSMC.paper(p)

    def summary(res):
        inner = fx.simulate_batch(inner_plants, ctrl, SINES, 0.2, workers=1,
                                  summary=lambda r: r.x[-1].tolist())
        return res.x[-1].tolist(), inner

    got = fx.simulate_batch(plants, ctrl, SINES, 0.5, workers=1, summary=summary)
    inner = [fx.simulate(pl, ctrl, SINES, 0.2).x[-1].tolist() for pl in inner_plants]
    assert got == [(fx.simulate(pl, ctrl, SINES, 0.5).x[-1].tolist(), inner) for pl in plants]


def _changes(p):
    """(controller before, its settings changed by replace, a fresh controller of them)."""
    implicit = dict(discretization="implicit")
    return {
        "lam-exponent": (fx.ISTSMC.paper(p, **implicit), dict(lam=-0.2, exponent=0.8),
                         fx.ISTSMC.paper(p, lam=-0.2, exponent=0.8, **implicit)),
        "Ts": (fx.ISTSMC.paper(p, **implicit), dict(Ts=0.005),
               fx.ISTSMC.paper(p, Ts=0.005, **implicit)),
        "discretization": (fx.ISTSMC.paper(p), dict(discretization="proper"),
                           fx.ISTSMC.paper(p, discretization="proper")),
    }


@pytest.mark.parametrize("change", ["lam-exponent", "Ts", "discretization"])
def test_a_replaced_controller_runs_its_new_law(change):
    """The law follows the controller's settings: a controller replaced with new settings
    after a run runs the law of its new settings, and leaves no stale loop for fresh
    controllers of them."""
    closed_loop._clear_caches()
    p = fx.Params.paper()
    ctrl, changes, fresh = _changes(p)[change]
    fx.simulate(p, ctrl, SINES, 2.0)  # builds (and caches) the law and loop of the old settings
    changed = ctrl.replace(**changes)
    assert changed.settings() == fresh.settings() and changed == fresh
    replaced = fx.simulate(p, changed, SINES, 2.0)
    built = fx.simulate(p, fresh, SINES, 2.0)
    _, _, reference = _changes(p)[change]
    python = fx.simulate(p, reference, SINES, 2.0, method="python")
    for what, res in (("replaced", replaced), ("fresh", built)):
        assert res.status == python.status == "ok", what
        np.testing.assert_allclose(res.x, python.x, rtol=0, atol=1e-12, err_msg=what)


_UNPICKLABLE_SUMMARY = r"""
import pickle
import sys

import flexexo as fx


class E(Exception):  # pickles, but does not unpickle: __init__ takes two arguments
    def __init__(self, a, b):
        super().__init__(a)


def summary(res):
    raise {kind}


p = fx.Params.paper()
plants = [p.replace(m2=p.m2 * f) for f in (1.0, 1.05)]
try:
    fx.simulate_batch(plants, fx.PID.paper(), fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5)),
                      0.1, workers=2, summary=summary)
except Exception as exc:
    print(type(exc).__name__ + ": " + str(exc))
"""


@pytest.mark.parametrize("kind, expected", [
    ("E('bad summary', 2)", "RuntimeError: summary raised E: bad summary (not picklable, so not "
                            "sent back as itself)"),
    ("KeyError('gone')", "KeyError: 'gone'")])
def test_a_summarys_exception_comes_back_from_the_workers(kind, expected):
    """An exception that cannot be unpickled would hang the pool: it comes back as a
    RuntimeError naming it; others come back as themselves."""
    import os
    import signal
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-c", _UNPICKLABLE_SUMMARY.format(kind=kind)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        out, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # the call and its worker processes
        proc.communicate()
        pytest.fail("simulate_batch hung on the summary's exception")
    assert proc.returncode == 0, err
    assert out.strip() == expected


def test_a_summarys_view_keeps_only_its_own_run():
    """A summary returning a view of its result (``r.x[-1]``) keeps that run's record
    alive, not the whole block's of runs side by side."""
    p = fx.Params.paper()
    plants = _plants(p, 9)
    got = fx.simulate_batch(plants, fx.STSMC.paper(p), SINES, 1.0, workers=1,
                            summary=lambda r: r.x[-1])
    roots = []
    for i, (x_end, plant) in enumerate(zip(got, plants)):
        alone = fx.simulate(plant, fx.STSMC.paper(p), SINES, 1.0)  # some are lost, and stop early
        record = len(alone.t) * fx.sim.layouts.RECORD.size * 8
        np.testing.assert_array_equal(x_end, alone.x[-1])
        root = x_end
        while root.base is not None:
            root = root.base
        assert root.nbytes <= record, f"plant {i}: {root.nbytes} bytes kept for a run of {record}"
        roots.append(id(root))
    assert len(set(roots)) == len(plants)
