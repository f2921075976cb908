"""Regression: the zones ILP (pulp + HiGHS, default threads) and the RTV ILP (threads = 1) in
one process. HiGHS keeps one global scheduler; without a reset the RTV ILP ended "Not Set"
and every epoch fell back to greedy."""

from __future__ import annotations

import numpy as np

from sumo_ridepool.costs import CostParams
from sumo_ridepool.dispatch import DispatchContext
from sumo_ridepool.dispatch.rtv import RTVDispatcher
from sumo_ridepool.model import Request, Snapshot, VehicleState
from sumo_ridepool.network import from_arrays
from sumo_ridepool.rates.zones import compute_zones


def grid(n: int = 4):
    """An n x n two-way grid with 30 s edges."""
    ids, ef, et = [], [], []
    for u in range(n * n):
        i, j = divmod(u, n)
        for a, b in ((i, j + 1), (i + 1, j), (i, j - 1), (i - 1, j)):
            if 0 <= a < n and 0 <= b < n:
                ids.append(f"{u}-{a * n + b}")
                ef.append(u)
                et.append(a * n + b)
    xy = np.array([divmod(u, n) for u in range(n * n)], float)
    return from_arrays([str(u) for u in range(n * n)], xy, ids, ef, et, [30.0] * len(ids))


def test_rtv_ilp_is_solved_after_the_zones_ilp():
    net = grid()
    zones = compute_zones(net, t_max=60.0, use_cache=False)
    assert zones.status == "Optimal"
    ne = net.n_edges
    rng = np.random.default_rng(0)
    vehicles = [VehicleState(v, 2, int(e), 0.0, True, int(net.edge_to[e]))
                for v, e in enumerate(rng.integers(ne, size=3))]
    reqs = {}
    for i in range(4):
        o, d = (int(x) for x in rng.choice(ne, 2, replace=False))
        direct = net.loc_time(o, d)
        reqs[i] = Request(i, 50.0, o, d, 1, direct, 350.0, 650.0 + direct, 3.09)
    res = RTVDispatcher(DispatchContext(net, CostParams(), 300, 600)).dispatch(
        Snapshot(60.0, vehicles, reqs, new=list(reqs)))
    assert res.stats["ilp_status"] == "Optimal"
