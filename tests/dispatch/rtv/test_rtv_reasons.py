"""Every rejection reason of the RTV dispatcher, each on a tiny case built to produce it.

The network is a two-way line of 11 nodes, 60 s per edge: edge ``2 i`` runs ``i -> i+1``
and ends at node ``i+1``; edge ``2 i + 1`` runs ``i+1 -> i`` and ends at node ``i``.
"""

from __future__ import annotations

import numpy as np
import pytest
from rtv_helpers import context, request, vehicle

from sumo_ridepool.dispatch.rtv import RTVDispatcher
from sumo_ridepool.dispatch.rtv import dispatcher as dispatcher_mod
from sumo_ridepool.dispatch.rtv.reasons import REASONS
from sumo_ridepool.model import Snapshot, Stop, StopKind
from sumo_ridepool.network import from_arrays

NOW = 1000.0
BASE = {"max_vehicles_per_request": 0, "max_trips_per_vehicle": 0, "rebalance": False,
        "mip_rel_gap": 0.0, "ilp_max_nodes": 0}


def line(n: int = 11):
    ef, et = [], []
    for i in range(n - 1):
        ef += [i, i + 1]
        et += [i + 1, i]
    ids = [f"n{i}" for i in range(n)]
    xy = np.array([(100.0 * i, 0.0) for i in range(n)])
    return from_arrays(ids, xy, [f"e{k}" for k in range(len(ef))], ef, et,
                       np.full(len(ef), 60.0))


def fwd(i: int) -> int:
    """Edge ending at node ``i`` coming from ``i - 1``."""
    return 2 * (i - 1)


def bwd(i: int) -> int:
    """Edge ending at node ``i`` coming from ``i + 1``."""
    return 2 * i + 1


def dispatch(net, vehicles, reqs, *, requests_all=None, **params):
    snap = Snapshot(NOW, vehicles, requests_all or {r.id: r for r in reqs},
                    [r.id for r in reqs])
    res = RTVDispatcher(context(net, **{**BASE, **params})).dispatch(snap)
    assert set(res.reasons) == set(res.rejected)
    assert set(res.reasons.values()) <= set(REASONS)
    return res


def two_requests_one_seat(net, omega_w_b=150.0):
    """A: node 6 -> 7 (short), B: node 4 -> 1 (long); one seat at node 5 serves only one."""
    a = request(net, 0, NOW, fwd(6), fwd(7), omega_w=150.0)
    b = request(net, 1, NOW, bwd(4), bwd(1), omega_w=omega_w_b)
    return a, b


def test_no_vehicle_in_reach():
    net = line()
    r = request(net, 0, NOW, fwd(9), fwd(10), omega_w=120.0)
    res = dispatch(net, [vehicle(0, fwd(1), net=net)], [r])
    assert res.rejected == [0]
    assert res.reasons[0] == "no_vehicle_in_reach"


def test_no_feasible_vehicle_with_the_current_passenger():
    net = line()
    # on board: r0 to node 9, 4 edges ahead; the new request needs both seats at node 4
    r0 = request(net, 0, NOW - 100.0, fwd(4), fwd(9))
    r1 = request(net, 1, NOW, bwd(4), bwd(1), pax=2, omega_w=120.0)
    v = vehicle(0, fwd(5), cap=2, net=net, onboard=(0,),
                stops=(Stop(0, StopKind.DROPOFF, fwd(9)),), load=1)
    snap_reqs = {0: r0, 1: r1}
    snap = Snapshot(NOW, [v], snap_reqs, [1], pickup_time={0: NOW - 60.0})
    res = RTVDispatcher(context(net, **BASE)).dispatch(snap)
    assert res.rejected == [1]
    assert res.reasons[1] == "no_feasible_vehicle"


def test_serving_costs_more_than_the_penalty():
    net = line()
    r = request(net, 0, NOW, fwd(6), fwd(9), penalty=1e-4)
    res = dispatch(net, [vehicle(0, fwd(5), net=net)], [r])
    assert res.rejected == [0]
    assert res.reasons[0] == "serving_costs_more_than_penalty"
    assert res.reason_gap_usd[0] > 0  # the trip's cost minus the tiny penalty


def test_ilp_preferred_others_with_a_nonnegative_gap():
    net = line()
    a, b = two_requests_one_seat(net)
    res = dispatch(net, [vehicle(0, fwd(5), cap=1, net=net)], [a, b])
    assert res.rejected == [1]  # the shorter trip A is cheaper to serve
    assert res.reasons[1] == "ilp_preferred_others"
    assert res.reason_gap_usd[1] >= -1e-9


def test_pruned_k_cheapest_only_with_pruning():
    net = line()
    a, b = two_requests_one_seat(net, omega_w_b=250.0)
    # V1 at node 2 reaches B's origin (via node 5) in 240 s <= 250 s, A's only in 240 s > 150 s
    fleet = [vehicle(0, fwd(5), cap=1, net=net), vehicle(1, fwd(2), cap=1, net=net)]
    res = dispatch(net, fleet, [a, b], max_vehicles_per_request=1)
    assert res.rejected == [1]
    assert res.reasons[1] == "pruned_k_cheapest"
    assert dispatch(net, fleet, [a, b]).rejected == []  # without pruning V1 serves B


def test_column_budget():
    net = line()
    a, b = two_requests_one_seat(net)
    res = dispatch(net, [vehicle(0, fwd(5), cap=1, net=net)], [a, b],
                   ilp_max_columns_per_vehicle=1)
    assert res.rejected == [1]
    assert res.reasons[1] == "column_budget"


@pytest.mark.parametrize(("stats", "reason"), [
    ({"ilp_fallback": 1, "ilp_fallbacks": 1}, "solver_fallback"),
    ({"ilp_time_limit_hits": 1}, "solver_time_limit"),
    ({"ilp_node_limit_hits": 1}, "solver_node_limit"),
])
def test_solver_stops(monkeypatch, stats, reason):
    net = line()
    a, b = two_requests_one_seat(net)
    real_solve = dispatcher_mod.solve

    def stopped(*args, **kwargs):
        sol = real_solve(*args, **kwargs)
        sol.stats.update(stats)
        return sol

    monkeypatch.setattr(dispatcher_mod, "solve", stopped)
    res = dispatch(net, [vehicle(0, fwd(5), cap=1, net=net)], [a, b], ilp_decompose=False)
    assert res.rejected == [1]
    assert res.reasons[1] == reason


def test_a_real_time_limit_is_reported_as_such():
    net = line()
    a, b = two_requests_one_seat(net)
    res = dispatch(net, [vehicle(0, fwd(5), cap=1, net=net)], [a, b], time_limit_s=1e-9)
    assert len(res.rejected) == 1
    hit = res.stats.get("ilp_time_limit_hits", 0) or res.stats.get("ilp_fallback", 0)
    expected = ({"solver_time_limit", "solver_fallback"} if hit else {"ilp_preferred_others"})
    assert res.reasons[res.rejected[0]] in expected


def test_greedy_baseline_names_its_two_reasons():
    from sumo_ridepool.dispatch.greedy import GreedyInsertion

    net = line()
    far = request(net, 0, NOW, fwd(9), fwd(10), omega_w=120.0)  # 8 edges away: out of reach
    # one seat at node 5: A (node 6 -> 7) is inserted first, then B (node 4 -> 1) does not fit
    a = request(net, 1, NOW, fwd(6), fwd(7), omega_w=150.0)
    b = request(net, 2, NOW, bwd(4), bwd(1), omega_w=150.0)
    snap = Snapshot(NOW, [vehicle(0, fwd(5), cap=1, net=net)], {0: far, 1: a, 2: b}, [0, 1, 2])
    res = GreedyInsertion(context(net)).dispatch(snap)
    assert res.reasons == {0: "no_vehicle_in_reach", 2: "no_feasible_vehicle"}
