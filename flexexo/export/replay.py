"""Building the harness, replaying a recorded run in C and in Python, and timing ``step``.
"""
from __future__ import annotations

import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from flexexo.control import Controller
from flexexo.export.folder import _record
from flexexo.export.interface import c_compiler, CExport, STRICT_CFLAGS

__all__ = ["build_harness", "replay_c", "replay_python", "time_step"]


# --------------------------------------------------------------------------- building and replaying

def build_harness(export: CExport, cc: str | None = None, output=None) -> Path:
    """Compile the replay harness of ``export`` with ``STRICT_CFLAGS``.

    Parameters
    ----------
    export : CExport
        What :func:`export_c` returned.
    cc : str, optional
        The C compiler; :func:`c_compiler` by default.
    output : path-like, optional
        The executable; ``<folder>/<name>_replay`` by default.

    Returns
    -------
    pathlib.Path
        The executable; one built in the export's folder is listed in its manifest, as
        the export's own files are.

    Raises
    ------
    RuntimeError
        If there is no C compiler, or it fails or warns (every warning is an
        error); the message holds the start of its output.
    """
    cc = cc or c_compiler()
    if cc is None:
        raise RuntimeError("no C compiler found ($CC, cc, gcc or clang)")
    cmd = export.build_command(cc, output)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {(proc.stderr or proc.stdout).strip()[:2000]}")
    exe = Path(cmd[cmd.index("-o") + 1])
    _record(export, exe)  # flexexo's own file: a later export into the folder may replace it
    return exe


def replay_c(export: CExport, csv, *, cc: str | None = None, out_csv=None) -> np.ndarray:
    """Replay the recorded run in ``csv`` through the harness of ``export``.

    The harness is built by :func:`build_harness` first, unless its
    executable is there and newer than the exported files.

    Parameters
    ----------
    export : CExport
        What :func:`export_c` returned.
    csv : path-like
        A run written by :meth:`flexexo.sim.results.SimulationResult.to_csv`
        (or any CSV naming the harness's columns).
    cc : str, optional
        The C compiler; :func:`c_compiler` by default.
    out_csv : path-like, optional
        Where the harness writes the torques; ``<csv stem>_<name>_tau.csv``
        beside ``csv`` by default.

    Returns
    -------
    numpy.ndarray, shape (N, 2)
        The torques of the C controller, one row per sample [N·m].

    Raises
    ------
    RuntimeError
        If the harness cannot be built, or exits non-zero (its message is
        included).
    """
    exe = export.folder / f"{export.name}_replay"
    sources = (export.source, export.header, export.harness)
    if not exe.is_file() or exe.stat().st_mtime < max(p.stat().st_mtime for p in sources):
        exe = build_harness(export, cc, exe)
    csv = Path(csv)
    out_csv = Path(out_csv) if out_csv is not None else csv.with_name(
        f"{csv.stem}_{export.name}_tau.csv")
    proc = subprocess.run([str(exe), str(csv), str(out_csv)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{exe.name} {csv} exited {proc.returncode}: {proc.stderr.strip()}")
    data = np.loadtxt(out_csv, delimiter=",", skiprows=1, ndmin=2)
    return data[:, 1:]


def replay_python(controller: Controller, y, ref) -> np.ndarray:
    """The torques ``controller`` commands, sample by sample, on recorded inputs.

    The controller is reset first, then stepped on each row as in a run.

    Parameters
    ----------
    controller : Controller
        The Python controller (it is reset, and left after the last sample).
    y : (N, 8) array_like
        Measurements, one row per sample [rad, rad/s] (a result's ``y``).
    ref : (N, 10) array_like
        References with their derivatives (a result's ``ref``).

    Returns
    -------
    numpy.ndarray, shape (N, 2)
        Commanded torques [N·m].

    Raises
    ------
    ValueError
        If ``y`` and ``ref`` are not 2-D with one row per sample.
    """
    y, ref = np.asarray(y, dtype=float), np.asarray(ref, dtype=float)
    if y.ndim != 2 or ref.ndim != 2 or len(y) != len(ref):
        raise ValueError(f"y, ref: expected 2-D arrays with one row per sample, got shapes "
                         f"{y.shape} and {ref.shape}")
    controller.reset()
    return np.array([controller.step(i * controller.Ts, y[i], ref[i]) for i in range(len(y))])


_TIMER = r"""/* Step timer for the exported controller "{n}", written by flexexo.export.time_step.
 * Steps it through the N_SAMPLES rows of y then r (doubles, native order) in argv[1],
 * argv[2] times from reset, timing every step with the monotonic clock; prints the mean
 * and the largest over the samples of each sample's least time [s]. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "{n}.h"

#define N_SAMPLES {n_samples}L

static double data[N_SAMPLES][{U}_N_Y + {U}_N_R];
static double best[N_SAMPLES];

int main(int argc, char **argv)
{{
    {n}_state s;
{params_decl}    double tau[{U}_N_TAU], total = 0.0, worst = 0.0;
    long i, k, repeats;
    FILE *f;
    if (argc != 3) return 1;
    f = fopen(argv[1], "rb");
    if (f == 0) return 1;
    if (fread(data, sizeof data, 1, f) != 1) {{
        fclose(f);
        return 1;
    }}
    fclose(f);
    repeats = atol(argv[2]);
    if (repeats < 1) return 1;
    if ({init} != {U}_OK) return 1;
    for (k = 0; k < repeats; ++k) {{
        {n}_reset(&s);
        for (i = 0; i < N_SAMPLES; ++i) {{
            struct timespec t0, t1;
            double dt;
            clock_gettime(CLOCK_MONOTONIC, &t0);
            if ({n}_step(&s, data[i], data[i] + {U}_N_Y, tau) != {U}_OK) return 3;
            clock_gettime(CLOCK_MONOTONIC, &t1);
            dt = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
            if (k == 0 || dt < best[i]) best[i] = dt;
        }}
    }}
    for (i = 0; i < N_SAMPLES; ++i) {{
        total += best[i];
        if (best[i] > worst) worst = best[i];
    }}
    printf("%.9g %.9g\n", total / (double)N_SAMPLES, worst);
    return 0;
}}
"""


def _header_size(export: CExport, what: str) -> int:
    """The ``#define <NAME>_<what>`` of the export's header."""
    found = re.search(rf"^#define {export.name.upper()}_{what} (\d+)", export.header.read_text(),
                      re.MULTILINE)
    if found is None:
        raise ValueError(f"export: expected a header defining {export.name.upper()}_{what}, "
                         f"got {str(export.header)!r}")
    return int(found.group(1))


def time_step(export: CExport, y, ref, *, repeats: int = 20,
              cc: str | None = None) -> tuple[float, float]:
    """Time one ``<name>_step`` of ``export`` in C, on recorded measurements and references.

    A timing program is built against the export's source with ``STRICT_CFLAGS`` (and
    ``-D_POSIX_C_SOURCE=199309L`` for the monotonic clock), in a temporary folder. It
    steps the controller through the rows of ``y`` and ``ref`` in order, ``repeats``
    times, each time from ``reset``, and reads the monotonic clock around every step. A
    sample's time is the least over the repeats (a step pre-empted by the operating system
    in one repeat does not count); the mean and the largest of these are returned. The
    clock is read inside the timed interval once, so each time includes that read (tens
    of nanoseconds on common systems). The numbers are those of the machine and compiler
    that run this function, not of a real-time target.

    Parameters
    ----------
    export : CExport
        What :func:`export_c` returned.
    y : (N, N_Y) array_like
        Measurements, one row per sample (a result's ``y``), in the header's order.
    ref : (N, N_R) array_like
        References with their derivatives, one row per sample (a result's ``ref``).
    repeats : int
        Passes over the samples, at least 1.
    cc : str, optional
        The C compiler; :func:`c_compiler` by default.

    Returns
    -------
    tuple of float
        ``(mean, worst)``: the mean and the largest per-sample step time [s].

    Raises
    ------
    ValueError
        If ``y`` and ``ref`` are not finite 2-D arrays with one row per sample and the
        header's numbers of columns, or ``repeats`` is not an integer >= 1.
    RuntimeError
        If there is no C compiler, the timing program does not build, or it fails (a
        step that refuses its sample, for one).
    """
    y, ref = np.asarray(y, dtype=float), np.asarray(ref, dtype=float)
    n_y, n_r = _header_size(export, "N_Y"), _header_size(export, "N_R")
    if (y.ndim != 2 or ref.ndim != 2 or len(y) != len(ref) or len(y) == 0
            or y.shape[1] != n_y or ref.shape[1] != n_r):
        raise ValueError(f"y, ref: expected 2-D arrays of one or more rows, one per sample, "
                         f"with {n_y} and {n_r} columns, got shapes {y.shape} and {ref.shape}")
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(ref))):
        raise ValueError("y, ref: expected finite values")
    if isinstance(repeats, bool) or int(repeats) != repeats or repeats < 1:
        raise ValueError(f"repeats: expected an integer >= 1, got {repeats!r}")
    cc = cc or c_compiler()
    if cc is None:
        raise RuntimeError("no C compiler found ($CC, cc, gcc or clang)")
    n, U = export.name, export.name.upper()
    if export.params == "compiled":
        params_decl, init = "", f"{n}_init(&s)"
    else:
        params_decl = f"    {n}_params params;\n"
        init = f"({n}_default_params(&params), {n}_init(&s, &params))"
    with tempfile.TemporaryDirectory(prefix="flexexo-timer-") as tmp:
        timer, data, exe = Path(tmp, "timer.c"), Path(tmp, "inputs.bin"), Path(tmp, "timer")
        timer.write_text(_TIMER.format(n=n, U=U, n_samples=len(y), params_decl=params_decl,
                                       init=init))
        np.ascontiguousarray(np.hstack([y, ref]), dtype=float).tofile(data)
        cmd = [cc, *STRICT_CFLAGS, "-D_POSIX_C_SOURCE=199309L", f"-I{export.folder}",
               str(timer), str(export.source), "-o", str(exe), "-lm"]
        build = subprocess.run(cmd, capture_output=True, text=True)
        if build.returncode != 0:
            raise RuntimeError(f"building the step timer failed: "
                               f"{(build.stderr or build.stdout).strip()[:2000]}")
        proc = subprocess.run([str(exe), str(data), str(int(repeats))], capture_output=True,
                              text=True)
        if proc.returncode != 0:
            what = "a step refused its sample" if proc.returncode == 3 else "it could not run"
            raise RuntimeError(f"the step timer exited {proc.returncode}: {what}")
    mean, worst = (float(x) for x in proc.stdout.split())
    return mean, worst
