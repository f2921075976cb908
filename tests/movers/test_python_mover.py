"""The pure-Python mover realises exactly the arrivals the dispatcher predicts."""

from __future__ import annotations

import numpy as np

from sumo_ridepool.costs import CostParams, evaluate_route
from sumo_ridepool.model import Request, Stop, StopKind, VehicleState
from sumo_ridepool.movers import MoverStats, group_stops
from sumo_ridepool.movers.python_mover import PythonMover
from sumo_ridepool.network import from_arrays


def grid(n=4, t=10.0):
    ids, ef, et, tt = [], [], [], []
    for i in range(n):
        for j in range(n):
            u = i * n + j
            for di, dj in ((0, 1), (1, 0), (0, -1), (-1, 0)):
                a, b = i + di, j + dj
                if 0 <= a < n and 0 <= b < n:
                    ids.append(f"{u}-{a * n + b}")
                    ef.append(u)
                    et.append(a * n + b)
                    tt.append(t + (u % 3))
    xy = np.array([(j, i) for i in range(n) for j in range(n)], float)
    return from_arrays([str(k) for k in range(n * n)], xy, ids, ef, et, tt)


def test_arrivals_equal_route_evaluation_including_replans():
    net = grid()
    mover = PythonMover(net)
    mover.start([0, 5])
    reqs = {i: Request(i, 0.0, o, d, 1, net.loc_time(o, d), 1e9, 1e9, 3.09)
            for i, (o, d) in enumerate([(7, 20), (7, 30), (15, 3)])}
    P, D = StopKind.PICKUP, StopKind.DROPOFF
    stops = [
        Stop(0, P, 7),
        Stop(1, P, 7),
        Stop(0, D, 20),
        Stop(2, P, 15),
        Stop(1, D, 30),
        Stop(2, D, 3),
    ]
    picked: dict[int, float] = {}
    n_checked = 0
    for replan_at, horizon in ((13.0, 41.5), (41.5, 10_000.0)):  # plan, then re-plan mid-edge
        mover.advance(replan_at)
        edge, off, ok = mover.positions()
        veh = VehicleState(
            0,
            3,
            int(edge[0]),
            float(off[0]),
            bool(ok[0]),
            int(net.edge_to[edge[0]]),
            onboard=tuple(picked),
            load=len(picked),
        )
        ev = evaluate_route(
            net, veh, stops, replan_at, reqs, picked, CostParams(), check_windows=False
        )
        groups = group_stops(stops)
        firsts = np.cumsum([0] + [n for _, n in groups])[:-1]
        mover.set_plan(0, groups, None)
        events = mover.advance(horizon)
        for k, e in enumerate(events):
            assert e.time == ev.arrivals[firsts[k]]  # exactly the predicted time
            assert e.edge == groups[k][0]
            n_checked += 1
            for s in stops[firsts[k]:firsts[k] + groups[k][1]]:
                if s.kind == P:
                    picked[s.request] = e.time
        stops = stops[sum(n for _, n in groups[:len(events)]):]
    assert not stops and n_checked == 5
    assert mover.distance_m()[0] > 0 and mover.distance_m()[1] == 0
    assert mover.stats() == MoverStats()  # nothing to count without SUMO


def test_reposition_and_parking():
    net = grid()
    mover = PythonMover(net)
    mover.start([0])
    mover.set_plan(0, [], 9)
    events = mover.advance(1000.0)
    assert [e.kind for e in events] == ["reposition"] and events[0].edge == 9
    edge, off, _ok = mover.positions()
    assert edge[0] == 9 and off[0] == 0.0
    assert events[0].time == net.loc_time(0, 9)
