"""What acts on the arm besides the controller: motor friction, actuator faults, external torques.

All three are unknown to the controllers; :func:`flexexo.sim.simulation.simulate`
applies them to the simulated plant.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexexo import _validation as v

__all__ = ["Friction", "ActuatorFault", "ExternalTorque"]


@dataclass(frozen=True)
class Friction:
    """Motor-side friction, unknown to the controllers.

    ``τ_f = (Fc + (Fs − Fc)·exp(−(θ̇/vs)²))·tanh(θ̇/eps) + Fv·θ̇`` per motor:
    Coulomb ``Fc``, static (Stribeck peak) ``Fs`` and viscous ``Fv`` friction.
    The sign function is smoothed by ``tanh(θ̇/eps)``, so that the plant stays
    an ordinary differential equation that Runge–Kutta can integrate.

    Parameters
    ----------
    Fc, Fs : float
        Coulomb and static friction torque [N·m], ``Fs >= Fc >= 0``.
    vs : float
        Stribeck velocity [rad/s].
    Fv : float
        Viscous coefficient [N·m·s/rad], on top of the model's known B.
    eps : float
        Smoothing velocity of the sign function [rad/s].
    """

    Fc: float = 0.0
    Fs: float = 0.0
    vs: float = 0.1
    Fv: float = 0.0
    eps: float = 0.05

    def __post_init__(self):
        for name in ("Fc", "Fs", "Fv"):
            object.__setattr__(self, name, v.nonnegative(getattr(self, name), name))
        for name in ("vs", "eps"):
            object.__setattr__(self, name, v.positive(getattr(self, name), name))
        if self.Fs < self.Fc:
            raise ValueError(f"Fs: expected Fs >= Fc = {self.Fc}, got {self.Fs}")

    def vector(self) -> np.ndarray:
        """The coefficients as the vector ``f`` that :meth:`torque` takes.

        Returns
        -------
        numpy.ndarray, shape (5,)
            ``[Fc, Fs, vs, Fv, eps]`` [N·m, N·m, rad/s, N·m·s/rad, rad/s].
        """
        return np.array([self.Fc, self.Fs, self.vs, self.Fv, self.eps])

    @staticmethod
    def torque(dtheta, f, xp=np):
        """Friction torque for motor rate ``dtheta``; ``f`` from :meth:`vector`; ``xp`` numpy or casadi.

        Parameters
        ----------
        dtheta : float, array_like or casadi.SX
            Motor rate θ̇ [rad/s].
        f : (5,) array_like or casadi.SX
            ``[Fc, Fs, vs, Fv, eps]``, as :meth:`vector` returns.
        xp : module
            ``numpy`` or ``casadi``: whose ``exp`` and ``tanh`` are used.

        Returns
        -------
        float, numpy.ndarray or casadi.SX
            τ_f [N·m], shaped like ``dtheta``, with the sign of θ̇: the
            torque the friction takes away from the motor.

        Examples
        --------
        >>> f = Friction(Fc=0.1, Fs=0.1).vector()
        >>> round(float(Friction.torque(1.0, f)), 4)   # 0.1·tanh(20)
        0.1
        """
        Fc, Fs, vs, Fv, eps = f[0], f[1], f[2], f[3], f[4]
        return (Fc + (Fs - Fc) * xp.exp(-(dtheta / vs) ** 2)) * xp.tanh(dtheta / eps) + Fv * dtheta


@dataclass(frozen=True)
class ActuatorFault:
    """From time ``t`` [s], the torque delivered is ``gain`` times the command (per motor).

    Parameters
    ----------
    t : float
        Time the fault starts [s], >= 0; it lasts to the end of the run.
    gain : (2,) tuple of float
        Factor on each motor's commanded torque (dimensionless), applied
        before the torque limit.
    """

    t: float
    gain: tuple = (1.0, 1.5)

    def __post_init__(self):
        object.__setattr__(self, "t", v.nonnegative(self.t, "t"))
        object.__setattr__(self, "gain", tuple(v.as_vector(self.gain, "gain", 2).tolist()))


@dataclass(frozen=True)
class ExternalTorque:
    """A constant external torque [N·m] on ``[q1, q2, θ1, θ2]`` for ``t_start <= t < t_end``.

    Parameters
    ----------
    t_start, t_end : float
        When the torque is on [s], judged at the samples: it is held over
        each sample period that starts inside ``[t_start, t_end)``; ``t_end``
        must be later than ``t_start``.
    torque : (4,) tuple of float
        Torque on the two joints (link side), then on the two motors [N·m].

    Raises
    ------
    ValueError
        If a time is not finite, ``t_end <= t_start`` (an empty or reversed
        window), or ``torque`` does not have 4 finite entries.
    """

    t_start: float
    t_end: float
    torque: tuple

    def __post_init__(self):
        object.__setattr__(self, "t_start", v.finite(self.t_start, "t_start"))
        object.__setattr__(self, "t_end", v.finite(self.t_end, "t_end"))
        if self.t_end <= self.t_start:
            raise ValueError(f"t_end: expected a time after t_start = {self.t_start!r}, "
                             f"got {self.t_end!r}")
        object.__setattr__(self, "torque", tuple(v.as_vector(self.torque, "torque", 4).tolist()))
