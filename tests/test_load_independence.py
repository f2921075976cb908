"""Same scenario, same seed -> the same requests.parquet whatever the machine's load.

Every budget that shapes an RTV decision is a count (trip candidates per vehicle, ILP nodes);
the ILP's wall-clock limit is only a safety net, counted in summary.json. The run below uses
budgets tight enough to cut the search in many epochs, once on a quiet machine and once while
busy-loop processes hold every core.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pandas as pd

BUSY = "import time\nt = time.time()\nwhile time.time() - t < 600:\n    pass\n"

OVERRIDES = [
    "build.grid=5", "build.n_requests=120", "build.hotspot_share=0.7", "scenario.horizon_s=900",
    "build.window_s=900",
    "scenario.drain_s=600", "fleet.size=6", "dispatcher.name=rtv",
    "dispatcher.max_candidates_per_vehicle=4", "dispatcher.ilp_max_nodes=20",
]


def _run(cfg, out):
    cmd = [sys.executable, "-m", "sumo_ridepool", str(cfg), "--out", str(out), "--quiet"]
    for o in OVERRIDES:
        cmd += ["--set", o]
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=600,
                   env=dict(os.environ))
    return json.loads((out / "summary.json").read_text())


def test_requests_identical_under_cpu_load(tiny_dir, tmp_path):
    cfg = tiny_dir / "default.sumocfg"
    quiet = _run(cfg, tmp_path / "quiet")
    busy = [subprocess.Popen([sys.executable, "-c", BUSY]) for _ in range(os.cpu_count() or 2)]
    try:
        loaded = _run(cfg, tmp_path / "loaded")
    finally:
        for p in busy:
            p.kill()
            p.wait()
    # the budgets really cut the search, the safety net was never needed
    assert quiet["trip_budget_hits"] > 0
    for s in (quiet, loaded):
        assert s["complete"] and s["ilp_time_limit_hits"] == 0 and s["ilp_fallbacks"] == 0
    a = pd.read_parquet(tmp_path / "quiet" / "requests.parquet")
    b = pd.read_parquet(tmp_path / "loaded" / "requests.parquet")
    assert a["status"].eq("served").sum() > 30
    pd.testing.assert_frame_equal(a, b)
    for key in ("served", "rejected", "mean_wait_s", "vht_h", "trip_budget_hits",
                "trip_candidates_dropped", "ilp_node_limit_hits"):
        assert quiet[key] == loaded[key], key


def test_summary_counts_every_time_limit_stop(tiny, tmp_path):
    """A zero wall-clock limit stops the ILP in every epoch with a model: each stop is counted
    in the epoch rows and summed in summary.json (the run stays valid on the warm start)."""
    from sumo_ridepool.compose import run_scenario

    scn = tiny("dispatcher.name=rtv", "dispatcher.time_limit_s=0.0", "scenario.mover=python")
    s = run_scenario(scn, tmp_path / "run", progress=False)
    ep = pd.read_parquet(tmp_path / "run" / "epochs.parquet")
    hits = ep["d_ilp_time_limit_hits"].astype(int)
    assert hits.sum() > 0
    assert s["ilp_time_limit_hits"] == int(hits.sum())
    assert s["ilp_fallbacks"] == int(ep["d_ilp_fallbacks"].astype(int).sum())
    assert (ep.loc[hits == 1, "d_ilp_status"] == "Time limit reached").all()
    assert s["complete"] and s["served"] > 20
