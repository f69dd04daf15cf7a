"""The horizon engine: chunking and decimation change nothing, memory stays bounded.

* A run cut into chunks of a few samples equals the same run in one chunk,
  bit for bit, on the compiled path and on the CasADi VM, with and without
  sensor noise (whose stream must not depend on the chunking).
* ``record_every=d`` keeps exactly the rows ``[::d]`` of the full record.
* A long run (T = 1e4 s, a million samples) runs under a 1 GiB address-space
  limit; a run whose records cannot fit is refused up front with a message
  that says how to decimate.
* A batch that asks only for a summary keeps memory flat in the number of runs.
"""
import dataclasses
import json
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import flexexo as fx
from flexexo import _compile
from flexexo.sim import _runs, engine, layouts, simulation
from flexexo.sim import sample_graph
from flexexo.sim import closed_loop

needs_cc = pytest.mark.skipif(_compile.find_compiler() is None, reason="no C compiler")


def _case4():
    p = fx.Params.paper()
    ref = fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5))
    return p, fx.ISTSMC.paper(p), ref


NOISY = fx.Sensor(counts_per_rev=4096 * 4, noise_std=1e-4, velocity="difference",
                  zero_offset=True, seed=3)


def _fields(res):
    return {k: getattr(res, k) for k in ("t", "x", "y", "tau", "tau_applied", "ref", "diag")}


def _assert_same(a, b, atol=0.0):
    assert a.status == b.status and a.message == b.message
    for k, arr in _fields(a).items():
        np.testing.assert_allclose(arr, getattr(b, k), rtol=0, atol=atol, err_msg=k)


@pytest.mark.parametrize("compile", [pytest.param(True, marks=needs_cc), False])
@pytest.mark.parametrize("sensor", [None, NOISY], ids=["exact", "noisy"])
def test_chunking_changes_nothing(monkeypatch, compile, sensor):
    p, ctrl, ref = _case4()
    whole = fx.simulate(p, ctrl, ref, T=1.0, sensor=sensor, compile=compile)
    monkeypatch.setattr(engine, "CHUNK", 7)  # 100 samples in 15 chunks, the last one short
    cut = fx.simulate(p, ctrl, ref, T=1.0, sensor=sensor, compile=compile)
    _assert_same(cut, whole)


def test_compiled_vm_and_python_loops_agree():
    p, ctrl, ref = _case4()
    a = fx.simulate(p, ctrl, ref, T=2.0, sensor=NOISY)
    b = fx.simulate(p, ctrl, ref, T=2.0, sensor=NOISY, compile=False)
    c = fx.simulate(p, ctrl, ref, T=2.0, sensor=NOISY, method="python")
    _assert_same(a, b, atol=1e-12)
    _assert_same(a, c, atol=1e-12)


@pytest.mark.parametrize("every", [1, 3, 7, 2000, 5000])
def test_record_every_keeps_every_dth_row(every):
    p, ctrl, ref = _case4()
    full = fx.simulate(p, ctrl, ref, T=20.0)
    dec = fx.simulate(p, ctrl, ref, T=20.0, record_every=every)
    for k, arr in _fields(dec).items():
        np.testing.assert_array_equal(arr, _fields(full)[k][::every], err_msg=k)
    assert dec.meta.get("record_every", 1) == every
    assert dec.status == "ok" and dec.message.startswith("completed 2000 samples to t = 20 s")


@pytest.mark.parametrize("method", ["compiled", "python"])
def test_decimated_divergence_reports_the_same_time(method):
    p = fx.Params.paper()
    ctrl = fx.STSMC.paper(model=p, surface="literal")  # the printed surface is unstable
    ref = fx.Reference(fx.Step(math.radians(20)), fx.Step(math.radians(20)))
    full = fx.simulate(p, ctrl, ref, T=20.0, method=method, loss=None)  # the bounds alone
    assert full.status == "diverged"
    dec = fx.simulate(p, ctrl, ref, T=20.0, method=method, record_every=4, loss=None)
    assert dec.message == full.message
    np.testing.assert_array_equal(dec.x, full.x[::4])


def test_python_loop_decimates_like_the_engine():
    p, ctrl, ref = _case4()
    a = fx.simulate(p, ctrl, ref, T=0.5, record_every=3)
    b = fx.simulate(p, ctrl, ref, T=0.5, record_every=3, method="python")
    _assert_same(a, b, atol=1e-12)


@pytest.mark.parametrize("bad", [0, -1, 1.5, "2", None, True])
def test_record_every_must_be_a_positive_integer(bad):
    p, ctrl, ref = _case4()
    with pytest.raises(ValueError, match=r"^record_every: expected an integer from 1 to "):
        fx.simulate(p, ctrl, ref, T=0.1, record_every=bad)


def test_a_run_too_large_for_memory_is_refused_with_the_decimation_to_use(monkeypatch):
    p, ctrl, ref = _case4()
    monkeypatch.setattr(_runs, "_available_memory", lambda: 100e6)
    with pytest.raises(ValueError, match=r"^T: expected a run whose records fit in memory") as info:
        fx.simulate(p, ctrl, ref, T=1e4)  # a million samples: about 0.28 GB of records
    msg = str(info.value)
    suggest = int(msg.split("record_every=")[1].split()[0])
    assert suggest > 1
    # The suggestion is enough: the same run, so decimated, passes the check.
    _runs._check_memory(10**6, suggest, 0.01)
    with pytest.raises(ValueError):
        _runs._check_memory(10**6, suggest - 1, 0.01)


#: A coarse encoder (1000 counts per revolution) on every angle, rates exact: the measured
#: angles are the state's rounded to the nearest count, so y differs from x.
COARSE = fx.Sensor(counts_per_rev=1000)


def test_the_record_layout_is_what_results_read():
    """The documented layout, written out by hand: x at 0–7, y at 8–15, tau at 16–17,
    tau_applied at 18–19, diag at 20–23; and each result field holds what its name says,
    told from the physics of the loop rather than from the layout."""
    p, ctrl, ref = _case4()
    fault = fx.ActuatorFault(0.05, (1.0, 0.5))  # joint 2 delivers half its torque from t = 0.05 s
    res = fx.simulate(p, ctrl, ref, T=0.1, sensor=COARSE, disturbances=[fault], tau_max=25.0)
    k = 7
    row = np.empty(24)
    row[0:8], row[8:16], row[16:18] = res.x[k], res.y[k], res.tau[k]
    row[18:20], row[20:24] = res.tau_applied[k], res.diag[k]
    packed = layouts.RECORD.pack(x=res.x[k], y=res.y[k], tau=res.tau[k],
                                 tau_applied=res.tau_applied[k], diag=res.diag[k])
    np.testing.assert_array_equal(packed, row)
    parts = layouts.RECORD.split(row)
    for name, field in (("x", res.x), ("y", res.y), ("tau", res.tau),
                        ("tau_applied", res.tau_applied), ("diag", res.diag)):
        np.testing.assert_array_equal(parts[name], field[k], err_msg=name)
    # y: the state's angles rounded to the encoder's count, its rates exact
    step = 2 * math.pi / 1000
    angles = list(layouts.ANGLES)
    np.testing.assert_allclose(res.y[:, angles], step * np.floor(res.x[:, angles] / step + 0.5),
                               rtol=0, atol=1e-15)
    assert np.all(np.abs(res.y[:, angles] - res.x[:, angles]) <= step / 2 + 1e-15)
    assert np.any(res.y[:, angles] != res.x[:, angles])
    np.testing.assert_array_equal(res.y[:, list(layouts.RATES)], res.x[:, list(layouts.RATES)])
    # tau_applied: the command through the fault's gain (joint 2 halved after 0.05 s), clamped
    gain = np.where(res.t[:, None] >= 0.05, [1.0, 0.5], 1.0)
    np.testing.assert_allclose(res.tau_applied, np.clip(gain * res.tau, -25.0, 25.0), rtol=1e-15)
    assert np.any(res.tau_applied != res.tau)
    # diag: the sliding variable of the measurement (not of the state), then z (0 at the start)
    np.testing.assert_allclose(res.diag[:, 0:2],
                               [fx.sliding_variable(y, r, ctrl.c, p) for y, r in zip(res.y, res.ref)],
                               rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(res.diag[0, 2:4], [0.0, 0.0])
    with pytest.raises(ValueError, match="^parts: expected the blocks"):
        layouts.RECORD.pack(x=res.x[0])


@pytest.mark.parametrize("compile", [pytest.param(True, marks=needs_cc), False])
@pytest.mark.parametrize("every", [3, 7, 10])
def test_decimation_counts_samples_across_chunks(monkeypatch, compile, every):
    """record_every counts the run's samples, not each chunk's: chunks of 7 samples with
    every = 3 (not a divisor of 7), 7 and 10 keep exactly the full run's rows [::every]."""
    p, ctrl, ref = _case4()
    full = fx.simulate(p, ctrl, ref, T=1.0, sensor=NOISY, compile=compile)
    monkeypatch.setattr(engine, "CHUNK", 7)  # 100 samples in 15 chunks, the last one short
    dec = fx.simulate(p, ctrl, ref, T=1.0, sensor=NOISY, compile=compile, record_every=every)
    assert len(dec.t) == len(range(0, 100, every))
    for k, arr in _fields(dec).items():
        np.testing.assert_array_equal(arr, _fields(full)[k][::every], err_msg=k)


def test_result_columns_are_the_measurements_under_a_coarse_encoder(tmp_path):
    """y_* columns (DataFrame and CSV) are the measurements, not the state."""
    p, ctrl, ref = _case4()
    res = fx.simulate(p, ctrl, ref, T=0.1, sensor=COARSE)
    assert np.any(res.y != res.x)
    cols = res.columns()
    np.testing.assert_array_equal(cols["y_q1 [rad]"], res.y[:, 0])
    np.testing.assert_array_equal(cols["y_theta2 [rad]"], res.y[:, 5])
    np.testing.assert_array_equal(cols["q1 [rad]"], res.x[:, 0])
    names = [n for n in cols if n.startswith("y_")]
    assert len(names) == 8
    np.testing.assert_array_equal(np.column_stack([cols[n] for n in names]), res.y)
    csv = res.to_csv(tmp_path / "run.csv")
    header = csv.read_text(encoding="utf-8").splitlines()[0].split(",")
    data = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    got = data[:, [header.index(n) for n in names]]
    np.testing.assert_allclose(got, res.y, rtol=1e-15, atol=0)
    np.testing.assert_allclose(data[:, [header.index(n) for n in ("q1 [rad]", "theta1 [rad]")]],
                               res.x[:, [0, 4]], rtol=1e-15, atol=0)
    pd = pytest.importorskip("pandas")
    df = res.to_pandas()
    assert isinstance(df, pd.DataFrame)
    np.testing.assert_array_equal(df[names].to_numpy(), res.y)


_LONG_RUN = textwrap.dedent("""
    import json, resource, sys, numpy as np
    limit = int(sys.argv[1])
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    import flexexo as fx
    p = fx.Params.paper()
    ref = fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5))
    T, every = float(sys.argv[2]), int(sys.argv[3])
    try:
        res = fx.simulate(p, fx.ISTSMC.paper(p), ref, T=T, record_every=every)
    except ValueError as e:
        print(json.dumps({"error": str(e)}))
        sys.exit(0)
    late = res.t >= 5.0
    print(json.dumps({"status": res.status, "rows": len(res.t), "t_end": float(res.t[-1]),
                      "max_err": float(np.abs(res.error[late]).max()),
                      "maxrss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}))
""")


def _long_run(limit, T, every):
    proc = subprocess.run([sys.executable, "-c", _LONG_RUN, str(limit), str(T), str(every)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


GiB = 2**30


@pytest.mark.slow
def test_a_million_samples_run_within_one_gib():
    out = _long_run(GiB, 1e4, 1)  # every sample kept: about 0.28 GB of records
    assert "error" not in out, out["error"]
    assert out["status"] == "ok" and out["rows"] == 10**6
    assert out["t_end"] == pytest.approx(1e4 - 0.01)
    assert out["max_err"] < math.radians(1.0)  # still tracking after three hours of simulated time
    assert out["maxrss"] <= GiB


def test_a_run_beyond_the_address_space_limit_is_refused_up_front():
    out = _long_run(GiB, 1e5, 1)  # ten million samples: 2.8 GB of records
    assert out.get("error", "").startswith("T: expected a run whose records fit in memory"), out
    assert "record_every=" in out["error"]


def test_batch_summary_equals_summary_of_simulate():
    p, ctrl, ref = _case4()
    arms = [dataclasses.replace(p, m2=p.m2 * f) for f in (0.9, 1.0, 1.1, 1.3)]
    summary = lambda res: (res.status, float(np.abs(res.error).max()), res.x[-1].tolist())  # noqa: E731
    got = fx.simulate_batch(arms, ctrl, ref, T=2.0, workers=2, summary=summary)
    assert got == [summary(fx.simulate(a, ctrl, ref, T=2.0)) for a in arms]


def test_batch_records_every_dth_row_like_simulate():
    p, ctrl, ref = _case4()
    arms = [dataclasses.replace(p, m1=p.m1 * f) for f in (1.0, 1.2)]
    got = fx.simulate_batch(arms, ctrl, ref, T=2.0, workers=2, record_every=5)
    for arm, res in zip(arms, got):
        _assert_same(res, fx.simulate(arm, ctrl, ref, T=2.0, record_every=5))


def test_batch_summary_must_be_callable():
    p, ctrl, ref = _case4()
    with pytest.raises(ValueError, match=r"^summary: expected a callable"):
        fx.simulate_batch([p], ctrl, ref, T=0.1, summary="rmse")


_BIG_BATCH = textwrap.dedent("""
    import dataclasses, json, resource, numpy as np
    import flexexo as fx
    p = fx.Params.paper()
    ref = fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5))
    rng = np.random.default_rng(0)
    arms = [dataclasses.replace(p, m2=p.m2 * f) for f in rng.uniform(0.8, 1.2, 10000)]
    out = fx.simulate_batch(arms, fx.ISTSMC.paper(p), ref, T=1.0, workers=2,
                            summary=lambda r: float(np.abs(r.error).max()))
    rss = lambda who: resource.getrusage(who).ru_maxrss * 1024
    print(json.dumps({"n": len(out), "finite": bool(np.all(np.isfinite(out))),
                      "parent": rss(resource.RUSAGE_SELF),
                      "children": rss(resource.RUSAGE_CHILDREN)}))
""")


@pytest.mark.slow
def test_ten_thousand_summary_runs_stay_under_1_5_gib():
    proc = subprocess.run([sys.executable, "-c", _BIG_BATCH], capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["n"] == 10000 and out["finite"]
    # The sum of the largest parent and the largest child is a bound on the two workers'
    # and the parent's total only when doubled for the second child.
    assert out["parent"] + 2 * out["children"] <= 1.5 * GiB, out


def test_a_law_is_built_from_its_structure_alone():
    """Controllers of one structure share one law, whatever their gains and models; the
    compiled loop keyed by that structure therefore runs the right law."""
    p = fx.Params.paper()
    heavy = dataclasses.replace(p, m2=2 * p.m2)
    pairs = [(fx.ISTSMC.paper(p), fx.ISTSMC(fx.paper.surface_gains("triple_pole"), 80.0, 900.0,
                                             -0.3, 0.01, heavy)),
             (fx.STSMC.paper(model=p), fx.STSMC.paper(model=heavy)),
             (fx.PID.paper(), fx.PID(1.0, 2.0, 3.0, Ts=0.01))]
    for a, b in pairs:
        if a.structure() == b.structure():
            assert a.law is b.law
            assert a.law.serialize() == type(a)._law_for(a.structure()).serialize()
    # λ is an input of the explicit law, and shapes the implicit ones (their solver's steps)
    other = fx.ISTSMC.paper(p, lam=-0.2)
    assert other.structure() == pairs[0][0].structure() and other.law is pairs[0][0].law
    imp = [fx.ISTSMC.paper(p, lam=lam, discretization="implicit") for lam in (-0.4, -0.2)]
    assert imp[0].structure() != imp[1].structure()
    assert imp[0].law.serialize() != imp[1].law.serialize()


def test_controllers_differing_only_in_gains_share_one_loop_and_differ_in_results():
    p, ctrl, ref = _case4()
    closed_loop._clear_caches()
    a = fx.simulate(p, ctrl, ref, T=1.0)
    stiffer = fx.ISTSMC(ctrl.c, 2 * ctrl.k1, 2 * ctrl.k2, ctrl.lam, ctrl.Ts, p)
    b = fx.simulate(p, stiffer, ref, T=1.0)
    assert len(closed_loop._HORIZONS) == 1
    assert not np.allclose(a.tau, b.tau, rtol=0, atol=1e-6)
    fresh = fx.ISTSMC(ctrl.c, 2 * ctrl.k1, 2 * ctrl.k2, ctrl.lam, ctrl.Ts, p)
    closed_loop._clear_caches()
    np.testing.assert_array_equal(fx.simulate(p, fresh, ref, T=1.0).tau, b.tau)


def test_the_compiled_graph_is_flattened_with_shared_subexpressions_and_the_same_floats():
    p, ctrl, ref = _case4()
    sample = sample_graph._sample_function(ctrl, 5, False, fx.Sensor().estimator())
    flat = engine._flattened(sample)
    assert flat.n_instructions() < 0.8 * sample.expand().n_instructions()
    rng = np.random.default_rng(4)
    x0 = fx.rest_state([0.2, -0.3], p)
    U = np.column_stack([ref.at(np.zeros(1)), rng.normal(0, 1e-4, (1, 4)), np.ones((1, 2)),
                         np.zeros((1, 4))])[0]
    xa = closed_loop._initial_augmented_state(ctrl, x0, U, fx.Sensor())
    xa[8:10] = [0.3, -0.1]  # some integral state z
    P = closed_loop._settings_vector(p, ctrl, None, fx.Sensor(velocity="difference"),
                                    np.full(2, np.inf))
    for a, b in zip(sample(xa, U, P), flat(xa, U, P)):
        np.testing.assert_array_equal(np.array(a), np.array(b))


def test_a_looped_graph_is_not_unrolled():
    p, ctrl, _ = _case4()
    sample = sample_graph._sample_function(ctrl, 80, True, fx.Sensor().estimator())
    assert engine._flattened(sample) is sample


def test_batch_checks_every_plant_and_every_start():
    p, ctrl, ref = _case4()
    with pytest.raises(ValueError, match=r"^plants: expected a sequence of flexexo.Params, got str at index 2"):
        fx.simulate_batch([p, p, "arm"], ctrl, ref, T=0.1)
    # A plant whose springs are so soft that its rest state lies outside the angle bound.
    soft = dataclasses.replace(p, K1=1e-3, K2=1e-3)
    with pytest.raises(ValueError, match=r"^x0 of plants\[1\] \(at rest at q_r\(0⁻\)\): expected angles"):
        fx.simulate_batch([p, soft], ctrl, ref, T=0.1)


def test_batch_results_do_not_share_their_metadata():
    p, ctrl, ref = _case4()
    a, b = fx.simulate_batch([p, p], ctrl, ref, T=0.1, workers=1)
    a.meta["controller"]["k1"] = -1.0
    assert b.meta["controller"]["k1"] == ctrl.k1


def test_shared_inputs_follow_every_setting_they_depend_on():
    p, ctrl, ref = _case4()
    base = fx.simulate(p, ctrl, ref, T=1.0, sensor=NOISY)
    other_seed = fx.simulate(p, ctrl, ref, T=1.0, sensor=NOISY.with_seed(4))
    other_ref = fx.simulate(p, ctrl, fx.Reference(fx.Sine(-0.26, 0.6), fx.Sine(0.35, 0.5)), T=1.0,
                            sensor=NOISY)
    fault = fx.simulate(p, ctrl, ref, T=1.0, sensor=NOISY,
                        disturbances=[fx.ActuatorFault(0.5, (1.0, 1.5))])
    assert not np.array_equal(base.y, other_seed.y)
    assert not np.array_equal(base.ref, other_ref.ref)
    assert not np.array_equal(base.tau_applied, fault.tau_applied)
    again = fx.simulate(p, ctrl, ref, T=1.0, sensor=NOISY)
    _assert_same(again, base)
    again.ref[:] = 0.0  # a result's arrays are its own: the shared inputs are not touched
    _assert_same(fx.simulate(p, ctrl, ref, T=1.0, sensor=NOISY), base)
