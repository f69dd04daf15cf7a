"""The friction batch benchmark runs, and its exit status follows its target and its check."""
import importlib.util
from pathlib import Path

import pytest

from flexexo import _compile

spec = importlib.util.spec_from_file_location(
    "bench_friction_batch",
    Path(__file__).resolve().parent.parent / "benchmarks" / "bench_friction_batch.py")
bench = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bench)


@pytest.mark.skipif(_compile.find_compiler() is None, reason="no C compiler")
def test_quick_benchmark_runs(capsys):
    """The smoke run runs end to end and its batches equal their runs one at a time (exit
    0; 2 if not). Nothing here depends on timing: the quick run never judges speed."""
    assert bench.main(["--quick"]) == 0
    out = capsys.readouterr().out
    assert out.count("equal the runs one at a time bit for bit") == 2
    assert "target met" not in out and "target NOT met" not in out  # no speed verdict


def _measurements(ratio, same=True):
    """Made-up measurements (no timing is taken): the friction batch ``ratio`` times faster."""
    return {"T": 20.0, "n": 64, "builds": {"friction": (1.0, 2.0)},
            "friction": {"batch": 1e-3, "alone": ratio * 1e-3, "same": same},
            "smooth": {"batch": 1e-3, "alone": 2e-3, "same": True}}


@pytest.mark.parametrize("ratio, same, status", [(10.5, True, 0), (9.5, True, 1), (20.0, False, 2)])
def test_exit_status_follows_the_target(monkeypatch, capsys, ratio, same, status):
    monkeypatch.setattr(bench, "measure", lambda quick: _measurements(ratio, same))
    assert bench.main([]) == status
    out = capsys.readouterr().out
    if status == 1:
        assert f"friction batch {ratio:.2f}x faster per run than one at a time < 10x" in out
