"""Verdict maps: judged by the scorecard's own code path, run resumably, and as committed.

* A point of a map judges exactly as the verdict matrix: at the scorecard's columns that lie
  in a map's plane, every claim's verdict, value and range and the plausibility equal those
  of :func:`flexexo.reproduction.matrix.judge_all` on :func:`~flexexo.reproduction.reproduce.run_scenario`.
* A small version of each committed map (``book/data/maps``): a few of its points judged
  again, which must give the committed verdicts exactly and the committed numbers within
  :data:`REL_TOL`, so that a change of the code that moves a map fails here until the maps
  are regenerated (``python -m flexexo sweep book/data/maps/NAME.toml --out DIR``).
* The probed points cover every verdict of every claim, measured or not, and every
  plausibility outcome a map holds; the case protocol the committed studies were made under
  is recorded (``tests/data/study_protocol.json``), since a change of it may move no probed
  number.
* A tiny map interrupted and resumed gives the uninterrupted table; the command line runs
  a verdict map with the sweep's command.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from flexexo.cli import main
from flexexo.reproduction.claims import CLAIMS
from flexexo.reproduction.matrix import judge_all
from flexexo.reproduction.plausibility import plausible
from flexexo.reproduction.reproduce import run_scenario
from flexexo.reproduction.scenarios import scenario
from flexexo.studies import load_map, run_map, run_sweep, verdict_spec_from_dict
from flexexo.studies.maps.run import MEASURE_COLUMNS, judge_point
from flexexo.studies.maps.report import load_maps

pd = pytest.importorskip("pandas")
pytest.importorskip("pyarrow")

ROOT = Path(__file__).resolve().parents[1]
MAPS = ROOT / "book" / "data" / "maps"
#: Relative tolerance of a recomputed point's numbers against the committed map: the runs are
#: deterministic and compiled alike, so they agree to rounding; a moved number is a change.
REL_TOL = 1e-9
#: The maps the book shows; each must be committed complete.
BOOK_MAPS = ("encoders-Ts", "friction-mass", "gravity-mass", "pole-Ts", "pole-mass",
             "spring-gravity")
JUDGED = tuple(c.id for c in CLAIMS if c.rests_on is None)


@pytest.mark.parametrize("key", ["designed", "spring-radian", "horizontal", "fast-surface"])
def test_a_point_judges_as_the_verdict_matrix(key):
    sc = scenario(key)
    matrix = judge_all([sc], {key: [run_scenario(sc).to_json()]})
    row = judge_point(sc.assumptions, JUDGED, ("case1", "case2", "case3", "case4", "sampling"))
    for cid in JUDGED:
        v = matrix.verdicts[cid][key]
        assert row[cid] == v.verdict, (key, cid)
        assert row[f"{cid}:reason"] == v.reason
        for field in ("value", "low", "high"):
            want = getattr(v, field)
            got = row[f"{cid}:{field}"]
            assert (math.isnan(got) if want is None else got == want), (key, cid, field)
    assert row["plausible"] == matrix.is_plausible(key)
    assert row["fails"] == "; ".join(matrix.plausibility[key]["fails"])


def test_a_point_needs_the_cases_of_plausibility_and_of_its_claims():
    a = scenario("designed").assumptions
    with pytest.raises(ValueError, match=r"^cases: expected Cases 1-4"):
        judge_point(a, ["C4-torque"], ("case4",))
    with pytest.raises(ValueError, match=r"^claims: 'S-sampling' needs the case 'sampling'"):
        judge_point(a, ["S-sampling"])


def test_every_book_map_is_committed_complete():
    tables = load_maps(MAPS)
    assert set(tables) == set(BOOK_MAPS)
    for name, table in tables.items():
        spec = table.attrs["spec"]
        assert spec.shape[0] >= 25 and spec.shape[1] >= 25, name
        assert len(table) == spec.size and table["point"].tolist() == list(range(spec.size))
        assert table.attrs["study"]["complete"] and table.attrs["study"]["version"]
        assert (MAPS / f"{name}.toml").read_text() == (MAPS / name / "spec.toml").read_text()
    unknowns = {a.name for t in tables.values() for a in t.attrs["spec"].axes}
    assert unknowns >= {"spring_rate", "gravity_factor", "surface_pole", "encoder_counts",
                        "friction_factor", "mass_error", "Ts"}


def _features(table, k: int) -> set:
    """What point ``k`` of a map shows: its plausibility and what fails, and per claim its
    verdict and whether it has a measured value."""
    r = table.iloc[k]
    out = {("plausible", bool(r["plausible"])), ("fails", r["fails"])}
    for cid in table.attrs["spec"].claims:
        out |= {(cid, r[cid]), (f"{cid}:measured", bool(np.isfinite(r[f"{cid}:value"])))}
    return out


def _probes(table) -> list:
    """Points of a committed map that between them show every verdict of every claim, every
    claim measured and not, and every plausibility outcome the map holds (a greedy cover);
    with the plausible point where most claims hold, the one where fewest do, and the first
    implausible point. Three fixed points alone missed a change of Case 2's horizon, whose
    effect shows only where a Case 2 run is lost late."""
    spec = table.attrs["spec"]
    held = (table[list(spec.claims)] == "reproduced").sum(axis=1)
    ok = table["plausible"].to_numpy(bool)
    picks = []
    if ok.any():
        picks += [int(held[ok].idxmax()), int(held[ok].idxmin())]
    if (~ok).any():
        picks.append(int(np.flatnonzero(~ok)[0]))
    features = [_features(table, k) for k in range(len(table))]
    left = set().union(*features) - set().union(*(features[k] for k in picks))
    while left:
        k = max(range(len(features)), key=lambda i: (len(features[i] & left), -i))
        picks.append(k)
        left -= features[k]
    return sorted(set(picks))


#: Seconds each map took to regenerate on the 2-core machine the book is built on, lightly
#: loaded (the last regeneration): what a failure below says a fix costs.
REGENERATION_S = {"encoders-Ts": 34, "friction-mass": 79, "gravity-mass": 30, "pole-Ts": 34,
                  "pole-mass": 32, "spring-gravity": 193}


def regeneration(name: str) -> str:
    """How to regenerate the committed map ``name``, and what it costs."""
    return (f"the code moved the committed map {name!r}: regenerate it with `python -m "
            f"flexexo sweep book/data/maps/{name}.toml --out DIR` (about "
            f"{REGENERATION_S[name]} s on 2 cores), copy DIR's results.parquet, study.json and "
            f"manifest.json into book/data/maps/{name}/, and look at the maps chapter")


def _close(a, b) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=REL_TOL)


@pytest.mark.parametrize("name", BOOK_MAPS)
def test_the_committed_map_is_what_the_code_gives(name):
    table = load_map(MAPS / name)
    spec = table.attrs["spec"]
    moved = []
    for k in _probes(table):
        committed = table.iloc[k]
        x, y = committed[spec.axes[0].name], committed[spec.axes[1].name]
        row = judge_point(spec.point(x, y), spec.claims, spec.cases)
        where = f"point {k} ({spec.axes[0].name} = {x:g}, {spec.axes[1].name} = {y:g})"
        for col in ("plausible", "fails"):
            if row[col] != committed[col]:
                moved.append(f"{where} {col}: {committed[col]!r} -> {row[col]!r}")
        for col in MEASURE_COLUMNS:
            if not _close(row[col], committed[col]):
                moved.append(f"{where} {col}: {committed[col]!r} -> {row[col]!r}")
        for cid in spec.claims:
            if row[cid] != committed[cid]:
                moved.append(f"{where} {cid}: {committed[cid]!r} -> {row[cid]!r} "
                             f"({row[f'{cid}:reason']})")
            for field in ("value", "low", "high"):
                col = f"{cid}:{field}"
                if not _close(row[col], committed[col]):
                    moved.append(f"{where} {col}: {committed[col]!r} -> {row[col]!r}")
    assert not moved, regeneration(name) + ". What moved: " + "; ".join(moved[:8]) + (
        f" and {len(moved) - 8} more" if len(moved) > 8 else "")


def test_a_moved_map_names_the_command_that_regenerates_it():
    assert set(REGENERATION_S) == set(BOOK_MAPS)
    text = regeneration("pole-Ts")
    assert "python -m flexexo sweep book/data/maps/pole-Ts.toml --out DIR" in text
    assert "about 34 s" in text


def _tiny(**study):
    return {"study": {"kind": "verdicts", "name": "tiny", "claims": ["C4-torque", "C1-STSMC-track"],
                      "chunk_size": 1, **study},
            "axis": [{"name": "gravity_factor", "values": [0.0, 1.0]},
                     {"name": "spring_rate", "values": [114.59155902616465]}]}


def test_an_interrupted_map_resumes_into_the_same_table(tmp_path):
    spec = verdict_spec_from_dict(_tiny())
    whole = run_map(spec, tmp_path / "whole", workers=1, progress=False)
    part = run_map(spec, tmp_path / "part", workers=1, progress=False, max_chunks=1)
    assert len(part) == 1 and not (tmp_path / "part" / "results.parquet").exists()
    with pytest.raises(ValueError, match="not complete"):
        load_map(tmp_path / "part")
    done = run_map(spec, tmp_path / "part", workers=1, progress=False)
    pd.testing.assert_frame_equal(done, whole)
    assert done["gravity_factor"].tolist() == [0.0, 1.0]
    assert done.attrs["study"]["fingerprint"] and done.attrs["study"]["format"] == "flexexo.verdict-map/1"
    other = verdict_spec_from_dict(_tiny(claims=["C4-torque"]))
    with pytest.raises(ValueError, match=r"^out: .* another spec \(changed: study\.claims"):
        run_map(other, tmp_path / "part", workers=1, progress=False)


def test_the_sweep_command_runs_a_verdict_map(tmp_path, capsys):
    spec = tmp_path / "map.toml"
    spec.write_text('[study]\nkind = "verdicts"\nname = "cli"\nclaims = ["C4-torque"]\n\n'
                    '[[axis]]\nname = "Ts"\nvalues = [0.01]\n\n'
                    '[[axis]]\nname = "gravity_factor"\nvalues = [1.0]\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    assert "1 of 1 points in" in capsys.readouterr().out
    table = load_map(tmp_path / "out")
    assert table["C4-torque"].tolist() == [judge_point(scenario("designed").assumptions,
                                                       ["C4-torque"])["C4-torque"]]
    assert (tmp_path / "out" / "spec.toml").read_text() == spec.read_text()
    with pytest.raises(ValueError, match=r"^scheduler: a verdict map runs on local processes"):
        run_sweep(spec, tmp_path / "out2", scheduler="tcp://127.0.0.1:1")
    bad = tmp_path / "bad.toml"
    bad.write_text('[study]\nkind = "verdict"\nname = "x"\n')
    assert main(["sweep", str(bad), "--out", str(tmp_path / "out3")]) == 2
    assert "study.kind: expected one of" in capsys.readouterr().err


def test_a_sweep_may_say_its_kind(tmp_path):
    from flexexo.studies import StudySpec, load_spec

    body = '\nname = "k"\ncase = "case4"\nT = 0.2\ncontrollers = ["istsmc"]\n'
    plain, kinded = tmp_path / "plain.toml", tmp_path / "kinded.toml"
    plain.write_text("[study]" + body)
    kinded.write_text('[study]\nkind = "sweep"' + body)
    assert isinstance(load_spec(kinded), StudySpec) and load_spec(kinded) == load_spec(plain)
    a = run_sweep(plain, tmp_path / "a", progress=False)
    b = run_sweep(kinded, tmp_path / "b", progress=False)
    pd.testing.assert_frame_equal(a, b)
    assert len(a) == 1 and a["status"].tolist() == ["ok"]


def test_the_committed_studies_were_made_under_this_protocol():
    """The horizons, the fault, the windows and the loss criterion the committed studies
    (maps, Monte Carlo, tuning) were computed under. A change moves them, though at the
    probed points it may show nowhere (a shorter Case 2 changes nothing where every run is
    lost at the fault), so it is checked here as well."""
    import json

    from flexexo.reproduction.cases import protocol

    recorded = json.loads((ROOT / "tests" / "data" / "study_protocol.json").read_text())
    changed = {k: (v, protocol().get(k)) for k, v in recorded["protocol"].items()
               if protocol().get(k) != v}
    changed.update({k: (None, v) for k, v in protocol().items() if k not in recorded["protocol"]})
    assert not changed, (
        f"the case protocol changed ({changed}): regenerate the studies of "
        f"{', '.join(recorded['studies'])} (python -m flexexo sweep book/data/maps/NAME.toml "
        f"--out DIR for each map, about 7 min for all six on 2 cores; the Monte Carlo specs "
        f"likewise, about 8 min; python -m flexexo.studies.tuning book/data/tuning/spec.toml "
        f"--out DIR, about 2 min), copy their files into book/data, then record the new "
        f"protocol in tests/data/study_protocol.json")
