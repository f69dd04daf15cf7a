"""What the controller measures: encoders, noise, and how rates are obtained."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexexo import _validation as v

__all__ = ["Sensor"]


@dataclass(frozen=True)
class Sensor:
    """What the controller measures.

    Parameters
    ----------
    counts_per_rev : (4,) tuple of float or None
        Encoder resolution for ``q1, q2, θ1, θ2`` [counts per revolution of
        the measured shaft], each a positive whole number (``4096`` or
        ``4096.0``; a scalar is used for all four); ``None`` for exact angles.
    noise_std : float
        Standard deviation of Gaussian noise added to each angle before
        quantization [rad].
    velocity : {"exact", "difference"} or a rate estimator
        ``"exact"`` gives the controller the true rates; ``"difference"``
        estimates them as ``(y_k − y_{k−1})/Ts`` from the measured angles; a
        :class:`flexexo.control.differentiators.FilteredDifference` or
        :class:`flexexo.control.differentiators.LevantDifferentiator` runs that
        estimator on the measured angles, inside the loop.
    zero_offset : bool
        If true, each encoder's zero lies at a random fraction of a count
        from the true zero (uniform in ±½ count, drawn from ``seed``): an
        incremental encoder is zeroed wherever its count happens to change, so
        the quantization pattern a run sees differs from run to run. Needs
        ``counts_per_rev``.
    seed : int
        Seed of the noise and of the zero offsets.

    Raises
    ------
    ValueError
        If ``counts_per_rev`` is not 4 positive whole numbers (or one, for
        all four), or another field has the wrong type or range.
    """

    counts_per_rev: tuple | None = None
    noise_std: float = 0.0
    velocity: object = "exact"
    zero_offset: bool = False
    seed: int = 0

    def __post_init__(self):
        if self.counts_per_rev is not None:
            try:
                cpr = np.broadcast_to(np.asarray(self.counts_per_rev, dtype=float), (4,))
            except (TypeError, ValueError) as exc:
                raise ValueError(f"counts_per_rev: expected 4 positive counts, "
                                 f"got {self.counts_per_rev!r}") from exc
            if not np.all(np.isfinite(cpr)) or np.any(cpr <= 0):
                raise ValueError(f"counts_per_rev: expected 4 positive counts, got {self.counts_per_rev!r}")
            if np.any(cpr != np.round(cpr)):
                raise ValueError(f"counts_per_rev: expected whole numbers of counts per "
                                 f"revolution, got {self.counts_per_rev!r}")
            object.__setattr__(self, "counts_per_rev", tuple(cpr.tolist()))
        object.__setattr__(self, "noise_std", v.nonnegative(self.noise_std, "noise_std"))
        if isinstance(self.velocity, str) or not hasattr(self.velocity, "update"):
            v.choice(self.velocity, "velocity", {"exact", "difference"})
        if not isinstance(self.zero_offset, bool):
            raise ValueError(f"zero_offset: expected True or False, got {self.zero_offset!r}")
        if self.zero_offset and self.counts_per_rev is None:
            raise ValueError("zero_offset: expected counts_per_rev to be set (an exact "
                             "sensor has no count to be offset by), got counts_per_rev=None")
        if not isinstance(self.seed, (int, np.integer)) or isinstance(self.seed, bool):
            raise ValueError(f"seed: expected an integer, got {self.seed!r}")

    def resolution(self) -> np.ndarray:
        """Angle step of each encoder [rad], 0 where angles are exact.

        Returns
        -------
        numpy.ndarray, shape (4,)
            ``2π / counts_per_rev`` for ``q1, q2, θ1, θ2`` [rad].
        """
        if self.counts_per_rev is None:
            return np.zeros(4)
        return 2 * math.pi / np.asarray(self.counts_per_rev)

    @property
    def random(self) -> bool:
        """Whether runs with different seeds differ (noise or random zero offsets)."""
        return self.noise_std > 0 or self.zero_offset

    def estimator(self):
        """The rate estimator run on the measured angles (a backward difference unless given)."""
        from flexexo.control.differentiators import FilteredDifference

        return self.velocity if hasattr(self.velocity, "update") else FilteredDifference(Tf=0.0)

    def with_seed(self, seed: int) -> "Sensor":
        """The same sensor with another seed.

        Parameters
        ----------
        seed : int
            Seed of the noise and of the zero offsets.

        Returns
        -------
        Sensor
            A copy; ``self`` is unchanged.
        """
        import dataclasses

        return dataclasses.replace(self, seed=seed)

    def describe(self) -> dict:
        """Plain description, for metadata files.

        Returns
        -------
        dict
            The fields, JSON-serializable; a rate estimator given as
            ``velocity`` becomes ``{"type": class name, **fields}``.
        """
        vel = self.velocity
        if not isinstance(vel, str):
            from dataclasses import asdict
            vel = {"type": type(vel).__name__, **_plain(asdict(vel))}
        return {"counts_per_rev": self.counts_per_rev, "noise_std": self.noise_std,
                "velocity": vel, "zero_offset": self.zero_offset, "seed": int(self.seed)}


def _plain(d):
    """Tuples and arrays of a dataclass's fields as lists, for JSON."""
    return {k: (np.asarray(val).tolist() if isinstance(val, (tuple, list, np.ndarray)) else val)
            for k, val in d.items()}
