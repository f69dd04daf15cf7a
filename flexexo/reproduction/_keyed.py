"""Looking an entry up by key, with an error that lists the keys there are."""
from __future__ import annotations


def lookup(items, attr: str, value, arg: str):
    """The entry of ``items`` whose attribute ``attr`` equals ``value``.

    Parameters
    ----------
    items : iterable
        The entries (claims, scenarios).
    attr : str
        The attribute that is their key (``"id"``, ``"key"``).
    value : object
        The key looked for.
    arg : str
        The name of the caller's argument, for the error message.

    Returns
    -------
    object
        The first entry with that key.

    Raises
    ------
    ValueError
        If none has it; the message names ``arg``, the keys there are and ``value``.
    """
    items = tuple(items)
    for item in items:
        if getattr(item, attr) == value:
            return item
    raise ValueError(f"{arg}: expected one of {[getattr(i, attr) for i in items]}, got {value!r}")
