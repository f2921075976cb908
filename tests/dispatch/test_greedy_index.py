"""The indexed greedy (KD-tree candidates, pruned positions) decides exactly as the plain loop.

The reference below is the greedy before the index (every vehicle, every pickup/drop-off
position through :func:`~sumo_ridepool.costs.best_insertion`, ties to the lower vehicle id).
"""

from __future__ import annotations

import numpy as np
import pytest
from grid_helpers import grid

from sumo_ridepool.costs import CostParams, best_insertion, evaluate_route
from sumo_ridepool.dispatch import DispatchContext, make_dispatcher
from sumo_ridepool.dispatch.greedy import first_leg_times, vehicle_arrays
from sumo_ridepool.model import DispatchResult, Request, Snapshot, VehicleState


def reference(ctx: DispatchContext, snapshot: Snapshot) -> DispatchResult:
    now, reqs = snapshot.time, snapshot.requests
    arrays = vehicle_arrays(snapshot)
    plans = {v.id: v.stops for v in snapshot.vehicles}
    base: dict[int, float] = {}
    res = DispatchResult()
    for rid in sorted(snapshot.new, key=lambda r: (reqs[r].t_request, r)):
        r = reqs[rid]
        reach = first_leg_times(ctx, arrays, r.origin)
        best = None
        for vid in np.flatnonzero(now + reach <= r.latest_pickup - ctx.pickup_slack_s).tolist():
            v = snapshot.vehicles[vid]
            if r.passengers > v.capacity:
                continue
            if vid not in base:
                ev = evaluate_route(ctx.net, v, plans[vid], now, reqs, snapshot.pickup_time,
                                    ctx.costs, check_windows=False)
                base[vid] = ev.cost if ev is not None else 0.0
            ins = best_insertion(ctx.net, v, plans[vid], r, now, reqs, snapshot.pickup_time,
                                 ctx.costs, pickup_slack_s=ctx.pickup_slack_s)
            if ins is not None and (best is None or ins[0] - base[vid] < best[0]):
                best = (ins[0] - base[vid], vid, ins[1], ins[0])
        if best is None:
            res.rejected.append(rid)
        else:
            plans[best[1]] = best[2]
            base[best[1]] = best[3]
            res.routes[best[1]] = best[2]
    return res


@pytest.mark.parametrize(("seed", "n_veh", "per_epoch"),
                         [(s, 8, 25) for s in range(6)] + [(s, 3, 120) for s in range(3)])
def test_indexed_greedy_equals_the_plain_loop(seed, n_veh, per_epoch):
    """Also on a hopeless backlog (3 vehicles, 120 requests a minute: long plans with little
    slack, where the slack prune skips most positions)."""
    net = grid(n=6, seed=seed)
    rng = np.random.default_rng(seed)
    ne = net.n_edges
    ctx = DispatchContext(net, CostParams(), 300.0, 600.0, pickup_slack_s=5.0)
    greedy = make_dispatcher("greedy", ctx)
    vehicles = [
        VehicleState(
            v, 3, int(e), float(rng.uniform(0, 20)), bool(rng.random() < 0.8), int(net.edge_to[e])
        )
        for v, e in enumerate(rng.integers(ne, size=n_veh))
    ]
    reqs: dict[int, Request] = {}
    rid = 0
    longest = n_rejected = 0
    for epoch in range(1, 4):  # plans grow over epochs: later insertions go into long plans
        now = 60.0 * epoch
        new = []
        for _ in range(per_epoch):
            o, d = (int(x) for x in rng.integers(ne, size=2))
            if o == d:
                continue
            t = now - float(rng.uniform(0, 60))
            direct = net.loc_time(o, d)
            reqs[rid] = Request(rid, t, o, d, int(rng.integers(1, 3)), direct, t + 300.0,
                                t + direct + 600.0, 3.09)
            new.append(rid)
            rid += 1
        snap = Snapshot(now, vehicles, reqs, new=new)
        got = greedy.dispatch(snap)
        want = reference(ctx, snap)
        assert got.rejected == want.rejected
        assert got.routes == want.routes
        longest = max([longest, *(len(st) for st in got.routes.values())])
        n_rejected += len(got.rejected)
        assert got.stats["n_insertions_tried"] <= sum(1 for _ in snap.vehicles) * len(new)
        vehicles = [VehicleState(v.id, v.capacity, v.edge, v.offset_s, v.stop_here_ok,
                                 v.next_node, stops=got.routes.get(v.id, v.stops))
                    for v in vehicles]
        for r in got.rejected:
            reqs.pop(r)
    assert longest >= 6 and n_rejected > 0  # long plans and infeasible requests were exercised
