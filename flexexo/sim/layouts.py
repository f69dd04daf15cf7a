"""Named layouts of the packed vectors the simulation loop passes around.

The sample graph, the compiled horizon, the Python reference loop, the
packing of inputs and settings, and the result all read these vectors. Each
is described once here, as an ordered list of named blocks, so that no part of
the package writes index arithmetic of its own.

* :data:`INPUT` — one row per sample, known before the run: the reference
  and its derivatives, the sensor noise, the actuator-fault gain and the
  external torques.
* :data:`RECORD` — one row per sample, written by the loop: the state at
  the start of the sample, what the controller measured, the commanded and
  the delivered torque, and the controller's diagnostics.
* :func:`settings` — constant over a run: the plant, friction, sensor
  resolution, torque limit, rate flag and the controller's constants.
* :func:`augmented` — the loop's state: the plant, the controller and the
  rate estimator.
* :data:`STEP` — the inputs of one integration step between samples: the
  plant's state, the held and the external torques, the plant, friction and
  the sample time.

Examples
--------
>>> RECORD.size, RECORD.slice("tau")
(24, slice(16, 18, None))
>>> [name for name, _ in INPUT.blocks]
['r', 'noise', 'gain', 'w']
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Layout", "INPUT", "RECORD", "STEP", "settings", "augmented", "N_PLANT",
           "N_FRICTION"]

#: Length of :meth:`flexexo.model.params.Params.to_vector`.
N_PLANT = 15
#: Two motors' friction coefficients, :meth:`flexexo.sim.disturbances.Friction.vector` twice.
N_FRICTION = 10


@dataclass(frozen=True)
class Layout:
    """An ordered list of named blocks of a packed float vector.

    Parameters
    ----------
    name : str
        What the vector is (for messages).
    blocks : tuple of (str, int)
        Block names and lengths, in order; lengths >= 0.

    Raises
    ------
    ValueError
        If a name repeats or a length is negative.
    """

    name: str
    blocks: tuple

    def __post_init__(self):
        names = [b for b, _ in self.blocks]
        if len(set(names)) != len(names):
            raise ValueError(f"blocks: expected distinct names, got {names}")
        if any(int(n) != n or n < 0 for _, n in self.blocks):
            raise ValueError(f"blocks: expected lengths >= 0, got {list(self.blocks)}")
        object.__setattr__(self, "blocks", tuple((b, int(n)) for b, n in self.blocks))

    @property
    def size(self) -> int:
        """Total length of the vector."""
        return sum(n for _, n in self.blocks)

    def slice(self, name: str) -> slice:
        """Where block ``name`` lies in the vector.

        Parameters
        ----------
        name : str
            A block's name.

        Returns
        -------
        slice

        Raises
        ------
        KeyError
            If there is no such block.
        """
        start = 0
        for b, n in self.blocks:
            if b == name:
                return slice(start, start + n)
            start += n
        raise KeyError(f"{self.name} has no block {name!r}; its blocks are "
                       f"{[b for b, _ in self.blocks]}")

    def split(self, vec) -> dict:
        """The blocks of ``vec`` (its last axis), by name: views for arrays, slices for CasADi.

        Parameters
        ----------
        vec : numpy.ndarray or casadi.SX or casadi.MX
            Of length :attr:`size` along its last axis (CasADi: its rows).

        Returns
        -------
        dict
            ``{name: vec[..., slice]}`` in block order.
        """
        if isinstance(vec, np.ndarray):
            return {b: vec[..., self.slice(b)] for b, _ in self.blocks}
        return {b: vec[self.slice(b)] for b, _ in self.blocks}

    def pack(self, **parts) -> np.ndarray:
        """One vector from its blocks, every block given by name.

        Parameters
        ----------
        **parts : array_like
            One entry per block, of the block's length.

        Returns
        -------
        numpy.ndarray, shape (size,)

        Raises
        ------
        ValueError
            If a block is missing, unknown, or of the wrong length.
        """
        names = [b for b, _ in self.blocks]
        if set(parts) != set(names):
            raise ValueError(f"parts: expected the blocks {names} of {self.name}, got {sorted(parts)}")
        out = []
        for b, n in self.blocks:
            a = np.asarray(parts[b], dtype=float).ravel()
            if a.size != n:
                raise ValueError(f"{b}: expected {n} values for {self.name}, got {a.size}")
            out.append(a)
        return np.concatenate(out) if out else np.zeros(0)


#: One row of the loop's inputs per sample.
INPUT = Layout("input", (("r", 10), ("noise", 4), ("gain", 2), ("w", 4)))

#: One row of the record per sample; it describes the sample's start.
RECORD = Layout("record", (("x", 8), ("y", 8), ("tau", 2), ("tau_applied", 2), ("diag", 4)))

#: The inputs of one integration step, in the order of the step Function's arguments
#: (:func:`flexexo.sim.sample_graph.zoh_step` before its sample time is fixed): the state
#: [rad, rad/s], the held torque and the external torques [N·m], the plant, both motors'
#: friction and the sample time [s].
STEP = Layout("step", (("x", 8), ("tau", 2), ("w", 4), ("plant", N_PLANT),
                       ("friction", N_FRICTION), ("Ts", 1)))

#: Entries of :data:`RECORD`'s ``x`` that are angles, and that are rates (the state order).
ANGLES, RATES = (0, 1, 4, 5), (2, 3, 6, 7)


def settings(n_controller: int) -> Layout:
    """Constant settings of one run, for a controller with ``n_controller`` constants.

    Parameters
    ----------
    n_controller : int
        Length of the controller's :meth:`~flexexo.control.base.Controller.constants`.

    Returns
    -------
    Layout
        ``plant`` (15), ``friction`` (10: both motors), ``resolution`` (4:
        encoder steps [rad]), ``tau_max`` (2 [N·m]), ``velocity`` (1: 1 when
        the rates are estimated, 0 when exact), ``controller``.
    """
    return Layout("settings", (("plant", N_PLANT), ("friction", N_FRICTION), ("resolution", 4),
                               ("tau_max", 2), ("velocity", 1), ("controller", n_controller)))


def augmented(n_controller_state: int, n_estimator_state: int) -> Layout:
    """The loop's state: plant, controller, rate estimator.

    Parameters
    ----------
    n_controller_state : int
        The controller's ``n_state``.
    n_estimator_state : int
        The rate estimator's ``n_state`` (each a vector of 4: one per measured angle).

    Returns
    -------
    Layout
        ``x`` (8), ``xc``, then ``est0``, ``est1``, … (4 each).
    """
    return Layout("augmented", (("x", 8), ("xc", n_controller_state),
                                *((f"est{i}", 4) for i in range(n_estimator_state))))
