"""Metrics on analytic signals."""
import math

import numpy as np
import pytest

from flexexo.analysis import metrics

t = np.linspace(0, 10, 10001)


def test_overshoot_of_second_order_step():
    zeta, wn = 0.5, 4.0
    wd = wn * np.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    expected = 100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2))
    assert metrics.overshoot(t, y, 1.0) == pytest.approx(expected, rel=1e-4)


def test_overshoot_is_a_percentage_of_the_step_not_of_the_target():
    """A step from 0.5 to 1.5 that peaks at 1.6 overshoots by 0.1 of a step of 1.0: 10 %
    (6.7 % if divided by the target)."""
    y = np.array([0.5, 1.2, 1.6, 1.45, 1.5])
    assert metrics.overshoot(np.arange(5.0), y, 1.5, y0=0.5) == pytest.approx(10.0, rel=1e-12)
    # a downward step from 1.5 to 0.5 undershooting to 0.4: the same 10 %
    assert metrics.overshoot(np.arange(5.0), 2.0 - y, 0.5, y0=1.5) == pytest.approx(10.0, rel=1e-12)


def test_settling_time_is_the_first_sample_after_the_last_excursion():
    """On a 0.1-s grid the answer is a sample time, exactly: the sample after the last one
    outside the band (one sample early or late is 0.1 s off)."""
    t = np.arange(8) * 0.1
    y = np.array([0.0, 0.5, 0.9, 1.05, 0.99, 1.03, 1.01, 1.0])  # band 2 %: 1.03 is the last out
    assert metrics.settling_time(t, y, 1.0, band=0.02, y0=0.0) == pytest.approx(0.6, abs=1e-12)
    # from a later start, the same instant, less the start
    assert metrics.settling_time(t, y, 1.0, band=0.02, y0=0.0, t_start=0.2) == pytest.approx(0.4, abs=1e-12)
    # a step from 0.5 to 1.5: the band is 2 % of the step (0.02), not of the target
    assert metrics.settling_time(t, 0.5 + y, 1.5, band=0.02, y0=0.5) == pytest.approx(0.6, abs=1e-12)
    # the last sample outside: never settles
    assert metrics.settling_time(t, np.append(y[:-1], 1.1), 1.0, y0=0.0) == math.inf


def test_first_order_rise_and_settling():
    y = 1 - np.exp(-t / 0.5)
    assert metrics.rise_time(t, y, 1.0) == pytest.approx(0.5 * np.log(9), abs=2e-3)
    assert metrics.settling_time(t, y, 1.0, band=0.02) == pytest.approx(0.5 * np.log(50), abs=2e-3)
    assert metrics.overshoot(t, y, 1.0) == 0.0


def test_time_to_track_and_recovery():
    e = np.where(t < 3, 1.0, np.exp(-(t - 3)))
    assert metrics.time_to_track(t, e, 0.1) == pytest.approx(3 + np.log(10), abs=2e-3)
    assert metrics.recovery_time(t, e, 3.0, 0.1) == pytest.approx(np.log(10), abs=2e-3)
    assert metrics.time_to_track(t, np.ones_like(t), 0.5) == float("inf")


def test_errors_over_window():
    e = 0.2 * np.sin(2 * np.pi * t)
    assert metrics.rmse(t, e, 1, 9) == pytest.approx(0.2 / np.sqrt(2), rel=1e-3)
    assert metrics.max_abs(t, e) == pytest.approx(0.2, rel=1e-6)
    assert metrics.steady_state_error(t, e, 2.0) == pytest.approx(0.4 / np.pi, rel=1e-3)


def test_rmse_and_max_abs_read_only_their_window():
    """A ramp error e = t over [0, 10]: on [0, 1] its RMS is sqrt(mean(t_k²)) over the 1001
    samples t_k = k/1000, i.e. sqrt(1000·2001/6)/1000, and its largest value is 1."""
    expected = math.sqrt(1000 * 2001 / 6) / 1000
    assert metrics.rmse(t, t, 0.0, 1.0) == pytest.approx(expected, rel=1e-12)
    assert metrics.max_abs(t, t, 0.0, 1.0) == pytest.approx(1.0, rel=1e-12)
    assert metrics.rmse(t, t, 9.0, None) == pytest.approx(
        math.sqrt(np.mean(np.arange(9000, 10001) ** 2)) / 1000, rel=1e-12)


def test_windowed_chattering_is_per_second_of_the_window():
    """A ramp of slope 3 varies by 3 N·m per second over any window; a torque switching by
    ±1 every sample (0.001 s) varies by 2 N·m a sample, 2000 N·m/s, on [2, 4] as on the whole."""
    assert metrics.chattering_index(t, 3.0 * t, 2.0, 4.0) == pytest.approx(3.0, rel=1e-9)
    sw = np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0)
    assert metrics.chattering_index(t, sw, 2.0, 4.0) == pytest.approx(2000.0, rel=1e-9)
    # quiet outside the window does not dilute it
    burst = np.where((t >= 2.0) & (t <= 4.0), sw, 0.0)
    assert metrics.chattering_index(t, burst, 2.0, 4.0) == pytest.approx(2000.0, rel=1e-9)


def test_reversal_errors_find_sign_changes():
    """Reversals are the sign changes of q̇_r (at π and 3π on [0, 10] s), and each error is
    the largest |e| within ± half_width of its reversal: a spike inside the window counts,
    spikes outside every window (a larger one between the reversals, one just past the
    window) do not."""
    w = 0.5
    ref_vel = np.cos(w * t)
    e = 0.01 * np.abs(np.sin(w * t))  # 0.01 at the reversals
    k_in = np.argmin(np.abs(t - (np.pi + 0.15)))         # inside the first window (0.2 s)
    k_out = np.argmin(np.abs(t - (3 * np.pi - 0.25)))    # just outside the second window
    k_far = np.argmin(np.abs(t - 6.0))                   # between the two reversals
    e[k_in], e[k_out], e[k_far] = 0.02, 0.03, 0.05
    times, errs = metrics.reversal_errors(t, e, ref_vel, half_width=0.2)
    np.testing.assert_allclose(times, [np.pi, 3 * np.pi], atol=1e-6)
    # second window: the sine's peak 0.01·cos(w·δ), δ <= 5e-4 s the grid's offset from 3π,
    # so within 0.01·(wδ)²/2 < 4e-10 of 0.01
    np.testing.assert_allclose(errs, [0.02, 0.01], rtol=1e-7)


def test_chattering_index_of_square_wave():
    u = np.sign(np.sin(2 * np.pi * 5 * t + 0.1))  # 5 Hz, amplitude 1: 2 jumps of 2 per period
    assert metrics.chattering_index(t, u) == pytest.approx(20.0, rel=0.01)
    assert metrics.chattering_index(t, 3.0 * t) == pytest.approx(3.0, rel=1e-9)


def test_high_frequency_fraction():
    u = np.sin(2 * np.pi * 1 * t) + np.sin(2 * np.pi * 20 * t)
    assert metrics.high_frequency_fraction(t, u, 10.0) == pytest.approx(0.5, abs=0.01)


def test_bad_metric_input():
    with pytest.raises(ValueError, match=r"error: expected shape \(10001,\) like t"):
        metrics.rmse(t, np.zeros(5))
    with pytest.raises(ValueError, match="error: expected finite values"):
        metrics.rmse(t, np.full_like(t, np.nan))
    with pytest.raises(ValueError, match="tol: expected a positive number"):
        metrics.time_to_track(t, t, 0.0)


# --------------------------------------------------------------------------- degenerate inputs
# Each test below failed before its fix: a division by zero, an IndexError, a reversal missed,
# or a bad argument accepted because it was checked only on one branch.

def test_rise_time_needs_a_step():
    """The rise is measured in fractions of the step target − y0: with no step there is none."""
    y = 1 - np.exp(-t / 0.5)
    with pytest.raises(ValueError, match=r"^target: expected a value different from y0 = 0\.0"):
        metrics.rise_time(t, y, target=0.0)
    with pytest.raises(ValueError, match=r"^target: expected a value different from y0 = 0\.5"):
        metrics.rise_time(t, y, target=0.5, y0=0.5)


@pytest.mark.parametrize("lo, hi", [(0.9, 0.1), (0.5, 0.5), (-0.1, 0.9), (0.1, 1.5)])
def test_rise_time_fractions_must_be_ordered_within_the_step(lo, hi):
    """lo >= hi gave a negative or zero rise time; a fraction outside [0, 1] is no part of the rise."""
    with pytest.raises(ValueError, match=r"^(lo|hi): expected"):
        metrics.rise_time(t, 1 - np.exp(-t / 0.5), 1.0, lo=lo, hi=hi)


START_PAST_END = {  # metric: (its start argument, a call with the error e starting at `when`)
    "time_to_track": ("t_start", lambda e, when: metrics.time_to_track(t, e, 0.1, t_start=when)),
    "settling_time": ("t_start", lambda e, when: metrics.settling_time(t, 1 + e, 1.0, y0=0.0,
                                                                       t_start=when)),
    "recovery_time": ("t_disturbance", lambda e, when: metrics.recovery_time(t, e, when, 0.1)),
}


@pytest.mark.parametrize("arg, call", START_PAST_END.values(), ids=list(START_PAST_END))
def test_start_past_the_end_of_the_record_is_refused(arg, call):
    """The count starts at a sample of the record: a start after the last one raised IndexError."""
    e = np.exp(-t)
    with pytest.raises(ValueError, match=rf"^{arg}: expected a time at or before the last sample "
                                         rf"t\[-1\] = 10\.0 s, got 10\.5"):
        call(e, 10.5)
    # the last sample itself is still a start: inside the band there, the count is 0
    assert call(e, 10.0) == 0.0


@pytest.mark.parametrize("kw, arg", [(dict(t0=10.5), "t0"), (dict(t1=-0.5), "t1"),
                                     (dict(t0=5.0, t1=4.0), "t1")])
def test_window_outside_the_record_is_refused(kw, arg):
    e = 0.2 * np.sin(2 * np.pi * t)
    for fn in (metrics.rmse, metrics.max_abs, metrics.chattering_index):
        with pytest.raises(ValueError, match=rf"^{arg}: expected"):
            fn(t, e, **kw)


def test_window_between_two_samples_is_refused():
    with pytest.raises(ValueError, match=r"^t0, t1: expected at least 1 sample in \[0\.0001, 0\.0002\]"
                                         r", got 0"):
        metrics.rmse(t, np.zeros_like(t), 1e-4, 2e-4)


def test_chattering_index_needs_two_samples():
    """Total variation per second is 0/0 on one sample (it gave NaN and a RuntimeWarning)."""
    u = np.sign(np.sin(2 * np.pi * 5 * t + 0.1))
    with pytest.raises(ValueError, match=r"^t0, t1: expected at least 2 samples in \[5\.0, 5\.0\], got 1"):
        metrics.chattering_index(t, u, t0=5.0, t1=5.0)
    with pytest.raises(ValueError, match=r"^t0: expected at least 2 samples in \[10\.0, 10\.0\], got 1"):
        metrics.chattering_index(t, u, t0=10.0)
    assert metrics.chattering_index(t, u, t0=5.0, t1=5.001) == pytest.approx(0.0)  # two samples


def test_reversal_through_a_sample_where_the_velocity_is_zero():
    """q_r = t − t²/2 reverses at t = 1 s, a sample where q̇_r = 1 − t is exactly 0: the sign
    goes +, 0, −, and the product test sign(q̇_k)·sign(q̇_k+1) < 0 missed it."""
    ts = np.arange(0.0, 2.01, 0.25)
    vel = 1.0 - ts
    assert vel[4] == 0.0
    e = np.where(ts == 1.0, 0.3, 0.1)
    times, errs = metrics.reversal_errors(ts, e, vel, half_width=0.3)
    np.testing.assert_array_equal(times, [1.0])
    np.testing.assert_array_equal(errs, [0.3])


@pytest.mark.parametrize("vel, expected", [
    ([1.0, 0.0, 0.0, 0.0, -1.0], [2.0]),   # at rest from 1 s to 3 s: the middle of the rest
    ([1.0, 0.0, 0.0, 1.0, 1.0], []),       # stops and goes on the same way: no reversal
    ([0.0, 0.0, 1.0, 1.0, 1.0], []),       # starts from rest: no direction before
    ([1.0, 1.0, 1.0, 0.0, 0.0], []),       # comes to rest at the end: no direction after
    ([1.0, -1.0, 0.0, 1.0, 1.0], [0.5, 2.0]),
    ([0.0, 0.0, 0.0, 0.0, 0.0], []),
])
def test_reversal_instants_around_zero_velocity(vel, expected):
    ts = np.arange(5.0)
    times, errs = metrics.reversal_errors(ts, np.zeros(5), vel, half_width=1.0)
    np.testing.assert_array_equal(times, expected)
    assert errs.shape == times.shape


def test_reversal_window_without_a_sample_is_refused():
    """A half-width under half the sample spacing can hold no sample (np.max of nothing)."""
    ts = np.arange(5.0)
    with pytest.raises(ValueError, match=r"^half_width: expected a window holding at least one "
                                         r"sample around the reversal at 2\.5 s"):
        metrics.reversal_errors(ts, np.zeros(5), [1.0, 1.0, 1.0, -1.0, -1.0], half_width=0.1)


def test_high_frequency_fraction_checks_cutoff_for_a_constant_torque():
    """A constant torque has no power, and the cutoff used to be checked only when there was."""
    for bad in (float("nan"), -1.0, 0.0, "10", None):
        with pytest.raises(ValueError, match=r"^cutoff: expected"):
            metrics.high_frequency_fraction(t, np.ones_like(t), bad)
    assert metrics.high_frequency_fraction(t, np.ones_like(t), 10.0) == 0.0


SCALARS = {  # argument: (call, whether None means its default)
    "target": (lambda x: metrics.overshoot(t, 1 - np.exp(-t), x), False),
    "y0": (lambda x: metrics.settling_time(t, 1 - np.exp(-t), 1.0, y0=x), True),
    "lo": (lambda x: metrics.rise_time(t, 1 - np.exp(-t), 1.0, lo=x), False),
    "t_start": (lambda x: metrics.time_to_track(t, np.exp(-t), 0.1, t_start=x), True),
    "t0": (lambda x: metrics.rmse(t, np.exp(-t), t0=x), True),
    "t_disturbance": (lambda x: metrics.recovery_time(t, np.exp(-t), x, 0.1), False),
}


@pytest.mark.parametrize("arg", sorted(SCALARS))
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), None, "1.0", True, np.array([1.0]),
                                 np.array([[1.0], [2.0]])],
                         ids=["nan", "inf", "None", "str", "bool", "1-element", "2-D"])
def test_scalar_arguments_must_be_finite_real_numbers(arg, bad):
    call, optional = SCALARS[arg]
    if bad is None and optional:
        assert math.isfinite(call(None))
        return
    with pytest.raises(ValueError, match=rf"^{arg}: expected a (real|finite) number"):
        call(bad)


def test_array_given_as_a_string_names_the_argument():
    with pytest.raises(ValueError, match=r"^error: expected a real array, got 'abc'"):
        metrics.rmse(t[:3], "abc")
    with pytest.raises(ValueError, match=r"^t: expected a real array, got '0 1 2'"):
        metrics.rmse("0 1 2", [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"^t: expected finite values"):
        metrics.rmse([0.0, np.nan, 2.0], [0.0, 0.0, 0.0])


def test_settling_time_refuses_a_step_of_zero_size():
    """A band of band·|target − y0| is empty when target = y0: refused, like overshoot."""
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ValueError, match=r"target: expected a value different from y0 = 0.0"):
        metrics.settling_time(t, np.zeros_like(t), 0.0)
    with pytest.raises(ValueError, match=r"target: expected a value different from y0 = 0.5"):
        metrics.settling_time(t, np.full_like(t, 0.5), 0.5, y0=0.5)


def test_steady_state_error_refuses_a_window_longer_than_the_record():
    t = np.linspace(0.0, 2.0, 21)
    e = np.where(t < 1.0, 1.0, 0.0)
    assert metrics.steady_state_error(t, e, 0.5) == 0.0
    assert metrics.steady_state_error(t, e, 2.0) == pytest.approx(10 / 21)  # the whole record
    with pytest.raises(ValueError, match=r"window: expected at most the record's length 2.0 s, got 3.0"):
        metrics.steady_state_error(t, e, 3.0)


# --- flat tops -------------------------------------------------------------------------------

_FT_W = 0.5                                   # rad/s: Case 4's sines reverse at π, 3π, … s
_FT_T = np.arange(0.0, 4 * np.pi + 1.0, 0.01)  # [s], a top at π and a bottom at 3π


def _dwell_of_sine(amplitude, band, w=_FT_W):
    """Analytic time a sine of ``amplitude`` stays within ``band`` of its extreme [s]."""
    return 2.0 * np.arccos(1.0 - band / amplitude) / w


def test_a_joint_that_follows_its_reference_has_no_flat_top():
    ref = 0.26 * np.sin(_FT_W * _FT_T)
    times, excess = metrics.flat_tops(_FT_T, ref, ref, 0.26 * _FT_W * np.cos(_FT_W * _FT_T),
                                      band=0.0026)
    np.testing.assert_allclose(times, [np.pi, 3 * np.pi], atol=1e-6)
    np.testing.assert_array_equal(excess, [0.0, 0.0])


@pytest.mark.parametrize("lag", [0.1, 0.3, 0.6])
def test_a_late_joint_has_no_flat_top(lag):
    """A lag moves the extreme, not its dwell: within one sample of none (the window, 1 s
    either side, still holds the late extreme)."""
    ref = 0.26 * np.sin(_FT_W * _FT_T)
    q = 0.26 * np.sin(_FT_W * (_FT_T - lag))
    _, excess = metrics.flat_tops(_FT_T, q, ref, 0.26 * _FT_W * np.cos(_FT_W * _FT_T), band=0.0026)
    assert np.all(np.abs(excess) <= 0.01 + 1e-12)


def test_a_smaller_amplitude_dwells_as_the_analytic_sine_does():
    """A joint at 80 % of the amplitude dwells, within the same band, 2·acos(1 − δ/A)/ω: the
    measure is a dwell, and matches its closed form to a sample."""
    A, band = 0.26, 0.0026
    ref = A * np.sin(_FT_W * _FT_T)
    q = 0.8 * ref
    _, excess = metrics.flat_tops(_FT_T, q, ref, A * _FT_W * np.cos(_FT_W * _FT_T), band=band)
    want = _dwell_of_sine(0.8 * A, band) - _dwell_of_sine(A, band)
    np.testing.assert_allclose(excess, [want, want], atol=0.021)


@pytest.mark.parametrize("plateau", [0.05, 0.2, 0.3])
def test_a_plateau_at_the_extremes_is_measured_as_its_length(plateau):
    """The joint stops for ``plateau`` seconds at each extreme (the top at π, the bottom at 3π)
    and then goes on as the sine, late by as much: its excess dwell is the plateau, within
    one sample time either way (the late bottom's stretch, from 3π + plateau − 0.28 s to
    3π + 2·plateau + 0.28 s, the 1 % band's, stays inside
    the window of ±1 s)."""
    A, w = 0.26, _FT_W
    ref = A * np.sin(w * _FT_T)
    shifted = np.where(_FT_T < np.pi, _FT_T,
                       np.where(_FT_T < np.pi + plateau, np.pi, _FT_T - plateau))
    shifted = np.where(shifted < 3 * np.pi, shifted,
                       np.where(_FT_T < 3 * np.pi + 2 * plateau, 3 * np.pi, _FT_T - 2 * plateau))
    q = A * np.sin(w * shifted)
    _, excess = metrics.flat_tops(_FT_T, q, ref, A * w * np.cos(w * _FT_T), band=0.0026)
    np.testing.assert_allclose(excess, [plateau, plateau], atol=0.0101)


@pytest.mark.parametrize("kw, name", [(dict(band=0.0), "band"), (dict(band=-1e-3), "band"),
                                      (dict(band=1e-3, half_width=0.0), "half_width")])
def test_flat_tops_refuses_bad_parameters(kw, name):
    ref = np.sin(_FT_W * _FT_T)
    with pytest.raises(ValueError, match=rf"^{name}: expected a positive number"):
        metrics.flat_tops(_FT_T, ref, ref, np.cos(_FT_W * _FT_T), **kw)


def test_flat_tops_refuses_signals_of_another_shape():
    ref = np.sin(_FT_W * _FT_T)
    with pytest.raises(ValueError, match=r"^angle: expected shape"):
        metrics.flat_tops(_FT_T, ref[:-1], ref, np.cos(_FT_W * _FT_T), band=1e-3)
