"""Writing an export's folder: its C files, harness, README and manifest (:func:`export_c`).
"""
from __future__ import annotations

import hashlib
import re
from pathlib import Path

import casadi as ca
import numpy as np

from flexexo import _compile, _manifest, _validation as v
from flexexo._version import __version__
from flexexo.control import Controller
from flexexo.export._cfiles import _constant_rules, _constants_notes, _header, _source, _Spec
from flexexo.export._harness import _harness
from flexexo.export._postprocess import _generate
from flexexo.export.interface import (_as_sx, _C_KEYWORDS, CExport, _FIXED_FILES, _HARNESS_MARK,
                                      _initial_state_selection, _MANIFEST_WRITER, PARAMS_MODES,
                                      _signals, STRICT_CFLAGS)

__all__ = ["export_c"]


def _readme(s: _Spec) -> str:
    n, U = s.name, s.up
    init = (f"`{n}_init(&s)`" if s.params == "compiled" else
            f"`{n}_default_params(&p)` (or fill `p.k` yourself), then `{n}_init(&s, &p)`")
    return f"""# {n}: the {s.cls} control law as standalone C99

Exported by flexexo {s.version} (`flexexo.export.export_c`); do not edit, export
again instead.

| file | what it holds |
|---|---|
| `{n}.h` | the interface: dimensions, return codes, every input and output with its units and layout, the constants exported |
| `{n}.c` | the law (CasADi's generated code) and `{n}_init`, `{n}_reset`, `{n}_step` |
| `main.c` | a replay harness: a recorded run's CSV in, the torques out |
| `manifest.json` | every file flexexo wrote here, with its SHA-256: a later export into this folder replaces them only if they are unchanged, and refuses a folder holding any other file |

The constants (gains, nominal model, and last the sample time `{U}_TS`, which the law reads there) are {"compiled into `" + n + ".c`" if s.params == "compiled"
                                          else "passed in a `" + n + "_params` struct"}.

## Build and replay

```sh
cc {" ".join(STRICT_CFLAGS)} main.c {n}.c -o {n}_replay -lm
./{n}_replay run.csv torques.csv
```

`run.csv` is a file written by flexexo's `SimulationResult.to_csv` (or any CSV
whose header names the columns listed in `main.c`); `torques.csv` gets `t`
and the torques, one row per sample. On your target, compare them with the
run's `tau1`, `tau2`.

## Use

Declare a `{n}_state s;` (the caller owns it); call {init} once, then every `{U}_TS` seconds
`{n}_step(&s, y, r, tau)` with the latest measurement and reference, and apply
`tau` until the next sample. `{n}_reset(&s)` starts over. Several exported
controllers (each under its own `--name`) link into one program.

## Return codes

`{n}_init` checks the constants{" compiled in" if s.params == "compiled" else " it is given"} before it accepts them; on a refusal
`s` is unusable and `{n}_step` refuses it.

| code | value | returned by | meaning |
|---|---|---|---|
| `{U}_OK` | 0 | init, step | done |
| `{U}_ERR_INPUT` | 1 | init, step | a non-finite input: a constant{"" if s.params == "compiled" else " (or no params)"}; `y` or `r` (nothing changed) |
| `{U}_ERR_OUTPUT` | 2 | step | the law gave a non-finite torque or state; `s` not advanced |
| `{U}_ERR_TS` | 3 | init | the sample time (the last constant) is not `{U}_TS`, the one the law was built for: <= 0, non-finite or another period |
| `{U}_ERR_RANGE` | 4 | init | a constant outside the range the law is defined for, as flexexo's `{s.cls}` constructor checks it (the ranges are listed in `{n}.h`) |
| `{U}_ERR_INIT` | 5 | step | `s` is a state `init` refused |

The replay harness exits 1 with the code's name when `init` refuses.

## What a real target must add

The law is only the law. Around it, a target needs

- **encoder reading**: joint and motor angles in radians, zeroed, in the
  order of `y`;
- **rate estimation**: the law takes the rates in `y` as given (flexexo's
  sensing scenarios use filtered differences of the encoder angles);
- **torque limits**: saturate `tau` to what the drives deliver (the sliding-
  mode laws do not limit their output);
- **a watchdog**: a step that returns non-zero, a missed sample period or a
  stale sensor must put the drives into a safe state;
- **timing**: `{n}_step` must run at the period `{U}_TS` it was built for.
"""


def _own_files(name: str) -> tuple:
    """The files an export under ``name`` writes or builds in its folder (see :class:`CExport`)."""
    return (f"{name}.c", f"{name}.h", f"{name}_replay") + _FIXED_FILES


def _check_name(name: str) -> str:
    if (not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,31}", name)
            or name in _C_KEYWORDS or name.lower().startswith("casadi")):
        raise ValueError(f"name: expected a C identifier of at most 32 characters (letters, "
                         f"digits, '_', not starting with a digit, not a C keyword or 'casadi…'), "
                         f"got {name!r}")
    # Compared without case: on a case-insensitive file system Main.c is main.c.
    fixed = {f.lower(): f for f in _FIXED_FILES}
    clash = [(f, fixed[f.lower()]) for f in _own_files(name)[:3] if f.lower() in fixed]
    if clash:
        raise ValueError(f"name: expected a name whose files do not collide with the export's "
                         f"own ({', '.join(_FIXED_FILES)}), got {name!r}, whose "
                         + ", ".join(f"{mine} would be {theirs}" for mine, theirs in clash))
    return name


def _record(export: CExport, path: Path) -> None:
    """List ``path``, a file flexexo wrote in the export's folder, in its manifest (if any)."""
    path = Path(path)
    folder = export.folder
    if path.parent.resolve() != folder.resolve():
        return  # elsewhere: not the folder's business
    listed = _manifest.read(folder, _MANIFEST_WRITER)
    if listed is None:
        return
    files = {**listed["files"], path.name: _compile._sha256_file(path)}
    _manifest.write(folder, _MANIFEST_WRITER, files, name=listed.get("name"))


def _spec(controller: Controller, name: str, params: str) -> tuple:
    """The export's description and CasADi's generated code."""
    law = controller.law
    sizes_in = [law.sparsity_in(i) for i in range(law.n_in())]
    sizes_out = [law.sparsity_out(i) for i in range(law.n_out())]
    if law.n_in() != 4 or law.n_out() != 3 or not all(
            sp.is_dense() and sp.size2() == 1 for sp in sizes_in + sizes_out):
        raise ValueError(f"controller: expected a law (xc, y, r, k) -> (tau, xc_next, diag) of "
                         f"dense column vectors, got {law}")
    k = np.asarray(controller.constants(), dtype=float).ravel()
    n_state = law.size1_in(0)
    if k.size != law.size1_in(3) or n_state != controller.n_state or law.size1_out(1) != n_state:
        raise ValueError(f"controller: expected constants() of length {law.size1_in(3)} and "
                         f"n_state {n_state} as its law says, got {k.size} and "
                         f"{controller.n_state}")
    if not np.all(np.isfinite(k)):
        raise ValueError(f"controller: expected finite constants, got {k.tolist()}")
    S = _initial_state_selection(controller, law, k, np.random.default_rng(13))
    named = _as_sx(law, f"{name}_law")
    y, r, kk = (ca.SX.sym(nm, law.sparsity_in(i)) for i, nm in ((1, "y"), (2, "r"), (3, "k")))
    diag0 = named(ca.SX.zeros(n_state), y, r, kk)[2]
    init = ca.Function(f"{name}_law_init", [y, r, kk], [ca.mtimes(ca.DM(S), diag0)],
                       ["y", "r", "k"], ["xc0"])
    code, sizes = _generate([named, init], name)
    n_y, n_r = law.size1_in(1), law.size1_in(2)
    n_tau, n_diag = law.size1_out(0), law.size1_out(2)
    spec = _Spec(name=name, params=params, cls=type(controller).__name__,
                 settings=controller.settings(), notes=_constants_notes(type(controller)),
                 Ts=float(controller.Ts), k=k, n_state=n_state, n_y=n_y, n_r=n_r, n_tau=n_tau,
                 n_diag=n_diag, signals=_signals(controller.kind, n_y, n_r, n_tau, n_diag),
                 sizes={key: max(sz[key] for sz in sizes.values()) for key in
                        ("ARG", "RES", "IW", "W")},
                 version=__version__, rules=tuple(_constant_rules(controller)))
    return spec, code


def export_c(controller: Controller, out, *, name: str | None = None,
             params: str = "compiled") -> CExport:
    """Write ``controller``'s law as standalone C99: source, header, replay harness, README.

    Parameters
    ----------
    controller : Controller
        A :class:`~flexexo.control.pid.PID`, :class:`~flexexo.control.supertwisting.STSMC`
        or :class:`~flexexo.control.supertwisting.ISTSMC` (any
        :class:`~flexexo.control.base.Controller` whose law has the standard
        signature); its gains, nominal model and sample time are exported.
    out : path-like
        Folder to write into, created if missing. One controller per folder:
        its harness is ``main.c``. It must be new, empty, or written by an
        earlier export (of the same name) and hold nothing else: every file
        written (mode 0644) is listed with its SHA-256 in ``manifest.json``,
        and a folder holding any other file, at the top or nested, or one of
        those files changed since, is refused before anything is written.
    name : str, optional
        Prefix of every C symbol and file name (``<name>.c``, ``<name>_step``,
        ``<NAME>_N_Y``); a C identifier whose files are not the export's own
        ``main.c``, ``README.md``, ``manifest.json`` (compared without case:
        ``"main"`` is refused). By default the controller's ``kind``
        (``"pid"``, ``"stsmc"``, ``"istsmc"``). Give each controller of one
        program its own name.
    params : {"compiled", "struct"}
        ``"compiled"`` (default): the constants ``k`` are a table in the
        source and ``<name>_init(&s)`` takes none. ``"struct"``: the caller
        passes them in a ``<name>_params`` to ``<name>_init(&s, &p)``, and
        ``<name>_default_params`` gives the exported values. In both modes
        ``init`` checks the constants and refuses, with a code the header
        and README document, a sample time other than ``controller.Ts``
        (``<NAME>_ERR_TS``), a non-finite constant (``<NAME>_ERR_INPUT``) and
        one outside the ranges the controller's constructor checks
        (``<NAME>_ERR_RANGE``; a value the law was built for, such as an
        implicit law's λ, is the only one accepted).

    Returns
    -------
    CExport
        The paths written and what is needed to build them.

    Raises
    ------
    ValueError
        If ``controller`` is not a Controller (or its law or initial state
        cannot be exported), ``name`` is not a C identifier or its files
        would collide with the export's own, ``params`` is not one of
        ``PARAMS_MODES``, or ``out`` is a file, holds a file no export
        wrote or one changed since (the message names them), or holds the
        harness of a controller exported under another name.
    OSError
        If ``out`` cannot be created or written.

    Examples
    --------
    >>> import tempfile
    >>> from flexexo import Params, ISTSMC
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     exp = export_c(ISTSMC.paper(Params.paper()), tmp)
    ...     sorted(p.name for p in exp.folder.iterdir())
    ['README.md', 'istsmc.c', 'istsmc.h', 'main.c', 'manifest.json']
    """
    if not isinstance(controller, Controller):
        raise ValueError(f"controller: expected a flexexo Controller (PID, STSMC, ISTSMC), "
                         f"got {type(controller).__name__}")
    controller._checked()  # the constructor's checks: never a constant they refuse in C
    name = _check_name(controller.kind if name is None else name)
    v.choice(params, "params", set(PARAMS_MODES))
    folder = Path(out)
    ours = _manifest.check(folder, _MANIFEST_WRITER, "out", "export_c")  # before anything
    harness = folder / "main.c"
    if harness.is_file() and f'{_HARNESS_MARK} "{name}"' not in harness.read_text(errors="replace"):
        raise ValueError(f"out: expected a folder without another export's harness, got "
                         f"{str(folder)!r}, whose main.c replays another controller; export "
                         f"each controller into its own folder")
    spec, code = _spec(controller, name, params)
    folder.mkdir(parents=True, exist_ok=True)
    exp = CExport(name=name, folder=folder, source=folder / f"{name}.c",
                  header=folder / f"{name}.h", harness=harness, readme=folder / "README.md",
                  params=params, n_state=spec.n_state, n_k=len(spec.k))
    texts = {exp.header: _header(spec), exp.source: _source(spec, code),
             exp.harness: _harness(spec), exp.readme: _readme(spec)}
    new = {p.name: hashlib.sha256(t.encode("ascii")).hexdigest() for p, t in texts.items()}
    # Listed before they are written, then as written: an export stopped in between leaves
    # a folder whose every file is one of the two, which the next export accepts.
    _manifest.write(folder, _MANIFEST_WRITER, ours, name=name, pending=new)
    for path, text in texts.items():
        _manifest.write_text(path, text, encoding="ascii")
    _manifest.write(folder, _MANIFEST_WRITER, {**ours, **new}, name=name)
    return exp
