"""The controllers as standalone C99, for a real-time target, with a replay harness.

``interface`` (what an export is: :class:`CExport`, the C compiler, the law's
signals), ``folder`` (:func:`export_c`, writing an export's folder) and
``replay`` (building the harness, replaying a recorded run in C and in Python,
timing ``step``); the C files themselves are written by private modules.

:func:`export_c` writes one controller's law — the CasADi Function
``law(xc, y, r, k) -> (tau, xc_next, diag)`` of :mod:`flexexo.control.base` —
as a C source and header that need nothing but a C99 compiler and libm: an
``init``, a ``reset`` and a ``step`` on a state struct the caller owns (no
globals, so several controllers live in one program), dimensions as
``#define``, no dynamic allocation. The law's constants ``k`` (gains, nominal
model) are compiled in or passed in a parameter struct, as the caller
chooses; ``init`` refuses, with documented codes, constants the Python
constructor would refuse and a sample time other than the law's. Beside
them it writes a replay harness (``main.c``) that reads a recorded run's
measurements and references from a CSV and writes the torques, a
``README.md`` with the build line, and ``manifest.json``, the files written
with their SHA-256 (a later export into the folder replaces only those).

What the C code computes is derived, not rewritten: the law is CasADi's own
generated code, post-processed only so that it compiles without a warning
under ``-std=c99 -Wall -Wextra -Werror -pedantic``. Sizes are read from the
Function and values from :meth:`~flexexo.control.base.Controller.constants`;
the controller's initial state (:meth:`~flexexo.control.base.Controller.initial_state`)
is mirrored by a second generated Function, a fixed combination of the law's
diagnostics at a zero state, found and checked against the Python method at
export.

:func:`replay_c` builds the harness and replays a CSV written by
:meth:`flexexo.sim.results.SimulationResult.to_csv`; :func:`replay_python` gives
the Python controller's torques on the same samples, for comparison.
:func:`time_step` times the C ``step`` alone on recorded inputs (the replay's
own time is mostly spent reading and writing its CSV).
"""
from flexexo.export.folder import export_c
from flexexo.export.interface import (PARAMS_MODES, REPLAY_TOL, STRICT_CFLAGS, CExport,
                                      c_compiler)
from flexexo.export.replay import build_harness, replay_c, replay_python, time_step

__all__ = ["CExport", "PARAMS_MODES", "STRICT_CFLAGS", "REPLAY_TOL", "c_compiler", "export_c",
           "build_harness", "replay_c", "replay_python", "time_step"]
