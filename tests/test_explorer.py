"""The interactive chapter's explorer (flexexo.reproduction.explorer): its default is the
paper's setting, its sliders hold that setting exactly, and its runs use what they were given."""
import math
import types

import ipywidgets as w
import numpy as np
import pytest

from flexexo.model.params import TABLE1
from flexexo.paper import TABLE2
from flexexo.reproduction import explorer
from flexexo.reproduction.cases import FAULT_GAIN, FAULT_TIME, T_FAULT
from flexexo.reproduction.explorer import Setting


def test_the_default_setting_is_the_papers():
    s, ist = Setting(), TABLE2["istsmc"]
    assert (s.lam, s.k1, s.k2) == (ist["lam"], ist["k1"], ist["k2"])
    assert s.Ts_ms / 1e3 == TABLE1["Ts"]
    assert (s.fault_gain, s.fault_time, s.T) == (FAULT_GAIN, FAULT_TIME, T_FAULT)
    assert (s.counts, s.coulomb) == (0, 0.0)


@pytest.mark.parametrize("kwargs, name", [
    ({"counts": -1024}, "counts"), ({"counts": 10.5}, "counts"), ({"Ts_ms": 0.0}, "Ts_ms"),
    ({"coulomb": -0.1}, "coulomb"), ({"fault_time": 12.0}, "fault_time"),
    ({"fault_gain": 0.0}, "fault_gain"), ({"lam": "-0.3"}, "lam"), ({"k1": math.nan}, "k1"),
    ({"T": -1.0}, "T"), ({"counts": True}, "counts")])
def test_a_bad_setting_is_named(kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name}: expected"):
        Setting(**kwargs)


@pytest.mark.parametrize("setting", [Setting(), Setting(lam=-0.45, k1=13.0, k2=777.0, Ts_ms=2.0,
                                                       coulomb=0.13, fault_gain=1.05, fault_time=3.3)],
                         ids=["paper", "other"])
def test_every_slider_starts_at_the_setting_exactly(setting):
    sliders = explorer.controls(setting)
    fields = {k: v for k, v in vars(setting).items() if k != "T"}
    assert set(sliders) == set(fields)
    for name, slider in sliders.items():
        assert slider.value == fields[name], name
        if isinstance(slider, w.SelectionSlider):
            values = [v for _, v in slider.options]
            assert fields[name] in values and values == sorted(values), name
            assert len(values) > 10, name


def test_the_sliders_grids_step_as_labelled():
    sliders = explorer.controls()
    lam = np.array([v for _, v in sliders["lam"].options])
    assert lam[0] == -0.49 and lam[-1] == -0.05 and np.allclose(np.diff(lam), 0.01)
    k1 = np.array([v for _, v in sliders["k1"].options])
    ratio = np.diff(np.log10(k1))
    assert np.allclose(ratio, 1 / explorer.LOG_STEPS_PER_DECADE)
    assert k1[0] == pytest.approx(TABLE2["istsmc"]["k1"] / 100)
    assert k1[-1] == pytest.approx(TABLE2["istsmc"]["k1"] * 100)
    ts = [v for _, v in sliders["Ts_ms"].options]
    assert ts[0] == pytest.approx(1.0) and ts[-1] == pytest.approx(10 ** 1.5)


def test_the_runs_use_the_setting_and_say_so():
    s = Setting(lam=-0.45, k1=13.0, Ts_ms=2.0, counts=4096, coulomb=0.05, fault_time=0.2, T=0.4)
    runs = explorer.runs(s)
    assert list(runs) == ["ISTSMC", "STSMC"]
    for name, r in runs.items():
        c = r.meta["controller"]
        assert (c["k1"], c["k2"], c["Ts"]) == (13.0, s.k2, 0.002), name
        assert list(r.meta["sensor"]["counts_per_rev"]) == [4096] * 4, name
        assert r.meta["friction"]["Fc"] == 0.05 and r.meta["friction"]["Fs"] == 1.6 * 0.05, name
        fault, = r.meta["disturbances"]
        assert (fault["t"], tuple(fault["gain"])) == (0.2, (1.0, s.fault_gain)), name
    assert runs["ISTSMC"].meta["controller"]["lam"] == -0.45
    assert explorer.drawn_with(runs) == "ISTSMC drawn with λ = -0.45, k1 = 13, k2 = 200, Ts = 0.002 s"


def test_drawn_with_writes_each_number_so_that_it_reads_back_exactly():
    fake = types.SimpleNamespace(meta={"controller": {"lam": -0.29999999999999993, "k1": 40.0,
                                                      "k2": 1 / 3, "Ts": 0.01}})
    text = explorer.drawn_with({"ISTSMC": fake})
    assert "λ = -0.29999999999999993," in text and "k1 = 40," in text
    assert f"k2 = {1 / 3!r}," in text and text.endswith("Ts = 0.01 s")
