"""SUMO's mesoscopic model against the microscopic one on Manhattan (not a test).

Runs ``python -m sumo_ridepool scenarios/manhattan.sumocfg`` (1,000 vehicles x 3, RTV, the
real taxi requests from 00:00) twice with the same seed, ``sumo.mesosim=false`` and
``sumo.mesosim=true``, over ``--horizon`` seconds of requests (the run stops once every
request is finished, at most ``--drain`` s later), and compares wall time, SUMO's own
seconds and the realised KPIs (``summary.json``) and, request by request, the realised waits
and delays of the requests both runs served (``requests.parquet``).

With ``--seeds 1,2,3,4,5`` both models run once per scenario seed (``scenario.seed``: the
fleet's start positions; the requests are the real ones) into ``OUT/micro-<seed>`` and
``OUT/meso-<seed>`` (a run directory that already holds a ``summary.json`` is read, not run
again: ``--reuse``), and the paired differences meso − micro over the seeds are printed with
their 95 % t intervals (``sumo_ridepool.batch.paired``) beside the goals of issue 21:
rejection rate within 1 percentage point, mean wait within 5 s, wait violations within 20 %.

Usage::

    python benchmarks/bench_meso.py                       # 600 s of requests
    python benchmarks/bench_meso.py --horizon 1800 --out runs/meso
    python benchmarks/bench_meso.py --horizon 1800 --seeds 1,2,3,4,5 --out runs/meso5
    python benchmarks/bench_meso.py --horizon 1800 --seeds 1,2,3,4,5 --out runs/meso5 --reuse \
        --meso-set 'sumo.meso_options=["--meso-minor-penalty","1"]' --record meso_fleet
    python benchmarks/bench_meso.py --tiny --out /tmp/meso-tiny   # built-in scenario (tests)

``--meso-set`` overrides the meso runs only (e.g. another meso calibration than the default
``sumo.meso_options``); ``--record`` writes the meso options the runs used and the paired
result into the network's build report (``calibration["meso_fleet"]``).

``--tiny`` runs the same comparison on the built-in scenario (written into ``OUT/scenario``)
on a 5 x 5 grid, 3 vehicles, 20 requests in 120 s. A run that fails fails the benchmark
(exit code 1) before any figure is printed.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from sumo_ridepool.parquet import read_frame

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "manhattan.sumocfg"
KPIS = ("requests", "served", "rejected", "rejection_rate", "mean_wait_s", "mean_detour_s",
        "mean_delay_s", "p95_wait_s", "vht_h", "distance_km", "users_cost",
        "wait_violations", "delay_violations", "teleports", "adapter_errors",
        "stop_edge_mismatch", "wall_s", "sumo_s", "dispatch_s", "simulated_until_s")


#: ``--tiny``: the built-in scenario at the test suite's size
TINY_SETS = ["build.grid=5", "build.n_requests=20", "build.window_s=120", "fleet.size=3"]


def run(meso: bool, out: Path, horizon: float, drain: float, extra: list[str], *,
        scenario: Path = SCENARIO) -> dict:
    """One run; its summary plus the process wall time."""
    cmd = [sys.executable, "-m", "sumo_ridepool", str(scenario), "--out", str(out), "--quiet",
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


def _summary(run_dir: Path, meso: bool, args: argparse.Namespace, seed: int) -> dict:
    """The KPIs of one paired run (run unless ``--reuse`` finds its summary)."""
    if not (args.reuse and (run_dir / "summary.json").is_file()):
        extra = [*args.extra, *(args.meso_set if meso else []), f"scenario.seed={seed}"]
        run(meso, run_dir, args.horizon, args.drain, extra)
    s = json.loads((run_dir / "summary.json").read_text())
    return {k: s.get(k) for k in KPIS}


def paired_seeds(args: argparse.Namespace, seeds: list[int]) -> dict:
    """Both models on every seed; the paired differences meso − micro and the goals."""
    from sumo_ridepool.batch.paired import paired_stat

    rows = {m: [_summary(args.out / f"{m}-{s}", m == "meso", args, s) for s in seeds]
            for m in ("micro", "meso")}
    out: dict = {"seeds": seeds, "runs": rows, "paired": {}}
    for k in ("rejection_rate", "mean_wait_s", "wait_violations", "delay_violations",
              "mean_detour_s", "served", "sumo_s", "dispatch_s", "wall_s"):
        st = paired_stat([r[k] for r in rows["micro"]], [r[k] for r in rows["meso"]])
        out["paired"][k] = {"micro": st.base_mean, "meso": st.method_mean, "diff": st.mean,
                            "low": st.low, "high": st.high}
    pr = out["paired"]
    wv = pr["wait_violations"]
    out["goals"] = {
        "rejections_within_1pp": abs(pr["rejection_rate"]["diff"]) <= 0.01,
        "mean_wait_within_5s": abs(pr["mean_wait_s"]["diff"]) <= 5.0,
        "wait_violations_within_20pct": abs(wv["diff"]) <= 0.2 * max(wv["micro"], 1e-9),
    }
    print(f"| {len(seeds)} paired seeds | micro | meso | meso − micro (95 % CI) |")
    print("|---|---|---|---|")
    for k, v in pr.items():
        print(f"| {k} | {v['micro']:.3f} | {v['meso']:.3f} | {v['diff']:+.3f} "
              f"[{v['low']:+.3f}, {v['high']:+.3f}] |")
    print("goals:", json.dumps(out["goals"]))
    return out


def record_fleet(args: argparse.Namespace, res: dict) -> None:
    """``calibration[--record]`` of the scenario network's build report: the meso options
    of the runs (``sumo.meso_options`` as they ran, from the first meso run's summary), the
    paired differences and the goals."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from calibrate_sumo import record

    from sumo_ridepool.config import load_scenario

    first = json.loads((args.out / f"meso-{res['seeds'][0]}" / "summary.json").read_text())
    sumo = first.get("settings", {}).get("sumo", {})
    entry = {"meso_options": sumo.get("meso_options"), "extra_args": sumo.get("extra_args"),
             "seeds": res["seeds"], "paired": res["paired"], "goals": res["goals"],
             "command": "python benchmarks/bench_meso.py " + " ".join(sys.argv[1:])}
    net = load_scenario(SCENARIO).net_file
    print(f"recorded as calibration[{args.record!r}] in {record(net, args.record, entry)}")


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=float, default=600.0)
    ap.add_argument("--drain", type=float, default=3600.0, help="scenario.drain_s (the "
                    "scenario's own 3,600 s)")
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "bench_meso")
    ap.add_argument("--set", dest="extra", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--meso-set", action="append", default=[], metavar="KEY=VALUE",
                    help="overrides of the meso runs only (e.g. a calibration: "
                         "'sumo.meso_options=[\"--meso-minor-penalty\",\"1\"]')")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--seeds", default="", help="comma list: paired runs on these seeds")
    ap.add_argument("--record", nargs="?", const="meso_fleet", default=None, metavar="KEY",
                    help="with --seeds: write the meso options and the paired result into the "
                         "network's build report as calibration[KEY] (default meso_fleet)")
    ap.add_argument("--reuse", action="store_true",
                    help="with --seeds: read the run directories that already hold a summary")
    ap.add_argument("--tiny", action="store_true", help="the built-in scenario, tiny (tests)")
    args = ap.parse_args(argv)
    scenario = SCENARIO
    if args.tiny:
        from sumo_ridepool.builtin import write_builtin

        scenario = write_builtin(args.out / "scenario")
        args.horizon, args.drain, args.extra = 120.0, 300.0, [*TINY_SETS, *args.extra]
    if args.seeds:
        res = paired_seeds(args, [int(x) for x in args.seeds.split(",") if x.strip()])
        if args.record:
            record_fleet(args, res)
        if args.json:
            args.json.write_text(json.dumps(res, indent=1))
        return res
    out = {"horizon_s": args.horizon, "drain_s": args.drain, "extra": args.extra}
    for meso in (False, True):
        key = "meso" if meso else "micro"
        out[key] = run(meso, args.out / key, args.horizon, args.drain,
                       [*args.extra, *(args.meso_set if meso else [])], scenario=scenario)
    for key in ("micro", "meso"):  # after both runs: a failed run prints no figure
        print(key, json.dumps(out[key]), flush=True)
    a = read_frame(args.out / "micro" / "requests.parquet").set_index("id")
    b = read_frame(args.out / "meso" / "requests.parquet").set_index("id")
    both = a.index[(a["status"] == "served") & b.reindex(a.index)["status"].eq("served")]
    dw = b.loc[both, "wait_s"] - a.loc[both, "wait_s"]
    dd = b.loc[both, "delay_s"] - a.loc[both, "delay_s"]
    out["paired"] = {"served_by_both": len(both),
                     "wait_diff_mean_s": float(dw.mean()),
                     "wait_diff_abs_mean_s": float(dw.abs().mean()),
                     "delay_diff_mean_s": float(dd.mean()),
                     "delay_diff_abs_mean_s": float(dd.abs().mean())}
    out["speedup_sumo_s"] = out["micro"]["sumo_s"] / max(out["meso"]["sumo_s"], 1e-9)
    out["speedup_wall"] = out["micro"]["process_wall_s"] / max(out["meso"]["process_wall_s"], 1e-9)
    print(json.dumps({k: out[k] for k in ("paired", "speedup_sumo_s", "speedup_wall")}))
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
