"""``main``: parse the arguments, run the subcommand, turn its failure into an exit status."""
from __future__ import annotations

import os
import sys

from flexexo.cli._base import PROG, EXIT_PIPE, _Exit
from flexexo.cli._parser import _build_parser
from flexexo.cli._commands import _simulate, _reproduce, _export, _sweep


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
