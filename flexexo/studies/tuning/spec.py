"""A tuning study as a small TOML file, in the sweep's style, checked: :func:`load_tuning_spec`.

The format (every key not listed is refused, naming its path)::

    [tuning]
    name = "fair-comparison"       # required: a label
    rung = "designed"              # a deterministic scenario (one seed)
    cases = ["case4"]              # the tuning cases: some of case1, case2, case4
    controllers = ["pid", "stsmc", "istsmc"]
    seeds = [0, 1, 2]              # optimizer seeds, at least one
    evaluations = 2000             # per controller and seed: population × generations
    population = 40                # candidates per generation, at least 5
    # T = 20.0                     # horizon of every case [s]; the case's by default
    # torque_limit = 30.0          # the drive's limit [N·m] in the plant while tuning (the
    #                              # applied torque saturates there); the rung's own by default

    [cost]
    torque_weight = 0.016666666666666666   # [deg per N·m/s]; TORQUE_WEIGHT by default
    # limit_penalty = true         # a run beyond the plausibility check's limits (commanded
    #                              # torque, motor speed, spring wind-up) costs above the cap;
    #                              # false by default

Without ``torque_limit`` and ``limit_penalty`` a spec describes the first procedure exactly
(:meth:`TuningSpec.describe` leaves both out at their defaults, so its digest is unchanged).

Examples
--------
>>> spec = tuning_spec_from_dict({"tuning": {"name": "demo", "evaluations": 80,
...                                          "population": 8}})
>>> spec.generations, spec.cases, spec.seeds
(10, ('case4',), (0, 1, 2))
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass

from flexexo.reproduction.scenarios import SCENARIOS, scenario
from flexexo.studies.sweep.spec import CASES, CONTROLLERS, _count, _number, _string
from flexexo.studies.tuning.space import TORQUE_WEIGHT, TUNING_CASES
from flexexo.studies.store import read_toml

__all__ = ["TuningSpec", "tuning_spec_from_dict", "load_tuning_spec"]

_KEYS = {"": ("tuning", "cost"),
         "tuning": ("name", "rung", "cases", "controllers", "seeds", "evaluations",
                    "population", "T", "torque_limit"),
         "cost": ("torque_weight", "limit_penalty")}


@dataclass(frozen=True)
class TuningSpec:
    """A checked tuning study: what :func:`load_tuning_spec` returns.

    Attributes
    ----------
    name : str
    rung : str
        Key of a deterministic scenario (one seed).
    cases : tuple of str
        The tuning cases, some of :data:`~flexexo.studies.tuning.space.TUNING_CASES`.
    controllers : tuple of str
        Some of ``"pid"``, ``"stsmc"``, ``"istsmc"``.
    seeds : tuple of int
        The optimizer seeds.
    evaluations : int
        Cost evaluations per controller and seed, a multiple of ``population``.
    population : int
        Candidates per generation, at least 5 (best1bin draws four others).
    T : float or None
        Horizon of every case [s]; None for each case's own.
    torque_weight : float
        [deg per N·m/s].
    torque_limit : float or None
        The drive's torque limit [N·m] set on the rung's plant while tuning (``tau_max``:
        the applied torque saturates there, and a drive pinned at it for 1 s loses the
        arm); None keeps the rung's own.
    limit_penalty : bool
        Whether a finished run beyond the plausibility check's limits costs above the cap
        (:func:`~flexexo.studies.tuning.space.limit_excess`).
    """

    name: str
    rung: str = "designed"
    cases: tuple = ("case4",)
    controllers: tuple = CONTROLLERS
    seeds: tuple = (0, 1, 2)
    evaluations: int = 2000
    population: int = 40
    T: float | None = None
    torque_weight: float = TORQUE_WEIGHT
    torque_limit: float | None = None
    limit_penalty: bool = False

    @property
    def generations(self) -> int:
        """Generations per seed, the initial population included."""
        return self.evaluations // self.population

    def horizon(self, case: str) -> float:
        """The horizon of ``case`` [s]: ``T``, or the case's own.

        Parameters
        ----------
        case : str

        Returns
        -------
        float
        """
        return CASES[case] if self.T is None else self.T

    def describe(self) -> dict:
        """The spec as plain data, every default filled in.

        Returns
        -------
        dict
            ``{"tuning": {...}, "cost": {...}}``; ``torque_limit`` and ``limit_penalty``
            only when set, so that a spec of the first procedure describes itself as it
            did before they existed.
        """
        tuning = {"name": self.name, "rung": self.rung, "cases": list(self.cases),
                  "controllers": list(self.controllers), "seeds": list(self.seeds),
                  "evaluations": self.evaluations, "population": self.population, "T": self.T}
        cost = {"torque_weight": self.torque_weight}
        if self.torque_limit is not None:
            tuning["torque_limit"] = self.torque_limit
        if self.limit_penalty:
            cost["limit_penalty"] = True
        return {"tuning": tuning, "cost": cost}

    def digest(self) -> str:
        """SHA-256 of :meth:`describe` as canonical JSON.

        Returns
        -------
        str
        """
        text = json.dumps(self.describe(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _table(value, path: str) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"{path}: expected a table, got {type(value).__name__} {value!r}")
    unknown = sorted(set(value) - set(_KEYS[path]))
    if unknown:
        raise ValueError(f"{(path + '.') if path else ''}{unknown[0]}: unknown key; expected "
                         f"some of {list(_KEYS[path])}")
    return value


def _names(value, path: str, choices, default) -> tuple:
    value = default if value is None else value
    if (not isinstance(value, list) or not value or any(x not in choices for x in value)
            or len(set(value)) != len(value)):
        raise ValueError(f"{path}: expected a non-empty list of distinct names from "
                         f"{list(choices)}, got {value!r}")
    return tuple(value)


def tuning_spec_from_dict(data: dict) -> TuningSpec:
    """Check a tuning study given as plain data (a TOML file's content).

    Parameters
    ----------
    data : dict
        ``{"tuning": {...}, "cost": {...}}`` as the module's text describes.

    Returns
    -------
    TuningSpec

    Raises
    ------
    ValueError
        Naming the key's path: an unknown or missing key, a value of the wrong type or
        range, a rung with random sensors or start, a budget that is not whole
        generations.
    """
    _table(data, "")
    if "tuning" not in data:
        raise ValueError("tuning: missing; a spec needs a [tuning] table with at least a name")
    t = _table(data["tuning"], "tuning")
    name = _string(t.get("name"), "tuning.name")
    rung = _string(t.get("rung", "designed"), "tuning.rung", [s.key for s in SCENARIOS])
    if len(scenario(rung).assumptions.seeds) != 1:
        raise ValueError(f"tuning.rung: expected a deterministic scenario (one seed), got "
                         f"{rung!r}, whose sensors or start are random")
    cases = _names(t.get("cases"), "tuning.cases", TUNING_CASES, ["case4"])
    controllers = _names(t.get("controllers"), "tuning.controllers", CONTROLLERS,
                         list(CONTROLLERS))
    seeds = t.get("seeds", [0, 1, 2])
    if (not isinstance(seeds, list) or not seeds or len(set(seeds)) != len(seeds)
            or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds)):
        raise ValueError(f"tuning.seeds: expected a non-empty list of distinct non-negative "
                         f"integers, got {seeds!r}")
    population = _count(t.get("population"), "tuning.population", 40)
    if population < 5:
        raise ValueError(f"tuning.population: expected at least 5 (best1bin mutates with four "
                         f"other candidates), got {population}")
    evaluations = _count(t.get("evaluations"), "tuning.evaluations", 2000)
    if evaluations % population or evaluations < population:
        raise ValueError(f"tuning.evaluations: expected a multiple of population = "
                         f"{population} (whole generations), got {evaluations}")
    T = None
    if "T" in t:
        T = _number(t["T"], "tuning.T")
        if not T > 0:
            raise ValueError(f"tuning.T: expected a positive horizon [s], got {T!r}")
    limit = None
    if t.get("torque_limit") is not None:
        limit = _number(t["torque_limit"], "tuning.torque_limit")
        if not (limit > 0 and math.isfinite(limit)):
            raise ValueError(f"tuning.torque_limit: expected a positive, finite torque [N·m], "
                             f"got {limit!r}")
    cost = _table(data.get("cost", {}), "cost")
    weight = _number(cost.get("torque_weight", TORQUE_WEIGHT), "cost.torque_weight")
    if weight < 0:
        raise ValueError(f"cost.torque_weight: expected a non-negative weight, got {weight!r}")
    penalty = cost.get("limit_penalty", False)
    if not isinstance(penalty, bool):
        raise ValueError(f"cost.limit_penalty: expected true or false, got "
                         f"{type(penalty).__name__} {penalty!r}")
    return TuningSpec(name, rung, cases, controllers, tuple(seeds), evaluations, population,
                      T, weight, limit, penalty)


def load_tuning_spec(path) -> TuningSpec:
    """Read and check a tuning study's TOML file.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    TuningSpec

    Raises
    ------
    ValueError
        If the file is not valid UTF-8 TOML, or as :func:`tuning_spec_from_dict`.
    """
    return tuning_spec_from_dict(read_toml(path))
