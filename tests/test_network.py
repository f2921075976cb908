"""Network: matrix against brute-force Dijkstra, caching, unreachable pairs, paths."""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np

from sumo_ridepool.network import from_arrays, load_network


def _toy():
    # 0 -> 1 -> 2 -> 0 cycle, 1 <-> 3, a parallel slower 0 -> 1, and node 4 only reachable
    ef = [0, 1, 2, 1, 3, 0, 2]
    et = [1, 2, 0, 3, 1, 1, 4]
    tt = [5.0, 7.0, 3.0, 2.0, 2.0, 9.0, 1.0]
    return from_arrays([f"n{i}" for i in range(5)], np.zeros((5, 2)),
                       [f"e{i}" for i in range(7)], ef, et, tt)


def test_matrix_matches_networkx_and_unreachable_is_inf():
    net = _toy()
    g = nx.DiGraph()
    for u, w, t in zip(net.edge_from, net.edge_to, net.edge_time):
        if not g.has_edge(u, w) or g[u][w]["weight"] > t:
            g.add_edge(int(u), int(w), weight=float(t))
    for u, w in itertools.product(range(5), repeat=2):
        try:
            ref = nx.shortest_path_length(g, u, w, weight="weight")
        except nx.NetworkXNoPath:
            ref = np.inf
        assert net.times[u, w] == np.float32(ref)
    assert np.isinf(net.times[4, 0])
    assert np.isinf(net.loc_time(6, 0))  # from e6 (ends at 4) nothing is reachable


def test_loc_time_and_paths():
    net = _toy()
    assert net.loc_time(0, 0) == 0.0
    # end of e0 (node 1) -> end of e2 (node 0): 1 -> 2 via e1 (7), then e2 (3)
    assert net.loc_time(0, 2) == 10.0
    assert net.path_edges(0, 2) == [1, 2]
    path = net.path_edges(2, 3)  # node 0 -> 1 uses the fast parallel edge e0, then e3
    assert path == [0, 3]
    assert sum(net.edge_time[e] for e in path) == net.loc_time(2, 3)
    assert np.allclose(net.loc_times(np.array([0, 2]), np.array([2, 3])), [10.0, 7.0])


def test_sumo_net_cached_by_hash(tiny, monkeypatch):
    from sumo_ridepool.compose import prepare

    scn = tiny()
    prepare(scn, progress=False)
    a = load_network(scn.net_file)
    assert a.n_nodes == 25 and a.times.dtype == np.float32
    assert len(a.missing_turns) == 0  # turnarounds everywhere, corners included
    import sumolib

    monkeypatch.setattr(sumolib.net, "readNet", lambda *a, **k: (_ for _ in ()).throw(AssertionError("cache miss")))
    b = load_network(scn.net_file)
    assert np.array_equal(a.times, b.times) and a.edge_ids == b.edge_ids
