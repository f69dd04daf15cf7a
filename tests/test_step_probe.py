"""Case 1's step probe: what loses the step on the base rung, rerun as the reproduction runs it.

On the base (the controllers' model is the plant, exact measurements) both sliding-mode laws
lose the arm after Case 1's 20° step at Table 1's 10 ms. These tests pin what the probe found
and the book states on the Case 1 page and in the landing page's root causes: at 1 ms both
settle to well under a hundredth of a degree, the implicit laws are lost at 10 ms as well, the
scorecard's faster surface keeps the arm; and that the words and the table are generated from
the runs.
"""
from __future__ import annotations

import math

import pytest

from flexexo.reproduction import step_probe as sp
from flexexo.reproduction.cases import run_case
from flexexo.reproduction.scenarios import scenario

BASE = scenario("designed").assumptions


@pytest.fixture(scope="module")
def probe():
    return sp.step_probe(BASE, steps=(20.0,), sample_times=(0.01, 0.001))


def _one(rows, name, Ts, variant="explicit"):
    (r,) = [r for r in rows if r.controller == name and r.Ts == Ts and r.variant == variant]
    return r


def test_the_probe_reruns_the_case_as_the_reproduction_does(probe):
    runs = run_case("case1", BASE)
    for name in sp.SLIDING_MODE:
        r = _one(probe, name, 0.01)
        assert r.status == runs[name].status == "lost"
        assert r.t_stop == pytest.approx(float(runs[name].t[-1]) + BASE.Ts, abs=1e-12)
        assert math.isnan(r.final_error_deg)


@pytest.mark.parametrize("name", sp.SLIDING_MODE)
def test_what_loses_the_step_on_the_base(probe, name):
    assert _one(probe, name, 0.01).status == "lost"
    settled = _one(probe, name, 0.001)
    assert settled.status == "ok" and settled.final_error_deg < 0.01
    assert _one(probe, name, 0.01, "implicit laws").status == "lost"
    faster = _one(probe, name, 0.01, "faster surface")
    assert faster.status == "ok" and faster.final_error_deg < 0.01


def test_the_words_and_the_table_come_from_the_runs(probe):
    text = sp.probe_summary(probe, BASE)
    assert text.startswith("At the case's own step of 20° and Table 1's sample time of 10 ms, "
                           "both sliding-mode laws lose the arm")
    assert "keep it at 1 ms" in text and "implicit laws at the case's step and sample time " \
           "STSMC and ISTSMC lose it" in text and "faster surface at the case's step and " \
           "sample time both keep it" in text
    flipped = [sp.StepRun(r.controller, r.step_deg, r.Ts, r.variant,
                          "ok" if r.status != "ok" else "lost", r.t_stop, 0.0) for r in probe]
    assert "both laws keep the arm" in sp.probe_summary(flipped, BASE)
    table = sp.probe_markdown(probe).splitlines()
    assert table[0] == "| law | step | 10 ms | 1 ms | implicit laws, 10 ms | faster surface, 10 ms |"
    assert table[2].startswith("| STSMC | 20° | ✘ lost at ") and len(table) == 4
    off = [sp.StepRun("STSMC", 20.0, 0.001, "explicit", "ok", 5.0, 1.5)]
    assert sp.probe_markdown(off, band=0.05).splitlines()[2] == "| STSMC | 20° | ◐ 1.5° |"
    assert sp.probe_markdown(off, band=0.1).splitlines()[2] == "| STSMC | 20° | ✔ 1.5° |"
    assert "end outside the tracking band (5 % of the step)" in sp.probe_summary(off, BASE)


@pytest.mark.parametrize("kw, name", [({"steps": (0.0,)}, "steps"),
                                      ({"sample_times": (float("nan"),)}, "sample_times"),
                                      ({"steps": (True,)}, "steps")])
def test_a_bad_step_or_sample_time_is_named(kw, name):
    with pytest.raises(ValueError, match=rf"^{name}: expected positive finite numbers"):
        sp.step_probe(BASE, **kw)
