"""The subcommands: ``simulate``, ``reproduce``, ``export-c`` and ``sweep``."""
from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

from flexexo.cli._base import PROG, EXIT_OK, EXIT_USAGE, EXIT_IO, EXIT_DIVERGED, _Exit, _check_name, _prepare_out, _remove_empty, _bad_input, _io_error
from flexexo.cli._parser import SIMULATE_DEFAULTS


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
    from flexexo.studies import study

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
    rows = study.ROWS[study.kind_of(spec)]
    print(f"{len(table)} of {spec.size} {rows} in {out} ({took:.1f} s); wrote {done}")
    return EXIT_OK
