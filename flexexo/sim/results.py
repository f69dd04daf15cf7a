"""One closed-loop run as data: :class:`SimulationResult`, its NPZ file and its CSV."""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["SimulationResult", "SimulationResultList", "load_result", "STATE_LABELS",
           "STATE_UNITS", "DIAG_LABELS", "LOAD_LIMIT"]

#: The default bound on what :func:`load_result` may allocate [bytes]: the arrays' sizes as
#: their headers declare them, summed, before any is read. 2 GiB is about 7.6 million
#: samples, far beyond any run of the reproduction (its longest keeps 10⁵).
LOAD_LIMIT = 2 ** 31


#: Names and units of the state vector's entries, in the plant's state order.
STATE_LABELS = ("q1", "q2", "dq1", "dq2", "theta1", "theta2", "dtheta1", "dtheta2")
#: Units of :data:`STATE_LABELS`.
STATE_UNITS = ("rad", "rad", "rad/s", "rad/s", "rad", "rad", "rad/s", "rad/s")

#: Names and units of a result's four diagnostics (``diag``), by the controller's family:
#: the sliding variable ``s`` and the reaching law's integral state ``z``, or PID's error
#: and its integral.
DIAG_LABELS = {
    "sliding": (("s1", "rad/s³"), ("s2", "rad/s³"), ("z1", "rad/s⁴"), ("z2", "rad/s⁴")),
    "pid": (("e1", "rad"), ("e2", "rad"), ("I1", "rad·s"), ("I2", "rad·s")),
}


def _diag_labels_of(meta) -> tuple:
    """The diagnostics' labels a run's metadata implies: PID's for ``kind == "pid"``.

    For results that do not carry their labels: read from files (whose format
    stores the controller's settings, not the labels) or made by hand.
    """
    controller = meta.get("controller") if isinstance(meta, dict) else None
    kind = controller.get("kind") if isinstance(controller, dict) else None
    return DIAG_LABELS["pid" if kind == "pid" else "sliding"]


@dataclass(frozen=True)
class SimulationResult:
    """One closed-loop run, sampled at the controller's instants.

    Attributes
    ----------
    t : (N,) array
        Sample times [s].
    x : (N, 8) array
        Plant state at each sample.
    y : (N, 8) array
        What the controller measured.
    tau : (N, 2) array
        Commanded torque, held over the sample [N·m].
    tau_applied : (N, 2) array
        Torque delivered (after saturation and actuator faults) [N·m].
    ref : (N, 10) array
        Reference and its four derivatives.
    diag : (N, 4) array
        ``[s, z]`` for sliding-mode controllers, ``[e, ∫e]`` for PID.
    status : str
        ``"ok"``; ``"diverged"`` if the state went non-finite or left the
        bounds (the arrays then stop at the last sample inside them); or
        ``"lost"`` if the run met its loss criterion (``meta["loss"]``, see
        :class:`flexexo.sim.loss.LossCriterion`; the arrays stop before the
        sample at which the loss was declared).
    message : str
        Human-readable account of the run's end.
    meta : dict
        Settings of the run (plant, controller, sensor, …, package version).
    diag_labels : tuple of (str, str)
        Name and unit of each column of ``diag`` (:data:`DIAG_LABELS`): they
        decide whether the result has ``s`` and ``z``. Given by the loop that
        made the result; when omitted (a file, a result built by hand), the
        labels the controller's kind in ``meta`` implies.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    tau: np.ndarray
    tau_applied: np.ndarray
    ref: np.ndarray
    diag: np.ndarray
    status: str
    message: str
    meta: dict = field(default_factory=dict)
    diag_labels: tuple | None = None

    def __post_init__(self):
        labels = _diag_labels_of(self.meta) if self.diag_labels is None else self.diag_labels
        labels = tuple((str(name), str(unit)) for name, unit in labels)
        if len(labels) != 4:
            raise ValueError(f"diag_labels: expected four (name, unit) pairs, got {labels!r}")
        object.__setattr__(self, "diag_labels", labels)

    def _diag(self, *names):
        """The columns of ``diag`` labelled ``names``, or None if the result has none such."""
        have = [name for name, _ in self.diag_labels]
        if not all(n in have for n in names):
            return None
        return self.diag[:, [have.index(n) for n in names]]

    @property
    def q(self):
        return self.x[:, 0:2]

    @property
    def dq(self):
        return self.x[:, 2:4]

    @property
    def theta(self):
        return self.x[:, 4:6]

    @property
    def dtheta(self):
        return self.x[:, 6:8]

    @property
    def q_ref(self):
        return self.ref[:, 0:2]

    @property
    def error(self):
        """Joint tracking error ``q_r − q`` [rad]."""
        return self.ref[:, 0:2] - self.x[:, 0:2]

    @property
    def s(self):
        """Sliding variable (sliding-mode controllers), else None: as ``diag_labels`` say."""
        return self._diag("s1", "s2")

    @property
    def z(self):
        """Integral state of the reaching law (sliding-mode controllers), else None."""
        return self._diag("z1", "z2")

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def stopped_at(self) -> float | None:
        """When the run stopped [s], the time its message names; None if it completed.

        A lost run: the time its loss was declared (``meta["lost"]["t"]``). A diverged run:
        the first sample outside the bounds (``meta["diverged"]["t"]``; for files written
        before that was recorded, the sample after the last one kept).
        """
        if self.ok:
            return None
        for key in ("lost", "diverged"):
            if isinstance(self.meta.get(key), dict) and "t" in self.meta[key]:
                return float(self.meta[key]["t"])
        every = self.meta.get("record_every", 1)
        return float(self.t[-1] + every * self.meta["Ts"]) if len(self.t) else 0.0

    _ARRAYS = ("t", "x", "y", "tau", "tau_applied", "ref", "diag")

    def columns(self) -> dict:
        """Every recorded signal as a labelled column: ``{"name [unit]": (N,) array}``.

        The names follow the state order ``x = [q1, q2, q̇1, q̇2, θ1, θ2, θ̇1,
        θ̇2]``; ``y_*`` are the measurements, ``tau_*`` the commanded and
        ``tau_applied_*`` the delivered torques, ``qr*`` the reference and its
        derivatives, and ``diag_*`` the controller's diagnostics (``s, z`` for
        the sliding-mode laws, ``e, ∫e`` for PID).

        Returns
        -------
        dict
            Column name with unit → array over the samples.
        """
        out = {}
        for prefix, arr in (("", self.x), ("y_", self.y)):
            for name, unit, j in zip(STATE_LABELS, STATE_UNITS, range(8)):
                out[f"{prefix}{name} [{unit}]"] = arr[:, j]
        for j in (0, 1):
            out[f"tau{j + 1} [N·m]"] = self.tau[:, j]
        for j in (0, 1):
            out[f"tau_applied{j + 1} [N·m]"] = self.tau_applied[:, j]
        units = ("rad", "rad/s", "rad/s²", "rad/s³", "rad/s⁴")
        for k in range(5):
            for j in (0, 1):
                out[f"qr{j + 1}_d{k} [{units[k]}]"] = self.ref[:, 2 * k + j]
        for j, (name, unit) in enumerate(self.diag_labels):
            out[f"diag_{name} [{unit}]"] = self.diag[:, j]
        return out

    def to_pandas(self):
        """The run as a pandas DataFrame indexed by time [s], one labelled column per signal.

        Returns
        -------
        pandas.DataFrame
            Columns as :meth:`columns`; ``attrs`` holds ``status``,
            ``message`` and ``meta``.

        Raises
        ------
        ImportError
            If pandas is not installed (it is not a dependency of flexexo).
        """
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError("SimulationResult.to_pandas: expected pandas to be installed "
                              "(pip install pandas)") from exc
        df = pd.DataFrame(self.columns(), index=pd.Index(self.t, name="t [s]"))
        df.attrs.update(status=self.status, message=self.message, meta=self.meta)
        return df

    def plot(self, joints=(0, 1), *, label: str = "run", ax=None, title: str | None = None):
        """The run's joint angles against the reference, its errors and its torques.

        One column of three panels per joint (:func:`flexexo.sim.plots.plot_runs`):
        the angle and the reference [deg], the error ``q_r − q`` [deg], and the
        commanded torque [N·m]; a run that was lost or diverged is marked where
        it stopped.

        Parameters
        ----------
        joints : sequence of {0, 1}
            The joints to draw (0 for joint 1), one column each.
        label : str
            The run's legend entry.
        ax : (3, len(joints)) array of matplotlib Axes, optional
            Where to draw; a new figure by default.
        title : str, optional
            Title of the figure.

        Returns
        -------
        numpy.ndarray of matplotlib.axes.Axes, shape (3, len(joints))
            The panels; ``ax[0, 0].figure`` is the figure.

        Raises
        ------
        ValueError
            If a joint is not 0 or 1, or ``ax`` has another shape.

        Examples
        --------
        >>> from flexexo import Params, ISTSMC, Reference, Sine, simulate
        >>> p = Params.paper()
        >>> res = simulate(p, ISTSMC.paper(p), Reference(Sine(-0.26, 0.5), Sine(0.35, 0.5)), T=1.0)
        >>> ax = res.plot()
        >>> ax.shape, [line.get_label() for line in ax[0, 0].get_lines()]
        ((3, 2), ['reference', 'run'])
        """
        return _plot_grid([self], [label], joints, ax, title)

    def to_csv(self, path) -> Path:
        """Write :meth:`columns` as CSV (a header line of names with units, then one row per sample).

        Parameters
        ----------
        path : path-like
            File name ending in ``.csv``.

        Returns
        -------
        pathlib.Path
        """
        path = Path(path)
        if path.suffix != ".csv":
            raise ValueError(f"path: expected a file name ending in .csv, got {str(path)!r}")
        cols = {"t [s]": self.t, **self.columns()}
        import os
        import secrets

        tmp = path.with_name(f".{path.name}.{secrets.token_hex(6)}.part")  # unique per writer
        try:
            np.savetxt(tmp, np.column_stack(list(cols.values())), delimiter=",",
                       header=",".join(cols), comments="", fmt="%.17g")
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        return path

    def save(self, path) -> Path:
        """Write the run to an NPZ file: the arrays plus ``meta`` as JSON.

        The file holds the float64 arrays ``t, x, y, tau, tau_applied, ref,
        diag`` and a 0-d string array ``meta_json``, the JSON object
        ``{"format": "flexexo.result/1", "meta": …, "status": …, "message": …}``.
        It is written to a temporary file of its own in the same folder (a
        hidden name ``.<name>.<random>.part``, created exclusively, so that
        concurrent saves to one path never share it) and then renamed onto
        ``path`` with ``os.replace``: a reader sees the old file or the
        new one, never a half-written one, and the last save to finish wins.
        On any failure the temporary file is removed.

        Parameters
        ----------
        path : str or path-like
            File name, ending in ``.npz``; its folder must exist.

        Returns
        -------
        pathlib.Path
            ``path``.

        Raises
        ------
        ValueError
            If ``path`` does not end in ``.npz``, or ``meta`` cannot be
            written as JSON.
        OSError
            If the file cannot be written (its folder is missing or is not a
            folder, the disk is full, …); the error names ``path`` (as its
            ``filename``), never the temporary file.
        """
        import os
        import secrets

        path = Path(path)
        if path.suffix != ".npz":
            raise ValueError(f"path: expected a file name ending in .npz, got {str(path)!r}")
        info = {"format": _RESULT_FORMAT, "meta": self.meta, "status": self.status,
                "message": self.message}
        try:
            text = json.dumps(info, sort_keys=True)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"meta: expected JSON-serializable settings to save to "
                             f"{str(path)!r}, got an error: {exc}") from None
        arrays = {k: getattr(self, k) for k in self._ARRAYS}
        name = tmp = None  # tmp: set only once this call has created the file
        try:
            for _ in range(100):
                name = path.with_name(f".{path.name}.{secrets.token_hex(6)}.part")
                try:
                    # 0o666 and the umask, as for any new file (mkstemp would give 0o600).
                    fd = os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL
                                 | getattr(os, "O_BINARY", 0), 0o666)
                except FileExistsError:
                    continue
                tmp = name
                break
            else:
                raise FileExistsError(17, "no free temporary name next to the file")
            with os.fdopen(fd, "wb") as f:
                np.savez(f, **arrays, meta_json=np.array(text))
            os.replace(tmp, path)
        except BaseException as exc:
            if tmp is not None:
                try:
                    os.unlink(tmp)
                except OSError:
                    pass
            if not isinstance(exc, OSError):
                raise
            why = exc.strerror or str(exc)
            for temp in {str(n) for n in (name, tmp) if n is not None}:
                why = why.replace(temp, str(path))
            msg = f"SimulationResult.save could not write the file ({why})"
            if exc.errno is None:
                raise OSError(f"{msg}: {str(path)!r}") from None
            raise OSError(exc.errno, msg, str(path)) from None
        return path


def _plot_grid(results, labels, joints, ax, title):
    """:func:`flexexo.sim.plots.plot_runs` of ``results``: three panels per joint, a column each."""
    import matplotlib.pyplot as plt

    from flexexo.sim.plots import plot_runs

    joints = list(joints)
    if not joints or any(j not in (0, 1) for j in joints):
        raise ValueError(f"joints: expected a sequence of 0 and 1, got {joints!r}")
    if ax is None:
        _, ax = plt.subplots(3, len(joints), figsize=(5 * len(joints), 7), sharex=True,
                             squeeze=False)
    ax = np.asarray(ax, dtype=object).reshape(3, -1) if np.size(ax) == 3 * len(joints) else None
    if ax is None:
        raise ValueError(f"ax: expected a (3, {len(joints)}) array of Axes")
    for col, j in enumerate(joints):
        plot_runs(results, labels, joint=j, ax=ax[:, col])
    if title:
        ax[0, 0].figure.suptitle(title)
    return ax


class SimulationResultList(list):
    """The runs of a batch: a list of :class:`SimulationResult`, with plots and a table.

    It is a list (indexing, ``len``, iteration and equality as a list's; a
    slice is a :class:`SimulationResultList` too), and adds the runs' statuses
    at a glance, :meth:`plot` and :meth:`to_pandas`, in the manner of
    python-control's ``TimeResponseList``.

    Parameters
    ----------
    results : iterable of SimulationResult
        The runs, in order.

    Raises
    ------
    ValueError
        If an item is not a SimulationResult.

    Examples
    --------
    >>> import dataclasses
    >>> from flexexo import Params, ISTSMC, Reference, Sine, simulate_batch
    >>> p = Params.paper()
    >>> arms = [dataclasses.replace(p, m2=p.m2 * f) for f in (1.0, 1.1)]
    >>> r = Reference(Sine(-0.26, 0.5), Sine(0.35, 0.5))
    >>> runs = simulate_batch(arms, ISTSMC.paper(p), r, T=1.0, workers=1)
    >>> runs
    SimulationResultList(2 runs: 2 ok)
    >>> runs.statuses, len(runs[0].t)
    (['ok', 'ok'], 100)
    """

    def __init__(self, results=()):
        super().__init__(results)
        for i, r in enumerate(self):
            if not isinstance(r, SimulationResult):
                raise ValueError(f"results: expected SimulationResult items, got "
                                 f"{type(r).__name__} at index {i}")

    def __getitem__(self, index):
        got = super().__getitem__(index)
        return SimulationResultList(got) if isinstance(index, slice) else got

    @property
    def statuses(self) -> list:
        """Each run's ``status`` (``"ok"``, ``"lost"`` or ``"diverged"``), in order."""
        return [r.status for r in self]

    @property
    def ok(self) -> bool:
        """Whether every run completed."""
        return all(r.ok for r in self)

    def __repr__(self):
        counts = {}
        for status in self.statuses:
            counts[status] = counts.get(status, 0) + 1
        parts = ", ".join(f"{k} {s}" for s, k in counts.items())
        return f"SimulationResultList({len(self)} run{'' if len(self) == 1 else 's'}" \
               f"{': ' + parts if parts else ''})"

    def plot(self, joints=(0, 1), *, labels=None, ax=None, title: str | None = None):
        """Every run's angles, errors and torques, one column of three panels per joint.

        Parameters
        ----------
        joints : sequence of {0, 1}
            The joints to draw (0 for joint 1).
        labels : sequence of str, optional
            One legend entry per run; ``"run 0"``, ``"run 1"``, … by default.
        ax : (3, len(joints)) array of matplotlib Axes, optional
            Where to draw; a new figure by default.
        title : str, optional
            Title of the figure.

        Returns
        -------
        numpy.ndarray of matplotlib.axes.Axes, shape (3, len(joints))

        Raises
        ------
        ValueError
            If the list is empty, ``labels`` does not hold one label per run,
            or a joint is not 0 or 1.
        """
        labels = [f"run {i}" for i in range(len(self))] if labels is None else list(labels)
        return _plot_grid(list(self), labels, joints, ax, title)

    def to_pandas(self):
        """The runs as one pandas DataFrame indexed by (run, time [s]).

        Returns
        -------
        pandas.DataFrame
            The columns of :meth:`SimulationResult.columns`, a ``run`` index
            level (the position in the list) over ``t [s]``; ``attrs`` holds
            the runs' ``statuses`` and ``messages``.

        Raises
        ------
        ImportError
            If pandas is not installed.
        """
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError("SimulationResultList.to_pandas: expected pandas to be installed "
                              "(pip install pandas)") from exc
        frames = [pd.DataFrame(r.columns(), index=pd.Index(r.t, name="t [s]")) for r in self]
        if not frames:
            return pd.DataFrame()
        df = pd.concat(frames, keys=range(len(frames)), names=["run", "t [s]"])
        df.attrs.update(statuses=self.statuses, messages=[r.message for r in self])
        return df


#: Format tag that :meth:`SimulationResult.save` writes into ``meta_json``.
_RESULT_FORMAT = "flexexo.result/1"

#: Trailing shape of each array of a result file, after its N samples.
_RESULT_SHAPES = {"t": (), "x": (8,), "y": (8,), "tau": (2,), "tau_applied": (2,),
                  "ref": (10,), "diag": (4,)}


def _declared_bytes(path, bad) -> int:
    """The bytes the archive's arrays declare in their headers, read without inflating them."""
    import zipfile
    import zlib

    fmt = np.lib.format
    readers = {(1, 0): fmt.read_array_header_1_0, (2, 0): fmt.read_array_header_2_0}
    total = 0
    with zipfile.ZipFile(path) as zf:
        for info in zf.infolist():
            if not info.filename.endswith(".npy"):
                continue  # np.load reads such members as bytes: refused below as not arrays
            name = info.filename[:-4]
            try:
                with zf.open(info) as fh:
                    version = fmt.read_magic(fh)
                    if version not in readers:
                        raise bad(f"has array {name!r} in .npy format "
                                  f"{version[0]}.{version[1]}, expected 1.0 or 2.0")
                    shape, _, dtype = readers[version](fh)
            except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, KeyError) as exc:
                if isinstance(exc, ValueError) and str(exc).startswith("path: "):
                    raise
                raise bad(f"is truncated or corrupt: its array {name!r} cannot be read "
                          f"({type(exc).__name__}: {exc})") from exc
            total += int(np.prod(shape, dtype=object)) * dtype.itemsize
    return total


def load_result(path, max_bytes: int = LOAD_LIMIT) -> SimulationResult:
    """Read a run written by :meth:`SimulationResult.save`, checking the file first.

    The file must be a complete NPZ archive holding exactly the arrays of
    :meth:`SimulationResult.save`, all float64 with consistent shapes (``t``
    (N,), ``x`` and ``y`` (N, 8), ``tau`` and ``tau_applied`` (N, 2), ``ref``
    (N, 10), ``diag`` (N, 4)), and a ``meta_json`` string holding a JSON
    object with ``meta`` (an object), ``status`` (``"ok"``,
    ``"diverged"`` or ``"lost"``), ``message`` (a string) and ``format``
    (``"flexexo.result/1"``). Files written before the format was recorded
    have no ``format`` and are read as version 1; any other ``format`` is
    refused. Nothing is unpickled (``allow_pickle=False``).

    Parameters
    ----------
    path : str or path-like
        The ``.npz`` file.
    max_bytes : int
        The most the arrays may take in memory [bytes], summed as their
        headers declare them; checked before anything is inflated, so a small
        compressed file that would inflate past it is refused, not read.

    Returns
    -------
    SimulationResult
        Arrays, ``status``, ``message`` and ``meta`` as saved (``meta`` back
        from JSON: tuples come back as lists).

    Raises
    ------
    ValueError
        If ``path`` is not a regular file, or is empty, not an NPZ (zip)
        archive, truncated or corrupt, lacks an array or has an extra one,
        has an array of another dtype or shape, or its ``meta_json`` is
        missing, not valid JSON, not of the layout above or of an unknown
        format version, or its arrays would take more than ``max_bytes``. One
        error, naming the file and what is wrong.
    """
    import zipfile
    import zlib

    path = Path(path)

    def bad(problem):
        return ValueError(f"path: expected a result file written by SimulationResult.save, "
                          f"got {str(path)!r}, which {problem}")

    if not path.is_file():
        raise bad("does not exist" if not path.exists() else "is not a regular file")
    with open(path, "rb") as f:
        head = f.read(4)
    if not head:
        raise bad("is empty")
    if not zipfile.is_zipfile(path):
        if head == b"PK\x03\x04":
            raise bad("is truncated or corrupt (a zip archive without its central directory)")
        raise bad("is not an NPZ (zip) archive")
    unreadable = (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, KeyError)
    if (isinstance(max_bytes, bool) or not isinstance(max_bytes, (int, np.integer))
            or max_bytes < 1):
        raise ValueError(f"max_bytes: expected a positive integer, got {max_bytes!r}")
    try:
        declared = _declared_bytes(path, bad)
    except unreadable as exc:
        if isinstance(exc, ValueError) and str(exc).startswith("path: "):
            raise
        raise bad(f"cannot be opened as an NPZ archive ({type(exc).__name__}: {exc})") from exc
    if declared > max_bytes:
        raise bad(f"declares arrays of {declared:,} bytes, more than max_bytes = {max_bytes:,} "
                  f"(pass a larger max_bytes to read it)")
    try:
        data = np.load(path, allow_pickle=False)
    except unreadable as exc:
        raise bad(f"cannot be opened as an NPZ archive ({type(exc).__name__}: {exc})") from exc
    with data:
        if not isinstance(data, np.lib.npyio.NpzFile):  # pragma: no cover - is_zipfile said zip
            raise bad("is not an NPZ (zip) archive")
        wanted = set(SimulationResult._ARRAYS) | {"meta_json"}
        missing, extra = sorted(wanted - set(data.files)), sorted(set(data.files) - wanted)
        if missing:
            raise bad(f"lacks the array(s) {missing}")
        if extra:
            raise bad(f"has unexpected array(s) {extra}")
        arrays = {}
        for k in sorted(wanted):
            try:
                arrays[k] = data[k]
            except unreadable as exc:
                raise bad(f"is truncated or corrupt: its array {k!r} cannot be read "
                          f"({type(exc).__name__}: {exc})") from exc
            if not isinstance(arrays[k], np.ndarray):
                raise bad(f"holds {k!r} as a plain file, not a NumPy array")
    meta_json = arrays.pop("meta_json")
    for k, tail in _RESULT_SHAPES.items():
        a = arrays[k]
        if a.dtype != np.float64:
            raise bad(f"has array {k!r} of dtype {a.dtype}, expected float64")
        n = arrays["t"].shape[0] if arrays["t"].ndim == 1 else None
        want = "(N,)" if k == "t" else f"(N, {tail[0]}) with N = {n} samples as t"
        if (k == "t" and a.ndim != 1) or (k != "t" and a.shape != (n,) + tail):
            raise bad(f"has array {k!r} of shape {a.shape}, expected {want}")
    if meta_json.shape != () or meta_json.dtype.kind != "U":
        raise bad(f"has meta_json of dtype {meta_json.dtype} and shape {meta_json.shape}, "
                  f"expected a 0-d string array")
    try:
        info = json.loads(str(meta_json))
    except (ValueError, RecursionError) as exc:
        raise bad(f"has meta_json that is not valid JSON ({type(exc).__name__}: {exc})") from None
    if not isinstance(info, dict):
        raise bad(f"has meta_json holding a JSON {type(info).__name__}, expected an object "
                  f"with keys 'meta', 'status', 'message' and 'format'")
    keys = {"meta", "status", "message"}
    missing, extra = sorted(keys - set(info)), sorted(set(info) - keys - {"format"})
    if missing or extra:
        raise bad(f"has meta_json with keys {sorted(info)}, expected 'meta', 'status', "
                  f"'message' and 'format' (missing {missing}, unexpected {extra})")
    fmt = info.get("format", _RESULT_FORMAT)  # files without it predate it: version 1
    if fmt != _RESULT_FORMAT:
        raise bad(f"has format {fmt!r}, expected {_RESULT_FORMAT!r} (written by another "
                  f"version of flexexo?)")
    if not isinstance(info["meta"], dict):
        raise bad(f"has meta of JSON type {type(info['meta']).__name__}, expected an object")
    if info["status"] not in ("ok", "diverged", "lost"):
        raise bad(f"has status {info['status']!r}, expected 'ok', 'diverged' or 'lost'")
    if not isinstance(info["message"], str):
        raise bad(f"has message of JSON type {type(info['message']).__name__}, expected a string")
    return SimulationResult(**{k: arrays[k] for k in SimulationResult._ARRAYS},
                            status=info["status"], message=info["message"], meta=info["meta"])
