"""Physical parameters of the two-link flexible-joint arm.

The paper's Table 1 gives masses, lengths, motor inertias, link inertias, one
spring rate and the sampling time. Everything else the model needs is an
assumption; each is written down in :meth:`Params.paper` with its reason.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from flexexo import _validation as v

#: Order of the fields in the parameter vector ``p`` taken by every generated function.
PARAM_NAMES = ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "g",
               "J1", "J2", "B1", "B2", "K1", "K2")

_POSITIVE = ("m1", "m2", "l1", "l2", "lc1", "lc2", "J1", "J2", "K1", "K2")
_NONNEGATIVE = ("I1", "I2", "g", "B1", "B2")

#: Table 1 of the paper, in SI units, as printed.
TABLE1 = {
    "spring_rate": 2.0,          # printed as "2 N.m"; read as N·m/rad (see Params.paper)
    "J1": 1.42e-2, "J2": 1.08e-2,
    "m1": 1.8, "m2": 1.1,
    "l1": 0.35, "l2": 0.23,
    "I1_table": 0.11, "I2_table": 0.016,
    "Ts": 0.01,
}

#: Assumed viscous damping of each geared motor [N·m·s/rad]; not in the paper.
MOTOR_DAMPING = 0.01

#: Standard gravity [m/s²].
STANDARD_GRAVITY = 9.81


#: Each field of :class:`Params`: (unit, what it is, where its value in :meth:`Params.paper`
#: comes from).
PARAM_INFO = {
    "m1": ("kg", "mass of link 1", "Table 1"),
    "m2": ("kg", "mass of link 2", "Table 1"),
    "l1": ("m", "length of link 1", "Table 1"),
    "l2": ("m", "length of link 2", "Table 1"),
    "lc1": ("m", "joint 1 to link 1's centre of mass",
            "the printed point-mass model: l1 (rigid_body: l1/2, assumed)"),
    "lc2": ("m", "joint 2 to link 2's centre of mass",
            "the printed point-mass model: l2 (rigid_body: l2/2, assumed)"),
    "I1": ("kg·m²", "link 1's inertia about its centre of mass",
           "the printed point-mass model: 0 (rigid_body: from Table 1's joint inertia)"),
    "I2": ("kg·m²", "link 2's inertia about its centre of mass",
           "the printed point-mass model: 0 (rigid_body: from Table 1's joint inertia)"),
    "g": ("m/s²", "gravity in the plane of motion",
          "the printed G(q): a vertical plane, standard gravity (horizontal: 0)"),
    "J1": ("kg·m²", "motor 1's inertia, reflected through its reducer", "Table 1"),
    "J2": ("kg·m²", "motor 2's inertia, reflected through its reducer", "Table 1"),
    "B1": ("N·m·s/rad", "motor 1's viscous damping", "assumed, not in the paper (MOTOR_DAMPING)"),
    "B2": ("N·m·s/rad", "motor 2's viscous damping", "assumed, not in the paper (MOTOR_DAMPING)"),
    "K1": ("N·m/rad", "spring 1's stiffness",
           "Table 1's '2 N.m', read per radian or per degree (spring=)"),
    "K2": ("N·m/rad", "spring 2's stiffness",
           "Table 1's '2 N.m', read per radian or per degree (spring=)"),
}


@dataclass(frozen=True)
class Params:
    """Parameters of the flexible two-link arm, Eq. (3) of the paper.

    Link ``i`` has its centre of mass at ``lci`` from its joint and an
    inertia ``Ii`` about that centre. The paper's point-mass model is the
    special case ``lci = li``, ``Ii = 0``.

    Parameters
    ----------
    m1, m2 : float
        Link masses [kg].
    l1, l2 : float
        Link lengths, joint to joint [m].
    lc1, lc2 : float
        Distance from each joint to its link's centre of mass [m].
    I1, I2 : float
        Link inertia about its own centre of mass [kg·m²].
    g : float
        Gravitational acceleration acting in the plane of motion [m/s²];
        0 for an arm moving in a horizontal plane.
    J1, J2 : float
        Motor-side inertia, reflected through the reducer [kg·m²].
    B1, B2 : float
        Motor-side viscous damping [N·m·s/rad].
    K1, K2 : float
        Torsion-spring stiffness of each joint [N·m/rad].

    Raises
    ------
    ValueError
        If a mass, length, motor inertia or stiffness is not positive, a
        link inertia, damping or gravity is negative, a value is non-finite,
        or a centre of mass lies beyond the end of its link (``lci > li``;
        ``lci = li`` is the point-mass case).

    Examples
    --------
    >>> p = Params.paper()
    >>> p.K1, p.J2
    (2.0, 0.0108)
    >>> p.replace(g=0.0).g
    0.0
    """

    m1: float
    m2: float
    l1: float
    l2: float
    lc1: float
    lc2: float
    I1: float
    I2: float
    g: float
    J1: float
    J2: float
    B1: float
    B2: float
    K1: float
    K2: float

    def __post_init__(self):
        for name in _POSITIVE:
            object.__setattr__(self, name, v.positive(getattr(self, name), f"Params.{name}"))
        for name in _NONNEGATIVE:
            object.__setattr__(self, name, v.nonnegative(getattr(self, name), f"Params.{name}"))
        for lc, length in (("lc1", "l1"), ("lc2", "l2")):
            if getattr(self, lc) > getattr(self, length):
                raise ValueError(f"Params.{lc}: expected a distance at most Params.{length} = "
                                 f"{getattr(self, length)!r} (the centre of mass lies on its "
                                 f"link), got {getattr(self, lc)!r}")

    @classmethod
    def paper(cls, links: str = "point_mass", plane: str = "vertical",
              spring: str = "per_radian") -> "Params":
        """Table 1 of the paper, completed by stated assumptions.

        Parameters
        ----------
        links : {"point_mass", "rigid_body"}
            ``"point_mass"`` is the model printed in Section 2.2: each link's
            mass sits at its distal end (``lci = li``, ``Ii = 0``), which is
            what the printed M(q) and G(q) imply. ``"rigid_body"`` uses the
            link inertias of Table 1 (0.11 and 0.016 kg·m²), read as inertias
            about the joint axis, with the centre of mass at mid-link; the
            inertia about the centre is then ``I_table - m·(l/2)²``, positive
            for both links, so the reading is consistent (values in Examples).
        plane : {"vertical", "horizontal"}
            The paper prints G(q) with ``g cos q1``, so the arm moves in a
            vertical plane with angles from the horizontal: ``g = 9.81``.
            ``"horizontal"`` sets ``g = 0``.
        spring : {"per_radian", "per_degree"}
            Table 1 prints the spring rate as "2 N.m", a unit with no angle.
            ``"per_radian"`` reads it as 2 N·m/rad; ``"per_degree"`` as
            2 N·m per degree, 2·180/π ≈ 114.6 N·m/rad, the reading of the
            missing angle unit that the reproduction also takes for Table 2's
            PID gains (:meth:`flexexo.control.pid.PID.paper`).

        Notes
        -----
        Assumptions, each with its reason:

        * Spring rate: Table 1 prints "2 N.m" once. A stiffness has units of
          N·m per angle; both joints are given the same spring, 2 N·m/rad by
          default (``spring``).
        * Motor damping: not given. ``B = 0.01`` N·m·s/rad per motor, a
          mechanical time constant J/B of about 1 s, typical of a small geared
          DC motor; the controllers know it, so its value barely matters.
        * Motor inertia: Table 1's J1, J2 are taken as already reflected to the
          joint side of the reducer (a rotor of ~1.4e-5 kg·m² behind a 30:1
          gear gives ~1.3e-2 kg·m²), so no gear ratio appears in the model.

        With gravity on, the static spring deflection that holds the arm
        horizontal is ``G1(0)/K1``: several radians at joint 1 with 2 N·m/rad,
        about 0.11 rad with 2 N·m per degree. The assumptions chapter computes
        it and discusses what follows.

        Returns
        -------
        Params
            Table 1's values with the assumptions above, in SI units.

        Raises
        ------
        ValueError
            If ``links``, ``plane`` or ``spring`` is not one of the values
            above.

        Examples
        --------
        >>> p = Params.paper(links="rigid_body")
        >>> round(p.I1, 6), round(p.I2, 6)     # inertias about the centres of mass [kg·m²]
        (0.054875, 0.001452)
        >>> round(Params.paper(spring="per_degree").K1, 2)   # [N·m/rad]
        114.59
        """
        v.choice(links, "links", {"point_mass", "rigid_body"})
        v.choice(plane, "plane", {"vertical", "horizontal"})
        v.choice(spring, "spring", {"per_radian", "per_degree"})
        rate = TABLE1["spring_rate"] * (180.0 / math.pi if spring == "per_degree" else 1.0)
        t = TABLE1
        if links == "point_mass":
            lc1, lc2, I1, I2 = t["l1"], t["l2"], 0.0, 0.0
        else:
            lc1, lc2 = t["l1"] / 2, t["l2"] / 2
            I1 = t["I1_table"] - t["m1"] * lc1**2
            I2 = t["I2_table"] - t["m2"] * lc2**2
        return cls(
            m1=t["m1"], m2=t["m2"], l1=t["l1"], l2=t["l2"],
            lc1=lc1, lc2=lc2, I1=I1, I2=I2,
            g=STANDARD_GRAVITY if plane == "vertical" else 0.0,
            J1=t["J1"], J2=t["J2"], B1=MOTOR_DAMPING, B2=MOTOR_DAMPING,
            K1=rate, K2=rate,
        )

    def replace(self, **changes) -> "Params":
        """Return a copy with some fields changed (unknown names raise).

        Parameters
        ----------
        **changes : float
            New values of fields, by name (any of :data:`PARAM_NAMES`), in the
            SI units of the class docstring.

        Returns
        -------
        Params
            A new, validated instance; ``self`` is unchanged.

        Raises
        ------
        ValueError
            If a name is not a field, or a new value fails the checks of
            :class:`Params`.

        Examples
        --------
        >>> Params.paper().replace(K1=4.0, K2=4.0).K2
        4.0
        """
        unknown = set(changes) - set(PARAM_NAMES)
        if unknown:
            raise ValueError(f"Params.replace: unknown field(s) {sorted(unknown)}; "
                             f"expected a subset of {list(PARAM_NAMES)}")
        return dataclasses.replace(self, **changes)

    def to_vector(self) -> np.ndarray:
        """The parameter vector ``p`` in the order of :data:`PARAM_NAMES`.

        Returns
        -------
        numpy.ndarray, shape (15,)
            The fields as floats, each in its SI unit.
        """
        return np.array([getattr(self, n) for n in PARAM_NAMES], dtype=float)

    @classmethod
    def from_vector(cls, p) -> "Params":
        """Inverse of :meth:`to_vector`.

        Parameters
        ----------
        p : (15,) array_like
            Parameter values in the order of :data:`PARAM_NAMES`, SI units.

        Returns
        -------
        Params

        Raises
        ------
        ValueError
            If ``p`` does not have 15 finite entries, or a value fails the
            checks of :class:`Params`.
        """
        p = v.as_vector(p, "p", len(PARAM_NAMES))
        return cls(**dict(zip(PARAM_NAMES, p.tolist())))

    def to_dict(self) -> dict:
        """Plain dictionary of the fields, for metadata files.

        Returns
        -------
        dict of str to float
            Field name to value (SI units), in the order of :data:`PARAM_NAMES`.
        """
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}  # all floats
