"""OSMnx GraphML -> SUMO net: drivable roads, OSM lengths and speeds, strongly connected.

Many users hold their city as an OSMnx graph (``ox.save_graphml``) rather than as ``.osm``.
This module converts such a file the way :mod:`.manhattan` converts the wallar graph: it writes
plain ``.nod.xml`` / ``.edg.xml`` and runs netconvert.

Conversion
----------
- **Drivable classes only**: an edge is kept if one of its ``highway`` classes (OSMnx writes a
  list such as ``['primary', 'trunk']`` for merged ways) is in :data:`DRIVABLE` (motorway,
  trunk, primary, secondary, tertiary, unclassified, residential, living_street and the
  ``*_link`` classes); footways, paths, steps, cycleways, service roads and tracks are dropped.
  Self-loops are dropped (netconvert cannot build them).
- **OSM lengths**: each SUMO edge gets an explicit ``length`` = the graph's ``length`` (m), else
  the haversine length of its geometry. Its shape is the OSM geometry (WKT ``LINESTRING``).
- **OSM speeds**: ``maxspeed`` (km/h; ``"50 mph"`` converted; a list takes its minimum) where
  given, else the class default of :data:`DEFAULT_SPEED_KMH` (overridable with
  ``speeds_kmh``). The defaults follow the urban limits of roads without a speed sign in
  China (Art. 45 of the Implementing Regulations of the Road Traffic Safety Law: 30 km/h
  without a centre line, 50 km/h with one lane per direction); urban expressways 80 km/h,
  living streets 15 km/h.
- **Lanes** per direction: ``lanes`` of a one-way edge, half of it (at least 1) on a two-way
  road (OSM counts both directions), 1 when missing.
- **Priorities** by class (motorway highest), ``priority`` junctions, no traffic lights unless
  ``traffic_lights=True`` (then nodes tagged ``highway=traffic_signals`` become
  ``traffic_light`` junctions). As for Manhattan the dispatcher plans on free-flow times, so
  signals are off by default.
- **Turns**: turnarounds everywhere, also at geometry-like nodes (the graph allows any
  U-turn); turns netconvert still leaves out are added with an explicit connection file and a
  second pass (lane to lane: netconvert's own connections of that edge plus the missing turn
  from the leftmost lane), so every movement of the graph exists in SUMO.
- **Strong connectivity**: the largest SCC of the node graph, then of SUMO's own edge-to-edge
  connections, iterated until stable. Dropped nodes and edges are counted in the build report.

SUMO edge ids are ``<u>_<v>_<key>`` of the GraphML edge; node ids are the GraphML node ids.
The build is cached: skipped when the net and its ``.build.json`` exist with the same inputs
hash (GraphML bytes + parameters + netconvert version).
"""

from __future__ import annotations

import ast
import math
import os
import re
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np

from .common import (
    count_warnings,
    current_stamp,
    hash_inputs,
    haversine_m,
    run_tool,
    say,
    sumo_binary,
    sumo_version,
    write_json,
)
from .manhattan import connection_table, netconvert_args
from .scc import largest_scc_mask, sumo_edge_scc

#: Bump when the conversion changes so cached nets are rebuilt.
BUILD_VERSION = 1

#: OSM ``highway`` classes a passenger car may use.
DRIVABLE = frozenset(
    {
        "motorway",
        "trunk",
        "primary",
        "secondary",
        "tertiary",
        "unclassified",
        "residential",
        "living_street",
        "motorway_link",
        "trunk_link",
        "primary_link",
        "secondary_link",
        "tertiary_link",
    }
)

#: Speed (km/h) of an edge without ``maxspeed``, by class (see the module docstring).
DEFAULT_SPEED_KMH = {
    "motorway": 80.0,
    "trunk": 60.0,
    "primary": 50.0,
    "secondary": 50.0,
    "tertiary": 50.0,
    "unclassified": 30.0,
    "residential": 30.0,
    "living_street": 15.0,
    "motorway_link": 40.0,
    "trunk_link": 40.0,
    "primary_link": 40.0,
    "secondary_link": 40.0,
    "tertiary_link": 40.0,
}

#: SUMO edge priority by class (right of way at ``priority`` junctions).
PRIORITY = {
    "motorway": 13,
    "motorway_link": 12,
    "trunk": 11,
    "trunk_link": 10,
    "primary": 9,
    "primary_link": 8,
    "secondary": 7,
    "secondary_link": 6,
    "tertiary": 5,
    "tertiary_link": 4,
    "unclassified": 3,
    "residential": 3,
    "living_street": 2,
}

_WKT = re.compile(r"^\s*LINESTRING\s*\((.*)\)\s*$", re.IGNORECASE)


@dataclass(frozen=True)
class DriveGraph:
    """The drivable part of an OSMnx graph.

    Attributes
    ----------
    node_id
        GraphML node ids (text) of the nodes used by a drivable edge.
    lon, lat
        Node coordinates (WGS84 degrees).
    signal
        Whether the node is tagged ``highway=traffic_signals``.
    edge_id
        SUMO edge ids ``<u>_<v>_<key>``.
    edge_from, edge_to
        Node numbers (indices into ``node_id``).
    length
        Edge length (m).
    speed
        Edge speed (m/s).
    lanes
        Lanes per direction.
    priority
        SUMO edge priority.
    highway
        The (first drivable) class of each edge.
    shape
        ``"lon,lat lon,lat ..."`` of the geometry, ``""`` for a straight edge.
    counts
        What was read and dropped (``edges_in``, ``nodes_in``, ``not_drivable``,
        ``self_loops``, ``maxspeed_given``, ``maxspeed_unparsed``, ``length_missing``).
    """

    node_id: list[str]
    lon: np.ndarray
    lat: np.ndarray
    signal: np.ndarray
    edge_id: list[str]
    edge_from: np.ndarray
    edge_to: np.ndarray
    length: np.ndarray
    speed: np.ndarray
    lanes: np.ndarray
    priority: np.ndarray
    highway: list[str]
    shape: list[str]
    counts: dict[str, int]


def _as_list(value: Any) -> list[str]:
    """OSMnx stores merged tags as the text of a Python list (``"['2', '3']"``)."""
    if value is None:
        return []
    text = str(value).strip()
    if text.startswith("[") and text.endswith("]"):
        try:
            parsed = ast.literal_eval(text)  # literals only: never executes anything
        except (ValueError, SyntaxError):
            return [text]
        if isinstance(parsed, (list, tuple)):
            return [str(x).strip() for x in parsed]
    return [text] if text else []


def parse_maxspeed(value: Any) -> float | None:
    """``maxspeed`` tag -> km/h (``"50"``, ``"30 mph"``, lists: the minimum); ``None`` if absent
    or not a number (``"none"``, ``"signals"``, ...)."""
    speeds = []
    for item in _as_list(value):
        m = re.match(r"^\s*(\d+(?:\.\d+)?)\s*(mph|km/h|kmh|kph)?\s*$", item, re.IGNORECASE)
        if m:
            v = float(m.group(1)) * (1.609344 if (m.group(2) or "").lower() == "mph" else 1.0)
            if v > 0:
                speeds.append(v)
    return min(speeds) if speeds else None


def _lanes(value: Any, oneway: bool) -> int:
    vals = []
    for item in _as_list(value):
        try:
            vals.append(int(float(item)))
        except ValueError:
            continue
    vals = [v for v in vals if v >= 1]
    if not vals:
        return 1
    total = min(vals)
    return max(1, total if oneway else total // 2)


def _shape(wkt: Any, where: str) -> list[tuple[float, float]]:
    if wkt is None or not str(wkt).strip():
        return []
    m = _WKT.match(str(wkt))
    if not m:
        msg = f"{where}: geometry is not a WKT LINESTRING ({str(wkt)[:60]!r})"
        raise ValueError(msg)
    pts = []
    for pair in m.group(1).split(","):
        xy = pair.split()
        if len(xy) < 2:
            msg = f"{where}: bad point {pair.strip()!r} in geometry"
            raise ValueError(msg)
        try:
            pts.append((float(xy[0]), float(xy[1])))
        except ValueError:
            msg = f"{where}: bad point {pair.strip()!r} in geometry"
            raise ValueError(msg) from None
    return pts


def _truthy(value: Any) -> bool:
    return str(value).strip().lower() in ("true", "1", "yes")


def _load_graphml(graphml_file: Path) -> Any:
    """The directed, unprojected (lon/lat) OSMnx multigraph of ``graphml_file``."""
    import networkx as nx

    if not graphml_file.is_file():
        msg = f"GraphML file not found: {graphml_file}"
        raise FileNotFoundError(msg)
    try:
        g = nx.read_graphml(graphml_file, force_multigraph=True)
    except (ET.ParseError, nx.NetworkXError, ValueError, KeyError) as exc:
        msg = f"{graphml_file}: not a readable GraphML graph ({exc})"
        raise ValueError(msg) from exc
    if not g.is_directed():
        msg = f"{graphml_file}: the graph is undirected; OSMnx graphs are directed MultiDiGraphs"
        raise ValueError(msg)
    crs = str(g.graph.get("crs", "epsg:4326")).lower()
    if crs not in ("epsg:4326", "wgs84", "+init=epsg:4326"):
        msg = f"{graphml_file}: crs is {crs!r}; save the unprojected graph (EPSG:4326, lon/lat)"
        raise ValueError(msg)
    return g


def read_graphml(
    graphml_file: str | Path, *, speeds_kmh: dict[str, float] | None = None
) -> DriveGraph:
    """Read the drivable part of an OSMnx GraphML file (no SCC pruning yet).

    Parameters
    ----------
    graphml_file
        A GraphML file written by OSMnx (``x`` = lon, ``y`` = lat in EPSG:4326).
    speeds_kmh
        Class -> speed (km/h) for edges without ``maxspeed``, over :data:`DEFAULT_SPEED_KMH`.

    Returns
    -------
    DriveGraph

    Raises
    ------
    FileNotFoundError
        If the file is missing.
    ValueError
        If it is not a GraphML graph, is projected (not lon/lat), or an element is malformed
        (the message names the node or edge).
    """
    graphml_file = Path(graphml_file)
    g = _load_graphml(graphml_file)
    speeds = {**DEFAULT_SPEED_KMH, **(speeds_kmh or {})}
    counts = {
        "nodes_in": g.number_of_nodes(),
        "edges_in": g.number_of_edges(),
        "not_drivable": 0,
        "self_loops": 0,
        "maxspeed_given": 0,
        "maxspeed_unparsed": 0,
        "length_missing": 0,
    }
    index: dict[str, int] = {}
    node_id: list[str] = []
    lon: list[float] = []
    lat: list[float] = []
    signal: list[bool] = []

    def node(n: Any) -> int:
        key = str(n)
        if key not in index:
            d = g.nodes[n]
            try:
                x, y = float(d["x"]), float(d["y"])
            except (KeyError, TypeError, ValueError):
                msg = f"{graphml_file}: node {key}: needs numeric x (lon) and y (lat)"
                raise ValueError(msg) from None
            if not (-180 <= x <= 180 and -90 <= y <= 90):
                msg = f"{graphml_file}: node {key}: x={x}, y={y} is not lon/lat"
                raise ValueError(msg)
            index[key] = len(node_id)
            node_id.append(key)
            lon.append(x)
            lat.append(y)
            signal.append(str(d.get("highway", "")).strip() == "traffic_signals")
        return index[key]

    eid, ef, et, ln, sp, la, pr, hw, sh = [], [], [], [], [], [], [], [], []
    for u, v, k, d in g.edges(keys=True, data=True):
        where = f"{graphml_file}: edge {u} -> {v} (key {k})"
        classes = [c for c in _as_list(d.get("highway")) if c in DRIVABLE]
        if not classes:
            counts["not_drivable"] += 1
            continue
        if str(u) == str(v):
            counts["self_loops"] += 1
            continue
        cls = min(classes, key=lambda c: -PRIORITY[c])  # the most important class
        i, j = node(u), node(v)
        pts = _shape(d.get("geometry"), where)
        length = d.get("length")
        try:
            length = float(length) if length is not None else math.nan
        except ValueError:
            msg = f"{where}: length {length!r} is not a number"
            raise ValueError(msg) from None
        if not math.isfinite(length) or length <= 0:
            counts["length_missing"] += 1
            xy = pts or [(lon[i], lat[i]), (lon[j], lat[j])]
            a = np.array(xy)
            length = float(haversine_m(a[:-1, 0], a[:-1, 1], a[1:, 0], a[1:, 1]).sum())
        ms = parse_maxspeed(d.get("maxspeed"))
        if d.get("maxspeed") is not None:
            counts["maxspeed_given" if ms is not None else "maxspeed_unparsed"] += 1
        kmh = ms if ms is not None else speeds[cls]
        eid.append(f"{u}_{v}_{k}")
        ef.append(i)
        et.append(j)
        ln.append(max(length, 0.1))
        sp.append(kmh / 3.6)
        la.append(_lanes(d.get("lanes"), _truthy(d.get("oneway", "False"))))
        pr.append(PRIORITY[cls])
        hw.append(cls)
        sh.append(" ".join(f"{x:.7f},{y:.7f}" for x, y in pts) if len(pts) > 2 else "")
    if not eid:
        msg = f"{graphml_file}: no drivable edge (highway classes {sorted(DRIVABLE)})"
        raise ValueError(msg)
    return DriveGraph(
        node_id=node_id,
        lon=np.array(lon),
        lat=np.array(lat),
        signal=np.array(signal, dtype=bool),
        edge_id=eid,
        edge_from=np.array(ef, dtype=np.int64),
        edge_to=np.array(et, dtype=np.int64),
        length=np.array(ln),
        speed=np.array(sp),
        lanes=np.array(la, dtype=np.int64),
        priority=np.array(pr, dtype=np.int64),
        highway=hw,
        shape=sh,
        counts=counts,
    )


def _write_plain(
    g: DriveGraph, keep: np.ndarray, nod_file: Path, edg_file: Path, *, traffic_lights: bool
) -> None:
    used = np.zeros(len(g.node_id), dtype=bool)
    used[g.edge_from[keep]] = True
    used[g.edge_to[keep]] = True
    with open(nod_file, "w", encoding="utf-8") as fh:
        fh.write("<nodes>  <!-- OSMnx GraphML, x=lon y=lat (WGS84) -->\n")
        for n in np.flatnonzero(used):
            kind = "traffic_light" if traffic_lights and g.signal[n] else "priority"
            fh.write(
                f'    <node id={quoteattr(g.node_id[n])} x="{g.lon[n]:.7f}" '
                f'y="{g.lat[n]:.7f}" type="{kind}"/>\n'
            )
        fh.write("</nodes>\n")
    with open(edg_file, "w", encoding="utf-8") as fh:
        fh.write("<edges>  <!-- drivable OSM classes; OSM length, maxspeed or class speed -->\n")
        for k in np.flatnonzero(keep):
            shape = f" shape={quoteattr(g.shape[k])}" if g.shape[k] else ""
            fh.write(
                f"    <edge id={quoteattr(g.edge_id[k])} "
                f"from={quoteattr(g.node_id[g.edge_from[k]])} "
                f'to={quoteattr(g.node_id[g.edge_to[k]])} numLanes="{g.lanes[k]}" '
                f'priority="{g.priority[k]}" speed="{g.speed[k]:.4f}" '
                f'length="{g.length[k]:.3f}" type="highway.{g.highway[k]}"{shape}/>\n'
            )
        fh.write("</edges>\n")


def completed_connections(
    net_file: Path, missing: list[tuple[str, str]]
) -> list[tuple[str, int, str, int]]:
    """Lane connections ``(from, fromLane, to, toLane)`` for the edges with a missing turn.

    For each such edge: every connection netconvert built (same lanes) plus each missing turn
    from its leftmost lane to the target's leftmost lane. Edge-level connections are not used:
    netconvert 1.28 drops an explicit turnaround given edge-to-edge beside another connection
    of the same edge, but keeps it given lane-to-lane.
    """
    import sumolib

    net = sumolib.net.readNet(str(net_file), withInternal=False)
    by_edge: dict[str, list[str]] = {}
    for a, b in missing:
        by_edge.setdefault(a, []).append(b)
    out: list[tuple[str, int, str, int]] = []
    for a in sorted(by_edge):
        ea = net.getEdge(a)
        for to_edge, conns in ea.getOutgoing().items():
            out.extend(
                (a, c.getFromLane().getIndex(), to_edge.getID(), c.getToLane().getIndex())
                for c in conns
            )
        for b in by_edge[a]:
            out.append((a, ea.getLaneNumber() - 1, b, net.getEdge(b).getLaneNumber() - 1))
    return out


def write_lane_connections(conns: list[tuple[str, int, str, int]], con_file: Path) -> None:
    """Plain ``.con.xml`` of lane-to-lane connections.

    netconvert computes no further connections for an edge with explicit ones, so pass every
    wanted connection of such an edge (see :func:`completed_connections`).
    """
    with open(con_file, "w", encoding="utf-8") as fh:
        fh.write("<connections>  <!-- turns netconvert omitted; the graph allows them -->\n")
        fh.writelines(
            f'    <connection from={quoteattr(a)} to={quoteattr(b)} fromLane="{i}" toLane="{j}"/>\n'
            for a, i, b, j in conns
        )
        fh.write("</connections>\n")


def _convert(
    g: DriveGraph,
    work: dict[str, Path],
    *,
    internal_links: bool,
    traffic_lights: bool,
    progress: bool,
) -> tuple[np.ndarray, float, int]:
    """Plain files + netconvert until the SCC is stable; kept edges, seconds, turns added."""
    keep = np.ones(len(g.edge_id), dtype=bool)
    ids = np.array(g.edge_id)
    seconds = 0.0
    added = 0
    for round_no in range(1, 6):
        ok = largest_scc_mask(len(g.node_id), g.edge_from[keep], g.edge_to[keep])
        keep &= ok[g.edge_from] & ok[g.edge_to]
        _write_plain(g, keep, work["nod"], work["edg"], traffic_lights=traffic_lights)
        say(progress, f"[graphml] netconvert round {round_no}: {int(keep.sum())} edges")
        args = netconvert_args(work["nod"], work["edg"], work["net"], internal_links=internal_links)
        seconds += run_tool(args, work["log"], what="netconvert")
        turns = connection_table(work["net"])
        missing = [(a, b) for a, outs in turns.items() for b, on in outs.items() if not on]
        if missing:
            say(progress, f"[graphml] adding {len(missing)} turn(s) netconvert omitted")
            added = len(missing)
            write_lane_connections(completed_connections(work["net"], missing), work["con"])
            args = netconvert_args(
                work["nod"],
                work["edg"],
                work["net"],
                internal_links=internal_links,
                con_file=work["con"],
            )
            seconds += run_tool(args, work["log"], what="netconvert (explicit connections)")
            turns = connection_table(work["net"])
            left = [(a, b) for a, outs in turns.items() for b, on in outs.items() if not on]
            if left:
                say(progress, f"[graphml] {len(left)} turn(s) still missing: {left[:5]}")
        _, outside = sumo_edge_scc(work["net"])
        if not outside:
            return keep, seconds, added
        say(progress, f"[graphml] {len(outside)} edges outside the SUMO-level SCC; rebuilding")
        keep &= ~np.isin(ids, sorted(outside))
    msg = f"{work['net']}: the strongly connected component did not stabilise in 5 rounds"
    raise ValueError(msg)


def build_graphml_net(
    graphml_file: str | Path,
    net_file: str | Path,
    *,
    internal_links: bool = False,
    traffic_lights: bool = False,
    speeds_kmh: dict[str, float] | None = None,
    speed_factor: float = 1.0,
    force: bool = False,
    progress: bool = True,
) -> Path:
    """Convert an OSMnx GraphML file into a SUMO net (cached; see the module docstring).

    Parameters
    ----------
    graphml_file
        The OSMnx GraphML (lon/lat).
    net_file
        The ``.net.xml`` to write; the plain files, the netconvert log and the build report
        ``<stem>.build.json`` go next to it.
    internal_links
        Build internal junction lanes (default no, as for Manhattan).
    traffic_lights
        Make ``highway=traffic_signals`` nodes traffic lights (default no).
    speeds_kmh
        Class speeds (km/h) for edges without ``maxspeed``.
    speed_factor
        Multiplies every edge's speed (its ``maxspeed`` or class speed) in the net, so that SUMO
        and the travel-time matrix both drive slower (< 1: congested roads, or a city that
        many times larger in time); 1 = the OSM speeds.
    force
        Rebuild even when up to date.
    progress
        Print what is done.

    Returns
    -------
    Path
        ``net_file``.

    Raises
    ------
    FileNotFoundError
        If the GraphML file is missing.
    ValueError
        If it is malformed.
    RuntimeError
        If netconvert fails or the SCC does not stabilise.
    """
    graphml_file, net_file = Path(graphml_file), Path(net_file)
    net_file.parent.mkdir(parents=True, exist_ok=True)
    stem = net_file.name.removesuffix(".xml").removesuffix(".net")
    report_file = net_file.with_name(f"{stem}.build.json")
    params: dict[str, Any] = {
        "build_version": BUILD_VERSION,
        "internal_links": bool(internal_links),
        "traffic_lights": bool(traffic_lights),
        "speeds_kmh": {**DEFAULT_SPEED_KMH, **(speeds_kmh or {})},
        "netconvert": sumo_version(sumo_binary("netconvert")),
    }
    if not 0 < speed_factor <= 10:
        msg = f"speed_factor must be in (0, 10], got {speed_factor}"
        raise ValueError(msg)
    if speed_factor != 1.0:  # (absent at 1: the cached OSM-speed nets stay valid)
        params["speed_factor"] = float(speed_factor)
    key = hash_inputs([graphml_file], params)
    if current_stamp(report_file, key, net_file, force=force):
        say(progress, f"[graphml] {net_file} is up to date (inputs hash {key})")
        return net_file
    t0 = time.perf_counter()
    say(progress, f"[graphml] reading {graphml_file}")
    g = read_graphml(graphml_file, speeds_kmh=speeds_kmh)
    if speed_factor != 1.0:
        g = replace(g, speed=g.speed * float(speed_factor))
    pid = os.getpid()
    work = {s: net_file.with_name(f".{stem}.{pid}.{s}.xml") for s in ("nod", "edg", "con", "net")}
    work["log"] = net_file.with_name(f".{stem}.{pid}.netconvert.log")
    try:
        keep, t_nc, added = _convert(
            g,
            work,
            internal_links=internal_links,
            traffic_lights=traffic_lights,
            progress=progress,
        )
        warnings = count_warnings(work["log"])
        for part, final in (
            ("nod", f"{stem}.nod.xml"),
            ("edg", f"{stem}.edg.xml"),
            ("log", f"{stem}.netconvert.log"),
            ("net", net_file.name),
        ):
            os.replace(work[part], net_file.with_name(final))
    finally:
        for p in work.values():
            p.unlink(missing_ok=True)
    used = np.zeros(len(g.node_id), dtype=bool)
    used[g.edge_from[keep]] = True
    used[g.edge_to[keep]] = True
    km = float(g.length[keep].sum()) / 1000.0
    report = {
        "inputs_hash": key,
        "params": params,
        "graphml": str(graphml_file.resolve()),
        "net_file": net_file.name,
        **g.counts,
        "drivable_nodes": len(g.node_id),
        "drivable_edges": len(g.edge_id),
        "nodes_kept": int(used.sum()),
        "edges_kept": int(keep.sum()),
        "dropped_edges_scc": int((~keep).sum()),
        "road_km": round(km, 3),
        "turns_added": added,
        "signal_nodes": int(g.signal[used].sum()),
        "netconvert_warnings": warnings,
        "netconvert_s": round(t_nc, 3),
        "build_s": round(time.perf_counter() - t0, 3),
        "built_at": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    write_json(report_file, report)
    say(
        progress,
        f"[graphml] wrote {net_file}: {report['nodes_kept']} nodes, {report['edges_kept']} edges "
        f"({km:.1f} km; {g.counts['not_drivable']} not drivable, {report['dropped_edges_scc']} "
        f"outside the SCC); {report['build_s']:.1f} s",
    )
    return net_file
