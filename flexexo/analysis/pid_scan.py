"""Which readings of Table 2's PID stabilize the flexible arm? A spectral scan.

Table 2 prints the PID gains without units, form or sign. This module takes
each plausible reading, builds the sampled closed loop the simulator runs
(zero-order hold at ``Ts``, exact sampled measurements), linearizes it at an
equilibrium where the arm rests at ``q_eq`` with the PID's integrator
holding the gravity load, and reports the spectral radius ρ of the
one-sample map: the loop is locally asymptotically stable iff ρ < 1, and a
small perturbation grows or decays like ρᵏ over ``k`` samples.

The closed-loop state is ``z = [x (8), xc (6)]``: the plant state
``[q1, q2, q̇1, q̇2, θ1, θ2, θ̇1, θ̇2]`` [rad, rad/s] and the PID state
``[I (2) [rad·s], D (2) [rad/s], e_prev (2) [rad]]``.

Gear ratio and sign are not options of :class:`~flexexo.control.pid.PID`
but scalings of its gains, applied here by :func:`gain_scaled_constants`:

* gear ratio ``N``: if the table's gains were tuned to produce a motor-shaft
  torque behind an ``N:1`` reducer, the torque at the joint is ``N`` times
  the PID's output, i.e. the gains times ``N``;
* sign ``−1``: the error ``e = q − q_r`` instead of ``q_r − q`` is the PID
  with its gains negated.

In the parallel form the factor multiplies kp, ki and kd; in the ideal form
only kp (ki = 1/Ti and kd = Td are not gains of the output). The gravity
compensation term, a joint-side torque from the model, is not scaled.
"""
from __future__ import annotations

import functools
import itertools
import math
from dataclasses import asdict, dataclass

import casadi as ca
import numpy as np
import scipy.linalg
import scipy.optimize

from flexexo import _validation as v
from flexexo.control import PID
from flexexo.model.dynamics import casadi_function, gravity_vector
from flexexo.model.params import PARAM_NAMES, Params
from flexexo.sim import layouts
from flexexo.sim.closed_loop import ClosedLoop, rest_state
from flexexo.sim.sample_graph import DEFAULT_SUBSTEPS

__all__ = ["Equilibrium", "ScanRow", "READINGS", "EQUILIBRIA", "REDUCER_RATIO",
           "gain_scaled_constants", "pid_for_reading", "sample_map", "equilibrium",
           "sampled_loop_matrix", "spectral_radius", "scan", "as_table"]

#: Reducer ratio assumed elsewhere in the project (the motor encoders' counts,
#: :data:`flexexo.reproduction.assumptions.MOTOR_COUNTS`).
REDUCER_RATIO = 30.0

#: The readings of Table 2's PID that :func:`scan` crosses, axis by axis.
READINGS = {
    "units": ("degree", "radian"),
    "feedback": ("joint", "motor"),
    "gravity": ("none", "point_mass"),
    "form": ("parallel", "ideal"),
    "gear": (1.0, REDUCER_RATIO),
    "sign": (1.0, -1.0),
    "plane": ("vertical", "horizontal"),
}

#: Equilibria scanned by default [rad]: the Case 4 start q = 0 and the Case 1
#: target q = (0, 20°).
EQUILIBRIA = ((0.0, 0.0), (0.0, math.radians(20.0)))

N_X, N_XC = 8, PID.n_state


@dataclass(frozen=True)
class Equilibrium:
    """A fixed point of the sampled closed loop.

    Attributes
    ----------
    x : (8,) ndarray
        Plant state at rest at ``q_eq``, springs wound to hold gravity.
    xc : (6,) ndarray
        PID state: the integral that holds the load [rad·s], zero derivative
        and previous error.
    r : (10,) ndarray
        The constant reference that makes it a fixed point, rates zero:
        ``q_r = q_eq`` for joint feedback; for motor feedback a ``q_r`` whose
        θ_r is the resting motor angle, which is not ``q_eq`` when the
        controller's model differs from the plant.
    tau : (2,) ndarray
        Torque held at the equilibrium, ``G(q_eq)`` of the plant [N·m].
    residual : float
        ``max |F(z) − z|`` of the sample map at the equilibrium.
    """

    x: np.ndarray
    xc: np.ndarray
    r: np.ndarray
    tau: np.ndarray
    residual: float

    @property
    def z(self) -> np.ndarray:
        """The closed-loop state ``[x, xc]`` (14,)."""
        return np.concatenate([self.x, self.xc])


@dataclass(frozen=True)
class ScanRow:
    """One reading of Table 2's PID at one equilibrium, and its spectral radius.

    Attributes
    ----------
    units, feedback, gravity, form, plane : str
        The reading (see :data:`READINGS`); ``gravity`` is ``"none"`` or the
        compensation model's links, ``"point_mass"``.
    gear, sign : float
        Gain scalings (see the module docstring).
    q_eq_deg : tuple of float
        Equilibrium joint angles [deg].
    rho : float
        Spectral radius of the linearized one-sample map.
    dominant_hz : float
        Frequency of the eigenvalue of largest modulus, ``|arg λ| / (2π Ts)``
        [Hz]; 0 for a real eigenvalue, ``1/(2 Ts)`` for a negative one.
    stable : bool
        ``rho < 1``.
    """

    units: str
    feedback: str
    gravity: str
    form: str
    gear: float
    sign: float
    plane: str
    q_eq_deg: tuple
    rho: float
    dominant_hz: float
    stable: bool


def gain_scaled_constants(pid: PID, factor: float) -> np.ndarray:
    """``pid.constants()`` with the PID part of the output multiplied by ``factor``.

    Parameters
    ----------
    pid : PID
        The controller whose constants are scaled (it is not changed).
    factor : float
        Gear ratio times sign, e.g. ``−30``; may be negative.

    Returns
    -------
    ndarray
        The constants vector: kp, ki, kd times ``factor`` in the parallel
        form, kp alone in the ideal form; the model parameters and the
        sample time (the last entry) unchanged.

    Examples
    --------
    >>> pid = PID([1.0, 2.0], 3.0, 4.0, Ts=0.01, form="ideal")
    >>> gain_scaled_constants(pid, -2.0).tolist()
    [-2.0, -4.0, 3.0, 3.0, 4.0, 4.0, 0.01]
    """
    _check_pid(pid)
    factor = v.finite(factor, "factor")
    k = pid.constants().copy()
    k[0:6 if pid.form == "parallel" else 2] *= factor
    return k


def pid_for_reading(units: str, feedback: str, gravity: str, form: str, plane: str,
                    Ts: float = 0.01, Tf: float = 0.01) -> PID:
    """Table 2's PID in one reading (gear and sign apart: see :func:`gain_scaled_constants`).

    Parameters
    ----------
    units : {"degree", "radian"}
        What the table's gains act on, see :meth:`flexexo.control.pid.PID.paper`.
    feedback : {"joint", "motor"}
        Motor feedback takes θ_r from the point-mass model in ``plane``.
    gravity : {"none", "point_mass"}
        Gravity compensation by the point-mass model in ``plane``, or none.
    form : {"parallel", "ideal"}
        How kp, ki, kd combine, see :class:`flexexo.PID`.
    plane : {"vertical", "horizontal"}
        The plane of the controller's model.
    Ts, Tf : float
        Sample time and derivative filter constant [s].

    Returns
    -------
    PID
        :meth:`flexexo.control.pid.PID.paper` in that reading (gain factor 1).

    Raises
    ------
    ValueError
        If a reading is not one of the values above.
    """
    v.choice(gravity, "gravity", {"none", "point_mass"})
    model = Params.paper(links="point_mass", plane=plane)
    return PID.paper(Ts=Ts, units=units, form=form, Tf=Tf, feedback=feedback,
                     gravity=None if gravity == "none" else model,
                     model=model if feedback == "motor" else None)


def _check_pid(pid):
    if not isinstance(pid, PID):
        raise ValueError(f"pid: expected a flexexo.PID, got {type(pid).__name__}")


def _check_plant(plant):
    if not isinstance(plant, Params):
        raise ValueError(f"plant: expected a flexexo.Params, got {type(plant).__name__}")


def _check_substeps(substeps):
    if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise ValueError(f"substeps: expected a positive integer, got {substeps!r}")
    return int(substeps)


#: Built Functions, keyed by what their graph depends on: the closed loop's structure()
#: (the PID's, the substeps, the integrator, the estimator) and the length of the PID's
#: constants (which models it carries), as the simulator's cache.
_CACHE: dict = {}


def _loop(pid: PID, substeps: int, plant: Params | None = None) -> ClosedLoop:
    """The simulator's loop around ``pid``: exact sampled measurements, no friction, no limit.

    The plant and the PID's constants are inputs of the map, not of its graph:
    any plant gives the same sample function.
    """
    return ClosedLoop(plant if plant is not None else Params.paper(), pid, substeps=substeps,
                      integrator="rk4", loss=None)


def _sample_function(loop: ClosedLoop):
    key = ("sample", loop.structure(), len(loop.controller.constants()))
    if key not in _CACHE:
        _CACHE[key] = _build_sample_function(loop)
    return _CACHE[key]


def _build_sample_function(loop: ClosedLoop):
    """The loop's own one-sample graph with ``z = [x, xc]`` as its state.

    The input row is a constant reference with no noise, fault or external
    torque; the settings are the loop's, with the plant and the PID's constants
    left as the map's arguments. The rate estimator's state is not part of
    ``z``: with exact rates nothing the map returns depends on it.
    """
    n_k = len(loop.controller.constants())
    z, r = ca.MX.sym("z", N_X + N_XC), ca.MX.sym("r", 10)
    k, p = ca.MX.sym("k", n_k), ca.MX.sym("p", len(PARAM_NAMES))
    aug, cfg = loop.augmented_layout(), layouts.settings(n_k)
    base = cfg.split(loop.settings())
    P = ca.vertcat(*[{"plant": p, "controller": k}.get(name, ca.DM(base[name]))
                     for name, _ in cfg.blocks])
    u = ca.vertcat(*[{"r": r, "gain": ca.DM.ones(2)}.get(name, ca.DM.zeros(size))
                     for name, size in layouts.INPUT.blocks])
    xa = ca.vertcat(z, ca.DM.zeros(aug.size - (N_X + N_XC)))
    z_next = loop.sample_function()(xa, u, P)[0][0:N_X + N_XC]
    F = ca.Function("pid_sample", [z, r, k, p], [z_next], ["z", "r", "k", "p"], ["z_next"])
    J = ca.Function("pid_sample_jac", [z, r, k, p], [ca.jacobian(z_next, z)],
                    ["z", "r", "k", "p"], ["dz_next_dz"])
    return F, J


def sample_map(pid: PID, substeps: int = DEFAULT_SUBSTEPS["smooth"]):
    """The one-sample closed-loop map as a CasADi Function ``F(z, r, k, p) -> z_next``.

    The simulator's own sample function
    (:meth:`flexexo.sim.closed_loop.ClosedLoop.sample_function`) with exact
    sampled measurements, no friction and no torque limit; the sample time is
    the one in ``k``, the PID's constants (their last entry).

    Parameters
    ----------
    pid : PID
        The controller; its ``law`` and ``structure()`` shape the map.
    substeps : int
        Classical Runge–Kutta steps per sample, as in
        :func:`flexexo.sim.simulation.simulate` (default 5).

    Returns
    -------
    casadi.Function
        ``z`` (14,) closed-loop state, ``r`` (10,) reference, ``k`` the PID's
        constants (e.g. :func:`gain_scaled_constants`), ``p`` the plant's
        parameter vector. Zero-order hold over the sample time in ``k``.

    Examples
    --------
    >>> pid = PID(1.0, 0.0, 0.0, Ts=0.01)
    >>> p = Params.paper(plane="horizontal")
    >>> z = np.zeros(14)
    >>> bool(np.all(np.array(sample_map(pid)(z, np.zeros(10), pid.constants(), p.to_vector())) == 0))
    True
    """
    _check_pid(pid)
    return _sample_function(_loop(pid, _check_substeps(substeps)))[0]


def _law_jacobians(structure: tuple, n_k: int, law: ca.Function):
    key = ("law", structure, n_k)
    if key not in _CACHE:
        _CACHE[key] = _build_law_jacobians(n_k, law)
    return _CACHE[key]


def _build_law_jacobians(n_k: int, law: ca.Function):
    xc, y, r, k = ca.MX.sym("xc", N_XC), ca.MX.sym("y", N_X), ca.MX.sym("r", 10), ca.MX.sym("k", n_k)
    tau, xc_next, _ = law(xc, y, r, k)
    out = [tau, ca.jacobian(tau, xc), ca.jacobian(tau, y), ca.jacobian(xc_next, xc),
           ca.jacobian(xc_next, y)]
    return ca.Function("pid_law_jac", [xc, y, r, k], out)


@functools.lru_cache(maxsize=1)
def _plant_jacobians():
    x, tau, w = ca.MX.sym("x", N_X), ca.MX.sym("tau", 2), ca.MX.sym("w", 4)
    p = ca.MX.sym("p", len(PARAM_NAMES))
    f = casadi_function("plant_rhs")(x, tau, w, p)
    return ca.Function("plant_jac", [x, tau, w, p], [ca.jacobian(f, x), ca.jacobian(f, tau)])


def _arrays(res):
    return [np.array(a, dtype=float) for a in res]


def _error_function(structure: tuple, n_k: int, law: ca.Function):
    key = ("error", structure, n_k)
    if key not in _CACHE:
        xc, y, r, k = (ca.MX.sym("xc", N_XC), ca.MX.sym("y", N_X), ca.MX.sym("r", 10),
                       ca.MX.sym("k", n_k))
        e = law(xc, y, r, k)[2][0:2]
        _CACHE[key] = ca.Function("pid_error", [xc, y, r, k], [e, ca.jacobian(e, r)[:, 0:2]])
    return _CACHE[key]


def _solve_reference(err, q_eq):
    """A q_r that zeroes the PID's error at rest, ``err(q_r) -> (e, ∂e/∂q_r)``.

    For joint feedback it is q_eq. For motor feedback it solves
    ``q_r + K⁻¹G(q_r) = θ_eq`` with the controller's model; when that model
    differs from the plant, the soft springs (Table 1's rate read per radian, as ``Params.paper()``
    does) give several roots, none at
    q_eq. The search starts at q_eq, then from a grid of starts ordered by
    their distance to q_eq, and returns the first root found.
    """
    grid = [np.array([a, b]) for a in np.linspace(-math.pi, math.pi, 9)
            for b in np.linspace(-math.pi, math.pi, 9)]
    starts = [q_eq] + sorted(grid, key=lambda s: float(np.sum((s - q_eq) ** 2)))
    for start in starts:
        sol = scipy.optimize.root(err, start, jac=True, method="hybr", tol=1e-14)
        if np.max(np.abs(err(sol.x)[0])) < 1e-11:
            return sol.x
    raise ValueError(f"q_eq: no reference found that holds the arm at {q_eq.tolist()} rad")


def equilibrium(plant: Params, pid: PID, q_eq, *, gain_scale: float = 1.0,
                substeps: int = DEFAULT_SUBSTEPS["smooth"]) -> Equilibrium:
    """The fixed point of the sampled loop with the arm at rest at ``q_eq``.

    Parameters
    ----------
    plant : Params
        The simulated arm.
    pid : PID
        The controller (its gains scaled by ``gain_scale``).
    q_eq : (2,) array_like
        Joint angles at rest [rad].
    gain_scale : float
        Gear ratio times sign, see :func:`gain_scaled_constants`.
    substeps : int
        Runge–Kutta steps per sample for the residual check.

    Returns
    -------
    Equilibrium

    Raises
    ------
    ValueError
        If no integrator state can hold the load (a zero integral gain with
        a load left to hold) or the reference cannot be solved for.

    Notes
    -----
    The arm rests at ``q_eq`` and the integrator supplies whatever torque
    the gravity compensation leaves to hold. With motor feedback and a model
    that differs from the plant, ``q_r + K⁻¹G(q_r) = θ_eq`` has several roots
    (the springs read per radian are soft); any root serves, because the law's Jacobian with
    respect to the state, hence :func:`sampled_loop_matrix`, does not depend
    on the reference.

    Examples
    --------
    >>> p = Params.paper()
    >>> eq = equilibrium(p, PID.paper(), [0.0, 0.0])
    >>> eq.residual < 1e-12, bool(np.allclose(eq.tau, gravity_vector([0, 0], p)))
    (True, True)
    """
    _check_plant(plant)
    _check_pid(pid)
    q_eq = v.as_vector(q_eq, "q_eq", 2)
    k = gain_scaled_constants(pid, gain_scale)
    lj = _law_jacobians(pid.structure(), len(k), pid.law)
    x = rest_state(q_eq, plant)
    tau_eq = gravity_vector(q_eq, plant)  # the spring torque K(θ − q) that holds the arm
    xc = np.zeros(N_XC)
    r = np.concatenate([q_eq, np.zeros(8)])
    ef = _error_function(pid.structure(), len(k), pid.law)

    def err(qr):
        e, de = ef(xc, x, np.concatenate([qr, r[2:]]), k)
        return np.array(e, dtype=float).ravel(), np.array(de, dtype=float)

    r[0:2] = _solve_reference(err, q_eq)
    tau0, dtau_dxc = (lambda o: (o[0].ravel(), o[1][:, 0:2]))(_arrays(lj(xc, x, r, k)))
    try:
        xc[0:2] = np.linalg.solve(dtau_dxc, tau_eq - tau0)
    except np.linalg.LinAlgError as exc:
        raise ValueError("pid: expected an integral gain that can hold the load, got "
                         f"dτ/dI = {dtau_dxc.tolist()}") from exc
    F = sample_map(pid, substeps=substeps)
    z = np.concatenate([x, xc])
    residual = float(np.max(np.abs(np.array(F(z, r, k, plant.to_vector())).ravel() - z)))
    return Equilibrium(x=x, xc=xc, r=r, tau=tau_eq, residual=residual)


def sampled_loop_matrix(plant: Params, pid: PID, q_eq, *,
                        substeps: int = DEFAULT_SUBSTEPS["smooth"], method: str = "rk4",
                        gain_scale: float = 1.0) -> np.ndarray:
    """Jacobian of the one-sample closed-loop map at the equilibrium at ``q_eq``.

    Parameters
    ----------
    plant : Params
        The simulated arm.
    pid : PID
        The controller (its gains scaled by ``gain_scale``).
    q_eq : (2,) array_like
        Joint angles at rest [rad] (see :func:`equilibrium`).
    substeps : int
        Runge–Kutta steps per sample with ``method="rk4"``.
    method : {"rk4", "exact"}
        ``"rk4"``: CasADi's Jacobian of the map the simulator integrates
        (classical Runge–Kutta, ``substeps`` steps under the held torque).
        ``"exact"``: the zero-order-hold discretization of the linearized
        plant by the matrix exponential, closed with the Jacobian of the law.
    gain_scale : float
        Gear ratio times sign, see :func:`gain_scaled_constants`.

    Returns
    -------
    ndarray, shape (14, 14)
        ``∂z_{k+1}/∂z_k`` for ``z = [x (8), xc (6)]``.

    Examples
    --------
    >>> p = Params.paper()
    >>> pid = PID.paper()
    >>> A = sampled_loop_matrix(p, pid, [0.0, 0.0])
    >>> B = sampled_loop_matrix(p, pid, [0.0, 0.0], method="exact")
    >>> A.shape, bool(abs(spectral_radius(A) - spectral_radius(B)) < 1e-3)
    ((14, 14), True)
    """
    _check_plant(plant)
    _check_pid(pid)
    substeps = _check_substeps(substeps)
    v.choice(method, "method", {"rk4", "exact"})
    eq = equilibrium(plant, pid, q_eq, gain_scale=gain_scale, substeps=substeps)
    k = gain_scaled_constants(pid, gain_scale)
    if method == "rk4":
        J = _sample_function(_loop(pid, substeps, plant))[1]
        return np.array(J(eq.z, eq.r, k, plant.to_vector()), dtype=float)
    lj = _law_jacobians(pid.structure(), len(k), pid.law)
    _, dtau_dxc, dtau_dy, dxc_dxc, dxc_dy = _arrays(lj(eq.xc, eq.x, eq.r, k))
    A, B = _arrays(_plant_jacobians()(eq.x, eq.tau, np.zeros(4), plant.to_vector()))
    aug = np.zeros((N_X + 2, N_X + 2))
    aug[:N_X, :N_X], aug[:N_X, N_X:] = A * pid.Ts, B * pid.Ts  # the loop's one sample time
    E = scipy.linalg.expm(aug)
    Ad, Bd = E[:N_X, :N_X], E[:N_X, N_X:]
    return np.block([[Ad + Bd @ dtau_dy, Bd @ dtau_dxc], [dxc_dy, dxc_dxc]])


def spectral_radius(matrix) -> float:
    """Largest eigenvalue modulus of a square matrix.

    Parameters
    ----------
    matrix : (n, n) array_like
        A finite square matrix, e.g. from :func:`sampled_loop_matrix`.

    Returns
    -------
    float
        ``max |eig(matrix)|``.

    Raises
    ------
    ValueError
        If ``matrix`` is not square or has a non-finite entry.

    Examples
    --------
    >>> spectral_radius([[0.0, 2.0], [-0.5, 0.0]])
    1.0
    """
    m = np.asarray(matrix, dtype=float)
    if m.ndim != 2 or m.shape[0] != m.shape[1] or not np.all(np.isfinite(m)):
        raise ValueError(f"matrix: expected a finite square matrix, got shape {m.shape}")
    return float(np.max(np.abs(np.linalg.eigvals(m))))


def _axis(values, name, allowed):
    values = tuple(values)
    if not values:
        raise ValueError(f"{name}: expected at least one value, got an empty sequence")
    for val in values:
        if allowed is None:
            if v.finite(val, name) == 0.0:
                raise ValueError(f"{name}: expected non-zero values, got {val!r}")
        else:
            v.choice(val, name, set(allowed))
    return values


def scan(*, units=READINGS["units"], feedback=READINGS["feedback"],
         gravity=READINGS["gravity"], form=READINGS["form"], gear=READINGS["gear"],
         sign=READINGS["sign"], plane=READINGS["plane"], q_eq=EQUILIBRIA,
         plant_links: str = "rigid_body", Ts: float = 0.01, Tf: float = 0.01,
         method: str = "rk4", substeps: int = DEFAULT_SUBSTEPS["smooth"]) -> list[ScanRow]:
    """Spectral radius of the sampled loop for every reading of Table 2's PID.

    Every keyword but the last five is an axis; the scan runs over their full
    product (by default 2⁷ = 128 readings at each of the two equilibria of
    :data:`EQUILIBRIA`, 256 rows).

    Parameters
    ----------
    units : sequence of {"degree", "radian"}
        What the table's gains act on, see :meth:`flexexo.control.pid.PID.paper`.
    feedback : sequence of {"joint", "motor"}
        Error on the joint angle, or on the motor angle against
        θ_r = q_r + K⁻¹G(q_r) of the point-mass model.
    gravity : sequence of {"none", "point_mass"}
        Gravity compensation by the point-mass model (in the row's plane).
    form : sequence of {"parallel", "ideal"}
        How kp, ki, kd combine, see :class:`flexexo.PID`.
    gear : sequence of float
        Gain multipliers for a reducer, see :func:`gain_scaled_constants`.
    sign : sequence of {1, −1}
        ``−1`` reads the error as ``q − q_r``.
    plane : sequence of {"vertical", "horizontal"}
        Plane of both the simulated arm and the controller's model.
    q_eq : sequence of (2,) array_like
        Equilibria [rad].
    plant_links : {"rigid_body", "point_mass"}
        The simulated arm, :meth:`flexexo.model.params.Params.paper`; the reproduction's
        baseline is ``"rigid_body"``.
    Ts, Tf : float
        Sample time and derivative filter constant [s].
    method : {"rk4", "exact"}
        See :func:`sampled_loop_matrix`.
    substeps : int
        Runge–Kutta steps per sample with ``method="rk4"``.

    Returns
    -------
    list of ScanRow

    Notes
    -----
    What the scan does not vary, so that a verdict drawn from it is no
    broader than this: exact sampled measurements (no quantization, noise
    or differenced rates), no friction, no torque limit, the derivative
    filter ``Tf``, the plant's assumed parameters (spring 2 N·m/rad, motor
    damping, :meth:`flexexo.model.params.Params.paper`), and the two equilibria. It is a
    local (linearized) verdict: ρ > 1 means a small perturbation grows; ρ < 1
    does not bound the region of attraction.

    Examples
    --------
    >>> rows = scan(units=["degree"], feedback=["joint"], gravity=["none"], form=["parallel"],
    ...             gear=[1.0], sign=[1.0], plane=["vertical"], q_eq=[(0.0, 0.0)])
    >>> len(rows), rows[0].stable
    (1, False)
    """
    axes = {
        "units": _axis(units, "units", READINGS["units"]),
        "feedback": _axis(feedback, "feedback", READINGS["feedback"]),
        "gravity": _axis(gravity, "gravity", READINGS["gravity"]),
        "form": _axis(form, "form", READINGS["form"]),
        "gear": tuple(float(g) for g in _axis(gear, "gear", None)),
        "sign": tuple(float(s) for s in _axis(sign, "sign", None)),
        "plane": _axis(plane, "plane", READINGS["plane"]),
    }
    for s in axes["sign"]:
        if s not in (1.0, -1.0):
            raise ValueError(f"sign: expected 1 or -1, got {s!r}")
    for g in axes["gear"]:
        if g <= 0:
            raise ValueError(f"gear: expected positive ratios, got {g!r}")
    eqs = [v.as_vector(q, "q_eq", 2) for q in q_eq]
    if not eqs:
        raise ValueError("q_eq: expected at least one equilibrium, got an empty sequence")
    v.choice(plant_links, "plant_links", {"rigid_body", "point_mass"})
    rows = []
    for un, fb, gr, fo, ge, sg, pl in itertools.product(*axes.values()):
        plant = Params.paper(links=plant_links, plane=pl)
        pid = pid_for_reading(un, fb, gr, fo, pl, Ts=Ts, Tf=Tf)
        for q in eqs:
            m = sampled_loop_matrix(plant, pid, q, substeps=substeps, method=method,
                                    gain_scale=ge * sg)
            lam = np.linalg.eigvals(m)
            dom = lam[np.argmax(np.abs(lam))]
            rho = float(np.abs(dom))
            rows.append(ScanRow(units=un, feedback=fb, gravity=gr, form=fo, gear=ge, sign=sg,
                                plane=pl, q_eq_deg=tuple(np.degrees(q).round(10).tolist()),
                                rho=rho,
                                dominant_hz=float(abs(np.angle(dom)) / (2 * math.pi * pid.Ts)),
                                stable=rho < 1.0))
    return rows


def as_table(rows) -> list[dict]:
    """The scan as a plain table: one dict per row, for a book or a CSV file.

    Parameters
    ----------
    rows : iterable of ScanRow
        As :func:`scan` returns.

    Returns
    -------
    list of dict
        One dict per row, its fields by name (``dataclasses.asdict``).

    Raises
    ------
    ValueError
        If an item is not a :class:`ScanRow`.

    Examples
    --------
    >>> row = ScanRow("degree", "joint", "none", "parallel", 1.0, 1.0, "vertical",
    ...               (0.0, 0.0), 1.5, 2.0, False)
    >>> as_table([row])[0]["rho"]
    1.5
    """
    out = []
    for row in rows:
        if not isinstance(row, ScanRow):
            raise ValueError(f"rows: expected ScanRow items, got {type(row).__name__}")
        out.append(asdict(row))
    return out
