"""The compiled request-request shareability (``rv.shareable``) against its numpy form, serial
and on threads, and whole dispatches on 1 and several threads."""

from __future__ import annotations

import numpy as np
import pytest
from rtv_helpers import context, grid, random_snapshot, simulate

from sumo_ridepool.dispatch.rtv import RTVDispatcher, rv
from sumo_ridepool.dispatch.rtv._jit import HAVE_NUMBA, pure
from sumo_ridepool.dispatch.rtv.arrays import RoadArrays
from sumo_ridepool.dispatch.rtv.epoch import build_epoch


def _epoch(seed: int, n_req: int = 70):
    net = grid(6, seed=seed)
    snap = random_snapshot(net, 10, n_req, seed=seed + 10)
    ep = build_epoch(snap, net, context(net).costs)
    pool = ep.arrays.pool
    rng = np.random.default_rng(seed)
    # requests made later than now and windows of every width: each order of the test binds
    late = rng.random(ep.n_pool) < 0.3
    pool.request_s[late] += rng.uniform(0, 120, late.sum())
    pool.latest_pickup_s[:] = pool.request_s + rng.uniform(0, 400, ep.n_pool)
    pool.latest_dropoff_s[:] = pool.latest_pickup_s + pool.direct_s * rng.uniform(
        0.8, 2.5, ep.n_pool)
    return ep


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_compiled_shareable_equals_numpy_form(seed, monkeypatch):
    ep = _epoch(seed)
    ref = rv.shareable_numpy(ep)
    nq = ep.n_pool
    # a real mix: some pairs shareable, most not
    assert 0 < ref.sum() < nq * (nq - 1)
    assert not ref.diagonal().any() and (ref == ref.T).all()
    monkeypatch.setattr(rv, "SHARE_CHUNK", 9)  # several chunks per thread
    for threads in (1, 2, 3):
        got = rv.shareable(ep, threads=threads)
        np.testing.assert_array_equal(got, ref)
    np.testing.assert_array_equal(rv.shareable(ep, compiled=False), ref)


def test_share_kernel_source_equals_numpy_form():
    """The kernel's Python source (what runs without numba) gives the same matrix."""
    ep = _epoch(4, n_req=25)
    net = ep.net
    road = RoadArrays(times=net.times, edge_from=net.edge_from, edge_to=net.edge_to,
                      edge_time=net.edge_time)
    out = np.zeros((ep.n_pool, ep.n_pool), dtype=bool)
    pure(rv._share_rows)(ep.arrays.pool, road, float(ep.now), 0, ep.n_pool, out)
    np.testing.assert_array_equal(out | out.T, rv.shareable_numpy(ep))


@pytest.mark.skipif(not HAVE_NUMBA, reason="threads run the compiled kernels")
def test_dispatch_same_on_one_and_three_threads(monkeypatch):
    """Three epochs of the whole dispatch (RV graph, trips, routes, ILP) with 1 and 3 worker
    threads and small chunks: the same assignments, routes, rejections and objective."""
    monkeypatch.setattr(rv, "SHARE_CHUNK", 5)
    net = grid(6, seed=5)

    def run(threads):
        d = RTVDispatcher(context(net, worker_threads=threads))
        return [(r.routes, sorted(r.rejected), r.reposition, r.stats["ilp_objective"],
                 r.stats["n_rr_edges"])
                for _, r in simulate(net, d, n_veh=15, n_new=12, n_epochs=3, seed=5)]

    one = run(1)
    assert one[0][4] > 0  # some shareable pairs
    assert run(3) == one
