"""Regenerate tests/data/case_metrics.json: reference numbers of the Case 4 runs.

Run from the repository root: ``python tests/data/regenerate.py``. The test
``tests/test_reproduce.py`` compares fresh runs with these numbers at the
tolerances it states; sliding-mode runs switch sign, so only RMS values and
bounds are recorded, never point values.
"""
import json
import math
from pathlib import Path

import numpy as np

from flexexo.reproduction import reproduce
from flexexo.reproduction.scenarios import scenario
from flexexo.reproduction.cases import run_case

OUT = Path(__file__).with_name("case_metrics.json")
#: Scenarios whose Case 4 runs are recorded (seed 0).
KEYS = ("designed", "sensing", "spring-radian", "first-baseline")


def compute() -> dict:
    data = {}
    for key in KEYS:
        runs = run_case("case4", scenario(key).assumptions, seed=0)
        data[key] = {}
        for name, r in runs.items():
            entry = {"status": r.status, "t_end": float(r.t[-1])}
            if r.ok:
                late = r.error[r.t >= 5]
                entry["rmse_deg"] = [float(x) for x in 180 / math.pi * np.sqrt((late ** 2).mean(axis=0))]
            data[key][name] = entry
    return data


if __name__ == "__main__":
    OUT.write_text(json.dumps(compute(), indent=1) + "\n")
    print(OUT)
