"""The compiled-code cache: every fault either recompiles or falls back to the CasADi VM.

Each test gets its own ``$FLEXEXO_CACHE`` and empty in-process caches, so the
disk cache is really consulted. Results are compared with ``compile=False``
(the CasADi VM) to round-off.
"""
import math
import os
import stat
from pathlib import Path

import numpy as np
import pytest

import flexexo as fx
from flexexo import _compile
from flexexo.sim import simulation
from flexexo.sim import closed_loop

#: The compiled library and the VM run the same graph.
TOL = 1e-9
T = 0.2

pytestmark = pytest.mark.skipif(_compile.find_compiler() is None, reason="no C compiler")


def _clear():
    closed_loop._clear_caches()
    _compile._warned = False


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    path = tmp_path / "cache"
    monkeypatch.setenv("FLEXEXO_CACHE", str(path))
    _clear()
    yield path
    _clear()


def _controllers():
    p = fx.Params.paper()
    # Two structures, hence two libraries (the explicit ISTSMC would share STSMC's: λ is an
    # input of the explicit law)
    return p, {"STSMC": fx.STSMC.paper(model=p),
               "ISTSMC": fx.ISTSMC.paper(model=p, discretization="implicit")}


def _run(name, compile=True):
    p, ctrls = _controllers()
    ref = fx.Reference(fx.Sine(math.radians(-15), 0.5), fx.Sine(math.radians(20), 0.5))
    res = fx.simulate(p, ctrls[name], ref, T, compile=compile)
    closed_loop._clear_caches()
    return res


@pytest.fixture(scope="module")
def reference():
    """VM results, which never touch the disk cache."""
    out = {name: _run(name, compile=False) for name in ("STSMC", "ISTSMC")}
    _clear()
    return out


def _same(res, ref):
    for field in ("x", "tau_applied"):
        np.testing.assert_allclose(getattr(res, field), getattr(ref, field), rtol=0, atol=TOL)


def _libs(cache):
    return {p for p in cache.iterdir() if not p.name.endswith(".sha256") and p.is_file()}


def _replace(path: Path, data: bytes):
    """Overwrite ``path`` as another process would (a new file moved into place)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.chmod(tmp, 0o700)
    os.replace(tmp, path)


def _compiled_once(cache, name="STSMC"):
    res = _run(name)
    (lib,) = _libs(cache)
    return res, lib


def test_clean_cache_compiles_verifies_and_reuses(cache, reference):
    res, lib = _compiled_once(cache)
    _same(res, reference["STSMC"])
    assert stat.S_IMODE(cache.stat().st_mode) & 0o077 == 0
    assert not lib.stat().st_mode & 0o022
    side = lib.with_name(lib.name + ".sha256")
    assert side.read_text().split() == [_compile._sha256_file(lib), lib.name]
    mtime = lib.stat().st_mtime_ns
    _same(_run("STSMC"), reference["STSMC"])
    assert lib.stat().st_mtime_ns == mtime  # reused, not rebuilt


def test_swapped_with_another_controllers_library_recompiles(cache, reference):
    _, st_lib = _compiled_once(cache, "STSMC")
    _run("ISTSMC")
    (ist_lib,) = _libs(cache) - {st_lib}
    _replace(st_lib, ist_lib.read_bytes())
    _clear()
    _same(_run("STSMC"), reference["STSMC"])
    assert st_lib.read_bytes() != ist_lib.read_bytes()  # rebuilt, not loaded
    _same(_run("ISTSMC"), reference["ISTSMC"])


@pytest.mark.parametrize("fault", ["truncated", "emptied", "no hash file"])
def test_damaged_library_recompiles(cache, reference, fault):
    _, lib = _compiled_once(cache)
    good = lib.read_bytes()
    if fault == "truncated":
        _replace(lib, good[: len(good) // 2])
    elif fault == "emptied":
        _replace(lib, b"")
    else:
        lib.with_name(lib.name + ".sha256").unlink()
    _clear()
    _same(_run("STSMC"), reference["STSMC"])
    _compile.verify_library(lib)
    assert lib.stat().st_size > 0


def test_group_writable_library_recompiles(cache, reference):
    _, lib = _compiled_once(cache)
    os.chmod(lib, 0o777)
    _clear()
    _same(_run("STSMC"), reference["STSMC"])
    assert not lib.stat().st_mode & 0o022


def test_group_writable_folder_falls_back(cache, reference):
    _compiled_once(cache)
    os.chmod(cache, 0o777)
    _clear()
    with pytest.warns(RuntimeWarning, match="writable by group or others") as rec:
        _same(_run("STSMC"), reference["STSMC"])
    assert len(rec) == 1 and str(cache) in str(rec[0].message)


def test_unwritable_cache_falls_back(tmp_path, monkeypatch, reference):
    monkeypatch.delenv("CC", raising=False)
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("FLEXEXO_CACHE", str(blocker / "cache"))
    _clear()
    try:
        with pytest.warns(RuntimeWarning) as rec:
            _same(_run("STSMC"), reference["STSMC"])
            _same(_run("ISTSMC"), reference["ISTSMC"])
    finally:
        _clear()
    assert len(rec) == 1  # one warning per process, not per run
    assert str(blocker / "cache") in str(rec[0].message)


def test_compiler_that_writes_nothing_falls_back(cache, reference, monkeypatch):
    monkeypatch.setenv("CC", "true")
    assert Path(_compile.find_compiler()).name == "true"
    with pytest.warns(RuntimeWarning, match="wrote no library") as rec:
        _same(_run("STSMC"), reference["STSMC"])
        _same(_run("ISTSMC"), reference["ISTSMC"])
    assert len(rec) == 1
    assert _libs(cache) == set()


def test_library_that_fails_to_load_falls_back(cache, reference, monkeypatch, tmp_path):
    fake = tmp_path / "fakecc"
    fake.write_text('#!/bin/sh\nwhile [ "$1" != "-o" ]; do shift; done\n'
                    'echo "not a shared object" > "$2"\n')
    fake.chmod(0o755)
    monkeypatch.setenv("CC", str(fake))
    with pytest.warns(RuntimeWarning, match="failed to load") as rec:
        _same(_run("STSMC"), reference["STSMC"])
    assert len(rec) == 1


def test_key_covers_flags_and_compiler_version(monkeypatch, tmp_path):
    cc = _compile.find_compiler()
    base = _compile.library_path("int f;", "x", cc, tmp_path)
    monkeypatch.setattr(_compile, "compiler_version", lambda cc: "some other compiler 1.0")
    assert _compile.library_path("int f;", "x", cc, tmp_path) != base
    monkeypatch.undo()
    monkeypatch.setattr(_compile, "CFLAGS", (*_compile.CFLAGS, "-march=native"))
    assert _compile.library_path("int f;", "x", cc, tmp_path) != base


def test_a_vectorized_library_is_keyed_by_what_native_means_here(tmp_path, monkeypatch):
    """A library built with -march=native runs only on CPUs like the one that built it: its
    key names that CPU's target flags, so a cache folder shared across machines never hands
    one CPU's library to another."""
    cc = _compile.find_compiler()
    src = "int f(void) { return 1; }\n"
    plain = _compile.library_path(src, "x", cc, tmp_path)
    vec = _compile.library_path(src, "x", cc, tmp_path, _compile.VECTOR_CFLAGS)
    assert plain != vec
    assert _compile.native_target(cc)  # the compiler says what -march=native means
    monkeypatch.setattr(_compile, "native_target", lambda cc: "-march=another-cpu")
    assert _compile.library_path(src, "x", cc, tmp_path, _compile.VECTOR_CFLAGS) != vec
    assert _compile.library_path(src, "x", cc, tmp_path) == plain  # others do not depend on it


def test_the_result_names_the_vm_when_the_vm_ran(cache, reference, monkeypatch):
    """meta["method"] says what ran: compiled code, or CasADi's VM after a fallback."""
    assert reference["STSMC"].meta["method"] == "vm"  # compile=False
    compiled = _run("STSMC")
    assert compiled.meta["method"] == "compiled"
    monkeypatch.setenv("CC", "true")  # a compiler that writes nothing: the VM runs
    with pytest.warns(RuntimeWarning, match="wrote no library"):
        fallback = _run("STSMC")
    assert fallback.meta["method"] == "vm"
    p, ctrls = _controllers()
    ref = fx.Reference(fx.Sine(math.radians(-15), 0.5), fx.Sine(math.radians(20), 0.5))
    batch = fx.simulate_batch([p, p], ctrls["STSMC"], ref, T, workers=1)
    assert [r.meta["method"] for r in batch] == ["vm-batch"] * 2
    closed_loop._clear_caches()
    monkeypatch.delenv("CC")
    batch = fx.simulate_batch([p, p], ctrls["STSMC"], ref, T, workers=1)
    assert [r.meta["method"] for r in batch] == ["compiled-batch"] * 2
