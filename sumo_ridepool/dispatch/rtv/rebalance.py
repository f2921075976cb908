"""Rebalancing (paper §6.1 step 4): idle vehicles to the origins of this epoch's rejections.

Vehicles idle before *and* after the assignment are matched to the distinct origins of the
real requests rejected in this epoch, at most one vehicle per origin and one origin per
vehicle, minimising the total travel time (``scipy.optimize.linear_sum_assignment`` on the
rectangular time matrix; ``min(#vehicles, #origins)`` pairs). No capacity or time-window
constraint applies; unreachable pairs are never chosen.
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
    for i, j in zip(rows.tolist(), cols.tolist()):
        if finite[i, j]:
            out[int(veh[i])] = int(edges[j])
    return out
