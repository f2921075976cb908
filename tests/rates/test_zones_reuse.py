"""Zones are a derived file of (network, t_M): solved once, reused whatever the time limit,
readable from the CSV of the ``zones`` command (``rates.zones_file``)."""

from __future__ import annotations

import numpy as np
import pytest

from sumo_ridepool.compose import run_scenario
from sumo_ridepool.network import load_network
from sumo_ridepool.rates import zones as zmod
from sumo_ridepool.rates.factory import make_rate
from sumo_ridepool.rates.zones import compute_zones, read_zones_csv, write_zones_csv


@pytest.fixture
def count_solves(monkeypatch):
    """Count the ILP solves (the real solver still runs)."""
    calls = []
    real = zmod.solve_cover_ilp

    def counting(*args, **kwargs):
        calls.append(kwargs.get("time_limit"))
        return real(*args, **kwargs)

    monkeypatch.setattr(zmod, "solve_cover_ilp", counting)
    return calls


def test_cache_key_has_no_time_limit(grid, count_solves):
    a = compute_zones(grid, t_max=40.0, time_limit=5.0)
    b = compute_zones(grid, t_max=40.0, time_limit=50.0)  # another limit: same zones, no solve
    assert count_solves == [5.0]
    assert b.cached and not a.cached
    np.testing.assert_array_equal(a.node_zone, b.node_zone)
    compute_zones(grid, t_max=60.0, time_limit=5.0)  # another t_M is another derived file
    assert len(count_solves) == 2
    c = compute_zones(grid, t_max=40.0, time_limit=50.0, refresh=True)  # replaces the cache
    assert len(count_solves) == 3 and not c.cached
    assert compute_zones(grid, t_max=40.0).time_limit == 50.0 and len(count_solves) == 3


def test_zones_csv_round_trip(grid, tmp_path):
    z = compute_zones(grid, t_max=40.0, use_cache=False)
    path = write_zones_csv(grid, z, tmp_path / "g.zones.csv")
    back = read_zones_csv(grid, path)
    np.testing.assert_array_equal(back.node_zone, z.node_zone)
    np.testing.assert_array_equal(back.centers, z.centers)
    assert back.status == "file"
    # a rate takes the file instead of solving
    rate = make_rate("rej_pf", grid, seed=1, params={"zones_file": str(path)})
    assert rate.zones.n_zones == z.n_zones


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda t: t.replace("node_id", "node"), "missing column"),
        (lambda t: t.replace("n0_0,", "nX,", 1), r"row 2: node_id 'nX' is not a node"),
        (lambda t: t.replace("\nn0_1,0", "\nn0_1,zero", 1), "is not an integer"),
        (lambda t: "\n".join(t.splitlines()[:-1]) + "\n", "have no zone"),
        (lambda t: t + t.splitlines()[1] + "\n", "appears twice"),
    ],
)
def test_zones_csv_is_validated(grid, tmp_path, edit, match):
    z = compute_zones(grid, t_max=40.0, use_cache=False)
    path = write_zones_csv(grid, z, tmp_path / "g.zones.csv")
    text = path.read_text()
    assert "\nn0_1,0" in text or "n0_1" in text
    path.write_text(edit(text))
    with pytest.raises(ValueError, match=match):
        read_zones_csv(grid, path)


RUN = [
    "dispatcher.name=rtv",
    "scenario.mover=python",
    "build.n_requests=40",
    "scenario.horizon_s=600",
    "build.window_s=600",
    "scenario.drain_s=600",
    "anticipation.technique=rewards",
    "anticipation.rate=rej_pf",
    "anticipation.theta=2.0",
    "rates.t_max=60.0",
]


def test_second_rej_pf_run_spends_no_time_on_zones(tiny, tmp_path, count_solves, monkeypatch):
    monkeypatch.setenv("SUMO_RIDEPOOL_CACHE", str(tmp_path / "cache"))
    first = run_scenario(tiny(*RUN, "rates.time_limit=30.0"), tmp_path / "a", progress=False)
    assert len(count_solves) == 1
    # another run (other seed, other time limit) on the same network and t_M: no solve
    second = run_scenario(tiny(*RUN, "rates.time_limit=60.0", "scenario.seed=2"),
                          tmp_path / "b", progress=False)
    assert len(count_solves) == 1
    assert first["requests"] == second["requests"] > 0
    # the same zones given as a file (the zones command's CSV): no solve either
    scn = tiny(*RUN)
    nc = scn.settings["network"]
    net = load_network(scn.net_file, vclass=nc["vclass"], time_factor=nc["time_factor"],
                       edge_penalty_s=nc["edge_penalty_s"])
    zfile = write_zones_csv(net, compute_zones(net, t_max=60.0), tmp_path / "z.csv")
    assert len(count_solves) == 1
    third = run_scenario(tiny(*RUN, f"rates.zones_file='{zfile}'"), tmp_path / "c",
                         progress=False)
    assert len(count_solves) == 1
    assert third["served"] == first["served"]
