"""Rebalancing (paper §6.1 step 4): idle vehicles to the origins of this epoch's rejections.

Vehicles idle before *and* after the assignment are matched to the distinct origins of the
real requests rejected in this epoch, at most one vehicle per origin and one origin per
vehicle, minimising the total travel time (``scipy.optimize.linear_sum_assignment`` on the
rectangular time matrix; ``min(#vehicles, #origins)`` pairs). No capacity or time-window
constraint applies; unreachable pairs are never chosen.

:func:`reposition_to_values` (an anticipation hook, beyond the paper) then moves the vehicles
still idle towards nodes where an idle vehicle is worth more.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from .epoch import Epoch


def travel_times(ep: Epoch, vehicles: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """``(len(vehicles), len(edges))`` seconds from each vehicle's position to each edge end."""
    snap = ep.snapshot.vehicles
    v_edge = np.array([snap[v].edge for v in vehicles.tolist()], dtype=np.int64)
    v_off = np.array([snap[v].offset_s for v in vehicles.tolist()], dtype=np.float64)
    v_ok = np.array([snap[v].stop_here_ok for v in vehicles.tolist()], dtype=bool)
    v_node = np.array([snap[v].next_node for v in vehicles.tolist()], dtype=np.int64)
    road = ep.arrays.road
    t = (v_off[:, None]
         + road.times[v_node[:, None], road.edge_from[edges][None, :]].astype(np.float64)
         + road.edge_time[edges][None, :])
    here = (v_edge[:, None] == edges[None, :]) & v_ok[:, None]
    return np.where(here, v_off[:, None], t)


def rebalance(ep: Epoch, idle: list[int], origins: list[int]) -> dict[int, int]:
    """``vehicle -> edge`` for the idle vehicles sent to rejected origins.

    Parameters
    ----------
    ep
        The epoch.
    idle
        Vehicles idle before and after the assignment.
    origins
        Origin edges of the rejected requests (duplicates are merged).
    """
    if not idle or not origins:
        return {}
    veh = np.array(sorted(set(idle)), dtype=np.int64)
    edges = np.array(sorted(set(origins)), dtype=np.int64)
    t = travel_times(ep, veh, edges)
    finite = np.isfinite(t)
    if not finite.any():
        return {}
    big = float(t[finite].max()) * (len(veh) + len(edges)) + 1.0
    cost = np.where(finite, t, big)
    rows, cols = linear_sum_assignment(cost)
    out = {}
    for i, j in zip(rows.tolist(), cols.tolist(), strict=True):
        if finite[i, j]:
            out[int(veh[i])] = int(edges[j])
    return out


def node_edges(ep: Epoch) -> np.ndarray:
    """One edge ending at each node (the lowest index; ``-1`` for a node nobody enters)."""
    road = ep.arrays.road
    n = ep.net.n_nodes
    out = np.full(n, -1, dtype=np.int64)
    eto = np.asarray(road.edge_to, dtype=np.int64)
    order = np.argsort(eto, kind="stable")
    first = np.unique(eto[order], return_index=True)
    out[first[0]] = order[first[1]]
    return out


def _idle_positions(ep: Epoch, idle: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """The idle vehicles (sorted ids) and the node each reaches next."""
    veh = np.array(sorted(set(idle)), dtype=np.int64)
    snap = ep.snapshot.vehicles
    return veh, np.array([snap[v].next_node for v in veh.tolist()], dtype=np.int64)


def reposition_to_values(ep: Epoch, idle: list[int], values: np.ndarray, *, o_s: float,
                         max_s: float) -> dict[int, int]:
    """``vehicle -> edge`` moving idle vehicles to nodes where they are worth more.

    Each vehicle ``v`` may go to any node ``w`` reachable within ``max_s`` seconds, at most
    one vehicle per node, maximising ``values[w] - o_s * t(v, w)`` summed over the vehicles
    (``scipy.optimize.linear_sum_assignment``); each vehicle may also stay (its own node's
    value, no cost), and does when no node does better. Deterministic: ties go to the lower
    node index.

    Parameters
    ----------
    ep
        The epoch.
    idle
        Vehicles idle after the assignment and the rebalancing.
    values
        ``(n_nodes,)`` $ worth of an idle vehicle at each node (>= 0).
    o_s
        Operator cost per second of driving ($/s).
    max_s
        Largest travel time of a move (s).
    """
    if not idle:
        return {}
    values = np.asarray(values, dtype=np.float64)
    edges_of = node_edges(ep)
    cand = np.flatnonzero((values > 0) & (edges_of >= 0))
    if len(cand) == 0:
        return {}
    veh, here = _idle_positions(ep, idle)
    t = travel_times(ep, veh, edges_of[cand])
    gain = values[cand][None, :] - o_s * t
    stay = values[here]
    ok = np.isfinite(t) & (t <= max_s) & (gain > stay[:, None] + 1e-12)
    ok &= cand[None, :] != here[:, None]
    if not ok.any():
        return {}
    # columns: candidate nodes, then one "stay" column per vehicle (only its own)
    nv = len(veh)
    big = float(np.abs(gain[np.isfinite(gain)]).max(initial=0.0) + np.abs(stay).max() + 1.0) * 4
    cost = np.full((nv, len(cand) + nv), big)
    cost[:, : len(cand)] = np.where(ok, -gain, big)
    cost[np.arange(nv), len(cand) + np.arange(nv)] = -stay
    rows, cols = linear_sum_assignment(cost)
    out = {}
    for i, j in zip(rows.tolist(), cols.tolist(), strict=True):
        if j < len(cand) and ok[i, j]:
            out[int(veh[i])] = int(edges_of[cand[j]])
    return out


def reposition_to_cover(ep: Epoch, idle: list[int], values: np.ndarray, cover, *, o_s: float,
                        max_s: float) -> dict[int, int]:
    """``vehicle -> edge`` placing idle vehicles where they cover the most uncovered worth.

    A vehicle waiting at node ``w`` covers the nodes ``u`` with ``cover[w, u] = 1`` (within
    reach); covering ``u`` is worth ``values[u]`` once. Greedy maximum coverage: at each step
    the vehicle and node (its own node, or one within ``max_s`` seconds) with the largest
    ``uncovered worth − o_s · t(v, w)`` is placed and what it covers is marked; a vehicle
    moves only when its chosen node is not the one it is at. Deterministic (ties: the lowest
    vehicle id, then the lowest node).

    Parameters
    ----------
    ep
        The epoch.
    idle
        Vehicles idle after the assignment and the rebalancing.
    values
        ``(n_nodes,)`` $ worth of covering each node (>= 0).
    cover
        ``(n_nodes, n_nodes)`` 0/1 reach matrix, a ``scipy.sparse`` CSR matrix (row: the
        vehicle's node).
    o_s
        Operator cost per second of driving ($/s).
    max_s
        Largest travel time of a move (s).
    """
    if not idle:
        return {}
    values = np.asarray(values, dtype=np.float64)
    if not (values > 0).any():
        return {}
    edges_of = node_edges(ep)
    nodes = np.flatnonzero(edges_of >= 0)
    veh, here = _idle_positions(ep, idle)
    t = travel_times(ep, veh, edges_of[nodes])  # (n_idle, n_candidate_nodes)
    move_cost = np.where(np.isfinite(t) & (t <= max_s), o_s * t, np.inf)
    pos = {int(n): j for j, n in enumerate(nodes.tolist())}
    for i, h in enumerate(here.tolist()):  # staying costs nothing
        j = pos.get(int(h))
        if j is not None:
            move_cost[i, j] = 0.0
    uncovered = values.copy()
    left = np.ones(len(veh), dtype=bool)
    out: dict[int, int] = {}
    while left.any():
        gain = np.asarray(cover @ uncovered, dtype=np.float64).ravel()[nodes]  # per node
        score = gain[None, :] - move_cost
        score[~left] = -np.inf
        best = np.unravel_index(int(np.argmax(score)), score.shape)
        i, j = int(best[0]), int(best[1])
        if not np.isfinite(score[i, j]) or score[i, j] <= 0:
            break  # nothing worth covering is left: the others stay where they are
        left[i] = False
        w = int(nodes[j])
        if w != int(here[i]):
            out[int(veh[i])] = int(edges_of[w])
        uncovered[cover[w].toarray().ravel() > 0] = 0.0
    return out
