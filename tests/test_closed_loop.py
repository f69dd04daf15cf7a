"""The closed loop as one value, :class:`flexexo.sim.closed_loop.ClosedLoop`, and its results.

* ``ClosedLoop(...).run`` is ``simulate`` bit for bit, and the loop around
  another plant runs as the batch runs that plant;
* ``structure()`` (what is compiled) changes exactly when a compiled-in setting
  does, ``settings()`` (the run-time vector) exactly when a run-time input does;
* the PID scan's sample map is the loop's own sample function;
* the sample time is the controller's alone: another ``Ts`` gives another time
  grid, with no other argument;
* a result knows its own signals (its diagnostics' labels), plots itself, and a
  batch's results are a list that plots and tabulates them.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import flexexo as fx
from flexexo.analysis import pid_scan as ps
from flexexo.control.differentiators import FilteredDifference
from flexexo.sim import layouts
from flexexo.sim.closed_loop import ClosedLoop
from flexexo.sim.results import DIAG_LABELS, SimulationResult, SimulationResultList
from flexexo.sim.sample_graph import DEFAULT_INTEGRATOR, INTEGRATOR_SUBSTEPS

P = fx.Params.paper()
SINES = fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5))
ARRAYS = ("t", "x", "y", "tau", "tau_applied", "ref", "diag")


def _same(a: SimulationResult, b: SimulationResult, method: bool = True) -> None:
    for name in ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape and x.tobytes() == y.tobytes(), name
    assert (a.status, a.message, a.diag_labels) == (b.status, b.message, b.diag_labels)
    ma, mb = dict(a.meta), dict(b.meta)
    if not method:
        ma.pop("method"), mb.pop("method")
    assert ma == mb


# -- one loop, three entry points ---------------------------------------------------------

@pytest.mark.parametrize("loop_kw, run_kw", [
    ({}, {}),
    ({"sensor": fx.Sensor(noise_std=1e-4, seed=3, velocity="difference"), "tau_max": 4.0,
      "disturbances": [fx.ExternalTorque(0.3, 0.6, [0.0, 0.5, 0.0, 0.0])]}, {"record_every": 3}),
    ({"substeps": 7, "bounds": (10.0, 100.0), "loss": None}, {"method": "python"}),
])
def test_a_loop_runs_as_simulate_runs_it(loop_kw, run_kw):
    ctrl = fx.ISTSMC.paper(P)
    got = ClosedLoop(P, ctrl, **loop_kw).run(SINES, 1.0, **run_kw)
    want = fx.simulate(P, ctrl, SINES, 1.0, **loop_kw, **run_kw)
    _same(got, want)


def test_the_loop_around_another_plant_runs_as_the_batch_runs_that_plant():
    ctrl = fx.ISTSMC.paper(P)
    plants = [dataclasses.replace(P, m2=P.m2 * f) for f in (1.0, 1.05, 0.9)]
    loop = ClosedLoop(P, ctrl, sensor=fx.Sensor(noise_std=1e-4, seed=1), tau_max=(5.0, 3.0))
    batch = fx.simulate_batch(plants, ctrl, SINES, 1.0, workers=1, sensor=loop.sensor,
                              tau_max=(5.0, 3.0))
    for plant, res in zip(plants, batch):
        _same(dataclasses.replace(loop, plant=plant).run(SINES, 1.0), res, method=False)


def test_a_loop_is_checked_with_simulates_messages():
    with pytest.raises(ValueError, match=r"^sensor: expected a flexexo Sensor, got str"):
        ClosedLoop(P, fx.ISTSMC.paper(P), sensor="exact")
    with pytest.raises(ValueError, match=r"^tau_max: expected positive limits"):
        ClosedLoop(P, fx.ISTSMC.paper(P), tau_max=-1.0)
    loop = ClosedLoop(P, fx.ISTSMC.paper(P))
    with pytest.raises(ValueError, match=r"^T: expected a horizon of at least one sample time"):
        loop.run(SINES, 0.001)


# -- what is compiled, what is an input ----------------------------------------------------

FRICTIONS = {"none": None, "a": fx.Friction(Fc=0.1, Fs=0.2), "b": fx.Friction(Fc=0.2, Fs=0.3)}
VELOCITIES = {"exact": "exact", "difference": "difference", "filtered": FilteredDifference(Tf=0.02)}

KNOBS = st.fixed_dictionaries({
    "discretization": st.sampled_from(["euler", "implicit"]),
    "lam": st.sampled_from([-0.3, -0.2]),
    "Ts": st.sampled_from([0.01, 0.005]),
    "k1": st.sampled_from([1.0, 1.5]),
    "m2": st.sampled_from([1.0, 1.1]),
    "friction": st.sampled_from(sorted(FRICTIONS)),
    "velocity": st.sampled_from(sorted(VELOCITIES)),
    "counts": st.sampled_from([None, 4096]),
    "tau_max": st.sampled_from([None, 5.0]),
    "substeps": st.sampled_from([None, 7]),
    "integrator": st.sampled_from([None, "rk8"]),
})


def _loop(k) -> ClosedLoop:
    base = fx.ISTSMC.paper(P)
    ctrl = base.replace(discretization=k["discretization"], lam=k["lam"], Ts=k["Ts"],
                        k1=base.k1 * k["k1"])
    return ClosedLoop(dataclasses.replace(P, m2=P.m2 * k["m2"]), ctrl,
                      sensor=fx.Sensor(counts_per_rev=k["counts"],
                                       velocity=VELOCITIES[k["velocity"]]),
                      friction=FRICTIONS[k["friction"]], tau_max=k["tau_max"],
                      substeps=k["substeps"], integrator=k["integrator"])


def _compiled_in(k) -> tuple:
    """What the test says is compiled: the law's form, the integration, friction, the estimator."""
    case = "smooth" if k["friction"] == "none" else "friction"
    integrator = k["integrator"] or DEFAULT_INTEGRATOR[case]
    law = (k["discretization"], None if k["discretization"] == "euler" else k["lam"])
    return (law, k["substeps"] or INTEGRATOR_SUBSTEPS[integrator][case], integrator,
            k["friction"] != "none", k["velocity"] == "filtered")


def _run_time(k) -> tuple:
    """What the test says is a run-time input: plant, gains, λ, Ts, friction, sensor, limit."""
    return (k["lam"], k["Ts"], k["k1"], k["m2"], k["friction"], k["velocity"] != "exact",
            k["counts"], k["tau_max"])


@settings(max_examples=80, deadline=None)
@given(KNOBS, KNOBS)
def test_structure_changes_exactly_when_a_compiled_in_setting_does(a, b):
    assert (_loop(a).structure() == _loop(b).structure()) == (_compiled_in(a) == _compiled_in(b))


@settings(max_examples=80, deadline=None)
@given(KNOBS, KNOBS)
def test_settings_change_exactly_when_a_run_time_input_does(a, b):
    same = np.array_equal(_loop(a).settings(), _loop(b).settings())
    assert same == (_run_time(a) == _run_time(b))


# -- the PID scan runs the loop's own sample function --------------------------------------

@pytest.mark.parametrize("reading", [("degree", "joint", "none", "parallel", "vertical"),
                                     ("radian", "motor", "point_mass", "ideal", "vertical")])
def test_the_scans_sample_map_is_the_loops_sample_function(reading, rng):
    pid = ps.pid_for_reading(*reading)
    loop = ClosedLoop(P, pid, integrator="rk4", substeps=5)
    F, sample = ps.sample_map(pid), loop.sample_function()
    aug, cfg = loop.augmented_layout(), layouts.settings(len(pid.constants()))
    for _ in range(3):
        z, r = 0.3 * rng.normal(size=14), 0.3 * rng.normal(size=10)
        k = pid.constants() * (1 + 0.1 * rng.normal(size=len(pid.constants())))
        k[-1] = pid.Ts
        Pv = loop.settings()
        Pv[cfg.slice("controller")] = k
        u = layouts.INPUT.pack(r=r, noise=np.zeros(4), gain=np.ones(2), w=np.zeros(4))
        xa = np.concatenate([z, np.zeros(aug.size - 14)])
        want = np.array(sample(xa, u, Pv)[0]).ravel()[:14]
        got = np.array(F(z, r, k, P.to_vector())).ravel()
        assert got.tobytes() == want.tobytes()


# -- the sample time lives in the controller ------------------------------------------------

@pytest.mark.parametrize("Ts", [0.005, 0.02])
def test_another_controller_sample_time_gives_another_time_grid(Ts):
    ctrl = fx.ISTSMC.paper(P).replace(Ts=Ts)
    res = ClosedLoop(P, ctrl).run(SINES, 1.0, record_every=2)
    assert len(res.t) == round(1.0 / Ts / 2) and res.meta["Ts"] == Ts
    np.testing.assert_array_equal(res.t, np.arange(len(res.t)) * 2 * Ts)
    np.testing.assert_array_equal(res.ref, SINES.at(res.t))
    [batch] = fx.simulate_batch([P], ctrl, SINES, 1.0, workers=1, record_every=2)
    assert batch.t.tobytes() == res.t.tobytes()
    py = ClosedLoop(P, ctrl).run(SINES, 0.2, method="python")
    assert py.x.tobytes() == ClosedLoop(P, ctrl).run(SINES, 0.2).x.tobytes()


def test_the_scans_exact_discretization_takes_the_pids_sample_time():
    pid = fx.PID.paper(Ts=0.005)
    rk4 = ps.spectral_radius(ps.sampled_loop_matrix(P, pid, [0.0, 0.0]))
    exact = ps.spectral_radius(ps.sampled_loop_matrix(P, pid, [0.0, 0.0], method="exact"))
    assert abs(rk4 - exact) < 1e-4 * rk4
    with pytest.raises(TypeError):
        ps.sampled_loop_matrix(P, pid, [0.0, 0.0], Ts=0.005)  # no second sample time to pass


# -- a result knows its signals --------------------------------------------------------------

def test_a_result_has_s_and_z_as_its_own_labels_say(tmp_path):
    pid_run = fx.simulate(P, fx.PID.paper(), SINES, 0.3, loss=None)
    smc_run = fx.simulate(P, fx.ISTSMC.paper(P), SINES, 0.3)
    assert pid_run.diag_labels == DIAG_LABELS["pid"] and pid_run.s is None and pid_run.z is None
    assert smc_run.diag_labels == DIAG_LABELS["sliding"]
    np.testing.assert_array_equal(smc_run.s, smc_run.diag[:, 0:2])
    np.testing.assert_array_equal(smc_run.z, smc_run.diag[:, 2:4])
    # the labels, not the metadata, decide
    relabelled = dataclasses.replace(smc_run, diag_labels=DIAG_LABELS["pid"])
    assert relabelled.s is None and "diag_e1 [rad]" in relabelled.columns()
    # a file (whose format holds no labels) gives them back from the controller it names
    for res in (pid_run, smc_run):
        back = fx.load_result(res.save(tmp_path / f"{res.meta['controller']['kind']}.npz"))
        assert back.diag_labels == res.diag_labels
        assert list(back.columns()) == list(res.columns())


def test_a_result_plots_its_angles_errors_and_torques():
    import matplotlib.pyplot as plt

    res = fx.simulate(P, fx.ISTSMC.paper(P), SINES, 0.5)
    ax = res.plot(joints=(1,), label="ISTSMC")
    try:
        assert ax.shape == (3, 1)
        labels = [line.get_label() for line in ax[0, 0].get_lines()]
        assert labels == ["reference", "ISTSMC"]
        ref, q = ax[0, 0].get_lines()
        # the reference over the run's samples, then on to the horizon (0.5 s) on their grid
        n = len(res.t)
        np.testing.assert_allclose(ref.get_ydata()[:n], np.degrees(res.q_ref[:, 1]))
        assert ref.get_xdata()[-1] == pytest.approx(0.5)
        np.testing.assert_allclose(q.get_ydata(), np.degrees(res.q[:, 1]))
        np.testing.assert_allclose(ax[1, 0].get_lines()[0].get_ydata(), np.degrees(res.error[:, 1]))
        np.testing.assert_allclose(ax[2, 0].get_lines()[0].get_ydata(), res.tau[:, 1])
        with pytest.raises(ValueError, match="joints: expected a sequence of 0 and 1"):
            res.plot(joints=(2,))
    finally:
        plt.close("all")


def test_a_batch_returns_a_list_of_results_that_plots_and_tabulates():
    import matplotlib.pyplot as plt

    plants = [P, dataclasses.replace(P, m2=1.2 * P.m2)]
    runs = fx.simulate_batch(plants, fx.ISTSMC.paper(P), SINES, 0.5, workers=1)
    assert isinstance(runs, SimulationResultList) and isinstance(runs, list)
    assert len(runs) == 2 and isinstance(runs[0], SimulationResult)
    assert runs == [runs[0], runs[1]] and list(iter(runs)) == [runs[0], runs[1]]
    assert isinstance(runs[:1], SimulationResultList) and runs[:1] == [runs[0]]
    assert runs.statuses == ["ok", "ok"] and runs.ok
    assert repr(runs) == "SimulationResultList(2 runs: 2 ok)"
    df = runs.to_pandas()
    assert df.shape == (sum(len(r.t) for r in runs), len(runs[0].columns()))
    assert df.index.names == ["run", "t [s]"] and df.attrs["statuses"] == ["ok", "ok"]
    np.testing.assert_array_equal(df.loc[1]["q2 [rad]"].to_numpy(), runs[1].q[:, 1])
    ax = runs.plot(labels=["nominal", "heavy"])
    try:
        assert ax.shape == (3, 2)
        assert [ln.get_label() for ln in ax[0, 1].get_lines()] == ["reference", "nominal", "heavy"]
    finally:
        plt.close("all")
    # with a summary: plain values, as before
    assert fx.simulate_batch(plants, fx.ISTSMC.paper(P), SINES, 0.5, workers=1,
                             summary=lambda r: r.status) == ["ok", "ok"]
    with pytest.raises(ValueError, match="results: expected SimulationResult items"):
        SimulationResultList([1])
