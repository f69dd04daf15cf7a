"""Command line: exit codes, refused options, output paths, closed pipes, --no-compile.

Exit status: 0 success, 2 bad input, 3 I/O error, 4 the simulation diverged,
141 (or 0) when stdout is closed early.
"""
import importlib
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import flexexo as fx

cli = importlib.import_module("flexexo.cli")


def _run(*args, cwd, **kwargs):
    if "stdout" not in kwargs and "stderr" not in kwargs:
        kwargs["capture_output"] = True
    return subprocess.run([sys.executable, "-m", "flexexo", *args], text=True, cwd=cwd, **kwargs)


def _one_line_error(proc, *needles):
    """stderr is one line, no traceback, and names every needle."""
    err = proc.stderr.strip()
    assert "Traceback" not in proc.stderr, proc.stderr
    assert len(err.splitlines()) == 1, proc.stderr
    for needle in needles:
        assert needle in err, err
    return err


# --------------------------------------------------------------------------- exit 4: diverged

def test_a_lost_run_exits_4_and_still_writes_its_outputs(tmp_path):
    # Table 2's surface as printed is unstable: the arm is lost (past ±π) within 4 s, before
    # the state leaves the numerical bounds.
    out = _run("simulate", "--surface", "literal", "--T", "4", "--out", str(tmp_path),
               "--name", "lit", cwd=tmp_path)
    assert out.returncode == 4, out.stderr
    err = _one_line_error(out, "lost at t = ")
    res = fx.load_result(tmp_path / "lit.npz")
    assert res.status == "lost" and res.t[-1] < 4.0
    t_lost = float(re.search(r"lost at t = ([0-9.]+) s", err).group(1))
    assert 0.0 < t_lost < 4.0 and res.message in err
    assert (tmp_path / "lit.png").stat().st_size > 1000
    assert '"status": "lost"' in out.stdout


def test_a_horizon_too_long_for_memory_exits_2_naming_the_decimation(tmp_path):
    # A hundred million samples: refused before the run (it once ran into the
    # out-of-memory killer), with the --record-every that would fit.
    out = _run("simulate", "--T", "1e6", "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    err = _one_line_error(out, "--T: expected a run whose records fit in memory",
                          "--record-every ")
    n = int(err.split("--record-every ")[1].split()[0])
    assert n > 1
    assert not (tmp_path / "o").exists()  # nothing half-written


def test_record_every_decimates_the_saved_run(tmp_path):
    out = _run("simulate", "--T", "2", "--record-every", "10", "--out", str(tmp_path),
               "--name", "dec", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    res = fx.load_result(tmp_path / "dec.npz")
    assert len(res.t) == 20 and res.meta["record_every"] == 10
    np.testing.assert_allclose(np.diff(res.t), 0.1, rtol=1e-12)
    bad = _run("simulate", "--T", "2", "--record-every", "0", "--out", str(tmp_path), cwd=tmp_path)
    assert bad.returncode == 2
    _one_line_error(bad, "--record-every: expected an integer from 1 to ")


# --------------------------------------------------------------------------- exit 3: --out

@pytest.mark.parametrize("where", ["below a regular file", "a regular file"])
def test_unusable_out_exits_3_in_one_line_without_running(tmp_path, where):
    blocker = tmp_path / "file.txt"
    blocker.write_text("not a folder\n")
    target = blocker / "sub" if where == "below a regular file" else blocker
    out = _run("simulate", "--T", "0.5", "--out", str(target), cwd=tmp_path)
    assert out.returncode == 3, out.stderr
    _one_line_error(out, "--out", str(target))
    assert out.stdout == ""  # no run, no report
    assert blocker.read_text() == "not a folder\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt"]


def test_out_is_checked_before_the_simulation(tmp_path, monkeypatch, capsys):
    def never(*args, **kwargs):
        raise AssertionError("the simulation ran before --out was checked")

    monkeypatch.setattr(fx, "simulate", never)
    (tmp_path / "file.txt").write_text("")
    assert cli.main(["simulate", "--out", str(tmp_path / "file.txt" / "sub")]) == 3
    assert "--out" in capsys.readouterr().err


def test_reproduce_checks_out_before_running(tmp_path, monkeypatch, capsys):
    from flexexo.reproduction import reproduce

    def never(*args, **kwargs):
        raise AssertionError("run_all ran before --out was checked")

    monkeypatch.setattr(reproduce, "run_all", never)
    (tmp_path / "file.txt").write_text("")
    target = tmp_path / "file.txt" / "sub"
    assert cli.main(["reproduce", "--out", str(target), "--no-progress"]) == 3
    err = capsys.readouterr().err
    assert "--out" in err and str(target) in err and len(err.strip().splitlines()) == 1


def test_reproduce_refuses_non_positive_workers(tmp_path, monkeypatch, capsys):
    from flexexo.reproduction import reproduce

    monkeypatch.setattr(reproduce, "run_all", lambda *a, **k: pytest.fail("run_all ran"))
    assert cli.main(["reproduce", "--out", str(tmp_path / "r"), "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


# --------------------------------------------------------------------------- exit 2: --name

@pytest.mark.parametrize("name", ["../x", "ABS", "a/b", ".", "..", "a\\b"])
def test_name_must_be_a_plain_stem(tmp_path, name):
    name = str(tmp_path / "abs") if name == "ABS" else name
    out = _run("simulate", "--T", "0.5", "--out", str(tmp_path / "out"), "--name", name,
               cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    _one_line_error(out, "--name")
    assert list(tmp_path.iterdir()) == []  # nothing written, inside --out or outside it


# --------------------------------------------------------------------------- exit 2: inapplicable

@pytest.mark.parametrize("extra, option, why", [
    (["--step-deg", "10"], "--step-deg", "--reference step"),
    (["--reference", "sine", "--step-rise", "0.2"], "--step-rise", "--reference step"),
    (["--fault", "1", "1.5"], "--fault", "never act"),
    (["--fault", "0.5", "1.5"], "--fault", "never act"),  # at the horizon: no sample sees it
    (["--controller", "stsmc", "--lam", "-0.2"], "--lam", "--controller istsmc"),
    (["--controller", "pid", "--lam", "-0.2"], "--lam", "--controller istsmc"),
    (["--controller", "pid", "--k1", "30"], "--k1", "stsmc or istsmc"),
    (["--controller", "pid", "--k2", "150"], "--k2", "stsmc or istsmc"),
    (["--controller", "pid", "--surface", "literal"], "--surface", "stsmc or istsmc"),
])
def test_inapplicable_option_is_refused(tmp_path, extra, option, why):
    out = _run("simulate", "--T", "0.5", *extra, "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    err = _one_line_error(out, option, why)
    assert err.startswith(f"python -m flexexo simulate: error: {option}:")
    assert out.stdout == "" and not (tmp_path / "out").exists()


def test_options_are_accepted_where_they_apply(tmp_path):
    out = _run("simulate", "--controller", "stsmc", "--k1", "30", "--k2", "150", "--surface",
               "triple_pole", "--reference", "step", "--step-deg", "5", "--fault", "0.2", "1.2",
               "--T", "0.5", "--out", str(tmp_path), "--name", "ok", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert fx.load_result(tmp_path / "ok.npz").status == "ok"


def test_minus_one_half_points_to_stsmc(tmp_path):
    out = _run("simulate", "--lam", "-0.5", "--T", "0.5", "--out", str(tmp_path / "out"),
               cwd=tmp_path)
    assert out.returncode == 2
    _one_line_error(out, "--lam:", "--controller stsmc")
    assert not (tmp_path / "out").exists()


def test_value_refused_by_the_simulation_leaves_no_folder(tmp_path):
    out = _run("simulate", "--T", "0.001", "--out", str(tmp_path / "a" / "b"), cwd=tmp_path)
    assert out.returncode == 2
    _one_line_error(out, "--T:")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- closed stdout

@pytest.mark.parametrize("unbuffered", [False, True], ids=["buffered", "unbuffered"])
@pytest.mark.parametrize("extra, code", [([], 0), (["--surface", "literal", "--T", "4"], 4)],
                         ids=["ok", "lost"])
def test_closed_stdout_exits_quietly(tmp_path, extra, code, unbuffered):
    # ``… | head -1`` with head gone before the first write: the read end is closed up front.
    # Buffered, the pipe breaks at the final flush; unbuffered, at the first print.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    if unbuffered:
        env["PYTHONUNBUFFERED"] = "1"
    r, w = os.pipe()
    os.close(r)
    try:
        out = _run("simulate", "--T", "0.5", *extra, "--out", str(tmp_path), "--name", "p",
                   cwd=tmp_path, stdout=w, stderr=subprocess.PIPE, env=env)
    finally:
        os.close(w)
    assert out.returncode in (0, 141)
    assert "Traceback" not in out.stderr and "Exception ignored" not in out.stderr
    assert "BrokenPipeError" not in out.stderr
    if code == 4:  # the loss is still reported on stderr
        assert out.stderr.count("\n") == 1 and "lost at t = " in out.stderr
    else:
        assert out.stderr == ""
    assert fx.load_result(tmp_path / "p.npz").status == ("ok" if code == 0 else "lost")


# --------------------------------------------------------------------------- --no-compile

def test_no_compile_runs_on_the_virtual_machine_with_the_same_result(tmp_path):
    a = _run("simulate", "--T", "0.5", "--no-compile", "--out", str(tmp_path), "--name", "vm",
             cwd=tmp_path)
    assert a.returncode == 0, a.stderr
    b = _run("simulate", "--T", "0.5", "--out", str(tmp_path), "--name", "c", cwd=tmp_path)
    assert b.returncode == 0, b.stderr
    vm, c = fx.load_result(tmp_path / "vm.npz"), fx.load_result(tmp_path / "c.npz")
    assert vm.status == "ok" and vm.t.size == 50
    np.testing.assert_allclose(vm.x, c.x, rtol=1e-9, atol=1e-12)


# --------------------------------------------------------------------------- help

def test_help_documents_exit_codes_and_the_lambda_range(tmp_path):
    sim = _run("simulate", "--help", cwd=tmp_path)
    assert sim.returncode == 0
    for code, what in [(0, "success"), (2, "bad input"), (3, "I/O error"),
                       (4, "the simulation diverged")]:
        assert re.search(rf"^\s+{code}\s+{what}", sim.stdout, re.M), sim.stdout
    flat = " ".join(sim.stdout.split())
    assert "λ in [-1/2, 0), -1/2 being STSMC" in flat and "(-1/2, 0)" not in flat
    rep = _run("reproduce", "--help", cwd=tmp_path)
    assert rep.returncode == 0
    for code, what in [(0, "success"), (2, "bad input"), (3, "I/O error")]:
        assert re.search(rf"^\s+{code}\s+{what}", rep.stdout, re.M), rep.stdout


def test_a_name_too_long_for_the_file_system_exits_2_naming_it(tmp_path, capsys):
    # found by the CLI fuzz: a 300-byte --name ended in an OSError traceback
    assert cli.main(["simulate", "--T", "0.05", "--name", "x" * 300,
                     "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--name: expected a file stem of at most 251 bytes" in err
    assert not (tmp_path / "o").exists()
