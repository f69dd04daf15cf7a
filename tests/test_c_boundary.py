"""The boundary with compiled code: every buffer and integer is checked before the call.

The C drivers trust what they are given: a settings vector one entry short is
read 8 bytes past its end, and an integer that does not fit C's ``long long``
is wrapped by ctypes (``record_every = 2**64`` became 0, and the driver's
``% every`` ended the interpreter with SIGFPE). Here each is a ``ValueError``
naming the vector or the argument, on the compiled path as on the VM.
"""
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import flexexo as fx
from flexexo import _compile
from flexexo.sim import engine, layouts, simulation
from flexexo.sim import closed_loop
from flexexo.sim import _runs

needs_cc = pytest.mark.skipif(_compile.find_compiler() is None, reason="no C compiler")
COMPILE = [pytest.param(True, marks=needs_cc, id="compiled"), pytest.param(False, id="vm")]

P = fx.Params.paper()
SINES = fx.Reference(fx.Sine(math.radians(-15), 0.5), fx.Sine(math.radians(20), 0.5))
LLONG_MAX = 2**63 - 1
BOUNDS = (50.0, 500.0)


def _loop(compile, n=50):
    """A horizon and everything one run of it takes: (horizon, xa0, U, P)."""
    ctrl, sensor = fx.ISTSMC.paper(P), fx.Sensor()
    horizon = closed_loop._horizon(ctrl, 5, compile, False, sensor.estimator(), "rk4")
    assert horizon.compiled == compile
    U = _runs._Inputs(SINES, ctrl.Ts, n, sensor, ())(0, n)
    xa0 = closed_loop._initial_augmented_state(ctrl, fx.rest_state([0.0, 0.0], P), U[0], sensor)
    settings = closed_loop._settings_vector(P, ctrl, None, sensor, np.full(2, np.inf))
    return horizon, xa0, U, settings


# --------------------------------------------------------------------------- buffers

@pytest.mark.parametrize("compile", COMPILE)
def test_a_settings_vector_one_entry_short_is_refused_naming_it(compile):
    """What a surface of two gains once made: a settings vector of 54 entries where the
    loop reads 55 (the compiled loop read past it and returned "ok")."""
    horizon, xa0, U, settings = _loop(compile)
    n = len(U)
    with pytest.raises(ValueError, match=r"^P: expected 55 settings, got 54"):
        engine.run_chunked(horizon, xa0, lambda k0, k1: U[k0:k1], n, settings[:-1], 1, BOUNDS)
    with pytest.raises(ValueError, match=r"^P: expected 55 settings, got 56"):
        engine.run_chunked(horizon, xa0, lambda k0, k1: U[k0:k1], n, np.r_[settings, 0.0], 1,
                           BOUNDS)


@pytest.mark.parametrize("compile", COMPILE)
def test_every_buffer_of_a_chunk_is_checked_against_its_layout(compile):
    horizon, xa0, U, settings = _loop(compile)
    n_xa = len(xa0)
    out = np.empty((len(U), layouts.RECORD.size))

    def call(xa=xa0, U_=U, P_=settings, out_=out, bounds=BOUNDS):
        return horizon.run_chunk(np.array(xa) if xa is xa0 else xa, U_, P_, 0, 1, bounds, out_)

    cases = [
        (dict(xa=np.zeros(n_xa - 1)), rf"^xa: expected shape \({n_xa},\)"),
        (dict(xa=np.zeros(n_xa, dtype=np.float32)), r"^xa: expected a C-contiguous float64"),
        (dict(U_=U[:, :-1].copy()), r"^U: expected shape \(any, 20\), got shape \(50, 19\)"),
        (dict(U_=np.asfortranarray(U)), r"^U: expected a C-contiguous float64"),
        (dict(U_=U.astype(np.float32)), r"^U: expected a C-contiguous float64"),
        (dict(P_=settings[:-1]), r"^P: expected 55 settings, got 54"),
        (dict(P_=settings.astype(np.float32)), r"^P: expected a C-contiguous float64"),
        (dict(P_=settings[None, :]), r"^P: expected 55 settings, got shape \(1, 55\)"),
        (dict(out_=out[:-1]), r"^out: expected at least 50 rows of 24"),
        (dict(out_=out[:, :-1].copy()), r"^out: expected at least 50 rows of 24"),
        (dict(out_=np.asfortranarray(out)), r"^out: expected a C-contiguous float64"),
        (dict(bounds=(50.0, 500.0, 1.0)), r"^bounds: expected shape \(2,\), got shape \(3,\)"),
    ]
    for kwargs, msg in cases:
        with pytest.raises(ValueError, match=msg):
            call(**kwargs)
    readonly = np.array(xa0)
    readonly.setflags(write=False)
    with pytest.raises(ValueError, match=r"^xa: expected a writable"):
        call(xa=readonly)
    written, stopped = call()  # and the layout it checks is the one that runs
    assert (written, stopped) == (len(U), None)


@needs_cc
def test_the_batch_driver_checks_its_buffers():
    horizon, xa0, U, settings = _loop(True)
    if horizon.lanes() is None:
        pytest.skip("no batch driver here")
    n = len(U)
    inputs = lambda k0, k1: U[k0:k1]  # noqa: E731
    with pytest.raises(ValueError, match=r"^P: expected 3 rows of 55 settings, got shape \(3, 54\)"):
        engine.run_batch(horizon, [xa0] * 3, inputs, n, [settings[:-1]] * 3, 1, BOUNDS)
    with pytest.raises(ValueError, match=r"^xa: expected 3 rows of"):
        engine.run_batch(horizon, [xa0[:-1]] * 3, inputs, n, [settings] * 3, 1, BOUNDS)
    with pytest.raises(ValueError, match=r"^U: expected shape \(50, 20\), got shape \(50, 19\)"):
        engine.run_batch(horizon, [xa0] * 3, lambda k0, k1: U[k0:k1, :-1], n, [settings] * 3,
                         1, BOUNDS)
    runs = engine.run_batch(horizon, [xa0] * 3, inputs, n, [settings] * 3, 1, BOUNDS)
    alone = engine.run_chunked(horizon, xa0, inputs, n, settings, 1, BOUNDS)
    for rec, stopped in runs:
        np.testing.assert_array_equal(rec, alone[0])
        assert stopped is None


# --------------------------------------------------------------------------- integers

HUGE = [2**63, 2**64, 2**64 + 1, 2**100]


@pytest.mark.parametrize("compile", COMPILE)
@pytest.mark.parametrize("every", HUGE + [0, -1, -2**63, -2**64])
def test_an_integer_outside_c_long_long_is_refused_by_the_engine(compile, every):
    horizon, xa0, U, settings = _loop(compile)
    inputs = lambda k0, k1: U[k0:k1]  # noqa: E731
    with pytest.raises(ValueError, match=rf"^every: expected an integer from 1 to {LLONG_MAX}, "
                                         rf"got {every}$"):
        engine.run_chunked(horizon, xa0, inputs, len(U), settings, every, BOUNDS)
    with pytest.raises(ValueError, match=rf"^chunk: expected an integer from 1 to {LLONG_MAX}, "
                                         rf"got {every}$"):
        engine.run_chunked(horizon, xa0, inputs, len(U), settings, 1, BOUNDS, chunk=every)
    with pytest.raises(ValueError, match=r"^k0: expected an integer from 0 to"):
        horizon.run_chunk(np.array(xa0), U, settings, every if every < 0 else -1, 1, BOUNDS,
                          np.empty((len(U), layouts.RECORD.size)))


@pytest.mark.parametrize("method, compile", [("compiled", True), ("compiled", False),
                                             ("python", True)], ids=["compiled", "vm", "python"])
@pytest.mark.parametrize("every", HUGE)
def test_record_every_past_c_long_long_is_a_one_line_error(method, compile, every):
    if compile and method == "compiled" and _compile.find_compiler() is None:
        pytest.skip("no C compiler")
    with pytest.raises(ValueError) as info:
        fx.simulate(P, fx.ISTSMC.paper(P), SINES, 0.1, method=method, compile=compile,
                    record_every=every)
    assert str(info.value) == (f"record_every: expected an integer from 1 to {LLONG_MAX} "
                               f"(keep one sample in that many), got {every}")
    with pytest.raises(ValueError, match=rf"^record_every: expected an integer from 1 to "
                                         rf"{LLONG_MAX} \(keep one sample in that many\), "
                                         rf"got {every}$"):
        fx.simulate_batch([P, P], fx.ISTSMC.paper(P), SINES, 0.1, workers=1, compile=compile,
                          record_every=every)


@pytest.mark.parametrize("compile", COMPILE)
@pytest.mark.parametrize("every", [2**31 - 1, 2**31, 2**32, 2**62, LLONG_MAX])
def test_record_every_at_and_past_2_31_keeps_the_first_sample_alone(compile, every):
    """Within C's range a huge decimation is no error: one sample kept, t = 0."""
    ctrl = fx.ISTSMC.paper(P)
    full = fx.simulate(P, ctrl, SINES, 0.2, compile=compile)
    res = fx.simulate(P, ctrl, SINES, 0.2, compile=compile, record_every=every)
    assert res.status == "ok" and res.t.tolist() == [0.0] and res.meta["record_every"] == every
    np.testing.assert_array_equal(res.x, full.x[:1])
    batch = fx.simulate_batch([P, P], ctrl, SINES, 0.2, workers=1, compile=compile,
                              record_every=every)
    for b in batch:
        np.testing.assert_array_equal(b.x, full.x[:1])


@pytest.mark.parametrize("T", [1e308, 1e300, 1e17])  # 1e17 s: 10**19 samples of 0.01 s
def test_a_horizon_of_more_samples_than_c_counts_is_refused_naming_T(T):
    with pytest.raises(ValueError, match=r"^T: expected a horizon of at most 9223372036854775807 "
                                         r"samples"):
        fx.simulate(P, fx.ISTSMC.paper(P), SINES, T, record_every=LLONG_MAX)
    with pytest.raises(ValueError, match=r"^T: expected a horizon of at most"):
        fx.simulate_batch([P], fx.ISTSMC.paper(P), SINES, T, workers=1, record_every=LLONG_MAX)


@needs_cc
def test_record_every_2_64_no_longer_kills_the_interpreter():
    """It once wrapped to 0 through ctypes and ended Python with SIGFPE (exit -8)."""
    code = textwrap.dedent("""
        import flexexo as fx
        p = fx.Params.paper()
        ref = fx.Reference(fx.Sine(-0.26, 0.5), fx.Sine(0.35, 0.5))
        try:
            fx.simulate(p, fx.ISTSMC.paper(p), ref, 0.1, record_every=2**64)
        except ValueError as exc:
            print(exc)
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert proc.stdout.startswith("record_every: expected an integer from 1 to")


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "flexexo", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


@pytest.mark.parametrize("args, option", [
    (["--record-every", str(2**64)], "--record-every"),
    (["--record-every", str(2**63)], "--record-every"),
    (["--T", "1e308"], "--T"),
    (["--T", "1e308", "--no-compile"], "--T"),
], ids=["record-every-2**64", "record-every-2**63", "T-1e308", "T-1e308-vm"])
def test_the_cli_refuses_huge_integers_and_horizons_in_one_line_exit_2(tmp_path, args, option):
    proc = _cli("simulate", *args, "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    err = proc.stderr.strip()
    assert "Traceback" not in proc.stderr and len(err.splitlines()) == 1, proc.stderr
    assert err.startswith(f"python -m flexexo simulate: error: {option}: expected "), err
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- chunks

@pytest.mark.parametrize("compile", COMPILE)
@pytest.mark.parametrize("chunk", [1, 7, 64])
def test_decimated_runs_over_many_chunks_equal_the_one_chunk_run(monkeypatch, compile, chunk):
    """The C driver writes only the rows its chunk owns: decimated records over chunks that
    do not divide the decimation are, bit for bit, those of the run in one chunk."""
    ctrl = fx.ISTSMC.paper(P)
    plants = [P, P.replace(m2=1.2 * P.m2), P.replace(m1=0.9 * P.m1)]
    kw = dict(compile=compile, record_every=3)
    whole = fx.simulate(P, ctrl, SINES, 1.0, **kw)
    whole_batch = fx.simulate_batch(plants, ctrl, SINES, 1.0, workers=1, **kw)
    python = fx.simulate(P, ctrl, SINES, 1.0, method="python", record_every=3)
    monkeypatch.setattr(engine, "CHUNK", chunk)
    cut = fx.simulate(P, ctrl, SINES, 1.0, **kw)
    cut_batch = fx.simulate_batch(plants, ctrl, SINES, 1.0, workers=1, **kw)
    cut_python = fx.simulate(P, ctrl, SINES, 1.0, method="python", record_every=3)
    assert len(cut.t) == 34 and cut.status == whole.status == "ok"
    for a, b in [(cut, whole), (cut_python, python)] + list(zip(cut_batch, whole_batch)):
        for name in ("t", "x", "y", "tau", "tau_applied", "ref", "diag"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
        assert a.message == b.message


# --------------------------------------------------------------------------- under ASan

_SANITIZE = ("-O1", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
             "-fno-omit-frame-pointer", "-ffp-contract=off")
_ASAN_ENV = {"ASAN_OPTIONS": "detect_leaks=0:abort_on_error=0",
             "UBSAN_OPTIONS": "print_stacktrace=1"}


def _sanitizer(tmp_path):
    """The C compiler, if it builds and runs a program under AddressSanitizer here, else None."""
    import os

    cc = _compile.find_compiler()
    if cc is None:
        return None
    src, exe = tmp_path / "probe.c", tmp_path / "probe"
    src.write_text("int main(void) { return 0; }\n")
    try:
        built = subprocess.run([cc, *_SANITIZE, str(src), "-o", str(exe)], capture_output=True,
                               timeout=120)
        ran = built.returncode == 0 and subprocess.run(
            [str(exe)], capture_output=True, timeout=60,
            env={**os.environ, **_ASAN_ENV}).returncode == 0
    except (OSError, subprocess.SubprocessError):
        return None
    return cc if ran else None


def _c_double(x: float) -> str:
    """``x`` exactly, as a C constant (hex float, or INFINITY: no limit on the torque)."""
    return x.hex() if math.isfinite(x) else ("INFINITY" if x > 0 else "-INFINITY")


def _c_array(name, values):
    return (f"static const double {name}[{np.size(values)}] = {{"
            + ", ".join(_c_double(float(x)) for x in np.ravel(values)) + "};\n")


_HARNESS = r"""
#include <stdio.h>
/* Runs the horizon over chunks of CHUNK samples, each chunk's inputs and records in heap
   buffers of exactly their size, and prints every record in hex. */
int main(void) {
  long long k0, n = N, chunk = CHUNK, every = EVERY;
  double *xa = malloc(sizeof XA0), bounds[2] = {50.0, 500.0};
  memcpy(xa, XA0, sizeof XA0);
  for (k0 = 0; k0 < n; k0 += chunk) {
    long long m = n - k0 < chunk ? n - k0 : chunk, i, stopped;
    long long rows = (k0 + m - 1) / every - (k0 > 0 ? (k0 - 1) / every : -1);
    double *u = malloc(sizeof(double) * m * FX_NU), *p = malloc(sizeof P_),
           *out = malloc(rows > 0 ? sizeof(double) * rows * FX_NREC : 1);
    memcpy(u, U_ + k0 * FX_NU, sizeof(double) * m * FX_NU);
    memcpy(p, P_, sizeof P_);
    if (flexexo_horizon(xa, u, p, m, k0, every, bounds, out, &stopped) != rows
        || stopped != -1) return 2;
    for (i = 0; i < rows * FX_NREC; ++i) printf("%a\n", out[i]);
    free(u); free(p); free(out);
  }
  free(xa);
  return 0;
}
"""


def test_the_driver_writes_only_its_records_under_address_sanitizer(tmp_path):
    """record_every > 1 over chunks that do not divide it, each chunk's records in a heap
    buffer of exactly their size: AddressSanitizer sees no write out of bounds, and the
    records are bit for bit those of the run in one chunk."""
    cc = _sanitizer(tmp_path)
    if cc is None:
        pytest.skip("no C compiler with AddressSanitizer here")
    horizon, xa0, U, settings = _loop(False, n=40)
    every, chunk = 3, 7
    whole, stopped = engine.run_chunked(horizon, xa0, lambda k0, k1: U[k0:k1], len(U),
                                        settings, every, BOUNDS)
    assert stopped is None and len(whole) == 14
    source = (engine._driver_source(engine._flattened(horizon.sample))
              + _c_array("XA0", xa0) + _c_array("P_", settings) + _c_array("U_", U)
              + f"#define N {len(U)}\n#define CHUNK {chunk}\n#define EVERY {every}\n"
              + _HARNESS)
    src, exe = tmp_path / "harness.c", tmp_path / "harness"
    src.write_text(source)
    built = subprocess.run([cc, *_SANITIZE, str(src), "-o", str(exe), "-lm"],
                           capture_output=True, text=True, timeout=600)
    assert built.returncode == 0, built.stderr[-3000:]
    import os
    ran = subprocess.run([str(exe)], capture_output=True, text=True, timeout=600,
                         env={**os.environ, **_ASAN_ENV})
    assert ran.returncode == 0, ran.stderr[-3000:]
    assert "runtime error" not in ran.stderr and "AddressSanitizer" not in ran.stderr
    got = np.array([float.fromhex(x) for x in ran.stdout.split()]).reshape(whole.shape)
    np.testing.assert_array_equal(got, whole)
