"""The command line's options: one subparser per subcommand, with its defaults and its epilogue."""
from __future__ import annotations

from flexexo.cli._base import PROG, _Parser, _Formatter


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
                         description="Run the grid of a study (see flexexo.studies.sweep.spec) in "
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
