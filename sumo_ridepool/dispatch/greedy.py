"""Greedy insertion: the baseline dispatcher and the RTV's fallback.

Each new request, in order of request time, goes to the (vehicle, pickup position,
drop-off position) that adds the least cost of SPEC Eq. 6 to that vehicle's current plan;
it is rejected if no insertion is feasible. Earlier assignments are never withdrawn.
"""

from __future__ import annotations

import time

import numpy as np

from ..costs import best_insertion, evaluate_route
from ..model import DispatchResult, Snapshot, Stop
from .base import DispatchContext


def vehicle_arrays(snapshot: Snapshot) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(edge, offset_s, stop_here_ok, next_node)`` of every vehicle as arrays."""
    vs = snapshot.vehicles
    return (
        np.fromiter((v.edge for v in vs), dtype=np.int64, count=len(vs)),
        np.fromiter((v.offset_s for v in vs), dtype=np.float64, count=len(vs)),
        np.fromiter((v.stop_here_ok for v in vs), dtype=bool, count=len(vs)),
        np.fromiter((v.next_node for v in vs), dtype=np.int64, count=len(vs)),
    )


def first_leg_times(ctx: DispatchContext, arrays, edge: int) -> np.ndarray:
    """Seconds for every vehicle to reach a stop at the end of ``edge``."""
    v_edge, v_off, v_ok, v_node = arrays
    net = ctx.net
    t = v_off + net.times[v_node, net.edge_from[edge]] + net.edge_time[edge]
    here = (v_edge == edge) & v_ok
    t[here] = v_off[here]
    return t


class GreedyInsertion:
    """Cheapest-insertion dispatcher (no reassignment, no rebalancing)."""

    name = "greedy"

    def __init__(self, ctx: DispatchContext) -> None:
        self.ctx = ctx
        unknown = set(ctx.params) - {"name"}
        if unknown:
            msg = f"dispatcher 'greedy' has no parameter(s) {sorted(unknown)}"
            raise ValueError(msg)

    def dispatch(self, snapshot: Snapshot) -> DispatchResult:
        """Insert every new request greedily."""
        t0 = time.perf_counter()
        ctx = self.ctx
        now = snapshot.time
        reqs = snapshot.requests
        arrays = vehicle_arrays(snapshot)
        plans: dict[int, tuple[Stop, ...]] = {v.id: v.stops for v in snapshot.vehicles}
        base_cost: dict[int, float] = {}
        result = DispatchResult()
        n_cand = 0
        for rid in sorted(snapshot.new, key=lambda r: (reqs[r].t_request, r)):
            r = reqs[rid]
            reach = first_leg_times(ctx, arrays, r.origin)
            cands = np.flatnonzero(now + reach <= r.latest_pickup - ctx.pickup_slack_s)
            n_cand += len(cands)
            best = None
            for vid in cands.tolist():
                v = snapshot.vehicles[vid]
                if r.passengers > v.capacity:
                    continue
                if vid not in base_cost:
                    ev = evaluate_route(ctx.net, v, plans[vid], now, reqs, snapshot.pickup_time,
                                        ctx.costs, check_windows=False)
                    base_cost[vid] = ev.cost if ev is not None else 0.0
                ins = best_insertion(ctx.net, v, plans[vid], r, now, reqs, snapshot.pickup_time,
                                     ctx.costs, pickup_slack_s=ctx.pickup_slack_s)
                if ins is None:
                    continue
                added = ins[0] - base_cost[vid]
                if best is None or added < best[0]:
                    best = (added, vid, ins[1], ins[0])
            if best is None:
                result.rejected.append(rid)
            else:
                _, vid, stops, cost = best
                plans[vid] = stops
                base_cost[vid] = cost
                result.routes[vid] = stops
        result.stats = {
            "n_new": len(snapshot.new),
            "n_candidates": n_cand,
            "n_rejected": len(result.rejected),
            "t_dispatch_s": time.perf_counter() - t0,
        }
        return result
