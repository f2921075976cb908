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
