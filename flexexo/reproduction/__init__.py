"""The paper's cases reproduced and judged.

``assumptions`` (one reading of what the paper leaves open) and ``scenarios`` (the
named readings: the ladder, the case readings, the sensitivity columns), ``cases`` (how each case runs and
what it measures), ``numbers`` and ``numbers_file`` (those numbers, typed, and
``numbers.json``), ``plausibility``, ``rules`` and ``claims`` (the verdict rules
and the paper's claims), ``choices`` (the choices that were revised, with the
verdicts they moved), ``matrix`` (every claim under every scenario),
``reproduce`` (every case under every scenario, run and published), and for the
book ``tables``, ``figures``, ``case_page``, ``case_summary`` (a case's claim table and
conclusion), ``step_probe`` (Case 1 rerun with one change at a time: what loses the step on
the base), ``report``, ``history`` (the old verdicts beside the present ones, for the appendix on how
the study changed) and ``explorer`` (the interactive chapter's runs and controls).
"""
