"""Inputs that used to be accepted and now raise a ValueError naming the argument.

Each ``test_*_rejected`` below passed silently (or failed later, elsewhere)
before the check was added; ``test_valid_neighbours_still_work`` pins the
values just inside each new limit.
"""
import math

import numpy as np
import pytest

import flexexo as fx
from flexexo.reproduction.figures import paper_marks

HORIZONTAL = fx.Params.paper(plane="horizontal")
REST = fx.Reference(fx.Constant(0.0), fx.Constant(0.0))


def _pid(**kw):
    return fx.PID(1.0, 0.0, 0.1, Ts=0.01, **kw)


def _run(**kw):
    """A 3-sample run of the plain numpy loop: no compilation."""
    return fx.simulate(HORIZONTAL, _pid(), REST, 0.03, method="python", **kw)


# --------------------------------------------------------------------------- Params

@pytest.mark.parametrize("lc, length", [("lc1", "l1"), ("lc2", "l2")])
def test_centre_of_mass_beyond_its_link_rejected(lc, length):
    p = fx.Params.paper()
    with pytest.raises(ValueError, match=rf"Params\.{lc}: expected a distance at most "
                                         rf"Params\.{length} = {getattr(p, length)} .*got 2\.0"):
        p.replace(**{lc: 2.0})


def test_centre_of_mass_beyond_link_rejected_in_constructor():
    kw = fx.Params.paper().to_dict()
    kw.update(lc1=2.0, l1=0.35)
    with pytest.raises(ValueError, match=r"Params\.lc1: expected a distance at most Params\.l1 = 0\.35"):
        fx.Params(**kw)


@pytest.mark.parametrize("field", ["I1", "I2"])
def test_negative_link_inertia_rejected(field):
    """Already checked before this change; kept here next to the centre-of-mass check."""
    with pytest.raises(ValueError, match=rf"Params\.{field}: expected a non-negative number, got -0\.01"):
        fx.Params.paper(links="rigid_body").replace(**{field: -0.01})


# --------------------------------------------------------------------------- Sensor

@pytest.mark.parametrize("counts", [4096.5, (4096, 4096, 60000.25, 60000)])
def test_fractional_encoder_counts_rejected(counts):
    with pytest.raises(ValueError, match=r"counts_per_rev: expected whole numbers of counts per "
                                         r"revolution, got .*\.(5|25)"):
        fx.Sensor(counts_per_rev=counts)


def test_encoder_counts_of_wrong_length_name_the_argument():
    with pytest.raises(ValueError, match=r"counts_per_rev: expected 4 positive counts, got \(1, 2, 3\)"):
        fx.Sensor(counts_per_rev=(1, 2, 3))


# --------------------------------------------------------------------------- ExternalTorque

@pytest.mark.parametrize("t_start, t_end", [(2, 1), (1.0, 1.0)])
def test_external_torque_ending_before_it_starts_rejected(t_start, t_end):
    with pytest.raises(ValueError, match=rf"t_end: expected a time after t_start = "
                                         rf"{float(t_start)}, got {float(t_end)}"):
        fx.ExternalTorque(t_start=t_start, t_end=t_end, torque=(0.0, 0.0, 0.0, 0.1))


# --------------------------------------------------------------------------- PID

@pytest.mark.parametrize("bad", [True, False, np.True_])
def test_pid_tau_max_bool_rejected(bad):
    with pytest.raises(ValueError, match=rf"tau_max: expected a positive number or inf, got {bad!r}"):
        _pid(tau_max=bad)


@pytest.mark.parametrize("limit", [np.int64(5), np.float32(5), np.float64(5), np.int32(5)])
def test_pid_tau_max_numpy_scalar_accepted(limit):
    pid = _pid(tau_max=limit)
    assert pid.tau_max == 5.0 and type(pid.tau_max) is float


@pytest.mark.parametrize("bad", [0, -1.0, math.nan, np.float64(-2.0), "5", [5.0]])
def test_pid_tau_max_other_bad_values_still_rejected(bad):
    with pytest.raises(ValueError, match="tau_max: expected a positive number or inf"):
        _pid(tau_max=bad)


# --------------------------------------------------------------------------- simulate x0

@pytest.mark.parametrize("index, value, what", [
    (0, 60.0, r"angles within the bound \|angle\| <= bounds\[0\] = 50\.0 rad, got q1 = 60\.0"),
    (5, -51.0, r"angles within the bound \|angle\| <= bounds\[0\] = 50\.0 rad, got theta2 = -51\.0"),
    (3, 600.0, r"rates within the bound \|rate\| <= bounds\[1\] = 500\.0 rad/s, got dq2 = 600\.0"),
])
def test_initial_state_outside_bounds_rejected(index, value, what):
    """Reported before as a run that "diverged at t = 0", with no samples."""
    x0 = np.zeros(8)
    x0[index] = value
    with pytest.raises(ValueError, match=rf"^x0: expected {what}$"):
        _run(x0=x0)


def test_initial_state_outside_custom_bounds_rejected():
    x0 = np.array([0.2, 0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"x0: expected angles .* bounds\[0\] = 0\.1 rad, "
                                         r"got q1 = 0\.2, theta1 = 0\.2"):
        _run(x0=x0, bounds=(0.1, 10.0))


def test_default_initial_state_outside_bounds_rejected():
    ref = fx.Reference(fx.Constant(1.0), fx.Constant(0.0))  # at rest at q1 = 1 rad
    with pytest.raises(ValueError, match=r"x0 \(by default at rest at q_r\(0⁻\)\): expected angles"):
        fx.simulate(HORIZONTAL, _pid(), ref, 0.03, method="python", bounds=(0.5, 10.0))


def test_batch_initial_state_outside_bounds_rejected():
    x0 = np.zeros(8)
    x0[0] = 60.0
    with pytest.raises(ValueError, match=r"x0: expected angles within the bound"):
        fx.simulate_batch([HORIZONTAL], _pid(), REST, 0.03, x0=x0, workers=1, compile=False)


# --------------------------------------------------------------------------- references

SIGNALS = {"constant": fx.Constant(0.3), "step": fx.Step(0.3, t0=1.0),
           "smooth_step": fx.Step(0.3, t0=1.0, rise=0.2), "sine": fx.Sine(0.3, 2.0, 0.1, 0.05)}
NONFINITE = [math.nan, math.inf, -math.inf]


@pytest.mark.parametrize("value", NONFINITE)
@pytest.mark.parametrize("method", ["at", "before"])
def test_reference_at_nonfinite_time_rejected(method, value):
    ref = fx.Reference(SIGNALS["step"], SIGNALS["sine"])
    with pytest.raises(ValueError, match=rf"^t: expected a finite time \[s\], got {value!r}$"):
        getattr(ref, method)(value)


@pytest.mark.parametrize("method", ["at", "before"])
def test_reference_at_times_with_a_nan_rejected(method):
    ref = fx.Reference(SIGNALS["constant"], SIGNALS["smooth_step"])
    with pytest.raises(ValueError, match=r"t: expected finite times \[s\], got 1 non-finite "
                                         r"value\(s\), the first nan at index 2"):
        getattr(ref, method)(np.array([0.0, 0.5, np.nan, 1.0]))


@pytest.mark.parametrize("value", NONFINITE)
@pytest.mark.parametrize("name", sorted(SIGNALS))
@pytest.mark.parametrize("method", ["derivatives", "before"])
def test_signal_at_nonfinite_time_rejected(name, method, value):
    with pytest.raises(ValueError, match=r"^t: expected a finite time \[s\]"):
        getattr(SIGNALS[name], method)(value)


def test_signal_at_non_numeric_time_rejected():
    with pytest.raises(ValueError, match=r"t: expected a real time or array of times \[s\], got 'soon'"):
        SIGNALS["sine"].derivatives("soon")


# --------------------------------------------------------------------------- plot_runs

def test_plot_runs_of_no_run_rejected():
    """max() of no run raised its own ValueError, naming nothing; now no figure is made either."""
    import matplotlib.pyplot as plt

    from flexexo.sim.plots import plot_runs

    before = plt.get_fignums()
    with pytest.raises(ValueError, match=r"^results: expected at least one SimulationResult, got none"):
        plot_runs([], [])
    assert plt.get_fignums() == before


def test_plot_runs_with_a_label_missing_rejected():
    """zip() dropped the runs without a label from the figure."""
    from flexexo.sim.plots import plot_runs

    runs = [object(), object()]  # refused before any run is looked at
    with pytest.raises(ValueError, match=r"^labels: expected one label per run \(2\), got 1"):
        plot_runs(runs, ["PID"])


# --------------------------------------------------------------------------- neighbours

def _params(**kw):
    return fx.Params.paper().replace(**kw)


VALID = {
    "lc1 == l1 (point mass)": lambda: _params(lc1=0.35, l1=0.35),
    "lc2 == l2 (point mass)": lambda: _params(lc2=0.23),
    "lc1 just inside l1": lambda: _params(lc1=np.nextafter(0.35, 0.0)),
    "rigid-body links": lambda: fx.Params.paper(links="rigid_body"),
    "link inertia zero": lambda: _params(I1=0.0, I2=0.0),
    "counts 4096.0": lambda: fx.Sensor(counts_per_rev=4096.0),
    "counts np.int64": lambda: fx.Sensor(counts_per_rev=np.int64(4096)),
    "counts per encoder": lambda: fx.Sensor(counts_per_rev=(4096, 4096, 60000.0, 60000)),
    "torque window of one sample": lambda: fx.ExternalTorque(1.0, 1.01, (0.0, 0.0, 0.0, 0.1)),
    "torque window before zero": lambda: fx.ExternalTorque(-2, -1, (0.0, 0.0, 0.0, 0.1)),
    "tau_max int": lambda: _pid(tau_max=5),
    "tau_max float": lambda: _pid(tau_max=5.0),
    "tau_max inf": lambda: _pid(tau_max=math.inf),
    "tau_max np.inf float64": lambda: _pid(tau_max=np.float64(np.inf)),
    "x0 at rest": lambda: _run(x0=np.zeros(8)),
    "x0 on the angle bound": lambda: _run(x0=[0.1, 0, 0, 0, 0.1, 0, 0, 0], bounds=(0.1, 10.0)),
    "x0 on the rate bound": lambda: _run(x0=[0, 0, -10.0, 0, 0, 0, 0, 0], bounds=(1.0, 10.0)),
    "default x0 inside bounds": lambda: _run(),
    "reference at a large time": lambda: fx.Reference(SIGNALS["step"], SIGNALS["sine"]).at(1e9),
    "reference before at times": lambda: fx.Reference(SIGNALS["step"], SIGNALS["sine"]).before(
        [0.0, 1.0, 2.0]),
    "signal at an empty array": lambda: SIGNALS["smooth_step"].derivatives(np.array([])),
    "signal at a 2-D array": lambda: SIGNALS["sine"].derivatives(np.zeros((2, 3))),
}


@pytest.mark.parametrize("case", sorted(VALID))
def test_valid_neighbours_still_work(case):
    VALID[case]()


def test_valid_neighbours_give_the_expected_values():
    assert fx.Sensor(counts_per_rev=4096.0).counts_per_rev == (4096.0,) * 4
    assert _pid(tau_max=np.int64(5)).tau_max == 5.0 and 5.0 in _pid(tau_max=np.int64(5)).structure()
    ref = fx.Reference(SIGNALS["step"], SIGNALS["sine"])
    assert ref.at([0.0, 2.0]).shape == (2, 10)
    assert float(ref.at(2.0)[0]) == 0.3 and float(ref.before(1.0)[0]) == 0.0
    assert _run(x0=[0.1, 0, 0, 0, 0.1, 0, 0, 0], bounds=(0.1, 10.0)).t.size >= 1


def test_case_figures_mark_the_papers_values_from_the_claims():
    """The marks come from the claims and the fault time, not from numbers typed again."""
    from flexexo.reproduction import report
    from flexexo.reproduction.claims import CLAIMS
    from flexexo.paper import CASE4_REVERSALS_PRINTED
    from flexexo.reproduction.cases import FAULT_TIME

    paper = {c.id: c.paper for c in CLAIMS}
    times = lambda marks: sorted(v for _, axis, v, _ in marks if axis == "t")  # noqa: E731
    assert times(paper_marks("case1")) == sorted([paper["C1-ISTSMC-track"], paper["C1-STSMC-track"]])
    peak = [v for _, axis, v, _ in paper_marks("case1", 1, 20.0) if axis == "y"]
    assert peak == [pytest.approx(20.0 * (1 + paper["C1-PID-overshoot"] / 100))]
    assert times(paper_marks("case2")) == [FAULT_TIME, FAULT_TIME + paper["C2-ISTSMC"],
                                                  FAULT_TIME + paper["C2-STSMC"]]
    assert times(paper_marks("case4")) == sorted([paper["C4-ISTSMC-track"], *CASE4_REVERSALS_PRINTED])
    assert paper_marks("case3") == []


def test_a_run_that_stopped_is_marked_where_it_stopped():
    import matplotlib
    matplotlib.use("Agg")
    from flexexo.sim.plots import plot_runs

    p = fx.Params.paper()
    ref = fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5))
    lost = fx.simulate(p, fx.ISTSMC.paper(model=p, surface="literal"), ref, 6.0)
    assert not lost.ok
    fig = plot_runs([lost], ["literal"], joint=0, marks=[("all", "t", 1.0, "a mark")])
    crosses = [ln for ln in fig.axes[0].lines if ln.get_marker() == "x"]
    assert len(crosses) == 1 and crosses[0].get_xdata()[0] == lost.t[-1]
    assert "a mark" in [t.get_text() for t in fig.axes[0].get_legend().get_texts()]


@pytest.mark.parametrize("rise", [1e78, 1e308])
def test_a_step_whose_rise_overflows_its_fourth_power_is_refused_naming_rise(rise):
    # found by the CLI fuzz: --step-rise 1e308 ended in an OverflowError traceback
    with pytest.raises(ValueError, match=r"^rise: expected 0 \(a jump\) or a rise"):
        fx.Step(1.0, rise=rise)
