"""One controller period of the closed loop as a CasADi graph.

A digital controller runs at its sample time ``Ts`` and holds its torque
between samples (zero-order hold); between samples the plant, Eq. (3) with
optional motor friction and external torques, is integrated with ``substeps``
fixed steps per sample of classical Runge–Kutta (the default without
friction) or of Cooper and Verner's eighth-order Runge–Kutta method (the
default with friction; :data:`INTEGRATORS`, :data:`DEFAULT_INTEGRATOR`).
The controller sees only what
the sensors give: sampled encoder angles, optionally quantized and noisy, and
velocities either exact or estimated. The vectors the graph reads and writes
follow :mod:`flexexo.sim.layouts`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from flexexo import _validation as v
from flexexo.sim import layouts
from flexexo.control import Controller
from flexexo.sim.disturbances import Friction
from flexexo.model.dynamics import casadi_function
from flexexo.model.params import Params
from flexexo.control.sensors import Sensor

__all__ = ["INTEGRATORS", "DEFAULT_INTEGRATOR", "INTEGRATOR_SUBSTEPS", "DEFAULT_SUBSTEPS",
           "UNROLL_MAX", "zoh_step", "integrate_zoh"]


# --------------------------------------------------------------------------
# One sample of the loop, as a CasADi Function
# --------------------------------------------------------------------------

N_P = layouts.N_PLANT

#: The fixed-step integrators between samples, by name: ``"rk4"``, classical
#: Runge–Kutta (order 4, four evaluations of the plant per step), and ``"rk8"``,
#: Cooper and Verner's eighth-order method (eleven evaluations per step;
#: G. J. Cooper and J. H. Verner, SIAM J. Numer. Anal. 9(3), 389–405, 1972).
INTEGRATORS = ("rk4", "rk8")

#: The integrator when none is named, without and with friction. Without:
#: classical Runge–Kutta. With: Cooper and Verner's eighth order. Friction's
#: smoothed sign, ``tanh(θ̇/eps)``, has poles at ``θ̇ = ±iπ·eps/2``: while a
#: motor's rate passes through zero, the state changes on a time scale of
#: ``π·eps/(2|θ̈|)``, a few milliseconds on the book's runs, and every fixed
#: step must resolve it. That is a matter of accuracy, not of stability (the
#: friction's slope ``Fs/eps`` over the motor inertia times the step stays well
#: inside RK4's stability region), so a higher order pays and an implicit
#: friction does not: ``"rk8"`` reaches at least the accuracy of the 80
#: classical steps with 9, under a third of the plant evaluations and well
#: under half a compiled run's time (``benchmarks/bench_friction.py``). The 80
#: classical steps were the default with friction until the revision told in
#: the assumptions chapter; ``integrator="rk4"`` still runs them. The
#: eighth-order graph is too large to be flattened (:mod:`flexexo.sim.engine`):
#: single runs loop over one step, and batches run the sample in its parts
#: (:class:`SampleParts`) on the vector lanes.
DEFAULT_INTEGRATOR = {"smooth": "rk4", "friction": "rk8"}

#: Steps per sample when ``substeps`` is not given, by integrator, without and
#: with friction: enough that halving the step changes the state by less than
#: 1e-8 over a 5 s run (measured in the test suite). With friction, 9
#: eighth-order steps are also at least as accurate as the 80 classical ones.
INTEGRATOR_SUBSTEPS = {"rk4": {"smooth": 5, "friction": 80}, "rk8": {"smooth": 1, "friction": 9}}

#: Steps per sample of the default integrator (:data:`DEFAULT_INTEGRATOR`), without and with friction.
DEFAULT_SUBSTEPS = {case: INTEGRATOR_SUBSTEPS[DEFAULT_INTEGRATOR[case]][case]
                    for case in ("smooth", "friction")}


def _rk4(f, x, h, n):
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def _cooper_verner():
    """Cooper and Verner's 11-stage eighth-order tableau ``(A, b)``, rows of ``A`` below the diagonal."""
    r = math.sqrt(21.0)
    A = ((),
         (1 / 2,),
         (1 / 4, 1 / 4),
         (1 / 7, -(7 + 3 * r) / 98, (21 + 5 * r) / 49),
         ((11 + r) / 84, 0.0, (18 + 4 * r) / 63, (21 - r) / 252),
         ((5 + r) / 48, 0.0, (9 + r) / 36, (-231 + 14 * r) / 360, (63 - 7 * r) / 80),
         ((10 - r) / 42, 0.0, (-432 + 92 * r) / 315, (633 - 145 * r) / 90, (-504 + 115 * r) / 70,
          (63 - 13 * r) / 35),
         (1 / 14, 0.0, 0.0, 0.0, (14 - 3 * r) / 126, (13 - 3 * r) / 63, 1 / 9),
         (1 / 32, 0.0, 0.0, 0.0, (91 - 21 * r) / 576, 11 / 72, -(385 + 75 * r) / 1152,
          (63 + 13 * r) / 128),
         (1 / 14, 0.0, 0.0, 0.0, 1 / 9, -(733 + 147 * r) / 2205, (515 + 111 * r) / 504,
          -(51 + 11 * r) / 56, (132 + 28 * r) / 245),
         (0.0, 0.0, 0.0, 0.0, (-42 + 7 * r) / 18, (-18 + 28 * r) / 45, -(273 + 53 * r) / 72,
          (301 + 53 * r) / 72, (28 - 28 * r) / 45, (49 - 7 * r) / 18))
    b = (1 / 20, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 49 / 180, 16 / 45, 49 / 180, 1 / 20)
    return A, b


_RK8_A, _RK8_B = _cooper_verner()


def _combination(coeffs, ks):
    """``Σ c·k`` over the nonzero coefficients, in order (numpy arrays or CasADi expressions)."""
    out = None
    for c, k in zip(coeffs, ks):
        if c != 0.0:
            out = c * k if out is None else out + c * k
    return out


def _rk8(f, x, h, n):
    for _ in range(n):
        ks = [f(x)]
        for row in _RK8_A[1:]:
            ks.append(f(x + h * _combination(row, ks)))
        x = x + h * _combination(_RK8_B, ks)
    return x


#: One fixed step of each integrator, ``step(f, x, h, n)``, and its plant evaluations per step.
_STEPS = {"rk4": (_rk4, 4), "rk8": (_rk8, len(_RK8_B))}


def _integrator(integrator, with_friction: bool) -> str:
    """The integrator's name: ``integrator`` checked, or the default for the case if None."""
    if integrator is None:
        return DEFAULT_INTEGRATOR["friction" if with_friction else "smooth"]
    return v.choice(integrator, "integrator", set(INTEGRATORS))


def _substeps(substeps, with_friction: bool, integrator: str) -> int:
    """``substeps`` checked, or the default of ``integrator`` (a name) for the case if None."""
    if substeps is None:
        return INTEGRATOR_SUBSTEPS[integrator]["friction" if with_friction else "smooth"]
    if not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise ValueError(f"substeps: expected a positive integer, got {substeps!r}")
    return int(substeps)


def _quantize(a, res, xp):
    if xp is np:
        return np.where(res > 0, res * np.floor(a / np.where(res > 0, res, 1.0) + 0.5), a)
    safe = ca.if_else(res > 0, res, 1.0)
    return ca.if_else(res > 0, res * ca.floor(a / safe + 0.5), a)


#: Up to this many classical Runge–Kutta substeps (``4 * UNROLL_MAX`` plant
#: evaluations, whatever the integrator) the steps are unrolled into one
#: expression graph (fastest); beyond, one step is looped, so that generated
#: code and compile time do not grow with ``substeps``.
UNROLL_MAX = 10


def _unrolled(substeps: int, integrator: str) -> bool:
    return substeps * _STEPS[integrator][1] <= 4 * UNROLL_MAX


def _substep_function(substeps: int, with_friction: bool, unroll: int = 1,
                      integrator: str = "rk4") -> ca.Function:
    """``unroll`` steps of ``Ts / substeps`` of ``integrator`` (a name) of the plant under a held torque.

    ``step(x, tau, w, p, fric, Ts) -> x_next``: the sample time is an input, so one
    graph (and one compiled loop) serves every ``Ts``.
    """
    x, tau, w = ca.SX.sym("x", 8), ca.SX.sym("tau", 2), ca.SX.sym("w", 4)
    p, fr, Ts = ca.SX.sym("p", N_P), ca.SX.sym("fric", 10), ca.SX.sym("Ts")
    plant = casadi_function("plant_rhs")
    f = lambda xs: _rhs(plant, xs, tau, w, p, fr, with_friction)  # noqa: E731
    step = _STEPS[integrator][0]
    return ca.Function("substep", [x, tau, w, p, fr, Ts], [step(f, x, Ts / substeps, unroll)])


def _rhs(plant, xs, tau, w, p, fr, with_friction: bool):
    """The plant's right-hand side at ``xs`` under the held torque, external torques and friction."""
    if not with_friction:  # leaves exp/tanh out of the graph when there is no friction
        return plant(xs, tau, w, p)
    tf = ca.vertcat(Friction.torque(xs[6], fr[0:5], ca), Friction.torque(xs[7], fr[5:10], ca))
    return plant(xs, tau, w - ca.vertcat(0, 0, tf), p)


def _rhs_function(with_friction: bool) -> ca.Function:
    """:func:`_rhs` as a Function, ``rhs(x, tau, w, p, fric) -> xdot`` (the first blocks of
    :data:`~flexexo.sim.layouts.STEP`)."""
    x, tau, w = ca.SX.sym("x", 8), ca.SX.sym("tau", 2), ca.SX.sym("w", 4)
    p, fr = ca.SX.sym("p", N_P), ca.SX.sym("fric", 10)
    return ca.Function("rhs", [x, tau, w, p, fr],
                       [_rhs(casadi_function("plant_rhs"), x, tau, w, p, fr, with_friction)])


def _stages(substeps: int, integrator: str) -> tuple[tuple, ca.Function]:
    """One step of ``integrator`` taken apart at its evaluations of the right-hand side.

    The step's own code (:data:`_STEPS`) runs with a right-hand side that
    records where it is evaluated and answers with a fresh symbol ``k_j``; so
    each stage's point is the expression the step computes from ``x``, ``h``
    and the earlier ``k``, operation for operation.

    Returns
    -------
    stages : tuple of casadi.Function
        ``stage_j(x, Ts, k_0, …, k_{j−1}) -> x_j``: where the step evaluates
        the right-hand side for the ``j``-th time (``h = Ts / substeps``).
    update : casadi.Function
        ``update(x, Ts, k_0, …, k_{n−1}) -> x_next``.
    """
    x, Ts = ca.SX.sym("x", 8), ca.SX.sym("Ts")
    points, ks = [], []

    def f(xs):
        points.append(xs)
        ks.append(ca.SX.sym(f"k{len(ks)}", 8))
        return ks[-1]

    x_next = _STEPS[integrator][0](f, x, Ts / substeps, 1)
    stages = tuple(ca.Function(f"stage{j}", [x, Ts, *ks[:j]], [xj]) for j, xj in enumerate(points))
    return stages, ca.Function("update", [x, Ts, *ks], [x_next])


def _at_sample_time(step: ca.Function, Ts: float) -> ca.Function:
    """``step`` of :func:`_substep_function` with its sample time fixed at ``Ts``."""
    args = [ca.SX.sym(step.name_in(i), step.sparsity_in(i)) for i in range(step.n_in() - 1)]
    return ca.Function(step.name(), args, [step(*args, Ts)], step.name_in()[:-1], step.name_out())


def zoh_step(Ts: float, substeps: int | None = None, friction: bool = False,
             integrator: str | None = None) -> ca.Function:
    """One sample of the plant under a held torque, integrated as :func:`~flexexo.sim.simulation.simulate` does.

    Parameters
    ----------
    Ts : float
        Sample time [s].
    substeps : int, optional
        Steps of ``integrator`` per sample; by default
        :data:`INTEGRATOR_SUBSTEPS` of the integrator, without or with friction.
    friction : bool
        Include the motor friction model (its coefficients are an input).
    integrator : {"rk4", "rk8"}, optional
        Classical Runge–Kutta or Cooper and Verner's eighth-order method; by
        default :data:`DEFAULT_INTEGRATOR` (``"rk4"`` without friction, ``"rk8"`` with it).

    Returns
    -------
    casadi.Function
        ``step(x, tau, w, p, fric) -> x_next``: state (8) [rad, rad/s], held
        torque (2) [N·m], external torques (4) [N·m], the parameter vector of
        :meth:`flexexo.model.params.Params.to_vector`, and the two motors' friction
        coefficients (10, :meth:`flexexo.sim.disturbances.Friction.vector` twice; ignored without
        ``friction``).
    """
    Ts = v.positive(Ts, "Ts")
    integrator = _integrator(integrator, bool(friction))
    substeps = _substeps(substeps, bool(friction), integrator)
    return _at_sample_time(_substep_function(substeps, bool(friction), substeps, integrator), Ts)


@dataclass(frozen=True)
class _SampleStart:
    """What one sample computes before and beside the integration (MX symbols and expressions)."""

    xa: ca.MX  # the sample's inputs ...
    u: ca.MX
    P: ca.MX
    step_in: dict  # ... the first integration step's inputs, by STEP block ...
    xa_rest: list  # ... the controller's and the estimator's next states ...
    rec: ca.MX  # ... and the record (layouts.RECORD)


def _sample_start(controller: Controller, estimator=None) -> _SampleStart:
    """The sensors and the law of one sample, up to the torque the plant is integrated under."""
    est = estimator if estimator is not None else Sensor().estimator()
    aug = layouts.augmented(controller.n_state, est.n_state)
    cfg = layouts.settings(len(controller.constants()))
    xa = ca.MX.sym("xa", aug.size)
    u = ca.MX.sym("u", layouts.INPUT.size)
    P = ca.MX.sym("P", cfg.size)
    xs, us, ps = aug.split(xa), layouts.INPUT.split(u), cfg.split(P)
    x, xc = xs["x"], xs["xc"]
    zest = [xs[f"est{i}"] for i in range(est.n_state)]
    r, noise, gain, w = us["r"], us["noise"], us["gain"], us["w"]
    p, fric, res, tau_max = ps["plant"], ps["friction"], ps["resolution"], ps["tau_max"]
    diff_flag, kc = ps["velocity"], ps["controller"]

    # Sensors: sampled angles (noise, then quantization), measured or differenced rates.
    a_sym, res_sym, n_sym = ca.SX.sym("a", 4), ca.SX.sym("res", 4), ca.SX.sym("n", 4)
    quant = ca.Function("quantize", [a_sym, n_sym, res_sym], [_quantize(a_sym + n_sym, res_sym, ca)])
    meas = quant(ca.vertcat(x[0:2], x[4:6]), noise, res)
    Ts = Controller.sample_time_in(kc)
    zest_next, est_rates = est.update(zest, meas, Ts, xp=ca)
    rates = ca.if_else(diff_flag > 0, est_rates, ca.vertcat(x[2:4], x[6:8]))
    y = ca.vertcat(meas[0:2], rates[0:2], meas[2:4], rates[2:4])
    tau, xc_next, diag = controller.law(xc, y, r, kc)
    tau_app = ca.fmin(ca.fmax(gain * tau, -tau_max), tau_max)
    rec = ca.vertcat(x, y, tau, tau_app, diag)  # layouts.RECORD
    step_in = dict(x=x, tau=tau_app, w=w, plant=p, friction=fric, Ts=Ts)  # layouts.STEP
    return _SampleStart(xa, u, P, step_in, [xc_next, *zest_next], rec)


def _sample_function(controller: Controller, substeps: int, with_friction: bool = True,
                     estimator=None, integrator: str | None = None) -> ca.Function:
    """``sample(xa, u, P) -> (xa_next, rec)`` for one controller period.

    The sample time is not part of the graph: the law, the rate estimator and
    the integration read it from ``P`` (the controller's constants end with
    it), so one graph serves every ``Ts`` of a controller's structure.

    The vectors follow :mod:`flexexo.sim.layouts`: ``xa`` is
    :func:`~flexexo.sim.layouts.augmented`, ``u`` a row of
    :data:`~flexexo.sim.layouts.INPUT`, ``P`` :func:`~flexexo.sim.layouts.settings`
    and ``rec`` a row of :data:`~flexexo.sim.layouts.RECORD`, which describes the
    sample's start. ``integrator`` is a name of :data:`INTEGRATORS`, or None
    for the default of the case (:data:`DEFAULT_INTEGRATOR`).
    Beyond ``4 * UNROLL_MAX`` plant evaluations the substeps are a loop over
    one step Function (``mapaccum``), so the generated code does not grow with
    ``substeps``; :func:`_sample_parts` gives that sample in its parts.
    """
    integrator = _integrator(integrator, with_friction)
    s = _sample_start(controller, estimator)
    args = [s.step_in[name] for name, _ in layouts.STEP.blocks]
    if _unrolled(substeps, integrator):
        x_next = _substep_function(substeps, with_friction, substeps, integrator)(*args)
    else:
        step = _substep_function(substeps, with_friction, 1, integrator)
        rep = lambda m: ca.repmat(m, 1, substeps)
        x_next = step.mapaccum(substeps)(args[0], *map(rep, args[1:]))[:, -1]
    xa_next = ca.vertcat(x_next, *s.xa_rest)
    return ca.Function("sample", [s.xa, s.u, s.P], [xa_next, s.rec], ["xa", "u", "P"],
                       ["xa_next", "rec"])


@dataclass(frozen=True)
class SampleParts:
    """A sample whose integration is a loop, in parts: the law's part and one integrator step.

    ``head`` once, then ``steps`` times the step: for each stage ``j``,
    ``stages[j]`` gives the point where ``rhs`` is evaluated, and ``update``
    the step's end, the start of the next step. That is what
    :func:`_sample_function`'s graph computes, operation for operation (its
    ``mapaccum`` runs the same step, built by the same code, in the same order),
    so the parts give its floats. The batch's lane form
    (:mod:`flexexo.sim.lanes`) runs them so, with the loops over steps and
    stages written in C: its code grows neither with the steps nor with the
    stages.

    Parameters
    ----------
    head : casadi.Function
        ``head(xa, u, P) -> (step_in, xa_rest, rec)``: the first step's inputs
        (:data:`~flexexo.sim.layouts.STEP`), the next controller and estimator
        states (``xa_next`` after its ``x``) and the record.
    rhs : casadi.Function
        ``rhs(x, tau, w, p, fric) -> xdot`` (:func:`_rhs_function`).
    stages : tuple of casadi.Function
        ``stage_j(x, Ts, k_0, …, k_{j−1}) -> x_j`` (:func:`_stages`).
    update : casadi.Function
        ``update(x, Ts, k_0, …, k_{n−1}) -> x_next``.
    steps : int
        Steps per sample.
    """

    head: ca.Function
    rhs: ca.Function
    stages: tuple
    update: ca.Function
    steps: int


def _sample_parts(controller: Controller, substeps: int, with_friction: bool = True,
                  estimator=None, integrator: str | None = None) -> SampleParts | None:
    """:func:`_sample_function`'s sample in its :class:`SampleParts`, or None if its steps
    are unrolled into one graph (then it has no loop to take apart)."""
    integrator = _integrator(integrator, with_friction)
    if _unrolled(substeps, integrator):
        return None
    s = _sample_start(controller, estimator)
    step_in = ca.vertcat(*(s.step_in[name] for name, _ in layouts.STEP.blocks))
    head = ca.Function("head", [s.xa, s.u, s.P], [step_in, ca.vertcat(*s.xa_rest), s.rec],
                       ["xa", "u", "P"], ["step_in", "xa_rest", "rec"])
    stages, update = _stages(substeps, integrator)
    return SampleParts(head, _rhs_function(with_friction), stages, update, substeps)


def integrate_zoh(plant: Params, x0, tau, Ts: float, substeps: int | None = None,
                  friction: Friction | None = None, integrator: str | None = None) -> np.ndarray:
    """Integrate the plant open loop under a held torque sequence.

    The same Runge–Kutta steps as :func:`~flexexo.sim.simulation.simulate`, with no controller:
    used to check that the integration between samples has converged.

    Parameters
    ----------
    plant : Params
        The simulated arm.
    x0 : (8,) array_like
        Initial state [rad, rad/s].
    tau : (N, 2) array_like
        Torque held over each sample [N·m].
    Ts : float
        Sample time [s].
    substeps : int, optional
        Steps of ``integrator`` per sample; by default
        :data:`INTEGRATOR_SUBSTEPS` of the integrator, without or with friction.
    friction : Friction, optional
        Motor friction, the same on both motors; none by default.
    integrator : {"rk4", "rk8"}, optional
        Classical Runge–Kutta or Cooper and Verner's eighth-order method; by
        default :data:`DEFAULT_INTEGRATOR` (``"rk4"`` without friction, ``"rk8"`` with it).

    Returns
    -------
    numpy.ndarray, shape (N + 1, 8)
        The state at every sample, starting with ``x0``.
    """
    if not isinstance(plant, Params):
        raise ValueError(f"plant: expected a flexexo.Params, got {type(plant).__name__}")
    x = v.as_vector(x0, "x0", 8)
    tau = np.asarray(tau, dtype=float)
    if tau.ndim != 2 or tau.shape[1] != 2:
        raise ValueError(f"tau: expected shape (N, 2), got shape {tau.shape}")
    Ts = v.positive(Ts, "Ts")
    integrator = _integrator(integrator, friction is not None)
    substeps = _substeps(substeps, friction is not None, integrator)
    fv = (friction or Friction()).vector()
    # The simulator's own substep Function, looped in CasADi over substeps and samples.
    step = _at_sample_time(_substep_function(substeps, friction is not None, 1, integrator), Ts)
    xs, tk = ca.MX.sym("x", 8), ca.MX.sym("tau", 2)
    pm, fm = ca.MX.sym("p", N_P), ca.MX.sym("f", 10)
    rep = lambda m: ca.repmat(m, 1, substeps)
    one = ca.Function("one", [xs, tk, pm, fm],
                      [step.mapaccum(substeps)(xs, rep(tk), rep(ca.DM.zeros(4)), rep(pm), rep(fm))[:, -1]])
    n = tau.shape[0]
    traj = one.mapaccum(n)(x, tau.T, ca.repmat(ca.DM(plant.to_vector()), 1, n),
                           ca.repmat(ca.DM(np.concatenate([fv, fv])), 1, n))
    return np.vstack([x, np.array(traj, dtype=float).T])
