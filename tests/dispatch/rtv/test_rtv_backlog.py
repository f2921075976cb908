"""Hopeless backlogs on the RTV side (issue 23): a new request no vehicle can reach in its
window is rejected before the epoch is built (no pool entry, no candidate pair), with the
greedy's reason ``no_vehicle_in_reach``; every other decision is the same as without it."""

from __future__ import annotations

import numpy as np
import pytest
from rtv_helpers import context, grid, request, simulate, vehicle

from sumo_ridepool.costs import first_leg
from sumo_ridepool.dispatch.rtv import RTVDispatcher
from sumo_ridepool.dispatch.rtv import dispatcher as disp_mod
from sumo_ridepool.dispatch.rtv.backlog import earliest_reach, unreachable
from sumo_ridepool.dispatch.rtv.epoch import build_epoch
from sumo_ridepool.dispatch.rtv.rv import prefilter
from sumo_ridepool.model import Snapshot


def _far_edge(net, v):
    """The edge whose end is farthest from vehicle ``v`` (its stop time, s)."""
    t = [first_leg(net, v, e) for e in range(net.n_edges)]
    return int(np.argmax(t)), float(max(t))


def test_an_unreachable_request_is_rejected_without_candidate_work(monkeypatch):
    net = grid(4, seed=1)
    now = 1000.0
    v = vehicle(0, 0, net=net, offset=5.0)
    far, _ = _far_edge(net, v)
    t_far = float(earliest_reach(Snapshot(now, [v], {}, []), net, np.array([far]))[0])
    near = 0  # the vehicle's own edge
    dest = next(e for e in range(1, net.n_edges) if e != far)
    # windows of the far requests: 0.01 s too short; exactly enough; 0.5 us too short (within
    # REACH_MARGIN_S: kept, the prefilter decides)
    reqs = {0: request(net, 0, now, far, dest, omega_w=t_far - 0.01),
            1: request(net, 1, now, far, dest, omega_w=t_far),
            2: request(net, 2, now, near, dest),
            3: request(net, 3, now, far, dest, omega_w=t_far - 5e-7)}
    snap = Snapshot(now, [v], reqs, [0, 1, 2, 3])
    assert unreachable(snap, net) == [0]
    assert unreachable(snap, net, pickup_slack_s=1.0) == [0, 1, 3]  # the window minus the slack
    pools = []

    def spy(snapshot, *args, **kwargs):
        ep = build_epoch(snapshot, *args, **kwargs)
        pools.append(list(ep.pool))
        return ep

    monkeypatch.setattr(disp_mod, "build_epoch", spy)
    res = RTVDispatcher(context(net)).dispatch(snap)
    assert pools == [[1, 2, 3]]  # request 0 never reaches the pool, the RV or RR graph
    assert 0 in res.rejected and res.reasons[0] == "no_vehicle_in_reach"
    assert res.stats["n_unreachable"] == 1 and res.stats["n_pool"] == 3
    assert res.stats["n_new"] == 4
    # the same decisions as a pool that held it
    monkeypatch.setattr(disp_mod, "unreachable", lambda *a, **k: [])
    full = RTVDispatcher(context(net)).dispatch(snap)
    assert pools[-1] == [0, 1, 2, 3]
    assert sorted(full.rejected) == sorted(res.rejected) and full.routes == res.routes
    assert full.reasons == res.reasons


@pytest.mark.parametrize("seed", [0, 1])
def test_a_hopeless_backlog_decides_the_same_as_the_full_pool(monkeypatch, seed):
    """3 vehicles, 15 requests a minute on an 8 x 8 grid: most are out of reach."""
    net = grid(8, seed=seed)
    params = {"rebalance": True}

    def run():
        d = RTVDispatcher(context(net, **params))
        return [(r.routes, r.rejected, r.reasons, r.reposition, r.stats["n_rv_edges"],
                 r.stats["ilp_objective"], r.stats["n_unreachable"], r.stats["n_assigned"])
                for _, r in simulate(net, d, n_veh=3, n_new=15, n_epochs=4, seed=seed)]

    pruned = run()
    assert sum(r[6] for r in pruned) >= 5
    monkeypatch.setattr(disp_mod, "unreachable", lambda *a, **k: [])
    full = run()
    assert [r[:6] for r in full] == [r[:6] for r in pruned]
    assert [r[7] for r in full] == [r[7] for r in pruned]


@pytest.mark.parametrize("seed", [2, 3])
def test_the_bound_never_rejects_a_request_the_prefilter_keeps(seed):
    """Vehicles with plans (a fixed prefix and stops) included: the straight reach from where
    a vehicle is never comes after its reach from the end of its prefix."""
    net = grid(8, seed=seed)
    d = RTVDispatcher(context(net))
    n_pruned = 0
    for snap, _ in simulate(net, d, n_veh=3, n_new=12, n_epochs=4, seed=seed):
        hopeless = set(unreachable(snap, net))
        n_pruned += len(hopeless)
        ep = build_epoch(snap, net, d.ctx.costs)
        _, q = prefilter(ep)
        assert not hopeless & {ep.pool[k] for k in q.tolist()}
    assert n_pruned > 0
