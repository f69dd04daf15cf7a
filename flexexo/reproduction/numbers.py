"""The measured numbers of a reproduction, typed: one frozen dataclass per case.

:func:`flexexo.reproduction.cases.case_numbers` reduces one case's runs to a
``Case1Numbers`` … ``SamplingNumbers``, with one entry per controller
(``pid``, ``stsmc``, ``istsmc``: a :class:`RunStatus` and the case's
measures); :func:`flexexo.reproduction.reproduce.run_scenario` gathers every
case of one seed in a :class:`SeedNumbers`. The claims' rules, the book's
tables and the command line read these attributes; nothing else spells the
layout of ``numbers.json``.

Each seed's numbers are written as :meth:`SeedNumbers.to_json` gives them:
infinite numbers as ``"inf"``/``"-inf"``, NaN as null, and a field that a run
does not have (``lost_since`` of a run that was not lost, Case 4's measures
of a run that did not finish) left out; :mod:`flexexo.reproduction.numbers_file`
writes and reads the whole ``numbers.json``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["RunStatus", "Case1Run", "Case1Numbers", "Case2Run",
           "Case2Numbers", "Case3Numbers", "Case4Run", "Case4Numbers", "SamplingRun",
           "SamplingNumbers", "Plausibility", "SeedNumbers", "CASE_NUMBERS", "json_safe", "from_json"]

#: The run names of the three controllers, by attribute.
_CONTROLLERS = (("pid", "PID"), ("stsmc", "STSMC"), ("istsmc", "ISTSMC"))


def json_safe(x):
    """``x`` with every number JSON can hold: inf as ``"inf"``, NaN as None, numpy as Python.

    Parameters
    ----------
    x : object
        Numbers, bools, strings, and dicts, lists or tuples of them.

    Returns
    -------
    object
        The same structure (tuples as lists).

    Examples
    --------
    >>> json_safe({"a": (float("inf"), float("nan"), np.float64(1.5))})
    {'a': ['inf', None, 1.5]}
    """
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, (np.floating, np.integer)):
        return json_safe(x.item())
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    return x


def from_json(x):
    """Inverse of :func:`json_safe` for numbers: ``"inf"`` back to inf, None back to NaN.

    Parameters
    ----------
    x : object
        As :func:`json_safe` gives it (read from a JSON file).

    Returns
    -------
    object
        The same structure with the numbers restored.
    """
    if x == "inf":
        return math.inf
    if x == "-inf":
        return -math.inf
    if x is None:
        return math.nan
    if isinstance(x, dict):
        return {k: from_json(v) for k, v in x.items()}
    if isinstance(x, list):
        return [from_json(v) for v in x]
    return x


def _tuple(x):
    return None if x is None else tuple(x)


@dataclass(frozen=True, kw_only=True)
class RunStatus:
    """How a run (or several runs judged together) ended.

    Attributes
    ----------
    ok : bool
        The run finished its horizon.
    status : str
        ``"ok"``, ``"lost"`` or ``"diverged"`` (:mod:`flexexo.sim.loss`).
    t_end : float
        When the run stopped [s].
    lost_since : float or None
        For a lost run, when the stretch that lost it began [s]; None
        otherwise (and for several runs judged together).
    """

    ok: bool
    status: str
    t_end: float
    lost_since: float | None = None

    #: Fields held as tuples (lists in the file).
    _SEQUENCES = ()

    def to_json(self) -> dict:
        """This entry as ``numbers.json`` holds it.

        Returns
        -------
        dict
            Every field by name, :func:`json_safe`; a field that is None (the
            run does not have it) is left out.
        """
        return json_safe({f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                          if getattr(self, f.name) is not None})

    @classmethod
    def from_json(cls, d: dict):
        """The entry of ``d``, as :meth:`to_json` wrote it.

        Parameters
        ----------
        d : dict
            One run's numbers from ``numbers.json``.

        Returns
        -------
        RunStatus
            Of this class; a field missing from ``d`` is None.

        Raises
        ------
        ValueError
            If ``d`` has a key that is not a field, or lacks ``ok``,
            ``status`` or ``t_end``.
        """
        names = {f.name for f in dataclasses.fields(cls)}
        extra = set(d) - names
        missing = {"ok", "status", "t_end"} - set(d)
        if extra or missing:
            raise ValueError(f"d: expected the fields of {cls.__name__} ({sorted(names)}), got "
                             f"{sorted(d)} (unknown {sorted(extra)}, missing {sorted(missing)})")
        kw = {k: from_json(v) for k, v in d.items()}
        for k in cls._SEQUENCES:
            if k in kw:
                kw[k] = _tuple(kw[k])
        return cls(**kw)


@dataclass(frozen=True, kw_only=True)
class Case1Run(RunStatus):
    """One controller's run of Case 1 (a step of joint 2).

    Attributes
    ----------
    ok, status, t_end, lost_since
        How the run ended, as in :class:`RunStatus` (``t_end``, ``lost_since`` [s]).
    overshoot_pct : float
        Overshoot of ``q2`` [% of the step]; NaN for a run that did not finish.
    time_to_track_s : float
        Time after which ``|e2|`` stays within the tracking band [s]; inf if never.
    reached_band : bool
        Whether ``|e2|`` ever came within the tracking band ("no overshoot"
        means something only of a run that got there).
    """

    overshoot_pct: float
    time_to_track_s: float
    reached_band: bool


@dataclass(frozen=True, kw_only=True)
class Case2Run(RunStatus):
    """One controller's run of Case 2 (the torque fault).

    Attributes
    ----------
    ok, status, t_end, lost_since
        How the run ended, as in :class:`RunStatus` (``t_end``, ``lost_since`` [s]).
    stable_before_fault : bool
        The run's trouble, if any, began after the fault time.
    diverged_after_fault : bool
        Stable before the fault and did not finish.
    band_deg : float
        The recovery band [deg]: the tracking band or twice the largest
        ``|e2|`` of the second before the fault, whichever is larger; NaN for
        a run that did not finish.
    recovery_s : float
        Time from the fault until ``|e2|`` stays within the band [s]; inf if never.
    """

    stable_before_fault: bool
    diverged_after_fault: bool
    band_deg: float
    recovery_s: float


@dataclass(frozen=True, kw_only=True)
class Case4Run(RunStatus):
    """One controller's run of Case 4 (both joints on sines); the measures only for a
    run that finished (None otherwise). Pairs are (joint 1, joint 2).

    Attributes
    ----------
    ok, status, t_end, lost_since
        How the run ended, as in :class:`RunStatus` (``t_end``, ``lost_since`` [s]).
    time_to_track_s : float or None
        Time after which both joints' errors stay within their tracking bands [s].
    rmse_deg : tuple of float or None
        RMS error over :data:`flexexo.reproduction.cases.RMSE_WINDOW` [deg].
    steady_error_deg : tuple of float or None
        Mean ``|e|`` over :data:`flexexo.reproduction.cases.STEADY` [deg].
    reversal_error_deg : tuple of float or None
        Mean error at the reference's reversals [deg]; NaN without reversals.
    t_max_error_s : float or None
        When the largest ``|e1|`` after the start-up transient occurs [s].
    reversal_times_s : tuple of float or None
        Times of joint 1's reversals [s].
    max_error_near_reversal : bool, float or None
        Whether the largest ``|e1|`` lies near a reversal
        (:func:`flexexo.reproduction.cases.peak_near_reversal`); NaN where undecided.
    flat_top_s : tuple of float or None
        Mean "flat top" at the reversals after
        :data:`flexexo.reproduction.cases.REVERSAL_FROM`: how much longer the
        joint dwells at its extreme than the reference
        (:func:`flexexo.analysis.metrics.flat_tops`) [s]; NaN without reversals.
    peak_torque_Nm : tuple of float or None
        Largest ``|τ|`` [N·m].
    peak_torque_net_Nm : tuple of float or None
        Largest ``|τ − G(q)|``, G of the controllers' model [N·m].
    tracks : bool or None
        Both joints' RMS error below
        :data:`flexexo.reproduction.cases.TRACKS_FRACTION` of the amplitude.
    chattering_Nm_per_s : tuple of float or None
        The torque's total variation per second [N·m/s].
    """

    time_to_track_s: float | None = None
    rmse_deg: tuple | None = None
    steady_error_deg: tuple | None = None
    reversal_error_deg: tuple | None = None
    t_max_error_s: float | None = None
    reversal_times_s: tuple | None = None
    max_error_near_reversal: bool | float | None = None
    flat_top_s: tuple | None = None
    peak_torque_Nm: tuple | None = None
    peak_torque_net_Nm: tuple | None = None
    tracks: bool | None = None
    chattering_Nm_per_s: tuple | None = None

    _SEQUENCES = ("rmse_deg", "steady_error_deg", "reversal_error_deg", "reversal_times_s",
                  "flat_top_s", "peak_torque_Nm", "peak_torque_net_Nm", "chattering_Nm_per_s")


@dataclass(frozen=True, kw_only=True)
class SamplingRun(RunStatus):
    """One controller in the sampling sweep (the status of all its runs together).

    Attributes
    ----------
    ok, status, t_end, lost_since
        How the run ended, as in :class:`RunStatus` (``t_end``, ``lost_since`` [s]).
    rmse_deg : dict
        ``{sample time in ms, as text ("1", "2", …): RMS of e2 [deg]}``, from
        :data:`flexexo.reproduction.cases.SAMPLING_FROM` on; inf for a run
        that did not finish.
    growth : float
        RMS error at the largest sample time over that at the smallest; inf
        where either is not finite.
    """

    rmse_deg: dict
    growth: float


class _Controllers:
    """The per-controller entries of a case, looked up by run name."""

    def run(self, name: str):
        """The entry of the run ``name``.

        Parameters
        ----------
        name : str
            ``"PID"``, ``"STSMC"`` or ``"ISTSMC"``.

        Returns
        -------
        RunStatus or None
            None if this case has no such run.
        """
        attr = dict((n, a) for a, n in _CONTROLLERS).get(name)
        return getattr(self, attr, None) if attr else None

    def runs(self) -> dict:
        """``{run name: entry}`` of the runs this case has.

        Returns
        -------
        dict
        """
        return {n: getattr(self, a) for a, n in _CONTROLLERS if hasattr(self, a)}

    def to_json(self) -> dict:
        """This case as ``numbers.json`` holds it.

        Returns
        -------
        dict
            ``{run name: entry.to_json()}``.
        """
        return {n: r.to_json() for n, r in self.runs().items()}

    @classmethod
    def from_json(cls, d: dict):
        """The case of ``d``, as :meth:`to_json` wrote it.

        Parameters
        ----------
        d : dict
            ``{run name: run's numbers}``.

        Returns
        -------
        object
            An instance of this class.

        Raises
        ------
        ValueError
            If ``d``'s run names are not this case's.
        """
        entry = {f.name: f.type for f in dataclasses.fields(cls)}
        want = [n for a, n in _CONTROLLERS if a in entry]
        if sorted(d) != sorted(want):
            raise ValueError(f"d: expected the runs {want} of {cls.__name__}, got {sorted(d)}")
        return cls(**{a: cls._ENTRY.from_json(d[n]) for a, n in _CONTROLLERS if a in entry})


@dataclass(frozen=True)
class Case1Numbers(_Controllers):
    """Case 1's numbers: one :class:`Case1Run` per controller.

    Attributes
    ----------
    pid, stsmc, istsmc : Case1Run
    """

    pid: Case1Run
    stsmc: Case1Run
    istsmc: Case1Run
    _ENTRY = Case1Run


@dataclass(frozen=True)
class Case2Numbers(_Controllers):
    """Case 2's numbers: one :class:`Case2Run` per controller.

    Attributes
    ----------
    pid, stsmc, istsmc : Case2Run
    """

    pid: Case2Run
    stsmc: Case2Run
    istsmc: Case2Run
    _ENTRY = Case2Run


@dataclass(frozen=True)
class Case4Numbers(_Controllers):
    """Case 4's numbers: one :class:`Case4Run` per controller.

    Attributes
    ----------
    pid, stsmc, istsmc : Case4Run
    """

    pid: Case4Run
    stsmc: Case4Run
    istsmc: Case4Run
    _ENTRY = Case4Run


@dataclass(frozen=True)
class SamplingNumbers(_Controllers):
    """The sampling sweep's numbers: one :class:`SamplingRun` per sliding-mode controller.

    Attributes
    ----------
    stsmc, istsmc : SamplingRun
    """

    stsmc: SamplingRun
    istsmc: SamplingRun
    _ENTRY = SamplingRun


@dataclass(frozen=True)
class Case3Numbers:
    """Case 3's numbers: ISTSMC for each λ of :data:`flexexo.reproduction.cases.CASE3_LAMBDAS`.

    Attributes
    ----------
    istsmc : RunStatus
        The status of its runs judged together: ``ok`` if all finished, else
        ``diverged`` if one diverged, else ``lost``; ``t_end`` the earliest stop [s].
    lambdas : tuple of float
        The values of λ, in order.
    rmse_deg : tuple of float
        RMS of ``e2`` over :data:`flexexo.reproduction.cases.CASE3_WINDOW`, per λ [deg];
        NaN for a run that did not finish.
    chattering_Nm_per_s : tuple of float
        The torque's total variation per second over that window, per λ [N·m/s].
    """

    istsmc: RunStatus
    lambdas: tuple
    rmse_deg: tuple
    chattering_Nm_per_s: tuple

    def run(self, name: str):
        """The status of ISTSMC's runs for ``"ISTSMC"``, else None.

        Parameters
        ----------
        name : str
            A run name.

        Returns
        -------
        RunStatus or None
        """
        return self.istsmc if name == "ISTSMC" else None

    def runs(self) -> dict:
        """``{"ISTSMC": istsmc}``: the one entry of a run.

        Returns
        -------
        dict
        """
        return {"ISTSMC": self.istsmc}

    def to_json(self) -> dict:
        """Case 3 as ``numbers.json`` holds it.

        Returns
        -------
        dict
            ``{"ISTSMC": status, "lambdas": […], "rmse_deg": […], "chattering_Nm_per_s": […]}``.
        """
        return {"ISTSMC": self.istsmc.to_json(),
                **json_safe({"lambdas": self.lambdas, "rmse_deg": self.rmse_deg,
                             "chattering_Nm_per_s": self.chattering_Nm_per_s})}

    @classmethod
    def from_json(cls, d: dict) -> "Case3Numbers":
        """Case 3 of ``d``, as :meth:`to_json` wrote it.

        Parameters
        ----------
        d : dict

        Returns
        -------
        Case3Numbers
        """
        want = {"ISTSMC", "lambdas", "rmse_deg", "chattering_Nm_per_s"}
        if set(d) != want:
            raise ValueError(f"d: expected the keys {sorted(want)} of Case3Numbers, got {sorted(d)}")
        return cls(RunStatus.from_json(d["ISTSMC"]),
                   *(tuple(from_json(d[k])) for k in ("lambdas", "rmse_deg", "chattering_Nm_per_s")))


@dataclass(frozen=True)
class Plausibility:
    """Whether a scenario's runs are physically plausible (one seed);
    :func:`flexexo.reproduction.plausibility.plausibility` measures it.

    Attributes
    ----------
    max_windup_rad : float
        Largest spring wind-up ``|θ − q|`` of a finished run [rad]; NaN if none finished.
    windup_run : str
        The run that reached it, ``"<case> <run name>"``; ``""`` if none.
    windup_ok : bool or None
        Within the wind-up limit; None (undecided) if no run finished.
    max_torque_Nm : float
        Largest commanded ``|τ|`` [N·m].
    torque_run : str
    torque_limit_Nm : float
        The scenario's torque limit [N·m]; inf without one.
    torque_ok : bool or None
        Within the assumed drive's peak.
    max_motor_speed_rad_s : float
        Largest motor speed ``|θ̇|`` [rad/s].
    speed_run : str
    speed_ok : bool or None
        Within the assumed drive's speed.
    istsmc_tracks_case4 : bool
        ISTSMC tracks Case 4 (``Case4Run.tracks``).
    fails : tuple of str
        What fails, in words.
    plausible : bool
        Nothing fails.
    """

    max_windup_rad: float
    windup_run: str
    windup_ok: bool | None
    max_torque_Nm: float
    torque_run: str
    torque_limit_Nm: float
    torque_ok: bool | None
    max_motor_speed_rad_s: float
    speed_run: str
    speed_ok: bool | None
    istsmc_tracks_case4: bool
    fails: tuple
    plausible: bool

    _FLAGS = ("windup_ok", "torque_ok", "speed_ok")

    def to_json(self) -> dict:
        """As ``numbers.json`` holds it.

        Returns
        -------
        dict
            Every field by name, :func:`json_safe`.
        """
        return json_safe(dataclasses.asdict(self))

    @classmethod
    def from_json(cls, d: dict) -> "Plausibility":
        """As :meth:`to_json` wrote it; a null flag is None (undecided), a null number NaN.

        Parameters
        ----------
        d : dict

        Returns
        -------
        Plausibility
        """
        kw = {k: (v if k in cls._FLAGS else from_json(v)) for k, v in d.items()}
        kw["fails"] = tuple(kw["fails"])
        return cls(**kw)


#: The numbers' class of each case, by the case's key.
CASE_NUMBERS = {"case1": Case1Numbers, "case2": Case2Numbers, "case3": Case3Numbers,
                "case4": Case4Numbers, "sampling": SamplingNumbers}


@dataclass(frozen=True)
class SeedNumbers:
    """Every number of one scenario's seed: its cases, its plausibility, its runs' records.

    Attributes
    ----------
    case1 : Case1Numbers
    case2 : Case2Numbers
    case3 : Case3Numbers
    case4 : Case4Numbers
    sampling : SamplingNumbers
    plausibility : Plausibility or None
        None in records made before it was measured.
    runs : dict or None
        ``{case: {run name: record}}``, each record as
        :func:`flexexo.reproduction.cases.run_record` gives it (``status``,
        ``message``, ``t_end`` [s], the loss measures); None in records made
        before they were kept.
    """

    case1: Case1Numbers
    case2: Case2Numbers
    case3: Case3Numbers
    case4: Case4Numbers
    sampling: SamplingNumbers
    plausibility: Plausibility | None = None
    runs: dict | None = None

    def case(self, key: str):
        """The numbers of the case ``key``.

        Parameters
        ----------
        key : str
            A key of :data:`CASE_NUMBERS`.

        Returns
        -------
        Case1Numbers, Case2Numbers, Case3Numbers, Case4Numbers or SamplingNumbers

        Raises
        ------
        ValueError
            If ``key`` is not a case's.
        """
        if key not in CASE_NUMBERS:
            raise ValueError(f"key: expected one of {list(CASE_NUMBERS)}, got {key!r}")
        return getattr(self, key)

    def to_json(self) -> dict:
        """One seed as ``numbers.json`` holds it.

        Returns
        -------
        dict
            ``{case: numbers}`` for every case, then ``"plausibility"`` and
            ``"runs"`` where there are.
        """
        out = {k: getattr(self, k).to_json() for k in CASE_NUMBERS}
        if self.plausibility is not None:
            out["plausibility"] = self.plausibility.to_json()
        if self.runs is not None:
            out["runs"] = json_safe(self.runs)
        return out

    @classmethod
    def from_json(cls, d: dict) -> "SeedNumbers":
        """One seed of ``d``, as :meth:`to_json` wrote it.

        Parameters
        ----------
        d : dict

        Returns
        -------
        SeedNumbers

        Raises
        ------
        ValueError
            If ``d`` lacks a case or has an unknown key.
        """
        known = set(CASE_NUMBERS) | {"plausibility", "runs"}
        if set(CASE_NUMBERS) - set(d) or set(d) - known:
            raise ValueError(f"d: expected the keys {sorted(known)} (the last two optional), "
                             f"got {sorted(d)}")
        return cls(**{k: c.from_json(d[k]) for k, c in CASE_NUMBERS.items()},
                   plausibility=Plausibility.from_json(d["plausibility"]) if "plausibility" in d else None,
                   runs=from_json(d["runs"]) if "runs" in d else None)
