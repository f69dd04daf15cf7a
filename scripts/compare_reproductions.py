"""Compare two reproductions bit for bit: ``python scripts/compare_reproductions.py OLD NEW``.

A refactoring of the package must not move a verdict, a number or a run. This
compares every file two ``python -m flexexo reproduce --out DIR`` runs wrote:
each array of each saved run byte for byte (dtype, shape and bits, NaN
included), each run's metadata and every JSON file as loaded values, and the
Markdown matrix as text. Only what names the code is excepted: the package
version and the code fingerprint (``fingerprint.txt``, and the SHA-256 list in
``manifest.json``, which follows the files). Exit status 0 when everything is
equal; otherwise each difference is printed and the status is 1.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

#: Keys that name the code rather than what it computed, at any depth of a loaded value.
EXCEPTED_KEYS = frozenset({"version", "flexexo_version", "fingerprint"})
#: Files that describe the code or the other files, not results.
EXCEPTED_FILES = frozenset({"fingerprint.txt", "manifest.json"})


def _strip(value):
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in EXCEPTED_KEYS}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _same_value(a, b) -> bool:
    # json loads NaN as float('nan'); compare it as equal to itself.
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (a != a and b != b)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same_value(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same_value(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and a == b


def _compare_npz(a: Path, b: Path) -> list[str]:
    with np.load(a, allow_pickle=False) as fa, np.load(b, allow_pickle=False) as fb:
        if set(fa.files) != set(fb.files):
            return [f"arrays {sorted(fa.files)} != {sorted(fb.files)}"]
        out = []
        for name in sorted(fa.files):
            x, y = fa[name], fb[name]
            if name == "meta_json":
                if not _same_value(_strip(json.loads(str(x))), _strip(json.loads(str(y)))):
                    out.append("metadata differs")
            elif x.dtype != y.dtype or x.shape != y.shape or x.tobytes() != y.tobytes():
                out.append(f"array {name!r} differs ({x.dtype}{x.shape} vs {y.dtype}{y.shape})")
        return out


def compare(old: Path, new: Path) -> list[str]:
    """Every difference between two reproductions' folders, as ``path: what`` lines."""
    files_a = {p.relative_to(old) for p in old.rglob("*") if p.is_file()}
    files_b = {p.relative_to(new) for p in new.rglob("*") if p.is_file()}
    diffs = [f"{p}: only in {old}" for p in sorted(files_a - files_b)]
    diffs += [f"{p}: only in {new}" for p in sorted(files_b - files_a)]
    for rel in sorted(files_a & files_b):
        if rel.name in EXCEPTED_FILES and rel.parent == Path("."):
            continue
        a, b = old / rel, new / rel
        if rel.suffix == ".npz":
            diffs += [f"{rel}: {d}" for d in _compare_npz(a, b)]
        elif rel.suffix == ".json":
            if not _same_value(_strip(json.loads(a.read_text())), _strip(json.loads(b.read_text()))):
                diffs.append(f"{rel}: loaded values differ")
        elif a.read_bytes() != b.read_bytes():
            diffs.append(f"{rel}: bytes differ")
    return diffs


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print(__doc__.splitlines()[0], file=sys.stderr)
        return 2
    old, new = (Path(a) for a in args)
    for folder in (old, new):
        if not (folder / "matrix.json").is_file():
            print(f"{folder}: not a reproduction (no matrix.json)", file=sys.stderr)
            return 2
    diffs = compare(old, new)
    n = sum(1 for p in old.rglob("*") if p.is_file())
    for d in diffs:
        print(d)
    print(f"{n} files compared: {'identical' if not diffs else f'{len(diffs)} differences'}"
          " (version and fingerprint excepted)")
    return 1 if diffs else 0


if __name__ == "__main__":
    raise SystemExit(main())
