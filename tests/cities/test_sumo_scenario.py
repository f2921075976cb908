"""The sumo_scenario recipe: an existing SUMO scenario linked from the data folder, run as is."""

from __future__ import annotations

import subprocess

import pandas as pd
import pytest
import sumolib

from sumo_ridepool.cities.build import ensure_built
from sumo_ridepool.cities.sumo_scenario import vclass_edge_scc
from sumo_ridepool.config import load_scenario

from .conftest import REPO, data_root

NODES = {"a": (0, 0), "b": (600, 0), "c": (600, 600), "d": (0, 600), "e": (1200, 0)}
ROADS = [("a", "b"), ("b", "c"), ("c", "d"), ("d", "a")]


def _mini_data(folder):
    """A 4-node two-way square plus a bus-only spur b -> e -> b, a route file and a vType file."""
    folder.mkdir(parents=True)
    (folder / "n.nod.xml").write_text(
        "<nodes>"
        + "".join(
            f'<node id="{k}" x="{x}" y="{y}" type="priority"/>' for k, (x, y) in NODES.items()
        )
        + "</nodes>"
    )
    edges = [
        f'<edge id="{u}{v}" from="{u}" to="{v}" numLanes="1" speed="13.89"/>'
        for a, b in ROADS
        for u, v in ((a, b), (b, a))
    ]
    edges += [
        '<edge id="be" from="b" to="e" numLanes="1" speed="13.89" allow="bus"/>',
        '<edge id="eb" from="e" to="b" numLanes="1" speed="13.89" allow="bus"/>',
    ]
    (folder / "n.edg.xml").write_text("<edges>" + "".join(edges) + "</edges>")
    subprocess.run(
        [
            sumolib.checkBinary("netconvert"),
            "-n",
            str(folder / "n.nod.xml"),
            "-e",
            str(folder / "n.edg.xml"),
            "--no-internal-links",
            "-o",
            str(folder / "mini.net.xml"),
        ],
        check=True,
        capture_output=True,
    )
    (folder / "bg.rou.xml").write_text(
        '<routes><vehicle id="bg0" depart="0" type="car"><route edges="ab bc cd"/></vehicle>'
        "</routes>"
    )
    (folder / "types.add.xml").write_text('<additional><vType id="car"/></additional>')


def _scenario(tmp_path, root, *, files=("mini.net.xml", "bg.rou.xml", "types.add.xml")):
    scn = tmp_path / "scenarios"
    scn.mkdir()
    net, rou, add = (f"../gen/mini/{f}" for f in files)
    (scn / "mini.sumocfg").write_text(
        f'<configuration><input><net-file value="{net}"/><route-files value="{rou}"/>'
        f'<additional-files value="{add}"/></input></configuration>'
    )
    (scn / "mini.toml").write_text(f"""
[scenario]
name = "mini"
horizon_s = 600
drain_s = 300
[build]
recipe = "sumo_scenario"
data_root = "{root}"
data_folder = "mini"
n_requests = 20
seed = 3
[fleet]
size = 2
capacity = 2
placement = "file"
placement_file = "../gen/mini.fleet.csv"
[requests]
file = "../gen/mini.requests.csv"
[dispatcher]
name = "greedy"
""")
    return scn / "mini.sumocfg"


def test_vclass_scc_leaves_bus_only_edges_out(tmp_path):
    _mini_data(tmp_path / "data" / "mini")
    scc = set(vclass_edge_scc(tmp_path / "data" / "mini" / "mini.net.xml"))
    assert scc == {f"{u}{v}" for a, b in ROADS for u, v in ((a, b), (b, a))}


def test_links_demand_and_fleet(tmp_path):
    root = tmp_path / "data"
    _mini_data(root / "mini")
    cfg = _scenario(tmp_path, root)
    scn = load_scenario(cfg)
    ensure_built(scn.settings, cfg.parent, sumocfg=cfg, progress=False)
    gen = tmp_path / "gen"
    for name in ("mini.net.xml", "bg.rou.xml", "types.add.xml"):
        link = gen / "mini" / name
        assert link.is_symlink() and link.resolve() == (root / "mini" / name).resolve()
    req = pd.read_csv(gen / "mini.requests.csv", dtype=str)
    fleet = pd.read_csv(gen / "mini.fleet.csv", dtype=str)
    ok = set(vclass_edge_scc(root / "mini" / "mini.net.xml"))
    assert len(req) == 20 and set(req["origin_edge"]) | set(req["destination_edge"]) <= ok
    assert len(fleet) == 2 and set(fleet["edge"]) <= ok
    mtime = (gen / "mini.requests.csv").stat().st_mtime_ns
    ensure_built(scn.settings, cfg.parent, sumocfg=cfg, progress=False)  # cached
    assert (gen / "mini.requests.csv").stat().st_mtime_ns == mtime
    # and it runs: the fleet inside the scenario's own background vehicle
    from sumo_ridepool.compose import run_scenario

    s = run_scenario(scn, tmp_path / "run", progress=False)
    assert s["complete"] and s["served"] > 0 and s["adapter_errors"] == 0


def test_missing_file_is_named(tmp_path):
    root = tmp_path / "data"
    _mini_data(root / "mini")
    cfg = _scenario(tmp_path, root, files=("mini.net.xml", "nope.rou.xml", "types.add.xml"))
    scn = load_scenario(cfg)
    with pytest.raises(FileNotFoundError, match=r"nope\.rou\.xml"):
        ensure_built(scn.settings, cfg.parent, sumocfg=cfg, progress=False)
    with pytest.raises(FileNotFoundError, match="no-such-folder"):
        ensure_built(
            {**scn.settings, "build": {**scn.settings["build"], "data_folder": "no-such-folder"}},
            cfg.parent,
            sumocfg=cfg,
            progress=False,
        )


def _bologna(tmp_path, overrides=()):
    """The shipped Bologna scenario pointed at the shared data (skips without it)."""
    import shutil

    root = data_root()
    if not (root / "sumo-bologna-acosta" / "acosta.rou.xml").is_file():
        pytest.skip(f"sumo-bologna-acosta not found under {root}")
    scn_dir = tmp_path / "scenarios"
    scn_dir.mkdir()
    shutil.copy(REPO / "scenarios" / "bologna-acosta.sumocfg", scn_dir)
    text = (REPO / "scenarios" / "bologna-acosta.toml").read_text()
    (scn_dir / "bologna-acosta.toml").write_text(
        text.replace('data_root = ""', f'data_root = "{root}"')
    )
    return root, load_scenario(scn_dir / "bologna-acosta.sumocfg", list(overrides))


@pytest.mark.data
def test_bologna_builds(tmp_path, caplog):
    """The shipped Bologna scenario links the real files and draws its demand (no data: skip)."""
    root, scn = _bologna(tmp_path)
    scn_dir = scn.sumocfg.parent
    assert scn.settings["network"]["turn_aware"] is True
    ensure_built(scn.settings, scn_dir, sumocfg=scn.sumocfg, progress=False)
    # its sidecar sets network.turn_aware: no warning suggesting it (issue 22)
    assert "turn_aware = true respects them" not in caplog.text
    assert scn.net_file.resolve() == (root / "sumo-bologna-acosta" / "acosta_buslanes.net.xml")
    assert [p.name for p in scn.route_files] == ["acosta.rou.xml", "acosta_busses.rou.xml"]
    from sumo_ridepool.network import load_network
    from sumo_ridepool.requests import load_requests

    net = load_network(scn.net_file, use_cache=False)
    tab = load_requests(
        scn.path(scn.settings["requests"]["file"]), net, horizon_s=3600, max_passengers=4
    )
    assert len(tab.accepted) == 300 and len(tab.refused) == 0


@pytest.mark.data
@pytest.mark.parametrize("turn_aware", [False, True])
def test_bologna_run_with_background_traffic_replays_exactly(tmp_path, turn_aware):
    """A fleet run inside real traffic replays record for record (skips without data).

    Regression: the adapter's router fallback (``simulation.findRoute``) changes SUMO's
    state; unlogged, the replay diverged (1,969 of 2,071 trip records differed). With the
    turn-aware matrix the adapter never needs SUMO's router: every planned path is one SUMO
    can drive.
    """
    import argparse

    from sumo_ridepool import replay as rp
    from sumo_ridepool.compose import run_scenario

    _, scn = _bologna(tmp_path, ["scenario.horizon_s=600", "scenario.drain_s=300",
                                 "network.update_every_epochs=2",
                                 f"network.turn_aware={str(turn_aware).lower()}"])
    s = run_scenario(scn, tmp_path / "run", progress=False)
    assert s["status"] == "complete" and s["adapter_errors"] == 0
    assert (s["router_fallbacks"] == 0) if turn_aware else (s["router_fallbacks"] > 0)
    ns = argparse.Namespace(run_dir=tmp_path / "run", headless=True, screenshot=None, at=None,
                            out=tmp_path / "rep", display=None, window_size="1280,800",
                            exaggeration=None, delay=0.0, quiet=True)
    assert rp.run(ns) == 0
    cmp = rp.compare_outputs(tmp_path / "run", tmp_path / "rep")
    assert cmp["tripinfo"] > 2000  # background traffic included
    assert cmp["tripinfo_differ"] == 0 and cmp["stops_differ"] == 0


@pytest.mark.data
def test_sweep_variant_with_its_own_build_seed_builds_its_files(tmp_path):
    """A variant that sets build.* names the request and fleet files its recipe builds with
    those settings (the documented per-seed Bologna sweep); a path named without build
    settings must still exist (skips without data)."""
    from sumo_ridepool.batch.grid import Grid, Variant
    from sumo_ridepool.batch.sweep import prepare_builds

    _, scn = _bologna(tmp_path)
    gen = "../networks/generated"
    grid = Grid()
    grid.add_variant(Variant.parse(f"s7:build.seed=7,requests.file={gen}/bo-s7.requests.csv,"
                                   f"fleet.placement_file={gen}/bo-s7.fleet.csv"))
    assert prepare_builds(list(grid.runs()), scn.sumocfg, progress=False) == {}
    out = scn.sumocfg.parent.parent / "networks" / "generated"
    assert len(pd.read_csv(out / "bo-s7.requests.csv")) == 300
    assert len(pd.read_csv(out / "bo-s7.fleet.csv")) == 10
    plain = Grid()
    plain.add_variant(Variant.parse(f"x:requests.file={gen}/nope.csv"))
    errors = prepare_builds(list(plain.runs()), scn.sumocfg, progress=False)
    assert "never generated by the recipe" in next(iter(errors.values()))


def test_uniform_demand_validates_and_keeps_the_stamp_parameters():
    from sumo_ridepool.cities.sumo_scenario import UniformDemand

    # the stamp parameters (and so the cached tables' hashes) are those of the former keywords
    assert UniformDemand(fleet_size=3).params() == {
        "seed": 1, "n_requests": 600, "horizon_s": 3600.0, "min_trip_m": 400.0,
        "vclass": "passenger", "fleet_file": "", "fleet_size": 3,
    }
    for bad in ({"n_requests": 0}, {"horizon_s": 0}):
        with pytest.raises(ValueError, match="n_requests must be >= 1 and horizon_s > 0"):
            UniformDemand(**bad)
    for bad in ({"min_trip_m": -1}, {"fleet_size": -1}):
        with pytest.raises(ValueError, match="min_trip_m and fleet_size must be >= 0"):
            UniformDemand(**bad)
