"""What every subcommand shares: the exit statuses, the parser's error form, checked output folders."""
from __future__ import annotations

import argparse
import contextlib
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
