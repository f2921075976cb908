"""The reach bound of idle vehicles (rv.reach_bound): exact for the k-cheapest pruning."""

from __future__ import annotations

import numpy as np
import pytest
from rtv_helpers import context, grid, random_snapshot, simulate

from sumo_ridepool.dispatch.rtv import AssignmentHooks, NodeAdjustment, RTVDispatcher
from sumo_ridepool.dispatch.rtv import rv as rv_mod
from sumo_ridepool.dispatch.rtv.epoch import build_epoch
from sumo_ridepool.dispatch.rtv.routing import Router


def _no_bound(ep, veh, q, k):
    return np.ones(len(veh), dtype=bool)


@pytest.mark.parametrize(("seed", "k"), [(0, 3), (1, 5), (2, 1)])
def test_cold_epoch_same_rv_graph_fewer_routes(seed, k):
    net = grid(6, seed=seed)
    snap = random_snapshot(net, 40, 25, seed=seed)  # the whole fleet idle
    ctx = context(net)
    out = {}
    for bounded in (True, False):
        ep = build_epoch(snap, net, ctx.costs)
        router = Router(ep, 10)
        with pytest.MonkeyPatch.context() as mp:
            if not bounded:
                mp.setattr(rv_mod, "reach_bound", _no_bound)
            out[bounded] = (*rv_mod.rv_edges(ep, router, k), router.n_tasks)
    (kb, sb, cb, nb), (ku, su, cu, nu) = out[True], out[False]
    assert np.array_equal(kb.veh, ku.veh) and np.array_equal(kb.req, ku.req)
    assert np.array_equal(kb.tot, ku.tot)
    assert sb["n_rv_feasible"] == su["n_rv_feasible"]
    assert sb["rv_reach_dropped"] > 0 and su["rv_reach_dropped"] == 0
    assert nb == nu - sb["rv_reach_dropped"]
    assert np.array_equal(cb.reachable, cu.reachable)
    assert np.array_equal(cb.feasible, cu.feasible)
    assert np.array_equal(cb.single_cost, cu.single_cost)
    pairs_b = sorted(zip(cb.pruned_veh.tolist(), cb.pruned_q.tolist(), strict=True))
    pairs_u = sorted(zip(cu.pruned_veh.tolist(), cu.pruned_q.tolist(), strict=True))
    assert pairs_b == pairs_u


@pytest.mark.parametrize("seed", [3, 4])
def test_dispatch_identical_with_and_without_bound(monkeypatch, seed):
    net = grid(6, seed=seed)
    params = {"max_vehicles_per_request": 3, "rebalance": True}

    def run():
        d = RTVDispatcher(context(net, **params))
        return [(r.routes, sorted(r.rejected), r.reasons, r.reposition, r.stats["n_rv_edges"],
                 r.stats["ilp_objective"])
                for _, r in simulate(net, d, n_veh=20, n_new=12, n_epochs=4, seed=seed)]

    bounded = run()
    monkeypatch.setattr(rv_mod, "reach_bound", _no_bound)
    assert run() == bounded


def test_no_bound_without_pruning_or_with_a_hook():
    net = grid(5, seed=5)
    snap = random_snapshot(net, 20, 10, seed=5)
    exact = RTVDispatcher(context(net, max_vehicles_per_request=0)).dispatch(snap)
    assert exact.stats["rv_reach_dropped"] == 0
    pruned = RTVDispatcher(context(net, max_vehicles_per_request=2)).dispatch(snap)
    assert pruned.stats["rv_reach_dropped"] > 0
    vals = np.zeros(net.n_nodes)

    class Reward(AssignmentHooks):
        def node_adjustment(self, snapshot):
            return NodeAdjustment(vals, "idle")

    hooked = RTVDispatcher(context(net, max_vehicles_per_request=2), hooks=Reward())
    assert hooked.dispatch(snap).stats["rv_reach_dropped"] == 0
