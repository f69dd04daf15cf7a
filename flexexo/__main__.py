"""``python -m flexexo``: the command line (:mod:`flexexo.cli`)."""
from flexexo.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
