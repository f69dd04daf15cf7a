"""What the verdict maps say and draw, on tables built by hand (no closed-loop run).

A 3 × 4 map whose verdicts are placed so that each reduction has one right answer: a claim
that holds on the whole plausible region, one on part of it (and where), one nowhere
plausible, which unknowns move each verdict, the headline across maps, and the figure.
"""
from __future__ import annotations

import numpy as np
import pytest

from flexexo.studies.maps.plots import plot_map
from flexexo.studies.maps.report import (claim_regions, claims_markdown, example_points, headline,
                                        map_markdown, scorecard_points, uniform_claims,
                                        varying_claims)
from flexexo.studies.maps.spec import verdict_spec_from_dict

pd = pytest.importorskip("pandas")

CLAIMS3 = ["C4-torque", "C4-reversal", "C1-STSMC-track"]


def _table(name="hand", plausible=None, verdicts=None):
    spec = verdict_spec_from_dict({
        "study": {"kind": "verdicts", "name": name, "claims": CLAIMS3},
        "axis": [{"name": "spring_rate", "values": [2.0, 20.0, 114.59155902616465]},
                 {"name": "gravity_factor", "values": [0.0, 0.25, 0.5, 1.0]}]})
    ok = np.ones((3, 4), bool) if plausible is None else plausible
    rows = []
    for i, j, x, y in spec.rows():
        row = {"point": len(rows), "i": i, "j": j, "spring_rate": x, "gravity_factor": y,
               "seeds": 1, "plausible": bool(ok[i, j]), "fails": "" if ok[i, j] else "springs wound up beyond half a turn",
               "windup_ok": "yes" if ok[i, j] else "no", "torque_ok": "yes", "speed_ok": "yes",
               "istsmc_tracks_case4": "yes"}
        for cid in CLAIMS3:
            row[cid] = verdicts[cid](i, j)
            row[f"{cid}:reason"] = ""
            for k in ("value", "low", "high"):
                row[f"{cid}:{k}"] = float(i + j)
        rows.append(row)
    table = pd.DataFrame(rows)
    table.attrs["spec"] = spec
    return table


# Point (0, 3): springs at 2 N·m/rad in the vertical plane, implausible (as the scorecard's).
OK = np.ones((3, 4), bool)
OK[0, 3] = False
VERDICTS = {
    "C4-torque": lambda i, j: "not reproduced" if (i, j) == (0, 3) else "reproduced",
    # holds only for the stiffer springs (i >= 1) in the lower half of the tilt (j <= 1)
    "C4-reversal": lambda i, j: "reproduced" if i >= 1 and j <= 1 else "partly",
    # varies only along the tilt, never reproduced
    "C1-STSMC-track": lambda i, j: "not reproduced" if j >= 2 else "inconclusive",
}


def test_each_claim_gets_its_extent_range_and_deciders():
    regions = {r.claim: r for r in claim_regions(_table(plausible=OK, verdicts=VERDICTS))}
    torque, rev, track = regions["C4-torque"], regions["C4-reversal"], regions["C1-STSMC-track"]
    # the only point where the torque claim fails is implausible: it holds on the whole region
    assert torque.extent == "whole" and torque.plausible == 11 and torque.held == 11
    assert torque.deciders == ()
    assert rev.extent == "part" and rev.held == 4
    assert rev.x_range == (20.0, 114.59155902616465) and rev.y_range == (0.0, 0.25)
    assert rev.deciders == ("spring_rate", "gravity_factor")
    assert track.extent == "nowhere" and track.deciders == ("gravity_factor",)
    assert track.counts["inconclusive"] == 6 and track.counts["not reproduced"] == 5
    # one plausible point where it fails is enough to make the region a part
    one_off = {**VERDICTS, "C4-torque": lambda i, j: "partly" if (i, j) == (1, 1) else "reproduced"}
    torque = claim_regions(_table(plausible=OK, verdicts=one_off))[2]
    assert torque.claim == "C4-torque" and torque.extent == "part" and torque.held == 10
    none = claim_regions(_table(plausible=np.zeros((3, 4), bool), verdicts=VERDICTS))
    assert {r.extent for r in none} == {"no plausible point"}


def test_the_words_follow_the_regions():
    table = _table(plausible=OK, verdicts=VERDICTS)
    text = map_markdown(table)
    assert text.splitlines()[0] == "11 of 12 points are plausible."
    lines = text.splitlines()[2:]
    assert lines[0].startswith("- ISTSMC's torque is similar in size to STSMC's: holds on the whole")
    assert "holds on part of the plausible region, 4 of 11 points, all with spring_rate from 20 " \
           "N·m/rad to 115 N·m/rad and gravity_factor from 0 to 0.25" in lines[1]
    assert "holds nowhere plausible (inconclusive at 6 points, not reproduced at 5 points); " \
           "gravity in the plane of motion, sin(tilt) decides it." in lines[2]
    assert varying_claims(table) == ["C1-STSMC-track", "C4-reversal", "C4-torque"]  # CLAIMS' order
    assert uniform_claims(_table(verdicts={c: (lambda i, j: "partly") for c in CLAIMS3})) == {
        c: "partly" for c in CLAIMS3}
    other = _table("other", verdicts={**VERDICTS, "C4-torque": lambda i, j: "not testable"})
    lines = headline({"hand": table, "other": other})
    assert lines[2] == ("ISTSMC's torque is similar in size to STSMC's: holds on part of the "
                        "plausible region (11 of 23 points, on 1 of 2 maps)")
    assert lines[0].endswith("holds nowhere plausible on any map")
    md = claims_markdown({"hand": table, "other": other})
    assert "| ISTSMC's torque is similar in size to STSMC's | whole | nowhere |" in md


def test_example_points_pick_a_held_a_failed_and_an_implausible_point():
    table = _table(plausible=OK, verdicts=VERDICTS)
    points = example_points(table, "C4-reversal")
    assert [p[1:] for p in points] == [(20.0, 0.0), (2.0, 0.0), (2.0, 1.0)]
    assert points[0][0].startswith("reproduced") and points[1][0].startswith("partly")
    assert points[2][0].startswith("implausible (springs wound up beyond half a turn), partly")


def test_the_figure_has_a_panel_per_varying_claim_and_the_scorecard_columns():
    table = _table(plausible=OK, verdicts={**VERDICTS, "C4-torque": lambda i, j: "reproduced"})
    fig = plot_map(table)
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title().replace("\n", " ") for ax in panels] == [
        "STSMC tracks the step after 0.7 s",
        "ISTSMC's error at the reversals is 40 % below STSMC's (joint 1)"]
    keys = [p[0] for p in scorecard_points(table.attrs["spec"])]
    assert keys == ["designed", "spring-radian", "horizontal"]
    # the verdict colours: cell (i, j) of the first panel has the reversal claim's colour
    mesh = panels[1].collections[0]
    codes = np.asarray(mesh.get_array()).reshape(4, 3)  # rows: gravity; columns: spring
    assert codes[0, 2] == 0 and codes[3, 0] == 1  # reproduced, partly
    with pytest.raises(ValueError, match="^claims: expected at least one"):
        plot_map(_table(verdicts={c: (lambda i, j: "partly") for c in CLAIMS3}))
