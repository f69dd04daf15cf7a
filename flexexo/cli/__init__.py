"""Command line: ``python -m flexexo simulate …``, ``reproduce …``, ``export-c …`` and ``sweep …``.

Examples
--------
``python -m flexexo simulate --controller istsmc --reference sine --T 20 --out out/``

``python -m flexexo export-c --controller istsmc --out istsmc_c/``

``python -m flexexo sweep examples/sweep-spring-mismatch.toml --out sweep/``

Exit status
-----------
0 success; 2 bad input (an argparse error, a value the API refuses, an option
that does not apply, a ``--name`` that is not a plain file stem: one line on
stderr names the option); 3 I/O error (``--out`` or ``--snapshot`` cannot be
created or written: one line names the path; checked before any run);
4 ``simulate`` only: the run diverged or lost the arm (its outputs are still written, and
stderr gives the time); 141 stdout was closed early (``… | head``): the rest
of the output is dropped without a traceback.
"""
from flexexo.cli.entry import main

__all__ = ["main"]
