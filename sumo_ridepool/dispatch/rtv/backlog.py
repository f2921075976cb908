"""Hopeless backlog: new requests no vehicle can reach in their window (issue 23).

Before the epoch is built, every new request whose pickup no vehicle can reach by its
latest pickup (minus ``pickup_slack_s``) is rejected with the reason
``no_vehicle_in_reach`` and left out of the pool, so it costs no pool arrays, no RV
prefilter pair, no request-request pair (the RR graph is quadratic in the pool) and no ILP
row. The bound is the greedy dispatcher's (:mod:`sumo_ridepool.dispatch.greedy`): a vehicle
reaches the origin no earlier than it would driving there straight from where it is
(:func:`sumo_ridepool.costs.first_leg`: its offset to the end of its edge, then the
shortest path), since every stop it serves first only adds time (triangle inequality of
the shortest paths; vehicles never wait). The RV prefilter checks the same window from the
end of each vehicle's fixed prefix, which is never earlier, so a request this bound rejects
has no candidate vehicle there either: the dispatch is the same, only cheaper
(``tests/dispatch/rtv/test_rtv_backlog.py``). A margin of :data:`REACH_MARGIN_S` keeps
float rounding from rejecting a request at exactly its window.
"""

from __future__ import annotations

import numpy as np

from ...costs import vehicle_arrays
from ...model import Snapshot
from ...network import RoadNetwork

#: A request is rejected only when its earliest reach is later than its window by this (s).
REACH_MARGIN_S = 1e-6
#: Elements of one (origins x vehicles) block of reach times.
_BLOCK = 1 << 20


def earliest_reach(snapshot: Snapshot, net: RoadNetwork, origins: np.ndarray) -> np.ndarray:
    """Seconds after ``snapshot.time`` at which the nearest vehicle can stop at the end of each
    edge of ``origins`` (``inf`` without vehicles), from where the vehicles are now."""
    vs = snapshot.vehicles
    out = np.full(len(origins), np.inf)
    if not vs or not len(origins):
        return out
    v_edge, v_off, v_ok, v_node = vehicle_arrays(snapshot)
    step = max(1, _BLOCK // len(vs))
    for a in range(0, len(origins), step):
        o = origins[a : a + step]
        t = (v_off[None, :] + net.times[v_node[None, :], net.edge_from[o][:, None]]
             + net.edge_time[o][:, None])
        here = (v_edge[None, :] == o[:, None]) & v_ok[None, :]
        t = np.where(here, v_off[None, :], t)
        out[a : a + step] = t.min(axis=1)
    return out


def unreachable(snapshot: Snapshot, net: RoadNetwork, *, pickup_slack_s: float = 0.0
                ) -> list[int]:
    """New requests (not in a plan, not on board) that no vehicle reaches by their latest
    pickup minus ``pickup_slack_s``, in id order."""
    planned = set(snapshot.assigned) | set(snapshot.pickup_time)
    for v in snapshot.vehicles:
        planned.update(v.onboard)
        planned.update(s.request for s in v.stops)
    new = sorted(rid for rid in snapshot.new if rid not in planned)
    if not new:
        return []
    reqs = snapshot.requests
    origin = np.fromiter((reqs[r].origin for r in new), dtype=np.int64, count=len(new))
    late = np.fromiter((reqs[r].latest_pickup for r in new), dtype=np.float64,
                       count=len(new)) - pickup_slack_s
    uniq, inv = np.unique(origin, return_inverse=True)
    reach = float(snapshot.time) + earliest_reach(snapshot, net, uniq)[inv]
    return [new[k] for k in np.flatnonzero(reach > late + REACH_MARGIN_S).tolist()]
