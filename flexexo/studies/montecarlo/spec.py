"""Monte Carlo robustness: the claims judged on many plants drawn around one scenario.

A verdict map (:mod:`flexexo.studies.maps`) moves two unknowns on a grid; a Monte Carlo
study draws every plant parameter the controllers do not know at once, within a stated
:class:`Uncertainty`, and judges the claims on each drawn plant with
:func:`flexexo.studies.maps.run.judge_point` (the scorecard's rules and the plausibility check;
nothing of the rules is written here).

**The plants.** Plant ``i`` of a study is the base's
:class:`~flexexo.reproduction.assumptions.Assumptions` with ``plant_factors`` on the link
masses ``m1``, ``m2``, the link lengths ``l1``, ``l2`` (each with its centre of mass ``lc1``,
``lc2`` by the same factor: in the printed point-mass model the mass sits at the link's end),
the reflected motor inertias ``J1``, ``J2`` and the spring rates ``K1``, ``K2``, and with the
motor friction :data:`~flexexo.reproduction.assumptions.PLATFORM_FRICTION` scaled by a drawn
``friction_factor``. Each factor is ``1 + h·u`` with ``u`` uniform on [-1, 1] and ``h`` the
uncertainty's half-width for its group; the friction factor is uniform on [0, its maximum].
The draws come from one :class:`numpy.random.Generator` seeded with the study's seed, one
row of :data:`DRAWN` per plant in plant order, so that plant ``i`` is the same in every
study of the same seed and uncertainty however many plants it has (:func:`draws`).

**The file** (``python -m flexexo sweep SPEC --out DIR`` runs it)::

    [study]
    kind = "montecarlo"        # required
    name = "realistic"         # required: a label
    rung = "designed"          # the scenario the plants are drawn around
    uncertainty = "realistic"  # a key of UNCERTAINTIES
    plants = 1000              # number of plants
    seed = 20230101            # seed of the one Generator
    chunk_size = 50            # plants per chunk file (the unit of resumption)
    claims = ["C4-torque"]     # optional; default every claim a verdict map judges

The study is run and its folder read by :mod:`flexexo.studies.montecarlo.run`.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexexo.reproduction.assumptions import PLATFORM_FRICTION, Assumptions
from flexexo.reproduction.claims import CLAIMS, claim
from flexexo.reproduction.scenarios import SCENARIOS, scenario
from flexexo.studies.maps.spec import DEFAULT_CLAIMS, PLAUSIBILITY_CASES

__all__ = ["Uncertainty", "REALISTIC", "TENTH", "UNCERTAINTIES", "DRAWN", "GROUP", "CARRIED",
           "KIND", "MonteCarloSpec", "montecarlo_spec_from_dict", "load_montecarlo_spec", "draws"]

#: ``[study] kind`` of a Monte Carlo study.
KIND = "montecarlo"
#: The drawn factors, in the order of a plant's row of draws: the plant parameters each
#: multiplies (``l1`` and ``l2`` carry ``lc1`` and ``lc2``), then the friction's factor.
DRAWN = ("m1", "m2", "l1", "l2", "J1", "J2", "K1", "K2", "friction_factor")
#: The uncertainty group of each drawn plant factor.
GROUP = {"m1": "masses", "m2": "masses", "l1": "lengths", "l2": "lengths",
         "J1": "inertias", "J2": "inertias", "K1": "springs", "K2": "springs"}
#: The plant fields each drawn length factor also multiplies.
CARRIED = {"l1": ("l1", "lc1"), "l2": ("l2", "lc2")}


@dataclass(frozen=True)
class Uncertainty:
    """How far each parameter the controllers do not know may lie from their model.

    Attributes
    ----------
    name : str
    masses, lengths, inertias, springs : float
        Relative half-widths (dimensionless, 0.05 is ±5 %) of the uniform factors on the
        link masses, the link lengths, the reflected motor inertias and the spring rates.
    friction : float
        Largest factor (dimensionless) on the platform's motor friction; drawn uniform on
        [0, friction].
    why : str
        The reasons for these sizes.
    """

    name: str
    masses: float
    lengths: float
    inertias: float
    springs: float
    friction: float
    why: str

    def __post_init__(self):
        for key in ("masses", "lengths", "inertias", "springs"):
            h = getattr(self, key)
            if not (isinstance(h, (int, float)) and 0.0 <= h < 1.0):
                raise ValueError(f"{key}: expected a relative half-width in [0, 1), got {h!r}")
        if not (isinstance(self.friction, (int, float)) and 0.0 <= self.friction < math.inf):
            raise ValueError(f"friction: expected a finite factor >= 0, got {self.friction!r}")

    def half_width(self, name: str) -> float:
        """The relative half-width of the factor on one plant parameter.

        Parameters
        ----------
        name : str
            A key of :data:`GROUP` (``"m1"``, ..., ``"K2"``).

        Returns
        -------
        float
            Dimensionless (0.05 is ±5 %).
        """
        return float(getattr(self, GROUP[name]))


#: The realistic size, fixed before any run. Masses ±5 %: a link weighed in parts is known
#: to about 1 %, but cables, fasteners and the cuffs the paper's Section 4 leaves out are not,
#: and the "+ parametric error" rung's +10 % (a strapped-in limb) is twice it. Lengths ±2 %
#: (about 7 mm of l1 = 0.35 m): the axes are measured to a millimetre, but in the point-mass
#: model the length also places the mass, whose centre is known far less well. Motor
#: inertias ±10 %: rotor and gearhead inertias come from data sheets, to about 10 %, and the
#: reducer's ratio squared is exact. Spring rates ±10 %: the usual tolerance of a torsion
#: spring's rate. Friction from none to the assumed platform's (Section 4 names no friction).
REALISTIC = Uncertainty(
    "realistic", masses=0.05, lengths=0.02, inertias=0.10, springs=0.10, friction=1.0,
    why="masses ±5 % (parts weighed to ~1 %, cables, fasteners and cuffs not; half the "
        "parametric-error rung's +10 %), lengths ±2 % (axes measured to a millimetre, the "
        "point mass's place far less well), motor inertias ±10 % (data sheets), spring rates "
        "±10 % (a torsion spring's usual tolerance), friction from none to the assumed "
        "platform's")
#: A tenth of :data:`REALISTIC` in every group, fixed with it before any run: an
#: identification far better than a platform's to show where the base breaks (the verdict
#: maps found ±0.5 % forearm mass or a tenth of the platform friction enough).
TENTH = Uncertainty(
    "tenth", masses=0.005, lengths=0.002, inertias=0.01, springs=0.01, friction=0.1,
    why="a tenth of the realistic size in every group: an identification far better than "
        "a platform's, to show whether the base holds when the plant is almost its model")
#: The uncertainties a spec may name.
UNCERTAINTIES = {u.name: u for u in (REALISTIC, TENTH)}

DEFAULT_CHUNK_SIZE = 50
_KEYS = ("kind", "name", "rung", "uncertainty", "plants", "seed", "chunk_size", "claims")


def draws(seed: int, plants: int) -> np.ndarray:
    """The uniform draws of the first ``plants`` plants, one row each (dimensionless).

    Parameters
    ----------
    seed : int
        Seed of the one :class:`numpy.random.Generator`, >= 0.
    plants : int
        Number of rows, >= 0.

    Returns
    -------
    numpy.ndarray
        Shape ``(plants, len(DRAWN))``, uniform on [0, 1); row ``i`` depends only on the
        seed and ``i`` (the generator fills rows in order).
    """
    return np.random.default_rng(seed).random((plants, len(DRAWN)))


@dataclass(frozen=True)
class MonteCarloSpec:
    """A checked Monte Carlo study: what :func:`montecarlo_spec_from_dict` returns.

    Attributes
    ----------
    name : str
    rung : str
        Key of the scenario the plants are drawn around.
    uncertainty : Uncertainty
    plants : int
        Number of plants.
    seed : int
        Seed of the one generator of the draws.
    claims : tuple of str
        Claim ids judged on every plant.
    chunk_size : int
        Plants per chunk file.
    """

    name: str
    rung: str
    uncertainty: Uncertainty
    plants: int
    seed: int
    claims: tuple = DEFAULT_CLAIMS
    chunk_size: int = DEFAULT_CHUNK_SIZE
    scheduler = None  # runs on local processes only
    kind = KIND
    cases = PLAUSIBILITY_CASES

    @property
    def size(self) -> int:
        """Number of plants."""
        return self.plants

    @property
    def n_chunks(self) -> int:
        """``ceil(plants / chunk_size)``."""
        return -(-self.plants // self.chunk_size)

    def base(self) -> Assumptions:
        """The rung's assumptions, with the platform's friction to scale.

        Returns
        -------
        Assumptions
            At ``friction_factor = 0`` it integrates as the rung without friction.
        """
        a = scenario(self.rung).assumptions
        if a.friction is not None and a.friction != PLATFORM_FRICTION:
            raise ValueError(f"rung: expected a scenario without friction or with the "
                             f"platform's, got {self.rung!r} with {a.friction!r}")
        return a.replace(friction=PLATFORM_FRICTION, friction_factor=0.0)

    def factors(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """The drawn factors of plants ``start`` to ``stop`` (excluded), dimensionless.

        Parameters
        ----------
        start, stop : int
            Plant indices; ``stop`` defaults to the number of plants.

        Returns
        -------
        numpy.ndarray
            Shape ``(stop - start, len(DRAWN))``, columns as :data:`DRAWN`.
        """
        stop = self.plants if stop is None else stop
        u = draws(self.seed, stop)[start:stop]
        unc = self.uncertainty
        half = np.array([unc.half_width(n) for n in DRAWN[:-1]])
        out = np.empty_like(u)
        out[:, :-1] = 1.0 + half * (2.0 * u[:, :-1] - 1.0)
        out[:, -1] = unc.friction * u[:, -1]
        return out

    def plant(self, factors) -> Assumptions:
        """The assumptions of a plant with the given factors (a row of :meth:`factors`).

        Parameters
        ----------
        factors : sequence of float
            One factor per :data:`DRAWN` name, dimensionless.

        Returns
        -------
        Assumptions
        """
        base = self.base()
        f = dict(zip(DRAWN, (float(x) for x in factors), strict=True))
        pf = dict(base.plant_factors)
        for name in DRAWN[:-1]:
            for field in CARRIED.get(name, (name,)):
                pf[field] = pf.get(field, 1.0) * f[name]
        return base.replace(plant_factors=tuple(sorted(pf.items())),
                            friction_factor=f["friction_factor"])

    def describe(self) -> dict:
        """The study as plain data, every default filled in (its hash covers all of it).

        Returns
        -------
        dict
            ``{"study": {...}, "uncertainty": {...}}``.
        """
        u = self.uncertainty
        return {"study": {"kind": KIND, "name": self.name, "rung": self.rung,
                          "uncertainty": u.name, "plants": self.plants, "seed": self.seed,
                          "chunk_size": self.chunk_size, "claims": list(self.claims)},
                "uncertainty": {k: getattr(u, k) for k in
                                ("masses", "lengths", "inertias", "springs", "friction", "why")}}

    def digest(self) -> str:
        """SHA-256 of :meth:`describe` as canonical JSON.

        Returns
        -------
        str
            64 hex digits.
        """
        text = json.dumps(self.describe(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _int(value, path: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ValueError(f"{path}: expected an integer >= {low}, got {value!r}")
    return value


def montecarlo_spec_from_dict(data: dict) -> MonteCarloSpec:
    """Check a Monte Carlo study's TOML data (the module's format) and build its spec.

    Parameters
    ----------
    data : dict
        The parsed TOML: one ``[study]`` table.

    Returns
    -------
    MonteCarloSpec

    Raises
    ------
    ValueError
        Naming the key's path: an unknown key, a missing name, an unknown rung, uncertainty
        or claim, a count that is not a positive integer.

    Examples
    --------
    >>> s = montecarlo_spec_from_dict({"study": {"kind": "montecarlo", "name": "x",
    ...                                          "uncertainty": "tenth", "plants": 3}})
    >>> s.size, s.factors().shape
    (3, (3, 9))
    """
    if not isinstance(data, dict) or set(data) - {"study"} or not isinstance(data.get("study"), dict):
        raise ValueError(f"spec: expected one [study] table, got {sorted(data) if isinstance(data, dict) else data!r}")
    s = data["study"]
    unknown = sorted(set(s) - set(_KEYS))
    if unknown:
        raise ValueError(f"study.{unknown[0]}: unknown key; expected one of {list(_KEYS)}")
    if s.get("kind") != KIND:
        raise ValueError(f"study.kind: expected {KIND!r}, got {s.get('kind')!r}")
    name = s.get("name")
    if not isinstance(name, str) or not name:
        raise ValueError(f"study.name: expected a non-empty string, got {name!r}")
    rung = s.get("rung", "designed")
    if rung not in {sc.key for sc in SCENARIOS}:
        raise ValueError(f"study.rung: expected a scenario key, got {rung!r}")
    unc = s.get("uncertainty")
    if unc not in UNCERTAINTIES:
        raise ValueError(f"study.uncertainty: expected one of {list(UNCERTAINTIES)}, got {unc!r}")
    known = {c.id for c in CLAIMS if c.rests_on is None and c.case != "sampling"}
    claims = s.get("claims", list(DEFAULT_CLAIMS))
    if not isinstance(claims, list) or not claims or any(c not in known for c in claims):
        raise ValueError(f"study.claims: expected a non-empty list of ids among "
                         f"{sorted(known)}, got {claims!r}")
    order = [c.id for c in CLAIMS]
    spec = MonteCarloSpec(name=name, rung=rung, uncertainty=UNCERTAINTIES[unc],
                          plants=_int(s.get("plants"), "study.plants", 1),
                          seed=_int(s.get("seed", 0), "study.seed", 0),
                          claims=tuple(sorted(set(claims), key=order.index)),
                          chunk_size=_int(s.get("chunk_size", DEFAULT_CHUNK_SIZE),
                                          "study.chunk_size", 1))
    spec.base()  # a rung with another friction fails here, before any run
    for cid in spec.claims:
        claim(cid)
    return spec


def load_montecarlo_spec(path) -> MonteCarloSpec:
    """Read and check a Monte Carlo study's TOML file (the module's format).

    Parameters
    ----------
    path : path-like

    Returns
    -------
    MonteCarloSpec

    Raises
    ------
    ValueError
        If the file is not valid UTF-8 TOML, or as :func:`montecarlo_spec_from_dict`.
    """
    import tomllib

    try:
        data = tomllib.loads(Path(path).read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ValueError(f"spec: not a valid UTF-8 TOML file: {exc}") from None
    return montecarlo_spec_from_dict(data)


