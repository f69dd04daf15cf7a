"""A study as a small declarative TOML file: a grid of closed-loop runs around one rung.

A study takes one scenario of :mod:`flexexo.reproduction.scenarios` (a rung of the
ladder, by default its base ``"designed"``), one of the paper's cases (its reference, its
horizon and, for Case 2, its fault), the controllers to compare, and axes: settings of the
plant, the controllers' model, the controllers, the sensor or the friction, each stepped
over a list of values. The grid is the Cartesian product of the controllers, the axes'
values and the seeds. :func:`load_spec` reads and checks such a file;
:func:`flexexo.studies.sweep.run.run_sweep` runs it.

**The format.**

Four tables; every key not listed here is refused, naming its path::

    [study]
    name = "spring-mismatch"   # required: a label (stored in the results' metadata)
    rung = "designed"          # a key of flexexo.reproduction.scenarios.SCENARIOS
    case = "case4"             # case1 | case2 | case3 | case4 (the reference and horizon)
    T = 20.0                   # horizon [s]; default the case's (5, 12, 20, 20 s)
    controllers = ["stsmc", "istsmc"]   # some of "pid", "stsmc", "istsmc"; default all three
    seeds = 1                  # seeds 0 … seeds−1; more than 1 only for a rung with random
                               # sensors or start (the "sensing" rung and those above it)
    chunk_size = 256           # runs per chunk file (a chunk is the unit of resumption)

    [[axis]]                   # one table per axis; none: one run per controller and seed
    name = "plant.K1"          # the target, see below
    values = [100.0, 114.6]    # a non-empty list of numbers, or:
    # start = 50.0, stop = 200.0, num = 4, spacing = "log"   # "linear" (default) or "log"
    model_follows = false      # plant.* only: also set the controllers' model (default false)

    [metrics]
    t0 = 2.0                   # the metrics' window is [t0, t1] [s] (default 0)
    t1 = 20.0                  # default the horizon T
    store = ["rmse", "max_abs", "chattering"]   # default all three

    [run]
    scheduler = "tcp://host:8786"   # optional: run on this Dask scheduler

The case gives the reference and the horizon as the reproduction runs them
(:func:`flexexo.reproduction.scenarios.sine_reference` for Case 4, and for Cases 2 and 3 when
the rung reads their reference as the sines; :func:`~flexexo.reproduction.scenarios.step_reference`
for Case 1), and Case 2 its actuator fault (the ``"gain"`` reading only).

**Targets.**

``plant.X``
    A field of :class:`flexexo.model.params.Params` (``m1``, ``K1``, …, SI units), replaced
    on the rung's simulated plant. The controllers' model does **not** follow unless the axis
    says ``model_follows = true``; then the same value is set on the model too.
``model.X``
    A field of :class:`~flexexo.model.params.Params` replaced on the controllers' nominal
    model only (needs a sliding-mode controller in ``controllers``).
``controller.X``
    A setting of every listed controller holding a real number (``k1``, ``k2``, ``lam``,
    ``Ts``; PID's ``Tf``, ``tau_max``), applied with ``.replace`` to the controller that the
    rung builds on its (or the axes') model (``Assumptions.stsmc(model=…)``: the rung's
    surface or ``surface_pole`` and its ``gains`` included). A setting that one of the
    listed controllers lacks is refused.
``sensor.counts_per_rev``, ``sensor.noise_std``
    The rung's sensor with this field replaced (a count for all four encoders; [rad]).
``friction.Fc``, ``Fs``, ``vs``, ``Fv``, ``eps``
    The rung's friction with this field replaced (a rung without friction starts from
    :class:`flexexo.sim.disturbances.Friction` ``()``, all zero: the run then integrates
    with friction).

Rows, in order: ``itertools.product(controllers, axis[0] values, …, axis[n−1] values,
seeds)``, the last varying fastest. Every value is checked when the spec is loaded (each
alone, built on the rung's objects), so that a bad value fails before any run.

Examples
--------
>>> spec = spec_from_dict({"study": {"name": "demo", "case": "case1", "T": 0.5,
...                                  "controllers": ["istsmc"]},
...                        "axis": [{"name": "plant.K1", "values": [100.0, 114.6]},
...                                 {"name": "controller.k1", "start": 1.0, "stop": 100.0,
...                                  "num": 3, "spacing": "log"}]})
>>> spec.size, spec.axes[1].values
(6, (1.0, 10.0, 100.0))
"""
from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from dataclasses import dataclass

import numpy as np

from flexexo.model.params import Params
from flexexo.sim.disturbances import Friction
from flexexo.control.sensors import Sensor
from flexexo.reproduction.cases import T_FAULT, T_SINE, T_STEP
from flexexo.reproduction.scenarios import LADDER, SCENARIOS, scenario
from flexexo.studies.store import read_toml

__all__ = ["Axis", "Metrics", "StudySpec", "load_spec", "spec_from_dict", "CONTROLLERS",
           "CASES", "METRICS", "TARGET_KINDS", "SENSOR_FIELDS", "FRICTION_FIELDS"]

#: The controllers a study may compare, by the name the spec gives them.
CONTROLLERS = ("pid", "stsmc", "istsmc")
#: The paper's cases a study may take its reference and horizon from, with that horizon [s].
CASES = {"case1": T_STEP, "case2": T_FAULT, "case3": T_SINE, "case4": T_SINE}
#: The metrics that ``[metrics] store`` may name.
METRICS = ("rmse", "max_abs", "chattering")
#: The first part of an axis's name.
TARGET_KINDS = ("plant", "model", "controller", "sensor", "friction")
#: The sensor fields an axis may set.
SENSOR_FIELDS = ("counts_per_rev", "noise_std")
#: The friction fields an axis may set.
FRICTION_FIELDS = tuple(f.name for f in dataclasses.fields(Friction))
#: Runs per chunk unless the spec says otherwise.
DEFAULT_CHUNK_SIZE = 256

_KEYS = {"": ("study", "axis", "metrics", "run"),
         "study": ("name", "rung", "case", "T", "controllers", "seeds", "chunk_size"),
         "axis": ("name", "values", "start", "stop", "num", "spacing", "model_follows"),
         "metrics": ("t0", "t1", "store"),
         "run": ("scheduler",)}
_PARAMS = tuple(f.name for f in dataclasses.fields(Params))


@dataclass(frozen=True)
class Axis:
    """One axis of a study's grid.

    Attributes
    ----------
    name : str
        The target, ``"kind.field"`` (``"plant.K1"``): its column in the results.
    values : tuple of float
        The values stepped over, in the target's units, in order.
    model_follows : bool
        ``plant.*`` only: the controllers' model takes the same value.
    """

    name: str
    values: tuple
    model_follows: bool = False

    @property
    def kind(self) -> str:
        """``"plant"``, ``"model"``, ``"controller"``, ``"sensor"`` or ``"friction"``."""
        return self.name.partition(".")[0]

    @property
    def field(self) -> str:
        """The field the axis sets (``"K1"`` for ``"plant.K1"``)."""
        return self.name.partition(".")[2]

    @property
    def plant_only(self) -> bool:
        """Whether only the simulated plant changes along this axis (runs batch together)."""
        return self.kind == "plant" and not self.model_follows


@dataclass(frozen=True)
class Metrics:
    """What each run's row stores besides its status, stop time and loss reason.

    Attributes
    ----------
    t0 : float
        Start of the metrics' window [s].
    t1 : float
        End of the metrics' window [s] (the horizon unless given).
    store : tuple of str
        Some of :data:`METRICS`, in that order.
    """

    t0: float
    t1: float
    store: tuple = METRICS


@dataclass(frozen=True)
class StudySpec:
    """A checked study: what :func:`load_spec` returns.

    Attributes
    ----------
    name : str
        The study's label.
    rung : str
        Key of its scenario (:func:`flexexo.reproduction.scenarios.scenario`).
    case : str
        One of :data:`CASES`.
    T : float
        Horizon of every run [s].
    controllers : tuple of str
        Some of :data:`CONTROLLERS`, in the spec's order.
    seeds : int
        Seeds ``0 … seeds − 1`` per grid point.
    chunk_size : int
        Runs per chunk file.
    axes : tuple of Axis
        In the spec's order.
    metrics : Metrics
        The stored metrics and their window.
    scheduler : str or None
        Address of a Dask scheduler to run on (not part of the study's identity).
    """

    name: str
    rung: str = LADDER[0].key
    case: str = "case4"
    T: float = T_SINE
    controllers: tuple = CONTROLLERS
    seeds: int = 1
    chunk_size: int = DEFAULT_CHUNK_SIZE
    axes: tuple = ()
    metrics: Metrics = Metrics(0.0, T_SINE)
    scheduler: str | None = None

    @property
    def shape(self) -> tuple:
        """Lengths of the grid's dimensions: controllers, each axis, seeds."""
        return (len(self.controllers), *(len(a.values) for a in self.axes), self.seeds)

    @property
    def size(self) -> int:
        """Number of runs: the product of :attr:`shape`."""
        return math.prod(self.shape)

    @property
    def n_chunks(self) -> int:
        """Number of chunks: ``ceil(size / chunk_size)``."""
        return -(-self.size // self.chunk_size)

    def rows(self, start: int = 0, stop: int | None = None):
        """The grid's rows ``start`` to ``stop`` (excluded), in order.

        Parameters
        ----------
        start, stop : int
            Row numbers; ``stop`` defaults to :attr:`size`.

        Returns
        -------
        iterator of (str, tuple, int)
            ``(controller, (value of each axis), seed)``, the last axis (then the
            seed) varying fastest.
        """
        grid = itertools.product(self.controllers, *(a.values for a in self.axes),
                                 range(self.seeds))
        for row in itertools.islice(grid, start, self.size if stop is None else stop):
            yield row[0], tuple(row[1:-1]), row[-1]

    def describe(self) -> dict:
        """The study as plain data: what identifies it (its hash covers all of it).

        Returns
        -------
        dict
            ``{"study": {...}, "axis": [{"name", "values", "model_follows"}, ...],
            "metrics": {"t0", "t1", "store"}}``, every default filled in and every axis's
            values listed; the scheduler (where it runs) is left out.
        """
        return {"study": {"name": self.name, "rung": self.rung, "case": self.case, "T": self.T,
                          "controllers": list(self.controllers), "seeds": self.seeds,
                          "chunk_size": self.chunk_size},
                "axis": [{"name": a.name, "values": list(a.values),
                          "model_follows": a.model_follows} for a in self.axes],
                "metrics": {"t0": self.metrics.t0, "t1": self.metrics.t1,
                            "store": list(self.metrics.store)}}

    def digest(self) -> str:
        """SHA-256 of :meth:`describe` as canonical JSON (sorted keys, exact floats).

        Returns
        -------
        str
            64 hex digits.
        """
        text = json.dumps(self.describe(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


# --------------------------------------------------------------------------- checks

def _table(value, path: str) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"{path}: expected a table, got {type(value).__name__} {value!r}")
    known = _KEYS[path.split("[")[0]]
    unknown = sorted(set(value) - set(known))
    if unknown:
        where = f"{path}." if path else ""
        raise ValueError(f"{where}{unknown[0]}: unknown key; expected some of {list(known)}")
    return value


def _number(value, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{path}: expected a finite number, got {value!r}")
    return float(value)


def _count(value, path: str, default: int) -> int:
    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{path}: expected a positive integer, got {value!r}")
    return value


def _string(value, path: str, choices=None) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{path}: expected a non-empty string, got {value!r}")
    if choices is not None and value not in choices:
        raise ValueError(f"{path}: expected one of {list(choices)}, got {value!r}")
    return value


def _values(t: dict, path: str) -> tuple:
    grid = [k for k in ("start", "stop", "num") if k in t]
    if "values" in t:
        if grid or "spacing" in t:
            extra = (grid + ["spacing"])[0] if grid else "spacing"
            raise ValueError(f"{path}.{extra}: not with values (give values, or start, stop "
                             f"and num)")
        v = t["values"]
        if not isinstance(v, list) or not v or any(
                isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x)
                for x in v):
            raise ValueError(f"{path}.values: expected a non-empty list of finite numbers, "
                             f"got {v!r}")
        return tuple(float(x) for x in v)
    if not grid:
        raise ValueError(f"{path}.values: missing; give values, or start, stop and num")
    for k in ("start", "stop", "num"):
        if k not in t:
            raise ValueError(f"{path}.{k}: missing (start, stop and num go together)")
    start, stop = _number(t["start"], f"{path}.start"), _number(t["stop"], f"{path}.stop")
    num = _count(t["num"], f"{path}.num", 1)
    spacing = _string(t.get("spacing", "linear"), f"{path}.spacing", ("linear", "log"))
    if spacing == "log":
        if not (start > 0 and stop > 0):
            raise ValueError(f"{path}.start: expected start and stop > 0 with spacing = 'log', "
                             f"got {start!r} and {stop!r}")
        return tuple(float(x) for x in np.geomspace(start, stop, num))
    return tuple(float(x) for x in np.linspace(start, stop, num))


def _target(name, path: str, controllers: tuple, rung) -> str:
    name = _string(name, path)
    kind, dot, field = name.partition(".")
    if not dot or kind not in TARGET_KINDS:
        raise ValueError(f"{path}: expected a target 'kind.field' with kind one of "
                         f"{list(TARGET_KINDS)}, got {name!r}")
    if kind in ("plant", "model"):
        if field not in _PARAMS:
            raise ValueError(f"{path}: {field!r} is not a field of Params; expected one of "
                             f"{list(_PARAMS)}")
        if kind == "model" and controllers == ("pid",):
            raise ValueError(f"{path}: {name!r} needs a sliding-mode controller (PID has no "
                             f"model)")
    elif kind == "sensor" and field not in SENSOR_FIELDS:
        raise ValueError(f"{path}: expected sensor.X with X one of {list(SENSOR_FIELDS)}, got "
                         f"{name!r}")
    elif kind == "friction" and field not in FRICTION_FIELDS:
        raise ValueError(f"{path}: expected friction.X with X one of {list(FRICTION_FIELDS)}, "
                         f"got {name!r}")
    elif kind == "controller":
        built = _controllers(rung.assumptions, rung.assumptions.model())
        for c in controllers:
            value = getattr(built[c], field, None) if field in _fields(built[c]) else None
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                real = [f for f in _fields(built[c]) if not isinstance(getattr(built[c], f), bool)
                        and isinstance(getattr(built[c], f), (int, float))]
                raise ValueError(f"{path}: {name!r} is not a real-valued setting of {c}; its "
                                 f"real-valued settings are {real}")
    return name


def _fields(obj) -> list:
    return [f.name for f in dataclasses.fields(obj)]


def _controllers(a, model) -> dict:
    """The rung's controllers on ``model``, as the rung builds them: its surface (or
    ``surface_pole``), sample time and discretization, then its ``gains``."""
    return {"pid": a.pid(), "stsmc": a.stsmc(model=model), "istsmc": a.istsmc(model=model)}


def _check_values(axis: Axis, path: str, spec_controllers, a) -> None:
    """Build every value of ``axis`` alone on the rung's objects: a bad one names its index."""
    kind, field = axis.kind, axis.field
    for j, v in enumerate(axis.values):
        try:
            if kind in ("plant", "model"):
                (a.plant() if kind == "plant" else a.model()).replace(**{field: v})
            elif kind == "controller":
                built = _controllers(a, a.model())
                for c in spec_controllers:
                    built[c].replace(**{field: v})
            elif kind == "sensor":
                dataclasses.replace(a.sensor, **{field: v})
            else:
                dataclasses.replace(a.friction or Friction(), **{field: v})
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{path}.values[{j}]: {' '.join(str(exc).split())}") from None


def spec_from_dict(data: dict) -> StudySpec:
    """Check a study given as plain data (a TOML file's content) and build its spec.

    Parameters
    ----------
    data : dict
        ``{"study": {...}, "axis": [{...}, ...], "metrics": {...}, "run": {...}}`` as the
        module's text describes.

    Returns
    -------
    StudySpec

    Raises
    ------
    ValueError
        Naming the key's path (``axis[2].values: …``): an unknown key, a missing one, a
        value of the wrong type or range, an unknown target, a target given twice, a value
        the target's constructor refuses.
    """
    _table(data, "")
    study = _table(data.get("study"), "study") if "study" in data else {}
    if "study" not in data:
        raise ValueError("study: missing; a spec needs a [study] table with at least a name")
    name = _string(study.get("name"), "study.name")
    rung_key = _string(study.get("rung", LADDER[0].key), "study.rung", [s.key for s in SCENARIOS])
    rung = scenario(rung_key)
    a = rung.assumptions
    case = _string(study.get("case", "case4"), "study.case", CASES)
    if case == "case2" and a.case2_disturbance != "gain":
        raise ValueError(f"study.case: case2 under rung {rung_key!r} reads its fault as "
                         f"{a.case2_disturbance!r}, which a sweep does not run (only 'gain')")
    T = _number(study.get("T", CASES[case]), "study.T")
    if not T > 0:
        raise ValueError(f"study.T: expected a positive horizon [s], got {T!r}")
    ctrls = study.get("controllers", list(CONTROLLERS))
    if (not isinstance(ctrls, list) or not ctrls or any(c not in CONTROLLERS for c in ctrls)
            or len(set(ctrls)) != len(ctrls)):
        raise ValueError(f"study.controllers: expected a non-empty list of distinct names "
                         f"from {list(CONTROLLERS)}, got {ctrls!r}")
    ctrls = tuple(ctrls)
    seeds = _count(study.get("seeds"), "study.seeds", 1)
    if seeds > 1 and len(a.seeds) == 1:
        raise ValueError(f"study.seeds: rung {rung_key!r} has neither random sensors nor a "
                         f"random start, so every seed gives the same run; expected 1, got "
                         f"{seeds}")
    chunk = _count(study.get("chunk_size"), "study.chunk_size", DEFAULT_CHUNK_SIZE)

    raw_axes = data.get("axis", [])
    if not isinstance(raw_axes, list):
        raise ValueError("axis: expected an array of tables ([[axis]]), got "
                         f"{type(raw_axes).__name__}")
    axes, seen = [], {}
    for i, t in enumerate(raw_axes):
        path = f"axis[{i}]"
        _table(t, path)
        target = _target(t.get("name"), f"{path}.name", ctrls, rung)
        follows = t.get("model_follows", False)
        if not isinstance(follows, bool):
            raise ValueError(f"{path}.model_follows: expected true or false, got {follows!r}")
        if follows and not target.startswith("plant."):
            raise ValueError(f"{path}.model_follows: applies only to plant.* targets, not to "
                             f"{target!r}")
        if follows and ctrls == ("pid",):
            raise ValueError(f"{path}.model_follows: needs a sliding-mode controller (PID has "
                             f"no model)")
        axis = Axis(target, _values(t, path), follows)
        _check_values(axis, path, ctrls, a)
        touched = [target] + ([f"model.{axis.field}"] if follows else [])
        for key in touched:
            if key in seen:
                raise ValueError(f"{path}.name: {key!r} is already set by axis[{seen[key]}]")
            seen[key] = i
        axes.append(axis)

    m = _table(data.get("metrics", {}), "metrics")
    t0 = _number(m.get("t0", 0.0), "metrics.t0")
    t1 = _number(m.get("t1", T), "metrics.t1")
    if not 0.0 <= t0 < t1:
        raise ValueError(f"metrics.t0: expected 0 <= t0 < t1 = {t1:g} s, got {t0!r}")
    if t1 > T:
        raise ValueError(f"metrics.t1: expected at most the horizon T = {T:g} s, got {t1!r}")
    store = m.get("store", list(METRICS))
    if (not isinstance(store, list) or not store or any(s not in METRICS for s in store)
            or len(set(store)) != len(store)):
        raise ValueError(f"metrics.store: expected a non-empty list of distinct names from "
                         f"{list(METRICS)}, got {store!r}")
    store = tuple(s for s in METRICS if s in store)

    run = _table(data.get("run", {}), "run")
    scheduler = _string(run["scheduler"], "run.scheduler") if "scheduler" in run else None
    return StudySpec(name=name, rung=rung_key, case=case, T=T, controllers=ctrls, seeds=seeds,
                     chunk_size=chunk, axes=tuple(axes), metrics=Metrics(t0, t1, store),
                     scheduler=scheduler)


def load_spec(path) -> StudySpec:
    """Read and check a study's TOML file.

    Parameters
    ----------
    path : path-like
        The spec file (UTF-8 TOML), as the module's text describes.

    Returns
    -------
    StudySpec

    Raises
    ------
    ValueError
        If the file is not valid TOML (the parser's message, with its line), or as
        :func:`spec_from_dict`, naming the key's path.
    OSError
        If the file cannot be read.
    """
    return spec_from_dict(read_toml(path))
