"""One simulated hour of Manhattan end to end with the RTV dispatcher: wall time, peak memory,
per-stage dispatch seconds (not a test).

Scenario: ``scenarios/manhattan.sumocfg`` as it is (wallar graph with weekday 13:00 times,
1,000 vehicles of capacity 3, δ = 60 s, Ω_w = 300 s, Ω_d = 600 s, drain up to 900 s after the
horizon) with ``scenario.horizon_s = 3600`` and the requests below.

Requests: the real trips of the shared sample only cover 2013-01-01 00:00-00:30 (the DEBS
file is sorted by drop-off and ends at 00:56, see ``scenarios/manhattan.toml``), so the hour
is resampled: the real trips of [00:00, 00:30) are imported with the project's importer
(``sumo_ridepool.cities.nyc_taxi.import_trips``: Manhattan polygon, snap <= 150 m; 4,899
trips) into ``OUT/manhattan-real-0000-0030.parquet``; then ``--requests`` (default 7,700,
about the paper's hour) origin-destination pairs are drawn with replacement from them with
``numpy.random.default_rng(--seed)``, with request times uniform in [0, 3600) s, and written
as a request table in the project's format (id,time_s,origin_edge,destination_edge,
passengers) to ``OUT/manhattan-hour-<n>-seed<seed>.requests.parquet``.

The run is ``python -m sumo_ridepool scenarios/manhattan.sumocfg --set dispatcher.name=rtv
--set scenario.horizon_s=3600 --set requests.file=<that table> --set build.recipe=""
--set scenario.mover=<mover>``. ``build.recipe=""`` keeps the loader from re-importing the
shared request table ``networks/generated/manhattan-2013-01-01.requests.parquet`` for a
3,600 s window (a horizon override changes its cache key, and other runs read that file);
the network is only checked (built once with the scenario's own settings if it is missing).

Measured per mover (``--movers``, default ``sumo,python``): wall time of the whole process,
peak resident memory (``/usr/bin/time -v`` "Maximum resident set size"; libsumo runs SUMO
inside the process), the run's own ``setup_s``/``dispatch_s``/``sumo_s`` (summary.json) and
the dispatcher's per-stage seconds summed over the epochs of ``epochs.parquet``
(``d_t_*`` columns). Targets: <= 10 min wall, <= 4 GiB.

``--hour8x`` (issue 21, goal 1) is one run of the hour at 8x demand: 4,000 vehicles x 6,
the meso mover (``sumo.mesosim=true``), ``requests.scale=8`` on an hour resampled at the real
rate (``--requests 0``: twice the 4,899 real trips of the 30-minute window, 9,798 OD pairs
uniform in [0, 3600) s, i.e. 163/min, then 8x = 1,306/min as the shipped half hour at 8x) and
the dispatcher's 8x settings (``ilp_max_columns_per_vehicle=8``, ``mip_rel_gap=0.01``,
``ilp_lp_start=true``, ``exhaustive_max_stops=8``; until issue 21's fourth session 15 columns,
0.2 % and 10 stops). Printed besides: process CPU, dispatch CPU and wall p50/p95/max over
*all* epochs (the first, cold one included), ILP time-limit hits and fallbacks, the per-stage
CPU seconds and the ILP share, checked against the goals (<= 180 s wall, dispatch p95 <= 5 s,
no time-limit hit or fallback, peak RSS <= 2 GiB).

Usage::

    python benchmarks/bench_end_to_end.py                       # both movers
    python benchmarks/bench_end_to_end.py --movers python --requests 7700 --seed 1 --out runs/e2e
    nice -n 10 python benchmarks/bench_end_to_end.py --hour8x --out runs/hour8x
    python benchmarks/bench_end_to_end.py --tiny --out /tmp/e2e-tiny   # built-in scenario (tests)

``--tiny`` runs the same steps on the built-in scenario (written into ``OUT/scenario``: a 5 x 5
grid, 3 vehicles) with 20 requests resampled from its own generated table over 120 s. A run
that fails makes the benchmark exit 1 with ``FAILED`` and no figure.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SCENARIO = ROOT / "scenarios" / "manhattan.sumocfg"
WALL_TARGET_S = 600.0
MEM_TARGET_GIB = 4.0
#: The hour of 8x (``--hour8x``): overrides of the run and the goals of issue 21.
#: The dispatcher's 8x settings: 8 columns, a 1 % gap and exhaustive routes up to 8 stops,
#: measured against 15 / 0.2 % / 10 on 3 paired seeds in issue 21's fourth session
#: (docs/results.md: dispatch CPU -55 %, rejections +0.5 pp).
HOUR8X_SET = ("fleet.size=4000", "fleet.capacity=6", "requests.scale=8", "sumo.mesosim=true",
              "dispatcher.ilp_max_columns_per_vehicle=8", "dispatcher.mip_rel_gap=0.01",
              "dispatcher.ilp_lp_start=true", "dispatcher.exhaustive_max_stops=8")
HOUR8X_GOALS = {"wall_s": 180.0, "dispatch_wall_p95_s": 5.0, "peak_rss_gib": 2.0}
CPU_STAGES = ("setup", "rv", "trips", "routes", "columns", "ilp", "result", "rebalance")
STAGES = ("d_t_setup_s", "d_t_rv_s", "d_t_trips_s", "d_t_routes_s", "d_t_columns_s",
          "d_t_ilp_build_s", "d_t_ilp_solve_s", "d_t_ilp_s", "d_t_result_s", "d_t_rebalance_s",
          "d_t_dispatch_s")


def real_trips(out: Path) -> tuple[Path, dict]:
    """Import the real trips of the scenario's 30-minute window into ``out`` (cached)."""
    from sumo_ridepool.cities.manhattan import DATA_FOLDER
    from sumo_ridepool.cities.nyc_taxi import ImportWindow, TaxiImportOptions, import_trips
    from sumo_ridepool.config import load_scenario
    from sumo_ridepool.datadirs import default_data_root

    scn = load_scenario(SCENARIO)
    b = scn.settings["build"]
    if not scn.net_file.is_file():  # build once with the scenario's own (default) settings
        print(f"[e2e] building {scn.net_file.name} (python -m sumo_ridepool build)", flush=True)
        subprocess.run([sys.executable, "-m", "sumo_ridepool", "build", str(SCENARIO)], cwd=ROOT,
                       check=True)
    root = Path(b["data_root"]) if b["data_root"] else default_data_root()
    taxi = root / b["taxi_file"]
    start = pd.Timestamp(b["window_start"])
    window = float(scn.settings["scenario"]["horizon_s"])  # the sidecar's 1,800 s
    dst = out / f"manhattan-real-{start:%H%M}-{(start + pd.Timedelta(seconds=window)):%H%M}.parquet"
    if not dst.is_file():
        print(f"[e2e] importing real trips {start} + {window:.0f} s from {taxi.name}", flush=True)
        opts = TaxiImportOptions(polygon=root / DATA_FOLDER / "nyc_poly.kml",
                                 snap_max_m=float(scn.settings["requests"]["snap_max_m"]))
        import_trips(taxi, scn.net_file, dst, window=ImportWindow.of_length(start, window),
                     options=opts, progress=False)
    info = {"source": str(taxi), "window_start": str(start), "window_s": window,
            "net_file": str(scn.net_file)}
    return dst, info


#: ``--tiny``: the built-in scenario at the test suite's size
TINY_SETS = ["build.grid=5", "build.n_requests=40", "build.window_s=120", "fleet.size=3",
             "scenario.drain_s=300"]


def tiny_trips(out: Path) -> tuple[Path, Path, dict]:
    """``--tiny``: the built-in scenario in ``out/scenario`` and its generated requests as
    the "real" trips; returns ``(sumocfg, trips, info)``."""
    from sumo_ridepool.builtin import write_builtin
    from sumo_ridepool.compose import prepare
    from sumo_ridepool.config import load_scenario

    cfg = write_builtin(out / "scenario")
    scn = load_scenario(cfg, TINY_SETS)
    prepare(scn, progress=False)
    src = scn.path(scn.settings["requests"]["file"])
    dst = out / "builtin-trips.parquet"
    pd.read_csv(src, dtype={"origin_edge": str, "destination_edge": str}).to_parquet(dst)
    return cfg, dst, {"source": str(src), "window_start": "built-in", "window_s": 120.0,
                      "net_file": str(scn.net_file)}


def _trips(args: argparse.Namespace, out: Path) -> tuple[Path, dict]:
    """The "real" trips and their description; sets ``args.scenario`` (``--tiny``: the
    built-in scenario, its sizes over ``--hour8x``'s, the user's ``--set`` over both)."""
    args.scenario = SCENARIO
    if not args.tiny:
        return real_trips(out)
    args.scenario, real, info = tiny_trips(out)
    n8 = len(HOUR8X_SET) if args.hour8x else 0
    args.requests, args.horizon = 20, 120.0
    args.set = [*args.set[:n8], *TINY_SETS, *args.set[n8:]]
    return real, info


def resample_hour(real: Path, out: Path, n: int, seed: int, horizon: float) -> Path:
    """``n`` requests: real OD pairs drawn with replacement, times uniform in [0, horizon)
    (:func:`sumo_ridepool.requests.resample_demand`, the library's resampling)."""
    from sumo_ridepool.parquet import read_frame
    from sumo_ridepool.requests import resample_demand

    df = read_frame(real)
    cols = ["id", "time_s", "origin_edge", "destination_edge"]
    base = df[cols].astype({"origin_edge": str, "destination_edge": str})
    base["passengers"] = df["passengers"].to_numpy() if "passengers" in df else 1
    table = resample_demand(base, n=n, seed=seed, window_s=horizon)
    table["id"] = [f"h{k}" for k in range(n)]
    dst = out / f"manhattan-hour-{n}-seed{seed}.requests.parquet"
    tmp = dst.with_name(dst.name + ".tmp")
    table.to_parquet(tmp, index=False)
    tmp.replace(dst)
    return dst


def epoch_figures(ep: pd.DataFrame) -> dict:
    """Dispatch CPU and wall p50/p95/max over every epoch (the first included), the epoch
    of the maximum, ILP time-limit hits and fallbacks, per-stage CPU seconds and ILP share."""
    out: dict = {}
    for key, col in (("wall", "d_t_dispatch_s"), ("cpu", "d_t_dispatch_cpu_s")):
        if col in ep.columns:
            v = ep[col].astype(float)
            out[f"dispatch_{key}_p50_s"] = float(v.quantile(0.5))
            out[f"dispatch_{key}_p95_s"] = float(v.quantile(0.95))
            out[f"dispatch_{key}_max_s"] = float(v.max())
            out[f"dispatch_{key}_first_s"] = float(v.iloc[0]) if len(v) else None
            out[f"dispatch_{key}_argmax_epoch"] = int(v.idxmax()) if len(v) else None
            out[f"dispatch_{key}_total_s"] = float(v.sum())
    for c in ("d_ilp_time_limit_hits", "d_ilp_fallbacks", "d_ilp_node_limit_hits"):
        if c in ep.columns:
            out[c[2:]] = int(pd.to_numeric(ep[c], errors="coerce").fillna(0).sum())
    cpu = {st: float(ep[f"d_t_{st}_cpu_s"].sum()) for st in CPU_STAGES
           if f"d_t_{st}_cpu_s" in ep.columns}
    out["stages_cpu_s"] = cpu
    total = out.get("dispatch_cpu_total_s") or sum(cpu.values())
    out["ilp_cpu_share"] = cpu.get("ilp", 0.0) / total if total else None
    if "d_n_columns" in ep.columns:
        out["columns_mean"] = float(ep["d_n_columns"].mean())
        out["columns_max"] = int(ep["d_n_columns"].max())
    return out


def run_one(mover: str, requests: Path, out: Path, args: argparse.Namespace) -> dict:
    """One end-to-end run; wall, peak RSS, summary figures and per-stage seconds."""
    run_dir = out / f"run-{mover}"
    if run_dir.exists():
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True)
    logs = out / f"run-{mover}"  # logs next to the run directory (--overwrite refuses others)
    cmd = [sys.executable, "-m", "sumo_ridepool", str(args.scenario), "--quiet", "--overwrite",
           "--out", str(run_dir),
           "--set", "dispatcher.name=rtv", "--set", f"scenario.horizon_s={args.horizon:g}",
           "--set", f"requests.file={requests.resolve()}", "--set", 'build.recipe=""',
           "--set", f"scenario.mover={mover}"]
    for extra in args.set:
        cmd += ["--set", extra]
    gnu_time = Path("/usr/bin/time")
    timev = [str(gnu_time), "-v", "-o", str(logs.with_suffix(".time-v.txt"))]
    full = (timev if gnu_time.is_file() else []) + cmd
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    print(f"[e2e] {' '.join(cmd)}", flush=True)
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    with open(logs.with_suffix(".stdout"), "w") as so, open(logs.with_suffix(".stderr"), "w") as se:
        rc = subprocess.run(full, cwd=ROOT, env=env, stdout=so, stderr=se,
                            check=False).returncode
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    res: dict = {"mover": mover, "cmd": cmd, "returncode": rc, "wall_s": wall,
                 "cpu_s": (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime),
                 "load_average_after": os.getloadavg()}
    tv = logs.with_suffix(".time-v.txt")
    if tv.is_file():
        m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", tv.read_text())
        res["peak_rss_gib"] = int(m.group(1)) / 2**20 if m else None
        res["peak_rss_source"] = "/usr/bin/time -v"
    else:  # max over the children waited for so far (this run is the largest if it is the first)
        res["peak_rss_gib"] = r1.ru_maxrss / 2**20
        res["peak_rss_source"] = "getrusage(RUSAGE_CHILDREN).ru_maxrss"
    summ = run_dir / "summary.json"
    if rc != 0 or not summ.is_file():
        tail = logs.with_suffix(".stderr").read_text(errors="replace").strip().splitlines()[-8:]
        res["error"] = f"exit code {rc}: " + " | ".join(tail)
        return res
    s = json.loads(summ.read_text())
    for k in ("requests", "served", "rejected", "open", "rejection_rate", "mean_wait_s",
              "mean_detour_s", "setup_s", "dispatch_s", "sumo_s", "simulated_until_s",
              "teleports", "adapter_errors", "router_fallbacks", "collisions"):
        res[k] = s.get(k)
    res["internal_wall_s"] = s.get("wall_s")
    from sumo_ridepool.parquet import read_frame

    ep = read_frame(run_dir / "epochs.parquet")
    res["epochs"] = len(ep)
    res["stages_s"] = {c: float(ep[c].sum()) for c in STAGES if c in ep.columns}
    if "d_t_dispatch_s" in ep.columns:
        res["dispatch_epoch_max_s"] = float(ep["d_t_dispatch_s"].max())
        res["dispatch_epoch_p95_s"] = float(ep["d_t_dispatch_s"].quantile(0.95))
    res.update(epoch_figures(ep))
    return res


def run_gauged(movers: list[str], requests: Path, out: Path, args: argparse.Namespace
               ) -> tuple[list[dict], dict]:
    """:func:`run_one` per mover between two host gauges (``benchmarks/host_gauge.py``): the
    runs and ``{"before": gauge, "after": gauge}``; each run gets ``cpu_per_gauge_s``."""
    from host_gauge import gauge_dict, per_gauge  # benchmarks/ (the script's folder)

    repeats = 1 if args.tiny else 3
    gauge = {"before": gauge_dict(repeats=repeats)}  # the host's speed before and after
    results = [run_one(m, requests, out, args) for m in movers]
    gauge["after"] = gauge_dict(repeats=repeats)
    for r in results:
        r["cpu_per_gauge_s"] = per_gauge(r.get("cpu_s"), gauge)
    return results, gauge


def print_hour_figures(r: dict) -> None:
    """The figures of goal 1 for one run, with the goals."""
    def f(k: str, spec: str = ".2f") -> str:
        v = r.get(k)
        return "-" if v is None else format(v, spec)

    print(f"mover={r['mover']}: wall {f('wall_s', '.1f')} s, process CPU {f('cpu_s', '.1f')} s, "
          f"peak RSS {f('peak_rss_gib')} GiB, load average after {r.get('load_average_after')}")
    for key in ("cpu", "wall"):
        print(f"  dispatch {key} per epoch over all {r.get('epochs')} epochs: p50 "
              f"{f(f'dispatch_{key}_p50_s')} / p95 {f(f'dispatch_{key}_p95_s')} / max "
              f"{f(f'dispatch_{key}_max_s')} s (epoch {r.get(f'dispatch_{key}_argmax_epoch')}), "
              f"first {f(f'dispatch_{key}_first_s')} s, "
              f"total {f(f'dispatch_{key}_total_s', '.1f')} s")
    print(f"  ILP time-limit hits {r.get('ilp_time_limit_hits')}, fallbacks "
          f"{r.get('ilp_fallbacks')}, node-limit hits {r.get('ilp_node_limit_hits')}; columns "
          f"mean {f('columns_mean', '.0f')}, max {r.get('columns_max')}")
    cpu = r.get("stages_cpu_s") or {}
    tot = sum(cpu.values()) or 1.0
    print("  dispatch CPU by stage (s, share): " + ", ".join(
        f"{k} {v:.1f} ({v / tot:.0%})" for k, v in cpu.items()))
    wall = r.get("stages_s") or {}
    print(f"  ILP wall: build {wall.get('d_t_ilp_build_s', 0):.1f} s, solve "
          f"{wall.get('d_t_ilp_solve_s', 0):.1f} s; ILP share of dispatch CPU "
          f"{f('ilp_cpu_share', '.1%')}")
    checks = [(k, r.get(k), lim) for k, lim in HOUR8X_GOALS.items()]
    checks += [("ilp_time_limit_hits", r.get("ilp_time_limit_hits"), 0),
               ("ilp_fallbacks", r.get("ilp_fallbacks"), 0)]
    print("  goals: " + "; ".join(
        f"{k} {'-' if v is None else format(v, '.3g')} <= {lim:g}: "
        f"{'met' if v is not None and v <= lim else 'NOT met'}" for k, v, lim in checks))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--requests", type=int, default=None,
                    help="requests in the hour before requests.scale (default 7700; 0 = the "
                         "real rate of the imported window over the horizon; --hour8x: 0)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the resampling")
    ap.add_argument("--horizon", type=float, default=3600.0)
    ap.add_argument("--movers", default="sumo,python", help="comma list of sumo, python")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="more overrides for the runs")
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "bench_end_to_end")
    ap.add_argument("--hour8x", action="store_true",
                    help="the hour of 8x demand (issue 21): 4,000 x 6, meso, requests.scale=8, "
                         "the real rate resampled over the hour, the 8x dispatcher settings; "
                         "mover sumo only")
    ap.add_argument("--tiny", action="store_true", help="the built-in scenario, tiny (tests)")
    args = ap.parse_args(argv)
    if args.hour8x:
        args.movers = "sumo"
        args.set = [*HOUR8X_SET, *args.set]
        if args.requests is None:
            args.requests = 0
    elif args.requests is None:
        args.requests = 7700
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    load0 = os.getloadavg()

    real, info = _trips(args, out)
    from sumo_ridepool.parquet import read_frame

    n_real = len(read_frame(real))
    if args.requests == 0:  # the real rate over the horizon
        args.requests = round(n_real * args.horizon / info["window_s"])
    requests = resample_hour(real, out, args.requests, args.seed, args.horizon)
    print(f"[e2e] {n_real} real trips -> {args.requests} resampled requests over "
          f"{args.horizon:.0f} s: {requests}", flush=True)
    movers = [m.strip() for m in args.movers.split(",") if m.strip()]
    results, gauge = run_gauged(movers, requests, out, args)
    failed = [r for r in results if r.get("error")]
    for r in failed:  # a failed run fails the benchmark: no figure (bench_end_to_end.json)
        print(f"mover={r['mover']} FAILED: {r['error']}", file=sys.stderr)
    if failed:
        (out / "bench_end_to_end.json").write_text(json.dumps(
            {"requests": args.requests, "runs": results, "host_gauge": gauge}, indent=2,
            default=str))
        return 1

    print()
    print(f"bench_end_to_end: Manhattan, {args.requests} requests over "
          f"{args.horizon:.0f} s (real OD pairs of {info['window_start']} + "
          f"{info['window_s']:.0f} s resampled, seed {args.seed}), dispatcher rtv; "
          f"overrides {args.set or 'none'}")

    def g(r: dict, k: str, spec: str) -> str:
        v = r.get(k)
        return "-" if v is None else format(v, spec)

    head = f"{'':30s}" + "".join(f"{'mover=' + r['mover']:>16s}" for r in results)
    print(head)
    rows = [("wall time (s)", "wall_s", ".1f"), ("CPU time (s)", "cpu_s", ".1f"),
            ("peak memory (GiB)", "peak_rss_gib", ".2f"), ("  run setup_s", "setup_s", ".1f"),
            ("  run dispatch_s", "dispatch_s", ".1f"), ("  run sumo_s", "sumo_s", ".1f"),
            ("  run wall_s (internal)", "internal_wall_s", ".1f"), ("epochs", "epochs", "d"),
            ("simulated until (s)", "simulated_until_s", ".0f"), ("requests", "requests", "d"),
            ("served", "served", "d"), ("rejected", "rejected", "d"), ("open", "open", "d"),
            ("rejection rate", "rejection_rate", ".3f"), ("mean wait (s)", "mean_wait_s", ".1f"),
            ("mean detour (s)", "mean_detour_s", ".1f"),
            ("max dispatch per epoch (s)", "dispatch_epoch_max_s", ".2f")]
    for label, key, spec in rows:
        print(f"{label:30s}" + "".join(f"{g(r, key, spec):>16s}" for r in results))
    print("dispatcher stages, seconds summed over epochs (epochs.parquet d_t_*):")
    for st in STAGES:
        vals = [r.get("stages_s", {}).get(st) for r in results]
        if any(v is not None for v in vals):
            print(f"  {st:28s}" + "".join(
                f"{'-' if v is None else format(v, '.1f'):>16s}" for v in vals))
    for r in results:
        if r.get("error"):
            print(f"mover={r['mover']} FAILED: {r['error']}")
            continue
        if args.hour8x:
            print_hour_figures(r)
        else:
            ok_w = r["wall_s"] <= WALL_TARGET_S
            ok_m = r.get("peak_rss_gib") is not None and r["peak_rss_gib"] <= MEM_TARGET_GIB
            print(f"mover={r['mover']}: wall {'<=' if ok_w else '>'} {WALL_TARGET_S:.0f} s "
                  f"({'met' if ok_w else 'NOT met'}), memory {'<=' if ok_m else '>'} "
                  f"{MEM_TARGET_GIB:.0f} GiB ({'met' if ok_m else 'NOT met'})")
    print(f"host gauge {gauge['before']['cpu_s']:.2f} s before / {gauge['after']['cpu_s']:.2f} s "
          "after (CPU); the run's CPU per gauge second: " + ", ".join(
              f"{r['mover']} {r['cpu_per_gauge_s']:.0f}" for r in results))
    res = {"requests": args.requests, "seed": args.seed, "horizon_s": args.horizon,
           "overrides": args.set, "hour8x": args.hour8x,
           "load_average_start": load0, "load_average_end": os.getloadavg(),
           "real_trips": n_real, "real_source": info, "request_file": str(requests),
           "host_gauge": gauge, "runs": results}
    (out / "bench_end_to_end.json").write_text(json.dumps(res, indent=2, default=str))
    print(f"results: {out / 'bench_end_to_end.json'}")
    return 0 if not any(r.get("error") for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
