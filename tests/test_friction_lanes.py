"""Friction batches on the vector lanes (:func:`flexexo.sim.lanes.looped_source`).

A sample whose integration is a loop (friction's default, 9 eighth-order steps, or
its 80 classical ones) is too large to flatten; its batch runs it in parts, the
law's part, the right-hand side and each stage's point, looped over stages and
steps in C. These tests check that

* the parts, run one after the other, compute the sample (on CasADi's VM);
* such a sample has a batch driver, and a batch takes it rather than running its
  plants one by one;
* each plant of such a batch gives every float of every record that it gives run
  alone, for both integrators, with a plant that diverges and one that is lost
  among them, sensor noise, quantization and decimation.
"""
import dataclasses

import numpy as np
import pytest

import flexexo as fx
from flexexo import _compile
from flexexo.sim import closed_loop, engine, lanes, layouts, sample_graph

pytestmark = pytest.mark.skipif(_compile.find_compiler() is None, reason="no C compiler")

SINES = fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5))
FIELDS = ("t", "x", "y", "tau", "tau_applied", "ref", "diag")
FRICTION = fx.Friction(Fc=0.05, Fs=0.08, vs=0.1, Fv=0.005)
#: The looped integrations with friction: the default and the classical one.
LOOPED = [("rk8", 9), ("rk4", 80)]


def _plants(p):
    """Five arms, each with other masses and springs; under Table 2's gains the fourth
    diverges (t = 0.33 s) and the fifth is lost (its joint passes π, t = 0.77 s)."""
    rng = np.random.default_rng(11)
    arms = [dataclasses.replace(p, m2=p.m2 * f, K1=p.K1 * g, m1=p.m1 * h)
            for f, g, h in rng.uniform(0.9, 1.1, (3, 3))]
    return arms + [dataclasses.replace(p, m2=p.m2 * 5.0), dataclasses.replace(p, m2=p.m2 * 3.0)]


def _bits(a):
    return np.ascontiguousarray(a).tobytes()


@pytest.mark.parametrize("integrator, substeps", LOOPED)
def test_the_parts_compute_the_sample(integrator, substeps):
    """Head, then each step's stages and update, give the sample's floats (CasADi's VM)."""
    p = fx.Params.paper()
    ctrl = fx.ISTSMC.paper(p)
    est = fx.Sensor(velocity="difference").estimator()
    sample = sample_graph._sample_function(ctrl, substeps, True, est, integrator)
    parts = sample_graph._sample_parts(ctrl, substeps, True, est, integrator)
    assert parts.steps == substeps and len(parts.stages) == sample_graph._STEPS[integrator][1]
    rng = np.random.default_rng(2)
    loop = fx.ClosedLoop(p, ctrl, friction=FRICTION, sensor=fx.Sensor(velocity="difference"),
                         integrator=integrator)
    P = loop.settings()
    for _ in range(3):
        xa = rng.normal(0.0, 0.3, sample.size1_in(0))
        u = rng.normal(0.0, 0.3, sample.size1_in(1))
        want_xa, want_rec = (np.array(v, dtype=float).ravel() for v in sample(xa, u, P))
        step_in, rest, rec = (np.array(v, dtype=float).ravel() for v in parts.head(xa, u, P))
        blocks = layouts.STEP.split(step_in)
        x, Ts = blocks["x"], blocks["Ts"]
        rhs_in = [blocks[b] for b, _ in layouts.STEP.blocks[1:-1]]
        for _ in range(parts.steps):
            ks = []
            for stage in parts.stages:
                xj = np.array(stage(x, Ts, *ks), dtype=float).ravel()
                ks.append(np.array(parts.rhs(xj, *rhs_in), dtype=float).ravel())
            x = np.array(parts.update(x, Ts, *ks), dtype=float).ravel()
        assert _bits(np.concatenate([x, rest])) == _bits(want_xa)
        assert _bits(rec) == _bits(want_rec)


def test_an_unrolled_sample_has_no_parts():
    p = fx.Params.paper()
    assert sample_graph._sample_parts(fx.ISTSMC.paper(p), 5, True, integrator="rk4") is None


@pytest.mark.parametrize("integrator, substeps", LOOPED)
def test_a_friction_batch_takes_the_lanes(monkeypatch, integrator, substeps):
    p = fx.Params.paper()
    ctrl = fx.STSMC.paper(p)
    h = closed_loop._horizon(ctrl, substeps, True, True, fx.Sensor().estimator(),
                             integrator=integrator)
    assert engine._flattened(h.sample) is h.sample  # too large to flatten whole ...
    assert h.lanes() is not None  # ... but it has a lane form, from its parts

    def alone(*args, **kwargs):
        raise AssertionError("a batch of several plants ran them one by one")

    monkeypatch.setattr(engine, "run_chunked", alone)
    runs = fx.simulate_batch(_plants(p)[:3], ctrl, SINES, 0.2, workers=1, friction=FRICTION,
                             integrator=integrator)
    assert [r.meta["method"] for r in runs] == ["compiled-batch"] * 3
    assert all(r.meta["substeps"] == substeps for r in runs)


@pytest.mark.parametrize("integrator, substeps", LOOPED)
def test_a_friction_batch_equals_single_runs_bit_for_bit(integrator, substeps):
    p = fx.Params.paper()
    ctrl = fx.ISTSMC.paper(p)
    sensor = fx.Sensor(counts_per_rev=16384, noise_std=2e-4, velocity="difference", seed=5)
    kw = dict(sensor=sensor, friction=FRICTION, integrator=integrator, record_every=2)
    plants = _plants(p)
    batch = fx.simulate_batch(plants, ctrl, SINES, 2.0, workers=1, **kw)
    statuses = []
    for i, (plant, got) in enumerate(zip(plants, batch)):
        want = fx.simulate(plant, ctrl, SINES, 2.0, **kw)
        assert (got.status, got.message) == (want.status, want.message), i
        for k in FIELDS:
            assert _bits(getattr(got, k)) == _bits(getattr(want, k)), f"{k}, plant {i}"
        statuses.append(got.status)
    assert statuses[:3] == ["ok"] * 3 and statuses[3] == "diverged" and statuses[4] == "lost"


def test_a_part_without_a_lane_form_leaves_the_batch_to_single_runs(monkeypatch):
    """A statement the rewriting does not know, in any part, means no lane form (not a
    wrong one): the batch then runs its plants one by one, with the same results."""
    p = fx.Params.paper()
    ctrl = fx.PID.paper()
    h = closed_loop._horizon(ctrl, 9, True, True, fx.Sensor().estimator(), integrator="rk8")
    real = lanes.lane_function

    def refuse_the_update(source, fn="casadi_f0", name="fx_lanes", shared=(1,)):
        if name == "fx_update":
            raise ValueError("internal: no lane form for the statement 'w[0]=1.;'")
        return real(source, fn, name, shared)

    monkeypatch.setattr(lanes, "lane_function", refuse_the_update)
    assert engine._lanes_driver(h.sample, h.parts) is None
