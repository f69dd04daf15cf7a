"""Studies: a TOML spec's grid, run in resumable chunks, gives what each run gives alone.

Every study here is tiny (a few runs of a fraction of a second) so that each test takes
a few seconds: the grid's order, each row against the same run done directly with
``flexexo.simulate``, an interrupted sweep resumed into exactly the table of an
uninterrupted one, refusals (a changed spec or code, a foreign folder), bad specs naming
their key path (and the command line's exit 2 with one line), the command line end to end,
and the same study on a Dask cluster.
"""
from __future__ import annotations

import dataclasses
import itertools
import json
import math

import numpy as np
import pytest

import flexexo as fx
from flexexo import _manifest
from flexexo.cli import main
from flexexo.analysis import metrics
from flexexo.control import ISTSMC, STSMC
from flexexo.reproduction.scenarios import scenario, sine_reference, step_reference
from flexexo.studies import load_spec, load_sweep, render_spec, run_sweep, spec_from_dict
from flexexo.studies import store
from flexexo.studies.sweep import run as sweep_module

pd = pytest.importorskip("pandas")
pytest.importorskip("pyarrow")

T = 0.3


def _spec(**study):
    """Two controllers, a plant axis (plant-only: batched) and a controller axis: 12 runs."""
    base = {"name": "tiny", "case": "case4", "T": T, "controllers": ["stsmc", "istsmc"],
            "chunk_size": 5}
    return {"study": {**base, **study},
            "axis": [{"name": "plant.m2", "values": [1.1, 1.102, 1.104]},
                     {"name": "controller.k1", "start": 20.0, "stop": 80.0, "num": 2,
                      "spacing": "log"}],
            "metrics": {"t0": 0.1}}


def test_the_grid_is_the_cartesian_product_in_order(tmp_path):
    spec = spec_from_dict(_spec())
    assert spec.shape == (2, 3, 2, 1) and spec.size == 12 and spec.n_chunks == 3
    df = run_sweep(spec, tmp_path / "out", progress=False)
    assert list(df.columns[:5]) == ["run", "controller", "plant.m2", "controller.k1", "seed"]
    expected = list(itertools.product(["stsmc", "istsmc"], [1.1, 1.102, 1.104], [20.0, 80.0], [0]))
    got = list(df[["controller", "plant.m2", "controller.k1", "seed"]].itertuples(index=False))
    assert [tuple(r) for r in got] == expected
    assert df["run"].tolist() == list(range(12)) and list(df.index) == list(range(12))


def _direct(a, name, plant, k1, ref, seed=0, **changes):
    """The row's run built without flexexo.studies: the factory on the rung's model, then k1."""
    law = {"stsmc": STSMC, "istsmc": ISTSMC}[name]
    ctrl = law.paper(a.model(), Ts=a.Ts, surface=a.surface, discretization=a.discretization)
    ctrl = ctrl.replace(k1=k1)
    kw = dict(sensor=a.sensor.with_seed(seed), friction=a.friction, tau_max=a.tau_max,
              integrator=a.integrator)
    if a.start_tolerance > 0:
        kw["x0"] = fx.rest_state(a.start(ref, seed)[0:2], plant)
    return fx.simulate(plant, ctrl, ref, T, **kw)


def _check_row(row, res, t0):
    assert row["status"] == res.status
    stop = T if res.stopped_at is None else res.stopped_at
    assert row["t_stop"] == stop  # bit for bit
    lost = res.meta.get("lost")
    assert row["reason"] == (lost["reason"] if res.status == "lost" else "")
    for j in (0, 1):
        want = {"rmse": metrics.rmse(res.t, res.error[:, j], t0, T),
                "max": metrics.max_abs(res.t, res.error[:, j], t0, T),
                "chatter": metrics.chattering_index(res.t, res.tau[:, j], t0, T)}
        got = {"rmse": row[f"rmse_e{j + 1}"], "max": row[f"max_e{j + 1}"],
               "chatter": row[f"chatter_tau{j + 1}"]}
        for k in want:
            assert math.isclose(got[k], want[k], rel_tol=0, abs_tol=1e-12), (k, j, got, want)


def test_a_row_equals_the_same_run_done_directly(tmp_path):
    df = run_sweep(spec_from_dict(_spec()), tmp_path / "out", progress=False)
    a = scenario("designed").assumptions
    for _, row in df.iterrows():
        plant = a.plant().replace(m2=row["plant.m2"])
        _check_row(row, _direct(a, row["controller"], plant, row["controller.k1"],
                                sine_reference()), 0.1)


def test_a_seeded_rung_row_equals_its_direct_run(tmp_path):
    """On the sensing rung (random encoder zeros and start), seeds and plants as directly."""
    data = _spec(rung="sensing", seeds=2, controllers=["istsmc"], case="case1")
    data["axis"] = [{"name": "plant.m2", "values": [1.1, 1.12]},
                    {"name": "controller.k1", "values": [40.0]}]
    df = run_sweep(spec_from_dict(data), tmp_path / "out", progress=False)
    a = scenario("sensing").assumptions
    assert df["seed"].tolist() == [0, 1, 0, 1]
    for _, row in df.iterrows():
        plant = a.plant().replace(m2=row["plant.m2"])
        _check_row(row, _direct(a, "istsmc", plant, 40.0, step_reference(a), int(row["seed"])),
                   0.1)


def test_an_interrupted_sweep_resumes_into_the_same_table(tmp_path, monkeypatch):
    spec = spec_from_dict(_spec())
    whole = run_sweep(spec, tmp_path / "whole", progress=False)
    out = tmp_path / "resumed"
    part = run_sweep(spec, out, progress=False, max_chunks=1)
    assert len(part) == 5 and not (out / "results.parquet").exists()
    assert json.loads((out / "study.json").read_text())["chunks_done"] == 1
    with pytest.raises(ValueError, match="not complete"):
        load_sweep(out)
    # stopped halfway through writing the second chunk: its file written, study.json not
    real = _manifest.write_bytes

    def stop_at_study(path, data):
        if path.name == "study.json" and (out / "chunks" / "chunk-00001.parquet").exists():
            (path.parent / ".study.json.x1.part").write_bytes(data[:10])  # a torn temp file
            raise KeyboardInterrupt
        return real(path, data)

    monkeypatch.setattr(_manifest, "write_bytes", stop_at_study)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, progress=False)
    monkeypatch.setattr(_manifest, "write_bytes", real)
    calls = []
    real_chunk = sweep_module._run_chunk
    monkeypatch.setattr(sweep_module, "_run_chunk",
                        lambda plan, rows, *a, **k: calls.append(rows[0]) or real_chunk(plan, rows, *a, **k))
    resumed = run_sweep(spec, out, progress=False)
    assert len(calls) == 1  # only the third chunk was run again
    pd.testing.assert_frame_equal(resumed, whole, check_exact=True)
    pd.testing.assert_frame_equal(load_sweep(out), load_sweep(tmp_path / "whole"), check_exact=True)
    assert not list(out.glob(".*.part"))


def test_a_changed_spec_or_code_is_refused_naming_what_changed(tmp_path, monkeypatch):
    out = tmp_path / "out"
    run_sweep(spec_from_dict(_spec()), out, progress=False, max_chunks=1)
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    changed = _spec(T=0.2)
    with pytest.raises(ValueError, match=r"another spec \(changed: study\.T \(0\.3 -> 0\.2\)"):
        run_sweep(spec_from_dict(changed), out, progress=False)
    changed = _spec()
    changed["axis"][0]["values"] = [1.1, 1.2]
    with pytest.raises(ValueError, match=r"changed: axis\[0\]\.values\).*delete"):
        run_sweep(spec_from_dict(changed), out, progress=False)
    monkeypatch.setattr(store, "_fingerprint", lambda: "0123456789abcdef")
    with pytest.raises(ValueError, match="other code .*this code 0123456789abcdef.*start over"):
        run_sweep(spec_from_dict(_spec()), out, progress=False)
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


def test_a_folder_the_sweep_did_not_write_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match=r"out: expected a new folder .*notes\.txt"):
        run_sweep(spec_from_dict(_spec()), tmp_path, progress=False)
    out = tmp_path / "out"
    run_sweep(spec_from_dict(_spec()), out, progress=False, max_chunks=1)
    (out / "chunks" / "extra.parquet").write_bytes(b"x")
    with pytest.raises(ValueError, match="also holds"):
        run_sweep(spec_from_dict(_spec()), out, progress=False)


def _with(path, value):
    data = _spec()
    *head, last = path
    node = data
    for k in head:
        node = node[k]
    node[last] = value
    return data


BAD = [
    (_with(("color",), 1), "color: unknown key"),
    (_with(("study", "horizon"), 1.0), "study.horizon: unknown key"),
    (_with(("axis", 1, "step"), 1.0), "axis[1].step: unknown key"),
    (_with(("axis", 0, "values"), []), "axis[0].values: expected a non-empty list of finite numbers, got []"),
    (_with(("axis", 0, "values"), ["a"]), "axis[0].values: expected a non-empty list"),
    (_with(("axis", 0, "name"), "arm.m2"), "axis[0].name: expected a target 'kind.field'"),
    (_with(("axis", 0, "name"), "plant.mass"), "axis[0].name: 'mass' is not a field of Params"),
    (_with(("axis", 0, "name"), "sensor.velocity"), "axis[0].name: expected sensor.X"),
    (_with(("axis", 0, "values"), [1.1, -1.0]), "axis[0].values[1]: Params.m2: expected a positive number"),
    (_with(("axis", 1, "num"), 0), "axis[1].num: expected a positive integer"),
    (_with(("axis", 1, "start"), -1.0), "axis[1].start: expected start and stop > 0"),
    (_with(("axis", 1, "name"), "plant.m2"), "axis[1].name: 'plant.m2' is already set by axis[0]"),
    (_with(("axis", 1, "model_follows"), True), "axis[1].model_follows: applies only to plant."),
    (_with(("study", "controllers"), ["pid", "istsmc"]), "axis[1].name: 'controller.k1' is not a "
                                                         "real-valued setting of pid"),
    (_with(("study", "controllers"), []), "study.controllers: expected a non-empty list"),
    (_with(("study", "seeds"), 3), "study.seeds: rung 'designed' has neither"),
    (_with(("study", "rung"), "nope"), "study.rung: expected one of"),
    (_with(("study", "T"), "1"), "study.T: expected a finite number"),
    (_with(("study", "case"), "sampling"), "study.case: expected one of"),
    (_with(("metrics", "t0"), 5.0), "metrics.t0: expected 0 <= t0 < t1"),
    (_with(("metrics", "store"), ["rms"]), "metrics.store: expected a non-empty list"),
    (_with(("axis",), {"name": "plant.m2"}), "axis: expected an array of tables"),
]


@pytest.mark.parametrize("data, message", BAD, ids=[m.split(":")[0] for _, m in BAD])
def test_a_bad_spec_names_its_key_path(data, message):
    with pytest.raises(ValueError) as info:
        spec_from_dict(data)
    assert str(info.value).startswith(message), str(info.value)


def _toml(spec_dict) -> str:
    return render_spec(spec_from_dict(spec_dict))


def test_the_command_line_refuses_a_bad_spec_in_one_line(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(_toml(_spec()).replace("values = [1.1, 1.102, 1.104]", "values = []"))
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "axis[0].values: expected a non-empty list" in err, err
    path.write_text("[study\n")
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    assert main(["sweep", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")]) == 3
    assert "SPEC: cannot read" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_command_line_end_to_end(tmp_path, capsys):
    path = tmp_path / "tiny.toml"
    path.write_text(_toml(_spec()))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--quiet", "--max-chunks", "2"]) == 0
    assert "10 of 12 runs" in capsys.readouterr().out
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 0
    assert "12 of 12 runs" in capsys.readouterr().out
    assert (out / "spec.toml").read_text() == path.read_text()
    study = json.loads((out / "study.json").read_text())
    assert (study["size"], study["chunks_done"], study["n_chunks"], study["complete"]) == (12, 3, 3, True)
    assert study["version"] == fx.__version__ and len(study["fingerprint"]) == 16
    assert study["spec_sha256"] == load_spec(path).digest()
    table = pd.read_parquet(out / "results.parquet")
    assert len(table) == 12 and sorted(p.name for p in (out / "chunks").iterdir()) == [
        f"chunk-0000{i}.parquet" for i in range(3)]
    manifest = json.loads((out / "manifest.json").read_text())
    assert set(manifest["files"]) == {"spec.toml", "study.json", "results.parquet",
                                      *(f"chunks/chunk-0000{i}.parquet" for i in range(3))}
    path.write_text(_toml(_spec(T=0.2)))
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out:" in err and "study.T" in err


def test_a_rendered_spec_reads_back_as_itself():
    spec = spec_from_dict(_spec())
    again = spec_from_dict(__import__("tomllib").loads(render_spec(spec)))
    assert again == spec and again.digest() == spec.digest()


def test_the_sweep_on_a_dask_cluster_gives_the_local_table(tmp_path):
    distributed = pytest.importorskip("distributed", reason="dask.distributed is not installed")
    spec = spec_from_dict(_spec())
    local = run_sweep(spec, tmp_path / "local", progress=False)
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None,
                                       scheduler_kwargs={"dashboard": False,
                                                         "dashboard_address": "127.0.0.1:0"})
    try:
        with distributed.Client(cluster) as client:
            remote = run_sweep(spec, tmp_path / "dask", scheduler=client, progress=False)
        # an address, through the spec's [run] table
        data = _spec()
        data["run"] = {"scheduler": cluster.scheduler_address}
        by_address = run_sweep(spec_from_dict(data), tmp_path / "address", progress=False)
        ran = set(cluster.scheduler.task_prefixes)  # the kinds of task the cluster was given
    finally:
        cluster.close()
    assert "dask_block" in ran, ran  # the batch's blocks went to the cluster's workers
    pd.testing.assert_frame_equal(remote, local, check_exact=True)
    pd.testing.assert_frame_equal(by_address, local, check_exact=True)


def test_an_unreachable_scheduler_is_refused_before_anything_is_written(tmp_path):
    pytest.importorskip("distributed", reason="dask.distributed is not installed")
    import socket

    with socket.socket() as s:  # a port that was free a moment ago: nothing listens there
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(ValueError, match="scheduler: cannot connect to a Dask scheduler"):
        run_sweep(spec_from_dict(_spec()), tmp_path / "out", scheduler=f"tcp://127.0.0.1:{port}",
                  progress=False)
    assert not (tmp_path / "out").exists()


def test_the_example_spec_in_the_repository_is_valid():
    from pathlib import Path

    spec = load_spec(Path(__file__).resolve().parents[1] / "examples" / "sweep-payload.toml")
    assert (spec.name, spec.rung, spec.case, spec.size) == ("payload", "designed", "case4", 88)
    assert [a.name for a in spec.axes] == ["plant.m2", "controller.k1"]


def test_a_rung_with_tuned_gains_or_a_surface_pole_sweeps_its_own_controllers(monkeypatch):
    """A rung's ``Assumptions.gains`` and ``surface_pole`` reach the sweep's controllers: the
    controllers of a row are those the rung builds (on the row's model, with the row's
    settings), not Table 2's."""
    from flexexo.studies.sweep import grid

    base = scenario("designed")
    gains = (("stsmc", "k1", 123.0), ("istsmc", "k2", 4567.0), ("istsmc", "lam", -0.1),
             ("pid", "kp", (1.5, 2.5)))
    a = base.assumptions.replace(gains=gains, surface_pole=7.0)
    tuned = dataclasses.replace(base, assumptions=a)
    monkeypatch.setattr(grid, "scenario", lambda key: tuned)
    spec = spec_from_dict({"study": {"name": "gains", "case": "case4", "T": T},
                           "axis": [{"name": "model.m2", "values": [1.2]}]})
    plan = grid.Plan(spec)
    model = a.model().replace(m2=1.2)
    for name, want in (("pid", a.pid()), ("stsmc", a.stsmc(model=model)),
                       ("istsmc", a.istsmc(model=model))):
        got = plan.controller(name, (1.2,))
        assert np.array_equal(got.constants(), want.constants()), name
    ist = plan.controller("istsmc", (1.2,))
    assert (ist.k2, ist.lam, ist.model.m2) == (4567.0, -0.1, 1.2)
    assert np.allclose(ist.c, (343.0, 147.0, 21.0))
    assert plan.controller("stsmc", (1.2,)).k1 == 123.0
    assert plan.controller("pid", (1.2,)).kp.tolist() == [1.5, 2.5]
