"""Route-search kernels: the cost-minimising stop order of many (vehicle, trip) pairs at once.

Numba-compiled when numba is importable (see :mod:`._jit`), plain Python otherwise; both run
the same source and give identical results. Their inputs and outputs are the named tuples of
:mod:`.arrays` (``arrays``: :class:`~.arrays.EpochArrays`, ``tasks``: :class:`~.arrays.Tasks`,
``adj``: :class:`~.arrays.Adjustment`, ``stops``: :class:`~.arrays.Stops`).

Layout of one *task* (a vehicle ``v`` and a trip ``T``)
-------------------------------------------------------
The vehicle starts, at time ``fleet.start_s[v]``, from a *start*: either its position
(``start_node`` = the next node, ``start_edge`` = its edge, ``stop_here_ok``, ``start_s`` =
now + offset) or the end of its *fixed prefix* (the stops of its plan up to and including its
fixed next pickup, which no search may change). The *free stops* of the task, numbered
``0..n-1``, are

* ``0..nb-1``: the vehicle's base drop-offs that follow the prefix (on-board requests and the
  fixed request), in the order of the current plan; their pickup time is known
  (``base.pickup_s``);
* ``nb + 2j`` / ``nb + 2j + 1``: pickup / drop-off of the ``j``-th request of ``T``.

An *order* is a permutation of ``0..n-1`` with every pickup before its drop-off. Its cost
``F`` is the one of :mod:`sumo_ridepool.costs` (waiting + detour of every request with a stop
in the route or on board, plus ``p_O`` x route duration) evaluated from the prefix state, with
one extension: a pickup never happens before the request time (the vehicle waits), which only
matters for artificial future requests. ``tot = F + adjustment`` where the adjustment is
``adj.values[node]`` at the route's last node (``adj.mode`` 1) or idle node (2), 0 if
``adj.mode`` is 0.

Exhaustive search is an iterative depth-first search with capacity/time-window feasibility
pruning and an exact branch-and-bound (every remaining term has a lower bound that only grows
with time). Ties keep the first order found (lexicographic in stop numbers): deterministic.
Tasks with more than ``max_exh`` free stops use cheapest insertion of the trip's requests, one
after the other in trip order, into the base drop-offs.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._jit import njit
from .arrays import Adjustment, Start, Stops

# A variable that starts at a constant and is passed to another kernel starts as ``np.int64(c)``
# (not ``c``): numba's type inference would also compile the callee for the literal ``c``, a
# second specialisation of it on the first run.

#: Slack of the branch-and-bound ($, ~0.015 s of detour): above float32 rounding of the travel
#: times, far below any real cost difference.
BOUND_EPS = 1e-5


@njit
def leg_time(road, prev, e, start_node, start_edge, stop_here_ok):
    """Seconds from the previous stop's edge ``prev`` (``-1``: the start) to a stop on ``e``.

    ``road``: :class:`~.arrays.RoadArrays`; the start is ``start_node`` / ``start_edge`` /
    ``stop_here_ok`` (see :class:`~.arrays.FleetArrays`).
    """
    if prev < 0:
        if e == start_edge and stop_here_ok:
            return 0.0
        return np.float64(road.times[start_node, road.edge_from[e]]) + road.edge_time[e]
    if e == prev:
        return 0.0
    return np.float64(road.times[road.edge_to[prev], road.edge_from[e]]) + road.edge_time[e]


@njit
def scratch_stops(stop_ptr):
    """A :class:`~.arrays.Stops` large enough for every task of ``stop_ptr`` (at least 1)."""
    maxs = 1
    for k in range(len(stop_ptr) - 1):
        maxs = max(maxs, stop_ptr[k + 1] - stop_ptr[k])
    return Stops(np.empty(maxs, dtype=np.int64), np.empty(maxs, dtype=np.bool_),
                 np.empty(maxs, dtype=np.int64), np.empty(maxs), np.empty(maxs),
                 np.empty(maxs), np.empty(maxs), np.empty(maxs, dtype=np.int64),
                 np.empty(maxs))


@njit
def vehicle_start(arrays, v):
    """The :class:`~.arrays.Start` of vehicle ``v``."""
    fleet = arrays.fleet
    return Start(fleet.start_s[v], fleet.empty_end_s[v], fleet.start_node[v],
                 fleet.start_edge[v], fleet.stop_here_ok[v], fleet.load[v], fleet.capacity[v],
                 fleet.prefix_cost[v], fleet.last_node[v], fleet.idle_node[v], arrays.now_s,
                 arrays.wait_cost, arrays.detour_cost, arrays.operator_cost)


@njit
def assemble(base, pool, tasks, k, stops):
    """Fill ``stops`` with the free stops of task ``k`` (``base``, ``pool``:
    :class:`~.arrays.BaseDropoffs`, :class:`~.arrays.PoolArrays`); return their number."""
    v = tasks.vehicle[k]
    n = 0
    for i in range(base.ptr[v], base.ptr[v + 1]):
        stops.edge[n] = base.edge[i]
        stops.pickup[n] = False
        stops.passengers[n] = base.passengers[i]
        stops.request_s[n] = 0.0
        stops.direct_s[n] = base.direct_s[i]
        stops.deadline_s[n] = base.deadline_s[i]
        stops.pickup0_s[n] = base.pickup_s[i]
        stops.partner[n] = -1
        stops.min_detour_s[n] = 0.0
        n += 1
    for jj in range(tasks.req_ptr[k], tasks.req_ptr[k + 1]):
        q = tasks.req[jj]
        stops.edge[n] = pool.origin[q]
        stops.pickup[n] = True
        stops.passengers[n] = pool.passengers[q]
        stops.request_s[n] = pool.request_s[q]
        stops.direct_s[n] = pool.direct_s[q]
        stops.deadline_s[n] = pool.latest_pickup_s[q]
        stops.pickup0_s[n] = 0.0
        stops.partner[n] = n + 1
        stops.min_detour_s[n] = 0.0
        stops.edge[n + 1] = pool.destination[q]
        stops.pickup[n + 1] = False
        stops.passengers[n + 1] = pool.passengers[q]
        stops.request_s[n + 1] = pool.request_s[q]
        stops.direct_s[n + 1] = pool.direct_s[q]
        stops.deadline_s[n + 1] = pool.latest_dropoff_s[q]
        stops.pickup0_s[n + 1] = 0.0
        stops.partner[n + 1] = n
        stops.min_detour_s[n + 1] = pool.min_detour_s[q]
        n += 2
    return n


@njit
def route_adjust(seq, m, lastfull, stops, road, adj, last_node, idle_node):
    """Adjustment of a complete order ``seq[:m]``: ``adj.values`` at its last or idle node.

    ``lastfull``: position of the last stop after which the vehicle is full (``-1``: never);
    ``last_node`` / ``idle_node``: the vehicle's LN / IN without free stops.
    """
    if adj.mode == 0:
        return 0.0
    vals = adj.values
    eto = road.edge_to
    if m == 0:
        if adj.mode == 2 and idle_node >= 0:
            return vals[idle_node]
        return vals[last_node]
    if adj.mode == 1:
        return vals[eto[stops.edge[seq[m - 1]]]]
    if lastfull >= 0:
        j = lastfull + 1
        if j >= m:
            j = m - 1
        return vals[eto[stops.edge[seq[j]]]]
    if idle_node >= 0:
        return vals[idle_node]
    return vals[eto[stops.edge[seq[0]]]]


@njit
def eval_seq(seq, m, stops, pu, road, start, adj):
    """Evaluate the order ``seq[:m]`` of a task from ``start`` (``pu``: scratch of pickup
    times); return ``(tot, F, duration)``, ``tot = inf`` if infeasible."""
    inf = np.inf
    now = start.now_s
    o_s = start.operator_cost
    tempty = start.empty_end_s
    ln = start.last_node
    idle = start.idle_node
    lastfull = np.int64(-1)
    if m == 0:
        f = start.prefix_cost + o_s * (tempty - now)
        return f + route_adjust(seq, m, lastfull, stops, road, adj, ln, idle), f, tempty - now
    w_s = start.wait_cost
    v_s = start.detour_cost
    sn = start.start_node
    se = start.start_edge
    sok = start.stop_here_ok
    cap = start.capacity
    t = start.start_s
    prev = np.int64(-1)
    load = start.load
    cost = start.prefix_cost
    for i in range(m):
        c = seq[i]
        a = t + leg_time(road, prev, stops.edge[c], sn, se, sok)
        if a > stops.deadline_s[c]:
            return inf, inf, inf
        if stops.pickup[c]:
            load += stops.passengers[c]
            if load > cap:
                return inf, inf, inf
            dep = max(stops.request_s[c], a)
            cost += w_s * (dep - stops.request_s[c])
            pu[c] = dep
        else:
            p = stops.partner[c]
            pt = pu[p] if p >= 0 else stops.pickup0_s[c]
            load -= stops.passengers[c]
            dep = a
            cost += v_s * (a - pt - stops.direct_s[c])
        if load >= cap:
            lastfull = i
        t = dep
        prev = stops.edge[c]
    f = cost + o_s * (t - now)
    return f + route_adjust(seq, m, lastfull, stops, road, adj, ln, idle), f, t - now


class DfsPath(NamedTuple):
    """Scratch of :func:`dfs`: the partial order at each depth ``d`` (``n + 1`` entries)."""

    #: departure time, edge, load, cost and last-full position after depth ``d``
    tt: np.ndarray
    ee: np.ndarray
    ll: np.ndarray
    cc: np.ndarray
    lf: np.ndarray
    #: the free stop chosen at each depth; which stops are used; their pickup times
    choice: np.ndarray
    used: np.ndarray
    pu: np.ndarray


@njit
def _extend(d, c, p, stops, road, start, path):
    """Serve free stop ``c`` (partner ``p``) after depth ``d``: ``(ok, dep, load, cost)``."""
    a = path.tt[d] + leg_time(road, path.ee[d], stops.edge[c], start.start_node,
                              start.start_edge, start.stop_here_ok)
    dep = 0.0
    newload = path.ll[d]
    cost = 0.0
    ok = a <= stops.deadline_s[c]
    if ok:
        if stops.pickup[c]:
            newload = path.ll[d] + stops.passengers[c]
            if newload > start.capacity:
                ok = False
            else:
                dep = max(stops.request_s[c], a)
                cost = path.cc[d] + start.wait_cost * (dep - stops.request_s[c])
        else:
            newload = path.ll[d] - stops.passengers[c]
            pt = path.pu[p] if p >= 0 else stops.pickup0_s[c]
            dep = a
            cost = path.cc[d] + start.detour_cost * (a - pt - stops.direct_s[c])
    return ok, dep, newload, cost


@njit
def _rest_ok(n, c, dep, cost, stops, start, adj_min, path, mode, best):
    """Can every stop not yet used still be served after leaving ``c`` at ``dep``; in mode 0
    also: can the order still beat ``best`` (the lower bound)."""
    w_s = start.wait_cost
    v_s = start.detour_cost
    used = path.used
    lb = cost + start.operator_cost * (dep - start.now_s) + adj_min
    for i in range(n):
        if used[i] or i == c:
            continue
        if dep > stops.deadline_s[i]:
            return False
        if mode == 0:
            if stops.pickup[i]:
                if dep > stops.request_s[i]:
                    lb += w_s * (dep - stops.request_s[i])
            else:
                pi = stops.partner[i]
                if pi < 0:
                    lb += v_s * (dep - stops.pickup0_s[i] - stops.direct_s[i])
                elif pi == c:
                    lb += v_s * stops.min_detour_s[i]
                elif used[pi]:
                    x = dep - path.pu[pi] - stops.direct_s[i]
                    lb += v_s * (max(stops.min_detour_s[i], x))
                else:
                    lb += v_s * stops.min_detour_s[i]
    return not (mode == 0 and lb > best + BOUND_EPS)


@njit
def _next_choice(d, n, stops, road, start, adj_min, mode, best, path):
    """The next feasible free stop for depth ``d`` after ``path.choice[d]``:
    ``(c, dep, load, cost)``, ``c = n`` if there is none."""
    used = path.used
    c = path.choice[d] + 1
    while c < n:
        if not used[c]:
            p = stops.partner[c]
            if stops.pickup[c] or p < 0 or used[p]:
                ok, dep, newload, cost = _extend(d, c, p, stops, road, start, path)
                if ok and d + 1 < n:
                    ok = _rest_ok(n, c, dep, cost, stops, start, adj_min, path, mode, best)
                if ok:
                    return c, dep, newload, cost
        c += 1
    return n, 0.0, path.ll[d], 0.0


@njit
def _record_best(n, tot, f, dur, choice, best_order, acc):
    """Mode 0: keep the order if it is the best so far (``acc`` = best tot, F, duration)."""
    if tot < acc[0]:
        acc[0] = tot
        acc[1] = f
        acc[2] = dur
        for i in range(n):
            best_order[i] = choice[i]


@njit
def _record_order(n, count, tot, f, dur, choice, e_orders, e_f, e_dur, acc):
    """Mode 2: write the ``count``-th feasible order and its F / duration."""
    for i in range(n):
        e_orders[count * n + i] = choice[i]
    e_f[count] = f
    e_dur[count] = dur
    acc[0] = min(acc[0], tot)


@njit
def dfs(n, stops, road, start, adj, mode, best_order, e_orders, e_f, e_dur):
    """Exhaustive search over the orders of the ``n`` free stops of a task from ``start``.

    ``mode`` 0: best order by ``tot`` (branch-and-bound) into ``best_order``; returns
    ``(tot, F, duration, 1 or 0)``. ``mode`` 1: count the feasible orders (4th value).
    ``mode`` 2: also write the ``i``-th feasible order into ``e_orders[i * n : (i + 1) * n]``
    and its ``F`` / duration into ``e_f[i]`` / ``e_dur[i]``.

    Stages per step: the next feasible stop at the current depth (:func:`_next_choice`, which
    serves it with :func:`_extend` and checks the rest with :func:`_rest_ok`), then either a
    complete order (:func:`_record_best` / :func:`_record_order`) or one level deeper.
    """
    inf = np.inf
    now = start.now_s
    o_s = start.operator_cost
    cap = start.capacity
    ln = start.last_node
    idle = start.idle_node
    if n == 0:
        f = start.prefix_cost + o_s * (start.empty_end_s - now)
        tot = f + route_adjust(best_order, n, np.int64(-1), stops, road, adj, ln, idle)
        if mode == 2:
            e_f[0] = f
            e_dur[0] = start.empty_end_s - now
        return tot, f, start.empty_end_s - now, 1
    path = DfsPath(tt=np.empty(n + 1), ee=np.empty(n + 1, dtype=np.int64),
                   ll=np.empty(n + 1, dtype=np.int64), cc=np.empty(n + 1),
                   lf=np.empty(n + 1, dtype=np.int64), choice=np.empty(n + 1, dtype=np.int64),
                   used=np.zeros(n, dtype=np.bool_), pu=np.zeros(n))
    choice, used = path.choice, path.used
    path.tt[0] = start.start_s
    path.ee[0] = -1
    path.ll[0] = start.load
    path.cc[0] = start.prefix_cost
    path.lf[0] = -1
    acc = np.full(3, inf)  # best tot, its F and duration
    count = 0
    d = 0
    choice[0] = -1
    while d >= 0:
        c, dep, newload, cost = _next_choice(d, n, stops, road, start, adj.minimum, mode,
                                             acc[0], path)
        if c == n:
            d -= 1
            if d >= 0:
                used[choice[d]] = False
            continue
        choice[d] = c
        used[c] = True
        path.tt[d + 1] = dep
        path.ee[d + 1] = stops.edge[c]
        path.ll[d + 1] = newload
        path.cc[d + 1] = cost
        path.lf[d + 1] = d if newload >= cap else path.lf[d]
        if stops.pickup[c]:
            path.pu[c] = dep
        if d + 1 == n:
            f = cost + o_s * (dep - now)
            tot = f + route_adjust(choice, n, path.lf[n], stops, road, adj, ln, idle)
            if mode == 0:
                _record_best(n, tot, f, dep - now, choice, best_order, acc)
            else:
                if mode == 2:
                    _record_order(n, count, tot, f, dep - now, choice, e_orders, e_f, e_dur,
                                  acc)
                count += 1
            used[c] = False
        else:
            d += 1
            choice[d] = -1
    if mode == 0:
        return acc[0], acc[1], acc[2], 1 if acc[0] < inf else 0
    return acc[0], acc[1], acc[2], count


@njit
def insert_pair(cand, seq, m, i, j, pk, dk):
    """``cand[:m+2] = seq[:i] + [pk] + seq[i:j-1] + [dk] + seq[j-1:m]``."""
    w = 0
    for x in range(i):
        cand[w] = seq[x]
        w += 1
    cand[w] = pk
    w += 1
    for x in range(i, j - 1):
        cand[w] = seq[x]
        w += 1
    cand[w] = dk
    w += 1
    for x in range(j - 1, m):
        cand[w] = seq[x]
        w += 1


@njit
def insertion(n, nb, stops, road, start, adj, best_order):
    """Cheapest insertion of the trip's requests, in trip order, into the ``nb`` base
    drop-offs (``n`` free stops); returns ``(tot, F, duration, 1 or 0)``."""
    inf = np.inf
    seq = np.empty(n, dtype=np.int64)
    cand = np.empty(n, dtype=np.int64)
    pu = np.zeros(n)
    for i in range(nb):
        seq[i] = i
    m = nb
    best = inf
    best_f = inf
    best_dur = inf
    if m == n:
        best, best_f, best_dur = eval_seq(seq, m, stops, pu, road, start, adj)
    while m < n:
        pk = m
        dk = m + 1
        best = inf
        bi = np.int64(-1)
        bj = np.int64(-1)
        for i in range(m + 1):
            for j in range(i + 1, m + 2):
                insert_pair(cand, seq, m, i, j, pk, dk)
                tot, f, dur = eval_seq(cand, m + 2, stops, pu, road, start, adj)
                if tot < best:
                    best = tot
                    best_f = f
                    best_dur = dur
                    bi = i
                    bj = j
        if bi < 0:
            return inf, inf, inf, 0
        insert_pair(cand, seq, m, bi, bj, pk, dk)
        m += 2
        for x in range(m):
            seq[x] = cand[x]
    for x in range(n):
        best_order[x] = seq[x]
    return best, best_f, best_dur, 1 if best < inf else 0


@njit
def search_batch(tasks, arrays, adj, max_exh, out):
    """Best order of every task of ``tasks`` (:class:`~.arrays.Tasks`) into ``out``
    (:class:`~.arrays.SearchOut`): ``tot`` (``inf`` if infeasible), ``cost``, ``duration`` and
    the order in ``order[stop_ptr[k]:stop_ptr[k+1]]`` (free-stop numbers, see the module
    docstring). Exhaustive up to ``max_exh`` free stops, insertion above."""
    stops = scratch_stops(tasks.stop_ptr)
    order = np.empty(len(stops.edge), dtype=np.int64)
    dummy_i = np.empty(0, dtype=np.int64)
    dummy_f = np.empty(0)
    best_mode = np.int64(0)
    base = arrays.base
    for k in range(len(tasks.vehicle)):
        v = tasks.vehicle[k]
        n = assemble(base, arrays.pool, tasks, k, stops)
        start = vehicle_start(arrays, v)
        if n <= max_exh:
            tot, f, dur, ok = dfs(n, stops, arrays.road, start, adj, best_mode, order, dummy_i,
                                  dummy_f, dummy_f)
        else:
            tot, f, dur, ok = insertion(n, base.ptr[v + 1] - base.ptr[v], stops, arrays.road,
                                        start, adj, order)
        out.tot[k] = tot
        out.cost[k] = f
        out.duration[k] = dur
        lo = tasks.stop_ptr[k]
        for i in range(n):
            out.order[lo + i] = order[i] if ok else -1


@njit
def enumerate_batch(tasks, arrays, max_exh, fill, out):
    """Every feasible order of every task (for a generic, route-dependent cost adjustment).

    ``out``: :class:`~.arrays.EnumerateOut`. With ``fill`` False only ``out.count[k]`` is
    written. With ``fill`` True (after a counting call) the ``i``-th feasible order of task
    ``k`` (``n_k`` free stops) is route ``r = route_ptr[k] + i``: its ``F`` and duration are
    ``out.cost[r]`` and ``out.duration[r]``, its stops
    ``out.orders[block_ptr[k] + i * n_k : block_ptr[k] + (i + 1) * n_k]``. Tasks with more
    than ``max_exh`` free stops get the single insertion-heuristic order. No node adjustment.
    """
    stops = scratch_stops(tasks.stop_ptr)
    order = np.empty(len(stops.edge), dtype=np.int64)
    no_adj = Adjustment(np.zeros(1), np.int64(0), np.float64(0.0))
    base = arrays.base
    for k in range(len(tasks.vehicle)):
        v = tasks.vehicle[k]
        n = assemble(base, arrays.pool, tasks, k, stops)
        start = vehicle_start(arrays, v)
        if fill:
            vo = out.orders[out.block_ptr[k]:]
            vf = out.cost[out.route_ptr[k]:]
            vd = out.duration[out.route_ptr[k]:]
        else:
            vo = out.orders
            vf = out.cost
            vd = out.duration
        mode = 1
        if fill:
            mode = 2
        if n <= max_exh:
            _tot, f, dur, cnt = dfs(n, stops, arrays.road, start, no_adj, mode, order, vo, vf, vd)
        else:
            _tot, f, dur, cnt = insertion(n, base.ptr[v + 1] - base.ptr[v], stops, arrays.road,
                                         start, no_adj, order)
            if fill and cnt > 0:
                for i in range(n):
                    vo[i] = order[i]
                vf[0] = f
                vd[0] = dur
        out.count[k] = cnt
