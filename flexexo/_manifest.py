"""Manifests of the files a command wrote, so that it never overwrites what it did not write.

A writer (:func:`flexexo.reproduction.reproduce.run_all`, :func:`flexexo.export.export_c`) lists every file
it wrote in its folder, with its SHA-256, in :data:`MANIFEST`. A later run writes into a folder
only if it is empty or holds that writer's manifest and nothing but the files listed there,
unchanged; anything else (a user's file at the top or nested, a listed file edited since, a
link) is refused with a message naming it, before anything is written. Staging folders beside
the target carry their writer's process id, and :func:`remove_abandoned` removes those whose
writer is gone.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

from flexexo._version import __version__
from flexexo import _compile

#: The file in which a writer lists every file it wrote in its folder, with its SHA-256.
MANIFEST = "manifest.json"


def files(folder: Path) -> dict:
    """``{relative POSIX path: SHA-256}`` of every file under ``folder``, the manifest excepted.

    Links and anything that is neither a file nor a folder are listed with the hash ``None``,
    which no manifest holds: they make a folder foreign.
    """
    out = {}
    for p in sorted(Path(folder).rglob("*")):
        rel = p.relative_to(folder).as_posix()
        if rel == MANIFEST or (p.is_dir() and not p.is_symlink()):
            continue
        out[rel] = None if p.is_symlink() or not p.is_file() else _compile._sha256_file(p)
    return out


def write(folder: Path, writer: str, listed: dict | None = None, **extra) -> None:
    """Write ``folder``'s manifest: ``listed`` (``{path: SHA-256}``), or every file in it.

    ``extra`` entries (JSON values) are stored beside ``writer``, the version and the files.
    The manifest is replaced whole (a reader never sees half of it) and is mode 0644.
    """
    payload = {"writer": writer, "version": __version__, **extra,
               "files": files(folder) if listed is None else dict(sorted(listed.items()))}
    write_text(Path(folder) / MANIFEST, json.dumps(payload, indent=1) + "\n")


#: The names a writer signed its manifests with before the package was laid out in layers:
#: a folder it wrote then is still its own.
FORMER_WRITERS = {"flexexo.reproduction.reproduce.run_all": ("flexexo.reproduce.run_all",)}


def read(folder: Path, writer: str) -> dict | None:
    """``folder``'s manifest if ``writer`` wrote it, else None (none, unreadable, another's).

    A manifest signed with one of ``writer``'s :data:`FORMER_WRITERS` names is ``writer``'s.
    """
    try:
        listed = json.loads((Path(folder) / MANIFEST).read_text())
    except (OSError, ValueError):
        return None
    if (not isinstance(listed, dict)
            or listed.get("writer") not in (writer, *FORMER_WRITERS.get(writer, ()))
            or not isinstance(listed.get("files"), dict)):
        return None
    return listed


def check(folder: Path, writer: str, arg: str, who: str) -> dict:
    """Refuse ``folder`` unless it is missing, empty or holds only what ``writer`` listed.

    Parameters
    ----------
    folder : pathlib.Path
        The output folder.
    writer : str
        The manifest's ``writer`` entry that vouches for the folder.
    arg, who : str
        The argument named in the message, and the function named as the writer.

    Returns
    -------
    dict
        The files listed and present, unchanged (``{}`` for a new or empty folder).

    Raises
    ------
    ValueError
        If ``folder`` is a file, or holds anything but the files of ``writer``'s manifest
        as it listed them: the message names the first five.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"{arg}: expected a folder, got {str(folder)!r}, which is a file")
    if not folder.is_dir() or not any(folder.iterdir()):
        return {}
    expected = f"{arg}: expected a new folder or one written by {who}, got {str(folder)!r}"
    manifest = read(folder, writer)
    if manifest is None:
        names = sorted(p.name for p in folder.iterdir())
        raise ValueError(f"{expected}, which holds {names[:5]} and no {MANIFEST} of {who}")
    # "pending": what a writer listed before writing, so that one stopped halfway through
    # leaves each file either as listed or as it was about to write it, both its own
    listed, actual = manifest["files"], files(folder)
    pending = manifest.get("pending") if isinstance(manifest.get("pending"), dict) else {}
    foreign = sorted(k for k in actual if k not in listed and k not in pending)
    changed = sorted(k for k in actual if k not in foreign
                     and actual[k] not in (listed.get(k), pending.get(k)))
    if foreign:
        raise ValueError(f"{expected}, which also holds {foreign[:5]}")
    if changed:
        raise ValueError(f"{expected}, in which {changed[:5]} changed since {who} wrote them")
    return {k: h for k, h in actual.items() if h is not None}


def write_text(path: Path, text: str, encoding: str = "utf-8") -> str:
    """Write ``text`` to ``path`` whole (a reader never sees half a file), mode 0644.

    Returns
    -------
    str
        The SHA-256 of what was written.
    """
    return write_bytes(path, text.encode(encoding))


def write_bytes(path: Path, data: bytes) -> str:
    """Write ``data`` to ``path`` whole: a temporary file beside it, then renamed (mode 0644).

    Returns
    -------
    str
        The SHA-256 of what was written.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        # mkstemp makes the file private (0600); a written file is as open() would leave it
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return hashlib.sha256(data).hexdigest()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's process
    return True


def remove_abandoned(final: Path) -> None:
    """Remove the staging and old folders beside ``final`` whose writing process is gone.

    Their names are ``.<final name>.<pid>.<anything>.part`` or ``.old``; one whose process
    is alive (or this one) is left alone.
    """
    import shutil

    for p in final.parent.glob(f".{final.name}.*"):
        rest = p.name[len(final.name) + 2:]
        pid, _, tail = rest.partition(".")
        if (p.is_dir() and not p.is_symlink() and pid.isdigit() and tail.endswith((".part", ".old"))
                and int(pid) != os.getpid() and not _pid_alive(int(pid))):
            shutil.rmtree(p, ignore_errors=True)
