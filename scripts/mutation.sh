#!/usr/bin/env bash
# Mutation testing of the core modules with cosmic-ray (requirements-dev.txt), outside the
# test command: each session of mutation/ (or those named: `scripts/mutation.sh metrics`)
# runs in its own temporary copy of the tree, since cosmic-ray mutates files in place.
# Sessions run in parallel, one per core ($JOBS, default: the number of cores). Prints
# cr-report's summary per session; the session databases are kept in $OUT (default
# _build/mutation) for `cr-report --show-output` or `cr-html`.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
PY="${PYTHON:-$ROOT/.venv/bin/python}"
BIN="$(dirname "$PY")"
OUT="${OUT:-$ROOT/_build/mutation}"
JOBS="${JOBS:-$(nproc)}"
mkdir -p "$OUT"
if [ "$#" -gt 0 ]; then sessions=("$@"); else
  sessions=(); for f in "$ROOT"/mutation/*.toml; do sessions+=("$(basename "$f" .toml)"); done
fi

run_one() {  # session name
  local name="$1" tmp
  tmp="$(mktemp -d)"
  (cd "$ROOT" && git ls-files -z --cached --others --exclude-standard | xargs -0 cp --parents -t "$tmp")
  local db="$OUT/$name.sqlite" cfg="mutation/$name.toml"
  rm -f "$db"
  (cd "$tmp" && export PATH="$BIN:$PATH" PYTHONPATH="$tmp" \
     && "$BIN/cosmic-ray" init "$cfg" "$db" \
     && "$BIN/cr-filter-operators" "$db" "$cfg" \
     && { ! grep -q "line-filter" "$cfg" || "$BIN/cr-filter-lines" --config "$cfg" "$db"; } \
     && "$BIN/cosmic-ray" baseline "$cfg" \
     && "$BIN/cosmic-ray" exec "$cfg" "$db") > "$OUT/$name.log" 2>&1
  rm -rf "$tmp"
  echo "$name: $("$BIN/cr-report" "$db" | grep -E 'complete|surviving' | tr '\n' ' ')"
}
export -f run_one
export ROOT BIN OUT
printf '%s\n' "${sessions[@]}" | xargs -P "$JOBS" -I{} bash -c 'run_one "$@"' _ {}
