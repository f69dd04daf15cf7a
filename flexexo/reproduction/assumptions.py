"""One reading of what the paper leaves open (:class:`Assumptions`), and the platform it assumes.

The paper does not state everything its results depend on: how its springs' rate
is read, how its sliding surface is read, what its encoders resolve, how much
friction its drives have, and more. An :class:`Assumptions` is one complete
choice of all of them, with the plant, the controllers' model and the three
controllers it implies; the platform's constants here (its encoders, its drive's
torque limit, its friction, the parametric error of the full twin) are what the
ladder's rungs of :mod:`flexexo.reproduction.scenarios` add, one at a time.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from flexexo.control import ISTSMC, PID, STSMC
from flexexo.paper import TABLE1
from flexexo.model.params import Params
from flexexo.sim.references import Reference
from flexexo.sim.sample_graph import INTEGRATORS
from flexexo.control.sensors import Sensor
from flexexo.sim.disturbances import Friction
from flexexo.sim.closed_loop import rest_state

__all__ = ["Assumptions", "GAIN_CONTROLLERS", "JOINT_COUNTS", "MOTOR_COUNTS", "TORQUE_LIMIT",
           "PLATFORM_FRICTION", "PARAMETRIC_ERROR", "N_SEEDS"]

#: Joint-side encoder: 1024 lines in quadrature, 4096 counts per joint revolution.
JOINT_COUNTS = 4096.0
#: Motor-side encoder: 500 lines in quadrature (2000 counts per motor-shaft
#: revolution) behind an assumed 30:1 reducer, counted at the reducer output.
MOTOR_COUNTS = 2000.0 * 30.0
#: Peak torque of each drive at the reducer output [N·m]. The paper names
#: MAXON DC motors with reducers but not their types. Holding the arm
#: horizontal takes G1(0) of the printed model at joint 1, so the drive must
#: give at least that; 30 N·m is about 2.4 times it. Without a limit, runs
#: with a smoothed step command thousands of N·m, which no such drive gives.
TORQUE_LIMIT = 30.0
#: Motor-side friction unknown to the controllers: Coulomb 0.05 N·m, static
#: 0.08 N·m, Stribeck velocity 0.1 rad/s, extra viscous 0.005 N·m·s/rad at the
#: reducer output, the order of a small planetary gearhead's no-load friction
#: and a few per cent of the gravity torque on joint 2.
PLATFORM_FRICTION = Friction(Fc=0.05, Fs=0.08, vs=0.1, Fv=0.005)
#: The plant's parameters against Table 1 in the "+ parametric error" rung:
#: link masses 10 % heavier (a human limb strapped in adds mass no model of the
#: exoskeleton alone holds) and spring rates 10 % softer (the usual tolerance
#: of a torsion spring's rate), the directions that make the arm sag more
#: than the controller expects.
PARAMETRIC_ERROR = (("m1", 1.1), ("m2", 1.1), ("K1", 0.9), ("K2", 0.9))
#: Seeds per stochastic scenario (random sensors or a random start, see
#: :attr:`Assumptions.seeds`): at least 20, so that the rules' 5–95 % range rests on more
#: than its two extreme seeds.
N_SEEDS = 20
#: The settings that ``Assumptions.gains`` may replace, per controller: the gains the
#: controllers' ``.paper`` factories take from Table 2 (the PID's per joint, the surface's
#: ``c`` as its three gains).
GAIN_CONTROLLERS = {"pid": ("kp", "ki", "kd"), "stsmc": ("c", "k1", "k2"),
                    "istsmc": ("c", "k1", "k2", "lam")}


def _check_gains(gains) -> None:
    """Refuse an ``Assumptions.gains`` that is not a tuple of distinct known triples."""
    if not isinstance(gains, tuple):
        raise ValueError(f"gains: expected a tuple of (controller, setting, value), got "
                         f"{type(gains).__name__} {gains!r}")
    seen = set()
    for i, entry in enumerate(gains):
        if not (isinstance(entry, tuple) and len(entry) == 3):
            raise ValueError(f"gains[{i}]: expected a (controller, setting, value) tuple, got "
                             f"{entry!r}")
        ctrl, name, value = entry
        if ctrl not in GAIN_CONTROLLERS or name not in GAIN_CONTROLLERS[ctrl]:
            raise ValueError(f"gains[{i}]: expected a controller and setting of "
                             f"{GAIN_CONTROLLERS}, got {ctrl!r}, {name!r}")
        numbers = value if isinstance(value, tuple) else (value,)
        if not numbers or any(isinstance(x, bool) or not isinstance(x, (int, float))
                              or not math.isfinite(x) for x in numbers):
            raise ValueError(f"gains[{i}]: expected a finite number or a tuple of them for "
                             f"{ctrl}.{name}, got {value!r}")
        if (ctrl, name) in seen:
            raise ValueError(f"gains[{i}]: {ctrl}.{name} is given twice")
        seen.add((ctrl, name))


@dataclass(frozen=True)
class Assumptions:
    """One complete reading of what the paper leaves open.

    Attributes
    ----------
    plant_links : {"point_mass", "rigid_body"}
        The simulated arm. ``"point_mass"``: the model printed in Section 2.2.
        ``"rigid_body"``: Table 1 lists link inertias (0.11, 0.016 kg·m²) that
        the printed point-mass model ignores, so the real arm has distributed
        mass (see :meth:`flexexo.model.params.Params.paper`).
    model_links : {"point_mass", "rigid_body"}
        The controllers' nominal model; the printed M, C, G are point masses.
    plane : {"vertical", "horizontal"}
        The paper prints G(q) with g: vertical.
    spring : {"per_radian", "per_degree"}
        Table 1's spring rate "2 N.m" read per radian or per degree (see
        :meth:`flexexo.model.params.Params.paper`); for the plant and the
        controllers' model alike.
    plant_factors : tuple of (name, factor)
        Multiplies the plant's parameters (never the controllers' model).
    friction : Friction or None
        Motor-side friction, unknown to every controller.
    sensor : Sensor
        What the controllers measure and how they estimate rates.
    tau_max : float or None
        Drive torque limit [N·m].
    pid_units : {"degree", "radian"}
        See :meth:`flexexo.control.pid.PID.paper`.
    surface : {"triple_pole", "literal", "fast_triple_pole"}
        See :func:`flexexo.paper.surface_gains`.
    step_deg, step_rise : float
        Case 1's step on joint 2 [deg] and its rise time [s] (0: ideal).
    case2_disturbance : {"gain", "additive"}
        "The torque output is suddenly increased by 50 %" at 5.9 s: a gain of
        1.5 on the delivered motor-2 torque from then on, or an additive
        step of half the motor-2 torque commanded at 5.9 s.
    case2_reference, case3_reference : {"sine", "step"}
        The reference of Cases 2 and 3, which the paper does not state.
    track_band : float
        "Tracks the signal": the error stays within this fraction of the
        reference amplitude from then on.
    Ts : float
        Sampling time [s], Table 1.
    discretization : {"euler", "implicit", "proper"}
        How both sliding-mode controllers sample their law (see
        :mod:`flexexo.control.discretization`); ``"euler"``, the paper's explicit
        Euler, on every rung.
    start_tolerance : float
        Each joint starts at rest at the reference's start plus a uniform
        draw in ±``start_tolerance`` [rad] from the seed (0: exactly at the
        start, one seed unless the sensors are random).
    integrator : {"rk4", "rk8"} or None
        The plant's integration between samples: None (every scenario) for
        the default of the case, :data:`flexexo.sim.sample_graph.DEFAULT_INTEGRATOR`;
        ``"rk4"`` with friction reruns the 80 classical steps that were the
        default before the eighth-order steps replaced them (see the
        assumptions chapter).
    gains : tuple of (controller, setting, value)
        Settings that replace Table 2's on the controllers that :meth:`pid`,
        :meth:`stsmc` and :meth:`istsmc` build: each ``controller`` one of
        :data:`GAIN_CONTROLLERS`, each ``setting`` an argument of its
        ``replace`` (``"kp"``, ``"ki"``, ``"kd"`` per joint for the PID;
        ``"c"``, ``"k1"``, ``"k2"`` and, for ISTSMC, ``"lam"``), applied after
        the ``.paper`` factory in the units of the controller's docstring.
        Empty (every scenario of this module): Table 2's gains. Written by
        ``flexexo.studies.tuning``; Case 3's λ and the sampling sweep's
        ``Ts`` still override what they vary.
    spring_rate : float or None
        Continuous unknowns of the verdict maps (``flexexo.studies.maps``),
        this field and the three below; each default leaves every reading
        above as it is, bit for bit. ``spring_rate``: both springs' rate
        [N·m/rad] for the plant and the controllers' model alike, in place of
        the ``spring`` reading (Table 1's "2 N.m" is 2 N·m/rad per radian,
        114.6 N·m/rad per degree); None: the ``spring`` reading.
    gravity_factor : float
        sin of the plane of motion's tilt from the horizontal, in [0, 1]: the
        gravity acting in the plane is ``g·gravity_factor`` for the plant and
        the model alike (1: the vertical plane of the printed G(q); 0: as
        ``plane="horizontal"``).
    surface_pole : float or None
        The sliding surface's triple pole ``a`` [rad/s], in place of the
        ``surface`` reading: ``(c1, c2, c3) = (a³, 3a², 3a)`` for both
        sliding-mode laws (``"triple_pole"`` is a = 50^(1/3) ≈ 3.68 rad/s,
        ``"fast_triple_pole"`` a ≈ 21.0 rad/s); None: the ``surface`` reading.
    friction_factor : float
        Multiplies the Coulomb, static and viscous coefficients of
        ``friction`` (the Stribeck velocity and the smoothing stay), >= 0;
        0 is no motor friction at all (the plant then integrates as without
        friction). Needs ``friction`` unless it is 1.
    """

    plant_links: str = "point_mass"
    model_links: str = "point_mass"
    plane: str = "vertical"
    spring: str = "per_radian"
    plant_factors: tuple = ()
    friction: Friction | None = None
    sensor: Sensor = Sensor()
    tau_max: float | None = None
    pid_units: str = "degree"
    surface: str = "triple_pole"
    step_deg: float = 20.0
    step_rise: float = 0.0
    case2_disturbance: str = "gain"
    case2_reference: str = "sine"
    case3_reference: str = "sine"
    track_band: float = 0.05
    Ts: float = TABLE1["Ts"]
    discretization: str = "euler"
    integrator: str | None = None
    start_tolerance: float = 0.0
    # -- tuned gains (flexexo.studies.tuning): empty keeps Table 2's, bit for bit -------
    gains: tuple = ()
    # The verdict maps' continuous unknowns (flexexo.studies.maps), one block: each default
    # leaves every scenario above exactly as it was.
    spring_rate: float | None = None
    gravity_factor: float = 1.0
    surface_pole: float | None = None
    friction_factor: float = 1.0

    def __post_init__(self):
        for name, positive, high in (("spring_rate", True, math.inf), ("surface_pole", True, math.inf),
                                     ("gravity_factor", False, 1.0), ("friction_factor", False, math.inf)):
            val = getattr(self, name)
            if positive and val is None:
                continue  # the reading of spring or surface
            if (isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val)
                    or not (val > 0 if positive else val >= 0) or val > high):
                what = "None or a finite number > 0" if positive else f"a number in [0, {high:g}]"
                raise ValueError(f"{name}: expected {what}, got {val!r}")
        if self.friction is None and self.friction_factor != 1.0:
            raise ValueError(f"friction_factor: expected 1 when friction is None (nothing to "
                             f"scale), got {self.friction_factor!r}")
        if (isinstance(self.start_tolerance, bool) or not isinstance(self.start_tolerance, (int, float))
                or not 0.0 <= self.start_tolerance < math.pi / 2):
            raise ValueError(f"start_tolerance: expected an angle in [0, π/2) [rad], got "
                             f"{self.start_tolerance!r}")
        if self.integrator is not None and self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator: expected None or one of {list(INTEGRATORS)}, "
                             f"got {self.integrator!r}")
        _check_gains(self.gains)

    def _tuned(self, ctrl, kind: str, lam: float | None = None):
        """``ctrl`` with the settings of ``gains`` for ``kind``; an explicit ``lam`` wins."""
        changes = {k: v for c, k, v in self.gains if c == kind and not (k == "lam" and lam is not None)}
        return ctrl.replace(**changes) if changes else ctrl

    def plant(self) -> Params:
        """The simulated arm's parameters.

        Returns
        -------
        Params
            :meth:`flexexo.model.params.Params.paper` with ``plant_links``,
            ``plane`` and ``spring``, then ``spring_rate`` and ``gravity_factor``,
            each field named in ``plant_factors`` multiplied by its factor.
        """
        p = self._unknowns(Params.paper(links=self.plant_links, plane=self.plane, spring=self.spring))
        return p.replace(**{k: getattr(p, k) * f for k, f in self.plant_factors}) if self.plant_factors else p

    def _unknowns(self, p: Params) -> Params:
        """``p`` with ``spring_rate`` and ``gravity_factor``; untouched at their defaults."""
        changes = {}
        if self.spring_rate is not None:
            changes.update(K1=float(self.spring_rate), K2=float(self.spring_rate))
        if self.gravity_factor != 1.0:
            changes["g"] = p.g * self.gravity_factor
        return p.replace(**changes) if changes else p

    def model(self) -> Params:
        """The controllers' nominal model.

        Returns
        -------
        Params
            :meth:`flexexo.model.params.Params.paper` with ``model_links``,
            ``plane`` and ``spring``, then ``spring_rate`` and ``gravity_factor``;
            ``plant_factors`` never apply to it.
        """
        return self._unknowns(Params.paper(links=self.model_links, plane=self.plane,
                                           spring=self.spring))

    def pid(self) -> PID:
        """Table 2's PID under these assumptions.

        Returns
        -------
        PID
            :meth:`flexexo.control.pid.PID.paper` with sample time ``Ts``
            [s] and gains read in ``pid_units``, then those of ``gains``.
        """
        return self._tuned(PID.paper(Ts=self.Ts, units=self.pid_units), "pid")

    def stsmc(self, model: Params | None = None) -> STSMC:
        """Table 2's STSMC under these assumptions.

        Parameters
        ----------
        model : Params, optional
            The controller's nominal model; :meth:`model` by default (a study that varies
            the model passes its own).

        Returns
        -------
        STSMC
            :meth:`flexexo.control.supertwisting.STSMC.paper` on ``model``, with
            sample time ``Ts`` [s], the ``surface`` reading of the surface
            gains (or ``surface_pole``'s) and ``discretization``, then the gains of ``gains``.
        """
        model = self.model() if model is None else model
        return self._tuned(self._pole(STSMC.paper(model, Ts=self.Ts, surface=self.surface,
                                                  discretization=self.discretization)), "stsmc")

    def istsmc(self, lam: float | None = None, model: Params | None = None) -> ISTSMC:
        """Table 2's ISTSMC under these assumptions.

        Parameters
        ----------
        lam : float, optional
            λ in [−1/2, 0); if None, that of ``gains`` or else Table 2's −0.3
            (Case 3 varies it).
        model : Params, optional
            The controller's nominal model; :meth:`model` by default.

        Returns
        -------
        ISTSMC
            :meth:`flexexo.control.supertwisting.ISTSMC.paper` on ``model``, with
            sample time ``Ts`` [s], the ``surface`` reading of the surface
            gains (or ``surface_pole``'s) and ``discretization``, then the gains of ``gains``.
        """
        model = self.model() if model is None else model
        return self._tuned(self._pole(ISTSMC.paper(model, Ts=self.Ts, lam=lam,
                                                   surface=self.surface,
                                                   discretization=self.discretization)),
                           "istsmc", lam)

    def _pole(self, ctrl):
        """``ctrl`` with the surface of ``surface_pole``, or as built if it is None."""
        if self.surface_pole is None:
            return ctrl
        a = float(self.surface_pole)
        return ctrl.replace(c=(a**3, 3.0 * a**2, 3.0 * a))

    def controllers(self) -> dict:
        """The three controllers the cases compare, freshly built.

        Returns
        -------
        dict
            ``{"PID": pid(), "STSMC": stsmc(), "ISTSMC": istsmc()}``, in
            that order; new instances on every call.
        """
        return {"PID": self.pid(), "STSMC": self.stsmc(), "ISTSMC": self.istsmc()}

    @property
    def seeds(self) -> tuple:
        """Seeds to run: :data:`N_SEEDS` if the sensors or the start are random, else one."""
        return tuple(range(N_SEEDS)) if self.sensor.random or self.start_tolerance > 0 else (0,)

    def start(self, reference: Reference, seed: int = 0):
        """The initial state of a run of this seed, or None for the simulator's default.

        Parameters
        ----------
        reference : Reference
            The run's reference; the arm starts at rest near ``q_r(0⁻)``.
        seed : int

        Returns
        -------
        numpy.ndarray, shape (8,), or None
            None if ``start_tolerance`` is 0 (at rest exactly at ``q_r(0⁻)``);
            else :func:`flexexo.sim.closed_loop.rest_state` of the plant at
            ``q_r(0⁻) + δ``, δ uniform in ±``start_tolerance`` per joint from
            a generator seeded with ``(seed, 2)`` (the sensor uses ``seed``
            and ``(seed, 1)``).
        """
        if self.start_tolerance == 0:
            return None
        delta = np.random.default_rng([seed, 2]).uniform(-1.0, 1.0, 2) * self.start_tolerance
        return rest_state(reference.before(0.0)[0:2] + delta, self.plant())

    def sim_kwargs(self, seed: int = 0) -> dict:
        """Keywords of :func:`flexexo.sim.simulation.simulate` for one seed.

        Parameters
        ----------
        seed : int
            Seed of the sensor's noise and zero offsets (see :attr:`seeds`).

        Returns
        -------
        dict
            ``sensor`` (``self.sensor`` with ``seed``), ``friction`` (scaled by
            ``friction_factor``), ``tau_max`` [N·m] and ``integrator``.
        """
        return {"sensor": self.sensor.with_seed(seed), "friction": self._friction(),
                "tau_max": self.tau_max, "integrator": self.integrator}

    def _friction(self):
        """``friction`` scaled by ``friction_factor`` (None at 0); as given at 1."""
        f = self.friction
        if f is None or self.friction_factor == 1.0:
            return f
        if self.friction_factor == 0.0:
            return None
        k = float(self.friction_factor)
        return dataclasses.replace(f, Fc=f.Fc * k, Fs=f.Fs * k, Fv=f.Fv * k)

    def replace(self, **changes) -> "Assumptions":
        """A copy with some fields changed.

        Parameters
        ----------
        **changes
            New values of fields, by name (any attribute of the class
            docstring), in its units.

        Returns
        -------
        Assumptions
            A new instance; ``self`` is unchanged.

        Raises
        ------
        TypeError
            If a name is not a field.
        """
        return dataclasses.replace(self, **changes)

    def describe(self) -> dict:
        """Plain description, for metadata files.

        Returns
        -------
        dict
            ``{field name: value}`` for every field; the sensor as
            :meth:`flexexo.control.sensors.Sensor.describe` gives it, another
            dataclass value (the friction) as a dict of its fields.
        """
        out = {}
        for f in dataclasses.fields(self):
            val = getattr(self, f.name)
            if isinstance(val, Sensor):
                val = val.describe()
            elif dataclasses.is_dataclass(val):
                val = dataclasses.asdict(val)
            out[f.name] = val
        return out
