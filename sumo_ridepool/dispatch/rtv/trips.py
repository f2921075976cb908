"""Trips by size (Alonso-Mora et al. 2017): size ``j+1`` only from feasible size-``j`` trips.

For a vehicle ``v`` a candidate trip of size ``j+1`` is generated only if every one of its
subsets of size ``j`` is a feasible trip of ``v`` (the subset property: removing a request
from a feasible route keeps it feasible, so this loses nothing). Size 2 candidates are the
pairs of ``v``'s RV requests that are RR-shareable. Trips are capped by
``min(capacity_v, max_trip_size)`` and optionally by ``max_trips_per_vehicle``.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from .epoch import Epoch
from .routing import Routed, Router


def _by_vehicle(level: Routed) -> dict[int, list[int]]:
    out: dict[int, list[int]] = defaultdict(list)
    for k, v in enumerate(level.veh.tolist()):
        out[v].append(k)
    return out


def _keep_cheapest(level: Routed, router: Router, have: dict[int, int], cap: int) -> Routed:
    """Drop, per vehicle, the most expensive trips beyond ``cap`` (counting earlier levels)."""
    if cap <= 0 or len(level) == 0:
        return level
    cost = level.tot - router.base_tot[level.veh]
    order = np.lexsort((np.arange(len(level)), cost, level.veh))
    keep = []
    seen: dict[int, int] = {}
    for k in order.tolist():
        v = int(level.veh[k])
        n = seen.get(v, 0)
        if have.get(v, 0) + n < cap:
            keep.append(k)
            seen[v] = n + 1
    keep.sort()
    return level.take(np.array(keep, dtype=np.int64))


def build_trips(
    ep: Epoch,
    router: Router,
    level1: Routed,
    share: np.ndarray,
    max_size: int,
    trip_cap: int = 0,
) -> tuple[list[Routed], dict[str, float]]:
    """All feasible trips of every vehicle, level by level.

    Parameters
    ----------
    ep, router
        The epoch and its router.
    level1
        Feasible single-request trips (the RV edges), sorted by vehicle.
    share
        RR shareability matrix.
    max_size
        ``max_trip_size``.
    trip_cap
        ``max_trips_per_vehicle`` (0: none).

    Returns
    -------
    levels, stats
        ``levels[j-1]`` holds the feasible trips of size ``j``.
    """
    stats: dict[str, float] = {}
    have: dict[int, int] = {}
    level1 = _keep_cheapest(level1, router, have, trip_cap)
    levels = [level1]
    for v in level1.veh.tolist():
        have[v] = have.get(v, 0) + 1
    stats["n_trips_1"] = len(level1)
    size = 1
    vcap = ep.v_cap
    while size < max_size and len(levels[-1]):
        prev = levels[-1]
        rv = levels[0]
        rv_by_v = _by_vehicle(rv)
        prev_by_v = _by_vehicle(prev)
        c_veh: list[int] = []
        c_req: list[int] = []
        for v in sorted(prev_by_v):
            if vcap[v] < size + 1 or (trip_cap and have.get(v, 0) >= trip_cap):
                continue
            reqs_v = np.array(sorted(int(rv.req[k]) for k in rv_by_v.get(v, [])),
                              dtype=np.int64)
            if len(reqs_v) < size + 1:
                continue
            if size == 1:
                sub = share[np.ix_(reqs_v, reqs_v)]
                a, b = np.nonzero(np.triu(sub, 1))
                for i, j in zip(a.tolist(), b.tolist()):
                    c_veh.append(v)
                    c_req.extend((int(reqs_v[i]), int(reqs_v[j])))
                continue
            trips_v = sorted(prev.trip(k) for k in prev_by_v[v])
            feasible = set(trips_v)
            rlist = reqs_v.tolist()
            for t in trips_v:
                last = t[-1]
                for r in rlist:
                    if r <= last:
                        continue
                    cand = t + (r,)
                    ok = True
                    for i in range(size):  # subsets dropping t[i] (dropping r gives t)
                        if cand[:i] + cand[i + 1 :] not in feasible:
                            ok = False
                            break
                    if ok:
                        c_veh.append(v)
                        c_req.extend(cand)
        size += 1
        nc = len(c_veh)
        stats[f"n_candidates_{size}"] = nc
        if nc == 0:
            stats[f"n_trips_{size}"] = 0
            break
        routed = router.route(
            np.array(c_veh, dtype=np.int64),
            np.arange(0, size * nc + 1, size, dtype=np.int64),
            np.array(c_req, dtype=np.int64),
        )
        feas = np.flatnonzero(np.isfinite(routed.tot))
        level = routed.take(feas)
        level = _keep_cheapest(level, router, have, trip_cap)
        for v in level.veh.tolist():
            have[v] = have.get(v, 0) + 1
        stats[f"n_trips_{size}"] = len(level)
        levels.append(level)
    return levels, stats
