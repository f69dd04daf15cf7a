"""Property-based tests (Hypothesis) over the public entry points of flexexo.

Two properties, over one table of entry points (``ENTRIES``):

* valid inputs, drawn from the documented ranges, give finite output of the
  documented shape;
* one bad argument (NaN, ±inf, a wrong length or ndim, a string, None, an
  unknown option), every other argument valid, raises ``ValueError`` whose
  message names the argument (starts with its name, or contains ``name:``).

Known deviations are marked ``xfail(strict=True)`` in ``XFAIL``: they document
bugs in the package, which this file does not fix.

Bounded: derandomized, no example database, no shrinking phase (a failing
example is reported as drawn), few examples per case; ``simulate`` runs only
short horizons at the sample times in ``SAMPLE_TIMES``, on both paths: the
compiled loop (``compile=True``, the C driver called through ctypes) and
CasADi's VM. Its integers include values at and past 2**31, 2**63 and 2**64,
where C's ``long long`` ends (ctypes would wrap them silently).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from flexexo.control import ISTSMC, PID, STSMC
from flexexo.control.differentiators import FilteredDifference, LevantDifferentiator, estimate
from flexexo.analysis import metrics
from flexexo.model import dynamics as model
from flexexo.model.params import Params
from flexexo.sim.references import Constant, Reference, Sine, Step
from flexexo.control.sensors import Sensor
from flexexo.sim.disturbances import ActuatorFault, ExternalTorque, Friction
from flexexo.sim.closed_loop import rest_state
from flexexo.sim.simulation import simulate

# Each new sample time compiles (or at least builds) a new sample Function.
SAMPLE_TIMES = (0.01, 0.005)

# Data generation of the simulate cases draws whole controllers and references,
# which Hypothesis may judge slow on a loaded 2-core machine: too_slow is
# suppressed for that reason only (it is a timing heuristic, not a correctness check).
COMMON = dict(derandomize=True, database=None, deadline=None,
              phases=(Phase.explicit, Phase.generate),
              suppress_health_check=[HealthCheck.too_slow])
FAST = settings(max_examples=8, **COMMON)      # bad-input cases: cheap calls, many cases
VALID = settings(max_examples=15, **COMMON)    # valid-input cases of cheap entry points
SLOW = settings(max_examples=4, **COMMON)      # simulate


# --------------------------------------------------------------------------- specs
class Vec:
    """A float array argument of fixed shape, entries in [lo, hi]; ``any_shape``: any shape is valid."""

    def __init__(self, n, lo=-1.0, hi=1.0, optional=False, any_shape=False):
        self.n, self.lo, self.hi, self.optional = n, lo, hi, optional
        shapes = [] if any_shape else ["short", "long", "ndim"]
        self.kinds = ["nan", "inf", "-inf"] + shapes + ["str"] + ([] if optional else ["None"])

    def valid(self):
        return st.lists(st.floats(self.lo, self.hi), min_size=self.n,
                        max_size=self.n).map(np.array)


class Num:
    """A float argument in [lo, hi]; ``per_channel``: it also takes one value per channel.

    The ``ndim`` spoil of a number is a (2,) array, which an argument taking
    one value per channel (a PID gain, a differentiator's bound) accepts: for
    those it is a (2, 2) array instead.
    """

    def __init__(self, lo, hi, optional=False, kinds=None, per_channel=False):
        self.lo, self.hi, self.optional, self.per_channel = lo, hi, optional, per_channel
        self.kinds = kinds or (["nan", "inf", "-inf", "ndim", "str"] + ([] if optional else ["None"]))

    def valid(self):
        return st.floats(self.lo, self.hi)


class Pick:
    """An argument drawn from fixed values (options, objects); ``kinds`` are its bad values."""

    def __init__(self, values, kinds):
        self.values, self.kinds = values, kinds

    def valid(self):
        return st.sampled_from(self.values)


#: Bad integers past what C's long long holds (2**63 - 1), and other non-counts.
INTEGER_KINDS = {"zero": 0, "negative": -1, "2**63": 2**63, "2**64": 2**64,
                 "2**64+1": 2**64 + 1, "-2**64": -2**64, "bool": True, "float": 2.0,
                 "1e308": 1e308}
CHOICE_KINDS = ["bogus", "None", "list"]
OBJ_KINDS = ["None", "str", "number"]
OPT_OBJ_KINDS = ["str", "number"]


def bad_value(spec, valid, kind, index):
    """``valid`` spoiled as ``kind``; ``index`` picks the entry a NaN or inf replaces."""
    if kind in ("nan", "inf", "-inf"):
        x = float(kind)
        if isinstance(valid, np.ndarray) and valid.ndim:
            arr = np.array(valid, dtype=float).copy()
            arr.flat[index % arr.size] = x
            return arr
        return x
    if kind == "short":
        return np.asarray(valid)[:-1]
    if kind == "long":
        return np.append(np.asarray(valid, dtype=float), 0.0)
    if kind == "ndim":
        arr = np.asarray(valid, dtype=float)
        if getattr(spec, "per_channel", False):
            arr = np.broadcast_to(arr, (2,))
        return np.stack([arr] * 2)
    if kind == "str":
        return "abc"
    if kind == "None":
        return None
    if kind == "bogus":
        return "bogus"
    if kind == "list":
        return ["bogus"]
    if kind == "number":
        return 1.0
    if kind in INTEGER_KINDS:
        return INTEGER_KINDS[kind]
    raise AssertionError(kind)


# --------------------------------------------------------------------------- checks
def finite(shape):
    def check(out):
        arr = np.asarray(out, dtype=float)
        assert arr.shape == shape, (arr.shape, shape)
        assert np.all(np.isfinite(arr)), arr
    return check


def finite_tuple(*shapes):
    def check(out):
        assert isinstance(out, tuple) and len(out) == len(shapes)
        for o, s in zip(out, shapes):
            finite(s)(o)
    return check


def not_nan_float(out):
    assert isinstance(out, float) and not math.isnan(out), out


def check_params(p):
    assert isinstance(p, Params)
    finite((15,))(p.to_vector())


def check_controller(c):
    finite((len(c.constants()),))(c.constants())
    assert c.Ts > 0


# --------------------------------------------------------------------------- entry points
PAPERS = [Params.paper(), Params.paper(plane="horizontal"), Params.paper(links="rigid_body")]
P = Pick(PAPERS, OBJ_KINDS)
ANGLE, RATE = math.pi, 5.0
X = Vec(8, -2.0, 2.0)
Q = Vec(2, -ANGLE, ANGLE)
TS = Pick(list(SAMPLE_TIMES), ["nan", "inf", "-inf", "ndim", "str", "None"])
C = Vec(3, 1.0, 100.0)
N = 20  # samples of the metric series
SERIES = Vec(N, -2.0, 2.0)
T_SERIES = np.arange(N) * 0.01


def params_entry():
    fields = dict(m1=Num(0.1, 5.0), m2=Num(0.1, 5.0), l1=Num(0.1, 1.0), l2=Num(0.1, 1.0),
                  lc1=Num(0.05, 0.1), lc2=Num(0.05, 0.1), I1=Num(0.0, 0.1), I2=Num(0.0, 0.1),
                  g=Num(0.0, 9.81), J1=Num(1e-3, 0.1), J2=Num(1e-3, 0.1), B1=Num(0.0, 0.1),
                  B2=Num(0.0, 0.1), K1=Num(0.5, 100.0), K2=Num(0.5, 100.0))
    return fields


# Rise times from 1 ms up (and 0, the ideal step): a subnormal rise overflows rise**k,
# see test_step_with_tiny_rise_is_finite.
RISE = st.one_of(st.just(0.0), st.floats(1e-3, 1.0))


class Entry:
    def __init__(self, name, fn, args, check, fixed=None):
        self.name, self.fn, self.args, self.check, self.fixed = name, fn, args, check, fixed or {}


PID_ARGS = dict(kp=Num(0.0, 100.0, per_channel=True), ki=Num(0.0, 100.0, per_channel=True),
                kd=Num(0.0, 10.0, per_channel=True), Ts=TS,
                Tf=Num(0.0, 0.1), tau_max=Num(0.1, 100.0, kinds=["nan", "-inf", "ndim", "str"]),
                feedback=Pick(["joint"], CHOICE_KINDS), gravity=Pick([None] + PAPERS, OPT_OBJ_KINDS),
                form=Pick(["parallel", "ideal"], CHOICE_KINDS))
SMC_ARGS = dict(c=C, k1=Num(0.1, 100.0), k2=Num(0.1, 100.0), lam=Num(-0.5, -0.01), Ts=TS, model=P)
LAMBDA = Num(-0.5, -0.01, optional=True)

_PID_STEP = PID.paper(0.01, gravity=Params.paper())
_SMC_STEP = ISTSMC.paper(Params.paper(), 0.01)


def _step(controller):
    def run(t, y, r):
        controller.reset()
        return controller.step(t, y, r)
    return run


def _simulate(plant, controller, reference, T, **kw):
    return simulate(plant, controller, reference, T, **kw)


def check_result(res):
    n = res.t.size
    assert res.status == "ok" and n >= 1
    finite((n, 2))(res.q)
    finite((n, 2))(res.tau)
    finite((n,))(res.t)


def _controllers():
    return st.builds(lambda kind, Ts, p: (PID.paper(Ts, gravity=p) if kind == "pid"
                                          else ISTSMC.paper(p, Ts) if kind == "istsmc"
                                          else STSMC.paper(p, Ts)),
                     st.sampled_from(["pid", "istsmc", "stsmc"]), st.sampled_from(SAMPLE_TIMES),
                     st.sampled_from(PAPERS))


_SIGNAL = st.one_of(st.builds(Constant, st.floats(-0.5, 0.5)),
                    st.builds(Step, st.floats(-0.5, 0.5), st.floats(0.0, 0.1), RISE),
                    st.builds(Sine, st.floats(-0.5, 0.5), st.floats(0.0, 3.0), st.floats(-3, 3)))


class Strat:
    """An argument whose valid values come from a strategy."""

    def __init__(self, strategy, kinds):
        self.strategy, self.kinds = strategy, kinds

    def valid(self):
        return self.strategy


METRIC_T = Pick([T_SERIES, T_SERIES + 1.0], ["nan", "inf", "ndim", "str", "None"])
METRIC_Y = Vec(N, -2.0, 2.0)

#: At and past 2**31 a decimation is valid (one sample kept); past 2**63 - 1 it is refused.
RECORD_EVERY = Pick([1, 2, 3, 2**31 - 1, 2**31, 2**32, 2**63 - 1],
                    ["zero", "negative", "2**63", "2**64", "2**64+1", "-2**64", "bool", "float",
                     "str", "None"])
SIMULATE_ARGS = dict(plant=P, controller=Strat(_controllers(), OBJ_KINDS),
                     reference=Strat(st.builds(Reference, _SIGNAL, _SIGNAL), OBJ_KINDS),
                     T=Num(0.02, 0.2, kinds=["nan", "inf", "-inf", "ndim", "str", "None",
                                             "1e308"]),
                     x0=Vec(8, -0.0, 0.0, optional=True),
                     tau_max=Num(5.0, 100.0, optional=True, kinds=["nan", "-inf", "str", "ndim"],
                                 per_channel=True),
                     bounds=Pick([(50.0, 500.0)], ["None", "str", "nan", "long"]),
                     method=Pick(["compiled"], CHOICE_KINDS),
                     disturbances=Pick([()], ["None", "number"]),
                     record_every=RECORD_EVERY)
SIMULATE = ("simulate", "simulate.compiled")

ENTRIES = [
    # params
    Entry("Params", lambda **kw: Params(**kw), params_entry(), check_params),
    Entry("Params.paper", Params.paper, dict(links=Pick(["point_mass", "rigid_body"], CHOICE_KINDS),
                                             plane=Pick(["vertical", "horizontal"], CHOICE_KINDS)),
          check_params),
    Entry("Params.from_vector", Params.from_vector,
          dict(p=Pick([q.to_vector() for q in PAPERS],
                      ["nan", "inf", "-inf", "short", "long", "ndim", "str", "None"])),
          check_params),
    # model
    Entry("mass_matrix", model.mass_matrix, dict(q=Q, p=P), finite((2, 2))),
    Entry("coriolis_matrix", model.coriolis_matrix, dict(q=Q, dq=Vec(2, -RATE, RATE), p=P),
          finite((2, 2))),
    Entry("gravity_vector", model.gravity_vector, dict(q=Q, p=P), finite((2,))),
    Entry("plant_rhs", model.plant_rhs, dict(x=X, tau=Vec(2, -10, 10), p=P,
                                             w=Vec(4, -5, 5, optional=True)), finite((8,))),
    Entry("energy", model.energy, dict(x=X, p=P), finite(())),
    Entry("joint_derivatives", model.joint_derivatives, dict(x=X, p=P), finite_tuple((2,), (2,))),
    Entry("linearization", model.linearization, dict(x=X, p=P), finite_tuple((2, 2), (2,))),
    Entry("sliding_variable", model.sliding_variable, dict(x=X, ref=Vec(10, -2, 2), c=C, p=P),
          finite((2,))),
    Entry("equivalent_control", model.equivalent_control,
          dict(x=X, ref=Vec(10, -2, 2), c=C, u_m=Vec(2, -10, 10), p=P), finite((2,))),
    Entry("jacobians", model.jacobians, dict(x=X, tau=Vec(2, -10, 10), p=P,
                                             w=Vec(4, -5, 5, optional=True)),
          finite_tuple((8, 8), (8, 2))),
    Entry("casadi_function", model.casadi_function,
          dict(name=Pick(list(model.FUNCTION_NAMES), CHOICE_KINDS)),
          lambda f: f.n_in() >= 2),
    # references
    Entry("Constant", Constant, dict(value=Num(-3, 3)), lambda s: finite((5,))(s.derivatives(0.0))),
    Entry("Step", Step, dict(amplitude=Num(-3, 3), t0=Num(-1, 1),
                                           rise=Strat(RISE, ["nan", "inf", "-inf", "ndim", "str", "None"])),
          lambda s: finite((5, 3))(s.derivatives([0.0, 0.5, 1.0]))),
    Entry("Sine", Sine, dict(amplitude=Num(-3, 3), omega=Num(0, 10), phase=Num(-3, 3),
                             offset=Num(-3, 3)),
          lambda s: finite((5, 2))(s.derivatives([0.0, 0.5]))),
    Entry("Reference", Reference, dict(joint1=Strat(_SIGNAL, OBJ_KINDS),
                                       joint2=Strat(_SIGNAL, OBJ_KINDS)),
          lambda r: finite((10,))(r.at(0.1))),
    Entry("Reference.at", lambda t: Reference(Sine(0.3, 0.5), Step(0.2, rise=0.1)).at(t),
          dict(t=Vec(3, 0.0, 20.0, any_shape=True)), finite((3, 10))),
    Entry("Reference.before", lambda t: Reference(Sine(0.3, 0.5), Step(0.2)).before(t),
          dict(t=Num(0.0, 20.0, kinds=["nan", "inf", "-inf", "str", "None"])), finite((10,))),
    Entry("Sine.derivatives", lambda t: Sine(0.3, 2.0).derivatives(t), dict(t=Vec(4, -5, 20, any_shape=True)),
          finite((5, 4))),
    # controllers
    Entry("PID", PID, PID_ARGS, check_controller),
    Entry("PID.paper", PID.paper, dict(Ts=TS, units=Pick(["degree", "radian"], CHOICE_KINDS),
                                       form=Pick(["parallel", "ideal"], CHOICE_KINDS)),
          check_controller),
    Entry("ISTSMC", ISTSMC, SMC_ARGS, check_controller),
    Entry("STSMC", STSMC, {k: s for k, s in SMC_ARGS.items() if k != "lam"}, check_controller),
    Entry("STSMC.paper", STSMC.paper, dict(model=P, Ts=TS,
                                           surface=Pick(["triple_pole", "literal"], CHOICE_KINDS)),
          check_controller),
    Entry("ISTSMC.paper", ISTSMC.paper, dict(model=P, Ts=TS, lam=LAMBDA,
                                             surface=Pick(["triple_pole", "literal"], CHOICE_KINDS)),
          check_controller),
    Entry("PID.step", _step(_PID_STEP), dict(y=Vec(8, -1, 1), r=Vec(10, -1, 1)), finite((2,)),
          fixed=dict(t=0.0)),
    Entry("ISTSMC.step", _step(_SMC_STEP), dict(y=Vec(8, -1, 1), r=Vec(10, -1, 1)), finite((2,)),
          fixed=dict(t=0.0)),
    # differentiators
    Entry("LevantDifferentiator", LevantDifferentiator,
          dict(order=Pick([1, 2, 3, 4, 5], ["nan", "inf", "str", "None", "ndim"]),
               L=Num(0.1, 100.0, per_channel=True)),
          lambda d: finite((d.order + 1,))(d.gains)),
    Entry("FilteredDifference", FilteredDifference, dict(Tf=Num(0.0, 1.0)),
          lambda d: finite((2,))(estimate(d, [0.0, 1.0], 0.01))),
    Entry("estimate", estimate,
          dict(estimator=Pick([FilteredDifference(0.02), LevantDifferentiator(2, 10.0)], OBJ_KINDS),
               y=Vec(N, -2, 2, any_shape=True), Ts=Num(1e-3, 0.1)),
          finite((N,))),
    # simulation
    Entry("rest_state", rest_state, dict(q=Q, p=P), finite((8,))),
    Entry("Friction", Friction, dict(Fc=Num(0.0, 0.5), Fs=Num(0.5, 1.0), vs=Num(0.01, 1.0),
                                     Fv=Num(0.0, 0.1), eps=Num(0.01, 0.1)),
          lambda f: finite((5,))(f.vector())),
    Entry("Sensor", Sensor, dict(counts_per_rev=Vec(4, 100, 100, optional=True),
                                 noise_std=Num(0.0, 1e-3),
                                 velocity=Pick(["exact", "difference"], CHOICE_KINDS),
                                 seed=Pick([0, 1, 7], ["nan", "str", "None"])),
          lambda s: finite((4,))(s.resolution())),
    Entry("ActuatorFault", ActuatorFault, dict(t=Num(0.0, 10.0), gain=Vec(2, 0.0, 2.0)),
          lambda a: finite((2,))(a.gain)),
    Entry("ExternalTorque", ExternalTorque, dict(t_start=Num(0.0, 1.0), t_end=Num(1.5, 3.0),
                                                 torque=Vec(4, -5, 5)),
          lambda e: finite((4,))(e.torque)),
    *(Entry(name, _simulate, SIMULATE_ARGS, check_result, fixed=dict(compile=compile))
      for name, compile in (("simulate", False), ("simulate.compiled", True))),
    # metrics
    Entry("overshoot", metrics.overshoot, dict(t=METRIC_T, y=METRIC_Y), not_nan_float,
          fixed=dict(target=5.0)),
    Entry("overshoot.target", metrics.overshoot, dict(target=Num(3.0, 5.0)), not_nan_float,
          fixed=dict(t=T_SERIES, y=np.linspace(0, 1, N))),
    Entry("rise_time", metrics.rise_time, dict(target=Num(0.5, 2.0), lo=Num(0.05, 0.2),
                                               hi=Num(0.8, 0.95)), not_nan_float,
          fixed=dict(t=T_SERIES, y=np.linspace(0, 1, N))),
    Entry("settling_time", metrics.settling_time, dict(target=Num(0.5, 2.0), band=Num(0.01, 0.1),
                                                       t_start=Num(0.0, 0.1, optional=True)),
          not_nan_float, fixed=dict(t=T_SERIES, y=np.linspace(0, 1, N))),
    Entry("time_to_track", metrics.time_to_track, dict(t=METRIC_T, error=METRIC_Y,
                                                       tol=Num(0.01, 1.0)), not_nan_float),
    Entry("steady_state_error", metrics.steady_state_error,
          dict(t=METRIC_T, error=METRIC_Y, window=Num(0.01, 0.19)), finite(())),  # <= the record
    Entry("rmse", metrics.rmse, dict(t=METRIC_T, error=METRIC_Y,
                                     t0=Num(-1.0, 0.0, optional=True)), finite(())),
    Entry("max_abs", metrics.max_abs, dict(t=METRIC_T, error=METRIC_Y,
                                           t1=Num(2.0, 3.0, optional=True)), finite(())),
    Entry("reversal_errors", metrics.reversal_errors,
          dict(error=METRIC_Y, ref_velocity=METRIC_Y, half_width=Num(0.01, 0.5)),
          lambda out: (finite(out[0].shape)(out[0]), finite(out[0].shape)(out[1])),
          fixed=dict(t=T_SERIES)),
    Entry("recovery_time", metrics.recovery_time,
          dict(error=METRIC_Y, t_disturbance=Num(0.0, 0.1), tol=Num(0.01, 1.0)), not_nan_float,
          fixed=dict(t=T_SERIES)),
    Entry("chattering_index", metrics.chattering_index, dict(t=METRIC_T, tau=METRIC_Y),
          finite(())),
    Entry("high_frequency_fraction", metrics.high_frequency_fraction,
          dict(tau=METRIC_Y, cutoff=Num(0.5, 40.0)), finite(()), fixed=dict(t=T_SERIES)),
]
BY_NAME = {e.name: e for e in ENTRIES}
assert len(BY_NAME) == len(ENTRIES)

# (entry, argument, kind) -> reason. Found by this file; the package is not changed here.
XFAIL = {
}


def _mark(entry, arg, kind):
    reason = XFAIL.get((entry, arg, kind))
    return [pytest.mark.xfail(strict=True, reason=reason)] if reason else []


BAD_CASES = [pytest.param(e.name, arg, kind, id=f"{e.name}-{arg}-{kind}", marks=_mark(e.name, arg, kind))
             for e in ENTRIES for arg, spec in e.args.items() for kind in spec.kinds]
unused = set(XFAIL) - {(e.name, a, k) for e in ENTRIES for a, s in e.args.items() for k in s.kinds}
assert not unused, unused


def _valid_kwargs(entry):
    return st.fixed_dictionaries({k: s.valid() for k, s in entry.args.items()})


def names_argument(message, arg):
    return message.startswith(arg) or f"{arg}:" in message


# --------------------------------------------------------------------------- tests
@pytest.mark.parametrize("name", [e.name for e in ENTRIES if e.name not in SIMULATE])
@VALID
@given(data=st.data())
def test_valid_inputs_give_finite_output(name, data):
    entry = BY_NAME[name]
    kw = data.draw(_valid_kwargs(entry))
    entry.check(entry.fn(**entry.fixed, **kw))


@pytest.mark.parametrize("name", SIMULATE)
@SLOW
@given(data=st.data())
def test_simulate_short_horizon_is_finite(name, data):
    entry = BY_NAME[name]
    kw = data.draw(_valid_kwargs(entry))
    kw["x0"] = None  # at rest at the reference: the documented default start
    entry.check(entry.fn(**entry.fixed, **kw))


# Two test functions, not one: the Hypothesis pytest plugin wraps a function's settings once
# more for each of its parametrized calls, and about a thousand calls of one function nest
# them past the recursion limit (RecursionError in hypothesis/_settings.py).
_FIRST_SIMULATE = [e.name for e in ENTRIES].index(SIMULATE[0])
_AFTER_SIMULATE = {e.name for e in ENTRIES[_FIRST_SIMULATE:]}
BAD_CASES_UP_TO_SIMULATE = [c for c in BAD_CASES if c.values[0] not in _AFTER_SIMULATE]
BAD_CASES_FROM_SIMULATE = [c for c in BAD_CASES if c.values[0] in _AFTER_SIMULATE]


@pytest.mark.parametrize("name, arg, kind", BAD_CASES_UP_TO_SIMULATE)
@FAST
@given(data=st.data())
def test_bad_input_raises_value_error_naming_it(name, arg, kind, data):
    _check_bad_input(name, arg, kind, data)


@pytest.mark.parametrize("name, arg, kind", BAD_CASES_FROM_SIMULATE)
@FAST
@given(data=st.data())
def test_bad_simulate_or_metric_input_raises_value_error_naming_it(name, arg, kind, data):
    _check_bad_input(name, arg, kind, data)


def _check_bad_input(name, arg, kind, data):
    entry = BY_NAME[name]
    kw = data.draw(_valid_kwargs(entry))
    index = data.draw(st.integers(0, 1000))
    kw[arg] = bad_value(entry.args[arg], kw[arg], kind, index)
    with pytest.raises(ValueError) as info:
        entry.fn(**entry.fixed, **kw)
    assert names_argument(str(info.value), arg), str(info.value)


@FAST
@given(rise=st.floats(1e-300, 1e-200))
def test_step_with_tiny_rise_is_refused_naming_rise(rise):
    # Its fourth derivative, about 600/rise⁴, would overflow: a bad input, not a NaN later.
    with pytest.raises(ValueError, match=r"^rise: expected 0 \(a jump\) or a rise long enough"):
        Step(1.0, rise=rise)


@FAST
@given(rise=st.floats(1e-60, 1.0))
def test_step_with_short_rise_is_finite(rise):
    finite((5, 3))(Step(1.0, rise=rise).derivatives([0.0, rise / 2, 1.0]))


@pytest.mark.parametrize("est", [FilteredDifference(0.02), LevantDifferentiator(2, 10.0)],
                         ids=["FilteredDifference", "LevantDifferentiator"])
@FAST
@given(y=st.lists(st.floats(-1, 1), min_size=2, max_size=2), i=st.integers(0, 1))
def test_update_rejects_nonfinite_measurement(est, y, i):
    z = est.initial_state(np.zeros(2))
    y = np.array(y)
    y[i] = np.nan
    with pytest.raises(ValueError, match=r"^y: expected finite measurements"):
        est.update(z, y, 0.01)
