"""OSMnx GraphML -> SUMO net on a tiny graph written in the test, and the real Shenzhen graph."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sumo_ridepool.cities.graphml import build_graphml_net, parse_maxspeed, read_graphml

from .conftest import REPO, data_root

# a 3 x 2 block of two-way residential streets, 0.001 deg (~100 m) apart, plus:
# a footway (dropped), a one-way primary with maxspeed "50 mph" and 4 lanes, a dead-end
# one-way spur (outside the SCC), a self-loop (dropped)
NODES = {
    "1": (114.000, 22.500),
    "2": (114.001, 22.500),
    "3": (114.002, 22.500),
    "4": (114.000, 22.501),
    "5": (114.001, 22.501),
    "6": (114.002, 22.501),
    "7": (114.003, 22.502),
}
TWO_WAY = [("1", "2"), ("2", "3"), ("4", "5"), ("5", "6"), ("1", "4"), ("2", "5"), ("3", "6")]


def _graphml(path, *, extra_edges=(), crs="epsg:4326"):
    keys = ["osmid", "highway", "oneway", "length", "maxspeed", "lanes", "geometry"]
    head = [
        '<?xml version="1.0" encoding="utf-8"?>',
        '<graphml xmlns="http://graphml.graphdrawing.org/xmlns">',
        '<key id="n_x" for="node" attr.name="x" attr.type="string"/>',
        '<key id="n_y" for="node" attr.name="y" attr.type="string"/>',
        '<key id="n_hw" for="node" attr.name="highway" attr.type="string"/>',
        '<key id="g_crs" for="graph" attr.name="crs" attr.type="string"/>',
    ] + [f'<key id="e_{k}" for="edge" attr.name="{k}" attr.type="string"/>' for k in keys]
    body = [f'<graph edgedefault="directed"><data key="g_crs">{crs}</data>']
    for n, (x, y) in NODES.items():
        hw = '<data key="n_hw">traffic_signals</data>' if n == "5" else ""
        body.append(
            f'<node id="{n}"><data key="n_x">{x}</data><data key="n_y">{y}</data>{hw}</node>'
        )

    def edge(u, v, **d):
        data = "".join(f'<data key="e_{k}">{val}</data>' for k, val in d.items())
        body.append(f'<edge source="{u}" target="{v}">{data}</edge>')

    for u, v in TWO_WAY:
        for a, b in ((u, v), (v, u)):
            edge(a, b, highway="residential", oneway="False", length="111.0")
    edge("1", "5", highway="footway", oneway="False", length="150")
    edge(
        "3",
        "7",
        highway="primary",
        oneway="True",
        length="160.5",
        maxspeed="50 mph",
        lanes="4",
        geometry="LINESTRING (114.002 22.5, 114.0028 22.5012, 114.003 22.502)",
    )
    edge("6", "6", highway="residential", oneway="False", length="20")
    for u, v, d in extra_edges:
        edge(u, v, **d)
    path.write_text("\n".join(head + body + ["</graph></graphml>"]), encoding="utf-8")
    return path


def test_parse_maxspeed():
    assert parse_maxspeed("40") == 40.0
    assert parse_maxspeed("30 mph") == pytest.approx(48.28032)
    assert parse_maxspeed("['50', '30']") == 30.0
    assert parse_maxspeed("signals") is None and parse_maxspeed(None) is None


def test_read_keeps_drivable(tmp_path):
    g = read_graphml(_graphml(tmp_path / "g.graphml"))
    assert g.counts["not_drivable"] == 1 and g.counts["self_loops"] == 1
    assert len(g.edge_id) == 2 * len(TWO_WAY) + 1
    k = g.edge_id.index("3_7_0")
    assert g.speed[k] == pytest.approx(50 * 1.609344 / 3.6)
    assert g.lanes[k] == 4 and g.length[k] == 160.5
    r = g.edge_id.index("1_2_0")
    assert g.speed[r] == pytest.approx(30 / 3.6) and g.lanes[r] == 1


def test_build_net(tmp_path):
    import sumolib

    from sumo_ridepool.network import load_network

    net_file = build_graphml_net(
        _graphml(tmp_path / "g.graphml"), tmp_path / "g.net.xml", progress=False
    )
    net = sumolib.net.readNet(str(net_file))
    ids = {e.getID() for e in net.getEdges()}
    # the one-way spur 3 -> 7 cannot be left: outside the SCC; the footway is gone
    assert ids == {f"{a}_{b}_0" for u, v in TWO_WAY for a, b in ((u, v), (v, u))}
    assert net.hasGeoProj()
    for e in net.getEdges():  # OSM length and class speed kept exactly
        assert e.getLength() == pytest.approx(111.0)
        assert e.getSpeed() == pytest.approx(30 / 3.6, rel=1e-4)
    road = load_network(net_file, use_cache=False)
    assert len(road.missing_turns) == 0  # every movement, U-turns included, exists in SUMO
    assert np.isfinite(road.times).all()
    rep = json.loads((tmp_path / "g.build.json").read_text())
    assert rep["edges_kept"] == 14 and rep["dropped_edges_scc"] == 1 and rep["not_drivable"] == 1
    mtime = net_file.stat().st_mtime_ns
    build_graphml_net(tmp_path / "g.graphml", net_file, progress=False)  # cached
    assert net_file.stat().st_mtime_ns == mtime


def test_speed_factor_slows_sumo_and_the_matrix(tmp_path):
    import sumolib

    from sumo_ridepool.network import load_network

    g = _graphml(tmp_path / "g.graphml")
    fast = build_graphml_net(g, tmp_path / "fast.net.xml", progress=False)
    slow = build_graphml_net(g, tmp_path / "slow.net.xml", speed_factor=0.4, progress=False)
    for e in sumolib.net.readNet(str(slow)).getEdges():
        assert e.getSpeed() == pytest.approx(0.4 * 30 / 3.6, rel=1e-3)
    a, b = (load_network(f, use_cache=False).times for f in (fast, slow))
    off = ~np.eye(len(a), dtype=bool)
    assert b[off] == pytest.approx(a[off] / 0.4, rel=1e-3)
    rep = json.loads((tmp_path / "slow.build.json").read_text())
    assert rep["params"]["speed_factor"] == 0.4
    assert "speed_factor" not in json.loads((tmp_path / "fast.build.json").read_text())["params"]
    with pytest.raises(ValueError, match="speed_factor"):
        build_graphml_net(g, tmp_path / "bad.net.xml", speed_factor=0.0, progress=False)


def test_traffic_lights_option(tmp_path):
    import sumolib

    net_file = build_graphml_net(
        _graphml(tmp_path / "g.graphml"),
        tmp_path / "t.net.xml",
        traffic_lights=True,
        progress=False,
    )
    tls = sumolib.net.readNet(str(net_file)).getTrafficLights()
    assert [t.getID() for t in tls] == ["5"]


def test_bad_inputs(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_graphml(tmp_path / "none.graphml")
    (tmp_path / "junk.graphml").write_text("<graphml><graph", encoding="utf-8")
    with pytest.raises(ValueError, match="not a readable GraphML"):
        read_graphml(tmp_path / "junk.graphml")
    with pytest.raises(ValueError, match="crs"):
        read_graphml(_graphml(tmp_path / "p.graphml", crs="epsg:32650"))
    bad = _graphml(
        tmp_path / "b.graphml",
        extra_edges=[("1", "3", {"highway": "primary", "geometry": "POINT (1 2)"})],
    )
    with pytest.raises(ValueError, match=r"edge 1 -> 3.*LINESTRING"):
        read_graphml(bad)


def _add_scenario(scn_dir, name: str, root):
    """``scenarios/NAME.sumocfg`` and its sidecar pointed at the shared data."""
    import shutil

    from sumo_ridepool.config import load_scenario

    shutil.copy(REPO / "scenarios" / f"{name}.sumocfg", scn_dir)
    text = (REPO / "scenarios" / f"{name}.toml").read_text()
    (scn_dir / f"{name}.toml").write_text(text.replace('data_root = ""', f'data_root = "{root}"'))
    return load_scenario(scn_dir / f"{name}.sumocfg")


@pytest.fixture(scope="module")
def shenzhen_built(tmp_path_factory):
    """A folder (``scenarios/``, ``networks/generated/``) with the shipped Shenzhen scenario
    built from the real GraphML, once for both tests below (skips without the data). Read
    only: the paper test builds in a copy."""
    from sumo_ridepool.cities.build import ensure_built

    root = data_root()
    if not (root / "shenzhen-futian-osmnx" / "G.graphml").is_file():
        pytest.skip(f"shenzhen-futian-osmnx/G.graphml not found under {root}")
    base = tmp_path_factory.mktemp("shenzhen")
    scn_dir = base / "scenarios"
    scn_dir.mkdir()
    scn = _add_scenario(scn_dir, "shenzhen", root)
    ensure_built(scn.settings, scn_dir, sumocfg=scn.sumocfg, progress=False)
    return base


@pytest.mark.data
def test_shenzhen_recipe(shenzhen_built):
    """The shipped scenario builds from the real GraphML (skips without the data)."""
    from sumo_ridepool.config import load_scenario
    from sumo_ridepool.network import load_network
    from sumo_ridepool.requests import load_requests

    scn = load_scenario(shenzhen_built / "scenarios" / "shenzhen.sumocfg")
    rep = json.loads(scn.net_file.with_name("shenzhen-futian.build.json").read_text())
    assert (rep["nodes_kept"], rep["edges_kept"]) == (1095, 2130)  # SOURCE.md's SCC
    net = load_network(scn.net_file, use_cache=False)
    assert len(net.missing_turns) == 0
    tab = load_requests(
        scn.path(scn.settings["requests"]["file"]), net, horizon_s=43_200, max_passengers=5
    )
    assert len(tab.accepted) == 311 and len(tab.refused) == 0
    assert set(tab.accepted["time_s"] // 3600) == set(range(12))


@pytest.mark.data
def test_shenzhen_paper_scenario_builds_and_runs(shenzhen_built, tmp_path):
    """scenarios/shenzhen-paper: shenzhen's net with slower roads and the same 311 requests;
    it runs (the first 30 minutes, SUMO mover: seconds)."""
    import shutil

    import pandas as pd

    from sumo_ridepool.cities.build import ensure_built
    from sumo_ridepool.compose import run_scenario
    from sumo_ridepool.config import load_scenario
    from sumo_ridepool.network import load_network

    root = data_root()
    base = tmp_path / "shenzhen"
    shutil.copytree(shenzhen_built, base)  # shenzhen built (up to date: not built again)
    scn_dir = base / "scenarios"
    built = {}
    for name in ("shenzhen", "shenzhen-paper"):
        scn = _add_scenario(scn_dir, name, root)
        ensure_built(scn.settings, scn_dir, sumocfg=scn.sumocfg, progress=False)
        built[name] = (scn, pd.read_csv(scn.path(scn.settings["requests"]["file"]),
                                        dtype={"origin_edge": str, "destination_edge": str}))
    (fast, uniform), (slow, same) = built["shenzhen"], built["shenzhen-paper"]
    assert slow.net_file != fast.net_file
    pd.testing.assert_frame_equal(same, uniform)  # the same 311 synthetic requests
    factor = slow.settings["build"]["speed_factor"]
    assert 0 < factor < 1
    a, b = (load_network(s.net_file, use_cache=False).times for s in (fast, slow))
    assert np.median(b[a > 0] / a[a > 0]) == pytest.approx(1 / factor, rel=0.02)
    scn = load_scenario(scn_dir / "shenzhen-paper.sumocfg",
                        ["scenario.horizon_s=1800", "scenario.drain_s=900"])
    summary = run_scenario(scn, tmp_path / "run", progress=False)
    assert summary["complete"] is True
    assert summary["requests"] == int((same["time_s"] < 1800).sum()) > 0
