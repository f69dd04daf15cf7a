"""Compile generated C code into shared libraries, cached by content hash.

A missing compiler is not an error: callers get ``None`` and fall back to
CasADi's own virtual machine, which gives the same numbers more slowly.

A cached library is only loaded after checking that

* the cache folder and the library are owned by the current user and not
  writable by group or others (otherwise anyone who can write there could
  run code in this process), and
* the library's sha256 matches the sidecar ``<lib>.sha256`` written, after
  the library, when it was compiled (so a library that was truncated,
  emptied or replaced by another one is never loaded).

A library that fails these checks, or fails to load, is deleted and compiled
again once; if that fails too, :func:`load_external` returns ``None`` and
warns (once per process) so that the caller falls back to the CasADi VM.
"""
from __future__ import annotations

import functools
import hashlib
import os
import shutil
import subprocess
import sysconfig
import tempfile
import warnings
from pathlib import Path

#: -ffp-contract=off: no fused multiply-adds, so that compiled code gives the same floats as
#: CasADi's virtual machine on every CPU (fusing would change the last bits where FMA exists).
#: -fno-semantic-interposition: CasADi's helpers (casadi_sq, …) have external linkage, and in
#: a shared library the compiler would otherwise call them through the PLT instead of inlining.
CFLAGS = ("-O2", "-ffp-contract=off", "-fno-semantic-interposition", "-fPIC", "-shared")
LIBS = ("-lm",)
#: Added for code meant to be vectorized (the batch's lanes): the CPU's own vector width.
#: Such a library runs only on CPUs like this one, so the key names the CPU's target flags.
#: -fno-trapping-math: without it gcc keeps ``floor`` scalar (one call per lane), since the
#: vector rounding might raise the inexact flag; values are the same, and no flag is read.
VECTOR_CFLAGS = ("-O3", "-march=native", "-mprefer-vector-width=512", "-fno-trapping-math")
#: Added for the single-run loop: this CPU's instructions (``floor`` inline, for one), the
#: same floats as without them (no fused multiply-add either way).
NATIVE_CFLAGS = ("-march=native",)
#: Permission bits that must be clear on the cache folder, its libraries and sidecars.
_UNSAFE_BITS = 0o022

#: True once the fallback warning has been given in this process.
_warned = False


class CacheError(RuntimeError):
    """The cache cannot provide a library that is safe to load (the message says why)."""


def find_compiler() -> str | None:
    """Path of a C compiler (``$CC``, ``cc`` or ``gcc``), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


@functools.lru_cache(maxsize=None)
def compiler_version(cc: str) -> str:
    """First line of ``cc --version`` (part of the cache key), or '' if it says nothing."""
    try:
        proc = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return ""
    lines = (proc.stdout or proc.stderr).strip().splitlines()
    return lines[0].strip() if lines else ""


@functools.lru_cache(maxsize=None)
def native_target(cc: str) -> str:
    """What ``-march=native`` means to ``cc`` here (the driver's expanded flags), or ''."""
    try:
        proc = subprocess.run([cc, "-march=native", "-E", "-v", "-x", "c", os.devnull],
                              capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return ""
    lines = [ln for ln in proc.stderr.splitlines() if "-march=" in ln and "cc1" in ln]
    return lines[0].split(" -", 1)[-1] if lines else proc.stderr[-2000:]


def cache_root() -> Path:
    """Cache folder for compiled libraries (``$FLEXEXO_CACHE`` or ~/.cache/flexexo)."""
    root = os.environ.get("FLEXEXO_CACHE") or Path.home() / ".cache" / "flexexo"
    return Path(root)


def _sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _check_owner_mode(path: Path, what: str) -> None:
    """Raise CacheError unless ``path`` is ours and not writable by group/others."""
    st = os.stat(path)
    if st.st_uid != os.getuid():
        raise CacheError(f"{what} {path} is owned by uid {st.st_uid}, not by this user")
    if st.st_mode & _UNSAFE_BITS:
        raise CacheError(f"{what} {path} is writable by group or others "
                         f"(mode {st.st_mode & 0o777:o})")


def _prepare_dir(cache_dir) -> Path:
    """The cache folder, created with mode 0o700 and checked to be safe."""
    out_dir = Path(cache_dir) if cache_dir else cache_root()
    try:
        out_dir.mkdir(mode=0o700, parents=True, exist_ok=True)
        if not out_dir.is_dir():
            raise CacheError(f"cache folder {out_dir} is not a folder")
        _check_owner_mode(out_dir, "cache folder")
        if not os.access(out_dir, os.W_OK | os.X_OK):
            raise CacheError(f"cache folder {out_dir} is not writable")
    except OSError as e:
        raise CacheError(f"cache folder {out_dir} is unusable: {e}") from e
    return out_dir


def _sidecar(lib: Path) -> Path:
    return lib.with_name(lib.name + ".sha256")


def library_path(source: str, name: str, cc: str, out_dir: Path, flags: tuple = ()) -> Path:
    """Where the library for ``source`` compiled by ``cc`` lives in ``out_dir``.

    The key covers the source, every flag, the compiler's path and its
    ``--version`` line, so a library is never reused across compilers or flags;
    with ``-march=native`` among ``flags``, also the CPU's target flags.
    """
    native = native_target(cc) if "-march=native" in flags else ""
    key = "\0".join([source, *CFLAGS, *flags, *LIBS, cc, compiler_version(cc), native])
    digest = hashlib.sha256(key.encode()).hexdigest()[:16]
    suffix = sysconfig.get_config_var("SHLIB_SUFFIX") or ".so"
    return out_dir / f"{name}_{digest}{suffix}"


def verify_library(lib: Path) -> None:
    """Raise CacheError unless ``lib`` is safe to load (see the module's docstring)."""
    side = _sidecar(lib)
    try:
        _check_owner_mode(lib.parent, "cache folder")
        _check_owner_mode(lib, "library")
        _check_owner_mode(side, "hash file")
        recorded = side.read_text().split()
        actual = _sha256_file(lib)
    except FileNotFoundError as e:
        raise CacheError(f"{e.filename} is missing") from e
    except OSError as e:
        raise CacheError(f"cannot check {lib}: {e}") from e
    if recorded != [actual, lib.name]:
        raise CacheError(f"library {lib} does not match its recorded sha256 "
                         "(truncated, emptied or replaced)")


def _remove(lib: Path) -> None:
    """Delete ``lib`` and its sidecar if they are ours (a failed delete is left to the rebuild)."""
    for path in (_sidecar(lib), lib):
        try:
            if path.lstat().st_uid == os.getuid():
                path.unlink()
        except OSError:
            pass


def _build(source: str, cc: str, lib: Path, flags: tuple = ()) -> None:
    """Compile ``source`` into ``lib`` and record its sha256; raise CacheError on failure."""
    try:
        with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
            c_file = Path(tmp, "source.c")
            c_file.write_text(source)
            tmp_lib = Path(tmp, lib.name)
            try:
                proc = subprocess.run([cc, *CFLAGS, *flags, str(c_file), "-o", str(tmp_lib), *LIBS],
                                      capture_output=True, text=True)
            except (OSError, subprocess.SubprocessError) as e:
                raise CacheError(f"compiler {cc} could not run: {e}") from e
            if proc.returncode != 0:
                raise CacheError(f"compiler {cc} failed: {proc.stderr.strip()[:500]}")
            if not tmp_lib.is_file() or tmp_lib.stat().st_size == 0:
                raise CacheError(f"compiler {cc} exited 0 but wrote no library")
            os.chmod(tmp_lib, 0o700)
            tmp_side = Path(tmp, "sidecar")
            tmp_side.write_text(f"{_sha256_file(tmp_lib)}  {lib.name}\n")
            os.chmod(tmp_side, 0o600)
            # Atomic, library first: a sidecar never vouches for a half-written library.
            os.replace(tmp_lib, lib)
            os.replace(tmp_side, _sidecar(lib))
    except OSError as e:
        raise CacheError(f"cannot write to the cache folder {lib.parent}: {e}") from e


def _ensure(source: str, name: str, cc: str, out_dir: Path, rebuild: bool,
            flags: tuple = ()) -> Path:
    """A verified library for ``source``: the cached one, or a new build."""
    lib = library_path(source, name, cc, out_dir, flags)
    if rebuild:
        _remove(lib)
    if not rebuild and (lib.exists() or _sidecar(lib).exists()):
        verify_library(lib)
        return lib
    _build(source, cc, lib, flags)
    verify_library(lib)
    return lib


def _warn_fallback(where, reason) -> None:
    global _warned
    if not _warned:
        _warned = True
        warnings.warn(f"flexexo: compiled-code cache {where} not used ({reason}); "
                      "running CasADi's virtual machine instead (same results, slower)",
                      RuntimeWarning, stacklevel=3)


def load_external(fn_name: str, source: str, name: str, cache_dir=None, loader=None,
                  flags: tuple = (), quiet: bool = False):
    """Load Function ``fn_name`` from ``source`` compiled into the cache, or None.

    ``None`` means "use the un-compiled Function": silently when there is no
    compiler, with one RuntimeWarning per process when the cache could not
    give a safe, loadable library even after deleting it and compiling once more
    (``quiet``: no warning, for code that has a compiled alternative). ``flags``
    are added to :data:`CFLAGS`.
    """
    if loader is None:
        import casadi as ca
        loader = ca.external
    cc = find_compiler()
    if cc is None:
        return None
    where = Path(cache_dir) if cache_dir else cache_root()
    try:
        out_dir = _prepare_dir(cache_dir)
    except CacheError as e:
        _warn_fallback(where, e)
        return None
    reason = None
    for attempt in range(2):
        try:
            lib = _ensure(source, name, cc, out_dir, rebuild=attempt > 0, flags=flags)
        except CacheError as e:
            reason = e
            continue
        try:
            return loader(fn_name, str(lib))
        except Exception as e:  # noqa: BLE001 -- whatever dlopen or CasADi says, fall back
            reason = f"library {lib} failed to load: {e}"
    if not quiet:
        _warn_fallback(where, reason)
    return None


def compile_c_source(source: str, name: str, cache_dir=None, flags: tuple = ()) -> Path | None:
    """Compile C ``source`` into a verified shared library; reuse it if already built.

    Returns ``None`` when there is no compiler or the library cannot be built
    or verified. ``flags`` are added to :data:`CFLAGS`.
    """
    cc = find_compiler()
    if cc is None:
        return None
    try:
        out_dir = _prepare_dir(cache_dir)
    except CacheError:
        return None
    for attempt in range(2):
        try:
            return _ensure(source, name, cc, out_dir, rebuild=attempt > 0, flags=flags)
        except CacheError:
            continue
    return None


def compile_c_file(path, cache_dir=None) -> Path | None:
    """Compile the C file at ``path`` (see :func:`compile_c_source`)."""
    path = Path(path)
    return compile_c_source(path.read_text(), path.stem, cache_dir=cache_dir)
