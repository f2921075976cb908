"""Run a ridepooling fleet inside an existing SUMO scenario (its own net, routes, lights).

The scenario's ``.sumocfg`` (in ``scenarios/``) names its net, route and additional files in
a generated folder (e.g. ``../networks/generated/bologna-acosta/acosta.rou.xml``). Here each
of those files becomes a symbolic link to the file of the same name in the shared data folder
(``<data_root>/<data_folder>``): the data stay where they are, unmodified, and
``[build] data_root`` / ``$SUMO_RIDEPOOL_DATA`` choose where they are read from. A missing
file is an error naming it.

Demand (synthetic, seeded): ``n_requests`` request times uniform on ``[0, horizon_s)``;
origin and destination edges drawn with probability proportional to edge length among the
edges of the largest strongly connected component of the net's *connections* usable by the
fleet's class (:func:`vclass_edge_scc`: a real net has turn bans and bus-only lanes, so the
node graph's SCC holds edges a car cannot reach or leave), at least ``min_trip_m`` apart
(straight line between edge mid-points); one passenger each. Columns ``id, time_s,
origin_edge, destination_edge, passengers``. With ``fleet_size`` the fleet's start edges
are drawn the same way (``vehicle, edge``) for ``[fleet] placement = "file"``.
"""

from __future__ import annotations

import os
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..requests import write_request_table
from .common import current_stamp, hash_inputs, say, stamp_file, write_json

#: Bump when the demand generator changes so cached tables are rebuilt.
DEMAND_VERSION = 1

#: ``.sumocfg`` elements whose files are linked.
FILE_TAGS = ("net-file", "route-files", "additional-files")


def sumocfg_files(sumocfg: Path) -> list[Path]:
    """Net, route and additional files a ``.sumocfg`` names, resolved against its folder.

    Raises
    ------
    ValueError
        If the configuration cannot be parsed.
    """
    try:
        root = ET.parse(sumocfg).getroot()
    except (ET.ParseError, OSError) as exc:
        msg = f"{sumocfg}: not a readable SUMO configuration ({exc})"
        raise ValueError(msg) from exc
    out: list[Path] = []
    for tag in FILE_TAGS:
        for el in root.iter(tag):
            for v in (el.get("value") or "").split(","):
                if v.strip():
                    p = Path(v.strip())
                    out.append(p if p.is_absolute() else (sumocfg.parent / p).resolve())
    return out


def link_scenario_files(source: Path, sumocfg: Path) -> list[Path]:
    """Make every file the ``.sumocfg`` names a symbolic link into ``source`` (same name).

    A file that exists and is not a link is left alone (a user's own file wins); a link that
    points elsewhere is replaced.

    Returns
    -------
    list of Path
        The linked targets (files in ``source``).

    Raises
    ------
    FileNotFoundError
        If ``source`` lacks one of the files.
    """
    targets = []
    for path in sumocfg_files(sumocfg):
        if path.exists() and not path.is_symlink():
            continue  # the user's own file (e.g. a DRT scenario's taxi route file) wins
        target = (source / path.name).resolve()
        if not target.is_file():
            msg = f"{sumocfg} names {path.name}, which is not in the data folder {source}"
            raise FileNotFoundError(msg)
        targets.append(target)
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.is_symlink():
            if Path(os.readlink(path)) == target:
                continue
            path.unlink()
        elif path.exists():
            continue
        tmp = path.with_name(f".{path.name}.{os.getpid()}.lnk")
        tmp.unlink(missing_ok=True)
        tmp.symlink_to(target)
        os.replace(tmp, path)
    return targets


def vclass_edge_scc(net_file: str | Path, vclass: str = "passenger") -> list[str]:
    """Edge ids of the largest SCC of the lane connections a ``vclass`` vehicle may use."""
    import sumolib

    from .scc import largest_scc_mask

    net = sumolib.net.readNet(str(net_file), withInternal=False)
    edges = [e for e in net.getEdges(withInternal=False) if e.allows(vclass)]
    index = {e.getID(): i for i, e in enumerate(edges)}
    rows, cols = [], []
    for e in edges:
        for succ, conns in e.getOutgoing().items():
            j = index.get(succ.getID())
            if j is not None and any(
                c.getFromLane().allows(vclass) and c.getToLane().allows(vclass) for c in conns
            ):
                rows.append(index[e.getID()])
                cols.append(j)
    mask = largest_scc_mask(
        len(edges), np.array(rows, dtype=np.int64), np.array(cols, dtype=np.int64)
    )
    return [e.getID() for e, m in zip(edges, mask, strict=True) if m]


@dataclass(frozen=True)
class UniformDemand:
    """The seeded synthetic demand (and fleet start edges) of the module docstring.

    Attributes
    ----------
    seed
        Seed of every draw.
    n_requests
        Number of requests (>= 1).
    horizon_s
        Request times are uniform on ``[0, horizon_s)`` (> 0).
    min_trip_m
        Minimum straight-line distance between the mid-points of origin and destination edge.
    vclass
        Vehicle class whose connections define the usable edges.
    fleet_file
        Also write ``fleet_size`` start edges (``vehicle, edge``) here; ``None``: no fleet file.
    fleet_size
        Number of start edges drawn for ``fleet_file``.
    turn_aware
        ``network.turn_aware`` of the scenario: the network is loaded as the run loads it (its
        matrix cache is the run's, and no warning suggests a setting the sidecar has). The
        drawn edges do not depend on it (not in :meth:`params`).

    Raises
    ------
    ValueError
        If ``n_requests < 1``, ``horizon_s <= 0``, ``min_trip_m < 0`` or ``fleet_size < 0``.
    """

    seed: int = 1
    n_requests: int = 600
    horizon_s: float = 3600.0
    min_trip_m: float = 400.0
    vclass: str = "passenger"
    fleet_file: str | Path | None = None
    fleet_size: int = 0
    turn_aware: bool = False

    def __post_init__(self) -> None:
        if self.n_requests < 1 or self.horizon_s <= 0:
            msg = (f"n_requests must be >= 1 and horizon_s > 0, got {self.n_requests}, "
                   f"{self.horizon_s}")
            raise ValueError(msg)
        if self.min_trip_m < 0 or self.fleet_size < 0:
            msg = (f"min_trip_m and fleet_size must be >= 0, got {self.min_trip_m}, "
                   f"{self.fleet_size}")
            raise ValueError(msg)

    def params(self) -> dict[str, Any]:
        """The parameters as hashed into the build stamp (``fleet_file`` as a string)."""
        return {
            "seed": int(self.seed),
            "n_requests": int(self.n_requests),
            "horizon_s": float(self.horizon_s),
            "min_trip_m": float(self.min_trip_m),
            "vclass": self.vclass,
            "fleet_file": str(self.fleet_file or ""),
            "fleet_size": int(self.fleet_size),
        }


def generate_uniform_requests(
    net_file: str | Path, out_file: str | Path, demand: UniformDemand | None = None
) -> pd.DataFrame:
    """Draw the uniform demand of the module docstring and write it (CSV or Parquet).

    Parameters
    ----------
    net_file
        The SUMO network.
    out_file
        The request table to write.
    demand
        What to draw (default ``UniformDemand()``); with ``demand.fleet_file`` also the
        fleet's start edges.

    Raises
    ------
    ValueError
        On a net too small for ``min_trip_m``.
    """
    from ..network import load_network

    d = demand if demand is not None else UniformDemand()
    seed, n_requests, horizon_s, min_trip_m = d.seed, d.n_requests, d.horizon_s, d.min_trip_m
    vclass, fleet_file, fleet_size = d.vclass, d.fleet_file, d.fleet_size
    net = load_network(net_file, vclass=vclass, turn_aware=d.turn_aware)
    edges = np.array([net.edge_index(e) for e in vclass_edge_scc(net_file, vclass)])
    sumo_net = net.sumo_net()
    mids = np.array(
        [
            np.mean(np.asarray(sumo_net.getEdge(net.edge_ids[e]).getShape())[:, :2], axis=0)
            for e in edges
        ]
    )
    w = net.edge_length[edges].astype(float)
    p = w / w.sum()
    rng = np.random.default_rng(seed)
    times = np.sort(rng.uniform(0.0, float(horizon_s), n_requests))
    rows = []
    for i in range(n_requests):
        o = int(rng.choice(len(edges), p=p))
        for _ in range(1000):
            dst = int(rng.choice(len(edges), p=p))
            if dst != o and np.hypot(*(mids[dst] - mids[o])) >= min_trip_m:
                break
        else:
            msg = (f"{net_file}: cannot draw a destination {min_trip_m} m from edge "
                   f"{net.edge_ids[edges[o]]}")
            raise ValueError(msg)
        rows.append(
            (i, round(float(times[i]), 1), net.edge_ids[edges[o]], net.edge_ids[edges[dst]], 1)
        )
    df = pd.DataFrame(
        rows, columns=["id", "time_s", "origin_edge", "destination_edge", "passengers"]
    )
    write_request_table(df, out_file)
    if fleet_file is not None:
        starts = rng.choice(len(edges), size=int(fleet_size), p=p)
        fleet = pd.DataFrame(
            {
                "vehicle": np.arange(int(fleet_size)),
                "edge": [net.edge_ids[edges[k]] for k in starts],
            }
        )
        write_request_table(fleet, fleet_file)  # (an atomic CSV writer)
    return df


def build_sumo_scenario(
    source: str | Path,
    sumocfg: str | Path,
    requests_file: str | Path,
    *,
    demand: UniformDemand | None = None,
    force: bool = False,
    progress: bool = True,
) -> Path:
    """Link the scenario's files from ``source`` and draw its demand (cached).

    Parameters
    ----------
    source
        The data folder holding the scenario's files.
    sumocfg
        The scenario's ``.sumocfg``: every file it names becomes a link into ``source``.
    requests_file
        The request table to draw (its stamp ``<name>.build.json`` beside it).
    demand
        The demand (and fleet start edges) to draw (default ``UniformDemand()``).
    force
        Draw again even when the stamp says the table is up to date.
    progress
        Print what is done.

    Returns
    -------
    Path
        The request table.
    """
    source, sumocfg, requests_file = Path(source), Path(sumocfg), Path(requests_file)
    targets = link_scenario_files(source, sumocfg)
    net_file = next(
        (p for p in sumocfg_files(sumocfg) if p.name.endswith((".net.xml", ".net.xml.gz"))),
        None,
    )
    if net_file is None:
        msg = f"{sumocfg}: no <net-file>"
        raise ValueError(msg)
    demand = demand if demand is not None else UniformDemand()
    fleet_file = demand.fleet_file
    params: dict[str, Any] = {"demand_version": DEMAND_VERSION, **demand.params()}
    key = hash_inputs([net_file.resolve()], params)
    report = stamp_file(requests_file)
    fleet = () if fleet_file is None else (Path(fleet_file),)
    if current_stamp(report, key, requests_file, *fleet, force=force):
        say(progress, f"[sumo_scenario] {requests_file.name} is up to date")
        return requests_file
    t0 = time.perf_counter()
    df = generate_uniform_requests(net_file, requests_file, demand)
    write_json(
        report,
        {
            "inputs_hash": key,
            "params": params,
            "linked": [str(t) for t in targets],
            "requests": len(df),
            "synthetic": True,
            "build_s": round(time.perf_counter() - t0, 3),
        },
    )
    say(progress, f"[sumo_scenario] wrote {requests_file} ({len(df)} synthetic requests)")
    return requests_file
