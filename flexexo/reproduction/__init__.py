"""The paper's cases reproduced and judged.

``scenarios`` (the readings of the platform), ``claims`` (the paper's claims and
the rules that judge them), ``reproduce`` (every case under every scenario),
``report`` (the book's tables and figures) and ``choices`` (the choices that
were revised, with the verdicts they moved).
"""
