"""The compiled trip join, the deterministic trip budget, dominated-column pruning, greedy."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from rtv_helpers import context, grid, random_snapshot

from sumo_ridepool.dispatch.rtv import RTVDispatcher
from sumo_ridepool.dispatch.rtv.ilp import Columns, greedy, objective, prune_dominated, solve, take
from sumo_ridepool.dispatch.rtv.routing import empty_routed
from sumo_ridepool.dispatch.rtv.trips import candidates


def _level(trips_by_v: dict[int, list[tuple[int, ...]]]):
    lv = empty_routed()
    veh, req = [], []
    for v in sorted(trips_by_v):
        for t in sorted(trips_by_v[v]):
            veh.append(v)
            req.extend(t)
    lv.veh = np.array(veh, dtype=np.int64)
    lv.req = np.array(req, dtype=np.int64)
    size = len(req) // max(len(veh), 1)
    lv.req_ptr = np.arange(0, len(req) + 1, max(size, 1), dtype=np.int64)
    return lv


def _reference(trips_by_v, size, v_ok):
    """The extension of every trip by every later request of the vehicle, all subsets checked
    (the enumeration trips.py used before the join)."""
    out = []
    for v in sorted(trips_by_v):
        if not v_ok[v]:
            continue
        trips = sorted(trips_by_v[v])
        feasible = set(trips)
        reqs = sorted({r for t in trips for r in t})
        for t in trips:
            for r in reqs:
                if r <= t[-1]:
                    continue
                cand = (*t, r)
                if all(c in feasible for c in itertools.combinations(cand, size)):
                    out.append((v, cand))
    return out


@pytest.mark.parametrize("size", [2, 3, 4])
@pytest.mark.parametrize("compiled", [True, False])
def test_join_equals_reference_enumeration(size, compiled):
    rng = np.random.default_rng(size)
    n_req, n_veh = 9, 5
    trips_by_v = {}
    for v in range(n_veh):
        if v == 2:
            continue  # a vehicle without trips
        allt = list(itertools.combinations(range(n_req), size))
        keep = rng.random(len(allt)) < 0.55
        trips_by_v[v] = [t for t, k in zip(allt, keep, strict=True) if k]
    v_ok = np.ones(n_veh, dtype=bool)
    v_ok[3] = False
    c_veh, c_req, c_a, c_b = candidates(_level(trips_by_v), size, v_ok,
                                        np.zeros((1, 1), dtype=bool), compiled=compiled)
    got = [(int(v), tuple(c_req[k * (size + 1):(k + 1) * (size + 1)].tolist()))
           for k, v in enumerate(c_veh)]
    ref = _reference(trips_by_v, size, v_ok)
    assert len(ref) > 10
    assert got == ref  # same set, same order
    lv = _level(trips_by_v)
    for k, (_v, cand) in enumerate(got):  # the parents are the two trips the join used
        assert lv.trip(int(c_a[k])) == cand[:-1]
        assert lv.trip(int(c_b[k])) == cand[:-2] + cand[-1:]


@pytest.mark.parametrize("compiled", [True, False])
def test_pairs_need_shareability(compiled):
    trips = {0: [(0,), (1,), (2,), (3,)], 1: [(1,), (3,)]}
    share = np.zeros((4, 4), dtype=bool)
    for a, b in ((0, 2), (1, 3), (2, 3)):
        share[a, b] = share[b, a] = True
    c_veh, c_req, _, _ = candidates(_level(trips), 1, np.ones(2, dtype=bool), share,
                                    compiled=compiled)
    got = [(int(v), tuple(c_req[2 * k:2 * k + 2].tolist())) for k, v in enumerate(c_veh)]
    assert got == [(0, (0, 2)), (0, (1, 3)), (0, (2, 3)), (1, (1, 3))]


def _dense():
    net = grid(4, seed=7)
    return net, random_snapshot(net, 4, 14, seed=3)


def test_trip_budget_is_deterministic_counted_and_exact_when_loose():
    net, snap = _dense()
    exact = RTVDispatcher(context(net, max_candidates_per_vehicle=0)).dispatch(snap)
    loose = RTVDispatcher(context(net, max_candidates_per_vehicle=10**6)).dispatch(snap)
    assert loose.stats["trip_budget_hits"] == 0 and loose.stats["trip_candidates_dropped"] == 0
    assert loose.routes == exact.routes and loose.rejected == exact.rejected
    tight = [RTVDispatcher(context(net, max_candidates_per_vehicle=3)).dispatch(snap)
             for _ in range(2)]
    st = tight[0].stats
    assert st["trip_budget_hits"] > 0
    # every vehicle routes at most 3 candidates of each size; the rest are counted as dropped
    for size in (2, 3):
        n_exact = exact.stats.get(f"n_candidates_{size}", 0)
        if n_exact:
            assert st.get(f"n_trips_{size}", 0) <= 3 * len(snap.vehicles)
    assert st["trip_candidates_dropped"] >= exact.stats["n_candidates_2"] - 3 * len(snap.vehicles)
    assert st["n_trips"] < exact.stats["n_trips"]
    assert tight[0].routes == tight[1].routes and tight[0].rejected == tight[1].rejected


def _random_columns(seed, n_veh=6, n_req=8, n=300):
    rng = np.random.default_rng(seed)
    seen = set()
    veh, ptr, req, cost = [], [0], [], []
    while len(veh) < n:
        v = int(rng.integers(n_veh))
        size = int(rng.integers(1, 4))
        t = tuple(sorted(rng.choice(n_req, size, replace=False).tolist()))
        if (v, t) in seen:
            continue
        seen.add((v, t))
        veh.append(v)
        req.extend(t)
        ptr.append(len(req))
        cost.append(float(rng.uniform(-3 * size, 0.5)))
    return Columns(np.array(veh), np.array(ptr), np.array(req), np.array(cost))


@pytest.mark.parametrize("compiled", [True, False])
def test_prune_dominated_against_brute_force(compiled):
    cols = _random_columns(1)
    trips = [frozenset(cols.req[cols.ptr[j]:cols.ptr[j + 1]].tolist()) for j in range(len(cols))]
    truth = [j for j in range(len(cols))
             if not any(cols.veh[k] == cols.veh[j] and trips[k] < trips[j]
                        and cols.cost[k] <= cols.cost[j] for k in range(len(cols)))]
    keep = prune_dominated(cols, compiled=compiled)
    assert keep.tolist() == truth
    assert 0 < len(truth) < len(cols)


def test_pruning_keeps_the_ilp_optimum_and_greedy_is_the_reference():
    for seed in range(3):
        cols = _random_columns(seed)
        x0 = np.zeros(len(cols), dtype=bool)
        full = solve(cols, 6, 8, x0, mip_rel_gap=0.0)
        pruned_cols = take(cols, prune_dominated(cols))
        pruned = solve(pruned_cols, 6, 8, np.zeros(len(pruned_cols), dtype=bool),
                       mip_rel_gap=0.0)
        assert pruned.objective == pytest.approx(full.objective, abs=1e-9)
        assert full.stats["ilp_status"] == "Optimal"
        g1 = greedy(cols, 6, 8, compiled=True)
        g2 = greedy(cols, 6, 8, compiled=False)
        np.testing.assert_array_equal(g1, g2)
        assert full.objective <= objective(cols, g1) + 1e-12


def test_node_limit_is_counted():
    cols = _random_columns(5, n_veh=30, n_req=40, n=3000)
    sol = solve(cols, 30, 40, np.zeros(len(cols), dtype=bool), mip_rel_gap=0.0, max_nodes=1)
    assert sol.stats["ilp_time_limit_hits"] == 0
    assert sol.stats["ilp_node_limit_hits"] in (0, 1)
    assert sol.stats["ilp_nodes"] <= 1 or sol.stats["ilp_node_limit_hits"] == 1


def test_column_budget_keeps_cheapest_per_vehicle_and_the_warm_start():
    from sumo_ridepool.dispatch.rtv.ilp import column_budget

    cols = _random_columns(2)
    x0 = greedy(cols, 6, 8)
    keep = column_budget(cols, x0, 3)
    assert set(np.flatnonzero(x0)) <= set(keep.tolist())
    for v in range(6):
        mine = np.flatnonzero(cols.veh == v)
        cheapest = mine[np.lexsort((mine, cols.cost[mine]))][:3]
        kept = set(keep.tolist()) & set(mine.tolist())
        assert set(cheapest.tolist()) <= kept
        assert kept - set(cheapest.tolist()) <= set(np.flatnonzero(x0).tolist())
    assert column_budget(cols, x0, 0).tolist() == list(range(len(cols)))


def test_column_budget_in_dispatch_is_counted(monkeypatch):
    from sumo_ridepool.dispatch.rtv import dispatcher as dispatcher_mod
    from sumo_ridepool.dispatch.rtv.ilp import column_budget

    seen = []

    def budget(cols, x0, k):
        keep = column_budget(cols, x0, k)
        seen.append((cols.veh.copy(), keep))
        return keep

    net, snap = _dense()
    monkeypatch.setattr(dispatcher_mod, "column_budget", budget)
    res = RTVDispatcher(context(net, ilp_max_columns_per_vehicle=2)).dispatch(snap)
    (veh, keep), = seen  # the budget hits: vehicles with a column left out of the ILP
    kept = set(keep.tolist())
    left_out = {int(veh[j]) for j in range(len(veh)) if j not in kept}
    assert res.stats["ilp_column_budget_hits"] == len(left_out) > 0
    full = RTVDispatcher(context(net)).dispatch(snap)
    assert res.stats["ilp_columns_cut"] > 0 and res.stats["ilp_column_budget_hits"] > 0
    assert full.stats["ilp_columns_cut"] == 0
    assert res.stats["ilp_vars"] == full.stats["ilp_vars"] - res.stats["ilp_columns_cut"]
    # never worse than the greedy warm start over every column
    assert res.stats["ilp_objective"] <= res.stats["ilp_greedy_objective"] + 1e-9


@pytest.mark.parametrize("compiled", [True, False])
def test_compiled_prefilter_equals_numpy_form(compiled):
    from sumo_ridepool.dispatch.rtv.epoch import build_epoch
    from sumo_ridepool.dispatch.rtv.rv import prefilter, prefilter_numpy

    net = grid(5, seed=1)
    snap = random_snapshot(net, 12, 30, seed=4)
    ep = build_epoch(snap, net, context(net).costs)
    v1, q1 = prefilter(ep, compiled=compiled)
    v2, q2 = prefilter_numpy(ep)
    assert 0 < len(v1) < ep.n_vehicles * ep.n_pool
    np.testing.assert_array_equal(v1, v2)
    np.testing.assert_array_equal(q1, q2)


@pytest.mark.parametrize("compiled", [True, False])
def test_compiled_prefilter_equals_numpy_form_where_every_constraint_binds(compiled):
    """Seats, the drop-off window and a request not yet made bind, not only the pickup window:
    each one alone refuses some pair, and the two forms still agree pair by pair."""
    from sumo_ridepool.dispatch.rtv.epoch import build_epoch
    from sumo_ridepool.dispatch.rtv.rv import prefilter, prefilter_numpy

    net = grid(5, seed=2)
    snap = random_snapshot(net, 12, 40, seed=7)
    ep = build_epoch(snap, net, context(net).costs)
    rng = np.random.default_rng(3)
    pool, fleet, road = ep.arrays.pool, ep.arrays.fleet, ep.arrays.road
    nq, nv = ep.n_pool, ep.n_vehicles
    pool.passengers[:] = rng.integers(1, 4, nq)
    fleet.capacity[:] = rng.integers(1, 4, nv)
    # the drop-off window: tight for a third of the requests
    tight = rng.random(nq) < 0.35
    pool.latest_dropoff_s[tight] = (pool.latest_pickup_s[tight]
                                    - rng.uniform(0, 0.5, tight.sum()) * pool.direct_s[tight])
    # requests made later than some vehicles could be there (reach = request time)
    late = rng.random(nq) < 0.3
    pool.request_s[late] += rng.uniform(0, 200, late.sum())
    v1, q1 = prefilter(ep, compiled=compiled)
    v2, q2 = prefilter_numpy(ep)
    np.testing.assert_array_equal(v1, v2)
    np.testing.assert_array_equal(q1, q2)
    # every constraint is the only reason for refusing some pair
    o = pool.origin
    leg = (road.times[fleet.start_node[None, :], road.edge_from[o][:, None]].astype(float)
           + road.edge_time[o][:, None])
    leg[(fleet.start_edge[None, :] == o[:, None]) & fleet.stop_here_ok[None, :]] = 0.0
    reach = np.maximum(fleet.start_s[None, :] + leg, pool.request_s[:, None])
    pick = reach <= pool.latest_pickup_s[:, None]
    drop = reach + (pool.min_detour_s + pool.direct_s)[:, None] <= pool.latest_dropoff_s[:, None]
    seat = pool.passengers[:, None] <= fleet.capacity[None, :]
    assert (~seat & pick & drop).any() and (seat & pick & ~drop).any()
    assert (seat & ~pick & drop).any()
    waited = pool.request_s[:, None] > fleet.start_s[None, :] + leg  # reach = the request time
    assert (waited & seat & pick & drop).any()
    assert 0 < len(v1) < nv * nq


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_lexsort_by_stable_sorts_is_numpys(seed):
    """The dispatcher's lexsort (one stable sort per key, 16-bit integer keys by radix) gives
    np.lexsort's permutation: small and large integers, negatives (-1 padding), floats with
    ties, -0.0 and NaN, bools, one key and none of length."""
    from sumo_ridepool.dispatch.rtv.sorting import lexsort

    rng = np.random.default_rng(seed)
    n = 5000
    small = rng.integers(-1, 40, n)  # fits int16: radix
    big = rng.integers(0, 100_000, n)  # does not: merge sort on int64
    veh = rng.integers(0, 300, n).astype(np.int32)
    flt = rng.integers(0, 50, n) * 0.5
    flt[rng.random(n) < 0.05] = np.nan
    flt[rng.random(n) < 0.05] = -0.0
    flag = rng.random(n) < 0.5
    for keys in [(flt, veh), (small, big, veh), (big,), (flag, small), (flt,),
                 (np.arange(n), flt, veh), (small, np.full(n, 70_000))]:
        assert lexsort(keys).tolist() == np.lexsort(keys).tolist()
    empty = np.zeros(0, dtype=np.int64)
    assert lexsort((empty, empty)).tolist() == []
    with pytest.raises(ValueError, match="differ in length"):
        lexsort((small, big[:10]))
