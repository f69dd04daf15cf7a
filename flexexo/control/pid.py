"""The paper's PID, per joint, on the joint-angle error or on the motor angle.

``diag`` holds ``[e1, e2, I1, I2]``: the joint error and its integral.
"""
from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np

from flexexo import _validation as v
from flexexo.control.base import _check_Ts, Controller, _frozen, _read_only
from flexexo.model.dynamics import casadi_function
from flexexo.model.params import PARAM_NAMES, TABLE1, Params
from flexexo.paper import TABLE2

__all__ = ["PID"]


@_frozen
class PID(Controller):
    """Discrete PID per joint on the joint-angle error ``e = q_r − q``, or on the motor angle.

    Parallel form (the default): ``u = kp·e + ki·I + kd·D``; ideal (ISA) form:
    ``u = kp·(e + ki·I + kd·D)``, ki read as 1/Ti and kd as Td. ``D`` is the
    derivative of ``e`` through a first-order filter of time constant ``Tf``
    (backward Euler), and ``I`` the integral of ``e`` (forward Euler) with
    anti-windup by clamping: while the output is saturated at ``±tau_max``,
    ``I`` does not integrate an error that would saturate it further. With
    ``gravity`` a model's gravity torque ``G(q)`` at the measured joint angles
    is added to ``u``.

    Parameters
    ----------
    kp, ki, kd : float or (2,) array_like
        Gains per joint, non-negative. Parallel form, in SI: [N·m/rad],
        [N·m/(rad·s)], [N·m·s/rad]. Ideal form: kp [N·m/rad], ki = 1/Ti
        [1/s], kd = Td [s].
    Ts : float
        Sample time [s].
    Tf : float
        Derivative filter time constant [s]; 0 for a raw backward difference.
    tau_max : float
        Output limit [N·m] used for anti-windup; ``inf`` for none.
    feedback : {"joint", "motor"}
        ``"joint"`` (default): ``e = q_r − q`` on the joint-side encoders.
        ``"motor"``: ``e = θ_r − θ`` on the motor-side encoders, with
        ``θ_r = q_r + K⁻¹ G(q_r)`` of ``model``, the motor angle that holds
        the link at ``q_r`` against the spring (Section 4: both sides have
        encoders).
    gravity : Params, optional
        Model whose gravity torque ``G(q)`` [N·m] at the measured joint angles
        is added to the output; ``None`` (default) for none.
    form : {"parallel", "ideal"}
        How kp, ki, kd combine, see above. Default ``"parallel"``.
    model : Params, optional
        The model giving ``K`` and ``G`` in ``θ_r``; required with
        ``feedback="motor"``, must be ``None`` with ``feedback="joint"``.

    Raises
    ------
    ValueError
        If a gain is not one finite non-negative number or two (a string, a
        2-D array or three gains included), or another argument is out of
        its range above.

    Notes
    -----
    :meth:`constants` is ``[kp, ki, kd]`` (6 numbers), followed by the
    parameter vector of ``gravity`` (15) when given, then that of
    ``model`` (15) when given, then ``Ts``; the models' values and the sample
    time are therefore inputs of the law, not part of :meth:`structure`, as
    for the sliding-mode controllers.
    ``diag`` is ``[e, I]`` with ``e`` the error the PID acts on (joint or
    motor angle) [rad] and ``I`` its integral [rad·s].

    Examples
    --------
    >>> from flexexo import Params
    >>> pid = PID(2.0, 1.0, 0.1, Ts=0.01, gravity=Params.paper(), form="ideal")
    >>> pid.structure()
    ('pid', 0.01, inf, 'joint', 'ideal', True)
    >>> round(float(pid.step(0.0, [0.0] * 8, [0.1, 0.0] + [0.0] * 8)[0]), 4)  # 2·0.1 + G1(0)
    12.6391
    """

    kind = "pid"
    n_state = 6  # integral (2), filtered derivative (2), previous error (2)

    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    Ts: float
    Tf: float = 0.01
    tau_max: float = math.inf
    feedback: str = "joint"
    gravity: Params | None = None
    form: str = "parallel"
    model: Params | None = None

    def __post_init__(self):
        # The checks in the order the arguments are documented; fields are set through
        # object.__setattr__ (frozen), normalized: gains as read-only (2,) arrays, floats.
        set_ = functools.partial(object.__setattr__, self)
        for name in ("kp", "ki", "kd"):
            gain = v.scalar_or_vector(getattr(self, name), name, 2, "one gain or one per joint")
            if np.any(gain < 0):
                raise ValueError(f"{name}: expected non-negative gains, got {gain.tolist()}")
            set_(name, _read_only(gain))
        set_("Tf", v.nonnegative(self.Tf, "Tf"))
        tau_max = self.tau_max
        if not (isinstance(tau_max, (int, float, np.integer, np.floating))
                and not isinstance(tau_max, (bool, np.bool_)) and tau_max > 0):
            raise ValueError(f"tau_max: expected a positive number or inf, got {tau_max!r}")
        set_("tau_max", float(tau_max))
        v.choice(self.feedback, "feedback", {"joint", "motor"})
        v.choice(self.form, "form", {"parallel", "ideal"})
        if self.gravity is not None and not isinstance(self.gravity, Params):
            raise ValueError(f"gravity: expected a flexexo.Params or None, "
                             f"got {type(self.gravity).__name__}")
        if self.feedback == "motor" and not isinstance(self.model, Params):
            raise ValueError(f"model: expected a flexexo.Params with feedback='motor', "
                             f"got {type(self.model).__name__}")
        if self.feedback == "joint" and self.model is not None:
            raise ValueError(f"model: expected None with feedback='joint' (only motor feedback "
                             f"uses a model), got {type(self.model).__name__}")
        set_("Ts", _check_Ts(self.Ts))
        self.reset()

    @classmethod
    def paper(cls, Ts: float = TABLE1["Ts"], units: str = "degree", form: str = "parallel",
              **kwargs) -> "PID":
        """Table 2's PID gains.

        Parameters
        ----------
        Ts : float
            Sample time [s].
        units : {"degree", "radian"}
            Table 2 does not give units. ``"degree"`` (the default) reads the
            gains as acting on errors in degrees and producing N·m, so in SI
            the gains that carry the angle unit are multiplied by 180/π: all
            three in the parallel form, kp only in the ideal form (there ki and
            kd are 1/Ti [1/s] and Td [s]). Reason: read in radians, kp1 = 0.15
            N·m/rad would answer a 20° error with 0.05 N·m, under 1 % of the
            gravity load on joint 1 (G1(0) is over 12 N·m with the arm
            horizontal), and the PID could not track at all, whereas the
            paper's PID tracks with 11 % overshoot.
        form : {"parallel", "ideal"}
            Passed to :class:`PID`; ``"ideal"`` reads ki, kd as 1/Ti, Td.
        **kwargs
            Passed to :class:`PID`: ``Tf``, ``tau_max``, ``feedback``,
            ``gravity``, ``model``.

        Returns
        -------
        PID
            Gains per joint kp = (0.15, 2.0), ki = (1.0, 15.0),
            kd = (0.001, 0.005), scaled to SI as ``units`` says.

        Raises
        ------
        ValueError
            If ``units`` or ``form`` is not one of the values above, or
            :class:`PID` rejects an argument.
        """
        v.choice(units, "units", {"degree", "radian"})
        v.choice(form, "form", {"parallel", "ideal"})
        scale = 180.0 / math.pi if units == "degree" else 1.0
        rate_scale = scale if form == "parallel" else 1.0
        g = TABLE2["pid"]
        return cls(np.array(g["kp"]) * scale, np.array(g["ki"]) * rate_scale,
                   np.array(g["kd"]) * rate_scale, Ts=Ts, form=form, **kwargs)

    def initial_state(self, y, r):
        """PID state before the first sample: no integral, no derivative kick.

        Parameters
        ----------
        y : (8,) array_like
            First measurement, in the plant's state order [rad, rad/s].
        r : (10,) array_like
            First reference ``[q_r, …, q_r⁽⁴⁾]`` [rad, …, rad/s⁴].

        Returns
        -------
        numpy.ndarray, shape (6,)
            ``[I (2), D (2), e_prev (2)]``: zero integral [rad·s] and filtered
            derivative [rad/s], and the previous error set to the first error
            [rad] (joint or motor angle, as ``feedback``).
        """
        # The previous error starts at the first error: no derivative kick.
        xc = np.zeros(self.n_state)
        if self.feedback == "joint":
            xc[4:6] = np.asarray(r, dtype=float)[0:2] - np.asarray(y, dtype=float)[0:2]
        else:  # the law's own error, diag[0:2], with θ_r from the model
            _, _, diag = self.law(xc, y, r, self.constants())
            xc[4:6] = np.array(diag, dtype=float).ravel()[0:2]
        return xc

    def constants(self):
        parts = [self.kp, self.ki, self.kd]
        if self.gravity is not None:
            parts.append(self.gravity.to_vector())
        if self.model is not None:
            parts.append(self.model.to_vector())
        parts.append([self.Ts])
        return np.concatenate(parts)

    def settings(self):
        return {"kind": self.kind, "kp": self.kp.tolist(), "ki": self.ki.tolist(),
                "kd": self.kd.tolist(), "Ts": self.Ts, "Tf": self.Tf, "tau_max": self.tau_max,
                "feedback": self.feedback, "form": self.form,
                "gravity": None if self.gravity is None else self.gravity.to_dict(),
                "model": None if self.model is None else self.model.to_dict()}

    def structure(self):
        # The models' values are in constants(); only their presence shapes the graph
        # (and a model is present exactly when feedback == "motor").
        return (self.kind, self.Tf, self.tau_max, self.feedback, self.form,
                self.gravity is not None)

    @staticmethod
    def _law_for(structure):
        _, Tf, lim, feedback, form, with_gravity = structure
        n_p = len(PARAM_NAMES) if with_gravity else 0
        n_k = 6 + n_p + (len(PARAM_NAMES) if feedback == "motor" else 0) + 1
        xc, y, r, k = ca.SX.sym("xc", 6), ca.SX.sym("y", 8), ca.SX.sym("r", 10), ca.SX.sym("k", n_k)
        kp, ki, kd, Ts = k[0:2], k[2:4], k[4:6], Controller.sample_time_in(k)
        integ, dfilt, e_prev = xc[0:2], xc[2:4], xc[4:6]
        grav = casadi_function("gravity_vector")
        at_rest = lambda q: ca.vertcat(q, ca.SX.zeros(6))  # gravity_vector takes a full state
        if feedback == "joint":
            e = r[0:2] - y[0:2]
        else:
            pm = k[6 + n_p:n_k - 1]
            stiffness = ca.vertcat(pm[PARAM_NAMES.index("K1")], pm[PARAM_NAMES.index("K2")])
            theta_r = r[0:2] + grav(at_rest(r[0:2]), pm) / stiffness
            e = theta_r - y[4:6]
        dfilt_new = (Tf * dfilt + (e - e_prev)) / (Tf + Ts)
        if form == "parallel":
            u = kp * e + ki * integ + kd * dfilt_new
        else:
            u = kp * (e + ki * integ + kd * dfilt_new)
        if with_gravity:
            u = u + grav(at_rest(y[0:2]), k[6:6 + n_p])
        if math.isinf(lim):
            tau, integ_new = u, integ + Ts * e
        else:
            tau = ca.fmin(ca.fmax(u, -lim), lim)
            pushing = ca.logic_and(ca.fabs(u) >= lim, ca.sign(e) == ca.sign(u))
            integ_new = integ + Ts * ca.if_else(pushing, 0, e)
        xc_next = ca.vertcat(integ_new, dfilt_new, e)
        return ca.Function("pid_law", [xc, y, r, k], [tau, xc_next, ca.vertcat(e, integ)],
                           ["xc", "y", "r", "k"], ["tau", "xc_next", "diag"])
