"""Threaded route search (``worker_threads``): the same answer as one thread."""

from __future__ import annotations

import numpy as np
import pytest
from rtv_helpers import context, grid, random_snapshot, simulate

from sumo_ridepool.dispatch.rtv import RTVDispatcher
from sumo_ridepool.dispatch.rtv import routing as routing_mod
from sumo_ridepool.dispatch.rtv._jit import HAVE_NUMBA
from sumo_ridepool.dispatch.rtv.epoch import build_epoch
from sumo_ridepool.dispatch.rtv.routing import Router

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="threads only split the compiled search")


def test_router_chunks_give_the_serial_routes(monkeypatch):
    monkeypatch.setattr(routing_mod, "CHUNK", 7)  # many chunks, a ragged last one
    net = grid(5, seed=1)
    snap = random_snapshot(net, 12, 10, seed=1)
    ep = build_epoch(snap, net, context(net).costs)
    rng = np.random.default_rng(0)
    veh = rng.integers(0, 12, 200)
    sizes = rng.integers(1, 3, 200)
    req = np.concatenate([np.sort(rng.choice(10, s, replace=False)) for s in sizes])
    ptr = np.concatenate(([0], np.cumsum(sizes)))
    a = Router(ep, 10).route(veh, ptr, req)
    b = Router(ep, 10, threads=3).route(veh, ptr, req)
    assert np.isfinite(a.tot).sum() > 10
    for name in ("tot", "f", "dur", "order", "ord_ptr"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_dispatch_identical_for_any_thread_count(monkeypatch):
    monkeypatch.setattr(routing_mod, "CHUNK", 16)
    net = grid(6, seed=2)

    def run(threads):
        d = RTVDispatcher(context(net, worker_threads=threads))
        return [(r.routes, sorted(r.rejected), r.reposition, r.stats["ilp_objective"],
                 r.stats["n_route_tasks"])
                for _, r in simulate(net, d, n_veh=15, n_new=10, n_epochs=3, seed=2)]

    one = run(1)
    assert one[0][4] > 16
    assert run(2) == one == run(0)
