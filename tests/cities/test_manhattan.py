"""Manhattan conversion: size, strong connectivity, free-flow times, geo-reference, cache."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from sumo_ridepool.cities.manhattan import (
    build_manhattan_net,
    effective_times,
    missing_turns,
    net_name,
    read_wallar_graph,
)
from sumo_ridepool.cities.scc import sumo_edge_scc

from .conftest import REPO, copy_converted_net, need_geo

#: |length/speed - tt| allowed: netconvert writes lengths and speeds with 4 decimals
#: (``--precision 4``), a relative error below 2e-4 for the slowest edge (0.34 m/s).
REL_TOL = 1e-3
ABS_TOL_S = 2e-3


def test_net_is_large_and_strongly_connected(manhattan_net):
    import sumolib

    net = sumolib.net.readNet(str(manhattan_net), withInternal=False)
    inside, outside = sumo_edge_scc(manhattan_net)
    nodes = {
        n
        for e in inside
        for n in (net.getEdge(e).getFromNode().getID(), net.getEdge(e).getToNode().getID())
    }
    assert len(nodes) >= 4000
    assert len(inside) >= 9000
    assert not outside
    report = json.loads(manhattan_net.with_name(net_name() + ".build.json").read_text())
    assert report["nodes_kept"] + len(report["dropped_nodes"]) == 4091
    assert report["edges_kept"] + len(report["dropped_edges"]) == 9452
    assert report["nodes_kept"] == len(net.getNodes())
    assert missing_turns(manhattan_net) == []  # every movement of the data graph exists


def test_free_flow_times_match_source(data, manhattan_net):
    import sumolib

    g = read_wallar_graph(data / "manhattan-network-wallar", "week", 13)
    _, tt, _ = effective_times(g, 25.0)
    net = sumolib.net.readNet(str(manhattan_net), withInternal=False)
    sumo_tt = {e.getID(): e.getLength() / e.getSpeed() for e in net.getEdges()}
    ids = g.edge_id.astype(str)
    have = np.array([i in sumo_tt for i in ids])
    got = np.array([sumo_tt[i] for i in ids[have]])
    want = tt[have]
    assert np.all(np.abs(got - want) <= REL_TOL * want + ABS_TOL_S)
    # on every edge that was not raised to the speed cap, SUMO's time is the data's time
    raw = g.travel_time[have]
    unclamped = raw >= want - 1e-9
    assert unclamped.sum() >= 9000
    assert np.all(np.abs(got[unclamped] - raw[unclamped]) <= REL_TOL * raw[unclamped] + ABS_TOL_S)
    # the matrix of load_network uses the same edge times
    assert np.all(np.array([e.getSpeed() for e in net.getEdges()]) <= 25.0 + 1e-3)


def test_geo_referenced(data, manhattan_road):
    need_geo()
    import pandas as pd

    pts = pd.read_csv(data / "manhattan-network-wallar" / "points.csv", header=None)
    net = manhattan_road.sumo_net()
    assert net.hasGeoProj()
    for nid, lat, lon in pts.iloc[[0, 1000, 4000]].itertuples(index=False):
        x, y = net.convertLonLat2XY(lon, lat)
        jx, jy = net.getNode(str(int(nid))).getCoord()[:2]
        assert abs(x - jx) < 1.0 and abs(y - jy) < 1.0


def test_cache_skips_and_rebuilds(data, manhattan_net, tmp_path):
    """A copy of the session's converted net (with its build report) is up to date for the same
    inputs and is rebuilt when a parameter changes (one netconvert, not two)."""
    folder = data / "manhattan-network-wallar"
    net = copy_converted_net(manhattan_net, tmp_path)
    mtime = os.stat(net).st_mtime_ns
    assert build_manhattan_net(folder, tmp_path, "week", 13, progress=False) == net
    assert os.stat(net).st_mtime_ns == mtime
    build_manhattan_net(folder, tmp_path, "week", 13, max_speed_ms=20.0, progress=False)
    assert os.stat(net).st_mtime_ns != mtime
    assert net_name("sun", 3) == "manhattan-sun-h03"


def test_bad_parameters(data, tmp_path):
    folder = data / "manhattan-network-wallar"
    with pytest.raises(ValueError, match="day"):
        build_manhattan_net(folder, tmp_path, "monday", 13)
    with pytest.raises(ValueError, match="hour"):
        build_manhattan_net(folder, tmp_path, "week", 24)
    with pytest.raises(ValueError, match="junction_type"):
        build_manhattan_net(folder, tmp_path, junction_type="traffic_light")
    with pytest.raises(ValueError, match="lanes must be >= 1"):
        build_manhattan_net(folder, tmp_path, lanes=0)
    with pytest.raises(FileNotFoundError, match=r"points\.csv"):
        build_manhattan_net(tmp_path / "nowhere", tmp_path)


@pytest.mark.slow
def test_sumo_drives_the_data_times(data, manhattan_net):
    """libsumo probes (one process): driven time within 3 % of the data's on 20 routes."""
    code = (
        "import json,sys;from sumo_ridepool.cities.manhattan import read_wallar_graph;"
        "from sumo_ridepool.cities.drive_check import measure_driven_times,summarize;"
        f"g=read_wallar_graph(r'{data / 'manhattan-network-wallar'}');"
        "ref=dict(zip(g.edge_id.astype(str).tolist(),g.travel_time.tolist()));"
        f"df=measure_driven_times(r'{manhattan_net}',ref,n_pairs=20,sigma=0.0);"
        "print(json.dumps(summarize(df)))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, check=True
    )
    s = json.loads(out.stdout.strip().splitlines()[-1])
    assert s["arrived"] == 20
    assert abs(s["mean_rel_err"]) < 0.03
