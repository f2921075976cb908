"""One epoch's problem: the request pool, each vehicle's fixed part and the kernel arrays.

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
from .kernels import leg_time

_leg = pure(leg_time)

#: Relaxed deadlines get this margin (s) over the arrival they were relaxed to.
RELAX_EPS_S = 1e-6


@dataclass
class Epoch:
    """Arrays and per-vehicle data of one dispatch call (built by :func:`build_epoch`)."""

    snapshot: Snapshot
    net: RoadNetwork
    costs: CostParams
    now: float
    requests: dict[int, Request]
    pool: list[int]
    pool_index: dict[int, int]
    kind: np.ndarray  # 0 new, 1 reassignable, 2 extra (hook)
    q_o: np.ndarray
    q_d: np.ndarray
    q_pax: np.ndarray
    q_treq: np.ndarray
    q_dir: np.ndarray
    q_lp: np.ndarray
    q_ld: np.ndarray
    q_dmin: np.ndarray
    q_pen: np.ndarray
    q_art: np.ndarray
    q_cur: np.ndarray  # current vehicle of a reassignable request, else -1
    prefix: list[tuple[Stop, ...]]
    base_free: list[tuple[Stop, ...]]
    cur_free: list[tuple[Stop, ...]]
    cur_trip: list[tuple[int, ...]]
    fixed: dict[int, int]
    v_t0: np.ndarray
    v_tempty: np.ndarray
    v_sn: np.ndarray
    v_se: np.ndarray
    v_sok: np.ndarray
    v_load: np.ndarray
    v_cap: np.ndarray
    v_cost0: np.ndarray
    v_ln: np.ndarray
    v_in: np.ndarray
    vb_ptr: np.ndarray
    vb_edge: np.ndarray
    vb_pax: np.ndarray
    vb_pu: np.ndarray
    vb_dir: np.ndarray
    vb_dead: np.ndarray
    f_base: np.ndarray
    f_cur: np.ndarray
    times: np.ndarray
    efrom: np.ndarray
    eto: np.ndarray
    etime: np.ndarray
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
        return int(self.vb_ptr[v + 1] - self.vb_ptr[v])

    def decode(self, v: int, trip: Sequence[int], order: Sequence[int]) -> tuple[Stop, ...]:
        """Free stops of ``order`` (free-stop numbers of the task ``(v, trip)``)."""
        base = self.base_free[v]
        nb = len(base)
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
                    out.append(Stop(rid, StopKind.DROPOFF, int(self.q_d[q])))
                else:
                    out.append(Stop(rid, StopKind.PICKUP, int(self.q_o[q])))
        return tuple(out)

    def eval_free(
        self, v: int, free: Sequence[Stop], *, check_windows: bool = False
    ) -> tuple[float, float, tuple[float, ...]] | None:
        """``(F, duration, departures)`` of the plan ``prefix[v] + free`` (same arithmetic as the
        kernels; departures of the free stops only). ``None`` if infeasible."""
        t = float(self.v_t0[v])
        if not free:
            f = float(self.v_cost0[v]) + self.costs.o_s * (float(self.v_tempty[v]) - self.now)
            return f, float(self.v_tempty[v]) - self.now, ()
        sn, se, sok = int(self.v_sn[v]), int(self.v_se[v]), bool(self.v_sok[v])
        load = int(self.v_load[v])
        cap = int(self.v_cap[v])
        cost = float(self.v_cost0[v])
        w_s, v_s = self.costs.w_s, self.costs.v_s
        prev = -1
        pu: dict[int, float] = {}
        deps = []
        vb = {s.request: i for i, s in enumerate(self.base_free[v])}
        lo = int(self.vb_ptr[v])
        for s in free:
            a = t + _leg(self.times, self.efrom, self.eto, self.etime, prev, s.edge, sn, se, sok)
            r = self.requests[s.request]
            q = self.pool_index.get(s.request)
            if s.kind == StopKind.PICKUP:
                if check_windows and q is not None and a > self.q_lp[q]:
                    return None
                load += r.passengers
                if check_windows and load > cap:
                    return None
                dep = max(r.t_request, a)
                cost += w_s * (dep - r.t_request)
                pu[s.request] = dep
            else:
                if check_windows:
                    dead = self.q_ld[q] if q is not None else self.vb_dead[lo + vb[s.request]]
                    if a > dead:
                        return None
                load -= r.passengers
                p = pu.get(s.request)
                if p is None:
                    p = float(self.vb_pu[lo + vb[s.request]])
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

    times = net.times
    efrom = net.edge_from.astype(np.int64)
    eto = net.edge_to.astype(np.int64)
    etime = net.edge_time.astype(np.float64)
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
            a = t + _leg(times, efrom, eto, etime, prev, s.edge, int(v.next_node), int(v.edge),
                         bool(v.stop_here_ok))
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

    ep = Epoch(
        snapshot=snapshot, net=net, costs=costs, now=now, requests=requests, pool=pool,
        pool_index=pool_index, kind=np.array(kinds, dtype=np.int64),
        q_o=q_o, q_d=q_d,
        q_pax=np.fromiter((r.passengers for r in preqs), dtype=np.int64, count=nq),
        q_treq=np.fromiter((r.t_request for r in preqs), dtype=np.float64, count=nq),
        q_dir=q_dir,
        q_lp=np.fromiter((r.latest_pickup - pickup_slack_s for r in preqs), dtype=np.float64,
                         count=nq),
        q_ld=np.fromiter((r.latest_dropoff - pickup_slack_s for r in preqs), dtype=np.float64,
                         count=nq),
        q_dmin=q_dmin,
        q_pen=np.fromiter((r.penalty for r in preqs), dtype=np.float64, count=nq),
        q_art=np.fromiter((r.artificial for r in preqs), dtype=np.bool_, count=nq),
        q_cur=q_cur, prefix=prefixes, base_free=base_free, cur_free=cur_free, cur_trip=cur_trip,
        fixed=fixed, v_t0=v_t0, v_tempty=v_tempty, v_sn=v_sn, v_se=v_se, v_sok=v_sok,
        v_load=v_load, v_cap=v_cap, v_cost0=v_cost0, v_ln=v_ln, v_in=v_in,
        vb_ptr=np.array(vb_ptr, dtype=np.int64), vb_edge=np.array(vb_edge, dtype=np.int64),
        vb_pax=np.array(vb_pax, dtype=np.int64), vb_pu=np.array(vb_pu, dtype=np.float64),
        vb_dir=np.array(vb_dir, dtype=np.float64), vb_dead=np.array(vb_ld, dtype=np.float64),
        f_base=np.zeros(nv), f_cur=np.zeros(nv), times=times, efrom=efrom, eto=eto,
        etime=etime, pu_prefix=pu_prefix, prefix_deps=prefix_deps,
    )
    # F of pi_base and of the current plan (no windows); relax late base deadlines
    for i in range(nv):
        fb = ep.eval_free(i, ep.base_free[i])
        ep.f_base[i] = fb[0]
        lo = int(ep.vb_ptr[i])
        for j, dep in enumerate(fb[2]):
            if dep > ep.vb_dead[lo + j]:
                ep.vb_dead[lo + j] = dep + RELAX_EPS_S
        fc = ep.eval_free(i, ep.cur_free[i])
        ep.f_cur[i] = fc[0] if fc is not None else math.inf
    return ep

