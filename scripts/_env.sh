# Shared by the Quick-start commands: create or update .venv from requirements.txt.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PY="${PYTHON:-python3}"
VENV="$ROOT/.venv"
STAMP="$VENV/.requirements.sha256"
if [ ! -x "$VENV/bin/python" ]; then
  "$PY" -m venv "$VENV"
fi
want="$(cat requirements.txt constraints.txt pyproject.toml | sha256sum | cut -d' ' -f1)"
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$want" ]; then
  "$VENV/bin/python" -m pip install --quiet --upgrade pip
  "$VENV/bin/python" -m pip install --quiet -r requirements.txt
  echo "$want" > "$STAMP"
fi
# JupyterLab's settings for the notebooks (README: .venv/bin/jupyter lab notebooks/): a saved
# notebook keeps its widgets' state, so that it reopens with them instead of "model not found".
LAB_OVERRIDES="$VENV/share/jupyter/lab/settings/overrides.d/flexexo.json"
if ! cmp -s scripts/jupyterlab_overrides.json "$LAB_OVERRIDES"; then
  mkdir -p "$(dirname "$LAB_OVERRIDES")"
  cp scripts/jupyterlab_overrides.json "$LAB_OVERRIDES"
fi
export PATH="$VENV/bin:$PATH"
export MPLBACKEND=Agg
