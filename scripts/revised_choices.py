"""Which verdicts depend on a choice that was moved after verdicts were seen.

Each entry of ``flexexo.reproduction.choices.CHOICES`` whose ``moved`` is set was fixed or changed
after some verdict under it had been seen. For the ones that can be put back alone
(``REVERTS`` below), this script reruns the reproduction, or rejudges its numbers, with
the old value, and lists every cell whose verdict differs from the current one. The
result goes into ``book/data/verdict_revisions.json`` under ``"depends"``; the scorecard
marks those cells. The test suite checks that the file names only current verdicts.

Run: ``python scripts/revised_choices.py [--workers N]`` (about a minute on two cores).
"""
from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from flexexo.reproduction import cases, claims, reproduce
from flexexo.reproduction.numbers_file import load_numbers
from flexexo.reproduction.scenarios import SCENARIOS
from flexexo.reproduction.matrix import judge_all
from flexexo.reproduction.rules import PARTLY_BAND, judge_number, seed_range

OUT = Path(__file__).resolve().parent.parent / "book" / "data" / "verdict_revisions.json"


def _rerun(attr: str, old, workers):
    """The verdict table with ``cases.<attr>`` set back to ``old`` (runs again)."""
    new = getattr(cases, attr)
    setattr(cases, attr, old)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            return reproduce.run_all(Path(tmp) / "out", workers=workers, save_runs=False,
                                     progress=False).verdict_table()
    finally:
        setattr(cases, attr, new)


def _rejudge_number_band(numbers):
    """The verdict table with the number rule's first band back at [0.5, 1.5] (REL_TOL = 0.5)."""
    keep = judge_number

    def old(values, paper):
        import numpy as np
        v = np.atleast_1d(np.asarray(values, dtype=float)) / paper
        v = np.where(np.isnan(v), np.inf, v)
        v = np.where(v < 0, 0.0, v)
        lo, hi = seed_range(v)
        return claims._banded(lo, hi, (0.5, 1.5), (1 / PARTLY_BAND, PARTLY_BAND))

    judge_number = old
    try:
        return judge_all(SCENARIOS, numbers).verdict_table()
    finally:
        judge_number = keep


#: The moved choices that can be put back alone: (id of the change, what, how).
REVERTS = (
    ("reversal-from", "REVERSAL_FROM back at 2 s (where Case 4's largest error is looked for)",
     lambda numbers, workers: _rerun("REVERSAL_FROM", 2.0, workers)),
    ("peak-band", "PEAK_BAND back at 0 (the single largest sample decides, as before 90bff99)",
     lambda numbers, workers: _rerun("PEAK_BAND", 0.0, workers)),
    ("number-band", "the number rule's first band back at [0.5, 1.5] of the paper's value",
     lambda numbers, workers: _rejudge_number_band(numbers)),
)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        matrix = reproduce.run_all(Path(tmp) / "now", workers=args.workers, save_runs=False,
                                   progress=False)
        numbers = load_numbers(Path(tmp) / "now" / "numbers.json")
    now = matrix.verdict_table()
    depends = []
    for cid, what, how in REVERTS:
        old = how(numbers, args.workers)
        for claim, row in now.items():
            for key, verdict in row.items():
                if old[claim][key] != verdict:
                    depends.append({"claim": claim, "scenario": key, "change": cid,
                                    "now": verdict, "with_old_value": old[claim][key],
                                    "what": what})
    data = json.loads(OUT.read_text())
    data["depends"] = depends
    OUT.write_text(json.dumps(data, indent=1, ensure_ascii=False) + "\n")
    print(f"{len(depends)} cell(s) depend on a moved choice; wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
