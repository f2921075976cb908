"""Tiny networks and snapshots for the dispatcher tests."""

from __future__ import annotations

import numpy as np

from sumo_ridepool.costs import CostParams
from sumo_ridepool.dispatch.base import DispatchContext
from sumo_ridepool.model import Request, Snapshot, Stop, StopKind, VehicleState
from sumo_ridepool.network import RoadNetwork, from_arrays


def grid(n: int = 4, seed: int = 0, lo: float = 20.0, hi: float = 60.0) -> RoadNetwork:
    """``n x n`` grid, both directions, random edge times in ``[lo, hi]`` s."""
    rng = np.random.default_rng(seed)
    ids = [f"n{i}" for i in range(n * n)]
    xy = np.array([(i % n * 100.0, i // n * 100.0) for i in range(n * n)])
    ef, et = [], []
    for i in range(n * n):
        x, y = i % n, i // n
        for dx, dy in ((1, 0), (0, 1)):
            if x + dx < n and y + dy < n:
                j = (y + dy) * n + x + dx
                ef += [i, j]
                et += [j, i]
    tt = rng.uniform(lo, hi, len(ef)).round(1)
    return from_arrays(ids, xy, [f"e{k}" for k in range(len(ef))], ef, et, tt)


def context(net: RoadNetwork, **params) -> DispatchContext:
    """A context with the paper's costs and Omega_w = 300 s, Omega_d = 600 s."""
    return DispatchContext(net=net, costs=CostParams(), omega_w=300.0, omega_d=600.0,
                           delta_s=60.0, seed=0, params=dict(params))


def request(net: RoadNetwork, rid: int, t: float, o: int, d: int, *, pax: int = 1,
            omega_w: float = 300.0, omega_d: float = 600.0, penalty: float = 3.09,
            artificial: bool = False) -> Request:
    """A request from edge ``o`` to edge ``d``."""
    direct = net.loc_time(o, d)
    return Request(rid, t, o, d, pax, direct, t + omega_w, t + direct + omega_d, penalty,
                   artificial)


def vehicle(vid: int, edge: int, *, cap: int = 3, offset: float = 0.0, ok: bool = True,
            net: RoadNetwork | None = None, onboard=(), stops=(), load: int | None = None,
            requests=None) -> VehicleState:
    """A vehicle parked at (or driving towards) the end of ``edge``."""
    nn = int(net.edge_to[edge]) if net is not None else 0
    if load is None:
        load = sum(requests[r].passengers for r in onboard) if requests else len(onboard)
    return VehicleState(vid, cap, edge, offset, ok, nn, tuple(onboard), tuple(stops), load)


def random_snapshot(net: RoadNetwork, n_veh: int, n_req: int, seed: int = 0,
                    now: float = 1000.0) -> Snapshot:
    """Idle vehicles at random edges, ``n_req`` new requests emerged in the last minute."""
    rng = np.random.default_rng(seed)
    ne = net.n_edges
    vehicles = [vehicle(i, int(rng.integers(ne)), net=net, offset=float(rng.uniform(0, 10)),
                        ok=bool(rng.random() < 0.8)) for i in range(n_veh)]
    reqs = {}
    for k in range(n_req):
        o, d = rng.choice(ne, 2, replace=False)
        reqs[k] = request(net, k, now - float(rng.uniform(0, 60)), int(o), int(d))
    return Snapshot(now, vehicles, reqs, sorted(reqs))


def advance(net: RoadNetwork, snap: Snapshot, result, delta: float, new_reqs) -> Snapshot:
    """Apply ``result``, move every vehicle ``delta`` s along its plan (teleporting to the
    last stop reached), and add ``new_reqs`` (dict id -> Request) as the next epoch's new."""
    now = snap.time
    t_next = now + delta
    rejected = set(result.rejected)
    requests = {k: r for k, r in snap.requests.items() if k not in rejected}
    pickup_time = dict(snap.pickup_time)
    vehicles = []
    assigned = {}
    for v in snap.vehicles:
        plan = result.routes.get(v.id, v.stops)
        t = now
        edge, off, ok = v.edge, v.offset_s, v.stop_here_ok
        onboard = set(v.onboard)
        load = v.load
        k = 0
        prev = None
        while k < len(plan):
            s = plan[k]
            if prev is None:
                leg = off if (s.edge == edge and ok) else off + float(
                    net.times[int(net.edge_to[edge]), int(net.edge_from[s.edge])]
                    + net.edge_time[s.edge])
            else:
                leg = net.loc_time(prev, s.edge)
            r = requests[s.request]
            arr = t + leg
            if s.kind == StopKind.PICKUP:
                arr = max(arr, r.t_request)
            if arr > t_next:
                break
            t = arr
            prev = s.edge
            if s.kind == StopKind.PICKUP:
                onboard.add(s.request)
                pickup_time[s.request] = t
                load += r.passengers
            else:
                onboard.discard(s.request)
                pickup_time.pop(s.request, None)
                load -= r.passengers
            k += 1
        if prev is not None:
            edge, off, ok = prev, 0.0, True
        else:
            off = max(0.0, off - delta) if plan else off
        rest = tuple(plan[k:])
        for s in rest:
            if s.kind == StopKind.PICKUP:
                assigned[s.request] = v.id
        vehicles.append(VehicleState(v.id, v.capacity, edge, off, ok, int(net.edge_to[edge]),
                                     tuple(sorted(onboard)), rest, load))
    live = set(assigned) | set(pickup_time)
    requests = {k: r for k, r in requests.items() if k in live}
    requests.update(new_reqs)
    return Snapshot(t_next, vehicles, requests, sorted(new_reqs), assigned, pickup_time)
