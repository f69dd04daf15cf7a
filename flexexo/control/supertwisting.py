"""The sliding-mode controllers: ISTSMC (Eq. 9) and STSMC (Eq. 8, its λ = −1/2).

``diag`` holds ``[s1, s2, z1, z2]``: the sliding variable and the integral state.
"""
from __future__ import annotations

import functools
from dataclasses import field

import casadi as ca
import numpy as np

from flexexo import _validation as v
from flexexo.control.base import _check_Ts, Controller, _frozen, _read_only, _surface_gains
from flexexo.control.discretization import _Casadi, DISCRETIZATIONS, _update, update
from flexexo.model.dynamics import casadi_function
from flexexo.model.params import PARAM_NAMES, TABLE1, Params
from flexexo.paper import DEFAULT_SURFACE_READING, TABLE2

__all__ = ["ISTSMC", "STSMC"]


@_frozen
class ISTSMC(Controller):
    """Improved super-twisting controller, Eq. (9): a generalized super-twisting reaching law.

    One law for both sliding-mode controllers of the paper: λ = −1/2 is the
    standard super-twisting algorithm, which :class:`STSMC` (Eq. 8) fixes.

    ``u_m = −k1·|s|^(1+λ)·sign(s) + z``, ``ż = −k2·|s|^(1+2λ)·sign(s)``, and the
    torque ``τ = J K⁻¹ M (c1 ė1 + c2 ė2 + c3 ė3 + q_r⁽⁴⁾ − b − u_m)`` that makes
    ``ṡ = u_m`` for the controller's nominal model (the explicit form of
    Eqs. (8)–(9)). The sliding variable ``s = c1 e1 + c2 e2 + c3 e3 + e4`` and
    the terms q̈, q⁽³⁾, b are computed from the measurement with the nominal
    model ``model``, which may differ from the simulated plant.

    Parameters
    ----------
    c : (3,) array_like
        Surface gains c1, c2, c3 (Eq. 6), positive [1/s³, 1/s², 1/s].
    k1, k2 : float
        Reaching-law gains, positive.
    lam : float
        λ in [−1/2, 0). λ = −1/2 is the standard super-twisting algorithm.
    Ts : float
        Sample time [s].
    model : Params
        The controller's nominal model.
    exponent : float, optional
        Overrides the exponent ``1+λ`` of the proportional term (positive);
        None (default) for ``1+λ``, derived from ``lam`` (a controller
        replaced with another ``lam`` has its ``1+λ``). The exponent in use
        is :attr:`proportional_exponent`.
    discretization : {"euler", "implicit", "proper"}
        How the law is sampled, per joint, with ``h = Ts``, ``p`` the
        proportional exponent, ``q = 1+2λ`` and ``⌈a⌋^e = |a|^e sign(a)``
        (the set-valued sign where ``q = 0``); see
        :mod:`flexexo.control.discretization` for the three cases of each:

        * ``"euler"`` (default, the paper's): ``u_m = −k1⌈s⌋^p + z``,
          ``z⁺ = z − h k2⌈s⌋^q``.
        * ``"implicit"``: the law evaluated at the nominal prediction
          ``s̃ = s + h u_m``: ``u_m = −k1⌈s̃⌋^p + z⁺``, ``z⁺ = z − h k2⌈s̃⌋^q``,
          i.e. ``s̃ + h k1⌈s̃⌋^p + h² k2⌈s̃⌋^q = s + h z``. At λ = −1/2 the
          implicit super-twisting discretization of Brogliato, Polyakov and
          Efimov (IEEE TAC 2020), in closed form; for λ in (−1/2, 0) one
          monotone scalar equation per joint, solved by a fixed number
          (:func:`flexexo.control.discretization.newton_iterations`) of unrolled,
          bracketed Newton steps.
        * ``"proper"``: ``ζ + h k1⌈ζ⌋^p + h² k2⌈ζ⌋^q = s``,
          ``z⁺ = z − h k2⌈ζ⌋^q``, ``u_m = −k1⌈ζ⌋^p + 2z⁺ − z``: at λ = −1/2
          the proper implicit discretization of Seeber and Andritsch
          (Automatica 173, 2025, 112027); for λ in (−1/2, 0) this project's
          extension of it.

    Raises
    ------
    ValueError
        If a surface gain, ``k1``, ``k2``, ``Ts`` or ``exponent`` is not
        positive, ``lam`` is outside [−1/2, 0), ``model`` is not a
        :class:`~flexexo.Params` or ``discretization`` is not one of
        :data:`~flexexo.control.discretization.DISCRETIZATIONS`.

    Notes
    -----
    :meth:`constants` is ``[c1, c2, c3, k1, k2]``, then the parameter
    vector of ``model`` (15), then ``[λ, p, Ts]`` (the proportional exponent,
    the sample time); ``diag`` is ``[s1, s2, z1, z2]``, with ``z`` the
    integral state before the sample's update. Every law reads ``Ts`` from
    these constants, and the explicit law (``"euler"``) λ and p too, so one
    compiled law serves every λ and every sample time; the implicit laws are
    built for their λ (the number of solver steps depends on it) and leave
    λ and p unread.
    """

    kind = "istsmc"
    n_state = 2

    c: np.ndarray
    k1: float
    k2: float
    lam: float
    Ts: float
    model: Params
    exponent: float | None = None
    discretization: str = "euler"

    def __post_init__(self):
        # In the order the arguments are documented; fields normalized through
        # object.__setattr__ (frozen): c a read-only (3,) array, numbers floats.
        set_ = functools.partial(object.__setattr__, self)
        c = v.as_vector(self.c, "c", 3)
        if np.any(c <= 0):
            raise ValueError(f"c: expected positive surface gains, got {c.tolist()}")
        set_("c", _read_only(c))
        set_("k1", v.positive(self.k1, "k1"))
        set_("k2", v.positive(self.k2, "k2"))
        lam = v.finite(self.lam, "lam")
        if not (-0.5 <= lam < 0.0):
            raise ValueError(f"lam: expected a value in [-1/2, 0), got {lam!r}")
        set_("lam", lam)
        if not isinstance(self.model, Params):
            raise ValueError(f"model: expected a flexexo.Params, got {type(self.model).__name__}")
        if self.exponent is not None:
            set_("exponent", v.positive(self.exponent, "exponent"))
        v.choice(self.discretization, "discretization", set(DISCRETIZATIONS))
        set_("Ts", _check_Ts(self.Ts))
        self.reset()

    @property
    def proportional_exponent(self) -> float:
        """``p``, the exponent of the proportional term: ``exponent``, or ``1 + lam`` if None."""
        return 1.0 + self.lam if self.exponent is None else self.exponent

    def constants(self):
        return np.concatenate([self.c, [self.k1, self.k2], self.model.to_vector(),
                               [self.lam, self.proportional_exponent, self.Ts]])

    def settings(self):
        return {"kind": self.kind, "c": self.c.tolist(), "k1": self.k1, "k2": self.k2,
                "lam": self.lam, "exponent": self.proportional_exponent, "Ts": self.Ts,
                "discretization": self.discretization, "model": self.model.to_dict()}

    @classmethod
    def paper(cls, model: Params, Ts: float = TABLE1["Ts"], lam: float | None = None,
              surface: str = DEFAULT_SURFACE_READING, k1: float | None = None,
              k2: float | None = None, **kwargs) -> "ISTSMC":
        """Table 2's ISTSMC gains k1 = 40, k2 = 200, λ = −0.3, each unless given.

        The one way to build the paper's ISTSMC: the reproduction's scenarios,
        the command line and the C export call it.

        Parameters
        ----------
        model : Params
            The controller's nominal model.
        Ts : float
            Sample time [s].
        lam : float, optional
            λ in [−1/2, 0); Table 2's −0.3 by default.
        surface : {"triple_pole", "literal", "fast_triple_pole"}
            As in :meth:`STSMC.paper`: the default is the reproduction's
            Hurwitz reading of c1, c2, c3; ``"literal"`` is unstable.
        k1, k2 : float, optional
            Reaching-law gains; Table 2's by default.
        **kwargs
            Passed to :class:`ISTSMC`: ``exponent``, ``discretization``.

        Returns
        -------
        ISTSMC
            With the surface gains of ``surface``, k1, k2 and λ.

        Raises
        ------
        ValueError
            If ``surface`` is not one of the readings above, or
            :class:`ISTSMC` rejects an argument.
        """
        g = TABLE2["istsmc"]
        return cls(_surface_gains(surface), g["k1"] if k1 is None else k1,
                   g["k2"] if k2 is None else k2, g["lam"] if lam is None else lam, Ts, model,
                   **kwargs)

    def structure(self):
        if self.discretization == "euler":  # λ and p are inputs of the explicit law
            return (self.kind, None, None, "euler")
        return (self.kind, self.lam, self.proportional_exponent, self.discretization)

    @staticmethod
    def _law_for(structure):
        kind, lam, exponent, discretization = structure
        n_p = len(PARAM_NAMES)
        xc, y, r, k = (ca.SX.sym("xc", 2), ca.SX.sym("y", 8), ca.SX.sym("r", 10),
                       ca.SX.sym("k", 8 + n_p))
        c, k1, k2, p, Ts = k[0:3], k[3], k[4], k[5:5 + n_p], Controller.sample_time_in(k)
        z = xc
        s = casadi_function("sliding_variable")(y, r, c, p)
        # ṡ = u_m for the nominal model; the discretization says how u_m and z⁺ follow from s, z
        if discretization == "euler":
            # the same expression as update("euler", ...), with λ and p symbols
            u_m, z_next = _update(_Casadi, "euler", s, z, Ts, k1, k2, k[5 + n_p], k[6 + n_p])
        else:
            u_m, z_next = update(discretization, s, z, Ts, k1, k2, lam, exponent)
        tau = casadi_function("equivalent_control")(y, r, c, u_m, p)
        return ca.Function(f"{kind}_law", [xc, y, r, k], [tau, z_next, ca.vertcat(s, z)],
                           ["xc", "y", "r", "k"], ["tau", "xc_next", "diag"])


@_frozen
class STSMC(ISTSMC):
    """Conventional super-twisting controller, Eq. (8).

    :class:`ISTSMC` with λ = −1/2: ``u_m = −k1·|s|^(1/2)·sign(s) + z``,
    ``ż = −k2·sign(s)``.

    Parameters
    ----------
    c : (3,) array_like
        Surface gains c1, c2, c3 (Eq. 6), positive [1/s³, 1/s², 1/s].
    k1, k2 : float
        Reaching-law gains, positive.
    Ts : float
        Sample time [s].
    model : Params
        The controller's nominal model.
    paper_exponent : bool
        False (default): the standard super-twisting law, ``|s|^(1/2)``.
        True: Eq. (8) as printed, ``|s|^1`` (recorded in the errata).
    discretization : {"euler", "implicit", "proper"}
        How the law is sampled (see :class:`ISTSMC`), keyword only;
        ``"euler"``, the paper's explicit Euler, by default.

    Attributes
    ----------
    lam : float
        −1/2, fixed by the class: not an argument, and
        :meth:`~flexexo.control.base.Controller.replace` refuses it.
    exponent : float or None
        1.0 with ``paper_exponent``, else None (the proportional exponent is
        then ``1+λ = 1/2``); derived from ``paper_exponent``, not an argument.
    """

    kind = "stsmc"

    c: np.ndarray
    k1: float
    k2: float
    Ts: float
    model: Params
    lam: float = field(default=-0.5, init=False)
    exponent: float | None = field(default=None, init=False)
    paper_exponent: bool = False
    discretization: str = field(default="euler", kw_only=True)

    def __post_init__(self):
        if not isinstance(self.paper_exponent, (bool, np.bool_)):
            raise ValueError(f"paper_exponent: expected True or False, got {self.paper_exponent!r}")
        object.__setattr__(self, "paper_exponent", bool(self.paper_exponent))
        object.__setattr__(self, "exponent", 1.0 if self.paper_exponent else None)
        super().__post_init__()

    @classmethod
    def paper(cls, model: Params, Ts: float = TABLE1["Ts"], surface: str = DEFAULT_SURFACE_READING,
              k1: float | None = None, k2: float | None = None, **kwargs) -> "STSMC":
        """Table 2's STSMC gains k1 = 40, k2 = 200, each unless given.

        The one way to build the paper's STSMC: the reproduction's scenarios,
        the command line and the C export call it.

        Parameters
        ----------
        model : Params
            The controller's nominal model.
        Ts : float
            Sample time [s].
        surface : {"triple_pole", "literal", "fast_triple_pole"}
            Reading of Table 2's surface gains, see
            :func:`flexexo.paper.surface_gains`. The default keeps c1 = 50 and
            places the three poles of the sliding dynamics at −50^(1/3); the
            literal c1 = 50, c2 = c3 = 1 gives an unstable surface.
        k1, k2 : float, optional
            Reaching-law gains; Table 2's by default.
        **kwargs
            Passed to :class:`STSMC`.

        Returns
        -------
        STSMC
            With the surface gains of ``surface``, k1 = 40, k2 = 200.

        Raises
        ------
        ValueError
            If ``surface`` is not one of the readings above, or
            :class:`STSMC` rejects an argument.

        Examples
        --------
        >>> import math
        >>> from flexexo import Params, Reference, Sine, simulate
        >>> p = Params.paper()
        >>> ref = Reference(Sine(math.radians(-15), 0.5), Sine(math.radians(20), 0.5))
        >>> res = simulate(p, STSMC.paper(p), ref, T=20.0)   # Case 4, everything known
        >>> late = res.t >= 2.0                               # after the start-up transient
        >>> res.status, bool(math.degrees(abs(res.error[late]).max()) < 0.5)
        ('ok', True)
        """
        g = TABLE2["stsmc"]
        return cls(_surface_gains(surface), g["k1"] if k1 is None else k1,
                   g["k2"] if k2 is None else k2, Ts, model, **kwargs)

    def settings(self):
        return {**super().settings(), "paper_exponent": self.paper_exponent}
