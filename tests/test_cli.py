"""Command line."""
import subprocess
import sys

import numpy as np

import flexexo as fx


def _run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "flexexo", *args], capture_output=True,
                          text=True, cwd=cwd)


def test_every_option_reaches_the_run(tmp_path):
    # Each option, given a value other than its default, shows in the run's recorded settings.
    out = _run("simulate", "--controller", "istsmc", "--reference", "step", "--step-deg", "5",
               "--step-rise", "0.5", "--T", "0.5", "--Ts", "0.005", "--lam", "-0.2",
               "--k1", "30", "--k2", "150", "--surface", "literal", "--plane", "horizontal",
               "--friction", "0.01", "0.02", "0.1", "0.001", "--counts", "4096",
               "--velocity", "difference", "--fault", "0.2", "1.2", "--no-compile",
               "--out", str(tmp_path), "--name", "all", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    m = fx.load_result(tmp_path / "all.npz").meta
    assert (m["T"], m["Ts"]) == (0.5, 0.005)
    c = m["controller"]
    assert (c["kind"], c["lam"], c["k1"], c["k2"], c["c"]) == ("istsmc", -0.2, 30.0, 150.0,
                                                              [50.0, 1.0, 1.0])
    assert m["plant"]["g"] == 0.0  # horizontal
    assert m["reference"]["joint2"]["type"] == "Step"
    assert np.isclose(np.degrees(m["reference"]["joint2"]["amplitude"]), 5.0)
    assert m["reference"]["joint2"]["rise"] == 0.5
    assert m["friction"] == {"Fc": 0.01, "Fs": 0.02, "vs": 0.1, "Fv": 0.001, "eps": 0.05}
    assert m["sensor"]["counts_per_rev"] == [4096.0] * 4 and m["sensor"]["velocity"] == "difference"
    assert m["disturbances"] == [{"type": "ActuatorFault", "t": 0.2, "gain": [1.0, 1.2]}]


def test_defaults_of_the_options_that_only_apply_to_some_runs(tmp_path):
    # The parser defaults are None (to tell "given" from "not given"); the stated ones still apply.
    out = _run("simulate", "--reference", "step", "--T", "0.5", "--out", str(tmp_path),
               "--name", "d", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    m = fx.load_result(tmp_path / "d.npz").meta
    c = m["controller"]
    assert (c["kind"], c["lam"], c["k1"], c["k2"]) == ("istsmc", -0.3, 40.0, 200.0)
    assert c["c"] != [50.0, 1.0, 1.0]  # triple_pole, not literal
    assert np.isclose(np.degrees(m["reference"]["joint2"]["amplitude"]), 20.0)
    assert m["reference"]["joint2"]["rise"] == 0.0


def test_bad_option_one_line_error():
    out = _run("simulate", "--controller", "lqr")
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1 and "invalid choice" in out.stderr


def test_bad_value_one_line_error():
    out = _run("simulate", "--lam", "0.2")
    assert out.returncode == 2
    assert out.stderr.strip() == ("python -m flexexo simulate: error: --lam: expected a value in "
                                  "[-1/2, 0), got 0.2")


def test_simulate_writes_figure_and_data(tmp_path):
    out = _run("simulate", "--controller", "stsmc", "--T", "1", "--out", str(tmp_path), "--name", "run")
    assert out.returncode == 0, out.stderr
    assert '"rmse_deg"' in out.stdout
    res = fx.load_result(tmp_path / "run.npz")
    assert res.meta["controller"]["kind"] == "stsmc" and res.t.size == 100
    assert (tmp_path / "run.png").stat().st_size > 1000
    assert np.all(np.isfinite(res.x))


# --------------------------------------------------------------------------- Table 2 and the factories

def _parsed(*argv):
    from flexexo import cli

    return cli, cli._parser._build_parser().parse_args(list(argv))


def test_the_command_lines_controllers_are_table_2s_by_default():
    """With no gain option, simulate and export-c build exactly Table 2's controllers."""
    from flexexo.paper import DEFAULT_SURFACE_READING, TABLE2, surface_gains

    p = fx.Params.paper()
    for command in ("simulate", "export-c"):
        for law in ("stsmc", "istsmc"):
            cli, args = _parsed(command, "--controller", law)
            ctrl = cli._commands._controller(args, p)
            t2 = TABLE2[law]
            assert (ctrl.k1, ctrl.k2) == (t2["k1"], t2["k2"]), (command, law)
            assert ctrl.lam == t2.get("lam", -0.5) and ctrl.Ts == fx.paper.TABLE1["Ts"]
            np.testing.assert_array_equal(ctrl.c, surface_gains(DEFAULT_SURFACE_READING))
        cli, args = _parsed(command, "--controller", "pid")
        pid = cli._commands._controller(args, None)
        # Table 2's PID gains read per degree (the CLI's default --pid-units): ×180/π per rad
        for name in ("kp", "ki", "kd"):
            np.testing.assert_allclose(getattr(pid, name), np.degrees(TABLE2["pid"][name]),
                                       rtol=1e-15, err_msg=f"{command} {name}")


def test_the_help_shows_table_2s_values():
    from flexexo import cli
    from flexexo.paper import TABLE2

    parser = cli._parser._build_parser()
    helps = {a.dest: a.help for sub in parser._subparsers._group_actions
             for sp in sub.choices.values() for a in sp._actions}
    assert f"default {TABLE2['istsmc']['k1']:g}, Table 2" in helps["k1"]
    assert f"default {TABLE2['istsmc']['k2']:g}, Table 2" in helps["k2"]
    assert f"default {TABLE2['istsmc']['lam']:g}, Table 2" in helps["lam"]


def test_the_paper_controllers_are_built_only_by_their_factories(monkeypatch):
    """The scenarios and the command line build the paper's controllers through ``.paper``."""
    from flexexo.reproduction import scenarios

    calls = []
    for cls in (fx.PID, fx.STSMC, fx.ISTSMC):
        factory = cls.__dict__["paper"].__func__

        def spy(klass, *a, _f=factory, **k):
            calls.append(klass.__name__)
            return _f(klass, *a, **k)

        monkeypatch.setattr(cls, "paper", classmethod(spy))
    built = scenarios.AS_DESIGNED.controllers()
    assert sorted(calls) == sorted(type(c).__name__ for c in built.values()) == \
        ["ISTSMC", "PID", "STSMC"]
    calls.clear()
    for law in ("pid", "stsmc", "istsmc"):
        gain = ("--k1", "41") if law != "pid" else ()
        cli, args = _parsed("export-c", "--controller", law, *gain)
        ctrl = cli._commands._controller(args, fx.Params.paper())
        if law != "pid":
            assert ctrl.k1 == 41.0
    assert calls == ["PID", "STSMC", "ISTSMC"]
