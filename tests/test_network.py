"""Network: matrix against brute-force Dijkstra, caching, unreachable pairs, paths."""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
import pytest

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
    for u, w, t in zip(net.edge_from, net.edge_to, net.edge_time, strict=True):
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

    monkeypatch.setattr(
        sumolib.net, "readNet", lambda *a, **k: (_ for _ in ()).throw(AssertionError("cache miss"))
    )
    b = load_network(scn.net_file)
    assert np.array_equal(a.times, b.times) and a.edge_ids == b.edge_ids
    monkeypatch.undo()
    c = load_network(scn.net_file, turn_aware=True)  # no missing turn: the same network
    assert c.n_nodes == a.n_nodes and np.array_equal(a.times, c.times)


# ---------------------------------------------------------------- turn-aware matrix
def _line_graph_times(net, banned):
    """Brute force: Dijkstra on the line graph (edge -> allowed next edge, weight = its time)."""
    g = nx.DiGraph()
    g.add_nodes_from(range(net.n_edges))
    for a in range(net.n_edges):
        for b in range(net.n_edges):
            if net.node_ids[int(net.edge_to[a])].split("#")[0] == _junction(net, b) \
                    and (a, b) not in banned:
                g.add_edge(a, b, weight=float(net.edge_time[b]))
    return {a: nx.single_source_dijkstra_path_length(g, a) for a in range(net.n_edges)}


def _junction(net, b):
    return net.node_ids[int(net.edge_from[b])].split("#")[0]


def _ban_net(turn_aware):
    # 0 -a-> 1 -b-> 2 and a detour 1 -c-> 3 -d-> 1; the straight turn a->b is banned, so from
    # the end of a the way onto b is the loop c, d (the node matrix would drive a->b at once)
    ef, et = [0, 1, 1, 3], [1, 2, 3, 1]
    return from_arrays([f"n{i}" for i in range(4)], np.arange(8.0).reshape(4, 2),
                       ["a", "b", "c", "d"], ef, et, [5.0, 7.0, 3.0, 2.0],
                       missing_turns=[(0, 1)], turn_aware=turn_aware)


def test_turn_ban_is_respected_by_a_turn_aware_matrix():
    plain, aware = _ban_net(False), _ban_net(True)
    assert plain.loc_time(0, 1) == 7.0 and plain.path_edges(0, 1) == [1]
    assert not plain.turn_allowed(0, 1)  # recorded, but the node matrix drives it
    assert aware.loc_time(0, 1) == 3.0 + 2.0 + 7.0
    assert aware.path_edges(0, 1) == [2, 3, 1]
    assert aware.loc_time(3, 1) == 7.0  # d -> b is allowed: straight on
    assert aware.turn_aware and not plain.turn_aware
    # junction 1 is split: entries {a} and {d} differ, exits {c} and {b} differ
    assert aware.n_nodes == 4 + 3 and aware.node_ids[1] == "n1"
    assert set(aware.node_ids[4:]) == {"n1#in1", "n1#out0", "n1#out1"}
    assert np.allclose(aware.node_xy[4:], aware.node_xy[1])
    assert len(aware.arc_from) == 3  # a->c, d->b, d->c (not a->b)
    assert sorted(aware.largest_scc_edges().tolist()) == [2, 3]


def test_turn_aware_matrix_equals_line_graph_dijkstra_on_random_graphs():
    rng = np.random.default_rng(7)
    for _ in range(20):
        n, m = 7, 18
        ef = rng.integers(0, n, size=m)
        et = rng.integers(0, n, size=m)
        tt = rng.uniform(1.0, 10.0, size=m).astype(np.float32)
        pairs = [(a, b) for a in range(m) for b in range(m) if et[a] == ef[b]]
        banned = [p for p in pairs if rng.random() < 0.35]
        net = from_arrays([f"j{i}" for i in range(n)], np.zeros((n, 2)),
                          [f"e{i}" for i in range(m)], ef, et, tt,
                          missing_turns=banned, turn_aware=True)
        ref = _line_graph_times(net, set(banned))
        for a, b in itertools.product(range(m), repeat=2):
            if a == b:
                continue
            want = ref[a].get(b, np.inf)
            assert np.isclose(net.loc_time(a, b), want, rtol=1e-5, atol=1e-4), (a, b)
            if np.isfinite(want):
                path = [a, *net.path_edges(a, b)]
                assert all(net.turn_allowed(x, y) for x, y in itertools.pairwise(path))
                assert all(net.edge_to[x] == net.edge_from[y] or
                           _junction(net, y) == net.node_ids[int(net.edge_to[x])].split("#")[0]
                           for x, y in itertools.pairwise(path))
                assert np.isclose(sum(net.edge_time[e] for e in path[1:]), want, rtol=1e-5)


def test_without_missing_turns_turn_aware_changes_nothing():
    a = _toy()
    ef, et, tt = a.edge_from, a.edge_to, a.edge_time
    b = from_arrays(a.node_ids, a.node_xy, a.edge_ids, ef, et, tt, turn_aware=True)
    assert b.n_nodes == a.n_nodes and not b.turn_aware
    assert np.array_equal(a.times, b.times) and np.array_equal(a.predecessors, b.predecessors)


def test_split_rejects_a_turn_between_edges_that_do_not_meet():
    with pytest.raises(ValueError, match="does not end where edge 2 starts"):
        from_arrays(["x", "y", "z"], np.zeros((3, 2)), ["p", "q", "r"], [0, 1, 2], [1, 2, 0],
                    [1.0, 1.0, 1.0], missing_turns=[(0, 2)], turn_aware=True)


@pytest.mark.data
def test_turn_aware_bologna_matches_sumos_router_and_its_cache():
    """On a real net with turn bans the matrix is SUMO's fastest path (skips without data)."""
    import os
    import random
    from pathlib import Path

    import sumolib

    root = (
        os.environ.get("SUMO_RIDEPOOL_DATA")
        or Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
    )
    net_file = Path(root) / "sumo-bologna-acosta" / "acosta_buslanes.net.xml"
    if not net_file.is_file():
        pytest.skip(f"{net_file} not found")
    plain = load_network(net_file, use_cache=False)
    net = load_network(net_file, turn_aware=True)
    assert len(net.missing_turns) > 0 and net.n_nodes > plain.n_nodes
    cached = load_network(net_file, turn_aware=True)
    assert np.array_equal(cached.times, net.times) and cached.n_nodes == net.n_nodes
    assert np.array_equal(cached.arc_from, net.arc_from)
    sumo = sumolib.net.readNet(str(net_file), withInternal=False)
    rng = random.Random(3)
    longer = 0
    for _ in range(300):
        a, b = rng.randrange(net.n_edges), rng.randrange(net.n_edges)
        if a == b:
            continue
        path, _ = sumo.getFastestPath(sumo.getEdge(net.edge_ids[a]), sumo.getEdge(net.edge_ids[b]),
                                      vClass="passenger")
        if path is None:
            assert np.isinf(net.loc_time(a, b))
            continue
        want = sum(e.getLength() / e.getSpeed() for e in path[1:])
        assert net.loc_time(a, b) == pytest.approx(want, abs=1e-3)
        longer += plain.loc_time(a, b) < want - 1e-3
    assert longer > 0  # the node matrix underestimates some of them
