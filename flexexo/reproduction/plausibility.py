"""Whether a scenario's runs are physically plausible.

A scenario whose runs wind the springs up beyond half a turn, command more
torque or motor speed than the assumed drive gives, or in which ISTSMC does
not track Case 4, cannot stand for the platform: :func:`plausibility` checks
one seed's runs against :data:`PLAUSIBILITY_CRITERIA`, and :func:`plausible`
a scenario's seeds together. Implausible columns count nowhere in the verdicts'
summary.
"""
from __future__ import annotations

import math

import numpy as np

from flexexo.reproduction.cases import TRACKS_FRACTION
from flexexo.reproduction.numbers import Case4Numbers, Plausibility
from flexexo.reproduction.assumptions import TORQUE_LIMIT, Assumptions

__all__ = ["SPEED_LIMIT", "WINDUP_LIMIT", "NO_RUN_FINISHED", "PLAUSIBILITY_CRITERIA",
           "plausibility", "plausible"]

#: Plausibility: speed a drive can give at the reducer output [rad/s]: a small
#: DC motor's no-load speed of about 8000 rpm behind the assumed 30:1 reducer.
SPEED_LIMIT = 8000 * 2 * math.pi / 60 / 30
#: Plausibility: largest wind-up of a torsion spring taken as credible [rad] (half a turn).
WINDUP_LIMIT = math.pi

def plausibility(all_runs: dict, a: Assumptions, case4: Case4Numbers) -> Plausibility:
    """Is the scenario physically plausible, and could it give the paper's kind of result?

    From every run of a scenario that finished (sampling sweep excluded):
    the largest spring wind-up ``|θ − q|``, commanded torque and motor
    speed, against :data:`WINDUP_LIMIT`, the assumed drive's peak
    :data:`flexexo.reproduction.assumptions.TORQUE_LIMIT` (whether or not the scenario
    limits the torque) and :data:`SPEED_LIMIT`; and whether ISTSMC tracks
    Case 4 within :data:`~flexexo.reproduction.cases.TRACKS_FRACTION` of each joint's amplitude (RMS over
    2–20 s). Each is a pass/fail of :data:`PLAUSIBILITY_CRITERIA`.

    Parameters
    ----------
    all_runs : dict
        ``{case: {run name: SimulationResult}}`` for the cases of
        :data:`flexexo.reproduction.cases.CASES`, as
        :func:`flexexo.reproduction.cases.run_case` returns them.
    a : Assumptions
        The scenario's assumptions (its torque limit ``tau_max``).
    case4 : Case4Numbers
        Case 4's numbers (:func:`flexexo.reproduction.cases.case_numbers`):
        whether ISTSMC tracks.

    Returns
    -------
    Plausibility
        ``max_windup_rad`` [rad], ``max_torque_Nm`` [N·m] and
        ``max_motor_speed_rad_s`` [rad/s], each with the run that reached it
        (``windup_run``, ``torque_run``, ``speed_run``: ``"<case> <run>"``,
        NaN and ``""`` if no run completed); ``windup_ok`` and ``speed_ok``
        against the limits; ``torque_limit_Nm`` (inf without a limit); and
        ``istsmc_tracks_case4``; ``fails``, what fails, and ``plausible``.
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
    ist = case4.istsmc
    tracks = bool(ist.ok and all(ist.rmse_deg[j] < TRACKS_FRACTION * amp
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
    fails = ([NO_RUN_FINISHED] if none else []) + [
        what for key, what in PLAUSIBILITY_CRITERIA if out[key] is False]
    return Plausibility(**out, fails=tuple(fails), plausible=not fails)


#: What :func:`plausibility` reports when no run of Cases 1–4 finished.
NO_RUN_FINISHED = "no run of Cases 1–4 finished"


#: The plausibility criteria, each a pass/fail of :func:`plausibility`, with what a failure
#: says; fixed, with the limits' reasons (:data:`WINDUP_LIMIT`, :data:`flexexo.reproduction.assumptions.TORQUE_LIMIT`,
#: :data:`SPEED_LIMIT`,
#: :data:`flexexo.reproduction.cases.TRACKS_FRACTION`), before the ladder's base was chosen.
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
    numbers_of_seeds : list of SeedNumbers
        The scenario's numbers, one per seed, each with its ``plausibility``
        (:func:`plausibility`).

    Returns
    -------
    (bool, list of str)
        True and ``[]``, or False and what fails (in how many seeds).
    """
    fails, seeds = [], len(numbers_of_seeds)
    for what in [NO_RUN_FINISHED] + [w for _, w in PLAUSIBILITY_CRITERIA]:
        bad = sum(what in n.plausibility.fails for n in numbers_of_seeds)
        if bad:
            fails.append(what + (f" (in {bad} of {seeds} seeds)" if seeds > 1 else ""))
    return not fails, fails
