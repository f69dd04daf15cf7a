"""Reference trajectories with analytic derivatives up to the fourth order.

The sliding-mode laws need ``q_r``, ``q̇_r``, ``q̈_r``, ``q_r⁽³⁾`` and
``q_r⁽⁴⁾``; each signal here returns all five at once, for a scalar or an
array of times. A :class:`Reference` combines one signal per joint.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexexo import _validation as v

__all__ = ["Constant", "Step", "Sine", "Reference"]


def _times(t) -> np.ndarray:
    """``t`` as a float array of finite times, else a ValueError naming ``t``."""
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"t: expected a real time or array of times [s], got {t!r}") from exc
    bad = ~np.isfinite(arr)
    if bad.any():
        if arr.ndim == 0:
            raise ValueError(f"t: expected a finite time [s], got {float(arr)!r}")
        idx = np.unravel_index(int(np.argmax(bad)), arr.shape)
        raise ValueError(f"t: expected finite times [s], got {int(bad.sum())} non-finite "
                         f"value(s), the first {float(arr[idx])!r} at index "
                         f"{idx[0] if arr.ndim == 1 else idx}")
    return arr


class _Signal:
    def derivatives(self, t) -> np.ndarray:
        """The signal and its first four time derivatives at ``t``.

        Parameters
        ----------
        t : float or array_like
            Time(s) [s].

        Returns
        -------
        numpy.ndarray, shape ``(5,) + shape(t)``
            Row ``k`` is the ``k``-th derivative [rad/sᵏ].

        Raises
        ------
        ValueError
            If ``t`` is not real or not finite (NaN or ±inf).
        """
        raise NotImplementedError

    def before(self, t) -> np.ndarray:
        """Left limits at ``t``: the signal and its derivatives just before ``t``.

        Equal to :meth:`derivatives` wherever the signal is continuous; an
        ideal :class:`Step` at ``t0`` has not yet jumped at ``t0⁻``.

        Parameters
        ----------
        t : float or array_like
            Time(s) [s].

        Returns
        -------
        numpy.ndarray, shape ``(5,) + shape(t)``
            Row ``k`` is the left limit of the ``k``-th derivative [rad/sᵏ].

        Raises
        ------
        ValueError
            If ``t`` is not real or not finite (NaN or ±inf).
        """
        return self.derivatives(t)


@dataclass(frozen=True)
class Constant(_Signal):
    """A constant angle [rad].

    Parameters
    ----------
    value : float
        The angle [rad]; its derivatives are all zero.

    Examples
    --------
    >>> Constant(0.5).derivatives([0.0, 1.0])[:, 1].tolist()
    [0.5, 0.0, 0.0, 0.0, 0.0]
    """

    value: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "value", v.finite(self.value, "value"))

    def derivatives(self, t):
        t = _times(t)
        out = np.zeros((5,) + t.shape)
        out[0] = self.value
        return out


# Coefficients of the degree-9 transition u⁵(126 − 420u + 540u² − 315u³ + 70u⁴),
# which goes from 0 to 1 with its first four derivatives zero at both ends.
_SMOOTH = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
#: Largest |d⁴/du⁴| of the transition on [0, 1] (u = (t − t0)/rise).
_PEAK4 = float(np.abs(_SMOOTH.deriv(4)(np.linspace(0.0, 1.0, 10001))).max())


@dataclass(frozen=True)
class Step(_Signal):
    """A step of ``amplitude`` [rad] at ``t0`` [s].

    Parameters
    ----------
    amplitude : float
        Height of the step [rad].
    t0 : float
        Start time [s].
    rise : float
        0 for an ideal step (all derivatives zero, the value jumps). A
        positive ``rise`` [s] replaces the jump by the degree-9 polynomial
        transition ``u⁵(126 − 420u + 540u² − 315u³ + 70u⁴)``, ``u = (t − t0)/rise``,
        whose first four derivatives vanish at both ends, so that ``q_r⁽⁴⁾``
        stays bounded as the sliding-mode laws require.

    Raises
    ------
    ValueError
        If a field is not finite, ``rise`` is negative, or ``rise`` is so
        short (below about 4e-77 s for a step of one radian) that the fourth
        derivative of the transition overflows a float.

    Examples
    --------
    >>> Step(1.0, rise=0.2).derivatives(0.1)[0]
    np.float64(0.5)
    """

    amplitude: float
    t0: float = 0.0
    rise: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "amplitude", v.finite(self.amplitude, "amplitude"))
        object.__setattr__(self, "t0", v.finite(self.t0, "t0"))
        object.__setattr__(self, "rise", v.nonnegative(self.rise, "rise"))
        # The k-th derivative scales as amplitude / rise^k: it must stay a finite float.
        if self.rise > 0.0:
            try:
                r4 = self.rise**4
            except OverflowError:  # a rise so long that its fourth power is not a float
                r4 = math.inf
            if not (0.0 < r4 < math.inf and abs(self.amplitude) * _PEAK4 / r4 < math.inf):
                raise ValueError(f"rise: expected 0 (a jump) or a rise long enough that the "
                                 f"fourth derivative of the reference, about "
                                 f"{_PEAK4:.3g}·|amplitude|/rise⁴, is a finite number, and short "
                                 f"enough that rise⁴ is a finite float, got {self.rise!r}")

    def derivatives(self, t):
        t = _times(t)
        out = np.zeros((5,) + t.shape)
        if self.rise == 0.0:
            out[0] = np.where(t >= self.t0, self.amplitude, 0.0)
            return out
        u = np.clip((t - self.t0) / self.rise, 0.0, 1.0)
        inside = (t > self.t0) & (t < self.t0 + self.rise)
        poly = _SMOOTH
        for k in range(5):
            vals = poly(u) * self.amplitude / self.rise**k
            out[k] = vals if k == 0 else np.where(inside, vals, 0.0)
            poly = poly.deriv()
        return out

    def before(self, t):
        if self.rise > 0.0:
            return self.derivatives(t)
        t = _times(t)
        out = np.zeros((5,) + t.shape)
        out[0] = np.where(t > self.t0, self.amplitude, 0.0)
        return out


@dataclass(frozen=True)
class Sine(_Signal):
    """``offset + amplitude·sin(omega·t + phase)`` [rad].

    Parameters
    ----------
    amplitude : float
        [rad].
    omega : float
        Angular frequency [rad/s].
    phase : float
        [rad].
    offset : float
        [rad]; added to the signal only, not to its derivatives.
    """

    amplitude: float
    omega: float
    phase: float = 0.0
    offset: float = 0.0

    def __post_init__(self):
        for name in ("amplitude", "omega", "phase", "offset"):
            object.__setattr__(self, name, v.finite(getattr(self, name), name))

    def derivatives(self, t):
        t = _times(t)
        arg = self.omega * t + self.phase
        out = np.empty((5,) + t.shape)
        for k in range(5):
            out[k] = self.amplitude * self.omega**k * np.sin(arg + k * math.pi / 2)
        out[0] += self.offset
        return out


@dataclass(frozen=True)
class Reference:
    """One signal per joint.

    Parameters
    ----------
    joint1, joint2 : Constant, Step or Sine
        Reference angle of each joint [rad].

    Raises
    ------
    ValueError
        If a joint's signal is not a :class:`Constant`, :class:`Step` or
        :class:`Sine`.

    Examples
    --------
    >>> r = Reference(Sine(math.radians(-15), 0.5), Sine(math.radians(20), 0.5))
    >>> r.at(0.0).shape
    (10,)
    """

    joint1: _Signal
    joint2: _Signal

    def __post_init__(self):
        for name in ("joint1", "joint2"):
            if not isinstance(getattr(self, name), _Signal):
                raise ValueError(f"{name}: expected a Constant, Step or Sine, "
                                 f"got {type(getattr(self, name)).__name__}")

    def at(self, t) -> np.ndarray:
        """``[q_r, q̇_r, q̈_r, q_r⁽³⁾, q_r⁽⁴⁾]`` stacked per derivative, two joints each.

        Parameters
        ----------
        t : float or array_like
            Time(s) [s].

        Returns
        -------
        numpy.ndarray, shape (10,) or (len(t), 10)
            ``[q_r1, q_r2, q̇_r1, q̇_r2, …, q_r2⁽⁴⁾]`` [rad, rad/s, …, rad/s⁴];
            in general of shape ``shape(t) + (10,)``.

        Raises
        ------
        ValueError
            If ``t`` is not real or not finite (NaN or ±inf).
        """
        t = _times(t)
        return self._stack(self.joint1.derivatives(t), self.joint2.derivatives(t), t)

    def before(self, t) -> np.ndarray:
        """Left limits, as :meth:`at`: where a run that starts at ``t`` comes from.

        :func:`flexexo.sim.simulation.simulate` starts at rest at ``before(0.0)``, so that a
        step at ``t0 = 0`` is applied at the first sample.

        Parameters
        ----------
        t : float or array_like
            Time(s) [s].

        Returns
        -------
        numpy.ndarray, shape (10,) or (len(t), 10)
            The left limits, in the layout of :meth:`at`.

        Raises
        ------
        ValueError
            If ``t`` is not real or not finite (NaN or ±inf).

        Examples
        --------
        >>> r = Reference(Step(0.3), Constant(0.0))
        >>> float(r.before(0.0)[0]), float(r.at(0.0)[0])
        (0.0, 0.3)
        """
        t = _times(t)
        return self._stack(self.joint1.before(t), self.joint2.before(t), t)

    @staticmethod
    def _stack(a, b, t):
        out = np.stack([a, b], axis=1).reshape((10,) + np.shape(t))
        return np.moveaxis(out, 0, -1)

    def describe(self) -> dict:
        """Plain description for metadata files.

        Returns
        -------
        dict
            ``{"joint1": …, "joint2": …}``, each ``{"type": class name,
            **fields}``.
        """
        return {"joint1": _describe(self.joint1), "joint2": _describe(self.joint2)}


def _describe(sig) -> dict:
    from dataclasses import asdict
    return {"type": type(sig).__name__, **asdict(sig)}
