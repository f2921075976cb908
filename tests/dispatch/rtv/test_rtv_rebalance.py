"""Rebalancer: optimal against brute force; only idle vehicles, one per rejected origin."""

from __future__ import annotations

import itertools

import numpy as np
from rtv_helpers import context, grid, random_snapshot

from sumo_ridepool.costs import first_leg
from sumo_ridepool.dispatch.rtv.epoch import build_epoch
from sumo_ridepool.dispatch.rtv.rebalance import rebalance


def test_rebalance_optimal_vs_brute_force():
    net = grid(4, seed=1)
    ctx = context(net)
    rng = np.random.default_rng(0)
    for trial in range(6):
        snap = random_snapshot(net, 5, 0, seed=trial)
        ep = build_epoch(snap, net, ctx.costs)
        n_v, n_o = int(rng.integers(1, 5)), int(rng.integers(1, 5))
        idle = sorted(rng.choice(5, n_v, replace=False).tolist())
        origins = rng.choice(net.n_edges, n_o, replace=True).tolist()
        got = rebalance(ep, idle, origins)
        edges = sorted(set(origins))
        assert len(got) == min(len(idle), len(edges))
        assert len(set(got.values())) == len(got)
        assert set(got) <= set(idle) and set(got.values()) <= set(edges)

        def t(v, e):
            return first_leg(net, snap.vehicles[v], e)  # noqa: B023 (used within this iteration)

        # brute force over every injective matching of size min(n_v, n_e)
        k = min(len(idle), len(edges))
        best = min(sum(t(v, e) for v, e in zip(vs, es, strict=True))
                   for vs in itertools.permutations(idle, k)
                   for es in itertools.combinations(edges, k))
        assert sum(t(v, e) for v, e in got.items()) == np_approx(best)


def np_approx(x):
    import pytest

    return pytest.approx(x, abs=1e-3)  # first_leg rounds to float32


def test_rebalance_nothing_to_do():
    net = grid(3)
    snap = random_snapshot(net, 2, 0)
    ep = build_epoch(snap, net, context(net).costs)
    assert rebalance(ep, [], [1, 2]) == {}
    assert rebalance(ep, [0, 1], []) == {}


def _line_epoch(n, starts):
    """A line 0..n-1 (30 s edges); idle vehicles on the edges ``starts`` (edge 2k: k -> k+1)."""
    from sumo_ridepool.costs import CostParams
    from sumo_ridepool.dispatch.rtv.epoch import build_epoch
    from sumo_ridepool.model import Snapshot, VehicleState
    from sumo_ridepool.network import from_arrays

    ids, ef, et = [], [], []
    for k in range(n - 1):
        ids += [f"f{k}", f"b{k}"]
        ef += [k, k + 1]
        et += [k + 1, k]
    net = from_arrays([str(k) for k in range(n)], np.array([(k, 0) for k in range(n)], float),
                      ids, ef, et, [30.0] * len(ids))
    vehicles = [VehicleState(i, 3, e, 0.0, True, int(net.edge_to[e]))
                for i, e in enumerate(starts)]
    return net, build_epoch(Snapshot(60.0, vehicles, {}, []), net, CostParams())


def test_reposition_to_values_keeps_each_vehicle_its_own_stay_column():
    """mutmut (issue 23): the stay column of vehicle ``i`` put at ``len(cand) - i``. Vehicle 1
    waits at node 6 (worth 10), vehicle 0 at node 1 (worth 0); node 3 is worth 5: vehicle 0
    goes to 6 as well (20 in all against 15), vehicle 1 stays."""
    from sumo_ridepool.dispatch.rtv.rebalance import reposition_to_values

    net, ep = _line_epoch(8, [0, 10])  # edge 0 ends at node 1, edge 10 at node 6
    values = np.zeros(8)
    values[[6, 3]] = [10.0, 5.0]
    out = reposition_to_values(ep, [0, 1], values, o_s=0.001, max_s=1000.0)
    assert {v: int(net.edge_to[e]) for v, e in out.items()} == {0: 6}


def test_reposition_to_cover_places_each_vehicle_once_within_reach():
    """mutmut (issue 23): every vehicle placed once, what it covers marked, and no move longer
    than ``max_s``. A line 0..7 (30 s edges), two idle vehicles at node 1; worth 100 at node
    7 (180 s away, beyond max_s), 10 at node 6 (150 s), 5 at node 3: one goes to 6, the other
    to 3."""
    import scipy.sparse as sp

    from sumo_ridepool.dispatch.rtv.rebalance import reposition_to_cover

    n = 8
    net, ep = _line_epoch(n, [0, 0])
    values = np.zeros(n)
    values[[7, 6, 3]] = [100.0, 10.0, 5.0]
    out = reposition_to_cover(ep, [0, 1], values, sp.identity(n, format="csr"), o_s=0.001,
                              max_s=160.0)
    assert {v: int(net.edge_to[e]) for v, e in out.items()} == {0: 6, 1: 3}
