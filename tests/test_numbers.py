"""The typed numbers of a case: frozen, round-tripped through numbers.json, versioned."""
import dataclasses
import json
import math

import pytest

from flexexo.reproduction import numbers as N
from flexexo.reproduction import numbers_file, reproduce


def _seed():
    st = {"ok": True, "status": "ok", "t_end": 20.0}
    lost = {"ok": False, "status": "lost", "t_end": 1.5, "lost_since": 1.0}
    return N.SeedNumbers(
        N.Case1Numbers(N.Case1Run(**lost, overshoot_pct=math.nan, time_to_track_s=math.inf,
                                  reached_band=False),
                       N.Case1Run(**st, overshoot_pct=0.0, time_to_track_s=1.25, reached_band=True),
                       N.Case1Run(**st, overshoot_pct=2, time_to_track_s=0.5, reached_band=True)),
        N.Case2Numbers(*(N.Case2Run(**st, stable_before_fault=True, diverged_after_fault=False,
                                    band_deg=0.1, recovery_s=0.3) for _ in "abc")),
        N.Case3Numbers(N.RunStatus(**st), (-0.45, -0.3, -0.1), (0.1, math.nan, 0.3), (1.0, 2.0, 3.0)),
        N.Case4Numbers(N.Case4Run(**lost),
                       *(N.Case4Run(**st, time_to_track_s=1.0, rmse_deg=(0.1, 0.2),
                                    steady_error_deg=(0.1, 0.2), reversal_error_deg=(0.1, math.nan),
                                    t_max_error_s=9.0, reversal_times_s=(3.1, 9.4),
                                    max_error_near_reversal=math.nan, peak_torque_Nm=(12.0, 2.0),
                                    peak_torque_net_Nm=(0.2, 0.1), tracks=True,
                                    chattering_Nm_per_s=(0.01, 0.02)) for _ in "ab")),
        N.SamplingNumbers(*(N.SamplingRun(**st, rmse_deg={"1": 0.001, "20": math.inf},
                                          growth=math.inf) for _ in "ab")),
        N.Plausibility(math.nan, "", None, math.nan, "", math.inf, None, math.nan, "", None, False,
                       ("no run of Cases 1–4 finished",), False),
        {"case1": {"PID": {"status": "lost", "t_end": 1.5, "max_windup_rad": 0.1}}})


def test_the_file_form_leaves_out_what_a_run_does_not_have_and_keeps_its_types():
    d = _seed().to_json()
    assert d["case1"]["PID"] == {"ok": False, "status": "lost", "t_end": 1.5, "lost_since": 1.0,
                                 "overshoot_pct": None, "time_to_track_s": "inf", "reached_band": False}
    assert "lost_since" not in d["case1"]["STSMC"]
    assert d["case4"]["PID"] == {"ok": False, "status": "lost", "t_end": 1.5, "lost_since": 1.0}
    assert type(d["case1"]["ISTSMC"]["overshoot_pct"]) is int  # as measured: not made a float
    assert d["case3"] == {"ISTSMC": {"ok": True, "status": "ok", "t_end": 20.0},
                          "lambdas": [-0.45, -0.3, -0.1], "rmse_deg": [0.1, None, 0.3],
                          "chattering_Nm_per_s": [1.0, 2.0, 3.0]}
    assert d["plausibility"]["windup_ok"] is None and d["plausibility"]["torque_limit_Nm"] == "inf"


def test_a_seed_round_trips_through_its_file_form():
    seed = _seed()
    back = N.SeedNumbers.from_json(json.loads(json.dumps(seed.to_json())))
    assert back.to_json() == seed.to_json()
    assert back.case1.pid.time_to_track_s == math.inf and math.isnan(back.case1.pid.overshoot_pct)
    assert back.case4.pid.rmse_deg is None and back.case4.stsmc.rmse_deg == (0.1, 0.2)
    assert back.plausibility.windup_ok is None  # undecided stays undecided, not NaN
    assert back.case(("case3")).run("ISTSMC").ok and back.case3.run("PID") is None


def test_numbers_are_frozen():
    seed = _seed()
    for obj, attr in ((seed, "case1"), (seed.case1, "pid"), (seed.case1.pid, "ok"),
                      (seed.case3, "rmse_deg"), (seed.plausibility, "plausible")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, attr, None)


def test_a_file_round_trips_and_carries_its_schema_version(tmp_path):
    path = numbers_file.write_numbers(tmp_path / "numbers.json", {"designed": [_seed(), _seed()]})
    raw = json.loads(path.read_text())
    assert raw[numbers_file.SCHEMA_KEY] == numbers_file.NUMBERS_SCHEMA
    back = numbers_file.load_numbers(path)
    assert list(back) == ["designed"] and len(back["designed"]) == 2
    assert numbers_file.numbers_to_json(back) == raw


@pytest.mark.parametrize("found", ["flexexo.case-numbers/0", None])
def test_a_file_of_another_schema_version_is_refused(tmp_path, found):
    data = numbers_file.numbers_to_json({"designed": [_seed()]})
    if found is None:
        del data[numbers_file.SCHEMA_KEY]  # as written before the version was kept
    else:
        data[numbers_file.SCHEMA_KEY] = found
    path = tmp_path / "numbers.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError) as err:
        numbers_file.load_numbers(path)
    msg = str(err.value)
    assert str(path) in msg and repr(numbers_file.NUMBERS_SCHEMA) in msg and repr(found) in msg


def test_a_scenario_cannot_take_the_schema_key():
    with pytest.raises(ValueError, match="version"):
        numbers_file.numbers_to_json({numbers_file.SCHEMA_KEY: [_seed()]})


def test_an_entry_with_an_unknown_or_missing_field_is_refused():
    d = _seed().to_json()
    d["case1"]["PID"]["overshoot"] = 1.0
    with pytest.raises(ValueError, match=r"unknown \['overshoot'\]"):
        N.SeedNumbers.from_json(d)
    d = _seed().to_json()
    del d["case2"]["STSMC"]
    with pytest.raises(ValueError, match="expected the runs"):
        N.SeedNumbers.from_json(d)
    with pytest.raises(ValueError, match="key: expected one of"):
        _seed().case("case5")


def test_the_book_reproduction_is_found_from_any_folder_of_the_book(tmp_path):
    root = tmp_path / "book"
    (root / "notebooks").mkdir(parents=True)
    (root / "_toc.yml").write_text("format: jb-book\n")
    want = root.resolve() / "_build" / "reproduction"
    assert reproduce.book_reproduction(root / "notebooks") == want
    assert reproduce.book_reproduction(root) == want
    with pytest.raises(FileNotFoundError, match="start: expected a folder of the book"):
        reproduce.book_reproduction(tmp_path)
