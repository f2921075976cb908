"""Zones ILP: coverage, optimality against brute force, cache, fallbacks."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

from sumo_ridepool.network import from_arrays
from sumo_ridepool.rates.zones import (
    Zones,
    assign_to_centers,
    compute_zones,
    coverage,
    greedy_cover,
    write_zones_csv,
)


def brute_min_centres(times: np.ndarray, t_max: float) -> int:
    n = times.shape[0]
    cover = times <= t_max
    np.fill_diagonal(cover, True)
    for k in range(1, n + 1):
        for subset in itertools.combinations(range(n), k):
            if cover[list(subset)].any(axis=0).all():
                return k
    raise AssertionError("unreachable")


def random_digraph(n: int, seed: int):
    rng = np.random.default_rng(seed)
    ef, et = [], []
    for u in range(n):  # a ring keeps it strongly connected, plus random chords
        ef.append(u)
        et.append((u + 1) % n)
    for _ in range(n):
        u, w = rng.integers(0, n, size=2)
        if u != w:
            ef.append(int(u))
            et.append(int(w))
    tt = rng.uniform(20, 120, size=len(ef)).round(0)
    xy = rng.uniform(0, 1000, size=(n, 2))
    return from_arrays([f"v{i}" for i in range(n)], xy, [f"e{i}" for i in range(len(ef))],
                       ef, et, tt)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_ilp_optimum_equals_brute_force(seed):
    net = random_digraph(11, seed)
    z = compute_zones(net, t_max=100.0, time_limit=20.0, use_cache=False)
    assert z.status == "Optimal"
    assert z.gap == 0.0
    assert z.n_zones == brute_min_centres(net.times, 100.0)
    assert z.n_zones <= z.greedy_zones
    assert z.seconds >= 0


def test_every_node_within_t_max_of_its_closest_centre(grid):
    z = compute_zones(grid, t_max=40.0, time_limit=20.0, use_cache=False)
    d = grid.times[z.centers[z.node_zone], np.arange(grid.n_nodes)]
    assert np.all(d <= 40.0)
    # the node's centre is its closest one (direction centre -> node)
    np.testing.assert_array_equal(d, grid.times[z.centers].min(axis=0))
    assert np.all(z.node_zone[z.centers] == np.arange(z.n_zones))
    assert np.all(np.diff(z.centers) > 0)
    assert set(np.unique(z.node_zone)) == set(range(z.n_zones))


def test_direction_is_centre_to_node():
    # a -> b 10 s, b -> a 500 s. With t_M = 100, a covers b but b does not cover a.
    net = from_arrays(["a", "b"], np.zeros((2, 2)), ["ab", "ba"], [0, 1], [1, 0], [10.0, 500.0])
    z = compute_zones(net, t_max=100.0, use_cache=False)
    assert z.n_zones == 1 and z.centers.tolist() == [0]
    np.testing.assert_array_equal(z.node_zone, [0, 0])


def test_unreachable_nodes_are_their_own_centre(grid_unreachable):
    z = compute_zones(grid_unreachable, t_max=60.0, use_cache=False)
    assert 15 in z.centers.tolist()
    d = grid_unreachable.times[z.centers[z.node_zone], np.arange(16)]
    assert np.all(d <= 60.0)


def test_greedy_is_a_cover_and_assign():
    net = random_digraph(30, 7)
    cov = coverage(net.times, 90.0)
    g = greedy_cover(cov)
    assert cov[g].toarray().any(axis=0).all()
    nz = assign_to_centers(net.times, g)
    assert np.all(net.times[g[nz], np.arange(30)] <= 90.0)


def test_cache_roundtrip(grid):
    a = compute_zones(grid, t_max=50.0)
    b = compute_zones(grid, t_max=50.0)
    assert not a.cached and b.cached
    np.testing.assert_array_equal(a.centers, b.centers)
    np.testing.assert_array_equal(a.node_zone, b.node_zone)
    assert b.status == a.status and b.seconds == a.seconds
    c = compute_zones(grid, t_max=60.0)
    assert not c.cached


def test_node_limit_is_the_deterministic_budget_and_part_of_the_key(grid):
    """The node limit shapes the result, so it keys the cache; the time limit does not."""
    a = compute_zones(grid, t_max=45.0, node_limit=1)
    b = compute_zones(grid, t_max=45.0, node_limit=1, time_limit=7.0)  # safety net only
    assert not a.cached and b.cached
    np.testing.assert_array_equal(a.centers, b.centers)
    c = compute_zones(grid, t_max=45.0, node_limit=0)  # no node limit: another cache entry
    assert not c.cached and c.n_zones <= a.n_zones
    again = compute_zones(grid, t_max=45.0, node_limit=1, use_cache=False)  # same budget
    np.testing.assert_array_equal(again.centers, a.centers)
    with pytest.raises(ValueError, match="node_limit"):
        compute_zones(grid, node_limit=-1)


def test_bad_arguments(grid):
    with pytest.raises(ValueError, match="t_max"):
        compute_zones(grid, t_max=0)
    with pytest.raises(ValueError, match="time_limit"):
        compute_zones(grid, time_limit=-1)
    with pytest.raises(ValueError, match="square"):
        compute_zones(np.zeros((2, 3)))


def test_from_node_zone_and_csv(grid, tmp_path):
    z = Zones.from_node_zone(np.arange(16) // 4, n_zones=5)
    assert z.n_zones == 5 and z.status == "given"
    np.testing.assert_array_equal(z.zone_counts(np.array([0, 1, 15, 15])), [2, 0, 0, 2, 0])
    with pytest.raises(ValueError):
        Zones.from_node_zone(np.array([0, 3]), n_zones=2)
    real = compute_zones(grid, t_max=45.0, use_cache=False)
    out = write_zones_csv(grid, real, tmp_path / "z.csv")
    lines = out.read_text().splitlines()
    assert lines[0] == "node_id,zone,center_node_id" and len(lines) == 17
    node_id, zone, centre = lines[1].split(",")
    assert node_id == "n0_0" and centre == grid.node_ids[real.centers[int(zone)]]


def test_zone_files_and_cache_are_checked(grid, tmp_path, caplog):
    """mutmut (issue 23): a negative cached centre, a zone without a centre in a CSV, a
    nested output folder and the error messages survived."""
    from sumo_ridepool.rates.zones import _read_cache, read_zones_csv

    path = tmp_path / "z.npz"
    np.savez(path, meta=json.dumps({}), centers=np.array([3, -1]))
    with caplog.at_level("WARNING"):
        assert _read_cache(path, grid.times, 45.0) is None
    assert f"ignoring zones cache {path}: centres do not fit" in caplog.text
    z = Zones.from_node_zone(np.arange(16) // 4)  # given zones: no centres
    out = write_zones_csv(grid, z, tmp_path / "a" / "b" / "z.csv")  # folders made
    rows = out.read_text().splitlines()
    assert rows[1] == "n0_0,0,"  # a zone without a centre has an empty centre id
    with caplog.at_level("INFO", logger="sumo_ridepool.rates.zones"):
        back = read_zones_csv(grid, out)
    assert f"zones: 4 zones read from {out}" in caplog.text
    np.testing.assert_array_equal(back.node_zone, z.node_zone)
    np.testing.assert_array_equal(back.centers, [-1, -1, -1, -1])
    with pytest.raises(ValueError, match=r"must be 0\.\.2 without gaps; no node in zone 1"):
        bad = tmp_path / "gap.csv"
        bad.write_text("node_id,zone,center_node_id\n" + "".join(
            f"{n},{0 if k < 8 else 2},\n" for k, n in enumerate(grid.node_ids)))
        read_zones_csv(grid, bad)
    with pytest.raises(FileNotFoundError, match=r"nope\.csv"):
        read_zones_csv(grid, tmp_path / "nope.csv")
    with pytest.raises(ValueError, match="node_zone must be a non-empty 1-D array"):
        Zones.from_node_zone(np.array([], dtype=int))


@pytest.mark.parametrize(("body", "error"), [
    ("", r"z\.csv: not a readable CSV \("),
    ("node_id,zonee\n", r"z\.csv: missing column\(s\) zone \(expected node_id, zone, "
                        r"center_node_id\)$"),
    ("node_id,zone\nnope,0\n", r"z\.csv: row 2: node_id 'nope' is not a node of "),
    ("node_id,zone\n{n0},x\n", r"z\.csv: row 2: zone 'x' is not an integer$"),
    ("node_id,zone\n{n0},-1\n", r"z\.csv: row 2: zone -1 is negative$"),
    ("node_id,zone\n{n0},0\n{n0},0\n", r"z\.csv: row 3: node_id '{n0}' appears twice$"),
    ("node_id,zone,center_node_id\n{n0},0,nope\n",
     r"z\.csv: row 2: center_node_id 'nope' is not a node of the network$"),
    ("node_id,zone,center_node_id\n{n0},0,{n0}\n{n1},0,{n1}\n",
     r"z\.csv: row 3: zone 0 has two centres$"),
    ("node_id,zone\n{n0},0\n", r"z\.csv: 15 node\(s\) of the network have no zone, e\.g\. "),
])
def test_every_zones_csv_error_names_the_file_row_and_field(grid, tmp_path, body, error):
    from sumo_ridepool.rates.zones import read_zones_csv

    n0, n1 = grid.node_ids[0], grid.node_ids[1]
    path = tmp_path / "z.csv"
    path.write_text(body.format(n0=n0, n1=n1))
    with pytest.raises(ValueError, match=error.format(n0=n0)):
        read_zones_csv(grid, path)


@pytest.mark.filterwarnings("ignore:Constructing LpVariable:DeprecationWarning")
def test_the_solvers_bound_status_and_start_make_the_zones(grid, monkeypatch):
    """mutmut (issue 23): the bound HiGHS reports, the checks on it, the gap of an optimal
    status, the pulp path without ``add_variable`` (older pulp) and the greedy start."""
    import highspy
    import pulp

    from sumo_ridepool.rates import zones as zmod

    cover = coverage(grid.times, 45.0)
    greedy = greedy_cover(cover)
    best, info = zmod.solve_cover_ilp(cover)  # no start
    assert info["status"] == "Optimal" and best is not None
    assert info["bound"] == pytest.approx(len(best)) == info["objective"]
    starts = []
    real = highspy.Highs.setSolution

    def spy(self, *args):
        starts.append(list(args[-1].col_value))
        return real(self, *args)

    monkeypatch.setattr(highspy.Highs, "setSolution", spy)
    warm, _ = zmod.solve_cover_ilp(cover, start=greedy)
    expect = np.zeros(grid.n_nodes)
    expect[greedy] = 1.0
    assert len(starts) == 1 and starts[0] == expect.tolist()  # the greedy start reaches HiGHS
    monkeypatch.delattr(pulp.LpProblem, "add_variable", raising=False)
    old, _ = zmod.solve_cover_ilp(cover, start=greedy)  # a pulp without add_variable
    np.testing.assert_array_equal(old, warm)
    np.testing.assert_array_equal(warm, best)
    n = len(best)
    for got, (status, bound, gap) in [
        ({"status": "Optimal"}, ("Optimal", n, 0.0)),  # no bound: an optimum is its own
        ({"status": "Optimal", "bound": n + 3.0}, ("Optimal", n, 0.0)),  # above: not a bound
        ({"status": "Optimal", "bound": n - 1e-5}, ("Optimal", n - 1e-5, 0.0)),  # in tolerance
        ({"status": "Solution limit reached", "bound": n - 1.0},
         ("Solution limit reached", n - 1.0, 1.0 / n)),
        ({"status": "Solution limit reached"}, ("Solution limit reached", math.nan, math.nan)),
    ]:
        monkeypatch.setattr(zmod, "solve_cover_ilp", lambda *a, _i=got, **k: (best, dict(_i)))
        z = compute_zones(grid, t_max=45.0, use_cache=False)
        assert (z.status, z.n_zones) == (status, n)
        np.testing.assert_allclose([z.bound, z.gap], [bound, gap], rtol=1e-12)


def test_compute_zones_is_quiet_logs_what_it_does_and_keys_the_cache_by_value(
        grid, capfd, caplog):
    """mutmut (issue 23): the HiGHS log on by default, the ``time_limit`` error, the log
    lines' arguments, the cache's ``t_max`` and ``net_file`` and the float32 matrix hash."""
    from sumo_ridepool.rates.zones import _cache_file

    with pytest.raises(ValueError, match=r"^time_limit must be a finite number > 0, got 0$"):
        compute_zones(grid, time_limit=0)
    times = grid.times.astype(np.float64) * 1.5  # a matrix, not a network: no net_file
    with caplog.at_level("INFO", logger="sumo_ridepool.rates.zones"):
        z = compute_zones(times, t_max=55.0)
    assert capfd.readouterr().out == ""  # HiGHS's log stays off stdout
    msgs = [r.getMessage() for r in caplog.records]
    assert any(m.startswith("zones: solving the set cover of 16 nodes within t_M = 55 s "
                            "(HiGHS node limit 1000, time limit 3600 s") for m in msgs)
    path = _cache_file(times, 55.0, 1000)
    done = [m for m in msgs if m.startswith(f"zones: {z.n_zones} zones (Optimal) in ")]
    assert len(done) == 1 and done[0].endswith(f" s, cached as {path}")
    meta = json.loads(str(np.load(path)["meta"]))
    assert (meta["t_max"], meta["node_limit"], meta["n_nodes"], meta["net_file"]) == (
        55.0, 1000, 16, "")
    # the key is the values (as float32), not the dtype: the same times in float32 hit it
    again = compute_zones(times.astype(np.float32), t_max=55.0)
    assert again.cached
    np.testing.assert_array_equal(again.centers, z.centers)
