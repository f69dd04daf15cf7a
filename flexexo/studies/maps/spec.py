"""A verdict map as a small TOML file: the claims judged over a grid of two unknowns.

The same kind of file as a sweep's (:mod:`flexexo.studies.sweep.spec`), run by the same command
(``python -m flexexo sweep SPEC --out DIR``), told apart by ``[study] kind = "verdicts"``.
Where a sweep leaves one row of metrics per run, a verdict map leaves one row per grid point:
every listed claim judged there by the scorecard's rules, and the point's plausibility
(:mod:`flexexo.studies.maps`).

**The format.** Every key not listed here is refused, naming its path::

    [study]
    kind = "verdicts"          # required for a verdict map
    name = "spring-gravity"    # required: a label
    rung = "designed"          # the scenario the map is built around (its "base")
    claims = ["C1-STSMC-track", "C4-torque"]   # claim ids; default every claim judged on
                               # Cases 1-4 (abstract rows and the sampling sweep left out)
    chunk_size = 25            # grid points per chunk file (the unit of resumption)
    why = "..."                # why these two unknowns share a map (shown with the map)

    [base]                     # optional changes to the rung's assumptions
    friction = "platform"      # "platform" (PLATFORM_FRICTION) or "none"
    encoders = "platform"      # "platform" (JOINT_COUNTS, MOTOR_COUNTS) or "exact"
    rates = "backward difference"   # "exact" or a key of RATE_CANDIDATES

    [[axis]]                   # exactly two: x, then y
    name = "spring_rate"       # a key of flexexo.studies.maps.unknowns.UNKNOWNS
    start = 2.0                # start, stop, num and spacing ("linear" or "log"), or values
    stop = 120.0
    num = 25
    spacing = "log"
    why = "..."                # why this range (shown with the map)

The grid's points, in order: ``itertools.product(x values, y values)``, y varying fastest.
Each point's assumptions are the base with the x value, then the y value, applied
(:meth:`flexexo.studies.maps.unknowns.Unknown.apply`); every value is applied once when the spec
is loaded, so that a bad one fails before any run.

Examples
--------
>>> spec = verdict_spec_from_dict({"study": {"kind": "verdicts", "name": "demo",
...                                          "claims": ["C4-torque"]},
...     "axis": [{"name": "spring_rate", "values": [50.0, 114.6]},
...              {"name": "gravity_factor", "start": 0.0, "stop": 1.0, "num": 3}]})
>>> spec.size, spec.cases, spec.axes[1].values
(6, ('case1', 'case2', 'case3', 'case4'), (0.0, 0.5, 1.0))
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass

from flexexo.control.sensors import Sensor
from flexexo.reproduction.claims import CLAIMS, claim
from flexexo.reproduction.scenarios import LADDER, RATE_CANDIDATES, SCENARIOS, scenario
from flexexo.reproduction.assumptions import JOINT_COUNTS, MOTOR_COUNTS, PLATFORM_FRICTION, Assumptions
from flexexo.studies.sweep.spec import _count, _string, _values
from flexexo.studies.maps.unknowns import UNKNOWNS

__all__ = ["MapAxis", "VerdictMapSpec", "verdict_spec_from_dict", "KIND", "BASE_CHANGES",
           "DEFAULT_CLAIMS", "PLAUSIBILITY_CASES"]

#: ``[study] kind`` of a verdict map.
KIND = "verdicts"
#: Cases every point runs: plausibility looks at every run of Cases 1–4.
PLAUSIBILITY_CASES = ("case1", "case2", "case3", "case4")
#: The claims a map judges unless its spec lists some: every claim judged itself (no abstract
#: row) on Cases 1–4.
DEFAULT_CLAIMS = tuple(c.id for c in CLAIMS if c.rests_on is None and c.case != "sampling")
#: What ``[base]`` may change, with the values each key takes.
BASE_CHANGES = {"friction": ("platform", "none"), "encoders": ("platform", "exact"),
                "rates": ("exact", "difference", *RATE_CANDIDATES)}
DEFAULT_CHUNK_SIZE = 25

_KEYS = {"": ("study", "base", "axis"),
         "study": ("kind", "name", "rung", "claims", "chunk_size", "why"),
         "base": tuple(BASE_CHANGES),
         "axis": ("name", "values", "start", "stop", "num", "spacing", "why")}


@dataclass(frozen=True)
class MapAxis:
    """One axis of a verdict map.

    Attributes
    ----------
    name : str
        A key of :data:`flexexo.studies.maps.unknowns.UNKNOWNS`: the results' column.
    values : tuple of float
        In the unknown's unit, in order.
    why : str
        Why this range.
    """

    name: str
    values: tuple
    why: str = ""

    @property
    def unknown(self):
        """The :class:`~flexexo.studies.maps.unknowns.Unknown` this axis steps."""
        return UNKNOWNS[self.name]


@dataclass(frozen=True)
class VerdictMapSpec:
    """A checked verdict map: what :func:`verdict_spec_from_dict` returns.

    Attributes
    ----------
    name : str
    rung : str
        Key of the scenario the base is built from.
    base_changes : tuple of (str, str)
        The ``[base]`` table's entries, sorted by key.
    claims : tuple of str
        Claim ids judged at every point, in :data:`flexexo.reproduction.claims.CLAIMS`' order.
    axes : (MapAxis, MapAxis)
        x, then y.
    chunk_size : int
        Grid points per chunk file.
    why : str
        Why these two unknowns share a map.
    """

    name: str
    rung: str
    base_changes: tuple
    claims: tuple
    axes: tuple
    chunk_size: int = DEFAULT_CHUNK_SIZE
    why: str = ""
    scheduler = None  # a verdict map runs on local processes only

    kind = KIND

    @property
    def shape(self) -> tuple:
        """``(len(x values), len(y values))``."""
        return tuple(len(a.values) for a in self.axes)

    @property
    def size(self) -> int:
        """Number of grid points."""
        return math.prod(self.shape)

    @property
    def n_chunks(self) -> int:
        """``ceil(size / chunk_size)``."""
        return -(-self.size // self.chunk_size)

    @property
    def cases(self) -> tuple:
        """The cases each point runs: Cases 1–4 (plausibility), and the sampling sweep if a
        claim needs it."""
        extra = tuple(sorted({claim(c).case for c in self.claims} - {"1", "2", "3", "4"}))
        return PLAUSIBILITY_CASES + extra

    def base(self) -> Assumptions:
        """The rung's assumptions with the ``[base]`` changes.

        Returns
        -------
        Assumptions
        """
        return _base(scenario(self.rung).assumptions, dict(self.base_changes))

    def point(self, x: float, y: float) -> Assumptions:
        """The assumptions at one grid point: the base with ``x``, then ``y``, applied.

        Parameters
        ----------
        x, y : float
            Values of the two unknowns, in their units.

        Returns
        -------
        Assumptions
        """
        ax, ay = self.axes
        return ay.unknown.apply(ax.unknown.apply(self.base(), x), y)

    def rows(self, start: int = 0, stop: int | None = None):
        """The grid's points ``start`` to ``stop`` (excluded), in order.

        Parameters
        ----------
        start, stop : int
            Point numbers; ``stop`` defaults to :attr:`size`.

        Returns
        -------
        iterator of (int, int, float, float)
            ``(i, j, x, y)``: indices and values, y varying fastest.
        """
        grid = itertools.product(enumerate(self.axes[0].values), enumerate(self.axes[1].values))
        for (i, x), (j, y) in itertools.islice(grid, start, self.size if stop is None else stop):
            yield i, j, x, y

    def describe(self) -> dict:
        """The map as plain data, every default filled in (its hash covers all of it).

        Returns
        -------
        dict
            ``{"study": {...}, "base": {...}, "axis": [{"name", "values", "why"}, ...]}``.
        """
        return {"study": {"kind": KIND, "name": self.name, "rung": self.rung,
                          "claims": list(self.claims), "chunk_size": self.chunk_size,
                          "why": self.why},
                "base": dict(self.base_changes),
                "axis": [{"name": a.name, "values": list(a.values), "why": a.why}
                         for a in self.axes]}

    def digest(self) -> str:
        """SHA-256 of :meth:`describe` as canonical JSON.

        Returns
        -------
        str
            64 hex digits.
        """
        text = json.dumps(self.describe(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _base(a: Assumptions, changes: dict) -> Assumptions:
    if "friction" in changes:
        a = a.replace(friction=PLATFORM_FRICTION if changes["friction"] == "platform" else None,
                      friction_factor=1.0)
    sensor = a.sensor
    if "encoders" in changes:
        counts = ((JOINT_COUNTS, JOINT_COUNTS, MOTOR_COUNTS, MOTOR_COUNTS)
                  if changes["encoders"] == "platform" else None)
        sensor = Sensor(counts_per_rev=counts, noise_std=sensor.noise_std, velocity=sensor.velocity,
                        zero_offset=sensor.zero_offset and counts is not None)
    if "rates" in changes:
        r = changes["rates"]
        sensor = Sensor(counts_per_rev=sensor.counts_per_rev, noise_std=sensor.noise_std,
                        velocity=r if r in ("exact", "difference") else RATE_CANDIDATES[r],
                        zero_offset=sensor.zero_offset)
    return a.replace(sensor=sensor) if sensor != a.sensor else a


def _keys(value, path: str) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"{path}: expected a table, got {type(value).__name__} {value!r}")
    known = _KEYS[path.split("[")[0]]
    unknown = sorted(set(value) - set(known))
    if unknown:
        raise ValueError(f"{path + '.' if path else ''}{unknown[0]}: unknown key; expected some "
                         f"of {list(known)}")
    return value


def _text(value, path: str) -> str:
    if value is None:
        return ""
    if not isinstance(value, str):
        raise ValueError(f"{path}: expected a string, got {value!r}")
    return " ".join(value.split())


def verdict_spec_from_dict(data: dict) -> VerdictMapSpec:
    """Check a verdict map given as plain data (a TOML file's content) and build its spec.

    Parameters
    ----------
    data : dict
        ``{"study": {...}, "base": {...}, "axis": [{...}, {...}]}`` as the module's text
        describes, with ``study.kind = "verdicts"``.

    Returns
    -------
    VerdictMapSpec

    Raises
    ------
    ValueError
        Naming the key's path (``axis[1].values: …``): an unknown key, a missing one, a
        value of the wrong type or range, an unknown claim or unknown, an unknown given
        twice, a value the base cannot carry.
    """
    _keys(data, "")
    if "study" not in data:
        raise ValueError("study: missing; a verdict map needs a [study] table")
    study = _keys(data["study"], "study")
    _string(study.get("kind"), "study.kind", (KIND,))
    name = _string(study.get("name"), "study.name")
    rung = _string(study.get("rung", LADDER[0].key), "study.rung", [s.key for s in SCENARIOS])
    claims = study.get("claims", list(DEFAULT_CLAIMS))
    judged = [c.id for c in CLAIMS if c.rests_on is None]
    if (not isinstance(claims, list) or not claims or len(set(claims)) != len(claims)
            or any(c not in judged for c in claims)):
        raise ValueError(f"study.claims: expected a non-empty list of distinct ids of claims "
                         f"judged themselves (not abstract rows), from {judged}, got {claims!r}")
    claims = tuple(c for c in judged if c in claims)
    chunk = _count(study.get("chunk_size"), "study.chunk_size", DEFAULT_CHUNK_SIZE)
    why = _text(study.get("why"), "study.why")

    changes = _keys(data.get("base", {}), "base")
    for k, v in changes.items():
        _string(v, f"base.{k}", BASE_CHANGES[k])
    base = _base(scenario(rung).assumptions, changes)
    if len(base.seeds) > 1:
        raise ValueError(f"study.rung: a verdict map runs one seed per point; rung {rung!r} "
                         f"with {dict(changes)} has {len(base.seeds)} (random sensors or start)")

    raw = data.get("axis")
    if not isinstance(raw, list) or len(raw) != 2:
        raise ValueError(f"axis: expected exactly two [[axis]] tables (x, then y), got "
                         f"{raw if not isinstance(raw, list) else len(raw)!r}")
    axes = []
    for i, t in enumerate(raw):
        path = f"axis[{i}]"
        _keys(t, path)
        unknown = _string(t.get("name"), f"{path}.name", UNKNOWNS)
        if axes and axes[0].name == unknown:
            raise ValueError(f"{path}.name: {unknown!r} is already axis[0]")
        axes.append(MapAxis(unknown, _values({k: v for k, v in t.items() if k != "why"}, path),
                            _text(t.get("why"), f"{path}.why")))
    for i, axis in enumerate(axes):
        for j, v in enumerate(axis.values):
            try:
                axis.unknown.apply(base, v)
            except (ValueError, TypeError) as exc:
                raise ValueError(f"axis[{i}].values[{j}]: {' '.join(str(exc).split())}") from None
    return VerdictMapSpec(name=name, rung=rung, base_changes=tuple(sorted(changes.items())),
                          claims=claims, axes=tuple(axes), chunk_size=chunk, why=why)
