"""The Monte Carlo study: its interval, its sampling, its plants, and its committed results."""
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from flexexo.reproduction.scenarios import AS_DESIGNED
from flexexo.studies import montecarlo as mc
from flexexo.studies.montecarlo import report as mr
from flexexo.studies.maps.run import judge_point
from flexexo.studies.study import load_spec

ROOT = Path(__file__).resolve().parents[1]
FOLDER = ROOT / "book" / "data" / "montecarlo"
#: Seconds each committed study took to run on the 2-core machine (1 000 plants each, the
#: last run): what a failure says a regeneration costs.
REGENERATION_S = {"realistic": 185, "tenth": 297}


def _spec(name="realistic", plants=1000):
    return dataclasses.replace(mc.load_montecarlo_spec(FOLDER / f"{name}.toml"), plants=plants)


@pytest.mark.parametrize("k, n, low, high", [
    # Newcombe (1998), Statistics in Medicine 17:857, Table II, method 3 (the score interval)
    (81, 263, 0.2553, 0.3662),
    (15, 148, 0.0624, 0.1605),
    (0, 20, 0.0, 0.1611),
    (1, 29, 0.0061, 0.1718),
])
def test_wilson_against_published_values(k, n, low, high):
    lo, hi = mr.wilson(k, n)
    assert lo == pytest.approx(low, abs=6e-5) and hi == pytest.approx(high, abs=6e-5)


@pytest.mark.parametrize("args, name", [((-1, 10), "k"), ((11, 10), "k"), ((0, 0), "n"),
                                        ((1, 2, 0.0), "z")])
def test_wilson_names_the_bad_argument(args, name):
    with pytest.raises(ValueError, match=rf"^{name}: expected"):
        mr.wilson(*args)


@pytest.mark.parametrize("name", mc.UNCERTAINTIES)
def test_sampling_is_reproducible_within_the_bounds_and_fills_them(name):
    spec = _spec(name)
    f = spec.factors()
    assert f.shape == (1000, len(mc.DRAWN))
    np.testing.assert_array_equal(f, _spec(name).factors())
    u = spec.uncertainty
    for k, col in enumerate(mc.DRAWN):
        lo, hi = ((0.0, u.friction) if col == "friction_factor"
                  else (1 - u.half_width(col), 1 + u.half_width(col)))
        assert lo <= f[:, k].min() and f[:, k].max() <= hi, col
        # uniform draws come within 1 % of the span of each end on 1000 plants
        assert f[:, k].min() < lo + 0.01 * (hi - lo) and f[:, k].max() > hi - 0.01 * (hi - lo), col
    assert not np.array_equal(f, dataclasses.replace(spec, seed=spec.seed + 1).factors())


def test_plant_i_is_the_same_however_many_plants_and_from_its_index():
    full = _spec(plants=1000).factors()
    np.testing.assert_array_equal(_spec(plants=7).factors(), full[:7])
    np.testing.assert_array_equal(_spec().factors(500, 503), full[500:503])


def test_a_plant_multiplies_the_parameters_the_controllers_do_not_know():
    spec = _spec()
    f = spec.factors(0, 1)[0]
    a = spec.plant(f)
    p, base = a.plant(), AS_DESIGNED.plant()
    d = dict(zip(mc.DRAWN, f))
    for name in ("m1", "m2", "J1", "J2", "K1", "K2"):
        assert getattr(p, name) == pytest.approx(getattr(base, name) * d[name]), name
    for name, fields in (("l1", ("l1", "lc1")), ("l2", ("l2", "lc2"))):
        for field in fields:
            assert getattr(p, field) == pytest.approx(getattr(base, field) * d[name]), field
    assert a.model() == AS_DESIGNED.model()  # the controllers' model does not move
    assert a.friction_factor == d["friction_factor"]


def test_a_plant_with_every_factor_one_and_no_friction_judges_as_the_base():
    spec = _spec()
    one = np.r_[np.ones(len(mc.DRAWN) - 1), 0.0]
    assert judge_point(spec.plant(one), spec.claims) == judge_point(AS_DESIGNED, spec.claims)


@pytest.mark.parametrize("name", mc.UNCERTAINTIES)
def test_a_small_run_interrupted_and_resumed_gives_the_committed_plants(name, tmp_path):
    committed = mc.load_montecarlo(FOLDER / name)
    spec = dataclasses.replace(_spec(name), plants=3, chunk_size=2)
    part = mc.run_montecarlo(spec, tmp_path / name, workers=1, progress=False, max_chunks=1)
    assert len(part) == 2 and not (tmp_path / name / "results.parquet").exists()
    with pytest.raises(ValueError, match="not complete"):
        mc.load_montecarlo(tmp_path / name)
    first = (tmp_path / name / "chunks" / "chunk-00000.parquet").stat()
    small = mc.run_montecarlo(spec, tmp_path / name, workers=1, progress=False)
    again = (tmp_path / name / "chunks" / "chunk-00000.parquet").stat()
    assert (again.st_ino, again.st_mtime_ns) == (first.st_ino, first.st_mtime_ns)  # not rerun
    assert len(small) == 3 and len(committed) == 1000
    want = committed.iloc[:3].reset_index(drop=True)
    moved = []
    for col in want.columns:
        a, b = small[col].to_numpy(), want[col].to_numpy()
        same = (np.allclose(a, b, rtol=1e-9, atol=0.0, equal_nan=True) if a.dtype.kind == "f"
                else list(a) == list(b))
        if not same:
            moved.append(f"{col}: {list(b)} -> {list(a)}")
    assert not moved, (
        f"the code moved the committed Monte Carlo study {name!r}: regenerate it with "
        f"`python -m flexexo sweep book/data/montecarlo/{name}.toml --out DIR` (about "
        f"{REGENERATION_S[name]} s on 2 cores), copy DIR's results.parquet, study.json and "
        f"manifest.json into book/data/montecarlo/{name}/. What moved: " + "; ".join(moved[:6]))


@pytest.mark.parametrize("name", mc.UNCERTAINTIES)
def test_committed_study_is_complete_and_its_fractions_count_its_plants(name):
    t = mc.load_montecarlo(FOLDER / name)
    assert t.attrs["study"]["complete"] and list(t["plant"]) == list(range(1000))
    np.testing.assert_allclose(t[list(mc.DRAWN)].to_numpy(), _spec(name).factors())
    f = mr.claim_fractions(t)
    counts = f[list(mr.VERDICTS)].sum(axis=1)
    assert (counts == 1000).all()
    lf = mr.lost_fractions(t)
    assert lf["plausible"][0] == int(t["plausible"].sum())


def test_the_sweep_command_reads_a_montecarlo_spec():
    spec = load_spec(FOLDER / "realistic.toml")
    assert isinstance(spec, mc.MonteCarloSpec) and spec.size == 1000


@pytest.mark.parametrize("change, path", [
    ({"plants": 0}, "study.plants"), ({"uncertainty": "huge"}, "study.uncertainty"),
    ({"rung": "nowhere"}, "study.rung"), ({"claims": ["C9"]}, "study.claims"),
    ({"colour": 1}, "study.colour"), ({"seed": -1}, "study.seed")])
def test_a_bad_spec_names_the_key(change, path):
    data = {"kind": "montecarlo", "name": "x", "uncertainty": "tenth", "plants": 3}
    with pytest.raises(ValueError, match=rf"^{path}"):
        mc.montecarlo_spec_from_dict({"study": {**data, **change}})


def test_an_uncertainty_refuses_a_half_width_of_one_or_more():
    with pytest.raises(ValueError, match=r"^masses: expected"):
        dataclasses.replace(mc.REALISTIC, masses=1.0)
    assert math.isclose(mc.TENTH.masses, mc.REALISTIC.masses / 10)


def test_the_sweep_command_runs_a_montecarlo_study(tmp_path):
    import subprocess
    import sys

    spec = tmp_path / "mc.toml"
    spec.write_text('[study]\nkind = "montecarlo"\nname = "cli"\nuncertainty = "tenth"\n'
                    'plants = 2\nseed = 20230132\n', encoding="utf-8")
    done = subprocess.run([sys.executable, "-m", "flexexo", "sweep", str(spec), "--out",
                           str(tmp_path / "out"), "--workers", "1", "--quiet"],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "2 of 2 plants in" in done.stdout
    t = mc.load_montecarlo(tmp_path / "out")
    assert list(t["plant"]) == [0, 1] and t.attrs["study"]["format"] == mc.FORMAT
    np.testing.assert_array_equal(t[list(mc.DRAWN)].to_numpy(), _spec("tenth").factors(0, 2))


def test_fractions_among_plausible_plants_count_only_them():
    t = mc.load_montecarlo(FOLDER / "tenth").copy()
    t.attrs = dict(t.attrs)
    # declare the first ten plants plausible: the fractions must then rest on those ten alone
    t["plausible"] = t["plant"] < 10
    f = mr.claim_fractions(t, plausible_only=True).set_index("claim")
    for cid in t.attrs["spec"].claims:
        head = t[cid].iloc[:10]
        for v in mr.VERDICTS:
            k = int((head == v).sum())
            assert f.loc[cid, "n"] == 10 and f.loc[cid, v] == k
            assert (f.loc[cid, f"{v}:low"], f.loc[cid, f"{v}:high"]) == mr.wilson(k, 10)
