r"""Rate estimators for sampled, quantized encoder angles.

A sampled-data controller measures the joint angles every :math:`T_s` seconds
and needs their rates. Two estimators share one small, state-explicit
interface, so that the simulator can string either of them through a numeric
loop (``xp=numpy``) or a CasADi graph (``xp=casadi``):

``n_state``
    number of internal states per channel;
``initial_state(y0, xp)``
    the state at the first sample, given the first measurement ``y0``;
``update(z, y, Ts, xp) -> (z_next, rate)``
    consume the measurement ``y`` of sample *k*, return the state for sample
    *k + 1* and the rate estimate of sample *k*.

A state is a list of ``n_state`` entries, each shaped like the measurement
(``m`` independent channels: a numpy array of shape ``(m,)`` or a CasADi
``(m, 1)`` column). Everything is elementwise, and nothing branches on a
signal value, so the same code builds a symbolic expression.

:class:`LevantDifferentiator`
    Levant's arbitrary-order robust exact differentiator in its recursive form
    (Levant 2003; ``levant2003`` in ``book/references.bib``), sampled with the
    homogeneity-preserving discretization of Livne and Levant (2014;
    ``livne2014``): the Euler step plus the Taylor terms of the higher
    derivative estimates.
:class:`FilteredDifference`
    the backward difference :math:`(y_k - y_{k-1})/T_s` through a first-order
    low-pass filter of time constant :math:`T_f`, discretized exactly.

:func:`estimate` runs either one over a whole sampled signal (numpy only).

References
----------
A. Levant, "Higher-order sliding modes, differentiation and output-feedback
control", *Int. J. Control* 76(9–10), 2003, 924–941.

M. Livne and A. Levant, "Proper discretization of homogeneous
differentiators", *Automatica* 50(8), 2014, 2007–2014.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from flexexo import _validation as v

__all__ = ["LEVANT_LAMBDAS", "LevantDifferentiator", "FilteredDifference", "estimate"]

#: Recursive-form gains :math:`\lambda_0, \dots, \lambda_5` that Levant (2003)
#: gives for orders n <= 5. Order *n* uses :math:`\lambda_n` in the first
#: equation down to :math:`\lambda_0` in the last (so order 1 is the
#: super-twisting differentiator with 1.5 L^(1/2) and 1.1 L).
LEVANT_LAMBDAS = (1.1, 1.5, 2.0, 3.0, 5.0, 8.0)


def _sig(x, alpha, xp):
    """``|x|**alpha * sign(x)``, elementwise, with ``sign(0) = 0``."""
    return xp.power(xp.fabs(x), alpha) * xp.sign(x)


def _zeros_like(y, xp):
    if xp is np:
        return np.zeros(np.shape(y))
    # CasADi simplifies 0*x to a zero of the same shape and type (SX, MX, DM).
    return 0 * y


def _as_float(y, xp):
    """``y`` as floats on the numpy path, refused if not finite (a symbol on the CasADi path)."""
    if xp is not np:
        return y
    try:
        arr = np.asarray(y, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"y: expected real measurements, got {y!r}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"y: expected finite measurements, got {arr.tolist()}")
    return arr


def _check_state(z, n_state):
    if len(z) != n_state:
        raise ValueError(f"z: expected a list of {n_state} state entries, got {len(z)}")


@dataclass(frozen=True)
class LevantDifferentiator:
    r"""Levant's robust exact differentiator of order *n*, recursive form.

    Continuous time (Levant 2003, recursive form), with :math:`f` the signal
    and :math:`z_i` the estimate of :math:`f^{(i)}`:

    .. math::

        \dot z_0 &= v_0,\\
        v_0 &= -\lambda_n L^{1/(n+1)}
               |z_0 - f|^{n/(n+1)} \operatorname{sign}(z_0 - f) + z_1,\\
        \dot z_i &= v_i,\\
        v_i &= -\lambda_{n-i} L^{1/(n+1-i)}
               |z_i - v_{i-1}|^{(n-i)/(n+1-i)}
               \operatorname{sign}(z_i - v_{i-1}) + z_{i+1},\\
        \dot z_n &= -\lambda_0 L \operatorname{sign}(z_n - v_{n-1}),

    solutions understood in Filippov's sense. If :math:`|f^{(n+1)}| \le L`
    the estimates become exact, :math:`z_i = f^{(i)}`, in finite time.

    Sampled version: the discretization rule of Livne and Levant (2014), the
    explicit Euler step plus the Taylor terms of the higher estimates, here
    applied to the recursive form. With :math:`\tau = T_s` and all
    right-hand sides evaluated at sample *k*,

    .. math::

        z_{i,k+1} = z_{i,k} + \tau\, v_{i,k}
                    + \sum_{l=2}^{n-i} \frac{\tau^l}{l!}\, z_{i+l,k},
        \qquad i = 0, \dots, n,

    The Taylor terms make the discrete error dynamics homogeneous under the
    dilation :math:`T_s \to \kappa T_s`, :math:`z_i - f^{(i)} \to
    \kappa^{n+1-i} (z_i - f^{(i)})`, which keeps Levant's asymptotic accuracy
    :math:`|z_i - f^{(i)}| \le \mu_i L T_s^{n+1-i}`. Plain explicit Euler
    (no Taylor terms) is the same scheme for ``order=1``; for ``order >= 2``
    it loses that accuracy (for ``order=2`` the rate error becomes
    :math:`O(T_s)` instead of :math:`O(T_s^2)`, as the tests show), so it is
    not used. With measurement noise of magnitude :math:`\varepsilon` the
    accuracy is :math:`O(L^{i/(n+1)} \varepsilon^{(n+1-i)/(n+1)})`.

    **Which sample each estimate uses.** The state :math:`z_k` holds the
    estimates of :math:`f(t_k), \dots, f^{(n)}(t_k)` and is built from the
    measurements :math:`y_0, \dots, y_{k-1}` (a one-step Taylor prediction,
    as in Livne and Levant). :meth:`update` consumes :math:`y_k` to form
    :math:`z_{k+1}` and returns the rate :math:`z_{1,k}`, which uses samples
    up to :math:`k-1` only; the accuracy bound above is for this estimate.

    Parameters
    ----------
    order : int
        Differentiation order *n* >= 1: the state holds estimates of
        :math:`f, f', \dots, f^{(n)}`.
    L : float or tuple of float
        Bound on :math:`|f^{(n+1)}|`, in (signal unit)/s^(n+1), e.g. rad/s³
        for ``order=2`` on an angle in rad; a tuple (or any 1-D sequence)
        gives one bound per channel (its length must then match the channels
        of the signal).
    lambdas : tuple of float, optional
        :math:`(\lambda_0, \dots, \lambda_n)`, dimensionless, all > 0.
        Default: the published values :data:`LEVANT_LAMBDAS` (1.1, 1.5, 2,
        3, 5, 8), which cover ``order <= 5``; a higher order needs its own.

    Examples
    --------
    >>> d = LevantDifferentiator(order=2, L=1.0)
    >>> d.lambdas
    (1.1, 1.5, 2.0)
    >>> t = np.arange(0.0, 20.0, 0.01)
    >>> rate = estimate(d, np.sin(t), 0.01)
    >>> bool(np.max(np.abs(rate[-500:] - np.cos(t[-500:]))) < 1e-3)
    True
    """

    order: int
    L: float
    lambdas: tuple | None = None

    def __post_init__(self):
        order = self.order
        if isinstance(order, bool) or not isinstance(order, numbers.Integral) or order < 1:
            raise ValueError(f"order: expected an integer >= 1, got {order!r}")
        order = int(order)
        object.__setattr__(self, "order", order)
        if isinstance(self.L, (tuple, list)) or (isinstance(self.L, np.ndarray) and self.L.ndim):
            # One bound per channel: angles of different shafts have different accelerations.
            bounds = v.as_array(self.L, "L", " of positive bounds, one per channel")
            if bounds.ndim != 1:
                raise ValueError("L: expected a positive number or a 1-D sequence of them (one per "
                                 f"channel), got shape {bounds.shape}")
            if bounds.size == 0:
                raise ValueError("L: expected a positive number or a sequence of them, got an empty sequence")
            object.__setattr__(self, "L", tuple(v.positive(x, f"L[{i}]") for i, x in enumerate(self.L)))
        else:
            object.__setattr__(self, "L", v.positive(self.L, "L"))
        if self.lambdas is None:
            if order >= len(LEVANT_LAMBDAS):
                raise ValueError(f"lambdas: expected {order + 1} gains for order {order} "
                                 f"(the published gains cover order <= {len(LEVANT_LAMBDAS) - 1}), "
                                 "got None")
            lambdas = LEVANT_LAMBDAS[:order + 1]
        else:
            try:
                lambdas = tuple(self.lambdas)
            except TypeError as exc:
                raise ValueError(f"lambdas: expected a sequence of {order + 1} positive numbers, "
                                 f"got {self.lambdas!r}") from exc
            if len(lambdas) != order + 1:
                raise ValueError(f"lambdas: expected {order + 1} gains (lambda_0..lambda_{order}), "
                                 f"got {len(lambdas)}")
            lambdas = tuple(v.positive(lam, f"lambdas[{i}]") for i, lam in enumerate(lambdas))
        object.__setattr__(self, "lambdas", lambdas)

    @property
    def n_state(self) -> int:
        """Internal states per channel: the *n* + 1 estimates :math:`z_0..z_n`."""
        return self.order + 1

    @property
    def gains(self) -> tuple:
        r"""Scaled gains :math:`k_i = \lambda_{n-i} L^{1/(n+1-i)}`, *i* = 0..n.

        :math:`k_i` multiplies the injection term of :math:`\dot z_i`; its
        unit is that of ``L`` to the power 1/(n+1-i), e.g. rad^(1/(n+1-i)) /
        s^((n+1)/(n+1-i)) for an angle. :math:`k_n = \lambda_0 L`.
        """
        n = self.order
        L = np.asarray(self.L) if isinstance(self.L, tuple) else self.L
        return tuple(self.lambdas[n - i] * L ** (1.0 / (n + 1 - i)) for i in range(n + 1))

    def initial_state(self, y0, xp=np) -> list:
        """State at the first sample: :math:`z_0 = y_0`, all derivative estimates 0.

        Parameters
        ----------
        y0 : array_like or casadi.SX or casadi.MX
            First measurement, one entry per channel (signal unit).
        xp : module
            ``numpy`` or ``casadi``.

        Returns
        -------
        list
            ``n_state`` entries shaped like ``y0``.
        """
        y0 = _as_float(y0, xp)
        return [y0] + [_zeros_like(y0, xp) for _ in range(self.order)]

    def continuous_rhs(self, z, f, xp=np) -> list:
        r"""Right-hand side :math:`(v_0, \dots, v_{n-1}, \dot z_n)` of the inclusion.

        The discontinuity is evaluated with ``sign(0) = 0``; at a zero
        argument the Filippov set of :math:`\dot z_n` is
        :math:`[-\lambda_0 L, \lambda_0 L]`.

        Parameters
        ----------
        z : list
            ``n_state`` estimates :math:`z_0..z_n`, each shaped like ``f``
            (:math:`z_i` in signal unit/s^i).
        f : array_like or casadi.SX or casadi.MX
            Signal value (signal unit).
        xp : module
            ``numpy`` or ``casadi``.

        Returns
        -------
        list
            :math:`\dot z_i`, *i* = 0..n, in signal unit/s^(i+1).
        """
        _check_state(z, self.n_state)
        n = self.order
        k = self.gains
        if isinstance(self.L, tuple) and xp is not np:
            k = [xp.DM(ki) for ki in k]  # per-channel gains as a CasADi column
        out = []
        target = f
        for i in range(n):
            vi = -k[i] * _sig(z[i] - target, (n - i) / (n + 1 - i), xp) + z[i + 1]
            out.append(vi)
            target = vi  # the next stage differentiates v_i
        out.append(-k[n] * xp.sign(z[n] - target))
        return out

    def update(self, z, y, Ts, xp=np) -> tuple:
        """One sample: consume :math:`y_k`, return :math:`z_{k+1}` and the rate :math:`z_{1,k}`.

        Parameters
        ----------
        z : list
            State :math:`z_k` (estimates at :math:`t_k` from :math:`y_0..y_{k-1}`).
        y : array_like or casadi.SX or casadi.MX
            Measurement :math:`y_k` (signal unit), one entry per channel.
        Ts : float
            Sample time [s] (a numpy array broadcastable with ``y`` is
            accepted on the numpy path).
        xp : module
            ``numpy`` or ``casadi``.

        Returns
        -------
        z_next : list
            State :math:`z_{k+1}`.
        rate : same type as ``y``
            :math:`z_{1,k}`, the estimate of :math:`f'(t_k)` (signal unit/s).
        """
        y = _as_float(y, xp)
        rhs = self.continuous_rhs(z, y, xp)
        n = self.order
        z_next = []
        for i in range(n + 1):
            zi = z[i] + Ts * rhs[i]
            for l in range(2, n - i + 1):
                zi = zi + (Ts ** l / math.factorial(l)) * z[i + l]
            z_next.append(zi)
        return z_next, z[1]

    def derivatives(self, z) -> list:
        r"""All estimates :math:`[z_0, \dots, z_n]` of :math:`f, \dots, f^{(n)}` held by ``z``.

        For the state :math:`z_k` they refer to :math:`t_k` and use
        :math:`y_0..y_{k-1}`; units are signal unit/s^i.

        Parameters
        ----------
        z : list
            A state: ``n_state`` entries, each shaped like the measurement.

        Returns
        -------
        list
            A copy of the list ``z`` (the entries themselves are not copied):
            entry *i* estimates :math:`f^{(i)}`.

        Raises
        ------
        ValueError
            If ``z`` does not have ``n_state`` entries.
        """
        _check_state(z, self.n_state)
        return list(z)


@dataclass(frozen=True)
class FilteredDifference:
    r"""Backward difference through a first-order low-pass filter.

    With :math:`d_k = (y_k - y_{k-1})/T_s` and :math:`\alpha = e^{-T_s/T_f}`,

    .. math::

        r_k = \alpha\, r_{k-1} + (1 - \alpha)\, d_k ,

    the exact (zero-order-hold) discretization of
    :math:`T_f \dot r = d - r` with :math:`d` held at :math:`d_k` over
    :math:`(t_{k-1}, t_k]`. ``Tf = 0`` gives :math:`\alpha = 0`, the plain
    backward difference :math:`r_k = d_k`.

    The estimate :math:`r_k` uses the measurements up to and including
    sample *k*. On a ramp :math:`y = c\,t`, :math:`r_k = c(1 - \alpha^k)`
    from the initial state. On a rate ramp :math:`y = a t^2/2` it lags the
    true rate :math:`a t` in steady state by
    :math:`T_s/2 + T_s\,\alpha/(1 - \alpha) = T_f + T_s^2/(12 T_f) + \dots`
    (:math:`T_s/2` for ``Tf = 0``): half a sample from the difference, the
    rest from the filter.

    Parameters
    ----------
    Tf : float
        Filter time constant [s], >= 0.

    Examples
    --------
    >>> d = FilteredDifference(Tf=0.0)
    >>> estimate(d, np.array([0.0, 1.0, 3.0]), 0.5).tolist()
    [0.0, 2.0, 4.0]
    """

    Tf: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "Tf", v.nonnegative(self.Tf, "Tf"))

    @property
    def n_state(self) -> int:
        """Internal states per channel: previous measurement and previous rate."""
        return 2

    def initial_state(self, y0, xp=np) -> list:
        """State at the first sample: previous measurement ``y0``, rate 0.

        Parameters
        ----------
        y0 : array_like or casadi.SX or casadi.MX
            First measurement (signal unit), one entry per channel.
        xp : module
            ``numpy`` or ``casadi``.

        Returns
        -------
        list
            ``[y_prev, r_prev]``, each shaped like ``y0``.
        """
        y0 = _as_float(y0, xp)
        return [y0, _zeros_like(y0, xp)]

    def update(self, z, y, Ts, xp=np) -> tuple:
        """One sample: consume :math:`y_k`, return ``[y_k, r_k]`` and :math:`r_k`.

        Parameters
        ----------
        z : list
            ``[y_{k-1}, r_{k-1}]``.
        y : array_like or casadi.SX or casadi.MX
            Measurement :math:`y_k` (signal unit).
        Ts : float
            Sample time [s] (a numpy array broadcastable with ``y`` is
            accepted on the numpy path).
        xp : module
            ``numpy`` or ``casadi``.

        Returns
        -------
        z_next : list
            ``[y_k, r_k]``.
        rate : same type as ``y``
            :math:`r_k` (signal unit/s), using samples up to *k*.
        """
        _check_state(z, self.n_state)
        y = _as_float(y, xp)
        d = (y - z[0]) / Ts
        if self.Tf == 0.0:
            rate = d  # exactly the backward difference, no 0*r_prev rounding
        else:
            alpha = xp.exp(-Ts / self.Tf)
            rate = alpha * z[1] + (1 - alpha) * d
        return [y, rate], rate


def estimate(estimator, y, Ts) -> np.ndarray:
    """Run ``estimator`` over a whole sampled signal (numpy, offline).

    Parameters
    ----------
    estimator : LevantDifferentiator or FilteredDifference
        Any object with ``initial_state`` and ``update``.
    y : array_like, shape (N,) or (N, m)
        Samples :math:`y_0..y_{N-1}` (signal unit), ``m`` independent channels.
    Ts : float
        Sample time [s], > 0.

    Returns
    -------
    numpy.ndarray
        Rate estimates (signal unit/s), same shape as ``y``; row *k* is what
        ``update`` returns at sample *k*, starting from
        ``initial_state(y[0])``.

    Examples
    --------
    >>> estimate(FilteredDifference(), [[0.0, 0.0], [0.1, -0.2]], 0.1).tolist()
    [[0.0, 0.0], [1.0, -2.0]]
    """
    if not (hasattr(estimator, "initial_state") and hasattr(estimator, "update")):
        raise ValueError("estimator: expected an object with initial_state and update, "
                         f"got {type(estimator).__name__}")
    Ts = v.positive(Ts, "Ts")
    try:
        arr = np.asarray(y, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"y: expected a real array of shape (N,) or (N, m), got {y!r}") from exc
    if arr.ndim not in (1, 2) or arr.shape[0] < 1 or (arr.ndim == 2 and arr.shape[1] < 1):
        raise ValueError(f"y: expected shape (N,) or (N, m) with N, m >= 1, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("y: expected finite values")
    samples = arr.reshape(arr.shape[0], -1)
    out = np.empty_like(samples)
    z = estimator.initial_state(samples[0])
    for k in range(samples.shape[0]):
        z, out[k] = estimator.update(z, samples[k], Ts)
    return out.reshape(arr.shape)
