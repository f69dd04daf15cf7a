"""The controllers exported as standalone C: strict compilation, replay equal to Python, CLI.

The replays run recorded closed loops of the '+ sensing' rung (quantized
angles, estimated rates, so the measurements are not the state): Case 4 and
Case 2 with its actuator fault. Every test that compiles C skips, with the
reason, where no C compiler is installed.
"""
import importlib
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexexo as fx
from flexexo import _manifest, export
from flexexo.export import interface as export_interface
from flexexo.reproduction import reproduce, scenarios
from flexexo.reproduction.cases import FAULT_GAIN, FAULT_TIME, T_FAULT, run_case

ROOT = Path(__file__).resolve().parent.parent
cli = importlib.import_module("flexexo.cli")

REPLAY_TOL = export.REPLAY_TOL
CONTROLLERS = ("PID", "STSMC", "ISTSMC")
CASES = ("case4", "case2")


@pytest.fixture(scope="module")
def cc():
    found = export.c_compiler()
    if found is None:
        pytest.skip("no C compiler ($CC, cc, gcc or clang): the exported C is not compiled here")
    return found


@pytest.fixture(scope="module")
def assumptions():
    """The sensing rung as it was on Table 1's springs read per radian: there the sliding-mode
    runs ride through Case 2's fault (on the ladder's stiffer springs they diverge within
    seconds). What is tested is the replay, not the platform."""
    return scenarios.SENSING_AS_REVISED


@pytest.fixture(scope="module")
def runs(assumptions):
    """``{case: {controller: SimulationResult}}`` of the rung, recorded once."""
    return {case: run_case(case, assumptions) for case in CASES}


@pytest.fixture(scope="module")
def exports(assumptions, tmp_path_factory):
    """Each controller of the rung exported into its own folder (constants compiled in)."""
    root = tmp_path_factory.mktemp("export")
    return {name: export.export_c(ctrl, root / name)
            for name, ctrl in assumptions.controllers().items()}


def _rel(a, b):
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


def test_the_replay_comparison_tells_a_wrong_torque_from_round_off(cc, assumptions, runs,
                                                                   exports, tmp_path):
    """The check every replay test makes, ``_rel(τ_C, τ_py) <= REPLAY_TOL`` (per sample and
    joint, relative to max(1, |τ|)), on a real replay: one torque moved by 10 × the tolerance
    is a mismatch, moved by a tenth of it is not; and an export whose gain k1 differs by one
    part in 10⁹ (a wrong constant, far above round-off) is a mismatch."""
    run = runs["case4"]["ISTSMC"]
    csv = run.to_csv(tmp_path / "run.csv")
    tau_py = export.replay_python(assumptions.controllers()["ISTSMC"], run.y, run.ref)
    tau_c = export.replay_c(exports["ISTSMC"], csv, cc=cc)
    assert _rel(tau_c, tau_py) <= REPLAY_TOL
    i = int(np.argmax(np.abs(tau_py[:, 1])))
    assert abs(tau_py[i, 1]) > 1.0  # the relative part of the tolerance is what is tested
    for factor, agrees in ((10.0, False), (0.1, True)):
        moved = tau_c.copy()
        moved[i, 1] += factor * REPLAY_TOL * abs(tau_py[i, 1])
        assert (_rel(moved, tau_py) <= REPLAY_TOL) is agrees, factor
    ctrl = assumptions.controllers()["ISTSMC"]
    off = export.export_c(ctrl.replace(k1=ctrl.k1 * (1 + 1e-9)), tmp_path / "off", name="off")
    err = _rel(export.replay_c(off, csv, cc=cc), tau_py)
    assert err > 10 * REPLAY_TOL, f"a gain off by 1e-9 gave |Δτ|/max(1,|τ|) = {err:.3g}"


# --------------------------------------------------------------------------- replay

@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("name", CONTROLLERS)
def test_replay_equals_the_python_controller(cc, assumptions, runs, exports, case, name,
                                             tmp_path):
    run = runs[case][name]
    assert len(run.t) > 20  # a real stretch of closed loop, even where it diverges
    if case == "case2" and name != "PID":  # the fault acts within the replayed samples
        assert run.t[-1] > FAULT_TIME  # (Table 2's PID diverges before it: below)
    assert np.any(run.y != run.x)  # measurements, not the state: the sensors matter here
    csv = run.to_csv(tmp_path / f"{case}.csv")
    tau_c = export.replay_c(exports[name], csv, cc=cc)
    tau_py = export.replay_python(assumptions.controllers()[name], run.y, run.ref)
    assert tau_c.shape == tau_py.shape == run.tau.shape
    err = _rel(tau_c, tau_py)
    assert err <= REPLAY_TOL, f"{name} {case}: max |Δτ|/max(1,|τ|) = {err:.3g}"
    # and the closed loop's own record of what it commanded
    assert _rel(tau_c, run.tau) <= REPLAY_TOL


def test_a_pid_with_every_option_replays_through_the_fault(cc, assumptions, tmp_path):
    """Table 2's PID diverges before Case 2's fault in every scenario; this PID (motor-side
    feedback, so its initial state comes from the law; gravity; anti-windup at a limit it
    reaches; constants passed in a struct) runs through it, and replays equal to Python."""
    p = assumptions.model()
    ctrl = fx.PID(2.0, 1.0, 0.1, Ts=assumptions.Ts, feedback="motor", model=p, gravity=p,
                  Tf=0.02, tau_max=5.0)
    fault = fx.ActuatorFault(FAULT_TIME, (1.0, FAULT_GAIN))
    # This PID does not hold the arm (its error passes 1 rad within a second): the loss
    # criterion is off, since what is tested is the replay through the fault, not the arm.
    run = fx.simulate(assumptions.plant(), ctrl, scenarios.sine_reference(), T_FAULT,
                      disturbances=[fault], **assumptions.sim_kwargs(0), loss=None)
    assert run.ok and np.any(np.abs(run.tau) >= 5.0)  # the clamp and anti-windup act
    exp = export.export_c(ctrl, tmp_path / "pidm", name="pidm", params="struct")
    assert "pidm_params" in exp.header.read_text()
    tau_c = export.replay_c(exp, run.to_csv(tmp_path / "run.csv"), cc=cc)
    err = _rel(tau_c, export.replay_python(ctrl, run.y, run.ref))
    assert err <= REPLAY_TOL, f"max |Δτ|/max(1,|τ|) = {err:.3g}"


# --------------------------------------------------------------------------- the C interface

def test_strict_flags_need_the_post_processing(cc, exports, tmp_path):
    """CasADi's own output warns under -Wextra; the exported source compiles clean."""
    import casadi as ca

    law = fx.ISTSMC.paper(fx.Params.paper()).law
    cg = ca.CodeGenerator("raw", {"casadi_int": "int"})
    cg.add(law)
    cg.generate(str(tmp_path) + "/")
    strict = [cc, *export.STRICT_CFLAGS, "-c", "-o", str(tmp_path / "x.o")]
    raw = subprocess.run([*strict, str(tmp_path / "raw.c")], capture_output=True, text=True)
    assert raw.returncode != 0 and "unused parameter" in raw.stderr
    for exp in exports.values():
        done = subprocess.run([*strict, str(exp.source)], capture_output=True, text=True)
        assert done.returncode == 0 and done.stderr == "", done.stderr


_TWO = r"""
#include <math.h>
#include <stdio.h>
#include "pid.h"
#include "smc.h"

int main(void)
{
    pid_state a, a2;
    smc_state b;
    smc_params p;
    double y[PID_N_Y] = {0.1, -0.2, 0.0, 0.3, 0.1, -0.1, 0.0, 0.2};
    double r[PID_N_R] = {0.2, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    double ta[PID_N_TAU], ta2[PID_N_TAU], tb[SMC_N_TAU];
    int i;
    smc_default_params(&p);
    p.k[0] = NAN;
    if (smc_init(&b, &p) != SMC_ERR_INPUT) return 10;          /* refused */
    smc_default_params(&p);
    if (pid_init(&a) != PID_OK || pid_init(&a2) != PID_OK || smc_init(&b, &p) != SMC_OK)
        return 11;
    for (i = 0; i < 3; ++i) {
        if (pid_step(&a, y, r, ta) != PID_OK || smc_step(&b, y, r, tb) != SMC_OK) return 12;
        printf("%.17g %.17g %.17g %.17g\n", ta[0], ta[1], tb[0], tb[1]);
    }
    if (pid_step(&a2, y, r, ta2) != PID_OK) return 13;          /* states are independent */
    printf("%.17g %.17g\n", ta2[0], ta2[1]);
    y[3] = NAN;
    if (smc_step(&b, y, r, tb) != SMC_ERR_INPUT) return 14;     /* refused, nothing changed */
    return 0;
}
"""


def test_two_controllers_link_into_one_program(cc, paper_params, tmp_path):
    pid = fx.PID.paper()
    smc = fx.ISTSMC.paper(paper_params)
    a = export.export_c(pid, tmp_path / "a")
    b = export.export_c(smc, tmp_path / "b", name="smc", params="struct")
    main = tmp_path / "two.c"
    main.write_text(_TWO)
    exe = tmp_path / "two"
    build = subprocess.run([cc, *export.STRICT_CFLAGS, f"-I{a.folder}", f"-I{b.folder}",
                            str(main), str(a.source), str(b.source), "-o", str(exe), "-lm"],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    proc = subprocess.run([str(exe)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.returncode
    rows = [[float(x) for x in line.split()] for line in proc.stdout.splitlines()]
    y = np.array([0.1, -0.2, 0.0, 0.3, 0.1, -0.1, 0.0, 0.2])
    r = np.array([0.2, 0.1, 0, 0, 0, 0, 0, 0, 0, 0], dtype=float)
    pid.reset()
    smc.reset()
    for row in rows[:3]:
        assert row[0:2] == pid.step(0.0, y, r).tolist()
        assert row[2:4] == smc.step(0.0, y, r).tolist()
    pid.reset()
    assert rows[3] == pid.step(0.0, y, r).tolist()


def test_only_the_interface_is_exported(cc, exports, tmp_path):
    """No globals, and no symbol beyond init/reset/step (and default_params in struct mode)."""
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("no nm to list the object's symbols")
    exp = export.export_c(fx.STSMC.paper(fx.Params.paper()), tmp_path / "s", params="struct")
    for e, wanted in ((exports["PID"], {"pid_init", "pid_reset", "pid_step"}),
                      (exp, {"stsmc_init", "stsmc_reset", "stsmc_step", "stsmc_default_params"})):
        obj = tmp_path / f"{e.name}.o"
        subprocess.run([cc, *export.STRICT_CFLAGS, "-c", str(e.source), "-o", str(obj)], check=True)
        table = subprocess.run([nm, str(obj)], capture_output=True, text=True, check=True).stdout
        defined = {line.split()[-1] for line in table.splitlines()
                   if len(line.split()) == 3 and line.split()[1] in "TDBRC"}
        assert defined == wanted, table
        writable = [line for line in table.splitlines() if re.search(r" [dDbBC] ", line)]
        assert writable == [], f"{e.name}: data that is not read-only: {writable}"


def test_the_header_documents_every_input_and_output(exports):
    for name, exp in exports.items():
        text = exp.header.read_text()
        law = scenarios.AS_DESIGNED.controllers()[name].law
        U = exp.name.upper()
        sizes = {"N_STATE": law.size1_in(0), "N_Y": law.size1_in(1), "N_R": law.size1_in(2),
                 "N_K": law.size1_in(3), "N_TAU": law.size1_out(0), "N_DIAG": law.size1_out(2)}
        for key, n in sizes.items():
            assert re.search(rf"^#define {U}_{key} {n}\b", text, re.M), (name, key)
        for sym, n in (("y", sizes["N_Y"]), ("r", sizes["N_R"]), ("tau", sizes["N_TAU"]),
                       ("diag", sizes["N_DIAG"]), ("k", sizes["N_K"])):
            for i in range(n):
                assert re.search(rf"^ \*     {sym}\[{i}\]  \S+", text, re.M), (name, sym, i)
        assert "y[0]  y_q1 [rad]" in text and "r[9]  qr2_d4 [rad/s^4]" in text
        assert "tau[1]  tau2 [N*m]" in text and f"#define {U}_TS 0.01" in text
        # the sample time the law reads is its last constant, the value of _TS
        last = re.search(rf"^ \*     k\[{sizes['N_K'] - 1}\]  (\S+)", text, re.M).group(1)
        assert float(last) == 0.01, (name, last)
        for f in (exp.header, exp.source, exp.harness, exp.readme):
            assert f.read_bytes().isascii(), f
        assert "malloc" not in exp.source.read_text() and "static double" not in \
            exp.source.read_text()


def test_the_harness_reports_bad_input(cc, exports, runs, tmp_path):
    run = runs["case4"]["ISTSMC"]
    exe = export.build_harness(exports["ISTSMC"], cc, tmp_path / "replay")
    good = run.to_csv(tmp_path / "run.csv")
    lines = good.read_text().splitlines()

    def replay(text):
        src = tmp_path / "in.csv"
        src.write_text(text)
        return subprocess.run([str(exe), str(src), str(tmp_path / "out.csv")],
                              capture_output=True, text=True)

    header = lines[0].replace("y_dq2", "y_dq2_renamed")
    out = replay("\n".join([header, *lines[1:4]]) + "\n")
    assert out.returncode == 2 and "y_dq2" in out.stderr
    row = lines[2].split(",")
    row[lines[0].split(",").index("y_dq2 [rad/s]")] = "nan"
    out = replay("\n".join([lines[0], lines[1], ",".join(row)]) + "\n")
    assert out.returncode == 3 and "line 3" in out.stderr
    out = replay("\n".join([lines[0], lines[1] + ",1"]) + "\n")
    assert out.returncode == 2 and "line 2" in out.stderr
    # columns in another order, extra columns, no t: the same torques as the file as written
    out = replay(good.read_text())
    assert out.returncode == 0, out.stderr
    as_written = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)[:, 1:]
    assert _rel(as_written, run.tau) <= export.REPLAY_TOL
    names = lines[0].split(",")
    order = [names.index(n) for n in names if n.startswith(("qr", "y_"))][::-1]
    body = [",".join(ln.split(",")[i] for i in order) for ln in lines[1:]]
    out = replay("\n".join([",".join(names[i] for i in order), *body]) + "\n")
    assert out.returncode == 0, out.stderr
    tau = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)[:, 1:]
    np.testing.assert_array_equal(tau, as_written)


# --------------------------------------------------------------------------- refusals

class _Odd(fx.STSMC):
    """A controller whose initial state is not made of the law's diagnostics."""

    def initial_state(self, y, r):
        return np.asarray(y, dtype=float)[0:2] ** 2


@pytest.mark.parametrize("kwargs, needle", [
    ({"name": "1st"}, "name: expected a C identifier"),
    ({"name": "static"}, "name: expected a C identifier"),
    ({"name": "a-b"}, "name: expected a C identifier"),
    ({"params": "global"}, "params: expected one of"),
])
def test_bad_arguments_are_refused(paper_params, tmp_path, kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        export.export_c(fx.ISTSMC.paper(paper_params), tmp_path / "x", **kwargs)
    assert not (tmp_path / "x").exists()


def test_what_cannot_be_exported_is_refused(paper_params, tmp_path):
    with pytest.raises(ValueError, match="controller: expected a flexexo Controller"):
        export.export_c(object(), tmp_path)
    with pytest.raises(ValueError, match="controller: expected an initial_state"):
        export.export_c(_Odd.paper(paper_params), tmp_path / "odd")
    export.export_c(fx.PID.paper(), tmp_path / "one")
    export.export_c(fx.PID.paper(Ts=0.001), tmp_path / "one")  # the same name: re-export
    with pytest.raises(ValueError, match="out: expected a folder without another export"):
        export.export_c(fx.STSMC.paper(paper_params), tmp_path / "one")
    assert "PID_TS 0.001" in (tmp_path / "one" / "pid.h").read_text()


def test_initial_state_is_mirrored(paper_params, rng):
    """The C init's selection reproduces initial_state for each kind of controller."""
    p = paper_params
    for ctrl in (fx.PID.paper(), fx.PID.paper(feedback="motor", model=p), fx.ISTSMC.paper(p)):
        k = ctrl.constants()
        S = export_interface._initial_state_selection(ctrl, ctrl.law, k, rng)
        assert set(np.unique(S)) <= {0.0, 1.0}
        y, r = rng.uniform(-1, 1, 8), rng.uniform(-1, 1, 10)
        d = np.array(ctrl.law(np.zeros(ctrl.n_state), y, r, k)[2]).ravel()
        np.testing.assert_array_equal(S @ d, ctrl.initial_state(y, r))


def test_replay_python_checks_its_inputs(paper_params):
    with pytest.raises(ValueError, match="y, ref: expected 2-D arrays"):
        export.replay_python(fx.PID.paper(), np.zeros((3, 8)), np.zeros((2, 10)))


# --------------------------------------------------------------------------- step time

def test_time_step_times_the_step_of_each_export(cc, runs, exports, tmp_path, assumptions):
    """Every controller is timed on recorded inputs, compiled constants or a struct; no
    timing is judged beyond 'positive, and under the 1 ms of a 1 kHz loop' (the benchmark
    judges the target)."""
    run = runs["case4"]["ISTSMC"]
    struct = export.export_c(assumptions.controllers()["STSMC"], tmp_path / "s", name="sts",
                             params="struct")
    for exp in (*exports.values(), struct):
        mean, worst = export.time_step(exp, run.y, run.ref, repeats=2, cc=cc)
        assert 0.0 < mean <= worst < 1e-3, (exp.name, mean, worst)
    assert sorted(p.name for p in struct.folder.iterdir()) == [
        "README.md", "main.c", "manifest.json", "sts.c", "sts.h"]  # nothing left behind


def test_time_step_refuses_bad_input(exports, runs):
    exp, run = exports["PID"], runs["case4"]["ISTSMC"]
    for y, ref in ((run.y[:, :7], run.ref), (run.y, run.ref[:-1]), (run.y[:0], run.ref[:0]),
                   (run.y[0], run.ref[0])):
        with pytest.raises(ValueError, match=r"^y, ref: expected 2-D arrays of one or more rows"):
            export.time_step(exp, y, ref)
    bad = run.y.copy()
    bad[3, 0] = np.nan
    with pytest.raises(ValueError, match=r"^y, ref: expected finite values"):
        export.time_step(exp, bad, run.ref)
    for repeats in (0, 1.5, True):
        with pytest.raises(ValueError, match=r"^repeats: expected an integer >= 1"):
            export.time_step(exp, run.y, run.ref, repeats=repeats)


# --------------------------------------------------------------------------- command line

def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "flexexo", "export-c", *args], text=True,
                          capture_output=True, cwd=cwd)


def test_cli_writes_the_export_and_the_build_line(tmp_path):
    out = _cli("--controller", "stsmc", "--k1", "55", "--surface", "literal", "--plane",
               "horizontal", "--params", "struct", "--name", "arm", "--out", "c", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    folder = tmp_path / "c"
    assert sorted(p.name for p in folder.iterdir()) == ["README.md", "arm.c", "arm.h", "main.c",
                                                        "manifest.json"]
    assert "wrote c/manifest.json" in out.stdout
    assert "cc -std=c99" in out.stdout and "arm.c" in out.stdout
    from flexexo.paper import surface_gains

    want = fx.STSMC(surface_gains("literal"), 55.0, 200.0, 0.01,
                    fx.Params.paper(plane="horizontal")).constants()
    header = (folder / "arm.h").read_text()
    got = [float(x) for x in re.findall(r"^ \*     k\[\d+\]  (\S+)$", header, re.M)]
    assert got == want.tolist()
    assert "arm_default_params" in header


def test_cli_default_folder_is_named_for_the_controller(tmp_path):
    out = _cli("--controller", "pid", "--pid-units", "radian", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "pid_c" / "pid.c").is_file()
    want = fx.PID.paper(units="radian").constants()
    assert repr(float(want[0])) in (tmp_path / "pid_c" / "pid.h").read_text()


@pytest.mark.parametrize("args, option", [
    (["--controller", "pid", "--k1", "3"], "--k1"),
    (["--controller", "pid", "--plane", "horizontal"], "--plane"),
    (["--controller", "stsmc", "--lam", "-0.4"], "--lam"),
    (["--controller", "istsmc", "--pid-units", "radian"], "--pid-units"),
    (["--lam", "0.2"], "--lam"),
    (["--Ts", "-1"], "--Ts"),
    (["--name", "9lives"], "--name"),
])
def test_cli_refuses_bad_input_in_one_line(tmp_path, args, option):
    out = _cli(*args, "--out", "x/y", cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    err = out.stderr.strip()
    assert len(err.splitlines()) == 1 and option in err and "Traceback" not in out.stderr
    assert list(tmp_path.iterdir()) == []  # nothing written, no folder left


def test_cli_io_errors_exit_3(tmp_path):
    (tmp_path / "file").write_text("")
    out = _cli("--out", "file/sub", cwd=tmp_path)
    assert out.returncode == 3 and "--out" in out.stderr
    assert cli.main(["export-c", "--controller", "pid", "--out", str(tmp_path / "p")]) == 0
    assert cli.main(["export-c", "--controller", "stsmc", "--out", str(tmp_path / "p")]) == 2


def test_cli_help_documents_the_exit_codes(tmp_path):
    out = subprocess.run([sys.executable, "-m", "flexexo", "export-c", "--help"], text=True,
                         capture_output=True, cwd=tmp_path)
    assert out.returncode == 0
    for code, what in [(0, "success"), (2, "bad input"), (3, "I/O error"), (141, "stdout")]:
        assert re.search(rf"^\s+{code}\s+{what}", out.stdout, re.M), out.stdout


# --------------------------------------------------------------------------- docs and benchmark

def test_the_module_documents_its_parameters(load_module):
    checker = load_module("tests/test_docstrings.py", "docstring_checker")
    problems = []
    for name in export.__all__:
        obj = getattr(export, name)
        if isinstance(obj, type):
            problems += checker.check_class(obj)
            for _, meth in checker.public_methods(obj):
                problems += checker.check_function(meth)
        elif callable(obj):
            problems += checker.check_function(obj)
    assert problems == [], "\n".join(problems)


def test_quick_benchmark_runs(cc, capsys, load_module):
    """The smoke run times every controller and judges nothing (no timing is asserted)."""
    bench = load_module("benchmarks/bench_export_c.py")
    assert bench.main(["--quick"]) == 0
    out = capsys.readouterr().out
    assert out.count("step in C") == 3 and "target met" not in out


def test_benchmark_exit_status_follows_the_target(monkeypatch, capsys, load_module):
    bench = load_module("benchmarks/bench_export_c.py")
    fast = {"PID": {"mean": 1e-7, "worst": 2e-7, "samples": 10}}
    slow = {**fast, "ISTSMC": {"mean": 1e-4, "worst": 2 * bench.TARGET_STEP_S, "samples": 10}}
    for m, code in ((fast, 0), (slow, 1)):
        monkeypatch.setattr(bench, "measure", lambda quick, m=m: m)
        assert bench.main([]) == code
        assert ("target NOT met" in capsys.readouterr().out) == (code == 1)

    def broken(quick):
        raise RuntimeError("no C compiler found")

    monkeypatch.setattr(bench, "measure", broken)
    assert bench.main([]) == 2


# --------------------------------------------------------------------------- init checks its inputs

#: The return codes the header defines, by suffix (the harness and the README name them too).
CODES = {"OK": 0, "ERR_INPUT": 1, "ERR_OUTPUT": 2, "ERR_TS": 3, "ERR_RANGE": 4, "ERR_INIT": 5}

_PROBE = r"""
#include <stdio.h>
#include "{n}.h"

/* One line of {U}_N_K constants per call of init: prints init's code, then step's on a
 * fixed sample (what step says of a state whose init refused). */
int main(void)
{{
    {n}_state s;
    {n}_params p;
    double y[{U}_N_Y] = {{0.1, -0.2, 0.0, 0.3, 0.1, -0.1, 0.0, 0.2}};
    double r[{U}_N_R] = {{0.2, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0}};
    double tau[{U}_N_TAU];
    int i, code;
    for (;;) {{
        for (i = 0; i < {U}_N_K; ++i)
            if (scanf("%lf", &p.k[i]) != 1) return 0;
        code = {n}_init(&s, &p);
        printf("%d %d\n", code, {n}_step(&s, y, r, tau));
    }}
}}
"""


def _probe(cc, exp, rows, tmp_path):
    """``[(init's code, step's code)]`` of ``exp`` (struct mode) for each row of constants."""
    src, exe = tmp_path / f"probe_{exp.name}.c", tmp_path / f"probe_{exp.name}"
    src.write_text(_PROBE.format(n=exp.name, U=exp.name.upper()))
    subprocess.run([cc, *export.STRICT_CFLAGS, f"-I{exp.folder}", str(src), str(exp.source),
                    "-o", str(exe), "-lm"], check=True, capture_output=True)
    # %.17g and nan/inf read back exactly with scanf
    text = "".join(" ".join(f"{x:.17g}" for x in row) + "\n" for row in rows)
    out = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    return [tuple(int(x) for x in line.split()) for line in out.stdout.splitlines()]


def _rebuilt(ctrl, k):
    """The controller of ``ctrl``'s class and structure whose constants() are ``k``, or None.

    What the Python constructor accepts, read back from a constants vector: the oracle the C
    init must agree with (plus its one rule of its own: Ts equal to the build's).
    """
    n = len(fx.PARAM_NAMES)
    k = [float(x) for x in k]
    try:
        if isinstance(ctrl, fx.PID):
            ch, at = {"kp": k[0:2], "ki": k[2:4], "kd": k[4:6], "Ts": k[-1]}, 6
            if ctrl.gravity is not None:
                ch["gravity"], at = fx.Params.from_vector(k[at:at + n]), at + n
            if ctrl.model is not None:
                ch["model"] = fx.Params.from_vector(k[at:at + n])
        else:
            ch = {"c": k[0:3], "k1": k[3], "k2": k[4], "model": fx.Params.from_vector(k[5:5 + n]),
                  "Ts": k[-1]}
            if not isinstance(ctrl, fx.STSMC):  # STSMC fixes λ and its exponent
                ch["lam"] = k[5 + n]
                if ctrl.exponent is not None:
                    ch["exponent"] = k[6 + n]
        new = ctrl.replace(**ch)
    except ValueError:
        return None
    same = (new.structure() == ctrl.structure()
            and np.array_equal(new.constants(), np.array(k), equal_nan=False))
    return new if same else None


def _probes(x: float) -> list:
    """Values to try in place of a constant ``x``: each side of every bound the laws have."""
    near = lambda a, b: float(np.nextafter(a, b))  # noqa: E731
    return sorted({0.0, -0.0, -x, 0.5 * x, 1.5 * x, 2.0 * x, near(x, np.inf), near(x, -np.inf),
                   near(0.0, 1.0), near(0.0, -1.0), -0.5, near(-0.5, -1.0), near(-0.5, 0.0),
                   1.0, 5.0, 1e300, -1e300}, key=repr)


def _mirrored(paper_params):
    p = paper_params
    return {"istsmc": fx.ISTSMC.paper(p),
            "istsmc_p": fx.ISTSMC.paper(p, exponent=0.8),
            "istsmc_i": fx.ISTSMC.paper(p, discretization="implicit"),
            "stsmc": fx.STSMC.paper(p),
            "pid": fx.PID(2.0, 1.0, 0.1, Ts=0.01, feedback="motor", model=p, gravity=p)}


def test_init_accepts_exactly_what_the_constructor_accepts(cc, paper_params, tmp_path):
    """Every constant, moved to each side of each bound: the C init accepts the constants iff
    the Python constructor builds a controller of the same structure with them (and their Ts
    is the one the law was built for); a state init refused is refused by step."""
    for name, ctrl in _mirrored(paper_params).items():
        exp = export.export_c(ctrl, tmp_path / name, name=name, params="struct")
        k = ctrl.constants()
        rows, want = [k], [True]
        for i, x in enumerate(k):
            for val in _probes(float(x)):
                row = k.copy()
                row[i] = val
                rows.append(row)
                want.append(_rebuilt(ctrl, row) is not None and row[-1] == ctrl.Ts)
        got = _probe(cc, exp, rows, tmp_path)
        assert len(got) == len(rows)
        wrong = [(i, rows[i].tolist(), got[i]) for i in range(len(rows))
                 if (got[i][0] == CODES["OK"]) != want[i]]
        assert wrong == [], f"{name}: {len(wrong)} disagreements, first {wrong[:2]}"
        # (accepted constants may still give a torque too large for a double: ERR_OUTPUT)
        assert all((step == CODES["ERR_INIT"]) == (init != CODES["OK"]) for init, step in got)
        assert got[0] == (CODES["OK"], CODES["OK"])
        assert sum(want) < len(want) // 2  # the probes do cross the bounds


def test_init_refusals_return_their_documented_codes(cc, paper_params, tmp_path):
    ctrl = fx.ISTSMC.paper(paper_params)
    exp = export.export_c(ctrl, tmp_path / "i", params="struct")
    k = ctrl.constants()
    n = len(fx.PARAM_NAMES)
    at = {"k1": 3, "k2": 4, "m1": 5, "lam": 5 + n, "p": 6 + n, "Ts": len(k) - 1}

    def with_(**changes):
        row = k.copy()
        for key, val in changes.items():
            row[at[key]] = val
        return row

    cases = [
        (with_(Ts=0.0), "ERR_TS"), (with_(Ts=-0.01), "ERR_TS"), (with_(Ts=np.nan), "ERR_TS"),
        (with_(Ts=np.inf), "ERR_TS"), (with_(Ts=0.001), "ERR_TS"),
        (with_(Ts=float(np.nextafter(0.01, 1.0))), "ERR_TS"),
        (with_(k1=np.nan), "ERR_INPUT"), (with_(m1=np.inf), "ERR_INPUT"),
        (with_(k1=-40.0), "ERR_RANGE"), (with_(k2=0.0), "ERR_RANGE"),
        (with_(lam=5.0, p=6.0), "ERR_RANGE"), (with_(lam=0.0, p=1.0), "ERR_RANGE"),
        (with_(lam=-0.6, p=0.4), "ERR_RANGE"), (with_(m1=-1.8), "ERR_RANGE"),
        (with_(lam=-0.2), "ERR_RANGE"),  # λ alone: p would no longer be 1 + λ, a hybrid law
        (with_(lam=-0.2, p=0.8), "OK"), (with_(lam=-0.5, p=0.5), "OK"), (k, "OK"),
    ]
    got = _probe(cc, exp, [row for row, _ in cases], tmp_path)
    assert [CODES[want] for _, want in cases] == [code for code, _ in got]
    header, readme = exp.header.read_text(), exp.readme.read_text()
    for suffix, code in CODES.items():
        assert re.search(rf"^#define ISTSMC_{suffix} {code}\b", header, re.M), suffix
        assert f"ISTSMC_{suffix}" in readme, suffix


def test_a_compiled_table_is_checked_by_init_too(cc, paper_params, runs, exports, tmp_path):
    """The constants compiled in go through the same checks: a table edited by hand to another
    sample time is refused by init (the harness says so and exits 1), the table as exported
    replays bit for bit as before."""
    exp = exports["ISTSMC"]
    run = runs["case4"]["ISTSMC"]
    csv = run.to_csv(tmp_path / "run.csv")
    np.testing.assert_array_equal(export.replay_c(exp, csv, cc=cc), run.tau)
    edited = tmp_path / "edited"
    shutil.copytree(exp.folder, edited)
    src = (edited / "istsmc.c").read_text()
    table = src[src.index("static const double istsmc_k"):]
    table = table[:table.index("};")]
    assert table.rstrip().endswith("0.01")
    (edited / "istsmc.c").write_text(src.replace(table, table.rstrip()[:-4] + "0.02\n"))
    exe = tmp_path / "replay"
    subprocess.run([cc, *export.STRICT_CFLAGS, str(edited / "main.c"), str(edited / "istsmc.c"),
                    "-o", str(exe), "-lm"], check=True, capture_output=True)
    out = subprocess.run([str(exe), str(csv), str(tmp_path / "tau.csv")], capture_output=True,
                         text=True)
    assert out.returncode == 1 and "init" in out.stderr and "ISTSMC_ERR_TS" in out.stderr


# --------------------------------------------------------------------------- what export writes

def _snapshot(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*")
            if p.is_file()}


def test_exported_files_are_listed_with_their_hashes_and_readable(paper_params, tmp_path):
    import hashlib
    import json
    import stat

    exp = export.export_c(fx.ISTSMC.paper(paper_params), tmp_path / "e")
    manifest = json.loads((exp.folder / "manifest.json").read_text())
    files = sorted(p.name for p in exp.folder.iterdir())
    assert files == ["README.md", "istsmc.c", "istsmc.h", "main.c", "manifest.json"]
    assert manifest["files"] == {name: hashlib.sha256((exp.folder / name).read_bytes()).hexdigest()
                                 for name in files if name != "manifest.json"}
    for name in files:
        assert stat.S_IMODE((exp.folder / name).stat().st_mode) == 0o644, name


@pytest.mark.parametrize("user_file", ["README.md", "notes.txt", "sub/mine.c", "istsmc.c"])
def test_a_folder_with_a_users_file_is_refused_and_left_as_it_was(paper_params, tmp_path,
                                                                    user_file):
    out = tmp_path / "mine"
    (out / user_file).parent.mkdir(parents=True)
    (out / user_file).write_text("precious")
    before = _snapshot(out)
    with pytest.raises(ValueError, match=rf"out: expected a new folder or one written by "
                                         rf"export_c, got .*{re.escape(user_file.split('/')[0])}"):
        export.export_c(fx.ISTSMC.paper(paper_params), out)
    assert _snapshot(out) == before


@pytest.mark.parametrize("user_file", ["notes.txt", "sub/deep/mine.c"])
def test_a_users_file_beside_an_export_is_refused(paper_params, tmp_path, user_file):
    exp = export.export_c(fx.ISTSMC.paper(paper_params), tmp_path / "e")
    (exp.folder / user_file).parent.mkdir(parents=True, exist_ok=True)
    (exp.folder / user_file).write_text("precious")
    before = _snapshot(exp.folder)
    with pytest.raises(ValueError, match=rf"which also holds \['{user_file}'\]"):
        export.export_c(fx.ISTSMC.paper(paper_params, lam=-0.2), exp.folder)
    assert _snapshot(exp.folder) == before


def test_an_edited_exported_file_is_refused(paper_params, tmp_path):
    exp = export.export_c(fx.ISTSMC.paper(paper_params), tmp_path / "e")
    exp.readme.write_text("my notes on building this on the target\n")
    before = _snapshot(exp.folder)
    with pytest.raises(ValueError, match=r"\['README.md'\] changed since export_c wrote them"):
        export.export_c(fx.ISTSMC.paper(paper_params), exp.folder)
    assert _snapshot(exp.folder) == before


def test_a_folder_an_export_wrote_is_exported_into_again(cc, paper_params, runs, tmp_path):
    """Re-exporting replaces the export's own files, the harness replay_c built among them."""
    exp = export.export_c(fx.ISTSMC.paper(paper_params), tmp_path / "e")
    export.replay_c(exp, runs["case4"]["ISTSMC"].to_csv(tmp_path / "run.csv"), cc=cc)
    assert (exp.folder / "istsmc_replay").is_file()
    again = export.export_c(fx.ISTSMC.paper(paper_params, lam=-0.2), exp.folder)
    assert "-0.2" in again.header.read_text()
    export.export_c(fx.ISTSMC.paper(paper_params), exp.folder)  # and again


@pytest.mark.parametrize("name", ["main", "Main", "MAIN"])
def test_a_name_whose_files_collide_with_the_exports_own_is_refused(paper_params, tmp_path, name):
    with pytest.raises(ValueError, match=rf"name: expected .*got '{name}'.*main\.c"):
        export.export_c(fx.ISTSMC.paper(paper_params), tmp_path / "x", name=name)
    assert not (tmp_path / "x").exists()


def test_cli_refuses_a_name_that_collides_and_writes_nothing(tmp_path):
    out = _cli("--name", "main", "--out", "c", cwd=tmp_path)
    assert out.returncode == 2 and "--name" in out.stderr and "main.c" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_cli_refuses_a_folder_with_a_users_file(tmp_path):
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "README.md").write_text("mine")
    out = _cli("--out", "c", cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    assert "--out" in out.stderr and "README.md" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    assert [p.name for p in (tmp_path / "c").iterdir()] == ["README.md"]
    assert (tmp_path / "c" / "README.md").read_text() == "mine"


def test_an_export_stopped_halfway_leaves_a_folder_it_exports_into_again(paper_params, tmp_path,
                                                                          monkeypatch):
    exp = export.export_c(fx.ISTSMC.paper(paper_params), tmp_path / "e")
    real, written = _manifest.write_text, []

    def stop_after_one(path, text, encoding="utf-8"):  # the manifest, one file, then stop
        if path.name != "manifest.json":
            if written:
                raise KeyboardInterrupt
            written.append(path.name)
        return real(path, text, encoding)

    monkeypatch.setattr(_manifest, "write_text", stop_after_one)
    with pytest.raises(KeyboardInterrupt):
        export.export_c(fx.ISTSMC.paper(paper_params, lam=-0.2), exp.folder)
    monkeypatch.undo()
    assert "-0.2" in exp.header.read_text() and "-0.2" not in exp.source.read_text()
    again = export.export_c(fx.ISTSMC.paper(paper_params, lam=-0.2), exp.folder)
    assert "-0.2" in again.source.read_text()
