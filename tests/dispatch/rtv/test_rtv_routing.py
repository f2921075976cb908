"""Route search: exhaustive search == brute force over stop orders; numba == pure Python."""

from __future__ import annotations

import itertools
import os
import subprocess
import sys

import numpy as np
import pytest
from rtv_helpers import best_route_bf, context, grid, simulate

from sumo_ridepool.dispatch.rtv import NodeAdjustment, RTVDispatcher, kernels
from sumo_ridepool.dispatch.rtv._jit import HAVE_NUMBA
from sumo_ridepool.dispatch.rtv.arrays import Tasks
from sumo_ridepool.dispatch.rtv.epoch import build_epoch
from sumo_ridepool.dispatch.rtv.kernels import enumerate_batch, search_batch
from sumo_ridepool.dispatch.rtv.routing import Router
from sumo_ridepool.dispatch.rtv.rv import _prefilter, prefilter
from sumo_ridepool.model import Stop, StopKind


def _states(seed=0, n_epochs=4):
    net = grid(4, seed=seed)
    d = RTVDispatcher(context(net))
    snaps = [s for s, _ in simulate(net, d, n_veh=3, n_new=4, n_epochs=n_epochs, seed=seed)]
    return net, snaps


def _tasks(ep, max_size=2):
    veh, ptr, req = [], [0], []
    for v in range(ep.n_vehicles):
        for size in range(1, max_size + 1):
            for t in itertools.combinations(range(ep.n_pool), size):
                veh.append(v)
                req.extend(t)
                ptr.append(len(req))
    return np.array(veh), np.array(ptr), np.array(req)


@pytest.mark.parametrize("seed", [0, 1])
def test_exhaustive_equals_brute_force(seed):
    net, snaps = _states(seed)
    ctx = context(net)
    checked = with_base = 0
    for snap in snaps[1:]:
        ep = build_epoch(snap, net, ctx.costs)
        router = Router(ep, max_exh=12)
        veh, ptr, req = _tasks(ep)
        routed = router.route(veh, ptr, req)
        for k in range(len(veh)):
            v = int(veh[k])
            trip = routed.trip(k)
            extra = []
            for q in trip:
                r = ep.requests[ep.pool[q]]
                extra += [Stop(r.id, StopKind.PICKUP, r.origin),
                          Stop(r.id, StopKind.DROPOFF, r.destination)]
            bf = best_route_bf(net, snap.vehicles[v], ep.prefix[v],
                               ep.base_free[v] + tuple(extra), snap, ctx.costs)
            if bf is None:
                assert not np.isfinite(routed.tot[k])
            else:
                assert np.isfinite(routed.tot[k]), (v, trip)
                assert routed.f[k] == pytest.approx(bf[0], rel=1e-6, abs=1e-6)
                # the route found costs what it claims
                free = ep.decode(v, trip, routed.stops(k))
                assert ep.eval_free(v, free, check_windows=True)[0] == pytest.approx(
                    routed.f[k], abs=1e-9)
            checked += 1
            with_base += bool(ep.base_free[v])
    assert checked > 50 and with_base > 10


def test_insertion_heuristic_feasible_and_not_better_than_exhaustive():
    net, snaps = _states(2)
    ctx = context(net)
    n_cmp = 0
    for snap in snaps[1:]:
        ep = build_epoch(snap, net, ctx.costs)
        veh, ptr, req = _tasks(ep)
        exact = Router(ep, max_exh=12).route(veh, ptr, req)
        heur = Router(ep, max_exh=0).route(veh, ptr, req)
        for k in range(len(veh)):
            if np.isfinite(heur.tot[k]):
                assert np.isfinite(exact.tot[k])
                assert heur.tot[k] >= exact.tot[k] - 1e-9
                free = ep.decode(int(veh[k]), heur.trip(k), heur.stops(k))
                ev = ep.eval_free(int(veh[k]), free, check_windows=True)
                assert ev is not None and ev[0] == pytest.approx(heur.f[k], abs=1e-9)
                n_cmp += 1
    assert n_cmp > 20


def test_the_current_plans_cost_is_known_and_never_below_the_base():
    """mutmut (issue 23): ``F`` of each vehicle's current plan (the base plus its pool
    requests) is finite, at least the base's, and 0 for an idle vehicle."""
    net, snaps = _states(3, n_epochs=3)
    ep = build_epoch(snaps[-1], net, context(net).costs)
    assert np.isfinite(ep.current_cost).all() and np.isfinite(ep.base_cost).all()
    assert (ep.current_cost >= ep.base_cost - 1e-9).all()
    idle = [i for i, v in enumerate(ep.snapshot.vehicles) if not v.stops]
    assert idle and (ep.current_cost[idle] == 0).all() and (ep.base_cost[idle] == 0).all()
    busy = [i for i, c in enumerate(ep.cur_trip) if c]
    assert busy and (ep.current_cost[busy] > ep.base_cost[busy]).all()


def test_numba_and_python_kernels_identical():
    net, snaps = _states(3, n_epochs=3)
    ctx = context(net)
    snap = snaps[-1]
    ep = build_epoch(snap, net, ctx.costs)
    veh, ptr, req = _tasks(ep, 2)
    a = Router(ep, 12, use_numba=True).route(veh, ptr, req)
    b = Router(ep, 12, use_numba=False).route(veh, ptr, req)
    np.testing.assert_array_equal(a.tot, b.tot)
    np.testing.assert_array_equal(a.order, b.order)


def _adjusted_routers(ep, max_exh, use_numba):
    """Routers over every kernel path: plain, node adjustment at LN / IN, generic adjust."""
    vals = np.random.default_rng(4).uniform(-0.5, 0.0, ep.net.n_nodes)
    return [
        Router(ep, max_exh, use_numba=use_numba),
        Router(ep, max_exh, use_numba=use_numba, node_adj=NodeAdjustment(vals, "last")),
        Router(ep, max_exh, use_numba=use_numba, node_adj=NodeAdjustment(vals, "idle")),
        Router(ep, max_exh, use_numba=use_numba,
               adjust=lambda veh, stops, ev: 0.01 * len(stops) - 1e-4 * ev.duration),
    ]


@pytest.mark.parametrize("max_exh", [12, 0])
def test_numba_and_python_kernels_identical_on_every_path(max_exh):
    """search_batch (with and without node adjustment) and enumerate_batch (generic adjust),
    exhaustive and insertion: the compiled kernels and their Python source agree exactly."""
    net, snaps = _states(3, n_epochs=3)
    ep = build_epoch(snaps[-1], net, context(net).costs)
    veh, ptr, req = _tasks(ep, 2)
    n_feasible = 0
    for fast, slow in zip(_adjusted_routers(ep, max_exh, True),
                          _adjusted_routers(ep, max_exh, False), strict=True):
        a, b = fast.route(veh, ptr, req), slow.route(veh, ptr, req)
        for field in ("tot", "f", "dur", "order", "ord_ptr"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
        assert fast.n_routes_enumerated == slow.n_routes_enumerated
        n_feasible += int(np.isfinite(a.tot).sum())
    assert n_feasible > 20


@pytest.mark.parametrize("max_exh", [12, 0])
def test_an_infeasible_task_has_no_order_on_every_path(max_exh):
    """A task without a feasible order has an infinite cost and every entry of its order -1
    (not what the output buffer held before), on every kernel path."""
    net, snaps = _states(3, n_epochs=3)
    ep = build_epoch(snaps[-1], net, context(net).costs)
    veh, ptr, req = _tasks(ep, 2)
    for router in _adjusted_routers(ep, max_exh, True):
        routed = router.route(veh, ptr, req)
        bad = np.flatnonzero(~np.isfinite(routed.tot))
        assert 0 < len(bad) < len(routed)
        for k in bad:
            assert (routed.stops(int(k)) == -1).all() and len(routed.stops(int(k))) > 0
        for k in np.flatnonzero(np.isfinite(routed.tot)):
            assert (routed.stops(int(k)) >= 0).all()


@pytest.mark.skipif(not HAVE_NUMBA or os.environ.get("NUMBA_DISABLE_JIT", "0") != "0",
                    reason="numba is not importable or disabled")
def test_one_compiled_specialisation_per_kernel():
    """Every path hands the kernels the same argument types (arrays.py), so each top-level
    kernel is compiled once: a second specialisation would double the first-run compile."""
    net, snaps = _states(3, n_epochs=3)
    ep = build_epoch(snaps[-1], net, context(net).costs)
    veh, ptr, req = _tasks(ep, 2)
    for max_exh in (12, 0):
        for router in _adjusted_routers(ep, max_exh, True):
            router.route(veh, ptr, req)
    prefilter(ep, compiled=True)
    for kernel in (search_batch, enumerate_batch, _prefilter):
        assert len(kernel.signatures) == 1, (kernel.__name__, kernel.signatures)


SCRIPT = """
import sys, json
sys.path.insert(0, {helpers!r})
import numpy as np
from rtv_helpers import context, grid, simulate
from sumo_ridepool.dispatch.rtv import RTVDispatcher
net = grid(4, seed=5)
d = RTVDispatcher(context(net))
out = []
for snap, res in simulate(net, d, n_veh=3, n_new=3, n_epochs=2, seed=5):
    out.append([sorted((k, [(s.request, int(s.kind), s.edge) for s in v])
                       for k, v in res.routes.items()), sorted(res.rejected),
                round(res.stats["ilp_objective"], 9)])
print(json.dumps(out))
"""


def test_pure_python_fallback_gives_identical_dispatch():
    """Whole dispatch with numba disabled (NUMBA_DISABLE_JIT) == with numba."""
    helpers = os.path.dirname(__file__)
    code = SCRIPT.format(helpers=helpers)
    outs = []
    for disable in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=disable)
        p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                           timeout=120, check=True)
        outs.append(p.stdout.strip().splitlines()[-1])
    assert outs[0] == outs[1]


def _zero_adjust(_veh, _stops, _ev):
    return 0.0


@pytest.mark.parametrize("seed", [7, 8])
def test_branch_and_bound_is_the_first_cheapest_enumerated_order(seed):
    """The exhaustive search (branch-and-bound with the earliest-arrival look-ahead) returns,
    bit for bit, the first order of least cost among all feasible orders enumerated in
    lexicographic order (the generic path with a zero adjustment), on loaded vehicles of
    capacity 6 and trips of up to 3 requests."""
    net = grid(4, seed=seed)
    d = RTVDispatcher(context(net))
    snaps = [s for s, _ in simulate(net, d, n_veh=3, n_new=5, n_epochs=5, seed=seed, cap=6)]
    ctx = context(net)
    n_big = 0
    for snap in snaps[2:]:
        ep = build_epoch(snap, net, ctx.costs)
        veh, ptr, req = _tasks(ep, 3)
        bb = Router(ep, max_exh=12).route(veh, ptr, req)
        enum = Router(ep, max_exh=12, adjust=_zero_adjust).route(veh, ptr, req)
        for field in ("tot", "f", "dur", "order"):
            np.testing.assert_array_equal(getattr(bb, field), getattr(enum, field))
        nst = bb.ord_ptr[1:] - bb.ord_ptr[:-1]
        n_big += int(((nst >= 7) & np.isfinite(bb.tot)).sum())
    assert n_big > 10


def _insert_one_by_one(ep, adj, v, trip):
    """The insertion heuristic's reference: every candidate of every request (in trip order)
    evaluated from the start with :func:`eval_seq`, the first cheapest kept; returns
    ``(tot, F, duration, order or None)``."""
    arrays = ep.arrays
    nb = int(arrays.base.ptr[v + 1] - arrays.base.ptr[v])
    n = nb + 2 * len(trip)
    tasks = Tasks(vehicle=np.array([v]), req_ptr=np.array([0, len(trip)]),
                  req=np.array(trip, dtype=np.int64), stop_ptr=np.array([0, n]))
    stops = kernels.scratch_stops(tasks.stop_ptr)
    kernels.assemble(arrays.base, arrays.pool, tasks, 0, stops)
    start = kernels.vehicle_start(arrays.fleet, v, arrays.now_s, arrays.wait_cost,
                                  arrays.detour_cost, arrays.operator_cost)
    legs = np.empty((n + 1) * n)
    kernels.leg_table(n, stops, arrays.road, start, legs)
    pu = np.zeros(n)
    seq = list(range(nb))
    best = kernels.eval_seq(np.array(seq, dtype=np.int64), nb, stops, pu, arrays.road, start,
                            adj, legs, n)
    for r in range(len(trip)):
        pk, dk = nb + 2 * r, nb + 2 * r + 1
        best, arg = (np.inf, np.inf, np.inf), None
        for i in range(len(seq) + 1):
            for j in range(i + 1, len(seq) + 2):
                cand = np.array([*seq[:i], pk, *seq[i:j - 1], dk, *seq[j - 1:]], dtype=np.int64)
                res = kernels.eval_seq(cand, len(cand), stops, pu, arrays.road, start, adj, legs,
                                       n)
                if res[0] < best[0]:
                    best, arg = res, cand.tolist()
        if arg is None:
            return np.inf, np.inf, np.inf, None
        seq = arg
    return (*best, seq)


@pytest.mark.parametrize("seed", [7, 8])
def test_insertion_is_the_first_cheapest_candidate_evaluated_one_by_one(seed):
    """The insertion heuristic (which walks each candidate from the state it shares with the
    one before, and skips the candidates a broken prefix makes infeasible) returns, bit for
    bit, what evaluating every candidate from the start returns: the same cost, F, duration
    and order, with and without a node adjustment at LN / IN (loaded vehicles of capacity 6,
    trips of up to 3 requests)."""
    net = grid(4, seed=seed)
    d = RTVDispatcher(context(net))
    snaps = [s for s, _ in simulate(net, d, n_veh=3, n_new=5, n_epochs=5, seed=seed, cap=6)]
    ctx = context(net)
    n_feasible = n_infeasible = n_big = 0
    for snap in snaps[2:]:
        ep = build_epoch(snap, net, ctx.costs)
        veh, ptr, req = _tasks(ep, 3)
        for router in _adjusted_routers(ep, 0, True)[:3]:
            got = router.route(veh, ptr, req)
            for k in range(len(veh)):
                tot, f, dur, order = _insert_one_by_one(ep, router._adj, int(veh[k]),
                                                        list(got.trip(k)))
                assert (got.tot[k], got.f[k], got.dur[k]) == (tot, f, dur) or (
                    order is None and not np.isfinite(got.tot[k])), k
                if order is None:
                    n_infeasible += 1
                else:
                    assert got.stops(k).tolist() == order
                    n_feasible += 1
                    n_big += len(order) >= 7
    assert n_feasible > 50 and n_infeasible > 50 and n_big > 10
