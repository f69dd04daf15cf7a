"""The paper's cases, rerun under every scenario, and the verdict matrix.

For each :class:`~flexexo.reproduction.scenarios.Scenario` and each of its seeds,
:func:`run_scenario` runs Cases 1–4 and the sampling sweep and reduces each
run to the numbers the claims need (:func:`case_numbers`). The claims of
:data:`flexexo.reproduction.claims.CLAIMS` are then judged once per scenario from those
numbers (:func:`flexexo.reproduction.claims.judge`), giving the :class:`Matrix`: one row
per claim, one column per scenario, and for each claim the last rung of the
ladder up to which it holds.

:func:`run_all` does all of it and writes ``matrix.json`` (schema
:data:`SCHEMA`), ``matrix.md``, ``numbers.json`` (every number of every
seed) and the runs of seed 0 as NPZ files under ``data/<scenario>/``.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from flexexo import _manifest
from flexexo.analysis import metrics
from flexexo.reproduction.claims import CLAIMS, VERDICT_LABELS, VERDICTS, judge
from flexexo.sim.loss import DEFAULT_LOSS, LossCriterion, loss_measures
from flexexo.model.dynamics import cancellation_residual
from flexexo.reproduction.scenarios import (LADDER, PARAMETRIC_ERROR, SCENARIOS, TORQUE_LIMIT, Assumptions,
                               Scenario, sine_reference, step_reference)
from flexexo.sim.disturbances import ActuatorFault, ExternalTorque
from flexexo.sim.simulation import simulate

__all__ = ["SCHEMA", "CASES", "Matrix", "run_case", "case_numbers", "run_scenario", "run_all",
           "load_or_run", "fingerprint", "run_record", "fault_perturbation", "cancellation_residuals",
           "MODEL_ERRORS", "OUTPUT_ENTRIES", "MANIFEST", "judge_all", "write_snapshot", "md_cell", "plausibility", "T_STEP", "T_FAULT", "T_SINE",
           "FAULT_TIME", "FAULT_GAIN", "PLAUSIBILITY_CRITERIA", "plausible", "CASE3_LAMBDAS", "TS_SWEEP", "STEADY", "CASE3_WINDOW",
           "RMSE_WINDOW", "SAMPLING_FROM", "SPEED_LIMIT", "WINDUP_LIMIT", "TRACKS_FRACTION", "peak_near_reversal",
           "REVERSAL_FROM", "PEAK_BAND", "REVERSAL_WINDOW"]

#: Version of the layout of ``matrix.json``; later columns (discretizations,
#: tuned gains, studies) add scenarios without changing it.
SCHEMA = "flexexo.verdict-matrix/1"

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
#: Plausibility: speed a drive can give at the reducer output [rad/s]: a small
#: DC motor's no-load speed of about 8000 rpm behind the assumed 30:1 reducer.
SPEED_LIMIT = 8000 * 2 * math.pi / 60 / 30
#: Plausibility: largest wind-up of a torsion spring taken as credible [rad] (half a turn).
WINDUP_LIMIT = math.pi

#: Plausibility: a scenario "could produce the paper's kind of result" if ISTSMC tracks
#: Case 4 with an RMS error below this fraction of each joint's amplitude.
TRACKS_FRACTION = 0.1

#: The cases run for every scenario and seed.
CASES = ("case1", "case2", "case3", "case4", "sampling")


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


def case_numbers(case: str, runs: dict, a: Assumptions) -> dict:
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
    dict
        Plain numbers (floats, bools, lists), per run name, each with
        ``"ok"`` and ``"t_end"`` (when the run stopped [s]). Case 1:
        ``overshoot_pct`` [% of the step], ``time_to_track_s`` [s]. Case 2:
        ``stable_before_fault``, ``diverged_after_fault``, ``band_deg``
        [deg], ``recovery_s`` [s]; Case 1 also ``reached_band``, whether
        ``|e2|`` ever came within the tracking band. Case 4 (runs that
        finished): ``time_to_track_s`` [s] of the slower joint, per joint (2
        values) ``rmse_deg``, ``steady_error_deg``, ``reversal_error_deg``
        [deg], ``peak_torque_Nm`` and ``peak_torque_net_Nm`` (of ``τ −
        G(q)``, G of the controllers' model) [N·m], ``chattering_Nm_per_s``
        [N·m/s], ``tracks`` (both joints' RMS error below
        :data:`TRACKS_FRACTION` of the amplitude), and
        ``t_max_error_s``, ``reversal_times_s`` [s],
        ``max_error_near_reversal`` (:func:`peak_near_reversal`; NaN where
        undecided). Case 3 is one entry ``"ISTSMC"``
        (status of all its runs) and lists over :data:`CASE3_LAMBDAS`:
        ``lambdas``, ``rmse_deg`` [deg], ``chattering_Nm_per_s`` [N·m/s].
        The sampling sweep, for ``"STSMC"`` and ``"ISTSMC"``: ``rmse_deg``
        ``{Ts in ms: deg}`` and ``growth``, the ratio of the RMS error at
        the largest to that at the smallest sample time. A time that never
        comes is inf; a number of a diverged run is NaN.

    Raises
    ------
    ValueError
        If ``case`` is not one of :data:`CASES`.
    """
    out = {}
    if case == "case1":
        target = math.radians(a.step_deg)
        for n, r in runs.items():
            band = a.track_band * target
            out[n] = {**_status(r),
                      "overshoot_pct": metrics.overshoot(r.t, r.q[:, 1], target, y0=0.0) if r.ok else math.nan,
                      "time_to_track_s": (metrics.time_to_track(r.t, r.error[:, 1], band)
                                          if r.ok else math.inf),
                      # "no overshoot" means something only of a run that got there
                      "reached_band": bool(r.ok and np.any(np.abs(r.error[:, 1]) <= band))}
    elif case == "case2":
        amp = _amplitude(a, a.case2_reference)
        for n, r in runs.items():
            st = _status(r)
            before = _trouble_from(st) > FAULT_TIME
            d = {**st, "stable_before_fault": before, "diverged_after_fault": before and not r.ok,
                 "band_deg": math.nan, "recovery_s": math.inf}
            if r.ok:
                win = (r.t >= FAULT_TIME - 1.0) & (r.t < FAULT_TIME)
                band = max(a.track_band * amp, 2.0 * float(np.max(np.abs(r.error[win, 1]))))
                d["band_deg"] = math.degrees(band)
                d["recovery_s"] = metrics.recovery_time(r.t, r.error[:, 1], FAULT_TIME, band)
            out[n] = d
    elif case == "case3":
        rm, ch = [], []
        for r in runs.values():
            w = (r.t >= CASE3_WINDOW[0]) & (r.t <= CASE3_WINDOW[1])
            rm.append(math.degrees(metrics.rmse(r.t[w], r.error[w, 1])) if r.ok else math.nan)
            ch.append(metrics.chattering_index(r.t[w], r.tau[w, 1]) if r.ok else math.nan)
        rs = list(runs.values())
        out = {"ISTSMC": _status_of_all(rs),
               "lambdas": list(CASE3_LAMBDAS), "rmse_deg": rm, "chattering_Nm_per_s": ch}
    elif case == "case4":
        amps = (math.radians(15.0), math.radians(20.0))
        for n, r in runs.items():
            d = _status(r)
            if r.ok:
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
                d.update({
                    "time_to_track_s": max(metrics.time_to_track(r.t, r.error[:, j], a.track_band * amps[j])
                                           for j in (0, 1)),
                    "rmse_deg": [math.degrees(metrics.rmse(r.t[late], r.error[late, j])) for j in (0, 1)],
                    "steady_error_deg": [math.degrees(float(np.mean(np.abs(r.error[steady, j]))))
                                         for j in (0, 1)],
                    "reversal_error_deg": rev,
                    "t_max_error_s": tmax,
                    "reversal_times_s": revt.tolist(),
                    # NaN where the run cannot decide (None would not survive the JSON file)
                    "max_error_near_reversal": _undecided_as_nan(
                        peak_near_reversal(r.t[after], r.error[after, 0], revt,
                                           within=REVERSAL_WINDOW, band=PEAK_BAND)),
                    "peak_torque_Nm": [float(np.max(np.abs(r.tau[:, j]))) for j in (0, 1)],
                    "peak_torque_net_Nm": [float(np.max(np.abs(net[:, j]))) for j in (0, 1)],
                    "tracks": all(metrics.rmse(r.t[late], r.error[late, j]) < TRACKS_FRACTION * amps[j]
                                  for j in (0, 1)),
                    "chattering_Nm_per_s": [metrics.chattering_index(r.t, r.tau[:, j]) for j in (0, 1)],
                })
            out[n] = d
    elif case == "sampling":
        for name in ("STSMC", "ISTSMC"):
            rs = {Ts: runs[f"{name} Ts={Ts * 1e3:g} ms"] for Ts in TS_SWEEP}
            rm = {}
            for Ts, r in rs.items():
                w = r.t >= SAMPLING_FROM
                rm[f"{Ts * 1e3:g}"] = (math.degrees(metrics.rmse(r.t[w], r.error[w, 1]))
                                       if r.ok and w.sum() > 1 else math.inf)
            lo, hi = rm[f"{TS_SWEEP[0] * 1e3:g}"], rm[f"{TS_SWEEP[-1] * 1e3:g}"]
            out[name] = {**_status_of_all(rs.values()), "rmse_deg": rm, "growth": hi / lo if math.isfinite(hi) and lo > 0 else math.inf}
    else:
        raise ValueError(f"case: expected one of {list(CASES)}, got {case!r}")
    return out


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


def plausibility(all_runs: dict, a: Assumptions, numbers: dict) -> dict:
    """Is the scenario physically plausible, and could it give the paper's kind of result?

    From every run of a scenario that finished (sampling sweep excluded):
    the largest spring wind-up ``|θ − q|``, commanded torque and motor
    speed, against :data:`WINDUP_LIMIT`, the assumed drive's peak
    :data:`flexexo.reproduction.scenarios.TORQUE_LIMIT` (whether or not the scenario
    limits the torque) and :data:`SPEED_LIMIT`; and whether ISTSMC tracks
    Case 4 within :data:`TRACKS_FRACTION` of each joint's amplitude (RMS over
    2–20 s). Each is a pass/fail of :data:`PLAUSIBILITY_CRITERIA`.

    Parameters
    ----------
    all_runs : dict
        ``{case: {run name: SimulationResult}}`` for the cases of
        :data:`CASES`, as :func:`run_case` returns them.
    a : Assumptions
        The scenario's assumptions (its torque limit ``tau_max``).
    numbers : dict
        ``{case: numbers}`` from :func:`case_numbers`; ``"case4"`` is used.

    Returns
    -------
    dict
        ``max_windup_rad`` [rad], ``max_torque_Nm`` [N·m] and
        ``max_motor_speed_rad_s`` [rad/s], each with the run that reached it
        (``windup_run``, ``torque_run``, ``speed_run``: ``"<case> <run>"``,
        NaN and ``""`` if no run completed); ``windup_ok`` and ``speed_ok``
        against the limits; ``torque_limit_Nm`` (inf without a limit); and
        ``istsmc_tracks_case4``.
    """
    worst = {"windup": (math.nan, ""), "torque": (math.nan, ""), "speed": (math.nan, "")}
    for case, runs in all_runs.items():
        if case == "sampling":
            continue
        for name, r in runs.items():
            if not r.ok:
                continue  # a diverged run is reported as such, not as a demand on the drive
            for key, val in (("windup", np.max(np.abs(r.theta - r.q))), ("torque", np.max(np.abs(r.tau))),
                             ("speed", np.max(np.abs(r.dtheta)))):
                if not val <= worst[key][0]:  # also replaces the initial NaN
                    worst[key] = (float(val), f"{case} {name}")
    windup, torque, speed = (worst[k][0] for k in ("windup", "torque", "speed"))
    ist = numbers["case4"]["ISTSMC"]
    tracks = bool(ist["ok"] and all(ist["rmse_deg"][j] < TRACKS_FRACTION * amp
                                    for j, amp in enumerate((15.0, 20.0))))
    # With no finished run there is nothing to measure the demands on: those criteria are
    # undecided (None), and the scenario fails for that instead.
    none = not worst["windup"][1]
    out = {"max_windup_rad": windup, "windup_run": worst["windup"][1],
           "windup_ok": None if none else bool(windup <= WINDUP_LIMIT),
           "max_torque_Nm": torque, "torque_run": worst["torque"][1],
           "torque_limit_Nm": a.tau_max if a.tau_max is not None else math.inf,
           "torque_ok": None if none else bool(torque <= TORQUE_LIMIT),
           "max_motor_speed_rad_s": speed, "speed_run": worst["speed"][1],
           "speed_ok": None if none else bool(speed <= SPEED_LIMIT),
           "istsmc_tracks_case4": tracks}
    out["fails"] = ([NO_RUN_FINISHED] if none else []) + [
        what for key, what in PLAUSIBILITY_CRITERIA if out[key] is False]
    out["plausible"] = not out["fails"]
    return out


#: What :func:`plausibility` reports when no run of Cases 1–4 finished.
NO_RUN_FINISHED = "no run of Cases 1–4 finished"


#: The plausibility criteria, each a pass/fail of :func:`plausibility`, with what a failure
#: says; fixed, with the limits' reasons (:data:`WINDUP_LIMIT`, :data:`flexexo.reproduction.scenarios.TORQUE_LIMIT`,
#: :data:`SPEED_LIMIT`, :data:`TRACKS_FRACTION`), before the ladder's base was chosen.
PLAUSIBILITY_CRITERIA = (
    ("windup_ok", "springs wound up beyond half a turn"),
    ("torque_ok", "commanded torque beyond the drive's peak"),
    ("speed_ok", "motor speed beyond the drive's"),
    ("istsmc_tracks_case4", "ISTSMC does not track Case 4"),
)


def plausible(numbers_of_seeds) -> tuple:
    """Whether a scenario passes every plausibility criterion in every seed.

    Parameters
    ----------
    numbers_of_seeds : list of dict
        The scenario's numbers, one dict per seed, each with ``"plausibility"``
        (:func:`plausibility`).

    Returns
    -------
    (bool, list of str)
        True and ``[]``, or False and what fails (in how many seeds).
    """
    fails, seeds = [], len(numbers_of_seeds)
    for what in [NO_RUN_FINISHED] + [w for _, w in PLAUSIBILITY_CRITERIA]:
        bad = sum(what in n["plausibility"]["fails"] for n in numbers_of_seeds)
        if bad:
            fails.append(what + (f" (in {bad} of {seeds} seeds)" if seeds > 1 else ""))
    return not fails, fails


def _json_safe(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, (np.floating, np.integer)):
        return _json_safe(x.item())
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    return x


def _from_json(x):
    """Inverse of :func:`_json_safe` for numbers: "inf" back to inf, None back to NaN."""
    if x == "inf":
        return math.inf
    if x == "-inf":
        return -math.inf
    if x is None:
        return math.nan
    if isinstance(x, dict):
        return {k: _from_json(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_from_json(v) for v in x]
    return x


def _safe_name(name: str) -> str:
    return name.replace(" ", "_").replace("=", "").replace("λ", "lam")


def run_scenario(sc: Scenario, seed: int = 0, save_dir=None) -> dict:
    """Run every case of one scenario for one seed; return its numbers.

    Parameters
    ----------
    sc : Scenario
    seed : int
    save_dir : path-like, optional
        If given, the runs of Cases 1–4 are saved there as NPZ files, with
        ``runs.json`` naming the file of each run.

    Returns
    -------
    dict
        ``{case: numbers}`` for every case of :data:`CASES`, plus
        ``"plausibility"`` and ``"runs"``: ``{case: {run name: run_record(run)}}``
        (:func:`run_record`) for every run.
    """
    a = sc.assumptions
    runs = {case: run_case(case, a, seed) for case in CASES}
    numbers = {case: case_numbers(case, runs[case], a) for case in CASES}
    numbers["plausibility"] = plausibility(runs, a, numbers)
    numbers["runs"] = {case: {name: run_record(r) for name, r in runs[case].items()} for case in CASES}
    if save_dir is not None:
        folder = Path(save_dir)
        folder.mkdir(parents=True, exist_ok=True)
        index = {}
        for case in ("case1", "case2", "case3", "case4"):
            index[case] = {}
            for name, r in runs[case].items():
                file = f"{case}_{_safe_name(name)}.npz"
                r.save(folder / file)
                index[case][name] = file
        # Which file holds which run, in the order the case ran them.
        (folder / "runs.json").write_text(json.dumps(index, indent=1, ensure_ascii=False))
    return numbers


@dataclass
class Matrix:
    """Verdicts: one row per claim, one column per scenario.

    Attributes
    ----------
    scenarios : list of Scenario
    verdicts : dict
        ``verdicts[claim id][scenario key]`` is a :class:`flexexo.reproduction.claims.Verdict`.
    plausibility : dict
        ``{scenario key: {"plausible": bool, "fails": [str]}}`` from
        :func:`plausible`; a column missing here counts as plausible.
    """

    scenarios: list
    verdicts: dict
    plausibility: dict = field(default_factory=dict)

    def is_plausible(self, key: str) -> bool:
        """Whether the column ``key`` passed every plausibility criterion.

        Parameters
        ----------
        key : str
            Scenario key.

        Returns
        -------
        bool
            An implausible column is shown greyed and never counts in the
            headline or in :meth:`holds_up_to`.
        """
        return bool(self.plausibility.get(key, {}).get("plausible", True))

    def plausible_rungs(self) -> list:
        """The ladder's rungs up to the first that fails plausibility (the rungs above it
        build on an implausible platform).

        Returns
        -------
        list of Scenario
        """
        out = []
        for s in self.scenarios:
            if s.kind == "rung":
                if not self.is_plausible(s.key):
                    break
                out.append(s)
        return out

    def holds_up_to(self, cid: str) -> tuple:
        """``(label, flag)``: the last rung r such that the claim holds on every rung up to r.

        ``label`` is "none" if it fails on the first rung. ``flag`` is true if
        the claim fails on some rung and holds again on a later one.

        Parameters
        ----------
        cid : str
            Id of a claim that is judged itself (not an abstract row, whose
            verdicts are ``"see row"``).

        Returns
        -------
        (str, bool)
            ``(label, flag)``; "holds" means "reproduced". Only the
            plausible rungs count (:meth:`plausible_rungs`).
        """
        rungs = self.plausible_rungs()
        held = [self.verdicts[cid][s.key].verdict == "reproduced" for s in rungs]
        last = "none"
        for s, h in zip(rungs, held):
            if not h:
                break
            last = s.label
        first_fail = held.index(False) if False in held else len(held)
        return last, any(held[first_fail:])

    def counts(self, key: str) -> dict:
        """Verdict counts of one column, abstract rows excluded.

        Parameters
        ----------
        key : str
            Scenario key (column).

        Returns
        -------
        dict
            ``{verdict: number of claims}`` for every verdict of
            :data:`flexexo.reproduction.claims.VERDICTS`, zeros included.
        """
        out = {v: 0 for v in VERDICTS}
        for c in CLAIMS:
            if c.rests_on is None:
                out[self.verdicts[c.id][key].verdict] += 1
        return out

    def to_dict(self) -> dict:
        """The matrix as JSON-ready data, the content of ``matrix.json``.

        Returns
        -------
        dict
            ``"schema"`` (:data:`SCHEMA`); ``"scenarios"``, one dict per
            column (``key``, ``label``, ``kind``, ``change``, ``reason``,
            ``base``, ``seeds``, ``plausible``, ``fails``); ``"rows"``, one per claim: the claim's
            fields, ``holds_up_to`` and ``holds_again_later`` (None and false
            for abstract rows) and its verdicts by scenario key, as dicts.
            Infinite numbers are ``"inf"``/``"-inf"``, NaN is None.
        """
        rows = []
        for c in CLAIMS:
            up_to, flag = self.holds_up_to(c.id) if c.rests_on is None else (None, False)
            rows.append({"claim": asdict(c), "holds_up_to": up_to, "holds_again_later": flag,
                         "verdicts": {k: asdict(v) for k, v in self.verdicts[c.id].items()}})
        return _json_safe({"schema": SCHEMA,
                           "scenarios": [{"key": s.key, "label": s.label, "kind": s.kind,
                                          "change": s.change, "reason": s.reason, "base": s.base,
                                          "seeds": len(s.assumptions.seeds),
                                          "plausible": self.is_plausible(s.key),
                                          "fails": self.plausibility.get(s.key, {}).get("fails", [])}
                                         for s in self.scenarios],
                           "rows": rows})

    @classmethod
    def from_dict(cls, d: dict) -> "Matrix":
        """Rebuild a matrix from :meth:`to_dict`'s data.

        Parameters
        ----------
        d : dict
            As :meth:`to_dict` gives it (read from ``matrix.json``). The
            scenarios are looked up by key in
            :data:`flexexo.reproduction.scenarios.SCENARIOS`, not read from ``d``.

        Returns
        -------
        Matrix

        Raises
        ------
        ValueError
            If ``d["schema"]`` is not :data:`SCHEMA`, or a scenario key is
            unknown.
        """
        from flexexo.reproduction.claims import Verdict
        from flexexo.reproduction.scenarios import scenario

        if d.get("schema") != SCHEMA:
            raise ValueError(f"matrix: expected schema {SCHEMA!r}, got {d.get('schema')!r}")
        scs = [scenario(s["key"]) for s in d["scenarios"]]
        verdicts = {row["claim"]["id"]: {k: Verdict(**v) for k, v in row["verdicts"].items()}
                    for row in d["rows"]}
        plaus = {s["key"]: {"plausible": s.get("plausible", True), "fails": s.get("fails", [])}
                 for s in d["scenarios"]}
        return cls(scs, verdicts, plaus)

    def verdict_table(self) -> dict:
        """``{claim id: {scenario key: verdict}}``, the part a snapshot keeps.

        Returns
        -------
        dict
            ``{claim id: {scenario key: verdict string}}``.
        """
        return {cid: {k: v.verdict for k, v in row.items()} for cid, row in self.verdicts.items()}

    def to_markdown(self, kinds=("rung", "history"), links: bool = True, revised=()) -> str:
        """The matrix as a Markdown table, for the columns of the given kinds.

        Parameters
        ----------
        kinds : tuple of str
            Kinds of scenario (``Scenario.kind``) to show as columns.
        links : bool
            Append to each claim a MyST ``{ref}`` link to the book's figure
            of its evidence (for the book; off for ``matrix.md``).
        revised : collection of (str, str)
            ``(claim id, scenario key)`` of the cells whose verdict was moved
            by a revision, or depends on a choice moved after verdicts were
            seen: marked "†".

        Returns
        -------
        str
            One row per claim: its text, where the paper prints it, its
            verdict in each column, and the rung it holds up to.
        """
        cols = [s for s in self.scenarios if s.kind in kinds]
        short = VERDICT_LABELS
        label = lambda s: md_cell(s.label) + ("" if self.is_plausible(s.key) else " ⚠ implausible")  # noqa: E731
        head = ("| claim | paper | " + " | ".join(label(s) for s in cols) +
                " | holds up to |\n|---|---|" + "---|" * len(cols) + "---|\n")
        lines = []
        for c in CLAIMS:
            text = md_cell(c.text)
            if links and c.figure:
                text += f" ({{ref}}`evidence <{c.figure}>`)"
            if c.rests_on:
                up = "see “" + md_cell(next(r.text for r in CLAIMS if r.id == c.rests_on)) + "”"
            else:
                up, flag = self.holds_up_to(c.id)
                up = md_cell(up) + (" (reproduced again on a later rung)" if flag else "")
            revised = set(revised)
            cells = [(short[v.verdict] + (f" ({v.agree} of {v.seeds} seeds)"
                                          if v.agree is not None and v.seeds > 1 else "")
                      + (" †" if (c.id, v.scenario) in revised else ""))
                     if v.verdict != "see row" else f"↑ {short[v.measured]}"
                     for v in (self.verdicts[c.id][s.key] for s in cols)]
            lines.append(f"| {text} | {md_cell(c.where)} | " + " | ".join(cells) + f" | {up} |")
        return head + "\n".join(lines)


def md_cell(text) -> str:
    """Text safe inside a Markdown table cell (absolute-value bars would split it).

    Parameters
    ----------
    text : object
        Converted with ``str``.

    Returns
    -------
    str
        With every ``"|"`` escaped as ``"\\|"`` and newlines replaced by spaces.
    """
    return str(text).replace("|", "\\|").replace("\n", " ")


def _task(args):
    key, seed, save_root = args
    from flexexo.reproduction.scenarios import scenario

    sc = scenario(key)
    save = None if save_root is None or seed != 0 else Path(save_root) / key
    return key, seed, _json_safe(run_scenario(sc, seed, save))


def run_all(out_dir, scenarios=SCENARIOS, workers: int | None = None, save_runs: bool = True,
            progress: bool = True) -> Matrix:
    """Run every scenario and seed, judge every claim, and publish the results.

    Everything is written into a private folder beside ``out_dir`` and then
    put in its place whole: an interrupted run leaves the previous output
    untouched, and only a run of every scenario of :data:`~flexexo.reproduction.scenarios.SCENARIOS`
    carries ``fingerprint.txt``, written last, which :func:`load_or_run`
    trusts. A folder that holds anything but a reproduction's files is not
    replaced (``ValueError``).

    Parameters
    ----------
    out_dir : path-like
        Output folder: ``matrix.json``, ``matrix.md``, ``numbers.json`` and,
        with ``save_runs``, ``data/<scenario key>/*.npz`` (seed 0).
    scenarios : sequence of Scenario
    workers : int, optional
        Processes to use; by default the number of CPUs (at most 2 tasks
        run per core at once since each task is a whole scenario).
    save_runs : bool
    progress : bool
        Show a progress bar.

    Returns
    -------
    Matrix
    """
    import multiprocessing
    import shutil
    import tempfile

    from tqdm import tqdm

    final = _output_folder(out_dir)
    _check_publishable(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    _manifest.remove_abandoned(final)
    # Everything is written into a private folder beside the target and published whole;
    # its name carries this process's id, so a later run can tell when its writer is gone.
    out = Path(tempfile.mkdtemp(prefix=f".{final.name}.{os.getpid()}.", suffix=".part",
                                dir=final.parent))
    try:
        scenarios = list(scenarios)
        # The source as the run starts: a file edited during the run makes the stamp stale.
        stamp = fingerprint()
        matrix = _run_all_into(out, scenarios, workers, save_runs, progress, tqdm, multiprocessing)
        if [s.key for s in scenarios] == [s.key for s in SCENARIOS]:
            # Last, and only for a complete run: what the book's chapters trust (load_or_run).
            (out / "fingerprint.txt").write_text(stamp + "\n")
        _write_manifest(out)
        _publish(out, final)
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)
        raise
    return matrix


#: What :func:`run_all` writes at the top of its folder.
OUTPUT_ENTRIES = frozenset({"matrix.json", "matrix.md", "numbers.json", "data", "fingerprint.txt",
                            "manifest.json"})
#: The file in which :func:`run_all` lists every file it wrote, with its SHA-256; a folder is
#: replaced only if it holds exactly those files, unchanged (or fewer of them).
MANIFEST = _manifest.MANIFEST
_MANIFEST_WRITER = "flexexo.reproduction.reproduce.run_all"


def _output_folder(out_dir) -> Path:
    """``out_dir`` resolved; the current folder and its ancestors are refused (replaced whole)."""
    final = Path(out_dir).expanduser().resolve()
    here = Path.cwd().resolve()
    if final == here or final in here.parents:
        raise ValueError(f"out_dir: expected a folder other than the current one or one holding "
                         f"it (the output replaces its folder whole), got {str(out_dir)!r}")
    return final


def _write_manifest(out: Path) -> None:
    _manifest.write(out, _MANIFEST_WRITER)


def _check_publishable(final: Path) -> None:
    _manifest.check(final, _MANIFEST_WRITER, "out_dir", "run_all")


def _publish(work: Path, final: Path) -> None:
    """Replace ``final`` by ``work`` in two renames; the old output is removed only after."""
    import secrets
    import shutil

    _check_publishable(final)  # again: the folder may have changed during the run
    old = None
    if final.exists():
        old = final.with_name(f".{final.name}.{os.getpid()}.{secrets.token_hex(6)}.old")
        os.replace(final, old)
    os.replace(work, final)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _run_all_into(out, scenarios, workers, save_runs, progress, tqdm, multiprocessing):
    scenarios = list(scenarios)
    tasks = [(s.key, seed, str(out / "data") if save_runs else None)
             for s in scenarios for seed in s.assumptions.seeds]
    workers = workers or os.cpu_count() or 1
    results = {}
    bar = tqdm(total=len(tasks), disable=not progress, desc="reproduce", unit="run")
    if workers > 1 and "fork" in multiprocessing.get_all_start_methods():
        with multiprocessing.get_context("fork").Pool(workers) as pool:
            for key, seed, nums in pool.imap_unordered(_task, tasks):
                results[(key, seed)] = nums
                bar.update(1)
    else:
        for t in tasks:
            key, seed, nums = _task(t)
            results[(key, seed)] = nums
            bar.update(1)
    bar.close()
    numbers = {s.key: [results[(s.key, seed)] for seed in s.assumptions.seeds] for s in scenarios}
    matrix = judge_all(scenarios, numbers)
    (out / "numbers.json").write_text(json.dumps(numbers, indent=1, ensure_ascii=False))
    (out / "matrix.json").write_text(json.dumps(matrix.to_dict(), indent=1, ensure_ascii=False))
    (out / "matrix.md").write_text(matrix.to_markdown(links=False) + "\n")
    return matrix


def judge_all(scenarios, numbers: dict) -> Matrix:
    """Judge every claim under every scenario from ``numbers[key] = [numbers of each seed]``.

    Parameters
    ----------
    scenarios : sequence of Scenario
        The columns, in order.
    numbers : dict
        ``{scenario key: [numbers of each seed]}``, each as
        :func:`run_scenario` returns it; JSON-safe values (``"inf"``, None
        for NaN, as in ``numbers.json``) are accepted.

    Returns
    -------
    Matrix
        Every claim judged with :func:`flexexo.reproduction.claims.judge`; abstract
        rows show ``"see row"`` with the verdict of the row they rest on
        as ``measured``.
    """
    numbers = {k: [_from_json(n) for n in v] for k, v in numbers.items()}
    verdicts = {c.id: {} for c in CLAIMS}
    for s in scenarios:
        for c in CLAIMS:
            verdicts[c.id][s.key] = judge(c, numbers[s.key], s.key)
        for c in CLAIMS:  # abstract rows show the verdict of the row they rest on
            if c.rests_on:
                base = verdicts[c.rests_on][s.key]
                verdicts[c.id][s.key] = type(base)(c.id, s.key, "see row", base.verdict,
                                                    f"rests on {c.rests_on}; not counted again",
                                                    seeds=base.seeds)
    plaus = {}
    for s in scenarios:
        if all("plausibility" in n for n in numbers[s.key]):
            ok, fails = plausible(numbers[s.key])
            plaus[s.key] = {"plausible": ok, "fails": fails}
    return Matrix(list(scenarios), verdicts, plaus)


def write_snapshot(matrix: Matrix, path) -> Path:
    """Write the verdicts alone (``{claim: {scenario: verdict}}``) for review.

    The committed snapshot, ``book/data/verdict_snapshot.json``, is compared
    with every fresh reproduction by the test suite, so a change of any
    verdict must come with a change of that file.

    Parameters
    ----------
    matrix : Matrix
        The verdicts to keep (:meth:`Matrix.verdict_table`).
    path : path-like
        The JSON file; written to a temporary file beside it first, then
        moved into place.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    data = {"schema": SCHEMA, "verdicts": matrix.verdict_table()}
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    tmp.write_text(json.dumps(data, indent=1, ensure_ascii=False, sort_keys=True) + "\n")
    tmp.replace(path)
    return path


def fingerprint() -> str:
    """Hash of the package's source: a saved reproduction is reused only if it matches.

    Returns
    -------
    str
        The first 16 hex digits of the SHA-256 of every ``.py`` file of the
        package (sorted by path) and of ``model/generated/model.json``.
    """
    import hashlib

    h = hashlib.sha256()
    root = Path(__file__).resolve().parents[1]  # the package, above this layer
    for path in sorted(root.rglob("*.py")) + [root / "model" / "generated" / "model.json"]:
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def load_or_run(out_dir, progress: bool = False) -> tuple:
    """The reproduction saved in ``out_dir`` if this code wrote it; else rerun it.

    Parameters
    ----------
    out_dir : path-like
        Folder of :func:`run_all`'s output. It is reused if its
        ``fingerprint.txt`` matches :func:`fingerprint` and ``matrix.json``
        and ``numbers.json`` exist; otherwise everything is rerun there (a
        stale stamp is removed first) and a new stamp is written.
    progress : bool
        Show a progress bar if it reruns.

    Returns
    -------
    (Matrix, dict)
        The verdict matrix and the numbers of every scenario and seed.
    """
    out = Path(out_dir)
    stamp = out / "fingerprint.txt"
    if not (stamp.exists() and stamp.read_text().strip() == fingerprint()
            and (out / "matrix.json").exists() and (out / "numbers.json").exists()):
        run_all(out, progress=progress)  # publishes the whole folder, its stamp included
    matrix = Matrix.from_dict(json.loads((out / "matrix.json").read_text()))
    numbers = json.loads((out / "numbers.json").read_text())
    return matrix, {k: [_from_json(n) for n in v] for k, v in numbers.items()}
