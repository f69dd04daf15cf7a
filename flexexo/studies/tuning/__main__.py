"""``python -m flexexo.studies.tuning SPEC --out DIR [--workers N]``: see :func:`~flexexo.studies.tuning.run.main`."""
import sys

from flexexo.studies.tuning.run import main

sys.exit(main())
