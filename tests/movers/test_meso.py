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
