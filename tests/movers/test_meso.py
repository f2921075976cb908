"""SUMO's mesoscopic model as a mover (sumo.mesosim = true): stops, re-routing, outputs."""

from __future__ import annotations

import pandas as pd

from sumo_ridepool.compose import run_scenario


def test_mesosim_serves_with_stops_and_rerouting(tiny, tmp_path):
    runs = {}
    for meso in (False, True):
        scn = tiny(f"sumo.mesosim={'true' if meso else 'false'}", "dispatcher.name=rtv",
                   "fleet.size=5")
        runs[meso] = run_scenario(scn, tmp_path / f"meso{meso}", progress=False)
    s = runs[True]
    assert s["complete"] and s["open"] == 0
    assert s["served"] > 30
    assert s["stop_edge_mismatch"] == 0 and s["adapter_errors"] == 0
    assert s["vehicles_reinserted"] == 0 and s["capacity_violations"] == 0
    cmd = tmp_path / "mesoTrue" / "commands.jsonl"
    text = cmd.read_text()
    assert '"setRoute"' in text  # plans changed while driving: re-routed, not re-inserted
    req = pd.read_parquet(tmp_path / "mesoTrue" / "requests.parquet")
    served = req[req["status"] == "served"]
    assert (served["t_pickup"] >= served["time_s"]).all()
    assert (served["t_dropoff"] > served["t_pickup"]).all()
    # the stop edges SUMO reached are the plan's: every served request was picked up and
    # dropped by the vehicle the dispatcher gave it, and the odometer sees the driving
    assert (served["vehicle"] >= 0).all()
    micro = runs[False]
    assert 0.7 < s["distance_km"] / micro["distance_km"] < 1.3
    assert abs(s["served"] - micro["served"]) <= 0.2 * micro["served"]



def test_meso_legs_take_the_matrix_time(tmp_path):
    """A leg from a standing vehicle takes the planned (matrix) time, +1 s of re-insertion:
    meso inserts at the start of the route's first edge, so the route starts after the
    stop's edge (before, every leg drove its start edge once more: +7 s per leg here)."""
    import sys
    from pathlib import Path

    from sumo_ridepool.movers.meso import MesoSumoMover

    sys.path.insert(0, str(Path(__file__).parent))
    from test_sumo_mover import _net

    net, cfg = _net(tmp_path, internal=False)
    m = MesoSumoMover(net, cfg, tmp_path, log_commands=False)
    start, first, second = (net.edge_index(e) for e in ("A0A1", "C2C3", "A3B3"))
    m.start([start])
    m.set_plan(0, [(first, 1), (second, 1)], None)
    events = []
    while m.time < 900 and len(events) < 2:
        events += m.advance(m.time + 1)
    m.close()
    assert [ev.edge for ev in events] == [first, second]
    planned = [net.loc_time(start, first), net.loc_time(first, second)]
    legs = [events[0].time, events[1].time - events[0].time]
    for got, want in zip(legs, planned, strict=True):
        assert want - 0.5 <= got <= want + 2.0, (legs, planned)


def test_meso_options_merge_with_extra_args():
    from sumo_ridepool.sumo_options import merged_meso_args

    meso = ["--meso-junction-control", "true", "--meso-interpolate-pos", "true",
            "--meso-minor-penalty=2"]
    assert merged_meso_args(meso, []) == meso
    # extra_args wins, in either spelling; the others stay
    assert merged_meso_args(meso, ["--meso-junction-control=false", "--meso-minor-penalty",
                                   "1"]) == ["--meso-interpolate-pos", "true"]
    assert merged_meso_args(meso, ["--no-warnings"]) == meso
    assert merged_meso_args([], ["--meso-tauff", "2"]) == []


def test_meso_run_uses_the_calibration_and_extra_args_override_it(tiny, tmp_path):
    """The default sumo.meso_options reach SUMO (replay rebuilds the same command line); an
    option also in extra_args is given once (SUMO refuses an option given twice: the run
    would fail)."""
    import json

    from sumo_ridepool.replay import sumo_command
    from sumo_ridepool.settings import SumoSettings

    default = SumoSettings().meso_options
    assert "--meso-interpolate-pos" in default and "--meso-junction-control" in default
    for label, extra in (("default", None), ("override", '["--meso-junction-control","false"]')):
        sets = ["sumo.mesosim=true", "dispatcher.name=rtv", "fleet.size=3"]
        if extra:
            sets.append(f"sumo.extra_args={extra}")
        out = tmp_path / label
        s = run_scenario(tiny(*sets), out, progress=False)
        assert s["complete"] and s["served"] > 0
        summary = json.loads((out / "summary.json").read_text())
        assert list(summary["settings"]["sumo"]["meso_options"]) == list(default)
        cmd = sumo_command(summary, tmp_path / f"replay-{label}", gui=False, run_dir=out)
        assert cmd.count("--meso-junction-control") == 1
        assert cmd.count("--meso-interpolate-pos") == 1
        jc = cmd[cmd.index("--meso-junction-control") + 1]
        assert jc == ("false" if extra else "true")


def _loop_run(tmp_path, *, read_every_step):
    """A meso vehicle driving A0A1 A1A2, turning round onto A2A1 and back onto A1A2; the
    mover's position of it 2 s after it is back on A1A2, its position read every step before
    or not at all."""
    import sys
    from pathlib import Path

    from sumo_ridepool.movers.meso import MesoSumoMover

    sys.path.insert(0, str(Path(__file__).parent))
    from test_sumo_mover import _net

    tmp_path.mkdir()
    net, cfg = _net(tmp_path, internal=False)
    m = MesoSumoMover(net, cfg, tmp_path, log_commands=False,
                      extra_args=["--meso-junction-control", "true",
                                  "--meso-interpolate-pos", "true"])
    m.start([net.edge_index("A0A1")])
    # the fleet vehicle is given a route that comes back onto an edge (in a run: another
    # leg, or another vehicle in reused memory, on an edge read while it was there before)
    m.tc.route.add("loop", ["A0A1", "A1A2", "A2A1", "A1A2", "A2A3"])
    m.tc.vehicle.add(m._ids[0], "loop", "rp_taxi", "now", "best", "0", "0")
    m._out[0] = False
    seen, back = [], None
    while back is None or m.time < back + 2:
        m.advance(m.time + 1)
        road = m.tc.vehicle.getRoadID(m._ids[0])
        seen.append(road)
        if back is None and road == "A1A2" and "A2A1" in seen:
            back = m.time
        if read_every_step:
            m.positions()
    edge, off, ok = (x[0] for x in m.positions())
    sumo_pos = m.tc.vehicle.getLanePosition(m._ids[0])
    m.close()
    return net, (net.edge_ids[edge], float(off), bool(ok)), sumo_pos


def test_meso_position_does_not_depend_on_earlier_reads(tmp_path):
    """SUMO 1.28 keeps its interpolated meso positions from falling behind the edge's
    previous computation (a map keyed by the vehicle's address): a vehicle back on an edge
    whose positions were last computed while it was at its end is put at the end again, so
    the answer depended on when positions had been read (and, in a run, on memory reuse:
    issue 21, sixth session). The mover interpolates from the vehicle's meso state itself."""
    net, every, _ = _loop_run(tmp_path / "every", read_every_step=True)
    _, once, sumo_once = _loop_run(tmp_path / "once", read_every_step=False)
    assert every == once
    edge, off, ok = once
    e = net.edge_index(edge)
    length, full = float(net.edge_length[e]), float(net.edge_time[e])
    assert edge == "A1A2" and ok
    # about 2-3 s onto the edge, not at its end
    assert 0.5 * full < off < full
    # a lone vehicle in free flow, read once: SUMO's own interpolation has nothing stale
    # and says the same
    assert abs((length - off / full * length) - sumo_once) < 0.5


def test_meso_segments_as_sumo_cuts_them():
    from sumo_ridepool.movers.meso import meso_segments

    # nearest whole number of 98 m segments, at least one (the 150 m grid edges: 2)
    assert [meso_segments(x) for x in (40.0, 146.0, 148.0, 150.0, 300.0)] == [1, 1, 2, 2, 3]
    assert meso_segments(150.0, 50.0) == 3


def test_sumo_option_values():
    from sumo_ridepool.sumo_options import option_true, option_value

    args = ["--meso-junction-control", "true", "--meso-interpolate-pos=false",
            "--meso-edgelength", "50", "--no-warnings"]
    assert option_value(args, "meso-edgelength") == "50"
    assert not option_true(args, "meso-interpolate-pos")
    assert option_true(args, "meso-junction-control") and option_true(args, "no-warnings")
    assert option_value(args, "meso-tauff") is None
    assert option_true([*args, "--meso-interpolate-pos", "on"], "meso-interpolate-pos")


def _double_junction(tmp_path):
    """Two priority junctions 23.2 m apart on a two-way avenue (one lane each way), each
    crossed by a one-way street that has the right of way, as Manhattan's nodes 2559 and 2568
    (edges 5531 / 5511): the avenue's connector holds 3 vehicles. Flows through the avenue
    both ways and from each cross street into the connector."""
    import subprocess

    import sumolib

    nodes = {"W": (-150, 0), "A": (0, 0), "B": (23.2, 0), "E": (173.2, 0), "NA": (0, 150),
             "SA": (0, -150), "SB": (23.2, -150), "NB": (23.2, 150)}
    edges = {"WA": 1, "AW": 1, "AB": 1, "BA": 1, "BE": 1, "EB": 1,
             "NAA": 2, "ASA": 2, "SBB": 2, "BNB": 2}  # edge: priority (cross streets 2)
    ends = {"WA": "WA", "AW": "AW", "AB": "AB", "BA": "BA", "BE": "BE", "EB": "EB",
            "NAA": ("NA", "A"), "ASA": ("A", "SA"), "SBB": ("SB", "B"), "BNB": ("B", "NB")}
    (tmp_path / "dj.nod.xml").write_text("<nodes>" + "".join(
        f'<node id="{k}" x="{x}" y="{y}" type="priority"/>' for k, (x, y) in nodes.items())
        + "</nodes>")
    rows = []
    for e, prio in edges.items():
        a, b = ends[e] if isinstance(ends[e], tuple) else (e[0], e[1])
        rows.append(f'<edge id="{e}" from="{a}" to="{b}" priority="{prio}" numLanes="1" '
                    'speed="8"/>')
    (tmp_path / "dj.edg.xml").write_text("<edges>" + "".join(rows) + "</edges>")
    net = tmp_path / "dj.net.xml"
    subprocess.run([sumolib.checkBinary("netconvert"), "-n", str(tmp_path / "dj.nod.xml"),
                    "-e", str(tmp_path / "dj.edg.xml"), "--no-internal-links", "true",
                    "--no-turnarounds", "true", "-o", str(net)], check=True,
                   capture_output=True)
    flows = {"WA AB BE": 0.16, "EB BA AW": 0.16, "NAA AB BE": 0.10, "SBB BA AW": 0.10}
    rou = tmp_path / "dj.rou.xml"
    rou.write_text("<routes>" + "".join(
        f'<flow id="f{k}" route="r{k}" begin="0" end="1200" probability="{p}"/>'
        .replace("<flow", f'<route id="r{k}" edges="{r}"/><flow', 1)
        for k, (r, p) in enumerate(flows.items())) + "</routes>")
    return net, rou


def _through_double_junction(net, rou, options):
    """(arrived, loaded, longest wait in s) of the double junction's flows in meso (loaded:
    the vehicles the flows emitted, whether or not there was room to insert them)."""
    import sumolib

    from sumo_ridepool.movers.sumo_mover import sumo_module

    tc = sumo_module(gui=False)
    tc.start([sumolib.checkBinary("sumo"), "-n", str(net), "-r", str(rou), "--mesosim",
              "true", "--step-length", "1", "--seed", "1", "--no-step-log", "true",
              "--no-warnings", "true", *options])
    arrived = loaded = 0
    longest = 0.0
    try:
        while tc.simulation.getTime() < 1500:
            tc.simulationStep()
            arrived += tc.simulation.getArrivedNumber()
            loaded += tc.simulation.getLoadedNumber()
            for v in tc.vehicle.getIDList():
                longest = max(longest, tc.vehicle.getWaitingTime(v))
    finally:
        tc.close()
    return arrived, loaded, longest


def test_meso_options_do_not_lock_a_double_junction(tmp_path):
    """With plain junction control a vehicle that cannot enter its next edge keeps its right
    of way in meso (it is registered approaching its link whether or not there is room), so
    two priority junctions joined by a short connector lock each other: the connector's
    vehicles yield to the cross streets' heads, which wait for room in the other connector
    (issue 21, seventh session: Manhattan's nodes 2559/2568 at 8x). Until impatience (SUMO's
    --time-to-impatience, 180 s) lets one through, nothing moves. The default
    sumo.meso_options keep junction control only into jammed segments
    (--meso-junction-control.limited) and stay calibrated (docs/results.md)."""
    from sumo_ridepool.settings import SumoSettings

    net, rou = _double_junction(tmp_path)
    before = ["--meso-junction-control", "true", "--meso-interpolate-pos", "true"]
    arrived, loaded, longest = _through_double_junction(net, rou, before)
    assert longest >= 150 and arrived < 0.3 * loaded, (arrived, loaded, longest)
    arrived, loaded, longest = _through_double_junction(net, rou, SumoSettings().meso_options)
    assert longest < 60 and arrived > 0.9 * loaded, (arrived, loaded, longest)


def test_meso_counts_teleports(tmp_path):
    """The meso mover counts SUMO's teleports (meso reports none to
    getStartingTeleportNumber: the locked double junction's vehicles teleported and the
    mover counted 0)."""
    import re

    from sumo_ridepool.movers.meso import MesoSumoMover
    from sumo_ridepool.network import load_network

    net_file, rou = _double_junction(tmp_path)
    cfg = tmp_path / "dj.sumocfg"
    cfg.write_text(f'<configuration><input><net-file value="{net_file.name}"/>'
                   f'<route-files value="{rou.name}"/></input></configuration>')
    net = load_network(net_file, use_cache=False)
    m = MesoSumoMover(net, cfg, tmp_path, log_commands=False,
                      extra_args=["--meso-junction-control", "true"])
    m.start([net.edge_index("WA")])
    m.advance(1000)
    m.close()
    logged = len(re.findall("Teleporting vehicle", (tmp_path / "sumo.log").read_text()))
    assert logged > 0
    assert m.stats().teleports == logged
