"""RV graph: request-vehicle feasibility, request-request shareability, optional pruning.

* Prefilter (numpy, all requests x all vehicles at once): the vehicle must reach the origin
  (after its fixed prefix) by the request's latest pickup and have the seats.
* Request-vehicle edge ``(r, v)``: the trip ``{r}`` has a feasible route for ``v`` (on-board
  and fixed requests included), found by the route search; its cost is the Eq. 6 cost of that
  trip. With ``max_vehicles_per_request = k > 0`` only the ``k`` cheapest vehicles of every
  request are kept (plus the request's current vehicle, for stability of reassignment).
* Reach bound (exact, before any route search): for a vehicle with an empty plan the
  single-request trip's cost grows strictly with its pickup time, which the prefilter has
  already computed, so with pruning to ``k`` only the ``k`` idle vehicles of earliest
  pickup (ties: lowest index, plus any within ``REACH_TIE_S``) can be among a request's
  ``k`` cheapest; the others are dropped unrouted (``rv_reach_dropped``) and still counted
  as feasible and pruned for the rejection reasons. It applies when no hook adjusts the
  routes' costs. A cold epoch (the whole fleet idle) so routes ``k`` idle vehicles per
  request instead of every one in reach.
* Request-request edge ``(a, b)``: a vehicle appearing at the first origin at ``now`` could
  serve both (any of the 6 orders of the two pickups and drop-offs, windows only). It is a
  necessary condition for any vehicle to serve the pair, so using it to filter pairs is exact.
"""

from __future__ import annotations

import numpy as np

from ._jit import HAVE_NUMBA, njit, pure
from .arrays import RoadArrays
from .epoch import Epoch
from .reasons import RVCounts, rv_counts
from .routing import Routed, Router

#: Idle vehicles whose pickup time is within this (s) of the ``k``-th earliest are kept too
#: (a float rounding of the costs can reorder near-ties; this keeps the bound exact).
REACH_TIE_S = 1e-6


@njit
def _prefilter(pool, fleet, road, fill, out_v, out_q):
    """Count (``fill`` False) or write the pairs that pass the prefilter, ``q``-major.

    ``pool``, ``fleet``, ``road``: :class:`~.arrays.PoolArrays`, :class:`~.arrays.FleetArrays`,
    :class:`~.arrays.RoadArrays`.
    """
    times, efrom, etime = road.times, road.edge_from, road.edge_time
    v_sn, v_se, v_sok = fleet.start_node, fleet.start_edge, fleet.stop_here_ok
    v_t0, v_cap = fleet.start_s, fleet.capacity
    n = 0
    for q in range(len(pool.origin)):
        o = pool.origin[q]
        fo = efrom[o]
        treq, lp, ld = pool.request_s[q], pool.latest_pickup_s[q], pool.latest_dropoff_s[q]
        min_ride = pool.min_detour_s[q] + pool.direct_s[q]
        for v in range(len(v_sn)):
            if pool.passengers[q] > v_cap[v]:
                continue
            leg = 0.0 if v_se[v] == o and v_sok[v] else np.float64(times[v_sn[v], fo]) + etime[o]
            reach = max(v_t0[v] + leg, treq)
            if reach <= lp and reach + min_ride <= ld:
                if fill:
                    out_v[n] = v
                    out_q[n] = q
                n += 1
    return n


def prefilter(ep: Epoch, *, compiled: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Candidate pairs ``(veh, q)`` (sorted by ``q`` then ``veh``).

    The vehicle must reach the origin (after its fixed prefix) by the latest pickup, be able
    to drop off in time from there and have the seats. Compiled (one pass over the pairs, no
    ``nq x nv`` temporaries); ``compiled=False`` runs the same source in plain Python.
    """
    nq = ep.n_pool
    if nq == 0 or ep.n_vehicles == 0:
        z = np.zeros(0, dtype=np.int64)
        return z, z
    fn = _prefilter if compiled else pure(_prefilter)
    arrays = ep.arrays
    z = np.zeros(0, dtype=np.int64)
    n = fn(arrays.pool, arrays.fleet, arrays.road, False, z, z)
    out_v = np.empty(n, dtype=np.int64)
    out_q = np.empty(n, dtype=np.int64)
    fn(arrays.pool, arrays.fleet, arrays.road, True, out_v, out_q)
    return out_v, out_q


def prefilter_numpy(ep: Epoch) -> tuple[np.ndarray, np.ndarray]:
    """The vectorised numpy form of :func:`prefilter` (reference for the tests)."""
    nq = ep.n_pool
    if nq == 0 or ep.n_vehicles == 0:
        z = np.zeros(0, dtype=np.int64)
        return z, z
    road, fleet, pool = ep.arrays.road, ep.arrays.fleet, ep.arrays.pool
    o = pool.origin
    leg = (road.times[fleet.start_node[None, :], road.edge_from[o][:, None]].astype(np.float64)
           + road.edge_time[o][:, None])
    here = (fleet.start_edge[None, :] == o[:, None]) & fleet.stop_here_ok[None, :]
    leg[here] = 0.0
    reach = fleet.start_s[None, :] + leg
    reach = np.maximum(reach, pool.request_s[:, None])
    ok = reach <= pool.latest_pickup_s[:, None]
    ok &= reach + (pool.min_detour_s + pool.direct_s)[:, None] <= pool.latest_dropoff_s[:, None]
    ok &= pool.passengers[:, None] <= fleet.capacity[None, :]
    q, v = np.nonzero(ok)
    return v.astype(np.int64), q.astype(np.int64)


def rv_edges(ep: Epoch, router: Router, k_keep: int, *, compiled: bool = True
             ) -> tuple[Routed, dict[str, int], RVCounts]:
    """Feasible single-request trips, pruned to the ``k_keep`` cheapest vehicles per request.

    Returns
    -------
    routed, stats, counts
        The kept size-1 trips (sorted by vehicle, then request), counts, and the per-request
        counts that explain rejections (:mod:`~sumo_ridepool.dispatch.rtv.reasons`).
    """
    veh_all, q_all = prefilter(ep, compiled=compiled)
    n_cand = len(veh_all)
    unrouted = np.zeros(n_cand, dtype=bool)
    if k_keep > 0 and router.plain_costs:
        unrouted = ~reach_bound(ep, veh_all, q_all, k_keep)
    veh, q = veh_all[~unrouted], q_all[~unrouted]
    routed = router.route(veh, np.arange(len(veh) + 1, dtype=np.int64), q)
    feas = np.flatnonzero(np.isfinite(routed.tot))
    feas_all = feas
    n_feas = len(feas) + int(unrouted.sum())
    if k_keep > 0 and n_feas:
        fv = routed.veh[feas]
        fq = routed.req[feas]
        cost = routed.tot[feas] - router.base_tot[fv]
        # rank within each request by (cost, vehicle)
        order = np.lexsort((fv, cost, fq))
        fq_s = fq[order]
        starts = np.flatnonzero(np.r_[True, fq_s[1:] != fq_s[:-1]])
        rank = np.arange(len(order)) - np.repeat(starts, np.diff(np.r_[starts, len(order)]))
        keep = rank < k_keep
        keep |= fv[order] == ep.arrays.pool.current_vehicle[fq_s]
        feas = feas[order[keep]]
    feas = feas[np.lexsort((routed.req[feas], routed.veh[feas]))]
    kept = routed.take(feas)
    stats: dict[str, int] = {"n_rv_candidates": n_cand, "n_rv_feasible": n_feas,
                             "n_rv_edges": len(kept), "rv_reach_dropped": int(unrouted.sum())}
    counts = rv_counts(ep, q, routed, feas_all, np.sort(feas), router.base_tot,
                       unrouted=(veh_all[unrouted], q_all[unrouted]), cand_q=q_all)
    return kept, stats, counts


def empty_plan(ep: Epoch) -> np.ndarray:
    """``(n_vehicles,)`` bool: no fixed prefix and no base drop-off (an idle, empty vehicle)."""
    nb = np.diff(ep.arrays.base.ptr)
    return (nb == 0) & np.fromiter((not p for p in ep.prefix), dtype=bool,
                                   count=ep.n_vehicles)


def reach_bound(ep: Epoch, veh: np.ndarray, q: np.ndarray, k: int) -> np.ndarray:
    """Which prefilter pairs to route: every pair of a vehicle with a plan, and per request
    the ``k`` empty vehicles of earliest pickup (ties: lowest index, and every one within
    :data:`REACH_TIE_S` of the ``k``-th). Exact for the ``k``-cheapest pruning when no hook
    adjusts the costs (module docstring)."""
    keep = np.ones(len(veh), dtype=bool)
    empty = empty_plan(ep)[veh]
    if not empty.any():
        return keep
    road, fleet, pool = ep.arrays.road, ep.arrays.fleet, ep.arrays.pool
    ie = np.flatnonzero(empty)
    v, r = veh[ie], q[ie]
    o = pool.origin[r]
    leg = road.times[fleet.start_node[v], road.edge_from[o]].astype(np.float64) + \
        road.edge_time[o]
    leg[(fleet.start_edge[v] == o) & fleet.stop_here_ok[v]] = 0.0
    dep = np.maximum(fleet.start_s[v] + leg, pool.request_s[r])
    order = np.lexsort((v, dep, r))
    rs = r[order]
    starts = np.flatnonzero(np.r_[True, rs[1:] != rs[:-1]])
    count = np.diff(np.r_[starts, len(rs)])
    rank = np.arange(len(rs)) - np.repeat(starts, count)
    # the k-th earliest pickup of each request (its last one if it has fewer)
    kth = dep[order][np.repeat(starts + np.minimum(count, k) - 1, count)]
    drop = (rank >= k) & (dep[order] > kth + REACH_TIE_S)
    keep[ie[order[drop]]] = False
    return keep


#: Rows of the shareability matrix per thread task (:func:`shareable` with ``threads > 1``).
SHARE_CHUNK = 256


@njit
def _loc(road, a, b):
    """``Network.loc_time(a, b)`` as float64 (the float32 sum of ``Network.loc_times``;
    ``road`` holds the network's own float32 arrays)."""
    if a == b:
        return 0.0
    return np.float64(road.times[road.edge_to[a], road.edge_from[b]] + road.edge_time[b])


@njit
def _share_rows(pool, road, now, r0, r1, out):
    """Rows ``r0:r1`` of "``a`` first" shareability (``out[a, b]``: ``a`` picked up first):
    the arithmetic of :func:`shareable_numpy`, one pair at a time, no ``nq x nq`` float
    temporaries. ``pool``: :class:`~.arrays.PoolArrays`; ``road``: the network's arrays."""
    o, d = pool.origin, pool.destination
    treq, lp, ld = pool.request_s, pool.latest_pickup_s, pool.latest_dropoff_s
    nq = len(o)
    for a in range(r0, r1):
        ta = max(now, treq[a])
        if not ta <= lp[a]:
            continue
        t_da3 = ta + _loc(road, o[a], d[a])
        for b in range(nq):
            if b == a:
                continue
            db = _loc(road, o[b], d[b])
            tb = max(ta + _loc(road, o[a], o[b]), treq[b])
            ok = False
            if tb <= lp[b]:
                # order 1: oa ob da db ; order 2: oa ob db da
                t_da1 = tb + _loc(road, o[b], d[a])
                ok = t_da1 <= ld[a] and t_da1 + _loc(road, d[a], d[b]) <= ld[b]
                if not ok:
                    t_db2 = tb + db
                    ok = t_db2 <= ld[b] and t_db2 + _loc(road, d[b], d[a]) <= ld[a]
            if not ok and t_da3 <= ld[a]:
                # order 3: oa da ob db (sequential)
                t_ob3 = max(t_da3 + _loc(road, d[a], o[b]), treq[b])
                ok = t_ob3 <= lp[b] and t_ob3 + db <= ld[b]
            out[a, b] = ok


def shareable(ep: Epoch, *, compiled: bool = True, threads: int = 1) -> np.ndarray:
    """``(nq, nq)`` bool: pairs some vehicle could serve together (symmetric, diagonal False).

    Compiled: one pass over the pairs (:func:`_share_rows`), in chunks of
    :data:`SHARE_CHUNK` rows on ``threads`` threads (the kernel holds no GIL; every row is
    independent, so the result does not depend on the thread count). ``compiled=False`` (or
    no numba): the numpy form :func:`shareable_numpy`, which gives the same matrix.
    """
    nq = ep.n_pool
    if nq < 2:
        return np.zeros((nq, nq), dtype=bool)
    if not (compiled and HAVE_NUMBA):
        return shareable_numpy(ep)
    net = ep.net
    road = RoadArrays(times=net.times, edge_from=net.edge_from, edge_to=net.edge_to,
                      edge_time=net.edge_time)
    pool, now = ep.arrays.pool, float(ep.now)
    a_first = np.zeros((nq, nq), dtype=bool)
    if threads > 1 and nq > SHARE_CHUNK:
        from concurrent.futures import ThreadPoolExecutor

        def run(r0: int) -> None:
            _share_rows(pool, road, now, r0, min(r0 + SHARE_CHUNK, nq), a_first)

        with ThreadPoolExecutor(max_workers=threads) as ex:
            list(ex.map(run, range(0, nq, SHARE_CHUNK)))
    else:
        _share_rows(pool, road, now, 0, nq, a_first)
    return a_first | a_first.T


def shareable_numpy(ep: Epoch) -> np.ndarray:
    """The vectorised numpy form of :func:`shareable` (reference for the tests; ``nq x nq``
    float temporaries)."""
    nq = ep.n_pool
    if nq < 2:
        return np.zeros((nq, nq), dtype=bool)
    net = ep.net
    pool = ep.arrays.pool
    o, d = pool.origin, pool.destination
    l_oo = net.loc_times(o[:, None], o[None, :]).astype(np.float64)
    l_od = net.loc_times(o[:, None], d[None, :]).astype(np.float64)
    l_do = net.loc_times(d[:, None], o[None, :]).astype(np.float64)
    l_dd = net.loc_times(d[:, None], d[None, :]).astype(np.float64)
    treq, lp, ld = pool.request_s, pool.latest_pickup_s, pool.latest_dropoff_s
    direct = np.diag(l_od)
    col = slice(None), None  # a along rows
    row = None, slice(None)  # b along columns
    # a first: pickup a at max(now, treq_a)
    ta = np.maximum(ep.now, treq)[col]
    ok_a = ta <= lp[col]
    # o_a -> o_b
    tb = np.maximum(ta + l_oo, treq[row])
    ok_b = tb <= lp[row]
    # order 1: oa ob da db ; order 2: oa ob db da
    t_da1 = tb + l_od.T  # o_b -> d_a: l_od[b, a]
    t_db1 = t_da1 + l_dd  # d_a -> d_b
    o1 = (t_da1 <= ld[col]) & (t_db1 <= ld[row])
    t_db2 = tb + direct[row]
    t_da2 = t_db2 + l_dd.T  # d_b -> d_a
    o2 = (t_db2 <= ld[row]) & (t_da2 <= ld[col])
    # order 3: oa da ob db (sequential)
    t_da3 = ta + direct[col]
    t_ob3 = np.maximum(t_da3 + l_do, treq[row])
    t_db3 = t_ob3 + direct[row]
    o3 = (t_da3 <= ld[col]) & (t_ob3 <= lp[row]) & (t_db3 <= ld[row])
    a_first = ok_a & ((ok_b & (o1 | o2)) | o3)
    share = a_first | a_first.T
    np.fill_diagonal(share, False)
    return share
