"""Command line: ``python -m flexexo simulate …``, ``reproduce …``, ``export-c …`` and ``sweep …``.

Examples
--------
``python -m flexexo simulate --controller istsmc --reference sine --T 20 --out out/``

``python -m flexexo export-c --controller istsmc --out istsmc_c/``

``python -m flexexo sweep examples/sweep-spring-mismatch.toml --out sweep/``

Exit status
-----------
0 success; 2 bad input (an argparse error, a value the API refuses, an option
that does not apply, a ``--name`` that is not a plain file stem: one line on
stderr names the option); 3 I/O error (``--out`` or ``--snapshot`` cannot be
created or written: one line names the path; checked before any run);
4 ``simulate`` only: the run diverged or lost the arm (its outputs are still written, and
stderr gives the time); 141 stdout was closed early (``… | head``): the rest
of the output is dropped without a traceback.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import tempfile
from pathlib import Path, PurePosixPath, PureWindowsPath

PROG = "python -m flexexo"

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_IO = 3
EXIT_DIVERGED = 4
EXIT_PIPE = 141  # 128 + SIGPIPE, what a shell reports for a writer killed by a closed pipe

#: Defaults of the ``simulate`` options that only apply to some runs: the
#: parser's default is ``None`` so that "given" can be told from "not given".
#: Defaults of ``simulate``'s reference options (the gains, λ and the surface come from the
#: controllers' ``.paper`` factories, that is from Table 2; see ``_table2``).
SIMULATE_DEFAULTS = {"step_deg": 20.0, "step_rise": 0.0}


def _table2(key: str) -> str:
    """Table 2's value of ``key`` for the sliding-mode laws, as the help shows it."""
    from flexexo.paper import TABLE2

    values = {law: TABLE2[law][key] for law in ("stsmc", "istsmc") if key in TABLE2[law]}
    if len(set(values.values())) == 1:
        return f"{next(iter(values.values())):g}, Table 2"
    return ", ".join(f"{v:g} with {law}" for law, v in values.items()) + " (Table 2)"

_EPILOG_SIMULATE = """\
exit status:
  0    success
  2    bad input: an invalid value, an option that does not apply to the run,
       or a --name that is not a plain file stem (one line on stderr names
       the option)
  3    I/O error: --out cannot be created or written (one line on stderr
       names the path); checked before the run
  4    the simulation diverged or lost the arm: the outputs are still written and stderr
       says why and when
  141  stdout was closed early (e.g. piped into head); the rest of the output
       is dropped quietly
"""

_EPILOG_REPRODUCE = """\
exit status:
  0    success
  2    bad input: an unknown --scenarios key or a non-positive --workers
       (one line on stderr names the option)
  3    I/O error: --out or --snapshot cannot be created or written (one line
       on stderr names the path); checked before the runs
  141  stdout was closed early (e.g. piped into head); the rest of the output
       is dropped quietly
"""

_EPILOG_EXPORT = """\
exit status:
  0    success
  2    bad input: an invalid value, an option that does not apply to the
       controller, a --name that is not a C identifier or whose files would
       be the export's own (main), or an --out that holds a file export-c
       did not write, one changed since, or another controller's export
       (one line on stderr names the option and the files)
  3    I/O error: --out cannot be created or written (one line on stderr
       names the path); checked before anything is written
  141  stdout was closed early (e.g. piped into head); the rest of the output
       is dropped quietly
"""

_EPILOG_SWEEP = """\
exit status:
  0    success (or, with --max-chunks, the chunks asked for written)
  2    bad input: a spec that is not valid TOML or that flexexo.studies refuses
       (one line on stderr names the key path), or an --out that holds files
       the sweep did not write, or a study of another spec or other code
  3    I/O error: SPEC cannot be read or --out cannot be created or written
       (one line on stderr names the path)
  141  stdout was closed early (e.g. piped into head)
"""

_EPILOG_MAIN = """\
exit status: 0 success, 2 bad input, 3 I/O error, 4 the simulation diverged or lost the arm
(simulate), 141 stdout closed early; see each command's --help.
"""


class _Exit(Exception):
    """A failure to report in one line on stderr, with its exit code."""

    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code = code
        self.message = " ".join(str(message).split())  # one line


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, non-zero exit
        print(f"{self.prog}: error: {' '.join(str(message).split())}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


class _Formatter(argparse.HelpFormatter):
    """Wrap descriptions as usual but keep a multi-line text (the exit-status table) as written."""

    def _fill_text(self, text, width, indent):
        if "\n" in text:
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


def _build_parser():
    d = SIMULATE_DEFAULTS
    parser = _Parser(prog=PROG, formatter_class=_Formatter, epilog=_EPILOG_MAIN,
                     description="Simulate the flexible two-link arm under PID, STSMC or ISTSMC.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sim = sub.add_parser("simulate", help="run one closed-loop simulation",
                         formatter_class=_Formatter, epilog=_EPILOG_SIMULATE,
                         description="Run one closed-loop simulation; print its metrics, write "
                                     "its figure (PNG) and its data (NPZ). An option that does "
                                     "not apply to the run (--step-deg with a sine, --lam "
                                     "without ISTSMC, gains with PID, a fault after --T) is "
                                     "refused.")
    sim.add_argument("--controller", choices=["pid", "stsmc", "istsmc"], default="istsmc",
                     help="control law (default: istsmc)")
    sim.add_argument("--reference", choices=["sine", "step"], default="sine",
                     help="sine: Case 4, q_r = (-15, 20)·sin(0.5 t) deg; step: joint 2 steps by "
                          "--step-deg, joint 1 holds 0 (default: sine)")
    sim.add_argument("--step-deg", type=float, default=None,
                     help=f"step height [deg], with --reference step (default {d['step_deg']:g})")
    sim.add_argument("--step-rise", type=float, default=None,
                     help=f"step smoothing time [s], with --reference step; 0 for an ideal step "
                          f"(default {d['step_rise']:g})")
    sim.add_argument("--T", type=float, default=20.0, help="horizon [s] (default 20)")
    sim.add_argument("--Ts", type=float, default=0.01, help="sample time [s] (default 0.01, Table 1)")
    sim.add_argument("--lam", type=float, default=None,
                     help=f"ISTSMC λ in [-1/2, 0), -1/2 being STSMC (give --controller stsmc for "
                          f"it); with --controller istsmc only (default {_table2('lam')})")
    _add_gain_options(sim)
    sim.add_argument("--plane", choices=["vertical", "horizontal"], default="vertical",
                     help="plane of motion: gravity on or off (default vertical)")
    sim.add_argument("--friction", type=float, nargs=4, metavar=("FC", "FS", "VS", "FV"),
                     help="motor friction unknown to the controller: Coulomb [N·m], static [N·m], "
                          "Stribeck velocity [rad/s], viscous [N·m·s/rad]")
    sim.add_argument("--counts", type=float, default=None,
                     help="encoder counts per revolution on every angle (default: exact angles)")
    sim.add_argument("--velocity", choices=["exact", "difference"], default="exact",
                     help="rates given to the controller (default exact)")
    sim.add_argument("--fault", type=float, nargs=2, metavar=("T", "GAIN"),
                     help="from time T (before --T) the torque of motor 2 is GAIN times the "
                          "command (Case 2: 5.9 1.5)")
    sim.add_argument("--record-every", type=int, default=1, metavar="N",
                     help="keep one sample in N in the outputs (default 1: every sample); the "
                          "loop still runs every sample, and the reported metrics are computed "
                          "from the kept samples")
    sim.add_argument("--no-compile", action="store_true",
                     help="run on CasADi's virtual machine instead of compiling the sample "
                          "function to C (no compiler needed; slower on long horizons)")
    sim.add_argument("--out", default="out",
                     help="output folder, created if missing (default ./out)")
    sim.add_argument("--name", default=None,
                     help="base name of the output files: a plain file stem, no folder "
                          "(default CONTROLLER_REFERENCE)")
    rep = sub.add_parser("reproduce", help="rerun every case of the paper under every scenario",
                         formatter_class=_Formatter, epilog=_EPILOG_REPRODUCE,
                         description="Run Cases 1-4 and the sampling sweep under every scenario "
                                     "(the ladder, the case readings, the sensitivity columns and "
                                     "the first baseline) and every seed; write matrix.json/.md, "
                                     "numbers.json and the runs of seed 0.")
    rep.add_argument("--out", default="reproduction",
                     help="output folder, created if missing (default ./reproduction)")
    rep.add_argument("--scenarios", default=None, metavar="KEYS",
                     help="comma-separated scenario keys to run (default: all; "
                          "see flexexo.reproduction.scenarios.SCENARIOS)")
    rep.add_argument("--workers", type=int, default=None, help="processes (default: one per CPU)")
    rep.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    rep.add_argument("--snapshot", default=None, metavar="PATH",
                     help="also write the verdicts alone to PATH, whose folder must exist (the "
                          "reviewed snapshot is book/data/verdict_snapshot.json)")
    _add_export_parser(sub)
    _add_sweep_parser(sub)
    return parser


def _add_gain_options(parser) -> None:
    """--k1, --k2 and --surface: the sliding-mode gains, shared by simulate and export-c."""
    from flexexo.paper import DEFAULT_SURFACE_READING, SURFACE_READINGS

    parser.add_argument("--k1", type=float, default=None,
                        help=f"reaching gain k1, with stsmc or istsmc (default {_table2('k1')})")
    parser.add_argument("--k2", type=float, default=None,
                        help=f"reaching gain k2, with stsmc or istsmc (default {_table2('k2')})")
    parser.add_argument("--surface", choices=SURFACE_READINGS, default=None,
                        help=f"reading of Table 2's c1, c2, c3, with stsmc or istsmc (default "
                             f"{DEFAULT_SURFACE_READING}; literal is unstable)")


def _add_export_parser(sub) -> None:
    """Register ``export-c``: one controller's law as standalone C99."""
    exp = sub.add_parser("export-c", help="write one controller's law as standalone C99",
                         formatter_class=_Formatter, epilog=_EPILOG_EXPORT,
                         description="Write a controller's law as a C99 source and header "
                                     "(init, reset, step on a caller-owned state; no "
                                     "allocation, only libm), a replay harness main.c and a "
                                     "README with the build line. An option that does not "
                                     "apply to the controller (--lam without ISTSMC, gains "
                                     "or a model with PID, --pid-units without PID) is refused.")
    exp.add_argument("--controller", choices=["pid", "stsmc", "istsmc"], default="istsmc",
                     help="control law (default: istsmc)")
    exp.add_argument("--Ts", type=float, default=0.01,
                     help="sample time the law is built for [s] (default 0.01, Table 1)")
    exp.add_argument("--lam", type=float, default=None,
                     help=f"ISTSMC λ in [-1/2, 0), -1/2 being STSMC (give --controller stsmc "
                          f"for it); with --controller istsmc only (default {_table2('lam')})")
    _add_gain_options(exp)
    exp.add_argument("--plane", choices=["vertical", "horizontal"], default=None,
                     help="plane of motion of the nominal model, with stsmc or istsmc "
                          "(default vertical)")
    exp.add_argument("--links", choices=["point_mass", "rigid_body"], default=None,
                     help="links of the nominal model, with stsmc or istsmc "
                          "(default point_mass, as printed)")
    exp.add_argument("--pid-units", choices=["degree", "radian"], default=None,
                     help="reading of Table 2's PID gains, with --controller pid "
                          "(default degree)")
    exp.add_argument("--params", choices=["compiled", "struct"], default="compiled",
                     help="compiled: gains and model compiled into the source; struct: passed "
                          "to init in a parameter struct (default compiled)")
    exp.add_argument("--name", default=None,
                     help="prefix of the C symbols and files, a C identifier (default: the "
                          "controller)")
    exp.add_argument("--out", default=None,
                     help="output folder, created if missing; one controller per folder, "
                          "new or written by export-c (its manifest.json lists the files, "
                          "which are replaced only if unchanged) (default ./CONTROLLER_c)")


def _add_sweep_parser(sub) -> None:
    """Register ``sweep``: a study's grid of runs from a TOML spec, resumably."""
    swp = sub.add_parser("sweep", help="run a study's grid of runs from a TOML spec",
                         formatter_class=_Formatter, epilog=_EPILOG_SWEEP,
                         description="Run the grid of a study (see flexexo.studies.spec) in "
                                     "chunks on the batch engine; write DIR/results.parquet, "
                                     "DIR/study.json, DIR/spec.toml and the chunks. A rerun "
                                     "into the same DIR skips the chunks already written.")
    swp.add_argument("spec", metavar="SPEC", help="the study's TOML file")
    swp.add_argument("--out", required=True, metavar="DIR",
                     help="output folder: new, empty, or an earlier sweep of the same spec")
    swp.add_argument("--workers", type=int, default=2, help="local processes (default 2)")
    swp.add_argument("--scheduler", default=None, metavar="ADDRESS",
                     help="run on this Dask scheduler (default: the spec's [run] scheduler, "
                          "else local processes)")
    swp.add_argument("--max-chunks", type=int, default=None, metavar="N",
                     help="stop after writing N chunks (a rerun finishes the study)")
    swp.add_argument("--quiet", action="store_true", help="hide the progress bar")


# --------------------------------------------------------------------------- checks

def _inapplicable(args) -> list[str]:
    """The options given that the run would ignore, each with the reason."""
    given = lambda name: getattr(args, name) is not None  # noqa: E731
    problems = []
    if args.reference != "step":
        for name in ("step_deg", "step_rise"):
            if given(name):
                problems.append(f"--{name.replace('_', '-')}: applies only to --reference step, "
                                f"not to --reference {args.reference}")
    if args.controller != "istsmc" and given("lam"):
        problems.append(f"--lam: applies only to --controller istsmc, not to --controller "
                        f"{args.controller}"
                        + (" (STSMC is λ = -1/2)" if args.controller == "stsmc" else ""))
    if args.controller == "pid":
        for name in ("k1", "k2", "surface"):
            if given(name):
                problems.append(f"--{name}: applies only to --controller stsmc or istsmc, "
                                f"not to --controller pid")
    if args.fault is not None and math.isfinite(args.T) and args.fault[0] >= args.T:
        problems.append(f"--fault: its time T = {args.fault[0]:g} s is not before the horizon "
                        f"--T = {args.T:g} s, so the fault would never act")
    return problems


#: The longest file name the common file systems take [bytes] (NAME_MAX of ext4, XFS, APFS).
_NAME_MAX = 255


def _check_name(name) -> None:
    """Refuse a ``--name`` that is not a plain file stem (it would write outside ``--out``)."""
    if name is None:
        return
    seps = {"/", "\\", os.sep} | ({os.altsep} if os.altsep else set())
    if (name in ("", ".", "..") or any(s in name for s in seps) or "\0" in name
            or PurePosixPath(name).is_absolute() or PureWindowsPath(name).drive):
        raise _Exit(EXIT_USAGE, f"--name: expected a plain file stem (no folder, no path "
                                f"separator, not '.' or '..'), got {name!r}")
    size = len(name.encode("utf-8", "surrogateescape"))
    if size > _NAME_MAX - 4:  # the longest suffix written is four bytes (".npz", ".png")
        raise _Exit(EXIT_USAGE, f"--name: expected a file stem of at most {_NAME_MAX - 4} bytes "
                                f"(file names of {_NAME_MAX} with their suffix), got {size}")


def _missing_parents(folder: Path) -> list[Path]:
    """``folder`` and its ancestors that do not exist yet, deepest first."""
    missing, p = [], folder
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    return missing


def _prepare_out(folder, option: str = "--out") -> list[Path]:
    """Create ``folder`` if needed and check that a file can be written in it.

    Returns the folders created, deepest first (to remove them again if the
    run is refused before writing anything).
    """
    out = Path(folder)
    if out.exists() and not out.is_dir():
        raise _Exit(EXIT_IO, f"{option}: cannot use {str(out)!r} as the output folder: it exists "
                             f"and is not a folder")
    created = _missing_parents(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _Exit(EXIT_IO, f"{option}: cannot create the folder {str(out)!r}: "
                             f"{exc.strerror or exc}") from exc
    try:
        fd, probe = tempfile.mkstemp(dir=out, prefix=".flexexo-", suffix=".probe")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise _Exit(EXIT_IO, f"{option}: cannot write in the folder {str(out)!r}: "
                             f"{exc.strerror or exc}") from exc
    return created


def _remove_empty(folders) -> None:
    for f in folders:  # deepest first; stop at the first one that is not empty
        try:
            f.rmdir()
        except OSError:
            break


@contextlib.contextmanager
def _bad_input(default: str | None = None, names: dict | None = None):
    """Turn the API's ``ValueError("name: …")`` into a one-line exit 2 naming the option."""
    try:
        yield
    except ValueError as exc:
        msg = " ".join(str(exc).split())
        head, sep, rest = msg.partition(": ")
        if sep and names and head in names:
            msg = f"{names[head]}: {rest}"
        elif default:
            msg = f"{default}: {msg}"
        raise _Exit(EXIT_USAGE, msg) from exc


def _io_error(exc: OSError, path=None) -> _Exit:
    where = path if path is not None else exc.filename
    if where is None:
        return _Exit(EXIT_IO, f"I/O error: {exc}")
    return _Exit(EXIT_IO, f"cannot write {str(where)!r}: {exc.strerror or exc}")


# --------------------------------------------------------------------------- commands

def _simulate(args) -> int:
    problems = _inapplicable(args)
    if problems:
        raise _Exit(EXIT_USAGE, "; ".join(problems))
    _check_name(args.name)
    for key, value in SIMULATE_DEFAULTS.items():
        if getattr(args, key) is None:
            setattr(args, key, value)

    import matplotlib
    matplotlib.use("Agg")
    import flexexo as fx
    from flexexo.analysis import metrics
    from flexexo.sim.plots import plot_runs

    p = fx.Params.paper(plane=args.plane)
    gains = {"lam": "--lam", "k1": "--k1", "k2": "--k2", "Ts": "--Ts"}
    with _bad_input("--controller", gains):
        ctrl = _controller(args, p)
    with _bad_input("--reference", {"amplitude": "--step-deg", "rise": "--step-rise"}):
        if args.reference == "sine":
            ref = fx.Reference(fx.Sine(math.radians(-15), 0.5), fx.Sine(math.radians(20), 0.5))
        else:
            ref = fx.Reference(fx.Constant(0.0), fx.Step(math.radians(args.step_deg), t0=0.0,
                                                         rise=args.step_rise))
    with _bad_input("--friction"):
        friction = fx.Friction(*args.friction) if args.friction else None
    with _bad_input("--counts", {"counts_per_rev": "--counts", "velocity": "--velocity"}):
        sensor = fx.Sensor(counts_per_rev=None if args.counts is None else (args.counts,) * 4,
                           velocity=args.velocity)
    with _bad_input("--fault"):
        dist = [fx.ActuatorFault(args.fault[0], (1.0, args.fault[1]))] if args.fault else []

    out = Path(args.out)
    name = args.name or f"{args.controller}_{args.reference}"
    npz, png = out / f"{name}.npz", out / f"{name}.png"
    created = _prepare_out(out)  # before the run: a bad --out fails at once
    for target in (npz, png):
        try:
            is_dir = target.is_dir()
        except OSError as exc:  # e.g. a name the file system refuses
            _remove_empty(created)
            raise _io_error(exc, target) from exc
        if is_dir:
            _remove_empty(created)
            raise _Exit(EXIT_IO, f"cannot write {str(target)!r}: it is a folder")
    try:
        with _bad_input(None, {"T": "--T", "Ts": "--Ts", "record_every": "--record-every"}):
            try:
                res = fx.simulate(p, ctrl, ref, args.T, sensor=sensor, friction=friction,
                                  disturbances=dist, compile=not args.no_compile,
                                  record_every=args.record_every)
            except ValueError as exc:  # the API's advice, in the command line's words
                raise ValueError(str(exc).replace("record_every=", "--record-every ")) from exc
    except _Exit:
        _remove_empty(created)  # refused before anything was written: leave no empty folder
        raise

    # Write first, report after: the outputs exist even if stdout is closed early.
    try:
        res.save(npz)
    except OSError as exc:
        raise _io_error(exc, npz) from exc
    fig = plot_runs([res], [args.controller.upper()], joint=1)
    try:
        fig.savefig(png, dpi=110)
    except OSError as exc:
        raise _io_error(exc, png) from exc
    finally:
        import matplotlib.pyplot as plt
        plt.close(fig)

    report = {"status": res.status, "message": res.message}
    for j in (0, 1):
        e = res.error[:, j]
        if len(res.t) >= 2:
            report[f"joint{j + 1}"] = {
                "rmse_deg": math.degrees(metrics.rmse(res.t, e)),
                "max_abs_error_deg": math.degrees(metrics.max_abs(res.t, e)),
                "chattering_Nm_per_s": metrics.chattering_index(res.t, res.tau[:, j]),
            }
    closed = None
    try:
        print(res.message)
        print(json.dumps(report, indent=2))
        print(f"wrote {npz} and {png}")
        sys.stdout.flush()  # the report first, then the diagnostic, in a terminal
    except BrokenPipeError as exc:
        closed = exc  # stdout closed early: still report a divergence on stderr
    if res.status != "ok":
        print(f"{PROG} simulate: {res.message}", file=sys.stderr)
    if closed is not None:
        raise closed
    if res.status != "ok":
        return EXIT_DIVERGED
    return EXIT_OK


def _reproduce(args) -> int:
    from flexexo.reproduction import reproduce, scenarios
    from flexexo.reproduction.matrix import write_snapshot

    with _bad_input("--scenarios"):
        cols = (scenarios.SCENARIOS if args.scenarios is None else
                [scenarios.scenario(k.strip()) for k in args.scenarios.split(",")])
    if args.workers is not None and args.workers < 1:
        raise _Exit(EXIT_USAGE, f"--workers: expected a positive integer, got {args.workers}")
    snapshot = None
    if args.snapshot:
        snapshot = Path(args.snapshot)
        if snapshot.is_dir():
            raise _Exit(EXIT_IO, f"--snapshot: cannot write {str(snapshot)!r}: it is a folder")
        if not snapshot.parent.is_dir():
            raise _Exit(EXIT_IO, f"--snapshot: cannot write {str(snapshot)!r}: "
                                 f"{str(snapshot.parent)!r} is not an existing folder")
        if not os.access(snapshot.parent, os.W_OK):
            raise _Exit(EXIT_IO, f"--snapshot: cannot write in the folder "
                                 f"{str(snapshot.parent)!r}")
    out = Path(args.out)
    _prepare_out(out)  # before the runs
    try:
        # run_all publishes the folder whole; only a complete run carries the fingerprint
        matrix = reproduce.run_all(out, scenarios=cols, workers=args.workers,
                                   progress=not args.no_progress)
        if snapshot is not None:
            written = write_snapshot(matrix, snapshot)
    except BrokenPipeError:
        raise
    except OSError as exc:
        raise _io_error(exc) from exc
    except ValueError as exc:  # out_dir holds files that are not a reproduction's
        raise _Exit(EXIT_USAGE, f"--out: {exc}") from exc
    if snapshot is not None:
        print(f"wrote {written}")
    for s in matrix.scenarios:
        counts = matrix.counts(s.key)
        print(f"{s.label:>32}: " + ", ".join(f"{n} {v}" for v, n in counts.items() if n))
    print(f"wrote {out / 'matrix.md'}, {out / 'matrix.json'} and {out / 'numbers.json'}")
    return EXIT_OK


def _export_problems(args) -> list[str]:
    """The ``export-c`` options given that do not apply to the controller."""
    smc_only = ("k1", "k2", "surface", "plane", "links")
    problems = [f"--{name}: applies only to --controller stsmc or istsmc, not to --controller pid"
                for name in smc_only if args.controller == "pid" and getattr(args, name) is not None]
    if args.controller != "istsmc" and args.lam is not None:
        problems.append(f"--lam: applies only to --controller istsmc, not to --controller "
                        f"{args.controller}")
    if args.controller != "pid" and args.pid_units is not None:
        problems.append(f"--pid-units: applies only to --controller pid, not to --controller "
                        f"{args.controller}")
    return problems


def _controller(args, model):
    """The controller of ``simulate``'s or ``export-c``'s options, with nominal model ``model``.

    Built by the controller's ``.paper`` factory (Table 2), with the options given
    replacing its values; the constructor's checks are the only ones (an option's
    value the constructor refuses names its argument, which the caller turns into
    the option).
    """
    import flexexo as fx

    if args.controller == "pid":
        return fx.PID.paper(Ts=args.Ts, units=getattr(args, "pid_units", None) or "degree")
    given = {k: getattr(args, k) for k in ("surface", "k1", "k2") if getattr(args, k) is not None}
    if args.controller == "stsmc":
        return fx.STSMC.paper(model, Ts=args.Ts, **given)
    if args.lam == -0.5:
        raise ValueError("lam: -1/2 is STSMC; use --controller stsmc")
    return fx.ISTSMC.paper(model, Ts=args.Ts, lam=args.lam, **given)


def _export_controller(args):
    """The controller that ``export-c`` writes, from its options."""
    import flexexo as fx

    model = None
    if args.controller != "pid":
        model = fx.Params.paper(links=args.links or "point_mass", plane=args.plane or "vertical")
    return _controller(args, model)


def _export(args) -> int:
    from flexexo import export

    problems = _export_problems(args)
    if problems:
        raise _Exit(EXIT_USAGE, "; ".join(problems))
    names = {"lam": "--lam", "k1": "--k1", "k2": "--k2", "Ts": "--Ts", "name": "--name",
             "out": "--out"}
    with _bad_input("--controller", names):
        ctrl = _export_controller(args)
    out = Path(args.out if args.out is not None else f"{args.controller}_c")
    created = _prepare_out(out)  # before writing: a bad --out fails at once
    try:
        with _bad_input("--controller", names):
            result = export.export_c(ctrl, out, name=args.name, params=args.params)
    except _Exit:
        _remove_empty(created)
        raise
    except OSError as exc:
        raise _io_error(exc) from exc
    for path in (result.header, result.source, result.harness, result.readme,
                 result.manifest):
        print(f"wrote {path}")
    print("build the replay harness with: " + " ".join(result.build_command()))
    return EXIT_OK


def _sweep(args) -> int:
    import time

    from flexexo import studies

    names = {"out": "--out", "workers": "--workers", "scheduler": "--scheduler",
             "max_chunks": "--max-chunks"}
    try:
        with _bad_input(args.spec):
            spec = studies.load_spec(args.spec)
    except OSError as exc:
        raise _Exit(EXIT_IO, f"SPEC: cannot read {args.spec!r}: {exc.strerror or exc}") from exc
    start = time.perf_counter()
    try:
        with _bad_input("--out", names):
            table = studies.run_sweep(args.spec, args.out, workers=args.workers,
                                      scheduler=args.scheduler, progress=not args.quiet,
                                      max_chunks=args.max_chunks)
    except OSError as exc:
        raise _io_error(exc) from exc
    took = time.perf_counter() - start
    out = Path(args.out)
    done = out / "results.parquet" if len(table) == spec.size else out / "chunks"
    print(f"{len(table)} of {spec.size} runs in {out} ({took:.1f} s); wrote {done}")
    return EXIT_OK


def _run(argv) -> int:
    args = _build_parser().parse_args(argv)
    command = {"simulate": _simulate, "reproduce": _reproduce, "export-c": _export,
               "sweep": _sweep}[args.command]
    try:
        return command(args)
    except _Exit as exc:
        print(f"{PROG} {args.command}: error: {exc.message}", file=sys.stderr)
        return exc.code


def _silence_closed_streams() -> None:
    """Point stdout (and stderr, if it is closed too) at devnull, so that the
    interpreter's final flush neither fails nor prints "Exception ignored"."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
    except OSError:
        return
    try:
        for stream in (sys.stdout, sys.stderr):
            if stream is None:
                continue
            if stream is sys.stderr:
                try:
                    stream.flush()
                    continue  # stderr still works: keep it
                except BrokenPipeError:
                    pass
                except (OSError, ValueError):
                    continue
            try:
                os.dup2(devnull, stream.fileno())
            except (OSError, ValueError, AttributeError):
                pass
    finally:
        os.close(devnull)


def main(argv=None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after the program name; by default ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit status: 0 success, 2 bad input, 3 I/O error, 4 the
        simulation diverged or lost the arm, 141 stdout closed early.
    """
    try:
        try:
            return _run(argv)
        finally:
            if sys.stdout is not None:
                sys.stdout.flush()  # a closed pipe shows here, not at the interpreter's exit
    except BrokenPipeError:
        _silence_closed_streams()
        return EXIT_PIPE


if __name__ == "__main__":
    raise SystemExit(main())
