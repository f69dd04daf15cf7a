"""What an export is: its settings, its result (:class:`CExport`), the C compiler, and the law's signals.

The law is the controller's CasADi Function ``law(xc, y, r, k) -> (tau, xc_next, diag)``;
its inputs and outputs are named here once, for the C files, the harness and the replay.
"""
from __future__ import annotations

import unicodedata
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from flexexo import _compile, _manifest
from flexexo.control import Controller
from flexexo.sim.results import SimulationResult

__all__ = ["CExport", "PARAMS_MODES", "STRICT_CFLAGS", "REPLAY_TOL", "c_compiler"]


#: Where the law's constants ``k`` live in the exported code.
PARAMS_MODES = ("compiled", "struct")

#: The flags the exported code and its harness are built and tested with.
STRICT_CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror",
                 "-pedantic")

#: The agreement a replay must show, per sample and joint:
#: ``abs(tau_c - tau_python) <= REPLAY_TOL * max(1, abs(tau_python))``.
REPLAY_TOL = 1e-12

#: How far :meth:`~flexexo.control.base.Controller.initial_state` may differ from
#: its C mirror at the export's check points (relative to max(1, |x|)).
INIT_TOL = 1e-12

_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while _Bool _Complex _Imaginary".split())
_ASCII = {"²": "^2", "³": "^3", "⁴": "^4", "⁻¹": "^-1", "·": "*", "λ": "lambda", "θ": "theta",
          "…": "...", "−": "-", "–": "-", "—": "-", "’": "'", "“": '"', "”": '"', "½": "1/2"}
_HARNESS_MARK = "Replay harness for the exported controller"
#: The files every export writes whatever its name (beside ``<name>.c``, ``<name>.h``).
_FIXED_FILES = ("main.c", "README.md", _manifest.MANIFEST)
#: Who the manifest of an export's folder says wrote it.
_MANIFEST_WRITER = "flexexo.export.export_c"


def _ascii(text: str) -> str:
    """``text`` in plain ASCII (the C files stay readable by any toolchain)."""
    for uni, asc in _ASCII.items():
        text = text.replace(uni, asc)
    return unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode()


@dataclass(frozen=True)
class CExport:
    """The files of one exported controller.

    Attributes
    ----------
    name : str
        The C prefix of every symbol (``<name>_step``, ``<NAME>_N_Y``, …).
    folder : pathlib.Path
        Where the files are.
    source : pathlib.Path
        ``<name>.c``, the law and the interface.
    header : pathlib.Path
        ``<name>.h``, the interface and its documentation.
    harness : pathlib.Path
        ``main.c``, the replay harness.
    readme : pathlib.Path
        ``README.md``: the files, the build line, what a target must add.
    params : {"compiled", "struct"}
        Where the constants ``k`` live (see :func:`export_c`).
    n_state : int
        Length of the controller state ``xc``.
    n_k : int
        Length of the constants ``k``.
    """

    name: str
    folder: Path
    source: Path
    header: Path
    harness: Path
    readme: Path
    params: str
    n_state: int
    n_k: int

    @property
    def manifest(self) -> Path:
        """``manifest.json``: every file flexexo wrote in ``folder``, with its SHA-256.

        A later :func:`export_c` into the folder replaces only those files, unchanged.
        """
        return self.folder / _manifest.MANIFEST

    def build_command(self, cc: str = "cc", output=None) -> list:
        """The command that builds the replay harness, as an argument list.

        Parameters
        ----------
        cc : str
            The C compiler.
        output : path-like, optional
            The executable; ``<folder>/<name>_replay`` by default.

        Returns
        -------
        list of str
            ``[cc, *STRICT_CFLAGS, main.c, <name>.c, -o, output, -lm]``.
        """
        out = Path(output) if output is not None else self.folder / f"{self.name}_replay"
        return [cc, *STRICT_CFLAGS, str(self.harness), str(self.source), "-o", str(out), "-lm"]


def c_compiler() -> str | None:
    """The C compiler the tests and :func:`replay_c` use: ``$CC``, ``cc``, ``gcc`` or ``clang``.

    Returns
    -------
    str or None
        Its path, or None when none is installed.
    """
    return _compile.find_compiler()


# --------------------------------------------------------------------------- the law's interface

@dataclass(frozen=True)
class _Signals:
    """Names and units of the law's vectors, as a recorded run labels them."""

    y: tuple
    r: tuple
    tau: tuple
    diag: tuple


def _signals(kind: str, n_y: int, n_r: int, n_tau: int, n_diag: int) -> _Signals:
    """The column labels :meth:`SimulationResult.columns` gives each entry of y, r, tau, diag.

    Read from a one-sample result whose entries are all different, so that the
    harness finds its inputs by the same names the run's CSV carries.
    """
    sizes = {"y": n_y, "ref": n_r, "tau": n_tau, "diag": n_diag}
    values, start = {}, 1.0
    for key, n in sizes.items():
        values[key] = np.arange(start, start + n)[None, :]
        start += n
    res = SimulationResult(t=np.zeros(1), x=np.zeros((1, n_y)), y=values["y"], tau=values["tau"],
                           tau_applied=np.zeros((1, n_tau)), ref=values["ref"],
                           diag=values["diag"], status="ok", message="",
                           meta={"controller": {"kind": kind}})
    label = {float(col[0]): name for name, col in res.columns().items() if col[0] != 0.0}
    out = {}
    for key, vals in values.items():
        try:
            out[key] = tuple(label[float(x)] for x in vals[0])
        except KeyError as exc:
            raise ValueError(f"controller: expected a law whose vectors a recorded run labels "
                             f"(y {n_y}, r {n_r}, tau {n_tau}, diag {n_diag}), got no column "
                             f"for one entry of {key}") from exc
    return _Signals(out["y"], out["ref"], out["tau"], out["diag"])


def _column_name(label: str) -> str:
    """``"y_q1 [rad]"`` -> ``"y_q1"``: the name the harness matches in a CSV header."""
    return label.split(" [", 1)[0].strip()


def _as_sx(law: ca.Function, name: str) -> ca.Function:
    """``law`` as an SX Function named ``name`` (its C symbols carry the export's prefix)."""
    if not law.is_a("SXFunction"):
        law = law.expand()
    args = [ca.SX.sym(law.name_in(i), law.sparsity_in(i)) for i in range(law.n_in())]
    return ca.Function(name, args, law.call(args), law.name_in(), law.name_out())


def _initial_state_selection(controller: Controller, law: ca.Function, k: np.ndarray,
                             rng: np.random.Generator) -> np.ndarray:
    """Matrix S with ``initial_state(y, r) = S · diag(law(0, y, r, k))``, checked.

    The state before the first sample is zeros for the sliding-mode laws and
    holds the first error for the PID, which is the law's own error output:
    both are a fixed combination of the diagnostics at a zero state. S is
    fitted on random points, snapped to the integers it is within rounding of,
    and checked on fresh points; a controller whose initial state is not of
    this form is refused rather than exported wrongly.
    """
    n_y, n_r = law.size1_in(1), law.size1_in(2)
    zero = np.zeros(law.size1_in(0))

    def sample(m):
        D, X = [], []
        for _ in range(m):
            y, r = rng.uniform(-1.0, 1.0, n_y), rng.uniform(-1.0, 1.0, n_r)
            D.append(np.array(law(zero, y, r, k)[2], dtype=float).ravel())
            X.append(np.asarray(controller.initial_state(y, r), dtype=float).ravel())
        return np.array(D), np.array(X)

    D, X = sample(3 * law.size1_out(2) + 3)
    S = np.linalg.lstsq(D, X, rcond=None)[0].T
    snapped = np.round(S)
    S = np.where(np.abs(S - snapped) <= 1e-9, snapped, S)
    D, X = sample(8)
    err = np.abs(D @ S.T - X) / np.maximum(1.0, np.abs(X))
    if X.shape[1] != law.size1_in(0) or not np.all(err <= INIT_TOL):
        raise ValueError(f"controller: expected an initial_state that is a fixed combination of "
                         f"the law's diagnostics at a zero state (as flexexo's controllers have), "
                         f"got one that differs from the best such combination by "
                         f"{float(np.nanmax(err)):.3g} (relative); it cannot be exported")
    return S
