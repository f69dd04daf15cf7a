"""The platform's continuous unknowns: the axes of the verdict maps.

The paper leaves open how stiff the springs are, in which plane the arm moves, how fast the
sliding surface is, how fine the encoders are, how much friction the motors have, how wrong
the controllers' model is and how long the sample time may be. Each is one :class:`Unknown`
of :data:`UNKNOWNS`: how a value of it is set on a scenario's
:class:`~flexexo.reproduction.assumptions.Assumptions` (:meth:`Unknown.apply`), where a scenario
lies along it (:meth:`Unknown.coordinate`), and where the paper states it (``Unknown.paper``).

A scenario of the verdict matrix lies in a map's plane when its assumptions equal the map's
base once the fields of the map's two unknowns are set back to the base's
(:func:`in_plane`): its verdicts are a point of the map.

Examples
--------
>>> from flexexo.reproduction.scenarios import AS_DESIGNED, AS_PRINTED
>>> u = UNKNOWNS["spring_rate"]
>>> round(u.coordinate(AS_DESIGNED, AS_DESIGNED), 2), u.coordinate(AS_PRINTED, AS_DESIGNED)
(114.59, 2.0)
>>> u.apply(AS_DESIGNED, 10.0).plant().K2
10.0
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from flexexo.model.params import STANDARD_GRAVITY
from flexexo.paper import TABLE1, surface_gains
from flexexo.reproduction.assumptions import JOINT_COUNTS, MOTOR_COUNTS, Assumptions

__all__ = ["Unknown", "UNKNOWNS", "in_plane", "noun", "MASS_PARAMETER", "MOTOR_PER_JOINT_COUNT"]

#: The plant parameter whose error the controllers do not know: the forearm's mass m2
#: (Table 1: 1.1 kg), where a strapped-in limb or a payload adds mass.
MASS_PARAMETER = "m2"
#: Motor-side encoder counts per joint-side count on the platform
#: (:data:`~flexexo.reproduction.assumptions.MOTOR_COUNTS` over
#: :data:`~flexexo.reproduction.assumptions.JOINT_COUNTS`): the encoder axis keeps this ratio.
MOTOR_PER_JOINT_COUNT = MOTOR_COUNTS / JOINT_COUNTS


def _triple_pole(c) -> float | None:
    """``a`` if the surface gains are ``(a³, 3a², 3a)``, else None."""
    a = float(c[2]) / 3.0
    if a > 0 and math.isclose(c[0], a**3, rel_tol=1e-9) and math.isclose(c[1], 3 * a * a, rel_tol=1e-9):
        return a
    return None


def _spring(a: Assumptions, v: float) -> Assumptions:
    return a.replace(spring_rate=float(v))


def _spring_at(a: Assumptions, base: Assumptions):
    m = a.model()
    return float(m.K1) if m.K1 == m.K2 else None


def _gravity(a: Assumptions, v: float) -> Assumptions:
    if a.plane != "vertical":
        raise ValueError(f"gravity_factor: expected a base in the vertical plane (the factor "
                         f"scales its g), got plane={a.plane!r}")
    return a.replace(gravity_factor=float(v))


def _gravity_at(a: Assumptions, base: Assumptions):
    return float(a.model().g) / STANDARD_GRAVITY


def _pole(a: Assumptions, v: float) -> Assumptions:
    return a.replace(surface_pole=float(v))


def _pole_at(a: Assumptions, base: Assumptions):
    if a.surface_pole is not None:
        return float(a.surface_pole)
    return _triple_pole(surface_gains(a.surface))


def _friction(a: Assumptions, v: float) -> Assumptions:
    if a.friction is None:
        raise ValueError("friction_factor: expected a base with motor friction to scale, got "
                         "friction=None")
    return a.replace(friction_factor=float(v))


def _friction_at(a: Assumptions, base: Assumptions):
    if a.friction is None:
        return 0.0
    return float(a.friction_factor) if a.friction == base.friction else None


def _mass(a: Assumptions, v: float) -> Assumptions:
    others = [k for k, _ in a.plant_factors if k != MASS_PARAMETER]
    if others:
        raise ValueError(f"mass_error: expected a base whose plant errs in no other parameter, "
                         f"got plant_factors={a.plant_factors!r}")
    if not v > -100.0:
        raise ValueError(f"mass_error: expected an error above -100 % (a positive mass), got {v!r}")
    return a.replace(plant_factors=((MASS_PARAMETER, 1.0 + float(v) / 100.0),))


def _mass_at(a: Assumptions, base: Assumptions):
    factors = dict(a.plant_factors)
    if set(factors) - {MASS_PARAMETER}:
        return None
    return 100.0 * (float(factors.get(MASS_PARAMETER, 1.0)) - 1.0)


def _Ts(a: Assumptions, v: float) -> Assumptions:
    return a.replace(Ts=float(v))


def _Ts_at(a: Assumptions, base: Assumptions):
    return float(a.Ts)


def _counts(a: Assumptions, v: float) -> Assumptions:
    if a.sensor.counts_per_rev is None:
        raise ValueError("encoder_counts: expected a base whose sensor has encoders "
                         "(counts_per_rev), got exact angles")
    n = float(max(1, round(v)))
    m = float(max(1, round(n * MOTOR_PER_JOINT_COUNT)))
    return a.replace(sensor=dataclasses.replace(a.sensor, counts_per_rev=(n, n, m, m)))


def _counts_at(a: Assumptions, base: Assumptions):
    c = a.sensor.counts_per_rev
    return None if c is None else float(c[0])


@dataclass(frozen=True)
class Unknown:
    """One continuous unknown of the platform: an axis of a verdict map.

    Attributes
    ----------
    name : str
        Its key in :data:`UNKNOWNS` and in a map's spec.
    label : str
        Axis label, with the unit.
    unit : str
    fields : tuple of str
        The :class:`~flexexo.reproduction.assumptions.Assumptions` fields it sets or reads.
    what : str
        What it stands for, in a sentence.
    scale : {"linear", "log", "symlog"}
        How its axis is drawn: ``"symlog"`` is logarithmic on both sides of 0 and linear
        within ±:attr:`linthresh` (for an unknown whose 0 is the paper's reading and whose
        effects start at small values).
    paper : tuple of (float, str)
        The values the paper states or the reproduction reads from it, each with where.
    setter : callable
        ``setter(a, value) -> Assumptions``, what :meth:`apply` calls.
    reader : callable
        ``reader(a, base) -> float or None``, what :meth:`coordinate` calls.
    linthresh : float or None
        The linear range of a ``"symlog"`` axis, in ``unit``.
    """

    name: str
    label: str
    unit: str
    fields: tuple
    what: str
    scale: str
    paper: tuple
    setter: object = dataclasses.field(repr=False, compare=False, default=None)
    reader: object = dataclasses.field(repr=False, compare=False, default=None)
    linthresh: float | None = None

    def apply(self, a: Assumptions, value: float) -> Assumptions:
        """``a`` with this unknown at ``value``.

        Parameters
        ----------
        a : Assumptions
            The map's base.
        value : float
            In ``unit``.

        Returns
        -------
        Assumptions

        Raises
        ------
        ValueError
            If ``a`` cannot carry this unknown (e.g. a friction factor without friction)
            or the value is out of the field's range.
        """
        return self.setter(a, value)

    def coordinate(self, a: Assumptions, base: Assumptions) -> float | None:
        """Where the scenario ``a`` lies along this unknown, for a map on ``base``.

        Parameters
        ----------
        a : Assumptions
            A scenario's assumptions.
        base : Assumptions
            The map's base (the friction axis compares friction laws with it).

        Returns
        -------
        float or None
            In ``unit``; None if ``a`` lies off this axis (a surface that is not a
            triple pole, a friction law not the base's, exact angles on the encoder axis).
        """
        return self.reader(a, base)


_DEG = 180.0 / math.pi
#: The continuous unknowns, by name.
UNKNOWNS = {u.name: u for u in (
    Unknown("spring_rate", "spring rate K1 = K2 [N·m/rad]", "N·m/rad", ("spring", "spring_rate"),
            "both torsion springs' rate, for the arm and the controllers' model alike: Table 1 "
            "prints '2 N.m', with no angle", "log",
            ((TABLE1["spring_rate"], "Table 1's 2 N.m read per radian"),
             (TABLE1["spring_rate"] * _DEG, "Table 1's 2 N.m read per degree")),
            _spring, _spring_at),
    Unknown("gravity_factor", "gravity in the plane of motion, sin(tilt)", "", ("plane", "gravity_factor"),
            "the sine of the plane of motion's tilt from the horizontal: g·sin(tilt) acts in the "
            "plane, for the arm and the model alike", "linear",
            ((1.0, "the printed G(q), with g: a vertical plane"),), _gravity, _gravity_at),
    Unknown("surface_pole", "surface triple pole a [rad/s]", "rad/s", ("surface", "surface_pole"),
            "the sliding surface's triple pole, (c1, c2, c3) = (a³, 3a², 3a) for both laws", "log",
            ((_triple_pole(surface_gains("triple_pole")), "Table 2's c1 = 50 as a triple pole"),),
            _pole, _pole_at),
    Unknown("friction_factor", "motor friction / the platform's assumed", "",
            ("friction", "friction_factor"),
            "the motors' Coulomb, static and viscous friction, unknown to the controllers, as a "
            "multiple of the reproduction's assumed platform friction", "symlog",
            ((0.0, "no friction: the conditions Eqs. (4)-(9) are derived under"),), _friction,
            _friction_at, 1e-3),
    Unknown("mass_error", f"error of the arm's {MASS_PARAMETER} against the model [%]", "%",
            ("plant_factors",),
            f"how much heavier the arm's forearm mass {MASS_PARAMETER} is than the controllers' "
            "model's (Table 1's 1.1 kg), in per cent: a limb or a payload the model does not "
            "know", "symlog", ((0.0, f"Table 1's {MASS_PARAMETER}, the model exact"),), _mass,
            _mass_at, 0.01),
    Unknown("Ts", "sample time Ts [s]", "s", ("Ts",),
            "the controllers' sample time, for every controller", "log",
            ((TABLE1["Ts"], "Table 1's sampling time"),), _Ts, _Ts_at),
    Unknown("encoder_counts", "joint encoder counts per revolution", "counts/rev", ("sensor",),
            "counts per revolution of both joint encoders; the motor-side encoders keep the "
            f"platform's {MOTOR_PER_JOINT_COUNT:.3g} counts per joint count", "log",
            ((JOINT_COUNTS, "the reproduction's platform encoder (the paper names none)"),),
            _counts, _counts_at),
)}


def in_plane(a: Assumptions, base: Assumptions, x: Unknown, y: Unknown):
    """Where ``a`` lies on the map of ``x`` and ``y`` around ``base``, if it lies on it.

    Parameters
    ----------
    a : Assumptions
        A scenario's assumptions.
    base : Assumptions
        The map's base.
    x, y : Unknown
        The map's two unknowns.

    Returns
    -------
    (float, float) or None
        ``(x, y)`` coordinates if ``a`` equals ``base`` once the fields of ``x`` and ``y``
        are set back to the base's, and both coordinates exist; else None.
    """
    cx, cy = x.coordinate(a, base), y.coordinate(a, base)
    if cx is None or cy is None:
        return None
    reset = a.replace(**{f: getattr(base, f) for f in x.fields + y.fields})
    return (cx, cy) if reset == base else None


def noun(name: str) -> str:
    """What an unknown is called in prose: its label without the unit.

    Parameters
    ----------
    name : str
        A key of :data:`UNKNOWNS`.

    Returns
    -------
    str

    Raises
    ------
    KeyError
        If ``name`` is not an unknown.

    Examples
    --------
    >>> noun("spring_rate")
    'spring rate K1 = K2'
    """
    import re

    return re.sub(r"\s*\[[^\]]*\]$", "", UNKNOWNS[name].label)
