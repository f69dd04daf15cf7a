"""The reproduction's scenarios: hypotheses about the platform, stated before any verdict.

The paper leaves open what its controllers did not know. Each field of
:class:`Assumptions` is one such choice. The scenarios come in three kinds:

* the **ladder** (``LADDER``): rungs that add, one at a time, what the
  paper's controller does not know, from the conditions its law is derived
  under ("as designed") to a digital twin with the platform's sensors,
  friction, distributed link mass and parametric error;
* the **case readings** (``READINGS``): the choices each case leaves
  unstated (Case 2's disturbance and reference, Case 3's reference, Case 1's
  step), each changed alone from "as designed";
* the **sensitivity** columns (``SENSITIVITY``): other readings of the
  paper's tables, each changed alone from "as designed".

History, kept in the open: the first version of this study had one
baseline (now the column ``FIRST_BASELINE``, shown last) and one-change
alternatives around it. After its verdicts were seen, a review found that
the baseline could not have produced the paper's results at all (a
point-mass controller model on a distributed-mass arm leaves joint 1 about
54° off), so it said nothing about the paper's claims; the ladder replaced it.
The ladder's rungs were fixed before any verdict under them was computed.

A second revision, after the ladder's verdicts were seen: its base, the
printed model with the springs read as 2 N·m/rad, failed the project's own
plausibility check (the springs wind up 6.2 rad, almost a full turn, to hold
the arm against gravity, where the check allows half a turn). The base is now chosen by a procedure stated first
(:data:`BASE_CANDIDATES`): the candidates in the order of how much of the
paper's text they contradict, the first that passes every plausibility
criterion. Read per degree, like Table 2's PID gains, the springs hold the arm
with 0.11 rad of wind-up, and nothing printed is contradicted; the horizontal
plane, which had already been seen to reproduce C2-ISTSMC, contradicts the
printed G(q) and comes last. The old base stays as the column
``spring-radian``, greyed with what it fails, and its ladder's verdicts are
kept in ``book/data``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from flexexo.control import ISTSMC, PID, STSMC
from flexexo.reproduction._keyed import lookup
from flexexo.control.differentiators import FilteredDifference, LevantDifferentiator
from flexexo.paper import TABLE1, TABLE2, surface_gains
from flexexo.model.params import Params
from flexexo.sim.references import Constant, Reference, Sine, Step
from flexexo.sim.sample_graph import INTEGRATORS
from flexexo.control.sensors import Sensor
from flexexo.sim.disturbances import Friction
from flexexo.sim.closed_loop import rest_state

__all__ = ["Assumptions", "Scenario", "LADDER", "READINGS", "SENSITIVITY", "FIRST_BASELINE",
           "SCENARIOS", "AS_DESIGNED", "GAIN_CONTROLLERS", "AS_PRINTED", "BASE_CANDIDATES", "SENSING_AS_REVISED",
           "FRICTION_AS_REVISED", "scenario", "sine_reference", "step_reference",
           "JOINT_COUNTS", "MOTOR_COUNTS", "TORQUE_LIMIT", "PLATFORM_FRICTION",
           "PARAMETRIC_ERROR", "RATE_CANDIDATES", "SENSING_RATE", "N_SEEDS", "START_TOLERANCE"]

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
#: How far from the reference's start each joint of a stochastic scenario starts [rad]:
#: uniform in ±1°, drawn from the seed. The arm is set at its start pose (0° in Case 4,
#: "the initial angle of the two joints before the start of the experiment was 0 degrees")
#: by hand or by a motion that settles within about a degree, as repeated runs on a
#: platform would; with the encoders' random zero, a seed varies both.
START_TOLERANCE = math.radians(1.0)

_ENCODERS = (JOINT_COUNTS, JOINT_COUNTS, MOTOR_COUNTS, MOTOR_COUNTS)

#: Rate estimators a real implementation of the paper's controller could use
#: on its encoders. Levant's differentiators take the published gains with
#: L, per channel (q1, q2, θ1, θ2), twice the largest ``|f''|`` (order 1) or
#: ``|f'''|`` (order 2) of the "as designed" Case 4 ISTSMC run (checked by a
#: test). The sensing rung uses :data:`SENSING_RATE`, the candidate whose
#: largest per-channel RMS rate error on that run's own angles, sampled and
#: quantized by the platform's encoders, is smallest (computed in the
#: assumptions chapter and checked by a test): a criterion that looks at the
#: estimator alone, not at any verdict.
RATE_CANDIDATES = {
    "backward difference": FilteredDifference(Tf=0.0),
    "filtered difference (Tf = Ts)": FilteredDifference(Tf=0.01),
    "filtered difference (Tf = 2 Ts)": FilteredDifference(Tf=0.02),
    "Levant, order 1": LevantDifferentiator(order=1, L=(0.8, 1.0, 0.85, 1.05)),
    "Levant, order 2": LevantDifferentiator(order=2, L=(4.0, 5.1, 29.0, 8.6)),
}
#: The key of :data:`RATE_CANDIDATES` that the sensing rung uses.
SENSING_RATE = "Levant, order 2"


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

    def stsmc(self) -> STSMC:
        """Table 2's STSMC under these assumptions.

        Returns
        -------
        STSMC
            :meth:`flexexo.control.supertwisting.STSMC.paper` on :meth:`model`, with
            sample time ``Ts`` [s], the ``surface`` reading of the surface
            gains (or ``surface_pole``'s) and ``discretization``, then the gains of ``gains``.
        """
        return self._tuned(self._pole(STSMC.paper(self.model(), Ts=self.Ts, surface=self.surface,
                                                  discretization=self.discretization)), "stsmc")

    def istsmc(self, lam: float | None = None) -> ISTSMC:
        """Table 2's ISTSMC under these assumptions.

        Parameters
        ----------
        lam : float, optional
            λ in [−1/2, 0); if None, that of ``gains`` or else Table 2's −0.3
            (Case 3 varies it).

        Returns
        -------
        ISTSMC
            :meth:`flexexo.control.supertwisting.ISTSMC.paper` on :meth:`model`, with
            sample time ``Ts`` [s], the ``surface`` reading of the surface
            gains (or ``surface_pole``'s) and ``discretization``, then the gains of ``gains``.
        """
        return self._tuned(self._pole(ISTSMC.paper(self.model(), Ts=self.Ts, lam=lam,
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


@dataclass(frozen=True)
class Scenario:
    """A column of the verdict matrix.

    Attributes
    ----------
    key : str
        Short identifier (file names, JSON).
    label : str
        Column heading.
    kind : {"rung", "reading", "sensitivity", "history"}
    assumptions : Assumptions
    change : str
        What this column changes from the one it builds on.
    reason : str
        Why it is a plausible reading of the paper or the platform.
    base : str or None
        Key of the column it changes; None for the first rung.
    """

    key: str
    label: str
    kind: str
    assumptions: Assumptions
    change: str
    reason: str
    base: str | None = None


#: The literal reading of Table 1 with the printed model: the springs at 2 N·m/rad in a
#: vertical plane. It fails the plausibility check (the springs wind up 6.2 rad, almost a
#: full turn, just to hold the arm, where the check allows half a turn), so it is not the
#: ladder's base; it stays as a column.
AS_PRINTED = Assumptions()

#: The candidates for the ladder's base, in the order of how much of the paper's text each
#: contradicts. Their order and what each contradicts were fixed before the base was
#: chosen, but not before every verdict under them had been seen: the first was the old
#: base, and the third had been seen to reproduce C2-ISTSMC. The order is the text's. The
#: base is the first that passes every plausibility criterion
#: (:func:`flexexo.reproduction.plausibility.plausibility`); a test checks that each candidate before it
#: fails one. ``(key, assumptions, what it contradicts)``.
BASE_CANDIDATES = (
    ("as printed", AS_PRINTED,
     "nothing printed: Table 1's '2 N.m' read as 2 N·m/rad, the printed G(q) with g"),
    ("spring per degree", AS_PRINTED.replace(spring="per_degree"),
     "nothing printed: Table 1's '2 N.m' names no angle, read per degree as the reproduction "
     "reads Table 2's PID gains, which also name none"),
    ("horizontal plane", AS_PRINTED.replace(plane="horizontal"),
     "the printed G(q), which has g and cos q1: gravity acts in the plane of motion"),
)

#: The first rung: the conditions the control law is derived under, on the first
#: candidate of :data:`BASE_CANDIDATES` that passes the plausibility check.
AS_DESIGNED = BASE_CANDIDATES[1][1]

_SENSING = AS_DESIGNED.replace(
    sensor=Sensor(counts_per_rev=_ENCODERS, velocity=RATE_CANDIDATES[SENSING_RATE],
                  zero_offset=True),
    tau_max=TORQUE_LIMIT, start_tolerance=START_TOLERANCE)
_FRICTION = _SENSING.replace(friction=PLATFORM_FRICTION)
_DISTRIBUTED = _FRICTION.replace(plant_links="rigid_body")
_PARAMETRIC = _DISTRIBUTED.replace(plant_factors=PARAMETRIC_ERROR)

#: The sensing and friction rungs as they were when the integration with friction was
#: revised (the springs per radian, rates by the filtered difference with Tf = 2 Ts, every run
#: at its start): the benchmark and the tests of that revision, and of the exported C's
#: replay through Case 2's fault, run on them, where the sliding-mode loops stay finite; on the
#: ladder's present base the same rungs diverge within seconds.
SENSING_AS_REVISED = AS_PRINTED.replace(
    sensor=Sensor(counts_per_rev=_ENCODERS, velocity=RATE_CANDIDATES["filtered difference (Tf = 2 Ts)"],
                  zero_offset=True),
    tau_max=TORQUE_LIMIT)
#: :data:`SENSING_AS_REVISED` with the platform's motor friction: the friction rung on which the
#: integration with friction was revised (``benchmarks/bench_friction.py``).
FRICTION_AS_REVISED = SENSING_AS_REVISED.replace(friction=PLATFORM_FRICTION)

#: The first study's baseline, exactly as it was run, except that its Case 1
#: step is now applied (the first version started every run on its target).
FIRST_BASELINE_ASSUMPTIONS = Assumptions(
    plant_links="rigid_body", model_links="point_mass", friction=PLATFORM_FRICTION,
    sensor=Sensor(counts_per_rev=_ENCODERS, velocity="difference"))

#: The ladder's rungs, in order.
LADDER = (
    Scenario("designed", "as designed", "rung", AS_DESIGNED,
             "the printed point-mass model as plant and as controller model, its springs at "
             "2 N·m per degree (114.6 N·m/rad); exact angles and rates; no friction; no torque "
             "limit",
             "the conditions Eqs. (4)–(9) are derived under, on the first reading of Table 1 "
             "that describes a plausible platform (see BASE_CANDIDATES): Table 1 prints the "
             "spring rate as '2 N.m', a unit without an angle, and read per radian the springs "
             "wind up almost a full turn to hold the arm; a claim that fails here fails with the "
             "reproduction's surface (triple pole at −c1^(1/3)), its |s|^½ for Eq. (8) and "
             "explicit Euler sampling, each named in its own column"),
    Scenario("sensing", "+ sensing", "rung", _SENSING,
             f"the platform's quadrature encoders ({JOINT_COUNTS:.0f} counts per joint revolution, "
             f"{MOTOR_COUNTS:.0f} per motor-side revolution), each zeroed at a random fraction "
             f"of a count; rates by {SENSING_RATE}; drive limit {TORQUE_LIMIT:g} N·m; each run "
             f"starts within ±{math.degrees(START_TOLERANCE):g}° of its start pose",
             "Section 4: 'Each motor has a quadrature encoder on the bottom and joint side'; "
             "no tachometer is named, so rates must be estimated; the random zero and start "
             "make seeds differ as runs on a real platform would", "designed"),
    Scenario("friction", "+ friction", "rung", _FRICTION,
             "Coulomb, Stribeck and viscous motor friction unknown to the controllers",
             "the abstract names nonlinear friction as the problem the controller addresses",
             "sensing"),
    Scenario("distributed", "+ distributed mass", "rung", _DISTRIBUTED,
             "the simulated links carry Table 1's inertias (centre of mass at mid-link); "
             "the controllers keep the printed point-mass model",
             "Table 1 lists link inertias that the printed M(q), G(q) ignore", "friction"),
    Scenario("parametric", "+ parametric error", "rung", _PARAMETRIC,
             "plant masses +10 %, spring rates −10 % against Table 1",
             "a strapped-in limb adds mass; a torsion spring's rate has a tolerance of about ±10 %",
             "distributed"),
)

#: The case readings, each one change from "as designed".
READINGS = (
    Scenario("c1-step10", "Case 1: 10° step", "reading", AS_DESIGNED.replace(step_deg=10.0),
             "Case 1's step is 10° instead of 20°",
             "the paper does not give the step's height; 20° is Case 4's joint-2 amplitude, "
             "10° a smaller step of the same kind", "designed"),
    Scenario("c1-smooth", "Case 1: smoothed step", "reading", AS_DESIGNED.replace(step_rise=0.2),
             "Case 1's step rises over 0.2 s (a degree-9 polynomial) instead of at once",
             "a sliding-mode law needs q_r⁽⁴⁾; an ideal step has none, so an implementation "
             "may have smoothed it", "designed"),
    Scenario("c2-additive", "Case 2: additive step", "reading",
             AS_DESIGNED.replace(case2_disturbance="additive"),
             "the disturbance is an additive motor-2 torque step of half the torque commanded "
             "at 5.9 s, instead of a 1.5 gain on the delivered torque",
             "'the torque output is suddenly increased by 50 %' reads either way", "designed"),
    Scenario("c2-step", "Case 2: step reference", "reading",
             AS_DESIGNED.replace(case2_reference="step"),
             "Case 2 runs on Case 1's step instead of Case 4's sines",
             "Figure 3's reference is not described in the text", "designed"),
    Scenario("c3-step", "Case 3: step reference", "reading",
             AS_DESIGNED.replace(case3_reference="step"),
             "Case 3 runs on Case 1's step instead of Case 4's sines",
             "Figure 5's reference is not described in the text", "designed"),
)

#: Other readings of the paper's tables, each one change from "as designed".
SENSITIVITY = (
    Scenario("spring-radian", "spring 2 N·m/rad", "sensitivity", AS_PRINTED,
             "Table 1's spring rate read as 2 N·m/rad instead of 2 N·m per degree",
             "the literal reading, and the ladder's base until it was found to fail the "
             "plausibility check: the springs wind up almost a full turn to hold the arm", "designed"),
    Scenario("horizontal", "horizontal plane", "sensitivity", AS_DESIGNED.replace(plane="horizontal"),
             "g = 0: the arm moves in a horizontal plane",
             "the third candidate for the base (it contradicts the printed G(q)); with the "
             "springs per radian it was the only reading whose springs hold the arm", "designed"),
    Scenario("pid-radian", "PID gains per radian", "sensitivity",
             AS_DESIGNED.replace(pid_units="radian"),
             "Table 2's PID gains read per radian instead of per degree",
             "Table 2 gives no units", "designed"),
    Scenario("literal-surface", "literal surface", "sensitivity",
             AS_DESIGNED.replace(surface="literal"),
             "c1 = 50, c2 = c3 = 1 as printed",
             "Table 2 as printed (an unstable surface, see the errata)", "designed"),
    Scenario("fast-surface", "faster surface", "sensitivity",
             AS_DESIGNED.replace(surface="fast_triple_pole"),
             "the surface's triple pole at −21 rad/s instead of −c1^(1/3) = −3.7 rad/s: the surface "
             "alone brings an error within 5 % in the paper's 0.3 s",
             "an attribution, not a reading of Table 2: whether the tracking times are set by "
             "the surface the reproduction had to choose, or by the reaching law", "designed"),
    Scenario("band2", "2 % tracking band", "sensitivity", AS_DESIGNED.replace(track_band=0.02),
             "'tracks' read as within 2 % instead of 5 % of the amplitude",
             "the paper does not define when a signal is tracked", "designed"),
    Scenario("implicit", "implicit discretization", "sensitivity",
             AS_DESIGNED.replace(discretization="implicit"),
             "both sliding-mode controllers sample their law implicitly (the implicit "
             "super-twisting discretization of Brogliato, Polyakov and Efimov for STSMC, "
             "implicit Euler of Eq. (9) for ISTSMC) instead of by explicit Euler, each read as "
             "a nominal prediction: the law is evaluated at the next s that the controllers' "
             "model predicts without perturbation",
             "the paper does not say how its laws were discretized beyond Ts; explicit Euler "
             "chatters at the sampling period, implicit laws do not. Hypothesis, stated before "
             "this column's verdicts were computed: the claims that compare chattering or "
             "sampling (C4-vibration, S-sampling, C3-chatter) and the small error differences "
             "between the two laws (C4-smaller-error, C4-reversal) measure explicit Euler's "
             "discretization, and move towards inconclusive or not reproduced here; the PID "
             "rows, Case 1 and the tracking, torque and reversal-position rows of Case 4 stay; "
             "in Case 2 the fault is a persistent perturbation φ, of which the implicit law "
             "keeps Ts·φ on the surface, so recovery is slower and its rows stay not reproduced",
             "designed"),
)

#: The first study's baseline, kept as the last column.
FIRST_BASELINE = Scenario(
    "first-baseline", "first baseline (superseded)", "history", FIRST_BASELINE_ASSUMPTIONS,
    "distributed-mass arm, point-mass controllers, encoders with backward differences, "
    "friction, no torque limit",
    "the first study's single baseline, replaced after review because it could not have "
    "produced the paper's results; kept to show its verdicts", None)

#: Every column of the verdict matrix, in order.
SCENARIOS = LADDER + READINGS + SENSITIVITY + (FIRST_BASELINE,)


def scenario(key: str) -> Scenario:
    """The scenario with this key.

    Parameters
    ----------
    key : str
        A key of one of :data:`SCENARIOS` (``Scenario.key``).

    Returns
    -------
    Scenario

    Raises
    ------
    ValueError
        If no scenario has this key.
    """
    return lookup(SCENARIOS, "key", key, "key")


def sine_reference() -> Reference:
    """Case 4: q_r1 = −15·sin(0.5 t)°, q_r2 = 20·sin(0.5 t)°.

    Returns
    -------
    Reference
        Two :class:`~flexexo.sim.references.Sine` signals, amplitudes in rad,
        ω = 0.5 rad/s, no phase or offset.
    """
    return Reference(Sine(math.radians(-15.0), 0.5), Sine(math.radians(20.0), 0.5))


def step_reference(a: Assumptions) -> Reference:
    """Case 1: joint 2 steps by ``a.step_deg`` at t = 0 (from rest at 0); joint 1 holds 0.

    Parameters
    ----------
    a : Assumptions
        Gives the step's height ``step_deg`` [deg] and rise time
        ``step_rise`` [s] (0: an ideal step).

    Returns
    -------
    Reference
        A :class:`~flexexo.sim.references.Constant` 0 on joint 1 and a
        :class:`~flexexo.sim.references.Step` of ``radians(a.step_deg)`` at
        t0 = 0 on joint 2.
    """
    return Reference(Constant(0.0), Step(math.radians(a.step_deg), t0=0.0, rise=a.step_rise))
