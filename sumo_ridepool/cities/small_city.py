"""Small city: a seeded stand-in for the paper's Shenzhen case (whose data are private).

The paper (§6.5) uses 311 ridepooling requests over 12 hours on a network of 2,201 nodes and
5,502 arcs (96 zones), served by 10 vehicles of capacity 5, with two separated high-demand
zones. This module generates a comparable case:

Network
    ``netgenerate --rand`` (seeded) with 2,201 random nodes, 150-400 m edges, node degree
    weights chosen to give ≈2.5 directed arcs per node (5,618 edges for seed 1, ≈15 x 17 km),
    all roads two-way, 1 lane, 40 km/h, ``priority`` junctions, no traffic lights, turnarounds
    everywhere, ``--no-internal-links``; pruned to the largest connection-level SCC.
Demand
    ``n_requests`` (311) request times uniform on ``[0, horizon_s)`` (12 h). Origins come from
    two Gaussian clusters (centres at 35 %/35 % and 65 %/65 % of the bounding box, ≈6.7 km
    apart; standard deviation 6 % of its shorter side ≈ 0.9 km; 55 % / 45 % of the requests),
    snapped to the nearest edge (by edge mid-point). Destinations: 80 % in the origin's
    cluster, 20 % in the other one, at least ``min_trip_m`` (500 m) straight-line from the
    origin. One passenger each.
    Columns: ``id, time_s, origin_edge, destination_edge, passengers, origin_cluster,
    destination_cluster``.

The net is not geo-referenced (netgenerate), so the request table uses edge ids only.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from ..requests import write_request_table
from .common import (
    current_stamp,
    hash_inputs,
    run_tool,
    say,
    sumo_binary,
    sumo_version,
    write_json,
)
from .scc import prune_net_to_scc

#: Bump when the generator changes so cached files are rebuilt.
BUILD_VERSION = 1

#: Seed of the scenario's city and demand (fixed: the runs' own seed does not change the city).
CITY_SEED = 1

#: Time span of the generated demand (the paper's 12 hours), seconds.
DEMAND_SPAN_S = 43_200.0

#: Cluster centres as fractions of the bounding box, and origin shares.
CLUSTERS = ((0.35, 0.35), (0.65, 0.65))
CLUSTER_SHARE = (0.55, 0.45)
CLUSTER_SIGMA_FRAC = 0.06
INTRA_CLUSTER_SHARE = 0.8

#: Centres (s after the start of the 12 h span) of the two commuter peaks of a peaked demand
#: (``peak_share > 0``): 2 h and 10 h in, e.g. 09:00 and 17:00 of a 07:00-19:00 day.
PEAK_TIMES_S = (7_200.0, 36_000.0)


def netgenerate_args(net_file: Path, *, seed: int, nodes: int) -> list[str]:
    """The netgenerate command line of the small-city network."""
    return [
        sumo_binary("netgenerate"),
        "--rand",
        "--rand.iterations",
        str(nodes),
        "--rand.min-distance",
        "150",
        "--rand.max-distance",
        "400",
        "--rand.connectivity",
        "0.95",
        "--rand.neighbor-dist1",
        "0",
        "--rand.neighbor-dist2",
        "6",
        "--rand.neighbor-dist3",
        "10",
        "--rand.neighbor-dist4",
        "3",
        "--rand.neighbor-dist5",
        "0",
        "--rand.neighbor-dist6",
        "0",
        "--seed",
        str(seed),
        "--default.speed",
        "11.11",
        "--default.lanenumber",
        "1",
        "--default-junction-type",
        "priority",
        "--no-turnarounds",
        "false",
        "--no-turnarounds.geometry",
        "false",
        "--no-internal-links",
        "--output-file",
        str(net_file),
    ]


def generate_small_city_net(
    net_file: str | Path, *, seed: int = 1, nodes: int = 2201, progress: bool = True
) -> Path:
    """Generate the network (see module docstring) into ``net_file``.

    Raises
    ------
    RuntimeError
        If netgenerate or the SCC pass fails.
    """
    net_file = Path(net_file)
    net_file.parent.mkdir(parents=True, exist_ok=True)
    log_file = net_file.with_name(net_file.name.replace(".net.xml", "") + ".netgenerate.log")
    tmp = net_file.with_name(f".{net_file.name}.{os.getpid()}.tmp.net.xml")
    try:
        say(progress, f"[small_city] netgenerate --rand ({nodes} nodes, seed {seed})")
        run_tool(netgenerate_args(tmp, seed=seed, nodes=nodes), log_file, what="netgenerate")
        prune_net_to_scc(tmp, log_file.with_suffix(".scc.log"), progress=progress, tag="small_city")
        os.replace(tmp, net_file)
    finally:
        tmp.unlink(missing_ok=True)
    return net_file


def _edge_points(net_file: Path) -> tuple[list[str], np.ndarray]:
    import sumolib

    net = sumolib.net.readNet(str(net_file), withInternal=False)
    ids, mids = [], []
    for e in net.getEdges(withInternal=False):
        if e.getFunction() == "internal" or not e.allows("passenger"):
            continue
        shape = np.asarray(e.getShape(), dtype=float)
        ids.append(e.getID())
        mids.append(shape.mean(axis=0)[:2])
    if not ids:
        msg = f"{net_file}: no passenger edge"
        raise ValueError(msg)
    return ids, np.array(mids)


def generate_small_city_requests(
    net_file: str | Path,
    out_file: str | Path,
    *,
    seed: int = 1,
    n_requests: int = 311,
    horizon_s: float = 43_200.0,
    min_trip_m: float = 500.0,
    peak_share: float = 0.0,
    peak_sd_s: float = 1_800.0,
) -> pd.DataFrame:
    """Draw the two-cluster request table (module docstring) and write it (CSV or Parquet).

    ``peak_share`` > 0 moves that share of the requests (each independently, from a second
    random stream seeded by ``seed``) into two commuter peaks, normal around
    :data:`PEAK_TIMES_S` with standard deviation ``peak_sd_s`` (redrawn when outside the span);
    the places of every request are those of the uniform table of the same seed, only times
    change. ``peak_share = 0`` is the uniform table bit for bit.

    Returns
    -------
    pandas.DataFrame
        The table written.

    Raises
    ------
    ValueError
        On bad parameters or if the clusters cannot produce a trip.
    """
    if n_requests < 1 or horizon_s <= 0:
        msg = f"n_requests must be >= 1 and horizon_s > 0, got {n_requests}, {horizon_s}"
        raise ValueError(msg)
    net_file, out_file = Path(net_file), Path(out_file)
    ids, mids = _edge_points(net_file)
    tree = cKDTree(mids)
    lo, hi = mids.min(axis=0), mids.max(axis=0)
    size = hi - lo
    centres = np.array([lo + np.array(c) * size for c in CLUSTERS])
    sigma = CLUSTER_SIGMA_FRAC * float(size.min())
    rng = np.random.default_rng(seed)

    def draw(cluster: int) -> int:
        p = rng.normal(centres[cluster], sigma)
        return int(tree.query(p)[1])

    if not 0.0 <= peak_share <= 1.0 or peak_sd_s <= 0:
        msg = f"peak_share must be in [0, 1] and peak_sd_s > 0, got {peak_share}, {peak_sd_s}"
        raise ValueError(msg)
    times = rng.uniform(0.0, float(horizon_s), n_requests)
    if peak_share > 0:
        times = _peaked_times(times, seed=seed, share=peak_share, sd_s=peak_sd_s,
                              horizon_s=float(horizon_s))
    times = np.sort(times)
    oc = rng.choice(2, size=n_requests, p=CLUSTER_SHARE)
    rows = []
    for i in range(n_requests):
        o = draw(int(oc[i]))
        dc = int(oc[i]) if rng.random() < INTRA_CLUSTER_SHARE else 1 - int(oc[i])
        for _ in range(1000):
            d = draw(dc)
            if d != o and np.hypot(*(mids[d] - mids[o])) >= min_trip_m:
                break
        else:
            msg = f"cannot draw a destination {min_trip_m} m from edge {ids[o]} in cluster {dc}"
            raise ValueError(msg)
        rows.append((i, round(float(times[i]), 1), ids[o], ids[d], 1, int(oc[i]), dc))
    df = pd.DataFrame(
        rows,
        columns=[
            "id",
            "time_s",
            "origin_edge",
            "destination_edge",
            "passengers",
            "origin_cluster",
            "destination_cluster",
        ],
    )
    write_request_table(df, out_file)
    return df


def _peaked_times(times: np.ndarray, *, seed: int, share: float, sd_s: float,
                  horizon_s: float) -> np.ndarray:
    """``times`` with a ``share`` of them moved into the peaks (see the generator)."""
    prng = np.random.default_rng([int(seed), 1])
    out = times.copy()
    moved = prng.random(len(times)) < share
    centres = np.asarray(PEAK_TIMES_S)[prng.integers(0, len(PEAK_TIMES_S), len(times))]
    for i in np.flatnonzero(moved):
        for _ in range(1000):
            x = prng.normal(centres[i], sd_s)
            if 0.0 <= x < horizon_s:
                out[i] = x
                break
    return out


def build_small_city(
    net_file: str | Path,
    requests_file: str | Path,
    *,
    seed: int = 1,
    n_requests: int = 311,
    horizon_s: float = 43_200.0,
    nodes: int = 2201,
    force: bool = False,
    progress: bool = True,
) -> tuple[Path, Path]:
    """Build (cached) the small-city net and request table.

    The build report ``<net stem>.build.json`` next to the net holds the parameters' hash; the
    build is skipped when both files exist and the hash matches.

    Returns
    -------
    net_file, requests_file
    """
    net_file, requests_file = Path(net_file), Path(requests_file)
    report_file = net_file.with_name(net_file.name.replace(".net.xml", "") + ".build.json")
    params: dict[str, Any] = {
        "build_version": BUILD_VERSION,
        "seed": int(seed),
        "n_requests": int(n_requests),
        "horizon_s": float(horizon_s),
        "nodes": int(nodes),
        "requests_file": requests_file.name,
        "clusters": CLUSTERS,
        "cluster_share": CLUSTER_SHARE,
        "sigma_frac": CLUSTER_SIGMA_FRAC,
        "intra_share": INTRA_CLUSTER_SHARE,
        "netgenerate": sumo_version(sumo_binary("netgenerate")),
    }
    key = hash_inputs([], params)
    if current_stamp(report_file, key, net_file, requests_file, force=force):
        say(progress, f"[small_city] {net_file.name} and {requests_file.name} are up to date")
        return net_file, requests_file
    t0 = time.perf_counter()
    generate_small_city_net(net_file, seed=seed, nodes=nodes, progress=progress)
    t_net = time.perf_counter() - t0
    df = generate_small_city_requests(
        net_file, requests_file, seed=seed, n_requests=n_requests, horizon_s=horizon_s
    )
    import sumolib

    net = sumolib.net.readNet(str(net_file), withInternal=False)
    report = {
        "inputs_hash": key,
        "params": params,
        "nodes": len(net.getNodes()),
        "edges": len(net.getEdges(withInternal=False)),
        "requests": len(df),
        "requests_per_cluster": {
            str(k): int(v) for k, v in df["origin_cluster"].value_counts().sort_index().items()
        },
        "net_s": round(t_net, 3),
        "build_s": round(time.perf_counter() - t0, 3),
    }
    write_json(report_file, report)
    say(
        progress,
        f"[small_city] wrote {net_file} ({report['nodes']} nodes, {report['edges']} edges) and "
        f"{requests_file} ({len(df)} requests) in {report['build_s']:.1f} s",
    )
    return net_file, requests_file
