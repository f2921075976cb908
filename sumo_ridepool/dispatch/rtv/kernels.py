"""Route-search kernels: the cost-minimising stop order of many (vehicle, trip) pairs at once.

Numba-compiled when numba is importable (see :mod:`._jit`), plain Python otherwise; both run
the same source and give identical results.

Layout of one *task* (a vehicle ``v`` and a trip ``T``)
-------------------------------------------------------
The vehicle starts, at time ``v_t0[v]``, from a *start*: either its position (``v_sn`` = the
next node, ``v_se`` = its edge, ``v_sok`` = ``stop_here_ok``, ``v_t0`` = now + offset) or the
end of its *fixed prefix* (the stops of its plan up to and including its fixed next pickup,
which no search may change). The *free stops* of the task, numbered ``0..n-1``, are

* ``0..nb-1``: the vehicle's base drop-offs that follow the prefix (on-board requests and the
  fixed request), in the order of the current plan; their pickup time is known (``vb_pu``);
* ``nb + 2j`` / ``nb + 2j + 1``: pickup / drop-off of the ``j``-th request of ``T``.

An *order* is a permutation of ``0..n-1`` with every pickup before its drop-off. Its cost
``F`` is the one of :mod:`sumo_ridepool.costs` (waiting + detour of every request with a stop
in the route or on board, plus ``p_O`` x route duration) evaluated from the prefix state, with
one extension: a pickup never happens before the request time (the vehicle waits), which only
matters for artificial future requests. ``tot = F + adjustment`` where the adjustment is
``node_adj[node]`` at the route's last node (``adj_mode`` 1) or idle node (2), 0 if
``adj_mode`` is 0.

Exhaustive search is an iterative depth-first search with capacity/time-window feasibility
pruning and an exact branch-and-bound (every remaining term has a lower bound that only grows
with time). Ties keep the first order found (lexicographic in stop numbers): deterministic.
Tasks with more than ``max_exh`` free stops use cheapest insertion of the trip's requests, one
after the other in trip order, into the base drop-offs.
"""

from __future__ import annotations

import numpy as np

from ._jit import njit

#: Slack of the branch-and-bound ($, ~0.015 s of detour): above float32 rounding of the travel
#: times, far below any real cost difference.
BOUND_EPS = 1e-5


@njit
def leg_time(times, efrom, eto, etime, prev, e, sn, se, sok):
    """Seconds from the previous stop's edge ``prev`` (``-1``: the start) to a stop on ``e``."""
    if prev < 0:
        if e == se and sok:
            return 0.0
        return np.float64(times[sn, efrom[e]]) + etime[e]
    if e == prev:
        return 0.0
    return np.float64(times[eto[prev], efrom[e]]) + etime[e]


@njit
def assemble(v, r_lo, r_hi, k_req, vb_ptr, vb_edge, vb_pax, vb_pu, vb_dir, vb_dead,
             q_o, q_d, q_pax, q_treq, q_dir, q_lp, q_ld, q_dmin,
             s_edge, s_pick, s_pax, s_treq, s_dir, s_dead, s_pu0, s_partner, s_dmin):
    """Fill the free-stop arrays of one task; return the number of free stops."""
    n = 0
    for i in range(vb_ptr[v], vb_ptr[v + 1]):
        s_edge[n] = vb_edge[i]
        s_pick[n] = False
        s_pax[n] = vb_pax[i]
        s_treq[n] = 0.0
        s_dir[n] = vb_dir[i]
        s_dead[n] = vb_dead[i]
        s_pu0[n] = vb_pu[i]
        s_partner[n] = -1
        s_dmin[n] = 0.0
        n += 1
    for jj in range(r_lo, r_hi):
        q = k_req[jj]
        s_edge[n] = q_o[q]
        s_pick[n] = True
        s_pax[n] = q_pax[q]
        s_treq[n] = q_treq[q]
        s_dir[n] = q_dir[q]
        s_dead[n] = q_lp[q]
        s_pu0[n] = 0.0
        s_partner[n] = n + 1
        s_dmin[n] = 0.0
        s_edge[n + 1] = q_d[q]
        s_pick[n + 1] = False
        s_pax[n + 1] = q_pax[q]
        s_treq[n + 1] = q_treq[q]
        s_dir[n + 1] = q_dir[q]
        s_dead[n + 1] = q_ld[q]
        s_pu0[n + 1] = 0.0
        s_partner[n + 1] = n
        s_dmin[n + 1] = q_dmin[q]
        n += 2
    return n


@njit
def route_adjust(seq, m, lastfull, s_edge, eto, node_adj, adj_mode, v_ln, v_in):
    """Adjustment of a complete order: ``node_adj`` at its last node or idle node."""
    if adj_mode == 0:
        return 0.0
    if m == 0:
        if adj_mode == 2 and v_in >= 0:
            return node_adj[v_in]
        return node_adj[v_ln]
    if adj_mode == 1:
        return node_adj[eto[s_edge[seq[m - 1]]]]
    if lastfull >= 0:
        j = lastfull + 1
        if j >= m:
            j = m - 1
        return node_adj[eto[s_edge[seq[j]]]]
    if v_in >= 0:
        return node_adj[v_in]
    return node_adj[eto[s_edge[seq[0]]]]


@njit
def eval_seq(seq, m, s_edge, s_pick, s_pax, s_treq, s_dir, s_dead, s_pu0, s_partner, pu,
             t0, tempty, sn, se, sok, load0, cap, cost0, now, w_s, v_s, o_s,
             times, efrom, eto, etime, node_adj, adj_mode, v_ln, v_in):
    """Evaluate one order ``seq[:m]``; return ``(tot, F, duration)``, ``tot = inf`` if infeasible."""
    inf = np.inf
    if m == 0:
        f = cost0 + o_s * (tempty - now)
        return f + route_adjust(seq, 0, -1, s_edge, eto, node_adj, adj_mode, v_ln, v_in), f, \
            tempty - now
    t = t0
    prev = -1
    load = load0
    cost = cost0
    lastfull = -1
    for i in range(m):
        c = seq[i]
        a = t + leg_time(times, efrom, eto, etime, prev, s_edge[c], sn, se, sok)
        if a > s_dead[c]:
            return inf, inf, inf
        if s_pick[c]:
            load += s_pax[c]
            if load > cap:
                return inf, inf, inf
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
            lastfull = i
        t = dep
        prev = s_edge[c]
    f = cost + o_s * (t - now)
    adj = route_adjust(seq, m, lastfull, s_edge, eto, node_adj, adj_mode, v_ln, v_in)
    return f + adj, f, t - now


@njit
def dfs(n, s_edge, s_pick, s_pax, s_treq, s_dir, s_dead, s_pu0, s_partner, s_dmin,
        t0, tempty, sn, se, sok, load0, cap, cost0, now, w_s, v_s, o_s,
        times, efrom, eto, etime, node_adj, adj_mode, adj_min, v_ln, v_in,
        mode, best_order, e_orders, e_f, e_dur, e_start):
    """Exhaustive search over the orders of ``n`` free stops.

    ``mode`` 0: best order by ``tot`` (branch-and-bound) into ``best_order``; returns
    ``(tot, F, duration, 1 or 0)``. ``mode`` 1: count the feasible orders (4th value).
    ``mode`` 2: also write the ``i``-th feasible order into ``e_orders[(e_start + i) * n :]``
    and its ``F`` / duration into ``e_f[e_start + i]`` / ``e_dur[e_start + i]``.
    """
    inf = np.inf
    best = inf
    best_f = inf
    best_dur = inf
    count = 0
    if n == 0:
        f = cost0 + o_s * (tempty - now)
        tot = f + route_adjust(best_order, 0, -1, s_edge, eto, node_adj, adj_mode, v_ln, v_in)
        if mode == 2:
            e_f[e_start] = f
            e_dur[e_start] = tempty - now
        return tot, f, tempty - now, 1
    tt = np.empty(n + 1)
    ee = np.empty(n + 1, dtype=np.int64)
    ll = np.empty(n + 1, dtype=np.int64)
    cc = np.empty(n + 1)
    lf = np.empty(n + 1, dtype=np.int64)
    choice = np.empty(n + 1, dtype=np.int64)
    used = np.zeros(n, dtype=np.bool_)
    pu = np.zeros(n)
    tt[0] = t0
    ee[0] = -1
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
                    a = tt[d] + leg_time(times, efrom, eto, etime, ee[d], s_edge[c], sn, se, sok)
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
                        # feasibility of the remaining stops and (mode 0) the lower bound
                        lb = cost + o_s * (dep - now) + adj_min
                        for i in range(n):
                            if used[i] or i == c:
                                continue
                            if dep > s_dead[i]:
                                ok = False
                                break
                            if mode == 0:
                                if s_pick[i]:
                                    if dep > s_treq[i]:
                                        lb += w_s * (dep - s_treq[i])
                                else:
                                    pi = s_partner[i]
                                    if pi < 0:
                                        lb += v_s * (dep - s_pu0[i] - s_dir[i])
                                    elif pi == c:
                                        lb += v_s * s_dmin[i]
                                    elif used[pi]:
                                        x = dep - pu[pi] - s_dir[i]
                                        lb += v_s * (max(s_dmin[i], x))
                                    else:
                                        lb += v_s * s_dmin[i]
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
        ee[d + 1] = s_edge[c]
        ll[d + 1] = newload
        cc[d + 1] = cost
        lf[d + 1] = d if newload >= cap else lf[d]
        if s_pick[c]:
            pu[c] = dep
        if d + 1 == n:
            f = cost + o_s * (dep - now)
            tot = f + route_adjust(choice, n, lf[n], s_edge, eto, node_adj, adj_mode, v_ln, v_in)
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
                        e_orders[(e_start + count) * n + i] = choice[i]
                    e_f[e_start + count] = f
                    e_dur[e_start + count] = dep - now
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
def insertion(n, nb, s_edge, s_pick, s_pax, s_treq, s_dir, s_dead, s_pu0, s_partner,
              t0, tempty, sn, se, sok, load0, cap, cost0, now, w_s, v_s, o_s,
              times, efrom, eto, etime, node_adj, adj_mode, v_ln, v_in, best_order):
    """Cheapest insertion of the trip's requests, in trip order, into the base drop-offs."""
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
        best, best_f, best_dur = eval_seq(
            seq, m, s_edge, s_pick, s_pax, s_treq, s_dir, s_dead, s_pu0, s_partner, pu,
            t0, tempty, sn, se, sok, load0, cap, cost0, now, w_s, v_s, o_s,
            times, efrom, eto, etime, node_adj, adj_mode, v_ln, v_in)
    while m < n:
        pk = m
        dk = m + 1
        best = inf
        bi = -1
        bj = -1
        for i in range(m + 1):
            for j in range(i + 1, m + 2):
                insert_pair(cand, seq, m, i, j, pk, dk)
                tot, f, dur = eval_seq(
                    cand, m + 2, s_edge, s_pick, s_pax, s_treq, s_dir, s_dead, s_pu0, s_partner,
                    pu, t0, tempty, sn, se, sok, load0, cap, cost0, now, w_s, v_s, o_s,
                    times, efrom, eto, etime, node_adj, adj_mode, v_ln, v_in)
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
def search_batch(k_veh, k_ptr, k_req, out_ptr, max_exh,
                 v_t0, v_tempty, v_sn, v_se, v_sok, v_load, v_cap, v_cost0, v_ln, v_in,
                 vb_ptr, vb_edge, vb_pax, vb_pu, vb_dir, vb_dead,
                 q_o, q_d, q_pax, q_treq, q_dir, q_lp, q_ld, q_dmin,
                 times, efrom, eto, etime, now, w_s, v_s, o_s, node_adj, adj_mode, adj_min,
                 out_tot, out_f, out_dur, out_order):
    """Best order of every task ``k`` (vehicle ``k_veh[k]``, requests ``k_req[k_ptr[k]:k_ptr[k+1]]``).

    Writes ``out_tot`` (``inf`` if infeasible), ``out_f``, ``out_dur`` and the order into
    ``out_order[out_ptr[k]:out_ptr[k+1]]`` (free-stop numbers, see the module docstring).
    """
    ntask = len(k_veh)
    maxs = 1
    for k in range(ntask):
        maxs = max(maxs, out_ptr[k + 1] - out_ptr[k])
    s_edge = np.empty(maxs, dtype=np.int64)
    s_pick = np.empty(maxs, dtype=np.bool_)
    s_pax = np.empty(maxs, dtype=np.int64)
    s_treq = np.empty(maxs)
    s_dir = np.empty(maxs)
    s_dead = np.empty(maxs)
    s_pu0 = np.empty(maxs)
    s_partner = np.empty(maxs, dtype=np.int64)
    s_dmin = np.empty(maxs)
    order = np.empty(maxs, dtype=np.int64)
    dummy_i = np.empty(0, dtype=np.int64)
    dummy_f = np.empty(0)
    for k in range(ntask):
        v = k_veh[k]
        n = assemble(v, k_ptr[k], k_ptr[k + 1], k_req, vb_ptr, vb_edge, vb_pax, vb_pu, vb_dir,
                     vb_dead, q_o, q_d, q_pax, q_treq, q_dir, q_lp, q_ld, q_dmin,
                     s_edge, s_pick, s_pax, s_treq, s_dir, s_dead, s_pu0, s_partner, s_dmin)
        nb = vb_ptr[v + 1] - vb_ptr[v]
        if n <= max_exh:
            tot, f, dur, ok = dfs(
                n, s_edge, s_pick, s_pax, s_treq, s_dir, s_dead, s_pu0, s_partner, s_dmin,
                v_t0[v], v_tempty[v], v_sn[v], v_se[v], v_sok[v], v_load[v], v_cap[v],
                v_cost0[v], now, w_s, v_s, o_s, times, efrom, eto, etime, node_adj, adj_mode,
                adj_min, v_ln[v], v_in[v], 0, order, dummy_i, dummy_f, dummy_f, 0)
        else:
            tot, f, dur, ok = insertion(
                n, nb, s_edge, s_pick, s_pax, s_treq, s_dir, s_dead, s_pu0, s_partner,
                v_t0[v], v_tempty[v], v_sn[v], v_se[v], v_sok[v], v_load[v], v_cap[v],
                v_cost0[v], now, w_s, v_s, o_s, times, efrom, eto, etime, node_adj, adj_mode,
                v_ln[v], v_in[v], order)
        out_tot[k] = tot
        out_f[k] = f
        out_dur[k] = dur
        base = out_ptr[k]
        for i in range(n):
            out_order[base + i] = order[i] if ok else -1


@njit
def enumerate_batch(k_veh, k_ptr, k_req, n_ptr, max_exh, fill, e_route_ptr, e_blk_ptr,
                    v_t0, v_tempty, v_sn, v_se, v_sok, v_load, v_cap, v_cost0, v_ln, v_in,
                    vb_ptr, vb_edge, vb_pax, vb_pu, vb_dir, vb_dead,
                    q_o, q_d, q_pax, q_treq, q_dir, q_lp, q_ld, q_dmin,
                    times, efrom, eto, etime, now, w_s, v_s, o_s,
                    e_count, e_orders, e_f, e_dur):
    """Every feasible order of every task (for a generic, route-dependent cost adjustment).

    With ``fill`` False only ``e_count[k]`` is written. With ``fill`` True (after a counting
    call) the ``i``-th feasible order of task ``k`` (``n_k = n_ptr[k+1] - n_ptr[k]`` free stops)
    is route ``r = e_route_ptr[k] + i``: its ``F`` and duration are ``e_f[r]`` and ``e_dur[r]``,
    its stops ``e_orders[e_blk_ptr[k] + i * n_k : e_blk_ptr[k] + (i + 1) * n_k]``. Tasks with
    more than ``max_exh`` free stops get the single insertion-heuristic order.
    """
    ntask = len(k_veh)
    maxs = 1
    for k in range(ntask):
        maxs = max(maxs, n_ptr[k + 1] - n_ptr[k])
    s_edge = np.empty(maxs, dtype=np.int64)
    s_pick = np.empty(maxs, dtype=np.bool_)
    s_pax = np.empty(maxs, dtype=np.int64)
    s_treq = np.empty(maxs)
    s_dir = np.empty(maxs)
    s_dead = np.empty(maxs)
    s_pu0 = np.empty(maxs)
    s_partner = np.empty(maxs, dtype=np.int64)
    s_dmin = np.empty(maxs)
    order = np.empty(maxs, dtype=np.int64)
    no_adj = np.zeros(1)
    for k in range(ntask):
        v = k_veh[k]
        n = assemble(v, k_ptr[k], k_ptr[k + 1], k_req, vb_ptr, vb_edge, vb_pax, vb_pu, vb_dir,
                     vb_dead, q_o, q_d, q_pax, q_treq, q_dir, q_lp, q_ld, q_dmin,
                     s_edge, s_pick, s_pax, s_treq, s_dir, s_dead, s_pu0, s_partner, s_dmin)
        nb = vb_ptr[v + 1] - vb_ptr[v]
        if fill:
            vo = e_orders[e_blk_ptr[k]:]
            vf = e_f[e_route_ptr[k]:]
            vd = e_dur[e_route_ptr[k]:]
        else:
            vo = e_orders
            vf = e_f
            vd = e_dur
        mode = 1
        if fill:
            mode = 2
        if n <= max_exh:
            tot, f, dur, cnt = dfs(
                n, s_edge, s_pick, s_pax, s_treq, s_dir, s_dead, s_pu0, s_partner, s_dmin,
                v_t0[v], v_tempty[v], v_sn[v], v_se[v], v_sok[v], v_load[v], v_cap[v],
                v_cost0[v], now, w_s, v_s, o_s, times, efrom, eto, etime, no_adj, 0,
                0.0, v_ln[v], v_in[v], mode, order, vo, vf, vd, 0)
        else:
            tot, f, dur, cnt = insertion(
                n, nb, s_edge, s_pick, s_pax, s_treq, s_dir, s_dead, s_pu0, s_partner,
                v_t0[v], v_tempty[v], v_sn[v], v_se[v], v_sok[v], v_load[v], v_cap[v],
                v_cost0[v], now, w_s, v_s, o_s, times, efrom, eto, etime, no_adj, 0,
                v_ln[v], v_in[v], order)
            if fill and cnt > 0:
                for i in range(n):
                    vo[i] = order[i]
                vf[0] = f
                vd[0] = dur
        e_count[k] = cnt
