"""The paper's cases: how each is run, and the numbers each run is reduced to.

:func:`run_case` runs one of :data:`CASES` under a scenario's
:class:`~flexexo.reproduction.assumptions.Assumptions` (the horizons, the fault
and the windows below are the paper's Section 4, or stated choices where it
is silent); :func:`case_numbers` reduces its runs to the case's typed numbers
(:mod:`flexexo.reproduction.numbers`), which the claims judge.
:func:`fault_perturbation` and :func:`cancellation_residuals` measure what the
sliding-mode laws must absorb, for the book's chapters.
"""
from __future__ import annotations

import math

import numpy as np

from flexexo.analysis import metrics
from flexexo.model.dynamics import cancellation_residual
from flexexo.reproduction.numbers import (Case1Numbers, Case1Run, Case2Numbers, Case2Run,
                                          Case3Numbers, Case4Numbers, Case4Run, RunStatus,
                                          SamplingNumbers, SamplingRun)
from flexexo.reproduction.scenarios import sine_reference, step_reference
from flexexo.reproduction.assumptions import PARAMETRIC_ERROR, Assumptions
from flexexo.sim.disturbances import ActuatorFault, ExternalTorque
from flexexo.sim.loss import DEFAULT_LOSS, LossCriterion, loss_measures
from flexexo.sim.simulation import simulate

__all__ = ["CASES", "T_STEP", "T_FAULT", "T_SINE", "FAULT_TIME", "FAULT_GAIN", "CASE3_LAMBDAS",
           "TS_SWEEP", "STEADY", "RMSE_WINDOW", "SAMPLING_FROM", "CASE3_WINDOW", "REVERSAL_FROM",
           "PEAK_BAND", "REVERSAL_WINDOW", "FLAT_TOP_BAND", "FLAT_TOP_WINDOW", "TRACKS_FRACTION", "run_case", "run_record",
           "case_numbers", "peak_near_reversal", "fault_perturbation", "MODEL_ERRORS",
           "cancellation_residuals", "protocol"]

#: Case 1 horizon [s].
T_STEP = 5.0
#: Case 2 horizon [s].
T_FAULT = 12.0
#: Horizon of Cases 3, 4 and the sampling sweep [s], as Figures 5–7.
T_SINE = 20.0
#: Case 2's fault time [s], Section 4.
FAULT_TIME = 5.9
#: Case 2's torque gain, "increased by 50 %".
FAULT_GAIN = 1.5
#: Case 3's values of λ, Section 4.
CASE3_LAMBDAS = (-0.45, -0.3, -0.1)
#: Sample times of the sampling sweep [s].
TS_SWEEP = (0.001, 0.002, 0.005, 0.01, 0.02)
#: Window of Case 4's steady-state error [s].
STEADY = (10.0, 20.0)
#: Window of Case 4's RMS errors [s].
RMSE_WINDOW = (2.0, 20.0)
#: Where the sampling sweep's RMS error starts [s]: after the start-up transient.
SAMPLING_FROM = 5.0
#: Window of Case 3's chattering and RMS error [s].
CASE3_WINDOW = (5.0, 20.0)
#: Where Case 4's largest error is looked for [s]: after the start-up transient.
REVERSAL_FROM = 5.0
#: Relative band under Case 4's largest ``|e1|``: every sample inside it counts as "the largest",
#: since where the error has a plateau, which sample is largest is a matter of rounding.
PEAK_BAND = 1e-3
#: How near a reversal the largest error must lie [s].
REVERSAL_WINDOW = 0.5
#: Case 4's "flat top" (:func:`flexexo.analysis.metrics.flat_tops`): a joint is "at" its extreme
#: within this fraction of its amplitude (1 %: 0.15° on joint 1, 0.2° on joint 2, above one
#: encoder count, 0.09°) ...
FLAT_TOP_BAND = 0.01
#: ... looked for within this time of each reversal after :data:`REVERSAL_FROM` [s] (the
#: sines' reversals are 2π s apart; a joint that lags the reference by up to about half
#: this still has its extreme inside).
FLAT_TOP_WINDOW = 1.0

#: Plausibility: a scenario "could produce the paper's kind of result" if ISTSMC tracks
#: Case 4 with an RMS error below this fraction of each joint's amplitude.
TRACKS_FRACTION = 0.1

#: The cases run for every scenario and seed.
CASES = ("case1", "case2", "case3", "case4", "sampling")


def protocol() -> dict:
    """How every case is run and reduced, as plain data: what a saved study depends on
    besides the scenario's assumptions and the claims' rules.

    A study committed with the book (the verdict maps, the Monte Carlo plants, the tuning)
    was computed under one protocol; a change of a horizon, the fault, a window or the loss
    criterion moves its results, although at some points it leaves the numbers alone (a
    shorter Case 2 changes nothing where every run is lost at the fault). The test suite
    compares this with the protocol the committed studies were made under.

    Returns
    -------
    dict
        The module's constants by name (the cases, the horizons [s], the fault's time [s]
        and gain, Case 3's λ, the sampling sweep's sample times [s], the windows [s] and
        bands; tuples as lists), ``sines``: Case 4's ``[amplitude [rad], ω [rad/s]]`` per
        joint, and ``loss``: the loss criterion's fields.

    Examples
    --------
    >>> protocol()["T_FAULT"], protocol()["FAULT_TIME"]
    (12.0, 5.9)
    """
    import dataclasses

    def plain(v):
        return [plain(x) for x in v] if isinstance(v, (tuple, list)) else v

    names = ("CASES", "T_STEP", "T_FAULT", "T_SINE", "FAULT_TIME", "FAULT_GAIN", "CASE3_LAMBDAS",
             "TS_SWEEP", "STEADY", "RMSE_WINDOW", "SAMPLING_FROM", "CASE3_WINDOW",
             "REVERSAL_FROM", "PEAK_BAND", "REVERSAL_WINDOW", "FLAT_TOP_BAND",
             "FLAT_TOP_WINDOW", "TRACKS_FRACTION")
    out = {n: plain(globals()[n]) for n in names}
    sines = sine_reference()
    out["sines"] = [[s.amplitude, s.omega] for s in (sines.joint1, sines.joint2)]
    out["loss"] = dataclasses.asdict(DEFAULT_LOSS)
    return out


def _sim(a: Assumptions, ctrl, ref, T, seed, **kw):
    return simulate(a.plant(), ctrl, ref, T, x0=a.start(ref, seed), **a.sim_kwargs(seed), **kw)


def _case2_disturbance(a: Assumptions, ctrl, ref, seed):
    if a.case2_disturbance == "gain":
        return [ActuatorFault(FAULT_TIME, (1.0, FAULT_GAIN))]
    # Additive: half the motor-2 torque commanded at the fault, held from then on.
    pre = _sim(a, ctrl, ref, FAULT_TIME + a.Ts, seed)
    if not pre.ok:
        return []
    k = int(round(FAULT_TIME / a.Ts))
    return [ExternalTorque(FAULT_TIME, T_FAULT + 1.0, (0.0, 0.0, 0.0, 0.5 * pre.tau[k, 1]))]


def _reference(a: Assumptions, which: str):
    return sine_reference() if which == "sine" else step_reference(a)


def run_case(case: str, a: Assumptions, seed: int = 0) -> dict:
    """Run one case under ``a``; returns ``{run name: SimulationResult}``.

    Parameters
    ----------
    case : {"case1", "case2", "case3", "case4", "sampling"}
        One of :data:`CASES`.
    a : Assumptions
        The scenario's assumptions: plant, controllers, sensor, friction,
        torque limit and the case readings.
    seed : int
        Seed of the sensors' randomness.

    Returns
    -------
    dict
        ``{run name: SimulationResult}``: ``"PID"``, ``"STSMC"``,
        ``"ISTSMC"`` for Cases 1, 2 and 4; ``"λ = -0.45"`` … for each of
        :data:`CASE3_LAMBDAS` (ISTSMC) in Case 3; ``"STSMC Ts=1 ms"``,
        ``"ISTSMC Ts=1 ms"`` … for each of :data:`TS_SWEEP` in the sampling
        sweep.

    Raises
    ------
    ValueError
        If ``case`` is not one of :data:`CASES`.
    """
    if case == "case1":
        ref = step_reference(a)
        return {n: _sim(a, c, ref, T_STEP, seed) for n, c in a.controllers().items()}
    if case == "case2":
        ref = _reference(a, a.case2_reference)
        return {n: _sim(a, c, ref, T_FAULT, seed, disturbances=_case2_disturbance(a, c, ref, seed))
                for n, c in a.controllers().items()}
    if case == "case3":
        ref = _reference(a, a.case3_reference)
        return {f"λ = {lam}": _sim(a, a.istsmc(lam), ref, T_SINE, seed) for lam in CASE3_LAMBDAS}
    if case == "case4":
        ref = sine_reference()
        return {n: _sim(a, c, ref, T_SINE, seed) for n, c in a.controllers().items()}
    if case == "sampling":
        ref, runs = sine_reference(), {}
        for Ts in TS_SWEEP:
            b = a.replace(Ts=Ts)
            for name, c in (("STSMC", b.stsmc()), ("ISTSMC", b.istsmc())):
                runs[f"{name} Ts={Ts * 1e3:g} ms"] = _sim(b, c, ref, T_SINE, seed)
        return runs
    raise ValueError(f"case: expected one of {list(CASES)}, got {case!r}")


def _status(r) -> dict:
    """``ok``, ``status`` and ``t_end`` (when the run stopped [s]) of a run, and for a lost
    run ``lost_since``, when the stretch that lost it began [s]."""
    t_end = float(r.t[-1] + r.meta["Ts"]) if len(r.t) else 0.0
    out = {"ok": r.ok, "status": r.status, "t_end": t_end}
    if r.status == "lost":
        out["lost_since"] = float(r.meta["lost"]["since"])
    return out


def _status_of_all(runs) -> dict:
    """The status of several runs judged together: ``ok`` if all finished, else ``diverged``
    if one diverged, else ``lost``; ``t_end`` the earliest stop [s]."""
    sts = [_status(r) for r in runs]
    kinds = {st["status"] for st in sts}
    status = "diverged" if "diverged" in kinds else ("lost" if "lost" in kinds else "ok")
    return {"ok": status == "ok", "status": status, "t_end": min(st["t_end"] for st in sts)}


def _gravity(q, p) -> np.ndarray:
    """G(q) of ``p`` at every row of ``q`` (N, 2) [N·m]."""
    from flexexo.model.dynamics import casadi_function

    x = np.zeros((8, len(q)))
    x[0:2] = np.asarray(q, dtype=float).T
    fn = casadi_function("gravity_vector").map(len(q))
    return np.array(fn(x, np.repeat(p.to_vector()[:, None], len(q), axis=1)), dtype=float).T


def _trouble_from(st: dict) -> float:
    """When a run's trouble began [s]: inf for a finished run, the start of the stretch that
    lost the arm for a lost one, the stop for a diverged one."""
    if st["ok"]:
        return math.inf
    return st.get("lost_since", st["t_end"])


def run_record(r) -> dict:
    """How one run ended and how near it came to each loss limit (every run of every seed).

    Parameters
    ----------
    r : SimulationResult

    Returns
    -------
    dict
        ``status``, ``message``, ``t_end`` [s] (and ``lost_since`` [s] for a
        lost run), and the measures of :func:`flexexo.sim.loss.loss_measures`
        over the run's samples: ``max_abs_q_rad``, ``longest_error_over_s``,
        ``longest_pinned_s``, ``max_windup_rad``.
    """
    st = _status(r)
    del st["ok"]
    return {**st, "message": r.message,
            **loss_measures(r.t, r.q, r.theta, r.error, r.tau, np.asarray(r.meta["tau_max"], float),
                            LossCriterion(**r.meta["loss"]) if r.meta.get("loss") else DEFAULT_LOSS)}


def _amplitude(a: Assumptions, which: str) -> float:
    return math.radians(20.0 if which == "sine" else a.step_deg)


def case_numbers(case: str, runs: dict, a: Assumptions):
    """The numbers the claims need from one case's runs (see ``flexexo.reproduction.claims.MEASURES``).

    Parameters
    ----------
    case : {"case1", "case2", "case3", "case4", "sampling"}
        One of :data:`CASES`.
    runs : dict
        ``{run name: SimulationResult}`` of that case, as :func:`run_case`
        returns it.
    a : Assumptions
        The assumptions the runs were made under (step height, tracking
        band, Case 2's reference).

    Returns
    -------
    Case1Numbers, Case2Numbers, Case3Numbers, Case4Numbers or SamplingNumbers
        The case's numbers (:mod:`flexexo.reproduction.numbers`, where each
        field's unit is stated), one entry per controller; Case 3's is one
        entry for ISTSMC (the status of all its runs) and lists over
        :data:`CASE3_LAMBDAS`. A time that never comes is inf; a number of
        a run that did not finish is NaN.

    Raises
    ------
    ValueError
        If ``case`` is not one of :data:`CASES`.
    """
    if case == "case1":
        target = math.radians(a.step_deg)
        band = a.track_band * target
        return Case1Numbers(**{n.lower(): Case1Run(
            **_status(r),
            overshoot_pct=metrics.overshoot(r.t, r.q[:, 1], target, y0=0.0) if r.ok else math.nan,
            time_to_track_s=metrics.time_to_track(r.t, r.error[:, 1], band) if r.ok else math.inf,
            # "no overshoot" means something only of a run that got there
            reached_band=bool(r.ok and np.any(np.abs(r.error[:, 1]) <= band)))
            for n, r in runs.items()})
    if case == "case2":
        return Case2Numbers(**{n.lower(): _case2_run(r, a) for n, r in runs.items()})
    if case == "case3":
        rm, ch = [], []
        for r in runs.values():
            w = (r.t >= CASE3_WINDOW[0]) & (r.t <= CASE3_WINDOW[1])
            rm.append(math.degrees(metrics.rmse(r.t[w], r.error[w, 1])) if r.ok else math.nan)
            ch.append(metrics.chattering_index(r.t[w], r.tau[w, 1]) if r.ok else math.nan)
        return Case3Numbers(RunStatus(**_status_of_all(list(runs.values()))), tuple(CASE3_LAMBDAS),
                            tuple(rm), tuple(ch))
    if case == "case4":
        return Case4Numbers(**{n.lower(): _case4_run(r, a) for n, r in runs.items()})
    if case == "sampling":
        out = {}
        for name in ("STSMC", "ISTSMC"):
            rs = {Ts: runs[f"{name} Ts={Ts * 1e3:g} ms"] for Ts in TS_SWEEP}
            rm = {}
            for Ts, r in rs.items():
                w = r.t >= SAMPLING_FROM
                rm[f"{Ts * 1e3:g}"] = (math.degrees(metrics.rmse(r.t[w], r.error[w, 1]))
                                       if r.ok and w.sum() > 1 else math.inf)
            lo, hi = rm[f"{TS_SWEEP[0] * 1e3:g}"], rm[f"{TS_SWEEP[-1] * 1e3:g}"]
            out[name.lower()] = SamplingRun(**_status_of_all(rs.values()), rmse_deg=rm,
                                            growth=hi / lo if math.isfinite(hi) and lo > 0 else math.inf)
        return SamplingNumbers(**out)
    raise ValueError(f"case: expected one of {list(CASES)}, got {case!r}")


def _case2_run(r, a: Assumptions) -> Case2Run:
    """One run of Case 2: stable before the fault, and its recovery band and time."""
    st = _status(r)
    before = _trouble_from(st) > FAULT_TIME
    band_deg, recovery = math.nan, math.inf
    if r.ok:
        amp = _amplitude(a, a.case2_reference)
        win = (r.t >= FAULT_TIME - 1.0) & (r.t < FAULT_TIME)
        band = max(a.track_band * amp, 2.0 * float(np.max(np.abs(r.error[win, 1]))))
        band_deg = math.degrees(band)
        recovery = metrics.recovery_time(r.t, r.error[:, 1], FAULT_TIME, band)
    return Case2Run(**st, stable_before_fault=before, diverged_after_fault=before and not r.ok,
                    band_deg=band_deg, recovery_s=recovery)


def _case4_run(r, a: Assumptions) -> Case4Run:
    """One run of Case 4: its status, and its measures if it finished."""
    if not r.ok:
        return Case4Run(**_status(r))
    amps = (math.radians(15.0), math.radians(20.0))
    late = r.t >= RMSE_WINDOW[0]
    steady = (r.t >= STEADY[0]) & (r.t <= STEADY[1])
    rev, revt = [], None
    for j in (0, 1):
        times, errs = metrics.reversal_errors(r.t[late], r.error[late, j], r.ref[late, 2 + j])
        rev.append(math.degrees(float(np.mean(errs))) if errs.size else math.nan)
        revt = times if j == 0 else revt
    after = r.t >= REVERSAL_FROM  # the start-up transient is not a reversal error
    net = r.tau - _gravity(r.q, a.model())  # the torque beyond holding the arm up
    tmax = float(r.t[after][np.argmax(np.abs(r.error[after, 0]))])
    return Case4Run(
        **_status(r),
        time_to_track_s=max(metrics.time_to_track(r.t, r.error[:, j], a.track_band * amps[j])
                            for j in (0, 1)),
        rmse_deg=tuple(math.degrees(metrics.rmse(r.t[late], r.error[late, j])) for j in (0, 1)),
        steady_error_deg=tuple(math.degrees(float(np.mean(np.abs(r.error[steady, j]))))
                               for j in (0, 1)),
        reversal_error_deg=tuple(rev),
        t_max_error_s=tmax,
        reversal_times_s=tuple(revt.tolist()),
        # NaN where the run cannot decide (None would not survive the JSON file)
        max_error_near_reversal=_undecided_as_nan(
            peak_near_reversal(r.t[after], r.error[after, 0], revt,
                               within=REVERSAL_WINDOW, band=PEAK_BAND)),
        flat_top_s=tuple(_flat_top(r, j, after, amps[j]) for j in (0, 1)),
        peak_torque_Nm=tuple(float(np.max(np.abs(r.tau[:, j]))) for j in (0, 1)),
        peak_torque_net_Nm=tuple(float(np.max(np.abs(net[:, j]))) for j in (0, 1)),
        tracks=all(metrics.rmse(r.t[late], r.error[late, j]) < TRACKS_FRACTION * amps[j]
                   for j in (0, 1)),
        chattering_Nm_per_s=tuple(metrics.chattering_index(r.t, r.tau[:, j]) for j in (0, 1)))


def _flat_top(r, j: int, after, amplitude: float) -> float:
    """Joint ``j``'s mean excess dwell at the reversals in ``after`` [s]; NaN without any."""
    _, excess = metrics.flat_tops(r.t[after], r.q[after, j], r.ref[after, j], r.ref[after, 2 + j],
                                  band=FLAT_TOP_BAND * amplitude, half_width=FLAT_TOP_WINDOW)
    return float(np.mean(excess)) if excess.size else math.nan


def peak_near_reversal(t, error, reversals, within: float = REVERSAL_WINDOW,
                       band: float = PEAK_BAND):
    """Whether the largest ``|error|`` lies within ``within`` of a reversal.

    Every sample whose ``|error|`` is within ``band`` (relative) of the
    largest counts as the largest: on a plateau, which of them is largest
    depends on the last bits of the arithmetic, so the answer must hold for
    all of them.

    Parameters
    ----------
    t, error : (n,) array_like
        Sample times [s] and the error [rad].
    reversals : array_like or None
        Times of the reference's reversals [s].
    within : float
        Window around a reversal [s].
    band : float
        Relative band under the largest ``|error|``.

    Returns
    -------
    bool or None
        True if every sample in the band lies within the window of a
        reversal, False if none does (or there is no reversal), None
        (undecided) otherwise.

    Examples
    --------
    >>> t = np.arange(0.0, 4.0, 0.5)
    >>> peak_near_reversal(t, [0, 1, 5, 1, 0, 1, 2, 1], [1.0])
    True
    >>> peak_near_reversal(t, [0, 1, 5, 1, 0, 1, 5, 1], [1.0])  # a second peak, far
    """
    t, mag = np.asarray(t, dtype=float), np.abs(np.asarray(error, dtype=float))
    rev = np.asarray([] if reversals is None else reversals, dtype=float)
    if rev.size == 0 or mag.size == 0:
        return False
    top = t[mag >= (1.0 - band) * mag.max()]
    near = np.min(np.abs(top[:, None] - rev[None, :]), axis=1) <= within
    return True if near.all() else (False if not near.any() else None)


def _undecided_as_nan(flag):
    return math.nan if flag is None else flag


def fault_perturbation(run, model, reading: str = "gain", gain: float = FAULT_GAIN,
                       torque: float | None = None) -> np.ndarray:
    """What Case 2's disturbance adds to ṡ, in the units the sliding-mode law works in.

    With the law's torque ``τ = A⁻¹(v − b − u_m)`` (the explicit form of
    Eq. (9), ``q⁽⁴⁾ = Aτ + b`` for the model), a delivered torque ``gτ`` on
    motor 2 gives ``ṡ = u_m − A(g − I)τ``, and an additive motor torque
    ``w`` gives ``ṡ = u_m − A w``: the residual φ of Eq. (11)
    (:func:`flexexo.model.dynamics.cancellation_residual`) when the model is the
    plant and only the drive is faulted. The reaching law must absorb that
    term through ``z``, whose rate is ``k2·|s|^(1+2λ)``.

    Parameters
    ----------
    run : SimulationResult
        A run before the fault, whose states and torques set the size.
    model : Params
        The controller's model (A depends on q).
    reading : {"gain", "additive"}
    gain : float
        The torque gain on motor 2 ("gain" reading).
    torque : float, optional
        The additive motor-2 torque [N·m]; by default half the torque
        commanded at the fault time ("additive" reading).

    Returns
    -------
    numpy.ndarray, shape (N, 2)
        The perturbation of ṡ at each sample of ``run`` [rad/s⁴].
    """
    from flexexo.model.dynamics import linearization

    if reading not in ("gain", "additive"):
        raise ValueError(f"reading: expected 'gain' or 'additive', got {reading!r}")
    if reading == "additive" and torque is None:
        k = min(int(round(FAULT_TIME / run.meta["Ts"])), len(run.t) - 1)
        torque = 0.5 * run.tau[k, 1]
    out = np.empty((len(run.t), 2))
    for i, (x, tau) in enumerate(zip(run.x, run.tau)):
        A = np.asarray(linearization(x, model)[0], dtype=float)
        extra = np.array([0.0, (gain - 1.0) * tau[1]]) if reading == "gain" else np.array([0.0, torque])
        out[i] = -A @ extra
    return out


#: The plants that differ from the base's model by one thing, for :func:`cancellation_residuals`.
MODEL_ERRORS = {
    "distributed mass": dict(plant_links="rigid_body"),
    "parametric error": dict(plant_factors=PARAMETRIC_ERROR),
}


def cancellation_residuals(a: Assumptions, case: str = "case4", seed: int = 0) -> dict:
    """φ of Eq. (11) along the sliding-mode runs of one case under ``a``.

    Parameters
    ----------
    a : Assumptions
        The scenario (plant, model, controllers, sensors).
    case : {"case1", "case2", "case3", "case4"}
    seed : int

    Returns
    -------
    dict
        ``{run name: (run, phi, rate)}`` for each sliding-mode run: the
        :class:`~flexexo.sim.results.SimulationResult`, φ at its samples
        (N, 2) [rad/s⁴] from :func:`flexexo.model.dynamics.cancellation_residual`
        (the commanded torque, the true state), and the largest rate of the
        sampled φ per joint, ``max |Δφ|/Ts`` (2,) [rad/s⁵], which includes the
        steps of the held torque.
    """
    out, controllers = {}, a.controllers()
    for name, run in run_case(case, a, seed).items():
        ctrl = controllers.get(name)
        if ctrl is None or not hasattr(ctrl, "c"):
            continue  # the PID cancels nothing
        phi = cancellation_residual(run.x, run.tau, ctrl.c, a.plant(), a.model())
        rate = (np.abs(np.diff(phi, axis=0)).max(axis=0) / a.Ts if len(phi) > 1
                else np.full(2, np.nan))
        out[name] = (run, phi, rate)
    return out

