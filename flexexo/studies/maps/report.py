"""What the verdict maps say, in words computed from their results.

:func:`claim_regions` reduces one map's table (:func:`flexexo.studies.maps.run.load_map`) to one
:class:`ClaimRegion` per claim: on how much of the map's plausible region the claim holds
(is reproduced), where, and which of the map's two unknowns move its verdict.
:func:`map_markdown` says it for one map, :func:`claims_markdown` for every claim across
maps, and :func:`headline` gives one line per claim, for the landing page. A claim
*holds* where its verdict is "reproduced", as in the scorecard's "holds up to"
(:meth:`flexexo.reproduction.matrix.Matrix.holds_up_to`); implausible points count nowhere.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexexo.reproduction.claims import claim
from flexexo.reproduction.rules import VERDICTS
from flexexo.studies.maps.unknowns import noun

__all__ = ["ClaimRegion", "claim_regions", "region_sentence", "map_markdown", "claims_markdown",
           "ClaimReach", "claim_reach", "headline", "load_maps", "maps_folder", "varying_claims", "uniform_claims",
           "assumptions_markdown", "example_points", "scorecard_points", "MAPS_FOLDER",
           "EXTENTS"]

#: Where the book's verdict maps are kept, relative to the repository: ``<name>.toml`` and
#: beside it the folder ``<name>/`` that :func:`flexexo.studies.maps.run.run_map` wrote.
MAPS_FOLDER = Path("book") / "data" / "maps"
#: How much of the plausible region a claim holds on.
EXTENTS = ("whole", "part", "nowhere", "no plausible point")


@dataclass(frozen=True)
class ClaimRegion:
    """Where one claim holds on one map.

    Attributes
    ----------
    claim : str
        The claim's id.
    map : str
        The map's name.
    extent : str
        One of :data:`EXTENTS`: it holds on the whole plausible region, on part of it,
        nowhere plausible, or the map has no plausible point.
    plausible : int
        Plausible points of the map.
    counts : dict
        ``{verdict: plausible points with it}``, every verdict of
        :data:`flexexo.reproduction.rules.VERDICTS`.
    deciders : tuple of str
        The unknowns (axis names) along which the verdict changes between neighbouring
        plausible points.
    x_range, y_range : (float, float) or None
        The smallest and largest value of each unknown among the plausible points where
        the claim holds; None where it holds nowhere.
    """

    claim: str
    map: str
    extent: str
    plausible: int
    counts: dict
    deciders: tuple
    x_range: tuple | None
    y_range: tuple | None

    @property
    def held(self) -> int:
        """Plausible points where the claim holds."""
        return self.counts["reproduced"]


def varying_claims(table) -> list:
    """The map's claims whose verdict is not the same at every point, in the map's order.

    Parameters
    ----------
    table : pandas.DataFrame
        A map (:func:`flexexo.studies.maps.run.load_map`).

    Returns
    -------
    list of str
    """
    return [c for c in table.attrs["spec"].claims if table[c].nunique() > 1]


def uniform_claims(table) -> dict:
    """The map's claims whose verdict is the same at every point, with that verdict.

    Parameters
    ----------
    table : pandas.DataFrame
        A map (:func:`flexexo.studies.maps.run.load_map`).

    Returns
    -------
    dict
        ``{claim id: verdict}``, in the map's order.
    """
    return {c: table[c].iloc[0] for c in table.attrs["spec"].claims if table[c].nunique() == 1}


def _grid(table, column, shape):
    out = np.empty(shape, dtype=object)
    out[table["i"].to_numpy(), table["j"].to_numpy()] = table[column].to_numpy()
    return out


def claim_regions(table) -> list:
    """One :class:`ClaimRegion` per claim of a map's table.

    Parameters
    ----------
    table : pandas.DataFrame
        A complete map, as :func:`flexexo.studies.maps.run.load_map` gives it.

    Returns
    -------
    list of ClaimRegion
        In the order of the map's claims.
    """
    spec = table.attrs["spec"]
    (ax, ay), shape = spec.axes, spec.shape
    ok = _grid(table, "plausible", shape).astype(bool)
    out = []
    for cid in spec.claims:
        v = _grid(table, cid, shape)
        counts = {k: int(np.sum((v == k) & ok)) for k in VERDICTS}
        n = int(ok.sum())
        held = (v == "reproduced") & ok
        deciders = []
        for name, axis in ((ax.name, 0), (ay.name, 1)):
            a, b = (v[1:], v[:-1]) if axis == 0 else (v[:, 1:], v[:, :-1])
            both = (ok[1:] & ok[:-1]) if axis == 0 else (ok[:, 1:] & ok[:, :-1])
            if np.any((a != b) & both):
                deciders.append(name)
        if n == 0:
            extent = "no plausible point"
        else:
            extent = "whole" if held.sum() == n else ("nowhere" if not held.any() else "part")
        ii, jj = np.nonzero(held)
        xr = (ax.values[ii.min()], ax.values[ii.max()]) if ii.size else None
        yr = (ay.values[jj.min()], ay.values[jj.max()]) if jj.size else None
        out.append(ClaimRegion(cid, spec.name, extent, n, counts, tuple(deciders), xr, yr))
    return out


def _num(v: float, unit: str) -> str:
    text = f"{v:.3g}"
    return f"{text} {unit}" if unit and unit != "%" else (f"{text} %" if unit == "%" else text)


def _range(axis, r) -> str:
    u = axis.unknown
    if r[0] == r[1]:
        return f"{u.name} = {_num(r[0], u.unit)}"
    return f"{u.name} from {_num(r[0], u.unit)} to {_num(r[1], u.unit)}"


def region_sentence(region: ClaimRegion, spec) -> str:
    """One sentence: where the claim holds on the map, and what decides it.

    Parameters
    ----------
    region : ClaimRegion
    spec : VerdictMapSpec
        The map's spec (its axes' units).

    Returns
    -------
    str
    """
    text = claim(region.claim).text
    if region.extent == "no plausible point":
        return f"{text}: the map has no plausible point."
    if region.extent == "whole":
        where = f"holds on the whole plausible region ({region.plausible} points)"
    elif region.extent == "nowhere":
        others = ", ".join(f"{k} at {c} point{'' if c == 1 else 's'}"
                           for k, c in region.counts.items() if c)
        where = f"holds nowhere plausible ({others})"
    else:
        ax, ay = spec.axes
        where = (f"holds on part of the plausible region, {region.held} of {region.plausible} "
                 f"points, all with {_range(ax, region.x_range)} and {_range(ay, region.y_range)}")
    dec = (" and ".join(noun(d) for d in region.deciders)
           + (" decides" if len(region.deciders) == 1 else " decide")
           + " it" if region.deciders else "neither unknown moves its verdict")
    return f"{text}: {where}; {dec}."


def map_markdown(table) -> str:
    """What one map says, as Markdown: a list of its claims with where each holds.

    Parameters
    ----------
    table : pandas.DataFrame
        A complete map (:func:`flexexo.studies.maps.run.load_map`).

    Returns
    -------
    str
        A line on the plausible region, then one bullet per claim, the claims that hold
        somewhere first.
    """
    spec = table.attrs["spec"]
    regions = claim_regions(table)
    n = len(table)
    plausible = int(table["plausible"].sum())
    order = {"whole": 0, "part": 1, "nowhere": 2, "no plausible point": 3}
    lines = [f"{plausible} of {n} points are plausible."]
    lines += ["", *(f"- {region_sentence(r, spec)}"
                    for r in sorted(regions, key=lambda r: order[r.extent]))]
    return "\n".join(lines)


def maps_folder(start=None) -> Path:
    """The book's verdict maps: :data:`MAPS_FOLDER` under the book's root.

    Parameters
    ----------
    start : path-like, optional
        Where to look from; by default the current folder. The book's root is the nearest
        folder from there up that holds ``_toc.yml`` (the repository, or the staged copy of
        the book); without one, the repository that holds this package.

    Returns
    -------
    pathlib.Path
    """
    here = (Path.cwd() if start is None else Path(start)).expanduser().resolve()
    for folder in (here, *here.parents):
        if (folder / "_toc.yml").is_file():
            return folder / MAPS_FOLDER
    return Path(__file__).resolve().parents[3] / MAPS_FOLDER


def scorecard_points(spec) -> list:
    """The scorecard's columns that lie in a map's plane, with their coordinates.

    Parameters
    ----------
    spec : VerdictMapSpec

    Returns
    -------
    list of (str, str, float, float)
        ``(scenario key, label, x, y)`` for each scenario of
        :data:`flexexo.reproduction.scenarios.SCENARIOS` whose assumptions equal the map's
        base once the map's two unknowns are set back
        (:func:`flexexo.studies.maps.unknowns.in_plane`), within the map's ranges.
    """
    from flexexo.reproduction.scenarios import SCENARIOS
    from flexexo.studies.maps.unknowns import in_plane

    base, (ax, ay) = spec.base(), spec.axes
    out = []
    for s in SCENARIOS:
        at = in_plane(s.assumptions, base, ax.unknown, ay.unknown)
        if at is not None and all(min(a.values) <= v <= max(a.values) for a, v in zip((ax, ay), at)):
            out.append((s.key, s.label, at[0], at[1]))
    return out


def _scale_text(axis) -> str:
    u, v = axis.unknown, axis.values
    spacing = {"log": "logarithmic", "linear": "linear", "symlog": "logarithmic on both sides of 0"}
    return (f"{_num(min(v), u.unit)} to {_num(max(v), u.unit)}, {len(v)} values, "
            f"{spacing[u.scale]}")


def assumptions_markdown(tables: dict) -> str:
    """The maps' assumptions as Markdown: per map its base, its unknowns' ranges and why.

    Parameters
    ----------
    tables : dict
        ``{map name: table}``, as :func:`load_maps` gives them.

    Returns
    -------
    str
        One section per map: why its two unknowns share it, the base it is built around,
        each unknown with what it stands for, its range and why that range, and the
        scorecard's columns that lie in its plane.
    """
    from flexexo.reproduction.scenarios import scenario

    out = []
    for name, table in tables.items():
        spec = table.attrs["spec"]
        changes = "; ".join(f"{k}: {v}" for k, v in spec.base_changes)
        lines = [f"**{name}** — {spec.why}.",
                 f"Base: the scenario “{scenario(spec.rung).label}”"
                 + (f", with {changes}" if changes else "") + f"; {len(spec.claims)} claims, "
                 f"{spec.size} points."]
        for which, axis in zip(("x", "y"), spec.axes):
            u = axis.unknown
            lines.append(f"- {which}: `{u.name}`, {u.what}; {_scale_text(axis)}: {axis.why}.")
        columns = [f"“{label}” ({_num(x, spec.axes[0].unknown.unit)}, "
                   f"{_num(y, spec.axes[1].unknown.unit)})" for _, label, x, y in scorecard_points(spec)]
        lines.append("- the scorecard's columns in this plane: " + (", ".join(columns) if columns
                     else "none (every column differs from this base in something else)") + ".")
        out.append("\n".join(lines))
    return "\n\n".join(out)


def example_points(table, cid: str) -> list:
    """Points of a map to look at behind one claim's verdicts.

    Parameters
    ----------
    table : pandas.DataFrame
        A complete map.
    cid : str
        One of its claims.

    Returns
    -------
    list of (str, float, float)
        ``(title, x, y)``: the first plausible point where the claim holds (is
        reproduced), the first plausible one where it does not and the first implausible
        one, each where the map has one, the title naming the verdict and the values.
    """
    spec = table.attrs["spec"]
    ax, ay = spec.axes
    out = []
    plausible = table["plausible"].astype(bool)
    held = table[cid] == "reproduced"
    for pick in (plausible & held, plausible & ~held, ~plausible):
        rows = table[pick]
        if len(rows):
            r = rows.iloc[0]
            what = r[cid] if r["plausible"] else f"implausible ({r['fails']}), {r[cid]}"
            out.append((f"{what}: {ax.name} = {_num(r[ax.name], ax.unknown.unit)}, "
                        f"{ay.name} = {_num(r[ay.name], ay.unknown.unit)}",
                        float(r[ax.name]), float(r[ay.name])))
    return out


def load_maps(folder=None) -> dict:
    """Every complete verdict map in ``folder``, by name.

    Parameters
    ----------
    folder : path-like, optional
        Holding ``<name>.toml`` and ``<name>/``; by default :func:`maps_folder`.

    Returns
    -------
    dict
        ``{name: table}`` (:func:`flexexo.studies.maps.run.load_map`), in file-name order;
        a map not yet complete is left out.
    """
    from flexexo.studies.maps.run import load_map

    folder = Path(folder) if folder is not None else maps_folder()
    out = {}
    for spec in sorted(folder.glob("*.toml")):
        try:
            out[spec.stem] = load_map(folder / spec.stem)
        except ValueError:
            continue
    return out


def _across(tables: dict) -> dict:
    """``{claim id: [ClaimRegion of each map that judges it]}``."""
    out = {}
    for table in tables.values():
        for r in claim_regions(table):
            out.setdefault(r.claim, []).append(r)
    return out


def claims_markdown(tables: dict) -> str:
    """Every claim across the maps, as a Markdown table: where it holds on each.

    Parameters
    ----------
    tables : dict
        ``{map name: table}``, as :func:`load_maps` gives them.

    Returns
    -------
    str
        One row per claim; one column per map with "whole", "part (n of N)", "nowhere"
        or "—", and the unknowns that decide it there.
    """
    names = list(tables)
    head = "| claim | " + " | ".join(names) + " |\n|---|" + "---|" * len(names)
    rows = []
    for cid, regions in _across(tables).items():
        by = {r.map: r for r in regions}
        cells = []
        for name in names:
            r = by.get(name)
            if r is None:
                cells.append("—")
                continue
            cell = {"whole": "whole", "nowhere": "nowhere", "no plausible point": "—"}.get(
                r.extent, f"part ({r.held} of {r.plausible})")
            if r.deciders:
                cell += " · " + " and ".join(noun(d) for d in r.deciders)
            cells.append(cell)
        rows.append(f"| {claim(cid).text} | " + " | ".join(cells) + " |")
    return head + "\n" + "\n".join(rows)


@dataclass(frozen=True)
class ClaimReach:
    """Where one claim holds over the plausible points of every map that judges it.

    Attributes
    ----------
    claim : str
        The claim's id.
    extent : str
        One of :data:`EXTENTS`, over all the maps' plausible points together.
    held, plausible : int
        Plausible points where it holds, and plausible points, over the maps.
    maps_held, maps : int
        Maps with a plausible point where it holds, and maps with a plausible point.
    deciders : tuple of str
        The unknowns along which its verdict changes on some map, sorted.
    """

    claim: str
    extent: str
    held: int
    plausible: int
    maps_held: int
    maps: int
    deciders: tuple


def claim_reach(tables: dict | None = None) -> dict:
    """Per claim, where it holds over all the maps' plausible points (:class:`ClaimReach`).

    Parameters
    ----------
    tables : dict, optional
        ``{map name: table}``; by default :func:`load_maps`.

    Returns
    -------
    dict
        ``{claim id: ClaimReach}``, in the claims' order.
    """
    tables = load_maps() if tables is None else tables
    out = {}
    for cid, regions in _across(tables).items():
        regions = [r for r in regions if r.plausible]
        held, total = sum(r.held for r in regions), sum(r.plausible for r in regions)
        extent = ("no plausible point" if not regions else "whole" if held == total
                  else "nowhere" if held == 0 else "part")
        out[cid] = ClaimReach(cid, extent, held, total, sum(1 for r in regions if r.held),
                              len(regions), tuple(sorted({d for r in regions for d in r.deciders})))
    return out


def headline(tables: dict | None = None) -> list:
    """One line per claim: where it holds over all the maps' plausible points.

    Parameters
    ----------
    tables : dict, optional
        ``{map name: table}``; by default :func:`load_maps`.

    Returns
    -------
    list of str
        ``"<claim>: holds on the whole plausible region of every map"``, ``"… holds on
        part of the plausible region (n of N points over k maps; decided by …)"`` or
        ``"… holds nowhere plausible on any map"``, in the claims' order
        (:func:`claim_reach`).
    """
    out = []
    for cid, r in claim_reach(tables).items():
        text = claim(cid).text
        if r.extent == "no plausible point":
            out.append(f"{text}: no map has a plausible point")
        elif r.extent == "whole":
            out.append(f"{text}: holds on the whole plausible region of every map")
        elif r.extent == "nowhere":
            out.append(f"{text}: holds nowhere plausible on any map")
        else:
            by = f"; decided by {', '.join(r.deciders)}" if r.deciders else ""
            out.append(f"{text}: holds on part of the plausible region ({r.held} of {r.plausible} "
                       f"points, on {r.maps_held} of {r.maps} maps{by})")
    return out
