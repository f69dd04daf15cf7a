"""The benchmark runs, and its independent scipy loop agrees with flexexo's."""
import importlib.util
import math
from pathlib import Path

import numpy as np

import flexexo as fx
from flexexo.paper import surface_gains

spec = importlib.util.spec_from_file_location(
    "bench_case4", Path(__file__).resolve().parent.parent / "benchmarks" / "bench_case4.py")
bench = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bench)


def test_hand_written_right_hand_sides_match_generated(rng, paper_params):
    for _ in range(20):
        x = rng.uniform(-1, 1, 8)
        tau = rng.uniform(-1, 1, 2)
        want = fx.plant_rhs(x, tau, paper_params)
        np.testing.assert_allclose(bench.numpy_rhs(x, tau, paper_params), want, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(bench.float_rhs(list(x), tau, paper_params), want,
                                   rtol=1e-12, atol=1e-12)


def test_scipy_and_python_references_agree(paper_params):
    ctrl = fx.ISTSMC(surface_gains(), 40, 200, -0.3, 0.01, paper_params)
    ref = fx.Reference(fx.Sine(math.radians(-15), 0.5), fx.Sine(math.radians(20), 0.5))
    res = fx.simulate(paper_params, ctrl, ref, 0.5)
    x_ref = bench.scipy_reference(paper_params, ctrl, ref, 0.5)
    assert np.abs(res.x[:, 0:2] - x_ref[:, 0:2]).max() < bench.AGREE_TOL
    q_py = bench.python_reference(paper_params, ctrl, ref, 0.5)
    assert np.abs(res.x[:, 0:2] - q_py).max() < bench.AGREE_TOL


def test_quick_benchmark_runs(capsys):
    """The smoke run runs end to end and every contender agrees with flexexo (exit 0; 2 if
    one disagrees). Nothing here depends on timing: the quick run never judges speed."""
    assert bench.main(["--quick"]) == 0
    out = capsys.readouterr().out
    assert "trajectories agree" in out and "C reference" in out
    assert "targets met" not in out and "targets NOT met" not in out  # no speed verdict


def _measurements(**changes):
    """Made-up measurements that meet every target (no timing is taken), then ``changes``."""
    m = {"T": 20.0, "samples": 2000, "t_fx": 1e-3, "t_c": 1e-3, "t_first": 1e-3,
         "t_fx_same_T": 1e-3, "t_c_batch": 1e-3, "t_py": 0.2, "t_scipy": 0.3, "t_control": None,
         "diff": {"C reference": 0.0, "scipy DOP853": 0.0}, "batch_n": 2000,
         "t_batch": 2000 / (2 * bench.CORES * bench.TARGET_BATCH_RATE), "scaling": [],
         "batch_rate_1": 2 * bench.TARGET_BATCH_RATE, "batch_same": True}
    m["batch_rate"] = m["batch_n"] / m["t_batch"] / bench.CORES
    m.update(changes)
    if "t_batch" in changes:
        m["batch_rate"] = m["batch_n"] / m["t_batch"] / bench.CORES
    return m


def test_exit_status_follows_targets(monkeypatch, capsys):
    """A full run exits 1 when any speed target is missed and 0 only when all are met; a
    disagreement exits 2 in either mode. The measurements are stubbed: the verdict logic is
    tested, not this machine's speed."""
    def run(argv, **changes):
        monkeypatch.setattr(bench, "measure", lambda quick: _measurements(**changes))
        code = bench.main(argv)
        return code, capsys.readouterr().out

    code, out = run([])
    assert code == 0 and "targets met" in out
    for changes, word in [({"t_fx": 2e-3}, "C reference"),
                          ({"t_first": 3e-3}, "first call"),
                          ({"t_batch": 10.0}, "runs/s per core")]:
        code, out = run([], **changes)
        assert code == 1 and "targets NOT met" in out and word in out.split("NOT met")[1], (changes, out)
    for argv in ([], ["--quick"]):
        for bad in (10 * bench.AGREE_TOL, float("nan")):
            assert run(argv, diff={"C reference": 0.0, "scipy DOP853": bad})[0] == 2
        assert run(argv, batch_same=False)[0] == 2  # a batch that is not its single runs
    code, out = run(["--quick"], t_batch=1e9)  # quick: speed is not judged
    assert code == 0 and "targets met" not in out and "targets NOT met" not in out
