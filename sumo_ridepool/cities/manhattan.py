"""Manhattan: the wallar graph (4,091 nodes, 9,452 directed edges) as a SUMO network.

Source data (``manhattan-network-wallar``, see its SOURCE.md): ``points.csv`` (node id, lat,
lon), ``edges.csv`` (edge id, from, to) and ``week.csv``/``sat.csv``/``sun.csv`` (edge id and
24 hourly travel times in seconds). There are no lengths, lanes, speed limits or turn
restrictions.

Conversion
----------
- Nodes become SUMO plain nodes with ``x = lon, y = lat``; netconvert projects them with
  ``--proj.utm`` (UTM zone 18N), so the net is geo-referenced and lon/lat can be snapped.
- Every data edge becomes one SUMO edge with the same id, one lane (``lanes``), an explicit
  ``length`` = haversine distance of its end nodes, and ``speed = length / tt``, where
  ``tt = max(tt_data, length / max_speed_ms)``: the data's zero and implausibly small times
  (the data has integer seconds; 29 edges are 0 s at weekday 13:00) are raised to the time at
  ``max_speed_ms`` (default 25 m/s = 90 km/h; 153 edges at weekday 13:00). So SUMO's free-flow
  time ``length / speed`` equals the chosen hour's travel time on every other edge (up to the
  ``--precision 4`` rounding of length and speed, relative error < 2e-4).
- Junction model: ``priority`` by default, all edges of equal priority, no traffic lights (the
  data's travel times already contain signal delays). Vehicles yield to foes only when there
  are some, so a lone vehicle drives the data's times (+1.2 % on 50 routes, see
  docs/scenarios.md). ``unregulated`` (no right of way at all) is 0.2 points closer for a lone
  vehicle but lets vehicles merging onto one lane from two approaches collide (20 collisions in
  a 1,000-vehicle, 20-minute run; 0 with ``priority``). ``--no-internal-links`` by default
  (≈5x faster re-planning and simulation, see SPEC §8); ``internal_links=True`` builds the
  variant with internal lanes (file name suffix ``-internal``).
- Turnarounds are built everywhere, also at geometry-like nodes
  (``--no-turnarounds.geometry false``), because the data graph allows a U-turn at any node
  where the reverse edge exists. Turns netconvert still omits (one U-turn for the wallar graph)
  are added by a second pass with an explicit ``.con.xml``: every in -> out edge pair at a node
  is connected.
- Only the largest strongly connected component is kept: first on the node graph of the data,
  then on SUMO's own edge-to-edge connections (iterated until stable). Dropped nodes and edges
  are listed in the build report ``<name>.build.json`` next to the net.

The build is cached: it is skipped when the net and its report exist and the report's
``inputs_hash`` matches the hash of the input files and build parameters.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..network import RoadNetwork, from_arrays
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
from .scc import largest_scc_mask, sumo_edge_scc

#: Bump when the conversion changes so cached nets are rebuilt.
BUILD_VERSION = 2

DAYS = ("week", "sat", "sun")
JUNCTION_TYPES = ("priority", "unregulated", "right_before_left")
DATA_FOLDER = "manhattan-network-wallar"


@dataclass(frozen=True)
class WallarGraph:
    """The wallar Manhattan graph for one day type and hour.

    Attributes
    ----------
    node_id
        Data node ids (1-based integers).
    lon, lat
        Node coordinates (WGS84 degrees).
    edge_id, edge_from, edge_to
        Data edge ids and their end nodes (data node ids).
    travel_time
        Travel time of each edge in the chosen hour (s, integers in the data).
    day, hour
        The chosen day type and hour.
    """

    node_id: np.ndarray
    lon: np.ndarray
    lat: np.ndarray
    edge_id: np.ndarray
    edge_from: np.ndarray
    edge_to: np.ndarray
    travel_time: np.ndarray
    day: str
    hour: int

    def edge_length_m(self) -> np.ndarray:
        """Haversine length of every edge (m)."""
        pos = pd.Series(np.arange(len(self.node_id)), index=self.node_id)
        i = pos[self.edge_from].to_numpy()
        j = pos[self.edge_to].to_numpy()
        return haversine_m(self.lon[i], self.lat[i], self.lon[j], self.lat[j])


def _check_day_hour(day: str, hour: int) -> None:
    if day not in DAYS:
        msg = f"day must be one of {DAYS}, got {day!r}"
        raise ValueError(msg)
    if not (isinstance(hour, (int, np.integer)) and 0 <= int(hour) <= 23):
        msg = f"hour must be an integer 0-23, got {hour!r}"
        raise ValueError(msg)


def input_files(data_dir: str | Path, day: str = "week") -> list[Path]:
    """The data files a conversion reads (points, edges, the day's travel times)."""
    data_dir = Path(data_dir)
    return [data_dir / "points.csv", data_dir / "edges.csv", data_dir / f"{day}.csv"]


def read_wallar_graph(data_dir: str | Path, day: str = "week", hour: int = 13) -> WallarGraph:
    """Read the wallar CSVs (no header rows) for one day type and hour.

    Parameters
    ----------
    data_dir
        The ``manhattan-network-wallar`` folder.
    day
        ``"week"``, ``"sat"`` or ``"sun"``.
    hour
        0-23 (13 = 1-2 p.m., the paper's hour).

    Returns
    -------
    WallarGraph

    Raises
    ------
    FileNotFoundError
        If a file is missing.
    ValueError
        If a file does not have the expected shape or references unknown nodes/edges.
    """
    _check_day_hour(day, hour)
    points_f, edges_f, times_f = input_files(data_dir, day)
    for f in (points_f, edges_f, times_f):
        if not f.is_file():
            msg = f"Manhattan data file not found: {f}"
            raise FileNotFoundError(msg)
    pts = pd.read_csv(points_f, header=None)
    if pts.shape[1] != 3:
        msg = f"{points_f}: expected 3 columns (id, lat, lon), found {pts.shape[1]}"
        raise ValueError(msg)
    pts.columns = ["id", "lat", "lon"]
    edges = pd.read_csv(edges_f, header=None)
    if edges.shape[1] != 3:
        msg = f"{edges_f}: expected 3 columns (id, from, to), found {edges.shape[1]}"
        raise ValueError(msg)
    edges.columns = ["id", "u", "v"]
    tt = pd.read_csv(times_f, header=None)
    if tt.shape[1] != 25:
        msg = f"{times_f}: expected 25 columns (edge id + 24 hours), found {tt.shape[1]}"
        raise ValueError(msg)
    tt = tt.set_index(0)
    missing = ~edges["id"].isin(tt.index)
    if missing.any():
        row = int(np.flatnonzero(missing.to_numpy())[0]) + 1
        msg = (
            f"{times_f}: no travel times for edge {edges['id'].iloc[row - 1]} ({edges_f} row {row})"
        )
        raise ValueError(msg)
    known = set(pts["id"].tolist())
    for col in ("u", "v"):
        bad = ~edges[col].isin(known)
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0]) + 1
            msg = f"{edges_f} row {row}: unknown node {edges[col].iloc[row - 1]}"
            raise ValueError(msg)
    t = tt.loc[edges["id"], hour + 1].to_numpy(dtype=float)
    if np.any(t < 0) or not np.all(np.isfinite(t)):
        row = int(np.flatnonzero((t < 0) | ~np.isfinite(t))[0]) + 1
        msg = f"{times_f}: negative or missing travel time for edge row {row}, hour {hour}"
        raise ValueError(msg)
    return WallarGraph(
        node_id=pts["id"].to_numpy(dtype=np.int64),
        lon=pts["lon"].to_numpy(dtype=float),
        lat=pts["lat"].to_numpy(dtype=float),
        edge_id=edges["id"].to_numpy(dtype=np.int64),
        edge_from=edges["u"].to_numpy(dtype=np.int64),
        edge_to=edges["v"].to_numpy(dtype=np.int64),
        travel_time=t,
        day=day,
        hour=int(hour),
    )


def effective_times(
    graph: WallarGraph, max_speed_ms: float = 25.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edge lengths, SUMO travel times and speeds.

    Returns
    -------
    length, tt, speed
        Haversine length (m), ``tt = max(tt_data, length / max_speed_ms)`` (s) and
        ``speed = length / tt`` (m/s); ``speed = max_speed_ms`` where ``tt`` is 0.
    """
    if max_speed_ms <= 0:
        msg = f"max_speed_ms must be > 0, got {max_speed_ms}"
        raise ValueError(msg)
    length = graph.edge_length_m()
    tt = np.maximum(graph.travel_time, length / max_speed_ms)
    with np.errstate(divide="ignore", invalid="ignore"):
        speed = np.where(tt > 0, length / tt, max_speed_ms)
    return length, tt, speed


def net_name(day: str = "week", hour: int = 13, *, internal_links: bool = False) -> str:
    """File stem of a converted net, e.g. ``manhattan-week-h13``."""
    return f"manhattan-{day}-h{int(hour):02d}" + ("-internal" if internal_links else "")


def _write_plain(
    graph: WallarGraph,
    keep: np.ndarray,
    length: np.ndarray,
    speed: np.ndarray,
    nod_file: Path,
    edg_file: Path,
    *,
    junction_type: str,
    lanes: int,
) -> None:
    used = np.unique(np.concatenate([graph.edge_from[keep], graph.edge_to[keep]]))
    used_set = set(used.tolist())
    with open(nod_file, "w", encoding="utf-8") as fh:
        fh.write("<nodes>  <!-- wallar Manhattan graph, x=lon y=lat (WGS84) -->\n")
        for nid, lon, lat in zip(graph.node_id.tolist(), graph.lon.tolist(), graph.lat.tolist(),
                                 strict=True):
            if nid in used_set:
                fh.write(
                    f'    <node id="{nid}" x="{lon:.6f}" y="{lat:.6f}" type="{junction_type}"/>\n'
                )
        fh.write("</nodes>\n")
    with open(edg_file, "w", encoding="utf-8") as fh:
        fh.write(
            f"<edges>  <!-- day={graph.day} hour={graph.hour}: speed = length / travel time -->\n"
        )
        fh.writelines(
            f'    <edge id="{graph.edge_id[k]}" from="{graph.edge_from[k]}" '
            f'to="{graph.edge_to[k]}" numLanes="{lanes}" priority="1" '
            f'speed="{speed[k]:.6f}" length="{max(length[k], 0.1):.4f}"/>\n'
            for k in np.flatnonzero(keep)
        )
        fh.write("</edges>\n")


def missing_turns(net_file: Path) -> list[tuple[str, str]]:
    """``(in_edge, out_edge)`` pairs meeting at a node that SUMO did not connect."""
    table = connection_table(net_file)
    return [(a, b) for a, outs in table.items() for b, ok in outs.items() if not ok]


def connection_table(net_file: Path) -> dict[str, dict[str, bool]]:
    """For every edge: each edge leaving its end node -> whether SUMO connects them."""
    import sumolib

    net = sumolib.net.readNet(str(net_file), withInternal=False)
    turns: dict[str, dict[str, bool]] = {}
    for e in net.getEdges(withInternal=False):
        outs = {o.getID() for o in e.getOutgoing()}
        turns[e.getID()] = {o.getID(): o.getID() in outs for o in e.getToNode().getOutgoing()}
    return turns


def write_connections(pairs: list[tuple[str, str]], con_file: Path) -> None:
    """Plain ``.con.xml`` asking netconvert for the given edge-to-edge connections.

    netconvert computes no further connections for an edge that has explicit ones, so pass
    every wanted connection of such an edge, not only the missing ones.
    """
    with open(con_file, "w", encoding="utf-8") as fh:
        fh.write("<connections>  <!-- turns netconvert omitted; the data graph allows them -->\n")
        fh.writelines(f'    <connection from="{a}" to="{b}" fromLane="0" toLane="0"/>\n'
                      for a, b in pairs)
        fh.write("</connections>\n")


def netconvert_args(
    nod_file: Path,
    edg_file: Path,
    out_file: Path,
    *,
    internal_links: bool,
    con_file: Path | None = None,
) -> list[str]:
    """The netconvert command line of the conversion."""
    args = [
        sumo_binary("netconvert"),
        "--node-files",
        str(nod_file),
        "--edge-files",
        str(edg_file),
        "--output-file",
        str(out_file),
        "--proj.utm",
        "--precision",
        "4",
        "--no-turnarounds",
        "false",
        "--no-turnarounds.geometry",
        "false",
    ]
    if con_file is not None:
        args += ["--connection-files", str(con_file)]
    if not internal_links:
        args.append("--no-internal-links")
    return args


@dataclass(frozen=True)
class ConversionOptions:
    """How the wallar graph becomes a SUMO network (see the module docstring).

    Attributes
    ----------
    junction_type
        SUMO node type of every junction (one of :data:`JUNCTION_TYPES`).
    lanes
        Lanes per edge (>= 1).
    internal_links
        Build internal junction lanes (``False``: ``--no-internal-links``).

    Raises
    ------
    ValueError
        On an unknown junction type or ``lanes < 1``.
    """

    junction_type: str = "priority"
    lanes: int = 1
    internal_links: bool = False

    def __post_init__(self) -> None:
        if self.junction_type not in JUNCTION_TYPES:
            msg = f"junction_type must be one of {JUNCTION_TYPES}, got {self.junction_type!r}"
            raise ValueError(msg)
        if self.lanes < 1:
            msg = f"lanes must be >= 1, got {self.lanes}"
            raise ValueError(msg)


@dataclass(frozen=True)
class WorkFiles:
    """The conversion's work files, private to this process (renamed into place when done).

    Attributes
    ----------
    nod, edg
        Plain node and edge files.
    log
        netconvert's log.
    net
        The network netconvert writes.
    """

    nod: Path
    edg: Path
    log: Path
    net: Path

    @classmethod
    def private(cls, out_dir: Path, stem: str) -> WorkFiles:
        """Hidden files ``out_dir/.<stem>.<pid>.*`` (parallel builds do not collide)."""
        pid = os.getpid()
        return cls(*(out_dir / f".{stem}.{pid}.{ext}"
                     for ext in ("nod.xml", "edg.xml", "netconvert.log", "net.xml")))

    def all(self) -> tuple[Path, Path, Path, Path]:
        """The four paths (nod, edg, log, net)."""
        return (self.nod, self.edg, self.log, self.net)


def _convert(
    g: WallarGraph,
    keep: np.ndarray,
    fi: np.ndarray,
    ti: np.ndarray,
    length: np.ndarray,
    speed: np.ndarray,
    work: WorkFiles,
    opts: ConversionOptions,
    *,
    progress: bool,
) -> tuple[np.ndarray, float]:
    """Write plain files and run netconvert until the SCC is stable; return kept edges, seconds."""
    nod_file, edg_file, log_file, tmp_net = work.all()
    junction_type, lanes, internal_links = opts.junction_type, opts.lanes, opts.internal_links
    t_netconvert = 0.0
    for round_no in range(1, 6):
        # largest SCC of the node graph of the edges still kept
        node_ok = largest_scc_mask(len(g.node_id), fi[keep], ti[keep])
        keep &= node_ok[fi] & node_ok[ti]
        _write_plain(
            g, keep, length, speed, nod_file, edg_file, junction_type=junction_type, lanes=lanes
        )
        say(progress, f"[manhattan] netconvert round {round_no}: {int(keep.sum())} edges")
        t_netconvert += run_tool(
            netconvert_args(nod_file, edg_file, tmp_net, internal_links=internal_links),
            log_file,
            what="netconvert",
        )
        # every movement of the data graph should exist in SUMO: add the turns netconvert left
        # out (e.g. a U-turn it judged impossible) with explicit connections
        turns = connection_table(tmp_net)
        missing = [(a, b) for a, outs in turns.items() for b, ok in outs.items() if not ok]
        if missing:
            con_file = tmp_net.with_suffix(".con.xml")
            say(
                progress,
                f"[manhattan] adding {len(missing)} turn(s) netconvert omitted: {missing[:5]}",
            )
            wanted = sorted({a for a, _ in missing})
            write_connections([(a, b) for a in wanted for b in turns[a]], con_file)
            try:
                t_netconvert += run_tool(
                    netconvert_args(
                        nod_file,
                        edg_file,
                        tmp_net,
                        internal_links=internal_links,
                        con_file=con_file,
                    ),
                    log_file,
                    what="netconvert (explicit connections)",
                )
            finally:
                con_file.unlink(missing_ok=True)
        _, outside = sumo_edge_scc(tmp_net)
        if not outside:
            break
        say(progress, f"[manhattan] {len(outside)} edges outside the SUMO-level SCC; rebuilding")
        keep &= ~np.isin(g.edge_id.astype(str), sorted(outside))
    else:
        msg = f"{tmp_net}: the strongly connected component did not stabilise in 5 rounds"
        raise ValueError(msg)
    return keep, t_netconvert


def build_manhattan_net(
    data_dir: str | Path,
    out_dir: str | Path,
    day: str = "week",
    hour: int = 13,
    *,
    internal_links: bool = False,
    junction_type: str = "priority",
    max_speed_ms: float = 25.0,
    lanes: int = 1,
    force: bool = False,
    progress: bool = True,
) -> Path:
    """Convert the wallar graph into ``out_dir/manhattan-<day>-h<hour>.net.xml`` (cached).

    Parameters
    ----------
    data_dir
        The ``manhattan-network-wallar`` folder.
    out_dir
        Output folder (created); gets the ``.net.xml``, the plain ``.nod.xml``/``.edg.xml``, the
        netconvert log and the build report ``.build.json``.
    day, hour
        Which travel times become the edge speeds.
    internal_links
        Build internal junction lanes (default no, ``--no-internal-links``).
    junction_type
        SUMO node type of every junction: ``priority`` (default), ``unregulated`` or
        ``right_before_left``.
    max_speed_ms
        Speed cap (m/s); travel times below ``length / max_speed_ms`` are raised to it.
    lanes
        Lanes per edge.
    force
        Rebuild even when the cached net is up to date.
    progress
        Print what is done.

    Returns
    -------
    Path
        The ``.net.xml``.

    Raises
    ------
    FileNotFoundError
        If the data files are missing.
    ValueError
        On bad parameters or malformed data.
    RuntimeError
        If netconvert fails.
    """
    _check_day_hour(day, hour)
    opts = ConversionOptions(junction_type=junction_type, lanes=lanes,
                             internal_links=internal_links)
    data_dir = Path(data_dir)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = net_name(day, hour, internal_links=internal_links)
    net_file = out_dir / f"{stem}.net.xml"
    report_file = out_dir / f"{stem}.build.json"
    netconvert = sumo_binary("netconvert")
    params: dict[str, Any] = {
        "build_version": BUILD_VERSION,
        "day": day,
        "hour": int(hour),
        "internal_links": bool(internal_links),
        "junction_type": junction_type,
        "max_speed_ms": float(max_speed_ms),
        "lanes": int(lanes),
        "netconvert": sumo_version(netconvert),
    }
    key = hash_inputs(input_files(data_dir, day), params)
    if current_stamp(report_file, key, net_file, force=force):
        say(progress, f"[manhattan] {net_file} is up to date (inputs hash {key})")
        return net_file

    t0 = time.perf_counter()
    say(progress, f"[manhattan] reading {data_dir} (day={day}, hour={hour})")
    g = read_wallar_graph(data_dir, day, hour)
    length, tt, speed = effective_times(g, max_speed_ms)
    clamped = g.travel_time < tt - 1e-9

    pos = pd.Series(np.arange(len(g.node_id)), index=g.node_id)
    fi, ti = pos[g.edge_from].to_numpy(), pos[g.edge_to].to_numpy()
    keep = np.ones(len(g.edge_id), dtype=bool)
    # work files are private to this process (parallel runs may build at the same time);
    # the finished files are renamed into place
    work = WorkFiles.private(out_dir, stem)
    try:
        keep, t_netconvert = _convert(g, keep, fi, ti, length, speed, work, opts,
                                      progress=progress)
        warnings = count_warnings(work.log)
        for tmp, final in (
            (work.nod, f"{stem}.nod.xml"),
            (work.edg, f"{stem}.edg.xml"),
            (work.log, f"{stem}.netconvert.log"),
            (work.net, f"{stem}.net.xml"),
        ):
            os.replace(tmp, out_dir / final)
    finally:
        for tmp in work.all():
            tmp.unlink(missing_ok=True)

    used = np.zeros(len(g.node_id), dtype=bool)
    used[fi[keep]] = True
    used[ti[keep]] = True
    dropped_nodes = g.node_id[~used].tolist()
    dropped_edges = g.edge_id[~keep].tolist()
    seconds = time.perf_counter() - t0
    report = {
        "inputs_hash": key,
        "params": params,
        "data_dir": str(data_dir.resolve()),
        "net_file": net_file.name,
        "nodes_in": len(g.node_id),
        "edges_in": len(g.edge_id),
        "nodes_kept": int(used.sum()),
        "edges_kept": int(keep.sum()),
        "dropped_nodes": dropped_nodes,
        "dropped_edges": dropped_edges,
        "clamped_edges": int((clamped & keep).sum()),
        "zero_time_edges": int(((g.travel_time == 0) & keep).sum()),
        "total_time_data_s": float(g.travel_time[keep].sum()),
        "total_time_sumo_s": float(tt[keep].sum()),
        "netconvert_warnings": warnings,
        "netconvert_s": round(t_netconvert, 3),
        "build_s": round(seconds, 3),
        "built_at": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    write_json(report_file, report)
    listed = ", ".join(map(str, dropped_nodes[:20])) + (" ..." if len(dropped_nodes) > 20 else "")
    say(
        progress,
        f"[manhattan] wrote {net_file}: {report['nodes_kept']} nodes, {report['edges_kept']} edges "
        f"(dropped {len(dropped_nodes)} nodes [{listed}], {len(dropped_edges)} edges); "
        f"{report['clamped_edges']} edge times raised to the {max_speed_ms} m/s cap; "
        f"{seconds:.1f} s",
    )
    return net_file


def wallar_network(
    data_dir: str | Path, day: str = "week", hour: int = 13, *, min_time_s: float = 0.0
) -> RoadNetwork:
    """The wallar graph as a dispatcher :class:`~sumo_ridepool.network.RoadNetwork`, no SUMO.

    For benchmarks and analyses that need the paper's graph and travel times but no
    simulation (zones, dispatch). Node ids are the data's ids as text; ``node_xy`` is an
    equirectangular projection (m) around the mean latitude; edge lengths are straight lines.

    Parameters
    ----------
    data_dir
        The ``manhattan-network-wallar`` folder.
    day, hour
        Day type and hour of the travel times.
    min_time_s
        Lower bound applied to every edge time (the data has some 0 s edges).
    """
    g = read_wallar_graph(data_dir, day, hour)
    index = {int(v): i for i, v in enumerate(g.node_id)}
    ef = np.array([index[int(v)] for v in g.edge_from], dtype=np.int32)
    et = np.array([index[int(v)] for v in g.edge_to], dtype=np.int32)
    lat0 = np.deg2rad(g.lat.mean())
    x = np.deg2rad(g.lon) * np.cos(lat0) * 6_371_000.0
    y = np.deg2rad(g.lat) * 6_371_000.0
    xy = np.column_stack([x - x.min(), y - y.min()])
    length = np.hypot(*(xy[et] - xy[ef]).T)
    tt = np.maximum(np.asarray(g.travel_time, dtype=np.float64), float(min_time_s))
    return from_arrays([str(int(v)) for v in g.node_id], xy, [str(int(v)) for v in g.edge_id],
                       ef, et, tt, length)
