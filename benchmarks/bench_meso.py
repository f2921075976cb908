"""SUMO's mesoscopic model against the microscopic one on Manhattan (not a test).

Runs ``python -m sumo_ridepool scenarios/manhattan.sumocfg`` (1,000 vehicles x 3, RTV, the
real taxi requests from 00:00) twice with the same seed, ``sumo.mesosim=false`` and
``sumo.mesosim=true``, over ``--horizon`` seconds of requests (the run stops once every
request is finished, at most ``--drain`` s later), and compares wall time, SUMO's own
seconds and the realised KPIs (``summary.json``) and, request by request, the realised waits
and delays of the requests both runs served (``requests.parquet``).

Usage::

    python benchmarks/bench_meso.py                       # 600 s of requests
    python benchmarks/bench_meso.py --horizon 1800 --out runs/meso
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "manhattan.sumocfg"
KPIS = ("requests", "served", "rejected", "rejection_rate", "mean_wait_s", "mean_detour_s",
        "mean_delay_s", "p95_wait_s", "vht_h", "distance_km", "users_cost",
        "wait_violations", "delay_violations", "teleports", "adapter_errors",
        "stop_edge_mismatch", "wall_s", "sumo_s", "dispatch_s", "simulated_until_s")


def run(meso: bool, out: Path, horizon: float, drain: float, extra: list[str]) -> dict:
    """One run; its summary plus the process wall time."""
    cmd = [sys.executable, "-m", "sumo_ridepool", str(SCENARIO), "--out", str(out), "--quiet",
           "--set", f"sumo.mesosim={'true' if meso else 'false'}",
           "--set", f"scenario.horizon_s={horizon}", "--set", f"scenario.drain_s={drain}"]
    for kv in extra:
        cmd += ["--set", kv]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    s = json.loads((out / "summary.json").read_text())
    res = {k: s.get(k) for k in KPIS}
    res["process_wall_s"] = wall
    return res


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=float, default=600.0)
    ap.add_argument("--drain", type=float, default=1800.0)
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "bench_meso")
    ap.add_argument("--set", dest="extra", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    out = {"horizon_s": args.horizon, "drain_s": args.drain, "extra": args.extra}
    for meso in (False, True):
        key = "meso" if meso else "micro"
        out[key] = run(meso, args.out / key, args.horizon, args.drain, args.extra)
        print(key, json.dumps(out[key]), flush=True)
    a = pd.read_parquet(args.out / "micro" / "requests.parquet").set_index("id")
    b = pd.read_parquet(args.out / "meso" / "requests.parquet").set_index("id")
    both = a.index[(a["status"] == "served") & b.reindex(a.index)["status"].eq("served")]
    dw = b.loc[both, "wait_s"] - a.loc[both, "wait_s"]
    dd = b.loc[both, "delay_s"] - a.loc[both, "delay_s"]
    out["paired"] = {"served_by_both": len(both),
                     "wait_diff_mean_s": float(dw.mean()), "wait_diff_abs_mean_s": float(dw.abs().mean()),
                     "delay_diff_mean_s": float(dd.mean()), "delay_diff_abs_mean_s": float(dd.abs().mean())}
    out["speedup_sumo_s"] = out["micro"]["sumo_s"] / max(out["meso"]["sumo_s"], 1e-9)
    out["speedup_wall"] = out["micro"]["process_wall_s"] / max(out["meso"]["process_wall_s"], 1e-9)
    print(json.dumps({k: out[k] for k in ("paired", "speedup_sumo_s", "speedup_wall")}))
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
