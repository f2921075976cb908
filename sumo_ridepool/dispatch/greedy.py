"""Greedy insertion: the baseline dispatcher and the RTV's fallback.

Each new request, in order of request time, goes to the (vehicle, pickup position,
drop-off position) that adds the least cost of SPEC Eq. 6 to that vehicle's current plan;
it is rejected if no insertion is feasible. Earlier assignments are never withdrawn.

Scaling (the result is the one of trying every vehicle and every position):

- candidate vehicles come from a KD-tree over the vehicles' next nodes: only vehicles within
  ``v_max · (latest pickup − now − tt(origin edge))`` metres of the origin (``v_max`` the
  network's fastest edge) can reach it in time; their exact reach times are then checked;
- a pickup position is tried only if the vehicle reaches the pickup there in time with a
  free seat (the arrival at the pickup is the same sum :func:`~..costs.evaluate_route`
  makes), and a drop-off only before the first later stop where the seat would be missing;
- candidates are tried by increasing reach time and the search stops once the waiting cost
  of reaching the pickup alone exceeds the best added cost found (ties go to the lower
  vehicle id, as in the plain loop).

``benchmarks/bench_greedy_scale.py`` measures the rate on a 200,000-row table.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..costs import evaluate_route, first_leg, vehicle_arrays
from ..model import DispatchResult, Request, Snapshot, Stop, StopKind, VehicleState
from .base import DispatchContext

#: Float tolerance ($) of the lower-bound stop (travel times are float32 sums).
_EPS_COST = 1e-6


def first_leg_times(ctx: DispatchContext, arrays, edge: int) -> np.ndarray:
    """Seconds for every vehicle to reach a stop at the end of ``edge``."""
    v_edge, v_off, v_ok, v_node = arrays
    net = ctx.net
    t = v_off + net.times[v_node, net.edge_from[edge]] + net.edge_time[edge]
    here = (v_edge == edge) & v_ok
    t[here] = v_off[here]
    return t


def _max_speed(ctx: DispatchContext) -> float:
    """Fastest straight-line speed (m/s) any edge allows: node distance / edge time."""
    net = ctx.net
    d = np.linalg.norm(net.node_xy[net.edge_from] - net.node_xy[net.edge_to], axis=1)
    speed = np.maximum(d, net.edge_length) / np.maximum(net.edge_time, 1e-6)
    return float(speed.max()) * 1.01 + 1e-3 if len(speed) else math.inf


#: Rounding margin (s) of the slack prune: a position is skipped only when it is late by more.
_EPS_TIME = 1e-3


def _first_late(slack_k: list[float]) -> int:
    """Index of the first stop already late by more than the margin, else ``n``."""
    for k, sl in enumerate(slack_k):
        if sl < -_EPS_TIME:
            return k
    return len(slack_k)


def _suffix_min(slack_k: list[float]) -> list[float]:
    """``min(slack_k[i:])`` for every ``i`` (``inf`` past the end)."""
    out = [math.inf] * (len(slack_k) + 1)
    for k in range(len(slack_k) - 1, -1, -1):
        out[k] = min(slack_k[k], out[k + 1])
    return out


def _delay_lb(net, stops, i: int, o: int, t_pickup: float, t_stop: float) -> float:
    """Delay of existing stop ``i`` when the pickup at ``o`` is inserted just before it.

    Every later stop is delayed at least as much (shortest paths obey the triangle
    inequality and vehicles never wait), and a drop-off inserted anywhere adds to it.
    """
    e = stops[i].edge
    leg = 0.0 if e == o else float(net.times[net.edge_to[o], net.edge_from[e]] + net.edge_time[e])
    return t_pickup + leg - t_stop


@dataclass(frozen=True)
class PlanProfile:
    """What every insertion into one plan shares (computed once per plan and epoch).

    Attributes
    ----------
    arrivals
        Arrival at each stop of the plan (the prefix sums of :func:`evaluate_route`).
    loads
        Load before each stop (``loads[n]``: after the last).
    suffix_slack
        ``min`` over the stops from ``i`` on of deadline − arrival (``inf`` past the end).
    late
        Whether a stop is late already (by more than the rounding margin): no insertion is
        feasible then, since every route keeps that stop at least as late.
    """

    arrivals: tuple[float, ...]
    loads: tuple[int, ...]
    suffix_slack: tuple[float, ...]
    late: bool


def plan_profile(net, v: VehicleState, stops: tuple[Stop, ...], now: float, reqs,
                 slack: float) -> PlanProfile:
    """The :class:`PlanProfile` of ``stops`` for vehicle ``v`` at ``now``."""
    times, efrom, eto, etime = net.times, net.edge_from, net.edge_to, net.edge_time
    t, load, prev = now, v.load, -1
    arr: list[float] = []
    loads = [load]
    slack_k: list[float] = []
    for st in stops:
        e = st.edge
        if prev < 0:
            t += first_leg(net, v, e)
        elif e != prev:
            t += float(times[eto[prev], efrom[e]] + etime[e])
        prev = e
        sr = reqs[st.request]
        is_pu = st.kind == StopKind.PICKUP
        load += sr.passengers if is_pu else -sr.passengers
        loads.append(load)
        arr.append(t)
        slack_k.append((sr.latest_pickup if is_pu else sr.latest_dropoff) - slack - t)
    late = _first_late(slack_k) < len(stops)
    return PlanProfile(tuple(arr), tuple(loads), tuple(_suffix_min(slack_k)), late)


def cheapest_insertion(ctx: DispatchContext, v: VehicleState, stops: tuple[Stop, ...],
                       r: Request, now: float, reqs, pickup_time,
                       profile: PlanProfile | None = None) -> tuple | None:
    """Cheapest feasible insertion of ``r`` into ``stops`` (as :func:`~..costs.best_insertion`).

    Positions where the pickup is late or has no free seat, or where the pickup alone
    delays a later stop past its window (the plan's slack, :class:`PlanProfile`), are
    skipped without evaluating the route; every route tried is evaluated by
    :func:`evaluate_route`, in the same order, so the decision is the exhaustive one.
    """
    net, slack = ctx.net, ctx.pickup_slack_s
    times, efrom, eto, etime = net.times, net.edge_from, net.edge_to, net.edge_time
    if profile is None:
        profile = plan_profile(net, v, stops, now, reqs, slack)
    if profile.late:
        return None  # a stop of the plan is late already: every route with it is refused
    n = len(stops)
    o = r.origin
    late = r.latest_pickup - slack
    arr, loads, suffix = profile.arrivals, profile.loads, profile.suffix_slack
    pu_arr = [now + first_leg(net, v, o)]  # arrival at the pickup inserted before stop i
    for k in range(n):
        prev = stops[k].edge
        pu_arr.append(arr[k] if o == prev else
                      arr[k] + float(times[eto[prev], efrom[o]] + etime[o]))
    cap = v.capacity - r.passengers
    pickup = Stop(r.id, StopKind.PICKUP, o)
    dropoff = Stop(r.id, StopKind.DROPOFF, r.destination)
    base = list(stops)
    best = None
    for i in range(n + 1):
        if not pu_arr[i] <= late or loads[i] > cap:
            continue
        if pu_arr[i] + r.direct_s > r.latest_dropoff - slack + 1e-3:
            continue
        if i < n and _delay_lb(net, stops, i, o, pu_arr[i], arr[i]) > suffix[i] + _EPS_TIME:
            continue  # the pickup alone makes a later stop late (every drop-off adds to it)
        with_pu = [*base[:i], pickup, *base[i:]]
        # the drop-off must come before the first later stop that would lack the seat
        last = n + 1
        for m in range(i, n):
            if loads[m + 1] > cap:
                last = m + 1
                break
        for j in range(i + 1, last + 1):
            cand = [*with_pu[:j], dropoff, *with_pu[j:]]
            ev = evaluate_route(net, v, cand, now, reqs, pickup_time, ctx.costs,
                                pickup_slack_s=slack)
            if ev is not None and (best is None or ev.cost < best[0]):
                best = (ev.cost, tuple(cand), ev)
    return best


class GreedyInsertion:
    """Cheapest-insertion dispatcher (no reassignment, no rebalancing)."""

    name = "greedy"

    def __init__(self, ctx: DispatchContext) -> None:
        self.ctx = ctx
        unknown = set(ctx.params) - {"name"}
        if unknown:
            msg = f"dispatcher 'greedy' has no parameter(s) {sorted(unknown)}"
            raise ValueError(msg)
        self.v_max = _max_speed(ctx)

    def dispatch(self, snapshot: Snapshot) -> DispatchResult:
        """Insert every new request greedily."""
        t0 = time.perf_counter()
        ctx = self.ctx
        net = ctx.net
        now = snapshot.time
        reqs = snapshot.requests
        arrays = vehicle_arrays(snapshot)
        v_edge, v_off, v_ok, v_node = arrays
        plans: dict[int, tuple[Stop, ...]] = {v.id: v.stops for v in snapshot.vehicles}
        base_cost: dict[int, float] = {}
        result = DispatchResult()
        n_cand = n_tried = 0
        profiles: dict[int, PlanProfile] = {}
        tree = cKDTree(net.node_xy[v_node]) if len(v_node) else None
        w_s = ctx.costs.w_s
        for rid in sorted(snapshot.new, key=lambda r: (reqs[r].t_request, r)):
            r = reqs[rid]
            late = r.latest_pickup - ctx.pickup_slack_s
            budget = late - now - float(net.edge_time[r.origin])
            near = np.flatnonzero((v_edge == r.origin) & v_ok)
            if tree is not None and budget >= 0:
                xy = net.node_xy[net.edge_from[r.origin]]
                ball = tree.query_ball_point(xy, r=self.v_max * budget + 1.0)
                near = np.union1d(near, np.asarray(ball, dtype=np.int64))
            reach = np.zeros(0)
            if len(near):
                reach = v_off[near] + net.times[v_node[near], net.edge_from[r.origin]] \
                    + net.edge_time[r.origin]
                here = (v_edge[near] == r.origin) & v_ok[near]
                reach[here] = v_off[near][here]
                ok = now + reach <= late
                near, reach = near[ok], reach[ok]
            n_cand += len(near)
            order = np.lexsort((near, reach))
            best = None
            for k in order.tolist():
                vid = int(near[k])
                v = snapshot.vehicles[vid]
                if r.passengers > v.capacity:
                    continue
                # the new request waits at least until the vehicle reaches its pickup
                bound = w_s * (now + float(reach[k]) - r.t_request)
                if best is not None and bound > best[0] + _EPS_COST:
                    break
                if vid not in base_cost:
                    ev = evaluate_route(net, v, plans[vid], now, reqs, snapshot.pickup_time,
                                        ctx.costs, check_windows=False)
                    base_cost[vid] = ev.cost if ev is not None else 0.0
                prof = profiles.get(vid)
                if prof is None:
                    prof = profiles[vid] = plan_profile(net, v, plans[vid], now, reqs,
                                                        ctx.pickup_slack_s)
                if prof.late:
                    continue
                n_tried += 1
                ins = cheapest_insertion(ctx, v, plans[vid], r, now, reqs, snapshot.pickup_time,
                                         prof)
                if ins is None:
                    continue
                added = ins[0] - base_cost[vid]
                if best is None or added < best[0] or (added == best[0] and vid < best[1]):
                    best = (added, vid, ins[1], ins[0])
            if best is None:
                result.rejected.append(rid)
                # the RTV's names (dispatch/rtv/reasons.py) for the two ways greedy rejects
                result.reasons[rid] = ("no_feasible_vehicle" if len(near)
                                       else "no_vehicle_in_reach")
            else:
                _, vid, stops, cost = best
                plans[vid] = stops
                profiles.pop(vid, None)  # the plan changed
                base_cost[vid] = cost
                result.routes[vid] = stops
        result.stats = {
            "n_new": len(snapshot.new),
            "n_candidates": n_cand,
            "n_insertions_tried": n_tried,
            "n_rejected": len(result.rejected),
            "t_dispatch_s": time.perf_counter() - t0,
        }
        return result
