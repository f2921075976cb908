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
with time). Both look ahead with the earliest arrival at every remaining stop: the departure
from the current stop plus the shortest path to it over the task's own legs
(:func:`shortest_legs`, Floyd-Warshall on the table of :func:`leg_table`, so no triangle
inequality of the network's matrix is assumed). Ties keep the first order found
(lexicographic in stop numbers): deterministic, and the same order as without the
look-ahead, which only removes orders that are infeasible or cannot beat the best one.
Tasks with more than ``max_exh`` free stops use cheapest insertion of the trip's requests, one
after the other in trip order, into the base drop-offs.
"""

from __future__ import annotations

import numpy as np

from ._jit import njit
from .arrays import Adjustment, Start, Stops

# A variable that starts at a constant and is passed to another kernel starts as ``np.int64(c)``
# (not ``c``): numba's type inference would also compile the callee for the literal ``c``, a
# second specialisation of it on the first run.

#: Slack of the branch-and-bound ($, ~0.015 s of detour): above float32 rounding of the travel
#: times, far below any real cost difference.
BOUND_EPS = 1e-5
#: Slack of the earliest-arrival bounds (s): above the float64 rounding of sums of legs taken
#: in another order, far below a second.
TIME_EPS = 1e-6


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
def leg_table(n, stops, road, start, legs):
    """``legs[(p + 1) * n + c]``: :func:`leg_time` from free stop ``p`` (``-1``: the start) to
    free stop ``c`` of a task with ``n`` free stops (the same values, read from the network's
    matrix once per pair instead of once per visit of the search)."""
    sn = start.start_node
    se = start.start_edge
    sok = start.stop_here_ok
    edge = stops.edge
    for c in range(n):
        legs[c] = leg_time(road, np.int64(-1), edge[c], sn, se, sok)
    for p in range(n):
        row = (p + 1) * n
        ep = edge[p]
        for c in range(n):
            legs[row + c] = leg_time(road, ep, edge[c], sn, se, sok)


@njit
def shortest_legs(n, legs, near):
    """``near``: the shortest paths over the legs of :func:`leg_table` (Floyd-Warshall on the
    start and the ``n`` free stops), a lower bound on the time from a stop (or the start) to
    another whatever stops are visited in between: it takes no triangle inequality of the
    network's matrix."""
    for x in range((n + 1) * n):
        near[x] = legs[x]
    for k in range(n):
        via = (k + 1) * n
        for p in range(n + 1):
            rp = p * n
            dk = near[rp + k]
            for i in range(n):
                near[rp + i] = min(near[rp + i], dk + near[via + i])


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
def vehicle_start(fleet, v, now_s, wait_cost, detour_cost, operator_cost):
    """The :class:`~.arrays.Start` of vehicle ``v`` (``fleet``: :class:`~.arrays.FleetArrays`;
    the scalars of :class:`~.arrays.EpochArrays`). Not the whole ``EpochArrays``: a call per
    task that takes it costs ~0.2 us (the reference counts of its arrays)."""
    return Start(fleet.start_s[v], fleet.empty_end_s[v], fleet.start_node[v],
                 fleet.start_edge[v], fleet.stop_here_ok[v], fleet.load[v], fleet.capacity[v],
                 fleet.prefix_cost[v], fleet.last_node[v], fleet.idle_node[v], now_s,
                 wait_cost, detour_cost, operator_cost)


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
def eval_seq(seq, m, stops, pu, road, start, adj, legs, n):
    """Evaluate the order ``seq[:m]`` of a task from ``start`` (``pu``: scratch of pickup
    times; ``legs``: the :func:`leg_table` of the task's ``n`` free stops); return
    ``(tot, F, duration)``, ``tot = inf`` if infeasible."""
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
    cap = start.capacity
    t = start.start_s
    row = np.int64(0)  # the leg table's row of the previous stop (0: the start)
    load = start.load
    cost = start.prefix_cost
    for i in range(m):
        c = seq[i]
        a = t + legs[row + c]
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
        row = (c + 1) * n
    f = cost + o_s * (t - now)
    return f + route_adjust(seq, m, lastfull, stops, road, adj, ln, idle), f, t - now


# dfs stays one function on purpose (C901 waived): it is the innermost loop of the route
# search, and splitting it into per-stage kernels (a scratch NamedTuple, helper calls per
# candidate stop) made every route task 2.3x slower: 1.73 -> 3.98 us per task in
# ``python benchmarks/bench_routes.py`` (3.00 us even with numba's inline="always"). The
# same holds for insertion: a kernel called with NamedTuples of arrays (``stops``, ``road``,
# ``start``) costs ~0.1 us a call (its arrays' reference counts), inlined or not, so neither
# calls one per stop or per candidate (route_adjust only with an adjustment).
@njit
def dfs(n, stops, road, start, adj, mode, best_order, e_orders, e_f, e_dur):  # noqa: C901
    """Exhaustive search over the orders of the ``n`` free stops of a task from ``start``.

    ``mode`` 0: best order by ``tot`` (branch-and-bound) into ``best_order``; returns
    ``(tot, F, duration, 1 or 0)``. ``mode`` 1: count the feasible orders (4th value).
    ``mode`` 2: also write the ``i``-th feasible order into ``e_orders[i * n : (i + 1) * n]``
    and its ``F`` / duration into ``e_f[i]`` / ``e_dur[i]``.
    """
    inf = np.inf
    now = start.now_s
    w_s = start.wait_cost
    v_s = start.detour_cost
    o_s = start.operator_cost
    t0 = start.start_s
    tempty = start.empty_end_s
    load0 = start.load
    cap = start.capacity
    cost0 = start.prefix_cost
    ln = start.last_node
    idle = start.idle_node
    adj_min = adj.minimum
    # the stop fields read in the inner loops, bound once (by name)
    s_pick = stops.pickup
    s_pax = stops.passengers
    s_treq = stops.request_s
    s_dir = stops.direct_s
    s_dead = stops.deadline_s
    s_pu0 = stops.pickup0_s
    s_partner = stops.partner
    s_dmin = stops.min_detour_s
    best = inf
    best_f = inf
    best_dur = inf
    count = 0
    if n == 0:
        f = cost0 + o_s * (tempty - now)
        tot = f + route_adjust(best_order, n, np.int64(-1), stops, road, adj, ln, idle)
        if mode == 2:
            e_f[0] = f
            e_dur[0] = tempty - now
        return tot, f, tempty - now, 1
    legs = np.empty((n + 1) * n)
    leg_table(n, stops, road, start, legs)
    near = np.empty((n + 1) * n)
    shortest_legs(n, legs, near)
    tt = np.empty(n + 1)
    ee = np.empty(n + 1, dtype=np.int64)  # leg-table row of the stop at each depth
    ll = np.empty(n + 1, dtype=np.int64)
    cc = np.empty(n + 1)
    lf = np.empty(n + 1, dtype=np.int64)
    choice = np.empty(n + 1, dtype=np.int64)
    used = np.zeros(n, dtype=np.bool_)
    pu = np.zeros(n)
    tt[0] = t0
    ee[0] = 0
    ll[0] = load0
    cc[0] = cost0
    lf[0] = -1
    d = 0
    choice[0] = -1
    while d >= 0:
        c = choice[d] + 1
        found = False
        dep = 0.0
        newload = 0
        cost = 0.0
        while c < n:
            if not used[c]:
                p = s_partner[c]
                if s_pick[c] or p < 0 or used[p]:
                    a = tt[d] + legs[ee[d] + c]
                    ok = a <= s_dead[c]
                    if ok:
                        if s_pick[c]:
                            newload = ll[d] + s_pax[c]
                            if newload > cap:
                                ok = False
                            else:
                                dep = max(s_treq[c], a)
                                cost = cc[d] + w_s * (dep - s_treq[c])
                        else:
                            newload = ll[d] - s_pax[c]
                            pt = pu[p] if p >= 0 else s_pu0[c]
                            dep = a
                            cost = cc[d] + v_s * (a - pt - s_dir[c])
                    if ok and d + 1 < n:
                        # feasibility of the remaining stops and (mode 0) the lower bound:
                        # stop i is reached at the earliest at ``ai`` = dep + the shortest
                        # path to it over the task's legs (``near``)
                        row = (c + 1) * n
                        lb = cost + adj_min
                        tmax = dep
                        for i in range(n):
                            if used[i] or i == c:
                                continue
                            ai = dep + near[row + i]
                            if ai > s_dead[i] + TIME_EPS:
                                ok = False
                                break
                            if mode == 0:
                                tmax = max(tmax, ai)
                                if s_pick[i]:
                                    if ai > s_treq[i]:
                                        lb += w_s * (ai - s_treq[i])
                                else:
                                    pi = s_partner[i]
                                    if pi < 0:
                                        lb += v_s * (ai - s_pu0[i] - s_dir[i])
                                    elif pi == c:
                                        lb += v_s * max(s_dmin[i], ai - dep - s_dir[i])
                                    elif used[pi]:
                                        lb += v_s * max(s_dmin[i], ai - pu[pi] - s_dir[i])
                                    else:
                                        lb += v_s * s_dmin[i]
                        lb += o_s * (tmax - TIME_EPS - now)
                        if ok and mode == 0 and lb > best + BOUND_EPS:
                            ok = False
                    if ok:
                        found = True
                        break
            c += 1
        if not found:
            d -= 1
            if d >= 0:
                used[choice[d]] = False
            continue
        choice[d] = c
        used[c] = True
        tt[d + 1] = dep
        ee[d + 1] = (c + 1) * n
        ll[d + 1] = newload
        cc[d + 1] = cost
        lf[d + 1] = d if newload >= cap else lf[d]
        if s_pick[c]:
            pu[c] = dep
        if d + 1 == n:
            f = cost + o_s * (dep - now)
            # route_adjust returns 0.0 without an adjustment: not called then, as a call
            # that takes the NamedTuples of arrays costs more than the rest of a leaf
            tot = f + (route_adjust(choice, n, lf[n], stops, road, adj, ln, idle)
                       if adj.mode != 0 else 0.0)
            if mode == 0:
                if tot < best:
                    best = tot
                    best_f = f
                    best_dur = dep - now
                    for i in range(n):
                        best_order[i] = choice[i]
            else:
                if mode == 2:
                    for i in range(n):
                        e_orders[count * n + i] = choice[i]
                    e_f[count] = f
                    e_dur[count] = dep - now
                    best = min(best, tot)
                count += 1
            used[c] = False
        else:
            d += 1
            choice[d] = -1
    if mode == 0:
        return best, best_f, best_dur, 1 if best < inf else 0
    return best, best_f, best_dur, count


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
def insertion(n, nb, stops, road, start, adj, best_order):  # noqa: C901
    """Cheapest insertion of the trip's requests, in trip order, into the ``nb`` base
    drop-offs (``n`` free stops); returns ``(tot, F, duration, 1 or 0)``.

    The candidates ``cand = seq[:i] + [pickup] + seq[i:j-1] + [drop-off] + seq[j-1:m]`` of
    each request are taken in the order ``(i, j)`` lexicographic, the first cheapest kept.
    Each is evaluated as :func:`eval_seq` would, stop after stop with the same operations
    (the same values, bit for bit), but from the state after the longest prefix it shares
    with the candidate before (``st_*[q]``: the state after its first ``q`` stops), so a
    candidate walks only its drop-off and what follows, plus one stop. A broken deadline or
    capacity at position ``q`` ends every candidate that shares the first ``q + 1`` stops:
    the rest of ``j`` (``q < j``) and of ``i`` too (``q < i``).
    """
    inf = np.inf
    now = start.now_s
    w_s = start.wait_cost
    v_s = start.detour_cost
    o_s = start.operator_cost
    cap = start.capacity
    ln = start.last_node
    idle = start.idle_node
    s_pick = stops.pickup
    s_pax = stops.passengers
    s_treq = stops.request_s
    s_dir = stops.direct_s
    s_dead = stops.deadline_s
    s_pu0 = stops.pickup0_s
    s_partner = stops.partner
    seq = np.empty(n, dtype=np.int64)
    cand = np.empty(n, dtype=np.int64)
    pu = np.zeros(n)  # pickup times along the candidate's walked stops
    legs = np.empty((n + 1) * n)
    leg_table(n, stops, road, start, legs)
    st_t = np.empty(n + 1)
    st_row = np.empty(n + 1, dtype=np.int64)  # leg-table row of the stop (0: the start)
    st_load = np.empty(n + 1, dtype=np.int64)
    st_cost = np.empty(n + 1)
    st_lf = np.empty(n + 1, dtype=np.int64)  # position of the last stop leaving the vehicle full
    st_t[0] = start.start_s
    st_row[0] = 0
    st_load[0] = start.load
    st_cost[0] = start.prefix_cost
    st_lf[0] = -1
    for i in range(nb):
        seq[i] = i
    m = nb
    best = inf
    best_f = inf
    best_dur = inf
    if m == n:
        best, best_f, best_dur = eval_seq(seq, m, stops, pu, road, start, adj, legs, n)
    while m < n:
        pk = m
        dk = m + 1
        best = inf
        bi = np.int64(-1)
        bj = np.int64(-1)
        valid = 0  # st_*[q] hold the current candidate's states for q <= valid
        dead = False  # seq[:i] is infeasible: so is every later candidate
        for i in range(m + 1):
            if dead:
                break
            insert_pair(cand, seq, m, i, i + 1, pk, dk)
            valid = min(valid, max(i - 1, 0))  # shared with (i - 1, m + 1): seq[:i - 1]
            for j in range(i + 1, m + 2):
                if j > i + 1:  # from (i, j - 1): swap the drop-off and seq[j - 2]
                    cand[j - 1] = seq[j - 2]
                    cand[j] = dk
                    valid = min(valid, j - 1)
                q = valid
                t = st_t[q]
                row = st_row[q]
                load = st_load[q]
                cost = st_cost[q]
                lf = st_lf[q]
                ok = True
                while q < m + 2:
                    c = cand[q]
                    a = t + legs[row + c]
                    if a > s_dead[c]:
                        ok = False
                        break
                    if s_pick[c]:
                        load += s_pax[c]
                        if load > cap:
                            ok = False
                            break
                        dep = max(s_treq[c], a)
                        cost += w_s * (dep - s_treq[c])
                        pu[c] = dep
                    else:
                        p = s_partner[c]
                        pt = pu[p] if p >= 0 else s_pu0[c]
                        load -= s_pax[c]
                        dep = a
                        cost += v_s * (a - pt - s_dir[c])
                    if load >= cap:
                        lf = q
                    t = dep
                    row = (c + 1) * n
                    q += 1
                    st_t[q] = t
                    st_row[q] = row
                    st_load[q] = load
                    st_cost[q] = cost
                    st_lf[q] = lf
                valid = q
                if ok:
                    f = cost + o_s * (t - now)
                    tot = f + (route_adjust(cand, m + 2, lf, stops, road, adj, ln, idle)
                               if adj.mode != 0 else 0.0)
                    if tot < best:
                        best = tot
                        best_f = f
                        best_dur = t - now
                        bi = i
                        bj = j
                elif q < j:  # the stop at q comes before the drop-off in every later j
                    dead = q < i
                    break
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
    base, pool, road, fleet = arrays.base, arrays.pool, arrays.road, arrays.fleet
    now, w_s, v_s, o_s = arrays.now_s, arrays.wait_cost, arrays.detour_cost, arrays.operator_cost
    for k in range(len(tasks.vehicle)):
        v = tasks.vehicle[k]
        n = assemble(base, pool, tasks, k, stops)
        start = vehicle_start(fleet, v, now, w_s, v_s, o_s)
        if n <= max_exh:
            tot, f, dur, ok = dfs(n, stops, road, start, adj, best_mode, order, dummy_i,
                                  dummy_f, dummy_f)
        else:
            tot, f, dur, ok = insertion(n, base.ptr[v + 1] - base.ptr[v], stops, road, start,
                                        adj, order)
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
    base, pool, road, fleet = arrays.base, arrays.pool, arrays.road, arrays.fleet
    now, w_s, v_s, o_s = arrays.now_s, arrays.wait_cost, arrays.detour_cost, arrays.operator_cost
    for k in range(len(tasks.vehicle)):
        v = tasks.vehicle[k]
        n = assemble(base, pool, tasks, k, stops)
        start = vehicle_start(fleet, v, now, w_s, v_s, o_s)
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
            _tot, f, dur, cnt = dfs(n, stops, road, start, no_adj, mode, order, vo, vf, vd)
        else:
            _tot, f, dur, cnt = insertion(n, base.ptr[v + 1] - base.ptr[v], stops, road,
                                         start, no_adj, order)
            if fill and cnt > 0:
                for i in range(n):
                    vo[i] = order[i]
                vf[0] = f
                vd[0] = dur
        out.count[k] = cnt
