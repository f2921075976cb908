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
from ...model import Request, Snapshot, Stop, StopKind, VehicleState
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

    def decode(self, v: int, trip: Sequence[int],
               order: Sequence[int] | np.ndarray) -> tuple[Stop, ...]:
        """Free stops of ``order`` (free-stop numbers of the task ``(v, trip)``)."""
        base = self.base_free[v]
        nb = len(base)
        pool = self.arrays.pool
        out = []
        for col in order:
            c = int(col)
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


def _all_requests(snapshot: Snapshot, extra: Sequence[Request]) -> dict[int, Request]:
    """The snapshot's requests and the extras, by id (an extra may not reuse an id)."""
    requests: dict[int, Request] = dict(snapshot.requests)
    for r in extra:
        if r.id in requests:
            msg = f"extra request id {r.id} clashes with a request of the snapshot"
            raise ValueError(msg)
        requests[r.id] = r
    return requests


@dataclass
class _Pool:
    """Stage 1 of :func:`build_epoch`: who is in the pool (see the module docstring)."""

    fixed: dict[int, int]
    pool: list[int]
    kinds: list[int]
    cur_vehicle: dict[int, int]


def _collect_pool(snapshot: Snapshot, extra: Sequence[Request]) -> _Pool:
    """Fixed next pickups; the pool: new + reassignable (sorted ids), then the extras."""
    vehicles = snapshot.vehicles
    onboard_all: set[int] = set(snapshot.pickup_time)
    for v in vehicles:
        onboard_all.update(v.onboard)
    fixed: dict[int, int] = {}
    for v in vehicles:
        for s in v.stops:
            if s.kind == StopKind.PICKUP:
                fixed[s.request] = v.id
                break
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
    return _Pool(fixed=fixed, pool=pool, kinds=kinds, cur_vehicle=cur_vehicle)


def _pool_arrays(net: RoadNetwork, preqs: list[Request], pl: _Pool,
                 pickup_slack_s: float) -> PoolArrays:
    """Stage 2: the pool requests as kernel arrays (windows minus ``pickup_slack_s``)."""
    nq = len(preqs)
    q_o = np.fromiter((r.origin for r in preqs), dtype=np.int64, count=nq)
    q_d = np.fromiter((r.destination for r in preqs), dtype=np.int64, count=nq)
    q_dir = np.fromiter((r.direct_s for r in preqs), dtype=np.float64, count=nq)
    q_dmin = (net.loc_times(q_o, q_d).astype(np.float64) - q_dir) if nq else np.zeros(0)
    q_cur = np.array([pl.cur_vehicle.get(rid, -1) for rid in pl.pool], dtype=np.int64)
    return PoolArrays(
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
        current_vehicle=q_cur, kind=np.array(pl.kinds, dtype=np.int64),
    )


@dataclass
class _PrefixWalk:
    """The fixed prefix of one vehicle walked from its position (stage 3)."""

    t: float
    prev: int
    load: int
    cost: float
    lastfull: int  # -2: never full in the prefix
    pu_fix: dict[int, float]
    deps: list[float]


def _walk_prefix(snapshot: Snapshot, requests: dict[int, Request], road: RoadArrays,
                 costs: CostParams, v: VehicleState, prefix: Sequence[Stop]) -> _PrefixWalk:
    """Times, load and cost along the fixed prefix of vehicle ``v``."""
    w_s, v_s = costs.w_s, costs.v_s
    now = float(snapshot.time)
    t = now + float(v.offset_s)
    prev = -1
    load = int(v.load)
    cost = sum(w_s * (_pickup_time(snapshot, requests[rid]) - requests[rid].t_request)
               for rid in sorted(v.onboard))
    lastfull = -2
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
    return _PrefixWalk(t=t, prev=prev, load=load, cost=cost, lastfull=lastfull, pu_fix=pu_fix,
                       deps=pdeps)


class _FleetBuilder:
    """Stage 3 of :func:`build_epoch`: every vehicle's fixed part, one vehicle at a time."""

    def __init__(self, snapshot: Snapshot, requests: dict[int, Request], road: RoadArrays,
                 costs: CostParams, *, pool_index: dict[int, int],
                 pickup_slack_s: float) -> None:
        self.snapshot, self.requests, self.road, self.costs = snapshot, requests, road, costs
        self.pool_index, self.pickup_slack_s = pool_index, pickup_slack_s
        nv = len(snapshot.vehicles)
        self.v_t0 = np.empty(nv)
        self.v_tempty = np.empty(nv)
        self.v_sn = np.empty(nv, dtype=np.int64)
        self.v_se = np.empty(nv, dtype=np.int64)
        self.v_sok = np.empty(nv, dtype=np.bool_)
        self.v_load = np.empty(nv, dtype=np.int64)
        self.v_cap = np.empty(nv, dtype=np.int64)
        self.v_cost0 = np.empty(nv)
        self.v_ln = np.empty(nv, dtype=np.int64)
        self.v_in = np.empty(nv, dtype=np.int64)
        self.prefixes: list[tuple[Stop, ...]] = []
        self.base_free: list[tuple[Stop, ...]] = []
        self.cur_free: list[tuple[Stop, ...]] = []
        self.cur_trip: list[tuple[int, ...]] = []
        self.pu_prefix: list[dict[int, float]] = []
        self.prefix_deps: list[tuple[float, ...]] = []
        self.vb_ptr = [0]
        self.vb_edge: list[int] = []
        self.vb_pax: list[int] = []
        self.vb_pu: list[float] = []
        self.vb_dir: list[float] = []
        self.vb_ld: list[float] = []

    def add(self, i: int, v: VehicleState) -> None:
        """Split vehicle ``i``'s plan into prefix / free stops and record its arrays."""
        if v.id != i:
            msg = f"snapshot.vehicles[{i}] has id {v.id}: vehicles must be indexed by id"
            raise ValueError(msg)
        if not v.stops and not v.onboard:
            self._add_empty(i, v)
        else:
            self._add_walk(i, v)

    def _add_walk(self, i: int, v: VehicleState) -> None:
        """:meth:`add` of any vehicle: its prefix walked stop by stop."""
        requests = self.requests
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
        w = _walk_prefix(self.snapshot, requests, self.road, self.costs, v, prefix)
        self._start(i, v, prefix, w)
        self.v_load[i] = w.load
        self.v_cap[i] = v.capacity
        self.v_cost0[i] = w.cost
        self.prefixes.append(tuple(prefix))
        self.base_free.append(tuple(free))
        self.pu_prefix.append(w.pu_fix)
        self.prefix_deps.append(tuple(w.deps))
        self.cur_free.append(tuple(rest) + tuple(f for f in free if f.request not in in_plan))
        self.cur_trip.append(tuple(sorted({self.pool_index[s.request] for s in rest
                                           if s.request in self.pool_index})))
        for s in free:
            r = requests[s.request]
            self.vb_edge.append(s.edge)
            self.vb_pax.append(r.passengers)
            self.vb_pu.append(w.pu_fix[s.request] if s.request in w.pu_fix
                              else _pickup_time(self.snapshot, r))
            self.vb_dir.append(r.direct_s)
            self.vb_ld.append(r.latest_dropoff - self.pickup_slack_s)
        self.vb_ptr.append(len(self.vb_edge))

    def _add_empty(self, i: int, v: VehicleState) -> None:
        """:meth:`add` of a vehicle with no plan and no one on board (most of an idle fleet):
        the same records without the walk (no prefix, no free stop, cost 0)."""
        self._start_here(i, v)
        self.v_load[i] = int(v.load)
        self.v_cap[i] = v.capacity
        self.v_cost0[i] = 0.0
        self.prefixes.append(())
        self.base_free.append(())
        self.pu_prefix.append({})
        self.prefix_deps.append(())
        self.cur_free.append(())
        self.cur_trip.append(())
        self.vb_ptr.append(len(self.vb_edge))

    def _start(self, i: int, v: VehicleState, prefix: Sequence[Stop], w: _PrefixWalk) -> None:
        """Where and when vehicle ``i``'s free part starts; its last and idle nodes."""
        eto = self.road.edge_to
        if prefix:
            self.v_t0[i] = w.t
            self.v_tempty[i] = w.t
            self.v_sn[i] = eto[w.prev]
            self.v_se[i] = w.prev
            self.v_sok[i] = True
            self.v_ln[i] = eto[w.prev]
            if w.lastfull == -2:
                self.v_in[i] = eto[prefix[0].edge]
            elif w.lastfull < len(prefix) - 1:
                self.v_in[i] = eto[prefix[w.lastfull + 1].edge]
            else:
                self.v_in[i] = -1
        else:
            self._start_here(i, v)

    def _start_here(self, i: int, v: VehicleState) -> None:
        """:meth:`_start` of a vehicle without a prefix: its free part starts where it is."""
        now = float(self.snapshot.time)
        self.v_t0[i] = now + float(v.offset_s)
        self.v_tempty[i] = now
        self.v_sn[i] = v.next_node
        self.v_se[i] = v.edge
        self.v_sok[i] = bool(v.stop_here_ok)
        self.v_ln[i] = v.next_node
        self.v_in[i] = -1

    def fleet(self) -> FleetArrays:
        return FleetArrays(start_s=self.v_t0, empty_end_s=self.v_tempty, start_node=self.v_sn,
                           start_edge=self.v_se, stop_here_ok=self.v_sok, load=self.v_load,
                           capacity=self.v_cap, prefix_cost=self.v_cost0, last_node=self.v_ln,
                           idle_node=self.v_in)

    def base(self) -> BaseDropoffs:
        return BaseDropoffs(ptr=np.array(self.vb_ptr, dtype=np.int64),
                            edge=np.array(self.vb_edge, dtype=np.int64),
                            passengers=np.array(self.vb_pax, dtype=np.int64),
                            pickup_s=np.array(self.vb_pu, dtype=np.float64),
                            direct_s=np.array(self.vb_dir, dtype=np.float64),
                            deadline_s=np.array(self.vb_ld, dtype=np.float64))


def _base_and_current_costs(ep: Epoch) -> None:
    """Stage 4: F of pi_base and of the current plan (no windows); relax late base deadlines."""
    base = ep.arrays.base
    for i in range(len(ep.snapshot.vehicles)):
        fb = ep.eval_free(i, ep.base_free[i])
        assert fb is not None  # without windows every plan evaluates
        ep.base_cost[i] = fb[0]
        lo = int(base.ptr[i])
        for j, dep in enumerate(fb[2]):
            if dep > base.deadline_s[lo + j]:
                base.deadline_s[lo + j] = dep + RELAX_EPS_S
        if not ep.cur_free[i] and not ep.base_free[i]:  # the same (empty) plan
            ep.current_cost[i] = fb[0]
            continue
        fc = ep.eval_free(i, ep.cur_free[i])
        ep.current_cost[i] = fc[0] if fc is not None else math.inf


def build_epoch(
    snapshot: Snapshot,
    net: RoadNetwork,
    costs: CostParams,
    *,
    pickup_slack_s: float = 0.0,
    extra: Sequence[Request] = (),
) -> Epoch:
    """Collect the pool and the vehicles' fixed parts of ``snapshot``.

    Stages: the requests (:func:`_all_requests`), the pool (:func:`_collect_pool`) and its
    arrays (:func:`_pool_arrays`), every vehicle's fixed prefix and free stops
    (:class:`_FleetBuilder`), then the base and current costs (:func:`_base_and_current_costs`).

    Raises
    ------
    ValueError
        If an extra request's id clashes with a snapshot request.
    """
    now = float(snapshot.time)
    requests = _all_requests(snapshot, extra)
    pl = _collect_pool(snapshot, extra)
    pool_index = {rid: q for q, rid in enumerate(pl.pool)}
    pool_arrays = _pool_arrays(net, [requests[rid] for rid in pl.pool], pl, pickup_slack_s)
    road = RoadArrays(times=net.times, edge_from=net.edge_from.astype(np.int64),
                      edge_to=net.edge_to.astype(np.int64),
                      edge_time=net.edge_time.astype(np.float64))
    fb = _FleetBuilder(snapshot, requests, road, costs, pool_index=pool_index,
                       pickup_slack_s=pickup_slack_s)
    for i, v in enumerate(snapshot.vehicles):
        fb.add(i, v)
    arrays = EpochArrays(road=road, fleet=fb.fleet(), base=fb.base(), pool=pool_arrays,
                         now_s=now, wait_cost=float(costs.w_s), detour_cost=float(costs.v_s),
                         operator_cost=float(costs.o_s))
    nv = len(snapshot.vehicles)
    ep = Epoch(
        snapshot=snapshot, net=net, costs=costs, now=now, requests=requests, pool=pl.pool,
        pool_index=pool_index, prefix=fb.prefixes, base_free=fb.base_free,
        cur_free=fb.cur_free, cur_trip=fb.cur_trip, fixed=pl.fixed, arrays=arrays,
        base_cost=np.zeros(nv), current_cost=np.zeros(nv), pu_prefix=fb.pu_prefix,
        prefix_deps=fb.prefix_deps,
    )
    _base_and_current_costs(ep)
    return ep
