"""The file ``numbers.json``: every number of every scenario and seed, versioned.

Its content is ``{"version": NUMBERS_SCHEMA, scenario key: [one seed's numbers,
…], …}``, each seed as :meth:`flexexo.reproduction.numbers.SeedNumbers.to_json`
gives it. :func:`write_numbers` writes it from the dataclasses of
:mod:`flexexo.reproduction.numbers`; :func:`load_numbers` gives them back, and
refuses a file of another version.
"""
from __future__ import annotations

import json
from pathlib import Path

from flexexo.reproduction.numbers import SeedNumbers

__all__ = ["NUMBERS_SCHEMA", "SCHEMA_KEY", "numbers_to_json", "numbers_from_json", "write_numbers",
           "load_numbers"]

#: Version of the layout of ``numbers.json``, kept under :data:`SCHEMA_KEY`; a change of a
#: dataclass of :mod:`flexexo.reproduction.numbers` that changes the file changes it.
NUMBERS_SCHEMA = "flexexo.case-numbers/2"
#: The key of ``numbers.json`` that holds :data:`NUMBERS_SCHEMA` (no scenario has this key;
#: ``scripts/compare_reproductions.py`` excepts it, as every key named so).
SCHEMA_KEY = "version"


def _seed(n) -> SeedNumbers:
    return n if isinstance(n, SeedNumbers) else SeedNumbers.from_json(n)


def numbers_to_json(numbers: dict) -> dict:
    """The content of ``numbers.json``: the schema version, then every scenario's seeds.

    Parameters
    ----------
    numbers : dict
        ``{scenario key: [SeedNumbers of each seed]}``.

    Returns
    -------
    dict
        ``{SCHEMA_KEY: NUMBERS_SCHEMA, key: [seed.to_json(), …], …}``.

    Raises
    ------
    ValueError
        If a scenario's key is :data:`SCHEMA_KEY`.
    """
    if SCHEMA_KEY in numbers:
        raise ValueError(f"numbers: expected scenario keys other than {SCHEMA_KEY!r}, got one")
    return {SCHEMA_KEY: NUMBERS_SCHEMA,
            **{k: [_seed(n).to_json() for n in seeds] for k, seeds in numbers.items()}}


def numbers_from_json(data: dict, source: str = "numbers") -> dict:
    """Every scenario's seeds from the content of a ``numbers.json``.

    Parameters
    ----------
    data : dict
        As :func:`numbers_to_json` gives it.
    source : str
        What ``data`` was read from, for the error message.

    Returns
    -------
    dict
        ``{scenario key: [SeedNumbers of each seed]}``.

    Raises
    ------
    ValueError
        If ``data[SCHEMA_KEY]`` is not :data:`NUMBERS_SCHEMA`.
    """
    found = data.get(SCHEMA_KEY) if isinstance(data, dict) else None
    if found != NUMBERS_SCHEMA:
        raise ValueError(f"{source}: expected numbers of schema {NUMBERS_SCHEMA!r} (key "
                         f"{SCHEMA_KEY!r}), found {found!r}; rerun the reproduction to rewrite it")
    return {k: [SeedNumbers.from_json(n) for n in v] for k, v in data.items() if k != SCHEMA_KEY}


def write_numbers(path, numbers: dict) -> Path:
    """Write ``numbers.json``.

    Parameters
    ----------
    path : path-like
        The file.
    numbers : dict
        ``{scenario key: [SeedNumbers of each seed]}``.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    path.write_text(json.dumps(numbers_to_json(numbers), indent=1, ensure_ascii=False))
    return path


def load_numbers(path) -> dict:
    """Read a ``numbers.json`` that :func:`write_numbers` wrote.

    Parameters
    ----------
    path : path-like
        The file.

    Returns
    -------
    dict
        ``{scenario key: [SeedNumbers of each seed]}``.

    Raises
    ------
    ValueError
        If the file is of another schema version (the message names the
        file, the expected and the found version).
    """
    path = Path(path)
    return numbers_from_json(json.loads(path.read_text()), str(path))
