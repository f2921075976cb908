"""Greedy insertion against brute force over (vehicle, pickup position, drop-off position)."""

from __future__ import annotations

import numpy as np
import pytest
from grid_helpers import grid

from sumo_ridepool.costs import CostParams, evaluate_route, insertions
from sumo_ridepool.dispatch import DispatchContext, make_dispatcher
from sumo_ridepool.model import Request, Snapshot, Stop, StopKind, VehicleState

P, D = StopKind.PICKUP, StopKind.DROPOFF


def _request(net, i, t, o, d, ow=300.0, od=600.0):
    direct = net.loc_time(o, d)
    return Request(i, t, o, d, 1, direct, t + ow, t + direct + od, 3.09)


@pytest.mark.parametrize("seed", range(5))
def test_greedy_picks_cheapest_feasible_insertion(seed):
    net = grid(seed=seed)
    rng = np.random.default_rng(seed)
    ne = net.n_edges
    reqs = {}
    vehicles = []
    # three vehicles, one with an existing plan
    for v in range(3):
        e = int(rng.integers(ne))
        stops = ()
        if v == 0:
            reqs[0] = _request(net, 0, 0.0, int(rng.integers(ne)), int(rng.integers(ne)))
            stops = (Stop(0, P, reqs[0].origin), Stop(0, D, reqs[0].destination))
        vehicles.append(
            VehicleState(v, 2, e, float(rng.uniform(0, 10)), True, int(net.edge_to[e]), stops=stops)
        )
    reqs[1] = _request(net, 1, 50.0, int(rng.integers(ne)), int(rng.integers(ne)))
    snap = Snapshot(60.0, vehicles, reqs, new=[1], assigned={0: 0})
    ctx = DispatchContext(net, CostParams(), 300.0, 600.0)
    res = make_dispatcher("greedy", ctx).dispatch(snap)
    # brute force
    best = None
    for veh in vehicles:
        base = evaluate_route(
            net, veh, veh.stops, 60.0, reqs, {}, ctx.costs, check_windows=False
        ).cost
        for cand in insertions(
            veh.stops, Stop(1, P, reqs[1].origin), Stop(1, D, reqs[1].destination)
        ):
            ev = evaluate_route(net, veh, cand, 60.0, reqs, {}, ctx.costs)
            if ev is not None and (best is None or ev.cost - base < best[0] - 1e-12):
                best = (ev.cost - base, veh.id, tuple(cand))
    if best is None:
        assert res.rejected == [1] and not res.routes
    else:
        assert res.rejected == []
        assert res.routes == {best[1]: best[2]}


def test_greedy_rejects_unreachable_in_time():
    net = grid()
    far = net.n_edges - 1
    veh = VehicleState(0, 2, 0, 0.0, True, int(net.edge_to[0]))
    r = _request(net, 5, 0.0, far, 3, ow=1.0)  # must be picked up within 1 s
    snap = Snapshot(0.0, [veh], {5: r}, new=[5])
    res = make_dispatcher("greedy", DispatchContext(net, CostParams(), 1.0, 600.0)).dispatch(snap)
    assert res.rejected == [5] and res.routes == {}


def test_unknown_parameter_is_an_error():
    net = grid()
    with pytest.raises(ValueError, match="no parameter"):
        make_dispatcher("greedy", DispatchContext(net, CostParams(), 300, 600, params={"k": 3}))
    with pytest.raises(ValueError, match="unknown dispatcher"):
        make_dispatcher("nope", DispatchContext(net, CostParams(), 300, 600))
