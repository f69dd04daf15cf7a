"""A seeded fuzz of `python -m flexexo simulate`, in process and bounded in time: whatever the
options, the command ends with a documented exit status (0, 2, 3, 4), never a traceback, and
an error is one line on stderr that names the program."""
import importlib
import random
import time

import pytest

cli = importlib.import_module("flexexo.cli")

#: The documented exit statuses of ``simulate`` (``python -m flexexo --help``); 141 needs a
#: closed stdout, which this test does not make.
DOCUMENTED = {0, 2, 3, 4}
NUMBERS = ["0", "-0", "-1", "1", "0.01", "0.3", "-0.3", "-0.5", "2", "40", "200", "1e-300",
           "1e308", "1e400", "-1e308", "inf", "-inf", "nan", "", "abc", "0x10", " 3", "1_0",
           "2e9", str(2**31), str(2**63), str(2**64), "-2e-7"]
HORIZONS = ["0.05", "0.2", "0.5", "0", "-1", "nan", "inf", "1e308", "abc", "0.001", "1e6", "1e17"]
CHOICES = {
    "--controller": ["pid", "stsmc", "istsmc", "PID", "", "lqr"],
    "--reference": ["sine", "step", "ramp"],
    "--surface": ["triple_pole", "literal", "fast_triple_pole", "x"],
    "--plane": ["vertical", "horizontal", "diagonal"],
    "--velocity": ["exact", "difference", "kalman"],
    "--name": ["run", "a/b", "..", "", "x" * 300, "ok-name", "ünï", "-rf"],
}
#: Each numeric option with values it accepts; half the draws take one of these, so that
#: runs happen as well as refusals.
NUMERIC = {"--step-deg": ["10", "20"], "--step-rise": ["0", "0.2"], "--Ts": ["0.01", "0.005"],
           "--lam": ["-0.3", "-0.2"], "--k1": ["40", "30"], "--k2": ["200", "150"],
           "--counts": ["4096", "16384"], "--record-every": ["1", "3"]}
#: How many argument lists at most, and how long they may take together [s].
CASES, BUDGET = 400, 150.0


def _argv(rng, out):
    argv = ["simulate", "--T", rng.choice(HORIZONS if rng.random() < 0.5 else ["0.1", "0.3"])]
    for opt in rng.sample(sorted(NUMERIC), rng.randint(0, 3)):
        argv += [opt, rng.choice(NUMBERS if rng.random() < 0.5 else NUMERIC[opt])]
    for opt in rng.sample(sorted(CHOICES), rng.randint(0, 3)):
        argv += [opt, rng.choice(CHOICES[opt][:2] if rng.random() < 0.5 else CHOICES[opt])]
    if rng.random() < 0.2:
        argv += ["--friction", *(rng.choice(NUMBERS) for _ in range(rng.choice([3, 4])))]
    if rng.random() < 0.2:
        argv += ["--fault", rng.choice(NUMBERS), rng.choice(NUMBERS)]
    if rng.random() < 0.3:
        argv.append("--no-compile")
    if rng.random() < 0.1:
        argv.append(rng.choice(["--bogus", "--T", "-x", "stray"]))
    return argv + ["--out", str(out)]


def test_no_input_gives_a_traceback_or_an_undocumented_exit(tmp_path, capsys):
    rng = random.Random(20231)
    start, seen, ran = time.monotonic(), 0, 0
    for i in range(CASES):
        if time.monotonic() - start > BUDGET:
            break
        argv = _argv(rng, tmp_path / f"o{i}")
        try:
            code = cli.main(argv)
        except SystemExit as exc:  # argparse's refusals go through _Parser.error
            code = exc.code
        except Exception as exc:  # pragma: no cover - the defect this test looks for
            pytest.fail(f"{argv}: raised {type(exc).__name__}: {exc}")
        err = capsys.readouterr().err
        assert code in DOCUMENTED, (argv, code, err)
        ran += code in (0, 4)
        assert "Traceback" not in err, (argv, err)
        if code != 0:
            lines = [ln for ln in err.splitlines() if ln.strip()]
            assert len(lines) == 1 and lines[0].startswith("python -m flexexo"), (argv, err)
        seen += 1
    assert seen >= 100, f"only {seen} argument lists in {BUDGET:g} s"
    assert ran >= 20, f"only {ran} of {seen} argument lists ran a simulation"


EXPORT_CHOICES = {
    "--controller": ["pid", "stsmc", "istsmc", "ISTSMC", ""],
    "--surface": ["triple_pole", "literal", "x"],
    "--plane": ["vertical", "horizontal", "up"],
    "--links": ["point_mass", "rigid_body", "beam"],
    "--pid-units": ["degree", "radian", "grad"],
    "--params": ["compiled", "struct", "json"],
    "--name": ["istsmc", "main", "Main", "my_law", "1abc", "a-b", "", "x" * 300, "int", "ünï"],
}
EXPORT_NUMERIC = {"--Ts": ["0.01", "0.005"], "--lam": ["-0.3", "-0.2"], "--k1": ["40"],
                  "--k2": ["200"]}


def test_export_c_never_gives_a_traceback_or_an_undocumented_exit(tmp_path, capsys):
    """The same for `export-c` (it writes C files only: no compiler runs here)."""
    rng = random.Random(20232)
    start, seen, wrote = time.monotonic(), 0, 0
    for i in range(150):
        if time.monotonic() - start > 60.0:
            break
        argv = ["export-c"]
        for opt in rng.sample(sorted(EXPORT_NUMERIC), rng.randint(0, 2)):
            argv += [opt, rng.choice(NUMBERS if rng.random() < 0.5 else EXPORT_NUMERIC[opt])]
        for opt in rng.sample(sorted(EXPORT_CHOICES), rng.randint(0, 3)):
            pool = EXPORT_CHOICES[opt]
            argv += [opt, rng.choice(pool[:2] if rng.random() < 0.5 else pool)]
        argv += ["--out", str(tmp_path / f"e{i}")]
        try:
            code = cli.main(argv)
        except SystemExit as exc:
            code = exc.code
        except Exception as exc:  # pragma: no cover - the defect this test looks for
            pytest.fail(f"{argv}: raised {type(exc).__name__}: {exc}")
        err = capsys.readouterr().err
        assert code in {0, 2, 3}, (argv, code, err)
        assert "Traceback" not in err, (argv, err)
        if code != 0:
            lines = [ln for ln in err.splitlines() if ln.strip()]
            assert len(lines) == 1 and lines[0].startswith("python -m flexexo"), (argv, err)
        seen += 1
        wrote += code == 0
    assert seen >= 60 and wrote >= 10, (seen, wrote)
