"""Trips by size (Alonso-Mora et al. 2017): size ``j+1`` only from feasible size-``j`` trips.

For a vehicle ``v`` a candidate trip of size ``j+1`` is generated only if every one of its
subsets of size ``j`` is a feasible trip of ``v`` (the subset property: removing a request
from a feasible route keeps it feasible, so this loses nothing). Size 2 candidates are the
pairs of ``v``'s RV requests that are RR-shareable. Trips are capped by
``min(capacity_v, max_trip_size)``.

The candidates are enumerated by a compiled *join* (:func:`join_level`, numba when importable,
the same source in plain Python otherwise): a vehicle's feasible trips of size ``j`` sorted
lexicographically, two trips with the same first ``j-1`` requests give the candidate
``prefix + (a, b)``, kept when its other ``j-1`` subsets of size ``j`` are feasible trips of
the vehicle (binary search). This is the same candidate set, in the same (lexicographic)
order, as extending every trip by every later RV request.

Deterministic budgets (Alonso-Mora's enumeration is bounded in *time* per vehicle; here it is
bounded by *count*, so that the result never depends on the machine's load):

* ``trip_budget`` (``max_candidates_per_vehicle``): at most this many candidates of one size
  are routed per vehicle; the kept ones are those whose two parent trips have the lowest
  summed cost (ties: enumeration order). Each vehicle and size that lost candidates counts as
  one ``trip_budget_hits``; the candidates left out are ``trip_candidates_dropped``.
* ``trip_cap`` (``max_trips_per_vehicle``): once a vehicle has that many feasible trips no
  larger trips are built for it and the level that crossed it keeps its cheapest trips
  (``trip_cap_hits`` counts the vehicles it stopped).
"""

from __future__ import annotations

import numpy as np

from ._jit import njit, pure
from .epoch import Epoch
from .routing import Routed, Router
from .sorting import lexsort


@njit
def _find(req, lo, hi, key, size):
    """Whether row ``key`` is among rows ``lo..hi-1`` of ``req`` (rows of ``size``, sorted)."""
    while lo < hi:
        mid = (lo + hi) // 2
        c = 0
        base = mid * size
        for i in range(size):
            x = req[base + i]
            y = key[i]
            if x < y:
                c = -1
                break
            if x > y:
                c = 1
                break
        if c == 0:
            return True
        if c < 0:
            lo = mid + 1
        else:
            hi = mid
    return False


@njit
def _same_prefix(req, a, b, size):
    for i in range(size - 1):  # noqa: SIM110 - numba compiles the loop, not all(generator)
        if req[a * size + i] != req[b * size + i]:
            return False
    return True


@njit
def _subsets_feasible(req, i0, i1, a, lb, size, key):
    """Is every size-``size`` subset of ``trip a + [lb]`` that drops one prefix element of ``a``
    a feasible trip of the vehicle (rows ``i0:i1``)?"""
    la = req[a * size + size - 1]
    for i in range(size - 1):  # the subsets dropping prefix element i
        w = 0
        for x in range(size - 1):
            if x != i:
                key[w] = req[a * size + x]
                w += 1
        key[w] = la
        key[w + 1] = lb
        if not _find(req, i0, i1, key, size):
            return False
    return True


@njit
def join_level(veh, req, size, v_ok, share, fill, out_veh, out_req, out_a, out_b):
    """Candidates of size ``size + 1`` from the feasible trips of size ``size``.

    ``veh``/``req``: the trips (row ``k`` = vehicle ``veh[k]``, requests
    ``req[k*size:(k+1)*size]``), sorted by vehicle then lexicographically. Vehicles with
    ``v_ok[v]`` False get no candidate. For ``size == 1`` a pair needs ``share[a, b]``.
    With ``fill`` False only counts; with ``fill`` True also writes candidate ``c``'s
    vehicle, requests (``out_req[c*(size+1):]``) and its two parent rows ``out_a``/``out_b``.
    Returns the number of candidates.
    """
    n = len(veh)
    count = 0
    key = np.empty(size + 1, dtype=np.int64)
    i0 = np.int64(0)  # not the literal 0: see the note in kernels.py
    while i0 < n:
        v = veh[i0]
        i1 = i0
        while i1 < n and veh[i1] == v:
            i1 += 1
        if not v_ok[v]:
            i0 = i1
            continue
        g0 = i0
        while g0 < i1:
            g1 = g0 + 1
            while g1 < i1 and _same_prefix(req, g0, g1, size):
                g1 += 1
            for a in range(g0, g1):
                la = req[a * size + size - 1]
                for b in range(a + 1, g1):
                    lb = req[b * size + size - 1]
                    if size == 1:
                        ok = share[la, lb]
                    else:
                        ok = _subsets_feasible(req, i0, i1, a, lb, size, key)
                    if ok:
                        if fill:
                            out_veh[count] = v
                            base = count * (size + 1)
                            for x in range(size):
                                out_req[base + x] = req[a * size + x]
                            out_req[base + size] = lb
                            out_a[count] = a
                            out_b[count] = b
                        count += 1
            g0 = g1
        i0 = i1
    return count


def candidates(
    level: Routed, size: int, v_ok: np.ndarray, share: np.ndarray, *, compiled: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(veh, req, parent_a, parent_b)`` of the size ``size + 1`` candidates of ``level``."""
    fn = join_level if compiled else pure(join_level)
    veh = np.ascontiguousarray(level.veh, dtype=np.int64)
    req = np.ascontiguousarray(level.req, dtype=np.int64)
    z = np.zeros(0, dtype=np.int64)
    n = fn(veh, req, size, v_ok, share, False, z, z, z, z)
    out_veh = np.empty(n, dtype=np.int64)
    out_req = np.empty(n * (size + 1), dtype=np.int64)
    out_a = np.empty(n, dtype=np.int64)
    out_b = np.empty(n, dtype=np.int64)
    if n:
        fn(veh, req, size, v_ok, share, True, out_veh, out_req, out_a, out_b)
    return out_veh, out_req, out_a, out_b


def _rank_in_group(group: np.ndarray, *keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Order by ``(group, *keys)`` (ties by position) and the rank of every element within
    its group."""
    order = lexsort((*tuple(reversed(keys)), group))
    g = group[order]
    starts = np.flatnonzero(np.r_[True, g[1:] != g[:-1]]) if len(g) else np.zeros(0, int)
    rank = np.arange(len(order)) - np.repeat(starts, np.diff(np.r_[starts, len(order)]))
    return order, rank


def _keep_cheapest(level: Routed, router: Router, have: np.ndarray, cap: int) -> Routed:
    """Drop, per vehicle, the most expensive trips beyond ``cap`` (counting earlier levels)."""
    if cap <= 0 or len(level) == 0:
        return level
    cost = level.tot - router.base_tot[level.veh]
    order, rank = _rank_in_group(level.veh, cost)
    keep = order[rank + have[level.veh[order]] < cap]
    keep.sort()
    return level.take(keep)


def build_trips(
    ep: Epoch,
    router: Router,
    level1: Routed,
    share: np.ndarray,
    max_size: int,
    trip_cap: int = 0,
    trip_budget: int = 0,
    *,
    compiled: bool = True,
) -> tuple[list[Routed], dict[str, float]]:
    """All feasible trips of every vehicle, level by level.

    Parameters
    ----------
    ep, router
        The epoch and its router.
    level1
        Feasible single-request trips (the RV edges), sorted by vehicle then request.
    share
        RR shareability matrix.
    max_size
        ``max_trip_size``.
    trip_cap
        ``max_trips_per_vehicle`` (0: none).
    trip_budget
        ``max_candidates_per_vehicle``: candidates routed per vehicle and size (0: all).
    compiled
        Use the numba join (else its pure-Python source; same result).

    Returns
    -------
    levels, stats
        ``levels[j-1]`` holds the feasible trips of size ``j``; ``stats`` the counts per size
        and ``trip_budget_hits``, ``trip_candidates_dropped``, ``trip_cap_hits``.
    """
    nv = ep.n_vehicles
    have = np.zeros(nv, dtype=np.int64)
    level1 = _keep_cheapest(level1, router, have, trip_cap)
    levels = [level1]
    have += np.bincount(level1.veh, minlength=nv)
    stats: dict[str, float] = {"n_trips_1": len(level1), "trip_budget_hits": 0,
                               "trip_candidates_dropped": 0, "trip_cap_hits": 0}
    size = 1
    vcap = ep.arrays.fleet.capacity
    while size < max_size and len(levels[-1]):
        prev = levels[-1]
        v_ok = vcap >= size + 1
        if trip_cap:
            capped = have >= trip_cap
            stats["trip_cap_hits"] += int((capped & v_ok & (np.bincount(
                prev.veh, minlength=nv) > 0)).sum())
            v_ok &= ~capped
        c_veh, c_req, c_a, c_b = candidates(prev, size, v_ok, share, compiled=compiled)
        size += 1
        nc = len(c_veh)
        stats[f"n_candidates_{size}"] = nc
        if trip_budget and nc:
            pcost = prev.tot - router.base_tot[prev.veh]
            score = pcost[c_a] + pcost[c_b]
            order, rank = _rank_in_group(c_veh, score)
            over = rank >= trip_budget
            if over.any():
                stats["trip_budget_hits"] += len(np.unique(c_veh[order[over]]))
                stats["trip_candidates_dropped"] += int(over.sum())
                keep = np.sort(order[~over])
                c_veh = c_veh[keep]
                c_req = c_req.reshape(nc, size)[keep].ravel()
                nc = len(keep)
        if nc == 0:
            stats[f"n_trips_{size}"] = 0
            break
        routed = router.route(c_veh, np.arange(0, size * nc + 1, size, dtype=np.int64), c_req)
        level = routed.take(np.flatnonzero(np.isfinite(routed.tot)))
        level = _keep_cheapest(level, router, have, trip_cap)
        have += np.bincount(level.veh, minlength=nv)
        stats[f"n_trips_{size}"] = len(level)
        levels.append(level)
    return levels, stats
