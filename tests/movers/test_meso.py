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
