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
                           seed=0, params=dict(params))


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
        if k < len(plan):
            # en route to the next stop: place the vehicle on that stop's edge, arriving when
            # planned (so plans never become late)
            s = plan[k]
            if prev is None:
                leg = off if (s.edge == edge and ok) else off + float(
                    net.times[int(net.edge_to[edge]), int(net.edge_from[s.edge])]
                    + net.edge_time[s.edge])
            else:
                leg = net.loc_time(prev, s.edge)
            edge, off, ok = s.edge, max(0.0, t + leg - t_next), True
        elif prev is not None:
            edge, off, ok = prev, 0.0, True
        else:
            off = max(0.0, off - delta)
        reposition = getattr(result, "reposition", {}).get(v.id)
        if not plan[k:] and reposition is not None:
            edge, off, ok = reposition, 0.0, True  # teleported to its rebalancing target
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


# ---------------------------------------------------------------------- brute force oracles
def orders(prefix, free):
    """Every order of ``free`` with pickups before their drop-offs, after ``prefix``."""
    import itertools

    for perm in itertools.permutations(free):
        seen = set()
        ok = True
        for s in perm:
            if s.kind == StopKind.PICKUP:
                seen.add(s.request)
            elif any(f.request == s.request and f.kind == StopKind.PICKUP for f in free) and \
                    s.request not in seen:
                ok = False
                break
        if ok:
            yield tuple(prefix) + perm


def split_plan(v: VehicleState, reassignable: set[int]):
    """``(prefix, base_free)`` of a vehicle's plan (see rtv.epoch)."""
    k = next((j for j, s in enumerate(v.stops) if s.kind == StopKind.PICKUP), -1)
    prefix = v.stops[: k + 1] if k >= 0 else ()
    rest = v.stops[k + 1:] if k >= 0 else v.stops
    return tuple(prefix), tuple(s for s in rest if s.request not in reassignable)


def best_route_bf(net, v, prefix, free, snap, costs, slack=0.0):
    """Cheapest feasible order by brute force with ``costs.evaluate_route``."""
    from sumo_ridepool.costs import evaluate_route

    best = None
    for route in orders(prefix, free):
        ev = evaluate_route(net, v, route, snap.time, snap.requests, snap.pickup_time, costs,
                            pickup_slack_s=slack)
        if ev is not None and (best is None or ev.cost < best[0] - 1e-12):
            best = (ev.cost, route)
    return best


def _next_pickups(snap: Snapshot) -> set[int]:
    """The request of each vehicle's first pickup stop (fixed: the vehicle is on its way)."""
    fixed = set()
    for v in snap.vehicles:
        for s in v.stops:
            if s.kind == StopKind.PICKUP:
                fixed.add(s.request)
                break
    return fixed


def brute_force_assignment(net, snap: Snapshot, costs, max_size: int = 3):
    """Optimal objective over every assignment of the pool to vehicles (or rejection).

    Objective = sum_v [F(best route of v) - F(pi_base_v)] + sum of penalties of rejected.
    """
    import itertools

    from sumo_ridepool.costs import evaluate_route

    pool = sorted(set(snap.new) | (set(snap.assigned) - _next_pickups(snap)))
    reas = set(pool)
    parts = [split_plan(v, reas) for v in snap.vehicles]
    base = []
    for v, (pre, free) in zip(snap.vehicles, parts, strict=True):
        ev = evaluate_route(net, v, pre + free, snap.time, snap.requests, snap.pickup_time, costs,
                            check_windows=False)
        assert ev is not None  # without the window check every route evaluates
        base.append(ev.cost)
    memo: dict[tuple, float | None] = {}

    def vcost(i, subset):
        key = (i, subset)
        if key not in memo:
            if not subset:
                memo[key] = 0.0
            elif len(subset) > min(max_size, snap.vehicles[i].capacity):
                memo[key] = None
            else:
                pre, free = parts[i]
                extra = []
                for rid in subset:
                    r = snap.requests[rid]
                    extra += [Stop(rid, StopKind.PICKUP, r.origin),
                              Stop(rid, StopKind.DROPOFF, r.destination)]
                b = best_route_bf(net, snap.vehicles[i], pre, free + tuple(extra), snap, costs)
                memo[key] = None if b is None else b[0] - base[i]
        return memo[key]

    nv = len(snap.vehicles)
    best = None
    for choice in itertools.product(range(-1, nv), repeat=len(pool)):
        total = 0.0
        ok = True
        for i in range(nv):
            subset = tuple(r for r, c in zip(pool, choice, strict=True) if c == i)
            c = vcost(i, subset)
            if c is None:
                ok = False
                break
            total += c
        if not ok:
            continue
        total += sum(snap.requests[r].penalty for r, c in zip(pool, choice, strict=True) if c == -1)
        if best is None or total < best:
            best = total
    return best


def result_objective(net, snap: Snapshot, result, costs):
    """The objective of a dispatcher's result, evaluated like the brute force."""
    from sumo_ridepool.costs import evaluate_route

    fixed = set()
    for v in snap.vehicles:
        for s in v.stops:
            if s.kind == StopKind.PICKUP:
                fixed.add(s.request)
                break
    pool = set(snap.new) | (set(snap.assigned) - fixed)
    total = 0.0
    for v in snap.vehicles:
        pre, free = split_plan(v, pool)
        b = evaluate_route(net, v, pre + free, snap.time, snap.requests, snap.pickup_time, costs,
                           check_windows=False)
        plan = result.routes.get(v.id, v.stops)
        ev = evaluate_route(net, v, plan, snap.time, snap.requests, snap.pickup_time, costs,
                            check_windows=False)
        assert ev is not None and b is not None  # no window check: every route evaluates
        total += ev.cost - b.cost
    total += sum(snap.requests[r].penalty for r in result.rejected)
    return total


def check_contract(snap: Snapshot, result, *, artificial=()):
    """Assert the DispatchResult contract (see the model docstring)."""
    fixed = {}
    for v in snap.vehicles:
        for s in v.stops:
            if s.kind == StopKind.PICKUP:
                fixed[s.request] = v.id
                break
    pool = set(snap.new) | (set(snap.assigned) - set(fixed))
    seen: dict[int, int] = {}
    for v in snap.vehicles:
        plan = result.routes.get(v.id, v.stops)
        drops = {s.request for s in plan if s.kind == StopKind.DROPOFF}
        assert set(v.onboard) <= drops, f"vehicle {v.id} lost an on-board drop-off"
        picks = [s.request for s in plan if s.kind == StopKind.PICKUP]
        for rid in picks:
            assert rid not in seen, f"request {rid} in two routes"
            seen[rid] = v.id
            assert rid in drops
            i_p = next(i for i, s in enumerate(plan) if s.request == rid and s.kind == 0)
            i_d = next(i for i, s in enumerate(plan) if s.request == rid and s.kind == 1)
            assert i_p < i_d
        # the fixed next pickup stays first, with the prefix unchanged
        k = next((j for j, s in enumerate(v.stops) if s.kind == StopKind.PICKUP), -1)
        if k >= 0:
            assert tuple(plan[: k + 1]) == tuple(v.stops[: k + 1]), f"prefix of {v.id} moved"
        for s in plan:
            assert s.request not in artificial
    rejected = set(result.rejected)
    assert len(rejected) == len(result.rejected)
    assert not rejected & set(seen)
    assert not rejected & set(artificial)
    for rid in pool:
        assert (rid in seen) != (rid in rejected), f"request {rid}: routed xor rejected"
    for rid, vid in fixed.items():
        assert seen.get(rid) == vid, f"fixed request {rid} left vehicle {vid}"


def simulate(net, dispatcher, *, n_veh=4, n_new=4, n_epochs=4, seed=0, delta=60.0, cap=3):
    """Run ``dispatcher`` for ``n_epochs`` on random demand; yield ``(snapshot, result)``."""
    rng = np.random.default_rng(seed)
    ne = net.n_edges
    now = 600.0
    vehicles = [vehicle(i, int(rng.integers(ne)), cap=cap, net=net) for i in range(n_veh)]
    next_id = 0

    def new_requests(t):
        nonlocal next_id
        out = {}
        for _ in range(n_new):
            o, d = rng.choice(ne, 2, replace=False)
            out[next_id] = request(net, next_id, t - float(rng.uniform(0, delta)), int(o), int(d))
            next_id += 1
        return out

    reqs = new_requests(now)
    snap = Snapshot(now, vehicles, dict(reqs), sorted(reqs))
    for _ in range(n_epochs):
        res = dispatcher.dispatch(snap)
        yield snap, res
        snap = advance(net, snap, res, delta, new_requests(snap.time + delta))
