"""A lost arm is lost: the loss criterion finds each of its events at the right sample, a run
that meets it stops with status "lost" and says why and when, on every path alike."""
import math

import numpy as np
import pytest

import flexexo as fx
from flexexo.sim.loss import DEFAULT_LOSS, LossCriterion, first_loss, loss_measures
from flexexo.reproduction.scenarios import sine_reference

TS = 0.01


def _signals(n=300):
    t = np.arange(n) * TS
    z = np.zeros((n, 2))
    return t, z.copy(), z.copy(), z.copy()


def test_an_error_held_over_the_limit_is_declared_after_the_stated_time():
    t, q, e, tau = _signals()
    e[100:, 1] = 1.01  # from t = 1 s on
    lost = first_loss(t, q, e, tau, np.inf)
    assert lost.index == 150 and lost.t == pytest.approx(1.5) and lost.since == pytest.approx(1.0)
    assert lost.reason == "|e2| > 1 rad for 0.5 s (since t = 1 s)"


def test_a_shorter_stretch_or_one_at_the_limit_is_not_a_loss():
    t, q, e, tau = _signals()
    e[100:149, 0] = 2.0       # 0.48 s over the limit, then back
    e[149:, 0] = 1.0          # at the limit, not above it
    assert first_loss(t, q, e, tau, np.inf) is None
    e[100:149, 0], e[150:200, 0] = 2.0, 2.0  # two stretches of 0.49 s with a break between
    assert first_loss(t, q, e, tau, np.inf) is None


def test_a_joint_past_its_range_is_lost_at_once():
    t, q, e, tau = _signals()
    q[37, 0] = -(math.pi + 1e-9)
    lost = first_loss(t, q, e, tau, np.inf)
    assert (lost.index, lost.since) == (37, pytest.approx(0.37))
    assert lost.reason.startswith("|q1| > 3.142 rad")


def test_a_torque_pinned_at_the_limit_for_the_stated_time_is_lost_and_never_without_a_limit():
    t, q, e, tau = _signals()
    tau[20:, 0] = -30.0
    lost = first_loss(t, q, e, tau, 30.0)
    assert lost.index == 120 and "|τ1| at the drive limit 30 N·m for 1 s" in lost.reason
    assert first_loss(t, q, e, tau, np.inf) is None
    assert first_loss(t, q, e, tau, [np.inf, 30.0]) is None  # the limit of the other joint


def test_the_earliest_event_decides():
    t, q, e, tau = _signals()
    e[0:, 0] = 1.5            # declared at 0.5 s
    q[30, 1] = 4.0            # at 0.3 s
    assert first_loss(t, q, e, tau, np.inf).index == 30


def test_loss_measures_read_the_same_limits():
    t, q, e, tau = _signals()
    e[100:160, 1] = 1.2
    tau[:25, 0] = 30.0
    theta = q.copy()
    theta[7, 1] = 0.4
    m = loss_measures(t, q, theta, e, tau, 30.0)
    assert m["longest_error_over_s"] == pytest.approx(0.60)
    assert m["longest_pinned_s"] == pytest.approx(0.25)
    assert m["max_windup_rad"] == pytest.approx(0.4) and m["max_abs_q_rad"] == 0.0


@pytest.mark.parametrize("field", ["joint_range", "error_limit", "error_time", "torque_time"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, "1", True])
def test_a_criterion_refuses_limits_that_are_not_positive_numbers(field, bad):
    with pytest.raises(ValueError, match=field):
        LossCriterion(**{field: bad})


@pytest.fixture(scope="module")
def losing_setup():
    """The distributed-mass arm under a point-mass controller: joint 1 sags far off its sine."""
    model = fx.Params.paper()
    return fx.Params.paper(links="rigid_body"), fx.ISTSMC.paper(model), sine_reference()


def test_a_run_that_loses_the_arm_stops_and_says_why_and_when(losing_setup):
    plant, ctrl, ref = losing_setup
    r = fx.simulate(plant, ctrl, ref, 20.0)
    assert r.status == "lost" and not r.ok
    assert r.message.startswith(f"lost at t = {r.meta['lost']['t']:.4g} s: |e1| > 1 rad for 0.5 s")
    k = len(r.t)  # the samples before the declaring one: the last 50 are all over the limit
    assert r.meta["lost"]["t"] == pytest.approx(k * TS)
    assert np.all(np.abs(r.error[-50:, 0]) > 1.0)
    whole = fx.simulate(plant, ctrl, ref, 20.0, loss=None)
    assert whole.status == "ok" and len(whole.t) == 2000  # the numbers alone stay finite
    np.testing.assert_array_equal(whole.x[:k], r.x)


def test_every_path_reports_the_same_loss(losing_setup):
    plant, ctrl, ref = losing_setup
    single = fx.simulate(plant, ctrl, ref, 20.0)
    python = fx.simulate(plant, ctrl, ref, 20.0, method="python")
    batch = fx.simulate_batch([plant, fx.Params.paper()], ctrl, ref, 20.0, workers=1)
    assert [batch[0].status, batch[1].status] == ["lost", "ok"]
    for r in (python, batch[0]):
        assert (r.status, r.message) == (single.status, single.message)
        np.testing.assert_array_equal(r.x, single.x)


def test_a_lost_run_survives_its_file(losing_setup, tmp_path):
    plant, ctrl, ref = losing_setup
    r = fx.simulate(plant, ctrl, ref, 20.0)
    back = fx.load_result(r.save(tmp_path / "lost.npz"))
    assert (back.status, back.message, back.meta["lost"]) == (r.status, r.message, r.meta["lost"])


def test_simulate_refuses_a_loss_that_is_not_a_criterion(losing_setup):
    plant, ctrl, ref = losing_setup
    with pytest.raises(ValueError, match="loss: expected a flexexo.LossCriterion or None"):
        fx.simulate(plant, ctrl, ref, 1.0, loss={"error_limit": 1.0})
    with pytest.raises(ValueError, match="loss"):
        fx.simulate_batch([plant], ctrl, ref, 1.0, loss=1.0, workers=1)


def test_a_run_lost_before_it_leaves_the_numerical_bounds_is_lost_then():
    """The earliest event decides: an arm lost by 4.5 s is lost then, not diverged at 15 s."""
    from flexexo.reproduction.scenarios import scenario
    a = scenario("distributed").assumptions
    ref = sine_reference()
    kwargs = dict(x0=a.start(ref, 0), **a.sim_kwargs(0))
    bounds_only = fx.simulate(a.plant(), a.istsmc(), ref, 20.0, loss=None, **kwargs)
    assert bounds_only.status == "diverged"
    past = int(np.flatnonzero(np.abs(bounds_only.x[:, :2]).max(axis=1) > math.pi)[0])
    assert past < len(bounds_only.t) - 100  # the arm passed ±π well before the bounds
    r = fx.simulate(a.plant(), a.istsmc(), ref, 20.0, **kwargs)
    assert r.status == "lost" and r.message.startswith("lost at t = ")
    b = bounds_only
    expected = first_loss(b.t, b.x[:, :2], b.error, b.tau, np.asarray(b.meta["tau_max"]))
    assert len(r.t) == expected.index <= past and r.meta["lost"]["t"] == expected.t
    assert r.meta["lost"]["reason"] == expected.reason
    np.testing.assert_array_equal(r.x, b.x[:expected.index])
