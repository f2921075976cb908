"""Route evaluation and Eq. 6 against hand computations."""

from __future__ import annotations

import numpy as np
import pytest

from sumo_ridepool.costs import CostParams, best_insertion, evaluate_route, insertions
from sumo_ridepool.model import Request, Stop, StopKind, VehicleState
from sumo_ridepool.network import from_arrays

P, D = StopKind.PICKUP, StopKind.DROPOFF


def line():
    """A two-way line 0 - 1 - 2 - 3 with 10 s edges; edge k forward, k+3 backward."""
    ef = [0, 1, 2, 1, 2, 3]
    et = [1, 2, 3, 0, 1, 2]
    return from_arrays(
        ["a", "b", "c", "d"], np.zeros((4, 2)), [f"e{i}" for i in range(6)], ef, et, [10.0] * 6
    )


def req(i, t, o, d, net, pax=1):
    direct = net.loc_time(o, d)
    return Request(i, t, o, d, pax, direct, t + 300, t + direct + 600, 3.09)


def test_evaluate_matches_hand_computation():
    net = line()
    veh = VehicleState(0, 2, edge=0, offset_s=4.0, stop_here_ok=True, next_node=1)
    r = req(0, 0.0, 1, 2, net)  # pickup at end of e1 (node 2), drop at end of e2 (node 3)
    stops = [Stop(0, P, 1), Stop(0, D, 2)]
    ev = evaluate_route(net, veh, stops, 100.0, {0: r}, {}, CostParams())
    assert ev.arrivals == (114.0, 124.0)
    p = CostParams()
    assert ev.cost == pytest.approx(p.w_s * 114 + p.v_s * 0 + p.o_s * 24)


def test_capacity_and_windows():
    net = line()
    veh = VehicleState(0, 1, edge=0, offset_s=0.0, stop_here_ok=True, next_node=1)
    a, b = req(0, 0, 1, 2, net), req(1, 0, 1, 2, net)
    both = [Stop(0, P, 1), Stop(1, P, 1), Stop(0, D, 2), Stop(1, D, 2)]
    assert evaluate_route(net, veh, both, 0.0, {0: a, 1: b}, {}, CostParams()) is None
    late = req(0, -295.0, 1, 2, net)  # pickup at t=10 > -295 + 300
    assert (
        evaluate_route(net, veh, [Stop(0, P, 1), Stop(0, D, 2)], 0.0, {0: late}, {}, CostParams())
        is None
    )
    assert (
        evaluate_route(
            net,
            veh,
            [Stop(0, P, 1), Stop(0, D, 2)],
            0.0,
            {0: late},
            {},
            CostParams(),
            check_windows=False,
        )
        is not None
    )


def test_braking_distance_forces_loop():
    net = line()
    ok = VehicleState(0, 2, edge=1, offset_s=3.0, stop_here_ok=True, next_node=2)
    late = VehicleState(0, 2, edge=1, offset_s=3.0, stop_here_ok=False, next_node=2)
    r = req(0, 0.0, 1, 2, net)
    stops = [Stop(0, P, 1), Stop(0, D, 2)]
    a = evaluate_route(net, ok, stops, 0.0, {0: r}, {}, CostParams())
    b = evaluate_route(net, late, stops, 0.0, {0: r}, {}, CostParams())
    assert a.arrivals[0] == 3.0
    # inside the braking distance: finish e1 (3 s), back 2 -> 1 (10 s), e1 again (10 s)
    assert b.arrivals[0] == 23.0


def test_best_insertion_is_brute_force_minimum():
    net = line()
    veh = VehicleState(0, 3, edge=3, offset_s=0.0, stop_here_ok=True, next_node=0)
    reqs = {0: req(0, 0, 0, 2, net), 1: req(1, 0, 1, 5, net)}
    base = [Stop(0, P, 0), Stop(0, D, 2)]
    best = best_insertion(net, veh, base, reqs[1], 0.0, reqs, {}, CostParams())
    brute = min(
        (ev.cost, tuple(c))
        for c in insertions(base, Stop(1, P, 1), Stop(1, D, 5))
        if (ev := evaluate_route(net, veh, c, 0.0, reqs, {}, CostParams())) is not None
    )
    assert best[0] == pytest.approx(brute[0]) and best[1] == brute[1]
    assert len(list(insertions(base, Stop(1, P, 1), Stop(1, D, 5)))) == 6


def test_evaluate_route_every_term_and_window_boundary():
    """Costs with a request time that is not 0, an on-board request (realised pickup), a
    stop on edge 0 after another stop, windows met exactly and missed by a hair, the pickup
    slack (kills the mutation survivors listed in docs/reliability.md)."""
    net = line()
    p = CostParams(p_w=3600.0, p_v=7200.0, p_o=36.0)  # $/s: w 1, v 2, o 0.01
    veh = VehicleState(0, 2, edge=1, offset_s=4.0, stop_here_ok=False, next_node=2,
                       onboard=(1,), load=1)
    a = Request(0, 50.0, 2, 3, 1, net.loc_time(2, 3), 200.0, 500.0, 3.09)  # c -> d (backward)
    b = Request(1, 20.0, 5, 0, 1, 20.0, 100.0, 400.0, 3.09)  # on board since t = 80
    stops = [Stop(0, P, 2), Stop(1, D, 0), Stop(0, D, 3)]
    ev = evaluate_route(net, veh, stops, 100.0, {0: a, 1: b}, {1: 80.0}, p)
    t1 = 100.0 + 4.0 + float(net.times[2, net.edge_from[2]] + net.edge_time[2])  # first leg
    t2 = t1 + net.loc_time(2, 0)
    t3 = t2 + net.loc_time(0, 3)
    assert ev.arrivals == pytest.approx((t1, t2, t3))
    assert ev.duration == pytest.approx(t3 - 100.0)
    cost = (1.0 * (t1 - 50.0) + 2.0 * (t3 - t1 - a.direct_s)  # a: wait, detour
            + 1.0 * (80.0 - 20.0) + 2.0 * (t2 - 80.0 - 20.0)  # b: wait (realised), detour
            + 0.01 * (t3 - 100.0))
    assert ev.cost == pytest.approx(cost)
    kw = {"pickup_time": {1: 80.0}}

    def at(lp=200.0, ld_a=500.0, ld_b=400.0, slack=0.0):
        ra = Request(0, 50.0, 2, 3, 1, a.direct_s, lp, ld_a, 3.09)
        rb = Request(1, 20.0, 5, 0, 1, 20.0, 100.0, ld_b, 3.09)
        return evaluate_route(net, veh, stops, 100.0, {0: ra, 1: rb}, kw["pickup_time"], p,
                              pickup_slack_s=slack)

    assert at(lp=t1) is not None and at(lp=t1 - 1e-6) is None  # t > latest is late
    assert at(ld_a=t3) is not None and at(ld_a=t3 - 1e-6) is None
    assert at(ld_b=t2) is not None and at(ld_b=t2 - 1e-6) is None
    assert at(lp=t1 + 1.0, slack=1.0) is not None and at(lp=t1 + 1.0, slack=1.0 + 1e-6) is None
    assert at(ld_b=t2 + 2.0, slack=2.0) is not None and at(ld_b=t2 + 2.0, slack=2.5) is None
    # best_insertion keeps a fixed prefix (first) and the pickup slack
    new = Request(2, 90.0, 4, 5, 1, net.loc_time(4, 5), 400.0, 900.0, 3.09)
    base = [Stop(1, D, 0)]
    full = best_insertion(net, veh, base, new, 100.0, {1: b, 2: new}, {1: 80.0}, p)
    fixed = best_insertion(net, veh, base, new, 100.0, {1: b, 2: new}, {1: 80.0}, p, first=1)
    assert full is not None and fixed is not None
    assert fixed[1][0] == Stop(1, D, 0) and fixed[0] >= full[0]
    routes = list(insertions(base, Stop(2, P, 4), Stop(2, D, 5), first=1))
    assert all(r[0] == Stop(1, D, 0) for r in routes) and len(routes) == 1
