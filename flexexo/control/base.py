"""What every controller is: :class:`Controller`, a frozen value with one CasADi law.

Every controller is a small object with explicit state, a sample time ``Ts``,
:meth:`~Controller.reset` and :meth:`~Controller.step`. Its law is one CasADi
Function, ``law(xc, y, r, k) -> (tau, xc_next, diag)``, of its state ``xc``,
the measurement ``y`` (an estimate of the state, in the plant's state order),
the reference ``r`` (``[q_r, …, q_r⁽⁴⁾]``, 10 entries) and its constants
``k`` (gains and nominal parameters). :meth:`~Controller.step` evaluates it on
numbers; the compiled simulator strings the same Function over a whole
horizon, so the two paths run one law.

Controllers are frozen values, like :class:`~flexexo.model.params.Params`: their
settings are fixed and checked at construction, and
:meth:`~Controller.replace` gives a new controller with some of them changed,
checked by the same code.
"""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from flexexo import _validation as v
from flexexo.paper import SURFACE_READINGS, surface_gains

__all__ = ["Controller"]



#: Laws built so far, by controller class and structure (see ``Controller.law``).
_LAWS: dict = {}


def _frozen(cls):
    """``cls`` as a frozen dataclass whose assignment errors say to use ``replace``.

    The dataclass's own frozen ``__setattr__`` says only "cannot assign to
    field"; it is removed so that :class:`Controller`'s, which names
    :meth:`~Controller.replace`, applies. The generated ``__init__`` sets the
    fields through ``object.__setattr__`` and is not in its way.
    """
    cls = dataclasses.dataclass(frozen=True, eq=False, repr=False)(cls)
    del cls.__setattr__, cls.__delattr__
    return cls


def _read_only(arr: np.ndarray) -> np.ndarray:
    """A read-only copy of ``arr``: a setting is never shared with the caller's array."""
    out = np.array(arr, dtype=float)
    out.setflags(write=False)
    return out


def _plain(value):
    """A field's value as ``repr`` shows it: arrays as lists."""
    return value.tolist() if isinstance(value, np.ndarray) else value


class Controller:
    """Base class; subclasses are frozen dataclasses defining ``_law_for`` and :meth:`constants`.

    A controller is a value: its settings (gains, surface, λ, exponents, sample
    time, models, …) are fields fixed at construction, checked there, and
    everything the law needs is derived from them. Assigning a setting raises
    :class:`dataclasses.FrozenInstanceError`; :meth:`replace` (or
    ``dataclasses.replace``) gives a new controller with some settings
    changed, checked by the same code as the constructor. Two controllers with
    equal settings are equal and hash alike.

    Only the runtime state of the step-by-step API (:meth:`step`,
    :meth:`reset`) changes after construction; it is not a setting.

    Attributes
    ----------
    kind : str
        Short name used in metadata and on the command line.
    n_state : int
        Length of the controller state.
    Ts : float
        Sample time [s], positive (a field of every subclass).
    state : numpy.ndarray or None
        The state ``xc`` before the next :meth:`step` (read-only); ``None``
        after :meth:`reset`, until the first step sets it by
        :meth:`initial_state`.
    diagnostics : (4,) numpy.ndarray
        ``diag`` of the last :meth:`step` (read-only; see the module
        docstring); zeros after :meth:`reset`.
    """

    #: Short name used in metadata and on the command line.
    kind = "controller"

    # -- to be provided by subclasses ------------------------------------
    n_state = 0

    def constants(self) -> np.ndarray:
        """The numbers the law needs (gains, nominal parameters, the sample time), as one vector.

        Returns
        -------
        numpy.ndarray, shape (n_k,)
            The law's input ``k``; its layout is given by each subclass, and
            it ends with ``Ts`` [s], so that one compiled law serves every
            sample time (the simulation loop reads the sample time there too).
        """
        raise NotImplementedError

    @staticmethod
    def _law_for(structure: tuple) -> ca.Function:
        """The law built from :meth:`structure` alone (so the two can never disagree)."""
        raise NotImplementedError

    def settings(self) -> dict:
        """Plain description of the controller, for metadata files.

        Returns
        -------
        dict
            ``kind`` and every setting, JSON-serializable (arrays as lists,
            models as :meth:`flexexo.model.params.Params.to_dict`).
        """
        raise NotImplementedError

    def structure(self) -> tuple:
        """What the law's graph depends on besides :meth:`constants` (a cache key).

        Returns
        -------
        tuple
            Hashable; two controllers with equal structures share one compiled
            law, whatever their gains and models.
        """
        raise NotImplementedError

    # -- shared ------------------------------------------------------------
    def __setattr__(self, name, value):
        raise dataclasses.FrozenInstanceError(
            f"{type(self).__name__}.{name}: a controller cannot be changed after construction; "
            f"use controller.replace({name}=...) for a new one with another {name}")

    def __delattr__(self, name):
        raise dataclasses.FrozenInstanceError(
            f"{type(self).__name__}.{name}: a controller cannot be changed after construction; "
            f"use controller.replace(...) for a new one")

    def _settings_fields(self) -> list:
        """The names of the settings the constructor takes, in its order (keyword-only last)."""
        fields = [f for f in dataclasses.fields(self) if f.init]
        return [f.name for f in fields if not f.kw_only] + [f.name for f in fields if f.kw_only]

    def replace(self, **changes) -> "Controller":
        """A new controller with some settings changed (unknown names raise).

        Parameters
        ----------
        **changes
            New values of constructor arguments, by name, in the units of the
            class docstring.

        Returns
        -------
        Controller
            Of the same class, built and checked by its constructor, every
            derived quantity (exponents, law) derived again; ``self`` is
            unchanged.

        Raises
        ------
        ValueError
            If a name is not a setting of the class, or a new value fails the
            constructor's checks.

        Examples
        --------
        >>> from flexexo import ISTSMC, Params
        >>> c = ISTSMC.paper(Params.paper())
        >>> c.replace(lam=-0.2).proportional_exponent   # 1 + λ, derived again
        0.8
        """
        names = self._settings_fields()
        unknown = sorted(set(changes) - set(names))
        if unknown:
            raise ValueError(f"{type(self).__name__}.replace: unknown setting(s) {unknown}; "
                             f"expected some of {names}")
        return dataclasses.replace(self, **changes)

    def _checked(self) -> "Controller":
        """``self``, after the constructor's checks once more (raising as the constructor does).

        What runs or is exported is checked by the one validation path, even for
        a controller whose fields were set around it (``object.__setattr__``).
        """
        self.replace()
        return self

    def _key(self) -> tuple:
        return (type(self),) + tuple((f.name, _hashable(getattr(self, f.name)))
                                     for f in dataclasses.fields(self))

    def __eq__(self, other):
        if not isinstance(other, Controller):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self):
        return hash(self._key())

    def __repr__(self):
        items = ", ".join(f"{name}={_plain(getattr(self, name))!r}"
                          for name in self._settings_fields())
        return f"{type(self).__name__}({items})"

    def __getstate__(self):
        # The law is found again from structure() where it is needed: no CasADi graph in pickles.
        return {k: val for k, val in self.__dict__.items() if k != "_law"}

    @staticmethod
    def sample_time_in(k):
        """The sample time [s] in a law's constants ``k``: their last entry (see :meth:`constants`).

        Parameters
        ----------
        k : casadi.SX or casadi.MX
            A column of :meth:`constants` (a symbol, in a graph).

        Returns
        -------
        casadi.SX or casadi.MX
        """
        return k[k.numel() - 1]

    @property
    def law(self) -> ca.Function:
        """``law(xc, y, r, k) -> (tau, xc_next, diag)`` as a CasADi Function.

        Built from :meth:`structure` alone and shared by every controller of that
        structure, so a compiled loop keyed by ``structure()`` can never run
        another law.
        """
        law = self.__dict__.get("_law")
        if law is None:
            key = (type(self).__qualname__, self.structure())
            if key not in _LAWS:
                _LAWS[key] = self._law_for(key[1])
            law = _LAWS[key]
            object.__setattr__(self, "_law", law)  # a cache of what the fields determine
        return law

    @property
    def state(self):
        """The state ``xc`` before the next :meth:`step`, or None after :meth:`reset` (read-only)."""
        return self.__dict__.get("_state")

    @property
    def diagnostics(self) -> np.ndarray:
        """``diag`` of the last :meth:`step` (zeros after :meth:`reset`), read-only."""
        diag = self.__dict__.get("_diagnostics")
        return _read_only(np.zeros(4)) if diag is None else diag

    def initial_state(self, y, r) -> np.ndarray:
        """Controller state before the first sample, given the first measurement and reference.

        Parameters
        ----------
        y : (8,) array_like
            First measurement, in the plant's state order [rad, rad/s].
        r : (10,) array_like
            First reference ``[q_r, …, q_r⁽⁴⁾]`` [rad, …, rad/s⁴].

        Returns
        -------
        numpy.ndarray, shape (n_state,)
            Zeros here (for the sliding-mode controllers, ``z = 0``).
        """
        return np.zeros(self.n_state)

    def reset(self) -> None:
        """Return the controller to its initial state (set at the next :meth:`step`)."""
        # The runtime state of the step-by-step API; the settings stay frozen.
        object.__setattr__(self, "_state", None)
        object.__setattr__(self, "_diagnostics", None)

    def step(self, t: float, y, r) -> np.ndarray:
        """Advance one sample: measurement ``y`` (8,), reference ``r`` (10,) -> torque (2,) [N·m].

        ``t`` [s] is the sample time; the laws here do not depend on it.
        Updates ``state`` and ``diagnostics`` (see Attributes).

        Parameters
        ----------
        t : float
            Time of the sample [s] (unused by the laws here).
        y : (8,) array_like
            Measurement ``[q1, q2, q̇1, q̇2, θ1, θ2, θ̇1, θ̇2]`` [rad, rad/s].
        r : (10,) array_like
            Reference ``[q_r, q̇_r, q̈_r, q_r⁽³⁾, q_r⁽⁴⁾]``, two entries per
            derivative [rad, …, rad/s⁴].

        Returns
        -------
        numpy.ndarray, shape (2,)
            Motor torques to hold until the next sample [N·m].

        Raises
        ------
        ValueError
            If ``y`` or ``r`` has the wrong shape or a non-finite entry.
        """
        y = v.as_vector(y, "y", 8)
        r = v.as_vector(r, "r", 10)
        xc = self.state
        if xc is None:
            xc = self.initial_state(y, r)
        tau, xc, diag = self.law(xc, y, r, self.constants())
        object.__setattr__(self, "_state", _read_only(np.array(xc, dtype=float).ravel()))
        object.__setattr__(self, "_diagnostics", _read_only(np.array(diag, dtype=float).ravel()))
        return np.array(tau, dtype=float).ravel()



def _hashable(value):
    """A field's value as compared and hashed: arrays as tuples."""
    return tuple(value.tolist()) if isinstance(value, np.ndarray) else value


def _check_Ts(Ts) -> float:
    return v.positive(Ts, "Ts")


def _surface_gains(surface):
    # Checked here so that the message names this argument, not surface_gains' own.
    return surface_gains(v.choice(surface, "surface", set(SURFACE_READINGS)))
