"""Per-zone and per-node quantities of a run (SPEC §6) and drawing them on the network.

Definitions
-----------
- A location (an edge) belongs to the node ``net.edge_to[edge]`` and that node's zone.
- *Vehicles per zone at the end*: positions at the last recorded epoch at or before the
  horizon (``positions.parquet`` holds every 5th epoch), as the paper's "after sixty minutes".
- *Rejection rate per origin zone*: rejected / requests with their origin in the zone.
- *Mismatch* (paper §6.4.2): ``M_z = |v_z - r_z|`` with ``v_z`` the share of the vehicles in
  ``z`` at that time and ``r_z`` the share of the current requests departing from ``z``, the
  current requests being those that emerged in the window ``(T - w, T]`` (``w`` defaults to
  10 epochs).
- *Per node* (``Img:PaperWalking``): rejection rate, mean wait and mean delay of the trips
  departing at each node (wait and delay over served requests).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd


def edge_nodes(net: Any, edges: pd.Series) -> np.ndarray:
    """Node of every edge id (``-1`` for ids not in the network)."""
    idx = np.array(
        [net.edge_index(str(e)) if net.has_edge(str(e)) else -1 for e in edges], dtype=np.int64
    )
    out = np.full(len(idx), -1, dtype=np.int64)
    ok = idx >= 0
    out[ok] = net.edge_to[idx[ok]]
    return out


def snapshot(positions: pd.DataFrame, t: float) -> tuple[float, pd.DataFrame]:
    """Positions at the last recorded time ``<= t`` (or the first one if none): ``(time, rows)``."""
    if positions.empty:
        msg = "positions.parquet is empty"
        raise ValueError(msg)
    times = np.sort(positions["time_s"].unique())
    before = times[times <= t + 1e-9]
    when = float(before[-1]) if len(before) else float(times[0])
    return when, positions[positions["time_s"] == when]


def vehicle_shares(
    net: Any, zones: Any, positions: pd.DataFrame, t: float
) -> tuple[float, np.ndarray]:
    """``(time, counts per zone)`` of the vehicles at the snapshot nearest before ``t``."""
    when, rows = snapshot(positions, t)
    nodes = edge_nodes(net, rows["edge"])
    nodes = nodes[nodes >= 0]
    return when, zones.zone_counts(nodes)


def zone_rejection_rate(net: Any, zones: Any, requests: pd.DataFrame) -> np.ndarray:
    """Rejection rate per origin zone (``nan`` where no request departs)."""
    nodes = edge_nodes(net, requests["origin_edge"])
    ok = nodes >= 0
    z = zones.node_zone[nodes[ok]]
    rej = (requests["status"].to_numpy()[ok] == "rejected").astype(float)
    n = np.bincount(z, minlength=zones.n_zones).astype(float)
    r = np.bincount(z, weights=rej, minlength=zones.n_zones)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, r / np.maximum(n, 1), np.nan)


def mismatch(
    net: Any, zones: Any, positions: pd.DataFrame, requests: pd.DataFrame, t: float, window_s: float
) -> tuple[float, np.ndarray]:
    """``(time, M_z)`` per zone at the snapshot nearest before ``t`` (see module docstring)."""
    when, veh = vehicle_shares(net, zones, positions, t)
    v = veh / veh.sum() if veh.sum() > 0 else veh
    cur = requests[(requests["time_s"] > when - window_s) & (requests["time_s"] <= when)]
    nodes = edge_nodes(net, cur["origin_edge"])
    req = zones.zone_counts(nodes[nodes >= 0])
    r = req / req.sum() if req.sum() > 0 else req
    return when, np.abs(v - r)


def node_metrics(net: Any, requests: pd.DataFrame) -> pd.DataFrame:
    """Per origin node: ``node, requests, rejection_rate, mean_wait_s, mean_delay_s``."""
    nodes = edge_nodes(net, requests["origin_edge"])
    df = pd.DataFrame(
        {
            "node": nodes,
            "rejected": (requests["status"] == "rejected").to_numpy(float),
            "served": (requests["status"] == "served").to_numpy(),
            "wait": requests["wait_s"].to_numpy(float),
            "delay": requests["delay_s"].to_numpy(float),
        }
    )
    df = df[df["node"] >= 0]
    g = df.groupby("node")
    out = pd.DataFrame({"requests": g.size(), "rejection_rate": g["rejected"].mean()})
    served = df[df["served"]].groupby("node")
    out["mean_wait_s"] = served["wait"].mean()
    out["mean_delay_s"] = served["delay"].mean()
    return out.reset_index()


# ---------------------------------------------------------------------- drawing
def draw_network(ax: Any, net: Any, color: str = "0.8", lw: float = 0.5) -> None:
    """Edges as straight lines between their nodes."""
    from matplotlib.collections import LineCollection

    xy = np.asarray(net.node_xy)
    segs = np.stack([xy[net.edge_from], xy[net.edge_to]], axis=1)
    ax.add_collection(LineCollection(segs, colors=color, linewidths=lw, zorder=1))  # type: ignore[arg-type]
    ax.set_aspect("equal")
    pad = 0.03 * max(np.ptp(xy[:, 0]), np.ptp(xy[:, 1]), 1.0)
    ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
    ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)
    ax.set_xticks([])
    ax.set_yticks([])


def dot_size(net: Any) -> float:
    """Marker size for one dot per node, smaller on bigger networks."""
    return float(np.clip(6000.0 / max(net.n_nodes, 1), 4.0, 80.0))


def draw_zone_values(
    ax: Any, net: Any, zones: Any, values: np.ndarray, *, cmap: str, vmin: float, vmax: float
) -> Any:
    """Colour every node by its zone's value (``nan`` zones are not drawn); return the mappable."""
    draw_network(ax, net)
    per_node = zones.spread(values)
    ok = np.isfinite(per_node)
    xy = np.asarray(net.node_xy)
    return ax.scatter(
        xy[ok, 0],
        xy[ok, 1],
        c=per_node[ok],
        cmap=cmap,
        vmin=vmin,
        vmax=vmax,
        s=dot_size(net),
        linewidths=0,
        zorder=2,
    )


def draw_node_values(
    ax: Any,
    net: Any,
    nodes: np.ndarray,
    values: np.ndarray,
    *,
    cmap: str,
    vmin: float | None = None,
    vmax: float | None = None,
    sizes: np.ndarray | None = None,
) -> Any:
    """Coloured dots at the given nodes; return the mappable."""
    draw_network(ax, net)
    xy = np.asarray(net.node_xy)[np.asarray(nodes, dtype=np.int64)]
    ok = np.isfinite(values)
    s = dot_size(net) * 1.5 if sizes is None else sizes[ok]
    return ax.scatter(
        xy[ok, 0],
        xy[ok, 1],
        c=np.asarray(values)[ok],
        cmap=cmap,
        vmin=vmin,
        vmax=vmax,
        s=s,
        linewidths=0,
        zorder=2,
    )
