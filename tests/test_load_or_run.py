"""A chapter that must rerun the reproduction says so: what, why, where, about how long, and a
progress bar in the form that suits where it runs (flexexo.reproduction.reproduce.load_or_run).

The full reproduction is not run here: ``run_all`` is replaced by one that runs one scenario
(its files are what ``load_or_run`` then reads) and records how it was asked to show progress.
"""
import os
import re
import shutil
import sys
import types

import pytest

from flexexo.reproduction import reproduce
from flexexo.reproduction.scenarios import SCENARIOS, scenario

RUNS = sum(len(s.assumptions.seeds) for s in SCENARIOS)


@pytest.fixture(scope="module")
def one_scenario(tmp_path_factory):
    """A reproduction of one scenario (no fingerprint: not complete), made once."""
    out = tmp_path_factory.mktemp("one") / "repro"
    reproduce.run_all(out, scenarios=[scenario("designed")], progress=False)
    return out


@pytest.fixture
def runs_asked(monkeypatch, one_scenario):
    """``run_all`` replaced: it writes the one-scenario reproduction, a valid stamp, and
    records the ``progress`` it was given; the list of those is returned."""
    asked = []

    def fake_run_all(out_dir, progress=True, **kwargs):
        asked.append(progress)
        shutil.rmtree(out_dir, ignore_errors=True)
        shutil.copytree(one_scenario, out_dir)
        (out_dir / "fingerprint.txt").write_text(reproduce.fingerprint() + "\n")

    monkeypatch.setattr(reproduce, "run_all", fake_run_all)
    return asked


def _kernel(monkeypatch, server: bool):
    """Pretend this process is an IPython kernel, started by a Jupyter server or not."""
    shell = types.SimpleNamespace(kernel=object())
    monkeypatch.setitem(sys.modules, "IPython", types.SimpleNamespace(get_ipython=lambda: shell))
    if server:
        monkeypatch.setenv("JPY_SESSION_NAME", "/book/notebooks/11_case1.ipynb")
    else:
        monkeypatch.delenv("JPY_SESSION_NAME", raising=False)


def _notice_lines(text):
    return [line for line in text.splitlines() if line.startswith("Running the reproduction")]


def test_by_default_a_rerun_outside_a_kernel_says_what_why_where_and_how_long(
        tmp_path, capsys, runs_asked, monkeypatch):
    monkeypatch.setitem(sys.modules, "IPython", None)  # as in a plain script
    out = tmp_path / "book" / "_build" / "reproduction"
    matrix, numbers = reproduce.load_or_run(out)
    err = capsys.readouterr()
    assert err.out == ""
    lines = _notice_lines(err.err)
    assert len(lines) == 1, err.err
    line = lines[0]
    assert str(out.resolve()) in line and "none there yet" in line
    seconds = RUNS * reproduce.CORE_SECONDS_PER_RUN / min(os.cpu_count() or 1, RUNS)
    assert re.search(rf"about {seconds:.0f} s on {os.cpu_count()} cores?", line), line
    assert f"({RUNS} runs" in line
    assert runs_asked == [True]  # tqdm's text bar
    assert set(numbers) == {"designed"} and matrix is not None


def test_the_rerun_says_why_the_saved_one_is_not_used(tmp_path, capsys, runs_asked, one_scenario):
    out = tmp_path / "repro"
    shutil.copytree(one_scenario, out)
    (out / "fingerprint.txt").write_text("0123456789abcdef\n")
    reproduce.load_or_run(out, progress="text")
    line, = _notice_lines(capsys.readouterr().err)
    assert f"fingerprint 0123456789abcdef, this code's {reproduce.fingerprint()}" in line
    (out / "numbers.json").unlink()
    reproduce.load_or_run(out, progress="text")
    line, = _notice_lines(capsys.readouterr().err)
    assert "numbers.json is missing" in line


def test_a_saved_reproduction_is_reused_silently(tmp_path, capsys, runs_asked):
    out = tmp_path / "repro"
    reproduce.load_or_run(out, progress="text")
    capsys.readouterr()
    for progress in ("auto", "text", "notebook", True):
        reproduce.load_or_run(out, progress=progress)
    got = capsys.readouterr()
    assert (got.out, got.err) == ("", "") and len(runs_asked) == 1


def test_in_jupyterlab_the_line_is_in_the_notebook_and_the_bar_is_tqdms_widget(
        tmp_path, capsys, runs_asked, monkeypatch):
    from tqdm.notebook import tqdm as notebook_bar

    _kernel(monkeypatch, server=True)
    reproduce.load_or_run(tmp_path / "repro")
    got = capsys.readouterr()
    assert len(_notice_lines(got.out)) == 1 and got.err == ""
    assert runs_asked == [notebook_bar]


def test_a_kernel_no_server_started_leaves_the_page_alone(tmp_path, capsys, runs_asked, monkeypatch):
    """The book's build and nbmake execute the chapters headless: their output is the page."""
    _kernel(monkeypatch, server=False)
    reproduce.load_or_run(tmp_path / "repro")
    got = capsys.readouterr()
    assert (got.out, got.err) == ("", "") and runs_asked == [False]


def test_off_says_nothing_and_a_bad_form_is_named(tmp_path, capsys, runs_asked):
    reproduce.load_or_run(tmp_path / "a", progress="off")
    reproduce.load_or_run(tmp_path / "b", progress=False)
    got = capsys.readouterr()
    assert (got.out, got.err) == ("", "") and runs_asked == [False, False]
    with pytest.raises(ValueError, match=r"progress: expected one of .*'auto'.* got 'loud'"):
        reproduce.load_or_run(tmp_path / "c", progress="loud")
    assert runs_asked == [False, False]


def test_run_all_draws_the_bar_it_is_given(tmp_path):
    """A tqdm class passed as ``progress`` is the bar: one step per scenario and seed."""
    seen = []

    class Bar:
        def __init__(self, total, disable, **kwargs):
            seen.append(("start", total, disable))

        def update(self, n):
            seen.append(("update", n))

        def close(self):
            seen.append(("close",))

    one = [scenario("designed")]
    reproduce.run_all(tmp_path / "repro", scenarios=one, progress=Bar, workers=1)
    steps = len(one[0].assumptions.seeds)
    assert seen == [("start", steps, False)] + [("update", 1)] * steps + [("close",)]
