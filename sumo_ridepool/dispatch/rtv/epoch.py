"""One epoch's problem: the request pool, each vehicle's fixed part and the kernel arrays
(:class:`~.arrays.EpochArrays`, built here and nowhere else).

Reassignment (SPEC §2, paper §6.1)
----------------------------------
Every epoch re-decides the *pool*: the new requests, the assigned-but-not-picked-up ones
(*reassignable*) and the hook's extra requests, **except** each vehicle's *fixed next
pickup*: the first pickup of its current plan. That request stays with its vehicle.

The *fixed prefix* of a vehicle is its plan up to and including the fixed next pickup (only
on-board drop-offs can precede it). No candidate route changes it: nothing is inserted before
the fixed pickup. Everything after it is free: the remaining on-board drop-offs, the fixed
request's drop-off and the trip's stops are ordered by the route search. Vehicles without a
pickup in their plan have no prefix and all their on-board drop-offs are free.

``pi_base`` is the current plan restricted to the on-board requests and the fixed request
(the reassignable stops removed, order kept): the *empty trip*, the reference of Eq. 6.

Late base requests
    When SUMO made a vehicle late, a base drop-off may already miss its window in
    ``pi_base``. Its deadline is then relaxed to its arrival in ``pi_base`` (a new route may
    not make it later still), so ``pi_base`` stays feasible. Pool requests keep their windows
    (minus ``pickup_slack_s``); the vehicle's current plan is nevertheless always offered to
    the ILP as evaluated without windows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ...costs import CostParams
from ...model import Request, Snapshot, Stop, StopKind
from ...network import RoadNetwork
from ._jit import pure
from .arrays import BaseDropoffs, EpochArrays, FleetArrays, PoolArrays, RoadArrays
from .kernels import leg_time

_leg = pure(leg_time)

#: Relaxed deadlines get this margin (s) over the arrival they were relaxed to.
RELAX_EPS_S = 1e-6


@dataclass
class Epoch:
    """Arrays and per-vehicle data of one dispatch call (built by :func:`build_epoch`).

    Attributes
    ----------
    snapshot, net, costs, now
        The inputs (``now`` = ``snapshot.time``, s).
    requests
        Every request of the snapshot and the extras, by id.
    pool, pool_index
        Pool request ids by pool index ``q`` and back.
    prefix
        Each vehicle's fixed prefix (stops no route may change).
    base_free
        Its base drop-offs after the prefix, in plan order (``pi_base``'s free stops).
    cur_free, cur_trip
        The free stops of its current plan and that plan's pool requests (sorted ``q``).
    fixed
        Fixed next pickups: request id -> vehicle id.
    arrays
        What the kernels read (:class:`~.arrays.EpochArrays`: road, fleet, base drop-offs,
        pool, cost weights).
    base_cost, current_cost
        ``F`` ($) of each vehicle's ``pi_base`` and current plan (``inf`` if infeasible).
    pu_prefix, prefix_deps
        Pickup times in each prefix (by request id) and the departures of its stops (s).
    """

    snapshot: Snapshot
    net: RoadNetwork
    costs: CostParams
    now: float
    requests: dict[int, Request]
    pool: list[int]
    pool_index: dict[int, int]
    prefix: list[tuple[Stop, ...]]
    base_free: list[tuple[Stop, ...]]
    cur_free: list[tuple[Stop, ...]]
    cur_trip: list[tuple[int, ...]]
    fixed: dict[int, int]
    arrays: EpochArrays
    base_cost: np.ndarray
    current_cost: np.ndarray
    pu_prefix: list[dict[int, float]] = field(default_factory=list)
    prefix_deps: list[tuple[float, ...]] = field(default_factory=list)

    @property
    def n_vehicles(self) -> int:
        """Number of vehicles."""
        return len(self.snapshot.vehicles)

    @property
    def n_pool(self) -> int:
        """Number of pool requests."""
        return len(self.pool)

    def nb(self, v: int) -> int:
        """Number of base drop-offs after the prefix of vehicle ``v``."""
        ptr = self.arrays.base.ptr
        return int(ptr[v + 1] - ptr[v])

    def decode(self, v: int, trip: Sequence[int], order: Sequence[int]) -> tuple[Stop, ...]:
        """Free stops of ``order`` (free-stop numbers of the task ``(v, trip)``)."""
        base = self.base_free[v]
        nb = len(base)
        pool = self.arrays.pool
        out = []
        for c in order:
            c = int(c)
            if c < nb:
                out.append(base[c])
            else:
                j, odd = divmod(c - nb, 2)
                q = trip[j]
                rid = self.pool[q]
                if odd:
                    out.append(Stop(rid, StopKind.DROPOFF, int(pool.destination[q])))
                else:
                    out.append(Stop(rid, StopKind.PICKUP, int(pool.origin[q])))
        return tuple(out)

    def eval_free(
        self, v: int, free: Sequence[Stop], *, check_windows: bool = False
    ) -> tuple[float, float, tuple[float, ...]] | None:
        """``(F, duration, departures)`` of the plan ``prefix[v] + free`` (same arithmetic as the
        kernels; departures of the free stops only). ``None`` if infeasible."""
        fleet, base, pool = self.arrays.fleet, self.arrays.base, self.arrays.pool
        t = float(fleet.start_s[v])
        if not free:
            f = float(fleet.prefix_cost[v]) + self.costs.o_s * (
                float(fleet.empty_end_s[v]) - self.now)
            return f, float(fleet.empty_end_s[v]) - self.now, ()
        sn, se = int(fleet.start_node[v]), int(fleet.start_edge[v])
        sok = bool(fleet.stop_here_ok[v])
        load = int(fleet.load[v])
        cap = int(fleet.capacity[v])
        cost = float(fleet.prefix_cost[v])
        w_s, v_s = self.costs.w_s, self.costs.v_s
        prev = -1
        pu: dict[int, float] = {}
        deps = []
        vb = {s.request: i for i, s in enumerate(self.base_free[v])}
        lo = int(base.ptr[v])
        road = self.arrays.road
        for s in free:
            a = t + _leg(road, prev, s.edge, sn, se, sok)
            r = self.requests[s.request]
            q = self.pool_index.get(s.request)
            if s.kind == StopKind.PICKUP:
                if check_windows and q is not None and a > pool.latest_pickup_s[q]:
                    return None
                load += r.passengers
                if check_windows and load > cap:
                    return None
                dep = max(r.t_request, a)
                cost += w_s * (dep - r.t_request)
                pu[s.request] = dep
            else:
                if check_windows:
                    dead = (pool.latest_dropoff_s[q] if q is not None
                            else base.deadline_s[lo + vb[s.request]])
                    if a > dead:
                        return None
                load -= r.passengers
                p = pu.get(s.request)
                if p is None:
                    p = float(base.pickup_s[lo + vb[s.request]])
                dep = a
                cost += v_s * (a - p - r.direct_s)
            deps.append(dep)
            t = dep
            prev = s.edge
        if not t < math.inf:
            return None
        return cost + self.costs.o_s * (t - self.now), t - self.now, tuple(deps)


def _pickup_time(snapshot: Snapshot, r: Request) -> float:
    return float(snapshot.pickup_time.get(r.id, r.t_request))


def build_epoch(
    snapshot: Snapshot,
    net: RoadNetwork,
    costs: CostParams,
    *,
    pickup_slack_s: float = 0.0,
    extra: Sequence[Request] = (),
) -> Epoch:
    """Collect the pool and the vehicles' fixed parts of ``snapshot``.

    Raises
    ------
    ValueError
        If an extra request's id clashes with a snapshot request.
    """
    now = float(snapshot.time)
    requests: dict[int, Request] = dict(snapshot.requests)
    for r in extra:
        if r.id in requests:
            msg = f"extra request id {r.id} clashes with a request of the snapshot"
            raise ValueError(msg)
        requests[r.id] = r
    vehicles = snapshot.vehicles
    onboard_all: set[int] = set(snapshot.pickup_time)
    for v in vehicles:
        onboard_all.update(v.onboard)

    # fixed next pickups
    fixed: dict[int, int] = {}
    for v in vehicles:
        for s in v.stops:
            if s.kind == StopKind.PICKUP:
                fixed[s.request] = v.id
                break

    # pool: new + reassignable (sorted ids), then extras in the given order
    real: dict[int, int] = {}
    for rid in snapshot.new:
        if rid not in fixed and rid not in onboard_all:
            real[rid] = 0
    cur_vehicle: dict[int, int] = {}
    for rid, vid in snapshot.assigned.items():
        if rid not in fixed and rid not in onboard_all:
            real.setdefault(rid, 1)
            cur_vehicle[rid] = vid
    for v in vehicles:
        for s in v.stops:
            rid = s.request
            if rid not in fixed and rid not in onboard_all and rid not in real:
                real[rid] = 1  # in a plan but not listed as assigned: reassignable anyway
            if rid in real and real[rid] == 1:
                cur_vehicle[rid] = v.id
    pool = sorted(real)
    kinds = [real[r] for r in pool]
    for r in extra:
        pool.append(r.id)
        kinds.append(2)
    pool_index = {rid: q for q, rid in enumerate(pool)}
    preqs = [requests[rid] for rid in pool]
    nq = len(pool)
    q_o = np.fromiter((r.origin for r in preqs), dtype=np.int64, count=nq)
    q_d = np.fromiter((r.destination for r in preqs), dtype=np.int64, count=nq)
    q_dir = np.fromiter((r.direct_s for r in preqs), dtype=np.float64, count=nq)
    q_dmin = (net.loc_times(q_o, q_d).astype(np.float64) - q_dir) if nq else np.zeros(0)
    q_cur = np.array([cur_vehicle.get(rid, -1) for rid in pool], dtype=np.int64)

    road = RoadArrays(times=net.times, edge_from=net.edge_from.astype(np.int64),
                      edge_to=net.edge_to.astype(np.int64),
                      edge_time=net.edge_time.astype(np.float64))
    eto = road.edge_to
    w_s, v_s = costs.w_s, costs.v_s
    nv = len(vehicles)
    v_t0 = np.empty(nv)
    v_tempty = np.empty(nv)
    v_sn = np.empty(nv, dtype=np.int64)
    v_se = np.empty(nv, dtype=np.int64)
    v_sok = np.empty(nv, dtype=np.bool_)
    v_load = np.empty(nv, dtype=np.int64)
    v_cap = np.empty(nv, dtype=np.int64)
    v_cost0 = np.empty(nv)
    v_ln = np.empty(nv, dtype=np.int64)
    v_in = np.empty(nv, dtype=np.int64)
    prefixes: list[tuple[Stop, ...]] = []
    base_free: list[tuple[Stop, ...]] = []
    cur_free: list[tuple[Stop, ...]] = []
    cur_trip: list[tuple[int, ...]] = []
    pu_prefix: list[dict[int, float]] = []
    prefix_deps: list[tuple[float, ...]] = []
    vb_ptr = [0]
    vb_edge: list[int] = []
    vb_pax: list[int] = []
    vb_pu: list[float] = []
    vb_dir: list[float] = []
    vb_ld: list[float] = []
    for i, v in enumerate(vehicles):
        if v.id != i:
            msg = f"snapshot.vehicles[{i}] has id {v.id}: vehicles must be indexed by id"
            raise ValueError(msg)
        stops = v.stops
        k = next((j for j, s in enumerate(stops) if s.kind == StopKind.PICKUP), -1)
        prefix = stops[: k + 1] if k >= 0 else ()
        rest = stops[k + 1 :] if k >= 0 else stops
        fixed_rid = stops[k].request if k >= 0 else None
        base_ids = set(v.onboard) | ({fixed_rid} if fixed_rid is not None else set())
        free = [s for s in rest if s.request in base_ids]
        in_plan = {s.request for s in stops}
        for rid in sorted(v.onboard):
            if rid not in in_plan:  # defensive: an on-board drop-off missing from the plan
                r = requests[rid]
                free.append(Stop(rid, StopKind.DROPOFF, r.destination))
        # walk the prefix
        t = now + float(v.offset_s)
        prev = -1
        load = int(v.load)
        cost = sum(w_s * (_pickup_time(snapshot, requests[rid]) - requests[rid].t_request)
                   for rid in sorted(v.onboard))
        lastfull = -2  # -2: never full in the prefix
        pu_fix: dict[int, float] = {}
        pdeps: list[float] = []
        for j, s in enumerate(prefix):
            a = t + _leg(road, prev, s.edge, int(v.next_node), int(v.edge), bool(v.stop_here_ok))
            r = requests[s.request]
            if s.kind == StopKind.PICKUP:
                dep = max(r.t_request, a)
                cost += w_s * (dep - r.t_request)
                load += r.passengers
                pu_fix[s.request] = dep
            else:
                dep = a
                cost += v_s * (a - _pickup_time(snapshot, r) - r.direct_s)
                load -= r.passengers
            if load >= v.capacity:
                lastfull = j
            pdeps.append(dep)
            t = dep
            prev = s.edge
        if prefix:
            v_t0[i] = t
            v_tempty[i] = t
            v_sn[i] = eto[prev]
            v_se[i] = prev
            v_sok[i] = True
            v_ln[i] = eto[prev]
            if lastfull == -2:
                v_in[i] = eto[prefix[0].edge]
            elif lastfull < len(prefix) - 1:
                v_in[i] = eto[prefix[lastfull + 1].edge]
            else:
                v_in[i] = -1
        else:
            v_t0[i] = now + float(v.offset_s)
            v_tempty[i] = now
            v_sn[i] = v.next_node
            v_se[i] = v.edge
            v_sok[i] = bool(v.stop_here_ok)
            v_ln[i] = v.next_node
            v_in[i] = -1
        v_load[i] = load
        v_cap[i] = v.capacity
        v_cost0[i] = cost
        prefixes.append(tuple(prefix))
        base_free.append(tuple(free))
        pu_prefix.append(pu_fix)
        prefix_deps.append(tuple(pdeps))
        cur_free.append(tuple(rest) + tuple(f for f in free if f.request not in in_plan))
        cur_trip.append(tuple(sorted({pool_index[s.request] for s in rest
                                      if s.request in pool_index})))
        for s in free:
            r = requests[s.request]
            vb_edge.append(s.edge)
            vb_pax.append(r.passengers)
            vb_pu.append(pu_fix[s.request] if s.request in pu_fix
                         else _pickup_time(snapshot, r))
            vb_dir.append(r.direct_s)
            vb_ld.append(r.latest_dropoff - pickup_slack_s)
        vb_ptr.append(len(vb_edge))

    fleet = FleetArrays(start_s=v_t0, empty_end_s=v_tempty, start_node=v_sn, start_edge=v_se,
                        stop_here_ok=v_sok, load=v_load, capacity=v_cap, prefix_cost=v_cost0,
                        last_node=v_ln, idle_node=v_in)
    base = BaseDropoffs(ptr=np.array(vb_ptr, dtype=np.int64),
                        edge=np.array(vb_edge, dtype=np.int64),
                        passengers=np.array(vb_pax, dtype=np.int64),
                        pickup_s=np.array(vb_pu, dtype=np.float64),
                        direct_s=np.array(vb_dir, dtype=np.float64),
                        deadline_s=np.array(vb_ld, dtype=np.float64))
    pool_arrays = PoolArrays(
        origin=q_o, destination=q_d,
        passengers=np.fromiter((r.passengers for r in preqs), dtype=np.int64, count=nq),
        request_s=np.fromiter((r.t_request for r in preqs), dtype=np.float64, count=nq),
        direct_s=q_dir,
        latest_pickup_s=np.fromiter((r.latest_pickup - pickup_slack_s for r in preqs),
                                    dtype=np.float64, count=nq),
        latest_dropoff_s=np.fromiter((r.latest_dropoff - pickup_slack_s for r in preqs),
                                     dtype=np.float64, count=nq),
        min_detour_s=q_dmin,
        penalty=np.fromiter((r.penalty for r in preqs), dtype=np.float64, count=nq),
        artificial=np.fromiter((r.artificial for r in preqs), dtype=np.bool_, count=nq),
        current_vehicle=q_cur, kind=np.array(kinds, dtype=np.int64),
    )
    arrays = EpochArrays(road=road, fleet=fleet, base=base, pool=pool_arrays, now_s=now,
                         wait_cost=float(w_s), detour_cost=float(v_s),
                         operator_cost=float(costs.o_s))
    ep = Epoch(
        snapshot=snapshot, net=net, costs=costs, now=now, requests=requests, pool=pool,
        pool_index=pool_index, prefix=prefixes, base_free=base_free, cur_free=cur_free,
        cur_trip=cur_trip, fixed=fixed, arrays=arrays, base_cost=np.zeros(nv),
        current_cost=np.zeros(nv), pu_prefix=pu_prefix, prefix_deps=prefix_deps,
    )
    # F of pi_base and of the current plan (no windows); relax late base deadlines
    for i in range(nv):
        fb = ep.eval_free(i, ep.base_free[i])
        ep.base_cost[i] = fb[0]
        lo = int(base.ptr[i])
        for j, dep in enumerate(fb[2]):
            if dep > base.deadline_s[lo + j]:
                base.deadline_s[lo + j] = dep + RELAX_EPS_S
        fc = ep.eval_free(i, ep.cur_free[i])
        ep.current_cost[i] = fc[0] if fc is not None else math.inf
    return ep
