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
    return from_arrays(["a", "b", "c", "d"], np.zeros((4, 2)), [f"e{i}" for i in range(6)], ef, et, [10.0] * 6)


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
    assert evaluate_route(net, veh, [Stop(0, P, 1), Stop(0, D, 2)], 0.0, {0: late}, {}, CostParams()) is None
    assert evaluate_route(net, veh, [Stop(0, P, 1), Stop(0, D, 2)], 0.0, {0: late}, {}, CostParams(),
                          check_windows=False) is not None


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
