"""Traffic-aware travel times: in-place re-weighting, the movers' measured times, the loop hook."""

from __future__ import annotations

import itertools
import subprocess

import numpy as np
import pytest
import sumolib

from sumo_ridepool.compose import run_scenario
from sumo_ridepool.movers.python_mover import PythonMover
from sumo_ridepool.movers.sumo_mover import SumoMover
from sumo_ridepool.network import from_arrays, load_network
from sumo_ridepool.traffic import reweight


def _square():
    # 0 -> 1 -> 3 (10 + 10 s) and 0 -> 2 -> 3 (15 + 15 s), plus the way back
    ef = [0, 1, 0, 2, 3, 3, 1, 2]
    et = [1, 3, 2, 3, 1, 2, 0, 0]
    tt = [10, 10, 15, 15, 10, 15, 10, 15]
    return from_arrays(
        [f"n{i}" for i in range(4)], np.zeros((4, 2)), [f"e{i}" for i in range(8)], ef, et, tt
    )


def test_reweight_in_place_changes_paths():
    net = _square()
    times, pred = net.times, net.predecessors
    assert net.times[0, 3] == 20 and net.path_edges(6, 1) == [0, 1]
    t = np.array(net.edge_time, dtype=float)
    t[1] = 100.0  # congestion on 1 -> 3
    seconds = reweight(net, t)
    assert seconds >= 0
    assert net.times is times and net.predecessors is pred  # every holder sees the new times
    assert net.times[0, 3] == 30 and net.edge_time[1] == 100
    assert net.path_edges(6, 3) == [2, 3]
    assert net.loc_time(6, 3) == 30


def test_reweight_keeps_a_turn_aware_matrix_turn_aware():
    # the square with the turn e0 -> e1 (0 -> 1 -> 3) banned: e1 can only be entered from e4
    # (3 -> 1), so from the end of e6 (node 0) the way onto e1 is e2, e3, e4, e1
    ef = [0, 1, 0, 2, 3, 3, 1, 2]
    et = [1, 3, 2, 3, 1, 2, 0, 0]
    tt = [10, 10, 15, 15, 10, 15, 10, 15]
    net = from_arrays([f"n{i}" for i in range(4)], np.zeros((4, 2)),
                      [f"e{i}" for i in range(8)], ef, et, tt, missing_turns=[(0, 1)],
                      turn_aware=True)
    assert net.path_edges(6, 1) == [2, 3, 4, 1] and net.loc_time(6, 1) == 50
    t = np.array(net.edge_time, dtype=float)
    t[3] = 60.0  # congestion on 2 -> 3, the only way to node 3 that is not banned
    reweight(net, t)
    path = [6, *net.path_edges(6, 1)]
    assert all(net.turn_allowed(a, b) for a, b in itertools.pairwise(path))
    assert net.loc_time(6, 1) == pytest.approx(sum(t[e] for e in path[1:]))
    assert net.loc_time(6, 1) == 15 + 60 + 10 + 10  # not e0, e1 (20 s, banned)


def test_reweight_rejects_bad_times():
    net = _square()
    with pytest.raises(ValueError, match="shape"):
        reweight(net, np.ones(3))
    bad = np.ones(8)
    bad[5] = np.nan
    with pytest.raises(ValueError, match="'e5'"):
        reweight(net, bad)
    assert np.isfinite(net.times).all()  # nothing written


def test_python_mover_reports_and_drives_static_times():
    net = _square()
    m = PythonMover(net)
    m.start([6])
    static = m.edge_travel_times()
    t = static.copy()
    t[1] = 100.0
    reweight(net, t)
    np.testing.assert_array_equal(m.edge_travel_times(), static)
    m.set_plan(0, [(3, 1)], None)  # now planned via 0 -> 2 -> 3, driven at static times
    ev = m.advance(100)
    assert [e.time for e in ev] == [30.0]


def _grid(tmp_path):
    net_file = tmp_path / "g.net.xml"
    subprocess.run(
        [
            sumolib.checkBinary("netgenerate"),
            "--grid",
            "--grid.number",
            "4",
            "--grid.length",
            "150",
            "--no-internal-links",
            "true",
            "--tls.guess",
            "false",
            "-o",
            str(net_file),
        ],
        check=True,
        capture_output=True,
    )
    cfg = tmp_path / "c.sumocfg"
    cfg.write_text(
        f'<configuration><input><net-file value="{net_file.name}"/></input></configuration>'
    )
    return load_network(net_file, use_cache=False), cfg


def test_sumo_mover_measures_slow_traffic(tmp_path):
    net, cfg = _grid(tmp_path)
    m = SumoMover(net, cfg, tmp_path, log_commands=False, traffic_sample_s=1.0)
    m.start([net.edge_index("D3D2")])
    tc = m.tc
    tc.vehicletype.copy("DEFAULT_VEHTYPE", "slow")
    tc.vehicletype.setMaxSpeed("slow", 2.0)
    tc.route.add("slow_route", ["A0A1", "A1A2", "A2A3"])
    for k in range(3):
        tc.vehicle.add(f"bg{k}", "slow_route", "slow", str(k * 5))
    m.advance(240)
    t = m.edge_travel_times()
    m.close()
    static = np.array(net.edge_time, dtype=float)
    a = net.edge_index("A1A2")
    assert t[a] > 4 * static[a]  # ~75 s at 2 m/s against ~11 s free flow
    assert t[a] < 150.0 / 2.0 * 1.2
    idle = net.edge_index("C1C2")  # nobody drove it: keeps the static time
    assert t[idle] == pytest.approx(static[idle])
    parked = net.edge_index("D3D2")  # the parked taxi is not traffic (at most its first second,
    assert t[parked] < static[parked] + 2.0  # before SUMO reports it stopped, not 240 s)


def test_traffic_memory_weights_the_previous_estimate():
    from sumo_ridepool.movers.sumo_mover import _TrafficMeter

    net = _square()  # edge 0: 10 s, edge length 100 m (from_arrays: 10 m per second)
    estimates = {}
    for memory in (1.0, 3.0):
        m = _TrafficMeter(net, 2.0, memory=memory)
        m.seconds[0], m.metres[0] = 60.0, 200.0  # two traversals in 60 s: 30 s each
        estimates[memory] = m.collect()
        assert estimates[memory][1] == pytest.approx(10.0)  # nobody drove it: unchanged
        assert m.seconds.sum() == 0 and m.metres.sum() == 0  # a new interval starts
    assert estimates[1.0][0] == pytest.approx((60 + 10) / (2 + 1))
    assert estimates[3.0][0] == pytest.approx((60 + 3 * 10) / (2 + 3))  # smoother: nearer 10
    with pytest.raises(ValueError, match="> 0"):
        _TrafficMeter(net, 2.0, memory=0.0)


def test_sumo_mover_without_metering_returns_static(tmp_path):
    net, cfg = _grid(tmp_path)
    m = SumoMover(net, cfg, tmp_path, log_commands=False)
    m.start([net.edge_index("A0A1")])
    m.advance(30)
    t = m.edge_travel_times()
    m.close()
    np.testing.assert_allclose(t, net.edge_time)


def test_loop_updates_every_n_epochs(tiny, tmp_path):
    base = run_scenario(tiny("scenario.mover=python"), tmp_path / "a", progress=False)
    upd = run_scenario(
        tiny("scenario.mover=python", "network.update_every_epochs=3"),
        tmp_path / "b",
        progress=False,
    )
    assert base["traffic_updates"] == 0
    epochs = int(upd["simulated_until_s"] // 60)
    assert upd["traffic_updates"] == epochs // 3
    # the Python mover measures its static times: re-weighting changes nothing
    for k in ("served", "rejected", "mean_wait_s", "vht_h"):
        assert upd[k] == base[k]


def test_loop_with_sumo_measures(tiny, tmp_path):
    s = run_scenario(tiny("network.update_every_epochs=2"), tmp_path / "s", progress=False)
    assert s["complete"] and s["traffic_updates"] >= 5 and s["adapter_errors"] == 0
    assert s["served"] + s["rejected"] + s["open"] == s["requests"]
