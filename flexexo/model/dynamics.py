"""Numeric model of the flexible arm, backed by the generated CasADi code.

State order everywhere: ``x = [q1, q2, q̇1, q̇2, θ1, θ2, θ̇1, θ̇2]`` (rad,
rad/s). Torques in N·m. These functions take and return numpy arrays; the
CasADi Functions themselves are available from :func:`casadi_function` for
building larger symbolic graphs.
"""
from __future__ import annotations

import functools
import json
from pathlib import Path

import casadi as ca
import numpy as np

from flexexo import _validation as v
from flexexo.model.params import Params

_GENERATED = Path(__file__).resolve().parent / "generated" / "model.json"

__all__ = ["casadi_function", "mass_matrix", "coriolis_matrix", "gravity_vector",
           "plant_rhs", "energy", "joint_derivatives", "linearization",
           "sliding_variable", "equivalent_control", "FUNCTION_NAMES", "jacobians",
           "state_space", "cancellation_residual"]


@functools.lru_cache(maxsize=1)
def _functions() -> dict:
    payload = json.loads(_GENERATED.read_text())
    return {name: ca.Function.deserialize(text) for name, text in payload["functions"].items()}


#: Names of the CasADi Functions in ``generated/model.json``, one per model
#: function of this module (each takes the parameter vector ``p`` last).
FUNCTION_NAMES = ("plant_rhs", "mass_matrix", "coriolis_matrix", "gravity_vector", "energy",
                  "joint_derivatives", "linearization", "sliding_variable",
                  "equivalent_control")


def casadi_function(name: str) -> ca.Function:
    """The generated CasADi Function called ``name`` (one of :data:`FUNCTION_NAMES`).

    Parameters
    ----------
    name : str
        One of :data:`FUNCTION_NAMES`, e.g. ``"plant_rhs"``.

    Returns
    -------
    casadi.Function
        Deserialized from ``generated/model.json`` (loaded once, then cached);
        its inputs end with the parameter vector ``p``
        (:meth:`flexexo.model.params.Params.to_vector`).

    Raises
    ------
    ValueError
        If ``name`` is not one of :data:`FUNCTION_NAMES`.

    Examples
    --------
    >>> casadi_function("mass_matrix").name_in()
    ['x', 'p']
    """
    v.choice(name, "name", set(FUNCTION_NAMES))
    return _functions()[name]


def _params(p) -> np.ndarray:
    if not isinstance(p, Params):
        raise ValueError(f"p: expected a flexexo.Params, got {type(p).__name__}")
    return p.to_vector()


def _state(q=None, dq=None, x=None, *, full: bool = False, rates: bool = False) -> np.ndarray:
    """The state vector from ``x`` (``full``) or from ``q`` (and ``dq`` with ``rates``)."""
    if full:
        return v.as_vector(x, "x", 8)  # None included: the message names x
    out = np.zeros(8)
    out[0:2] = v.as_vector(q, "q", 2)
    if rates:
        out[2:4] = v.as_vector(dq, "dq", 2)
    return out


def _call(name, *args):
    res = _functions()[name](*args)
    if isinstance(res, tuple):
        return tuple(np.array(r, dtype=float).squeeze(-1) if r.shape[1] == 1 else np.array(r)
                     for r in res)
    arr = np.array(res, dtype=float)
    return arr[:, 0] if arr.shape[1] == 1 else arr


def mass_matrix(q, p: Params) -> np.ndarray:
    """Inertia matrix M(q).

    Parameters
    ----------
    q : array_like, shape (2,)
        Joint angles [rad].
    p : Params
        The arm's parameters.

    Returns
    -------
    numpy.ndarray, shape (2, 2)
        [kg·m²].

    Examples
    --------
    >>> M = mass_matrix([0.0, 0.0], Params.paper())
    >>> bool(np.allclose(M, M.T))
    True
    """
    return _call("mass_matrix", _state(q), _params(p))


def coriolis_matrix(q, dq, p: Params) -> np.ndarray:
    """Coriolis and centripetal matrix C(q, q̇) in Christoffel form.

    Parameters
    ----------
    q : array_like, shape (2,)
        Joint angles [rad].
    dq : array_like, shape (2,)
        Joint rates [rad/s].
    p : Params
        The arm's parameters.

    Returns
    -------
    numpy.ndarray, shape (2, 2)
        [kg·m²/s]; ``C(q, q̇) q̇`` is a torque in N·m.
    """
    return _call("coriolis_matrix", _state(q, dq, rates=True), _params(p))


def gravity_vector(q, p: Params) -> np.ndarray:
    """Gravity torque G(q) [N·m], angles measured from the horizontal.

    Parameters
    ----------
    q : array_like, shape (2,)
        Joint angles [rad].
    p : Params
        The arm's parameters (``p.g = 0`` gives a zero vector).

    Returns
    -------
    numpy.ndarray, shape (2,)
        Joint-side gravity torque [N·m].
    """
    return _call("gravity_vector", _state(q), _params(p))


def plant_rhs(x, tau, p: Params, w=None) -> np.ndarray:
    """Right-hand side of Eq. (3): ``ẋ = f(x, τ, w)``.

    Parameters
    ----------
    x : array_like, shape (8,)
        State ``[q1, q2, q̇1, q̇2, θ1, θ2, θ̇1, θ̇2]`` [rad, rad/s].
    tau : array_like, shape (2,)
        Motor torques [N·m].
    p : Params
        The arm's parameters.
    w : array_like, shape (4,), optional
        External torques [N·m]: on the joints (2), then on the motors (2).

    Returns
    -------
    numpy.ndarray, shape (8,)
        ẋ [rad/s, rad/s²].

    Examples
    --------
    >>> p = Params.paper(plane="horizontal")
    >>> plant_rhs(np.zeros(8), [0.0, 0.0], p)
    array([0., 0., 0., 0., 0., 0., 0., 0.])
    """
    w = np.zeros(4) if w is None else v.as_vector(w, "w", 4)
    return _call("plant_rhs", _state(x=x, full=True), v.as_vector(tau, "tau", 2), w, _params(p))


def energy(x, p: Params) -> float:
    """Total energy [J]: links, motors, springs and gravity.

    Parameters
    ----------
    x : array_like, shape (8,)
        State ``[q1, q2, q̇1, q̇2, θ1, θ2, θ̇1, θ̇2]`` [rad, rad/s].
    p : Params
        The arm's parameters.

    Returns
    -------
    float
        Kinetic energy of links and motors, plus spring and gravitational
        potential energy [J] (heights measured from joint 1).
    """
    return float(_call("energy", _state(x=x, full=True), _params(p))[0])


def joint_derivatives(x, p: Params):
    """Joint acceleration q̈ [rad/s²] and jerk q⁽³⁾ [rad/s³] implied by the state.

    Both follow from the state alone: the motor torque first acts on
    q⁽⁴⁾ (see :func:`linearization`). External torques are taken as zero.

    Parameters
    ----------
    x : array_like, shape (8,)
        State ``[q1, q2, q̇1, q̇2, θ1, θ2, θ̇1, θ̇2]`` [rad, rad/s].
    p : Params
        The arm's parameters.

    Returns
    -------
    ddq : numpy.ndarray, shape (2,)
        q̈ [rad/s²].
    d3q : numpy.ndarray, shape (2,)
        q⁽³⁾ [rad/s³].
    """
    return _call("joint_derivatives", _state(x=x, full=True), _params(p))


def linearization(x, p: Params):
    """``A(q)`` (2×2) and ``b(x)`` (2,) of ``q⁽⁴⁾ = A τ + b``.

    Parameters
    ----------
    x : array_like, shape (8,)
        State ``[q1, q2, q̇1, q̇2, θ1, θ2, θ̇1, θ̇2]`` [rad, rad/s].
    p : Params
        The arm's parameters.

    Returns
    -------
    A : numpy.ndarray, shape (2, 2)
        ``∂q⁽⁴⁾/∂τ = M⁻¹ K J⁻¹`` [rad/(s⁴·N·m)].
    b : numpy.ndarray, shape (2,)
        q⁽⁴⁾ at zero motor torque [rad/s⁴] (external torques zero).
    """
    return _call("linearization", _state(x=x, full=True), _params(p))


def sliding_variable(x, ref, c, p: Params) -> np.ndarray:
    """Sliding variable s of Eq. (6).

    Parameters
    ----------
    x : array_like, shape (8,)
        State ``[q1, q2, q̇1, q̇2, θ1, θ2, θ̇1, θ̇2]`` [rad, rad/s].
    ref : array_like, shape (8,) or (10,)
        ``[q_r, q̇_r, q̈_r, q_r⁽³⁾(, q_r⁽⁴⁾)]``, two entries per derivative
        [rad, rad/s, rad/s², rad/s³, rad/s⁴]; ``q_r⁽⁴⁾`` does not enter s.
    c : array_like, shape (3,)
        Surface gains c1, c2, c3 [1/s³, 1/s², 1/s].
    p : Params
        The model used to compute q̈ and q⁽³⁾.

    Returns
    -------
    numpy.ndarray, shape (2,)
        ``s = c1 e1 + c2 e2 + c3 e3 + e4`` per joint, with ``e1 = q_r − q``
        and e2..e4 its first three time derivatives [rad/s³].

    Raises
    ------
    ValueError
        If ``x``, ``ref`` or ``c`` is not a finite real array of its shape
        (a string included), or ``p`` is not a :class:`~flexexo.Params`.
    """
    ref = v.as_array(ref, "ref", " of shape (8,) or (10,)")
    if ref.shape == (8,):
        ref = np.concatenate([ref, np.zeros(2)])
    return _call("sliding_variable", _state(x=x, full=True), v.as_vector(ref, "ref", 10),
                 v.as_vector(c, "c", 3), _params(p))


def equivalent_control(x, ref, c, u_m, p: Params) -> np.ndarray:
    """Torque that makes ``ṡ = u_m`` for the model ``p`` (explicit form of Eq. (9)).

    ``τ = J K⁻¹ M (c1 ė1 + c2 ė2 + c3 ė3 + q_r⁽⁴⁾ − b − u_m)``, with q̈, q⁽³⁾
    and ``b`` of the model ``p`` at the state ``x``.

    Parameters
    ----------
    x : array_like, shape (8,)
        State ``[q1, q2, q̇1, q̇2, θ1, θ2, θ̇1, θ̇2]`` [rad, rad/s].
    ref : array_like, shape (10,)
        ``[q_r, q̇_r, q̈_r, q_r⁽³⁾, q_r⁽⁴⁾]``, two entries per derivative
        [rad, …, rad/s⁴]. Unlike :func:`sliding_variable`, the 8-entry form
        is not accepted: q_r⁽⁴⁾ enters the torque.
    c : array_like, shape (3,)
        Surface gains c1, c2, c3 [1/s³, 1/s², 1/s].
    u_m : array_like, shape (2,)
        The wanted ṡ, i.e. the reaching law's output [rad/s⁴].
    p : Params
        The model the torque is computed for.

    Returns
    -------
    numpy.ndarray, shape (2,)
        Motor torques [N·m].
    """
    return _call("equivalent_control", _state(x=x, full=True), v.as_vector(ref, "ref", 10),
                 v.as_vector(c, "c", 3), v.as_vector(u_m, "u_m", 2), _params(p))


@functools.lru_cache(maxsize=1)
def _jacobian_function() -> ca.Function:
    f = casadi_function("plant_rhs")
    x, tau, w, p = ca.SX.sym("x", 8), ca.SX.sym("tau", 2), ca.SX.sym("w", 4), ca.SX.sym("p", f.size1_in(3))
    xdot = f(x, tau, w, p)
    return ca.Function("plant_jacobians", [x, tau, w, p],
                       [ca.jacobian(xdot, x), ca.jacobian(xdot, tau)])


def jacobians(x, tau, p: Params, w=None):
    """Exact Jacobians of Eq. (3) at a point: ``ẋ ≈ f(x0, τ0) + A δx + B δτ``.

    Parameters
    ----------
    x : (8,) array_like
        State at which to linearize [rad, rad/s].
    tau : (2,) array_like
        Motor torques there [N·m].
    p : Params
    w : (4,) array_like, optional
        External torques [N·m] (joints, then motors); zero by default.

    Returns
    -------
    A : numpy.ndarray, shape (8, 8)
        ∂ẋ/∂x.
    B : numpy.ndarray, shape (8, 2)
        ∂ẋ/∂τ.

    Examples
    --------
    >>> A, B = jacobians(np.zeros(8), [0.0, 0.0], Params.paper(plane="horizontal"))
    >>> A.shape, B.shape, float(B[6, 0]) == 1 / Params.paper().J1
    ((8, 8), (8, 2), True)
    """
    w = np.zeros(4) if w is None else v.as_vector(w, "w", 4)
    A, B = _jacobian_function()(_state(x=x, full=True), v.as_vector(tau, "tau", 2), w, _params(p))
    return np.array(A, dtype=float), np.array(B, dtype=float)


def state_space(x, tau, p: Params, w=None):
    """The linearization at ``(x, tau)`` as a python-control ``StateSpace`` (outputs: q1, q2).

    Parameters
    ----------
    x : (8,) array_like
        Operating state [rad, rad/s]; at rest, :func:`flexexo.sim.closed_loop.rest_state`.
    tau : (2,) array_like
        Operating torques [N·m] (at rest, ``G(q)``).
    p : Params
    w : (4,) array_like, optional
        External torques [N·m].

    Returns
    -------
    control.StateSpace
        ``A, B`` from :func:`jacobians`; ``C`` picks the joint angles; ``D = 0``;
        states, inputs and outputs are named.

    Raises
    ------
    ImportError
        If python-control is not installed (it is an optional dependency).
    """
    try:
        import control
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("state_space: expected python-control to be installed "
                          "(pip install control)") from exc
    A, B = jacobians(x, tau, p, w)
    C = np.zeros((2, 8))
    C[0, 0] = C[1, 1] = 1.0
    return control.ss(A, B, C, np.zeros((2, 2)),
                      states=["q1", "q2", "dq1", "dq2", "theta1", "theta2", "dtheta1", "dtheta2"],
                      inputs=["tau1", "tau2"], outputs=["q1", "q2"], name="flexexo_arm")


@functools.lru_cache(maxsize=1)
def _residual_function() -> ca.Function:
    jd, rhs, lin = (casadi_function(n) for n in ("joint_derivatives", "plant_rhs", "linearization"))
    n_p = rhs.size1_in(3)
    x, tau, tau_d = ca.SX.sym("x", 8), ca.SX.sym("tau", 2), ca.SX.sym("tau_d", 2)
    c, p, p_hat = ca.SX.sym("c", 3), ca.SX.sym("p", n_p), ca.SX.sym("p_hat", n_p)
    a, _ = jd(x, p)
    a_hat, j_hat = jd(x, p_hat)
    xdot = rhs(x, tau_d, ca.SX.zeros(4), p)
    # the model's q̈ and q⁽³⁾ differentiated along the plant, exactly (forward-mode AD)
    da_hat, dj_hat = ca.jtimes(a_hat, x, xdot), ca.jtimes(j_hat, x, xdot)
    A_hat, b_hat = lin(x, p_hat)
    phi = c[1] * (a_hat - a) + c[2] * (j_hat - da_hat) + ca.mtimes(A_hat, tau) + b_hat - dj_hat
    return ca.Function("cancellation_residual", [x, tau, tau_d, c, p, p_hat], [phi])


def cancellation_residual(x, tau, c, plant: Params, model: Params, delivered=None) -> np.ndarray:
    """φ of Eq. (11): what the law's cancellation leaves in ṡ when its model is not the plant.

    The sliding-mode laws compute ŝ from the model's q̈, q⁽³⁾ and command
    ``τ = Â⁻¹(v̂ − b̂ − u_m)``; along the plant then ``dŝ/dt = u_m + φ`` with

    ``φ = c2(â − a) + c3(ĵ − dâ/dt) + (Âτ + b̂ − dĵ/dt)``

    (derived in :func:`flexexo.model.symbolic.cancellation_residual`): hats for the
    model, ``a`` the plant's q̈, time derivatives along the plant driven by
    the delivered torque. It vanishes when the model is the plant and the
    torque is delivered as commanded. Measurements are taken as exact.

    Parameters
    ----------
    x : array_like, shape (8,) or (N, 8)
        Plant states [rad, rad/s].
    tau : array_like, shape (2,) or (N, 2)
        Torques the law commanded [N·m].
    c : array_like, shape (3,)
        Surface gains c1, c2, c3 [1/s³, 1/s², 1/s].
    plant, model : Params
        The simulated arm and the controllers' model.
    delivered : array_like, shape like ``tau``, optional
        Torques the motors deliver [N·m] (Case 2's fault); ``tau`` by default.

    Returns
    -------
    numpy.ndarray, shape (2,) or (N, 2)
        φ per joint [rad/s⁴].

    Examples
    --------
    >>> p = Params.paper(plane="horizontal")
    >>> x = np.array([0.1, -0.2, 0.3, 0.0, 0.12, -0.18, 0.2, 0.1])
    >>> bool(np.allclose(cancellation_residual(x, [0.5, -0.2], [50, 41, 11], p, p), 0))
    True
    """
    single = np.ndim(x) == 1
    X = np.atleast_2d(np.asarray(x, dtype=float))
    if X.ndim != 2 or X.shape[1] != 8:
        raise ValueError(f"x: expected shape (8,) or (N, 8), got shape {np.shape(x)}")
    T = np.atleast_2d(np.asarray(tau, dtype=float))
    if T.shape != (len(X), 2):
        raise ValueError(f"tau: expected shape {(2,) if single else (len(X), 2)}, got shape {np.shape(tau)}")
    D = T if delivered is None else np.atleast_2d(np.asarray(delivered, dtype=float))
    if D.shape != T.shape:
        raise ValueError(f"delivered: expected the shape of tau, {np.shape(tau)}, got shape "
                         f"{np.shape(delivered)}")
    for name, arr in (("x", X), ("tau", T), ("delivered", D)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name}: expected finite numbers, got a non-finite entry")
    cv = v.as_vector(c, "c", 3)
    f = _residual_function().map(len(X))
    out = np.array(f(X.T, T.T, D.T, cv, _params(plant), _params(model)), dtype=float).T
    return out[0] if single else out


def compile_generated_c(cache_dir=None):
    """Compile ``generated/model.c`` into a shared library, if a compiler exists.

    Parameters
    ----------
    cache_dir : path-like, optional
        Where to put the library; defaults to flexexo's cache folder.

    Returns
    -------
    pathlib.Path or None
        The library, or ``None`` when no C compiler is available (the
        serialized Functions then serve every purpose).
    """
    from flexexo import _compile

    return _compile.compile_c_file(_GENERATED.with_name("model.c"), cache_dir=cache_dir)


def compiled_function(name: str, library) -> ca.Function:
    """Load the Function ``name`` from a library made by :func:`compile_generated_c`.

    The library is checked as the compiled-code cache checks its own (owned by
    this user, not writable by group or others, and matching the sha256
    recorded beside it when it was compiled) before it is loaded: loading a
    library runs its code.

    Parameters
    ----------
    name : str
        One of the generated Functions (``flexexo.model.dynamics.FUNCTION_NAMES``).
    library : path-like
        A library returned by :func:`compile_generated_c`.

    Returns
    -------
    casadi.Function

    Raises
    ------
    ValueError
        If ``name`` is unknown, or ``library`` fails a check (missing, its
        hash record missing or different, or unsafe permissions).
    """
    from pathlib import Path

    from flexexo import _compile

    v.choice(name, "name", set(FUNCTION_NAMES))
    try:
        _compile.verify_library(Path(library))
    except _compile.CacheError as exc:
        raise ValueError(f"library: expected a library made by compile_generated_c, "
                         f"got {str(library)!r}, which cannot be loaded safely: {exc}") from None
    return ca.external(name, str(library))
