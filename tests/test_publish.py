"""The reproduction's output is published whole: never half-written, never stale, and it never
replaces a folder that holds anything it did not write."""
import json
import os
import subprocess
import sys

import pytest

from flexexo.reproduction import reproduce
from flexexo.reproduction.scenarios import SCENARIOS, scenario


def _fake_runner(fail=False):
    def run(out, scenarios, *args):
        (out / "numbers.json").write_text(json.dumps({s.key: [] for s in scenarios}))
        (out / "matrix.json").write_text("{}")
        if fail:
            raise KeyboardInterrupt  # an interrupted run, halfway through its files
        (out / "matrix.md").write_text("new\n")
        return "matrix"
    return run


def _old_output(folder):
    """A previous run's output, with its manifest, as run_all writes it."""
    folder.mkdir()
    for name, text in (("matrix.md", "old\n"), ("numbers.json", "{}"), ("matrix.json", "{}"),
                       ("fingerprint.txt", "abc\n"), ("data/designed/case1_PID.npz", "runs")):
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(text)
    reproduce._write_manifest(folder)


def _snapshot(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def test_an_interrupted_run_leaves_the_previous_output(tmp_path, monkeypatch):
    out = tmp_path / "repro"
    _old_output(out)
    monkeypatch.setattr(reproduce, "_run_all_into", _fake_runner(fail=True))
    with pytest.raises(KeyboardInterrupt):
        reproduce.run_all(out, progress=False)
    assert (out / "matrix.md").read_text() == "old\n"
    assert (out / "fingerprint.txt").read_text() == "abc\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["repro"]  # no temporary folder left


def test_a_partial_run_never_looks_current(tmp_path, monkeypatch):
    out = tmp_path / "repro"
    _old_output(out)
    monkeypatch.setattr(reproduce, "_run_all_into", _fake_runner())
    reproduce.run_all(out, scenarios=[scenario("designed")], progress=False)
    assert (out / "matrix.md").read_text() == "new\n"
    assert not (out / "fingerprint.txt").exists()
    assert list(json.loads((out / "numbers.json").read_text())) == ["designed"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["repro"]


def test_a_complete_run_is_stamped_last(tmp_path, monkeypatch):
    out = tmp_path / "repro"
    monkeypatch.setattr(reproduce, "_run_all_into", _fake_runner())
    reproduce.run_all(out, scenarios=SCENARIOS, progress=False)
    assert (out / "fingerprint.txt").read_text().strip() == reproduce.fingerprint()


def test_a_folder_with_other_files_is_not_replaced(tmp_path, monkeypatch):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    monkeypatch.setattr(reproduce, "_run_all_into", _fake_runner())
    with pytest.raises(ValueError, match=r"out_dir: expected a new folder or one written by "
                                         r"run_all, got .*thesis\.tex"):
        reproduce.run_all(out, progress=False)
    assert (out / "thesis.tex").read_text() == "precious"
    with pytest.raises(ValueError, match="out_dir: expected a folder"):
        reproduce.run_all(out / "thesis.tex", progress=False)


def test_a_previous_output_is_replaced_whole(tmp_path, monkeypatch):
    out = tmp_path / "repro"
    _old_output(out)
    monkeypatch.setattr(reproduce, "_run_all_into", _fake_runner())
    reproduce.run_all(out, scenarios=[scenario("designed")], progress=False)
    assert not (out / "data").exists() and (out / "matrix.md").read_text() == "new\n"
    manifest = json.loads((out / reproduce.MANIFEST).read_text())
    assert sorted(manifest["files"]) == ["matrix.json", "matrix.md", "numbers.json"]


@pytest.mark.parametrize("user_file", ["notes.txt", "data/mine.csv", "data/designed/extra.npz"])
def test_a_users_file_anywhere_in_a_previous_output_stops_the_run(tmp_path, monkeypatch, user_file):
    out = tmp_path / "repro"
    _old_output(out)
    (out / user_file).write_text("precious")
    before = _snapshot(out)
    monkeypatch.setattr(reproduce, "_run_all_into", lambda *a: pytest.fail("ran"))
    with pytest.raises(ValueError, match=rf"out_dir: expected a new folder or one written by "
                                         rf"run_all, got .*which also holds \['{user_file}'\]"):
        reproduce.run_all(out, progress=False)
    assert _snapshot(out) == before


def test_an_edited_output_file_stops_the_run(tmp_path, monkeypatch):
    out = tmp_path / "repro"
    _old_output(out)
    (out / "matrix.md").write_text("my own notes on the matrix\n")
    before = _snapshot(out)
    monkeypatch.setattr(reproduce, "_run_all_into", lambda *a: pytest.fail("ran"))
    with pytest.raises(ValueError, match=r"\['matrix.md'\] changed since run_all wrote them"):
        reproduce.run_all(out, progress=False)
    assert _snapshot(out) == before


def test_a_folder_of_output_names_without_a_manifest_stops_the_run(tmp_path, monkeypatch):
    out = tmp_path / "mine"
    (out / "data").mkdir(parents=True)
    (out / "data" / "results.csv").write_text("precious")
    (out / "matrix.md").write_text("my matrix")
    before = _snapshot(out)
    monkeypatch.setattr(reproduce, "_run_all_into", lambda *a: pytest.fail("ran"))
    with pytest.raises(ValueError, match=r"holds \['data', 'matrix.md'\] and no manifest.json"):
        reproduce.run_all(out, progress=False)
    assert _snapshot(out) == before


def test_the_current_folder_and_its_parents_are_refused_before_running(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(reproduce, "_run_all_into", lambda *a: pytest.fail("ran"))
    for target in (".", "..", str(tmp_path)):
        with pytest.raises(ValueError, match="out_dir: expected a folder other than the current one"):
            reproduce.run_all(target, progress=False)
    assert list(tmp_path.iterdir()) == []


def _dead_pid():
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_later_run_removes_what_a_killed_run_left_and_never_a_live_one(tmp_path, monkeypatch):
    out = tmp_path / "repro"
    dead = tmp_path / f".repro.{_dead_pid()}.abcd1234.part"
    old = tmp_path / f".repro.{_dead_pid()}.0123456789ab.old"
    live_proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        live = tmp_path / f".repro.{live_proc.pid}.efgh5678.part"
        for folder in (dead, old, live):
            (folder / "data").mkdir(parents=True)
            (folder / "data" / "run.npz").write_bytes(b"x" * 1000)
        monkeypatch.setattr(reproduce, "_run_all_into", _fake_runner())
        reproduce.run_all(out, scenarios=[scenario("designed")], progress=False)
        assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["repro", live.name])
    finally:
        live_proc.kill()
        live_proc.wait()
