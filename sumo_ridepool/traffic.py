"""Traffic-aware travel times: re-weight the dispatcher's network with measured edge times.

Every ``network.update_every_epochs`` epochs the simulation asks its mover for the edge travel
times it measured (:meth:`~sumo_ridepool.movers.base.Mover.edge_travel_times`; SUMO's mover
measures them in the background traffic, the Python mover returns its static times) and
:func:`reweight` writes them into the :class:`~sumo_ridepool.network.RoadNetwork` **in
place**: ``edge_time``, the all-pairs matrix ``times``, ``predecessors`` and the best edge per
node pair. Everything that holds the network (dispatcher, anticipation, mover) therefore plans
on the new times from the next epoch on; nothing keeps a copy.

Request deadlines are not touched: a request's direct time (and so its latest drop-off) is
fixed when it is loaded, on the static times.

Cost: one scipy Dijkstra from every node (``all_pairs``), the same as building the matrix.
:func:`reweight` returns the seconds it took; the simulation sums them in ``summary.json``
(``traffic_update_s``, ``traffic_updates``).
"""

from __future__ import annotations

import time

import numpy as np

from .network import RoadNetwork, all_pairs

#: Seconds between two samples of the SUMO mover's traffic meter when updates are on.
SAMPLE_S = 2.0


def check_edge_times(net: RoadNetwork, edge_time: np.ndarray) -> np.ndarray:
    """Validate measured edge times: one finite positive value per edge of ``net``.

    Raises
    ------
    ValueError
        If the shape is wrong or a value is not finite and positive (naming the edge).
    """
    t = np.asarray(edge_time, dtype=np.float64)
    if t.shape != (net.n_edges,):
        msg = f"edge times have shape {t.shape}, the network has {net.n_edges} edges"
        raise ValueError(msg)
    bad = ~np.isfinite(t) | (t <= 0)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        msg = f"edge {net.edge_ids[k]!r}: measured travel time {t[k]!r} is not finite and > 0"
        raise ValueError(msg)
    return t


def reweight(net: RoadNetwork, edge_time: np.ndarray) -> float:
    """Replace the network's edge times and recompute its matrix, in place.

    Parameters
    ----------
    net
        The network every component holds.
    edge_time
        New travel time of every edge (s), index = edge number.

    Returns
    -------
    float
        Seconds taken (the matrix recomputation dominates).

    Raises
    ------
    ValueError
        See :func:`check_edge_times`.
    """
    t0 = time.perf_counter()
    t = check_edge_times(net, edge_time)
    net.edge_time[:] = t.astype(net.edge_time.dtype)
    times, pred = all_pairs(net.n_nodes, net.edge_from, net.edge_to, net.edge_time,
                            arc_from=net.arc_from, arc_to=net.arc_to)
    net.times[...] = times
    net.predecessors[...] = pred
    net.update_best_edges()
    return time.perf_counter() - t0
