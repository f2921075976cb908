"""SUMO's own RTV dispatcher (``tools/drt/drtOnline.py``) and ours on ONE person/taxi route file.

One plain SUMO DRT scenario is written into ``OUT/scenario`` (``sumo_ridepool.drt_export``,
the tool ``tools/drt_scenario.py`` of the shipped examples), from the built-in city: the
``--grid`` x ``--grid`` grid of 200 m blocks (netgenerate), ``--requests`` requests over
``--horizon`` s from the built-in generator (seed ``--seed``), ``--vehicles`` vehicles of
capacity 3 placed as a run with that seed places them. The route file ``bench-drt.rou.xml``
holds every request as a ``<person>`` waiting at the end of its origin edge with one
``<ride lines="taxi"/>`` and every vehicle as a taxi-device ``<trip>`` (``personCapacity=3``,
``speedDev = sigma = 0``) waiting on a ``triggered="person"`` stop at the end of its start
edge, the form of SUMO's DRT documentation. Both tools read that same file:

* ours: ``python -m sumo_ridepool OUT/scenario/bench-drt.sumocfg`` (no sidecar needed;
  its sidecar holds the built-in city's settings: RTV, δ, Ω_w, Ω_d, slack, time factor),
  with the taxi-device mover by default (``--mover taxi``: SUMO's persons and taxis, the
  same objects drtOnline drives) or the plain-vehicle mover (``--mover sumo``);
* drtOnline, once per ``--drt-rtv-times`` value (default ``5,1``: its default and 1 s), with
  a ``.sumocfg`` naming the same net and route file.

Constraints (ours: Ω_w = 300 s, Ω_d = 600 s as total delay = wait + detour, δ = 60 s):

=====================  ======================================  ================================
ours                   drtOnline                               effect in drtOnline's source
=====================  ======================================  ================================
Ω_w = 300 s            ``--max-wait 300``                      pickup_latest = depart + 300
Ω_d = 600 s            ``--drf 0 --drf-min 600``               ``direct*drf < drf_min`` always
                                                               holds, so dropoff_latest =
                                                               depart + direct + 600 (exactly
                                                               Ω_d)
δ = 60 s               ``--sim-step 60``                       reservations collected and the
                                                               DARP solved every 60 s
dwell 0 s              taxi pickUpDuration = dropOffDuration   no extra stop time (ours sets
                       = 0 (vType params in the route file)    them to ``constraints.dwell_s``)
horizon + drain        ``--end-time`` = horizon + drain        last dispatch step
=====================  ======================================  ================================

Remaining differences: ours keeps ``pickup_slack_s = 8`` s on every window (stricter) and
plans on its network matrix (``time_factor`` 1.075), drtOnline on SUMO's ``findRoute``;
drtOnline bounds its trip search by ``--rtv-time`` s per vehicle and its ILP (pulp/CBC) by
``--ilp-time`` s per step (wall clock, so its outcome depends on the machine's load); ours
rebalances idle vehicles to rejected origins (its default), drtOnline does not.

Counting, the same for both, from what happened to each person: served = a ride with a
vehicle and ``depart``/``arrival`` >= 0 (drtOnline: its tripinfo ``personinfo``; ours:
``requests.parquet``, which agrees with its own ``personinfo`` within a step,
``tests/test_drt.py``); rejected = ``vehicle="NULL"`` / status rejected; the rest open.
Wait = boarding - request time; detour = ride duration - direct time of our network matrix.

Wall time is the elapsed time of each whole process (python start-up, network loading, SUMO,
dispatcher); CPU time is user + system of the process and its children (SUMO, CBC). The
machine may be shared: the load average goes into the JSON. A run that fails (exit code,
timeout, no outputs) makes the benchmark fail (exit 1) and print no figures; every process
writes its logs next to, never into, the run directory it is given.

Usage::

    python benchmarks/bench_drt_online.py                        # 20 vehicles, 300 requests
    python benchmarks/bench_drt_online.py --vehicles 25 --requests 500 --drt-timeout 2400
    python benchmarks/bench_drt_online.py --grid 4 --vehicles 2 --requests 6 --horizon 300  # tiny
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

# run as a script from a checkout: the repository on the path
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sumo_ridepool.builtin import write_builtin
from sumo_ridepool.config import load_scenario
from sumo_ridepool.drt import read_drt
from sumo_ridepool.drt_export import export_scenario
from sumo_ridepool.network import load_network
from sumo_ridepool.parquet import read_frame

ROOT = Path(__file__).resolve().parents[1]

OMEGA_W = 300
OMEGA_D = 600
DELTA = 60
CAPACITY = 3


def sumo_home() -> Path:
    """SUMO_HOME of the installed eclipse-sumo (its ``tools/drt`` holds drtOnline.py)."""
    if os.environ.get("SUMO_HOME"):
        return Path(os.environ["SUMO_HOME"])
    import sumo

    return Path(sumo.SUMO_HOME)


def timed(cmd: list[str], *, cwd: Path, env: dict, log: Path, timeout: float | None) -> dict:
    """Run ``cmd``; return wall and CPU seconds (incl. children), return code, timeout flag."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    timed_out = False
    with open(log.with_suffix(".stdout"), "w") as out, \
            open(log.with_suffix(".stderr"), "w") as err:
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=out, stderr=err,
                                start_new_session=True)
        try:
            rc = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            timed_out = True
            os.killpg(proc.pid, 9)  # the process group we started (python + its sumo)
            rc = proc.wait()
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return {"cmd": cmd, "returncode": rc, "timed_out": timed_out, "wall_s": wall, "cpu_s": cpu}


# ---------------------------------------------------------------------------------- scenario
def build_scenario(args: argparse.Namespace, out: Path) -> dict:
    """Write the shared DRT scenario (one route file); return its paths and our network."""
    src_dir = out / "source"
    cfg = write_builtin(src_dir, dispatcher="rtv")
    build = [f"build.grid={args.grid}", f"build.n_requests={args.requests}",
             f"build.window_s={args.horizon}",
             f"build.seed={args.seed}", f"scenario.horizon_s={args.horizon}",
             f"scenario.drain_s={args.drain}", f"scenario.seed={args.seed}",
             f"fleet.size={args.vehicles}", f"fleet.capacity={CAPACITY}",
             f"constraints.delta_s={DELTA}", f"constraints.omega_w_s={OMEGA_W}",
             f"constraints.omega_d_s={OMEGA_D}"]
    scn = load_scenario(cfg, build)
    stem = out / "scenario" / "bench-drt"
    info = export_scenario(scn, stem)
    drt_cfg = stem.with_suffix(".sumocfg")
    netcfg = scn.settings["network"]
    net = load_network(scn.net_file, vclass=netcfg["vclass"], time_factor=netcfg["time_factor"],
                       edge_penalty_s=netcfg["edge_penalty_s"])
    demand = read_drt([stem.with_suffix(".rou.xml")])
    return {"cfg": drt_cfg, "routes": stem.with_suffix(".rou.xml"), "net": net,
            "net_file": load_scenario(drt_cfg).net_file, "requests": demand.requests,
            "persons": info["persons"]}


def write_drt_cfg(shared: dict, drt_dir: Path) -> Path:
    """drtOnline's ``.sumocfg``: the shared net and route file, its outputs in ``drt_dir``."""
    drt_dir.mkdir(parents=True, exist_ok=True)
    cfg = drt_dir / "drt.sumocfg"
    cfg.write_text(f"""<?xml version="1.0" encoding="UTF-8"?>
<configuration>
    <input>
        <net-file value="{Path(shared['net_file']).resolve()}"/>
        <route-files value="{Path(shared['routes']).resolve()}"/>
    </input>
    <time><step-length value="1"/></time>
    <processing><collision.action value="warn"/></processing>
    <output>
        <tripinfo-output value="tripinfo.xml"/>
        <tripinfo-output.write-unfinished value="true"/>
        <stop-output value="stops.xml"/>
    </output>
    <taxi_device><device.taxi.dispatch-algorithm value="traci"/></taxi_device>
    <report>
        <log value="sumo.log"/>
        <no-step-log value="true"/>
        <duration-log.disable value="true"/>
    </report>
    <random_number><seed value="42"/></random_number>
</configuration>
""")
    return cfg


def parse_persons(tripinfo: Path, requests: pd.DataFrame, direct: dict[str, float]) -> dict:
    """Served / rejected / open, waits and detours of the persons (see the module doc)."""
    rides: dict[str, dict] = {}
    if tripinfo.is_file():
        try:
            root = ET.parse(tripinfo).getroot()
        except ET.ParseError as exc:
            msg = f"{tripinfo}: not well-formed ({exc})"
            raise ValueError(msg) from exc
        for p in root.iter("personinfo"):
            ride_el = p.find("ride")
            rides[p.get("id", "")] = {} if ride_el is None else dict(ride_el.attrib)
    rows: list[dict[str, Any]] = []
    for rid, t in zip(requests["id"].astype(str), requests["time_s"].astype(float),
                      strict=True):
        ride = rides.get(rid)
        if ride is None:
            rows.append({"status": "open"})
            continue
        veh = ride.get("vehicle", "NULL")
        dep, arr = float(ride.get("depart", -1)), float(ride.get("arrival", -1))
        if veh == "NULL":
            rows.append({"status": "rejected"})
        elif dep >= 0 and arr >= 0:
            rows.append({"status": "served", "wait_s": dep - t,
                         "detour_s": (arr - dep) - direct[rid]})
        else:
            rows.append({"status": "open"})
    return summarize_rows(pd.DataFrame(rows, columns=["status", "wait_s", "detour_s"]))


def summarize_rows(df: pd.DataFrame) -> dict:
    """The compared figures of a per-request table (``status, wait_s, detour_s``)."""
    n = len(df)
    srv = df[df["status"] == "served"]
    served, rejected = len(srv), int((df["status"] == "rejected").sum())
    return {"requests": n, "served": served, "rejected": rejected,
            "open": n - served - rejected,
            "service_rate": served / n if n else float("nan"),
            "rejection_rate": rejected / n if n else float("nan"),
            "mean_wait_s": float(srv["wait_s"].mean()) if served else float("nan"),
            "mean_detour_s": float(srv["detour_s"].mean()) if served else float("nan"),
            "served_wait_over_omega_w": int((srv["wait_s"] > OMEGA_W).sum()),
            "served_delay_over_omega_d": int((srv["wait_s"] + srv["detour_s"] > OMEGA_D).sum())}


def _direct(shared: dict) -> dict[str, float]:
    req, net = shared["requests"], shared["net"]
    o = np.array([net.edge_index(e) for e in req["origin_edge"]])
    d = np.array([net.edge_index(e) for e in req["destination_edge"]])
    return dict(zip(req["id"].astype(str), net.loc_times(o, d).tolist(), strict=True))


def _failure(res: dict, stderr: Path, what: str) -> None:
    """Record why a run failed (exit code or timeout, the last lines of its stderr)."""
    text = stderr.read_text(errors="replace") if stderr.is_file() else ""
    tail = [ln for ln in text.strip().splitlines() if ln.strip()][-8:]
    why = "timed out" if res["timed_out"] else f"exit code {res['returncode']}"
    res["error"] = f"{what}: {why}" + (": " + " | ".join(tail) if tail else "")


def run_drt(args: argparse.Namespace, shared: dict, out: Path, rtv_time: float) -> dict:
    """drtOnline.py on the shared route file with ``--rtv-time rtv_time``."""
    home = sumo_home()
    tool = home / "tools" / "drt" / "drtOnline.py"
    drt_dir = out / f"drt_online_rtv{rtv_time:g}"
    if drt_dir.exists():
        shutil.rmtree(drt_dir)
    cfg = write_drt_cfg(shared, drt_dir)
    cmd = [sys.executable, str(tool), "--sumocfg", str(cfg),
           "--max-wait", str(OMEGA_W), "--drf", "0", "--drf-min", str(OMEGA_D),
           "--sim-step", str(DELTA), "--end-time", str(int(args.horizon + args.drain)),
           "--rtv-time", str(rtv_time), "--ilp-time", str(args.drt_ilp_time),
           "--seed", str(args.seed)]
    env = {**os.environ, "SUMO_HOME": str(home)}
    print(f"[drtOnline --rtv-time {rtv_time:g}] {' '.join(cmd)}  (cwd {drt_dir})", flush=True)
    res = timed(cmd, cwd=drt_dir, env=env, log=drt_dir / "drtOnline", timeout=args.drt_timeout)
    res["rtv_time"] = rtv_time
    stdout = (drt_dir / "drtOnline.stdout").read_text(errors="replace")
    res["exact_solution"] = "Exact solution found." in stdout
    trip = drt_dir / "tripinfo.xml"
    if res["returncode"] != 0 or res["timed_out"] or not trip.is_file():
        _failure(res, drt_dir / "drtOnline.stderr", f"drtOnline --rtv-time {rtv_time:g}")
        return res
    res.update(parse_persons(trip, shared["requests"], _direct(shared)))
    return res


def run_ours(args: argparse.Namespace, shared: dict, out: Path) -> dict:
    """Our simulation (RTV) on the shared route file; logs next to the run directory."""
    run_dir = out / "ours"
    if run_dir.exists():
        shutil.rmtree(run_dir)
    cmd = [sys.executable, "-m", "sumo_ridepool", str(shared["cfg"]), "--quiet",
           "--out", str(run_dir), "--set", f"scenario.mover={args.mover}"]
    for o in args.ours_set:
        cmd += ["--set", o]
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    print(f"[ours] {' '.join(cmd)}", flush=True)
    res = timed(cmd, cwd=ROOT, env=env, log=out / "ours", timeout=args.drt_timeout)
    summ_file = run_dir / "summary.json"
    if res["returncode"] != 0 or res["timed_out"] or not summ_file.is_file():
        _failure(res, out / "ours.stderr", "ours")
        return res
    s = json.loads(summ_file.read_text())
    if s.get("status") != "complete":
        res["error"] = f"ours: run status {s.get('status')!r} ({s.get('error', '')})"
        return res
    reqs = read_frame(run_dir / "requests.parquet")
    res.update(summarize_rows(reqs[["status", "wait_s", "detour_s"]]))
    res.update({k: s[k] for k in ("dispatch_s", "sumo_s")})
    res["internal_wall_s"] = s["wall_s"]
    return res


def fmt(v: object, spec: str) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "-"
    return format(v, spec)


ROWS = [("wall time (s)", "wall_s", ".1f"), ("CPU time (s)", "cpu_s", ".1f"),
        ("requests", "requests", "d"), ("served", "served", "d"),
        ("rejected", "rejected", "d"), ("open at end", "open", "d"),
        ("service rate", "service_rate", ".3f"), ("mean wait (s)", "mean_wait_s", ".1f"),
        ("mean detour (s)", "mean_detour_s", ".1f"),
        ("served with wait > 300 s", "served_wait_over_omega_w", "d"),
        ("served with delay > 600 s", "served_delay_over_omega_d", "d")]


def print_table(args: argparse.Namespace, drts: list[dict], ours: dict) -> dict:
    """The comparison table (only called when every run succeeded); returns the ratios."""
    print()
    print(f"bench_drt_online: one route file, {args.vehicles} taxis (capacity {CAPACITY}), "
          f"{args.requests} persons over {args.horizon:.0f} s, seed {args.seed}, grid "
          f"{args.grid}x{args.grid}, δ = {DELTA} s, Ω_w = {OMEGA_W} s, Ω_d = {OMEGA_D} s; "
          f"our mover: {args.mover}; load average {os.getloadavg()[0]:.1f}")
    heads = [f"drtOnline rtv {d['rtv_time']:g}s" for d in drts] + [f"ours ({args.mover})"]
    print(f"{'':28s}" + "".join(f"{h:>20s}" for h in heads))
    for label, key, spec in ROWS:
        vals = [fmt(d.get(key), spec) for d in [*drts, ours]]
        print(f"{label:28s}" + "".join(f"{v:>20s}" for v in vals))
    ratios = {}
    for d in drts:
        r = {"wall": d["wall_s"] / ours["wall_s"], "cpu": d["cpu_s"] / ours["cpu_s"]}
        ratios[f"rtv{d['rtv_time']:g}"] = r
        print(f"drtOnline rtv {d['rtv_time']:g}s / ours: wall {r['wall']:.1f}x, "
              f"CPU {r['cpu']:.1f}x")
    print(f"ours internally: wall {ours['internal_wall_s']:.1f} s, dispatch "
          f"{ours['dispatch_s']:.1f} s, SUMO {ours['sumo_s']:.1f} s")
    for d in drts:
        print(f"drtOnline rtv {d['rtv_time']:g}s: "
              f"{'exact' if d['exact_solution'] else 'approximate (search limits hit)'} solution")
    return ratios


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vehicles", type=int, default=20)
    ap.add_argument("--requests", type=int, default=300)
    ap.add_argument("--grid", type=int, default=12, help="grid size (nodes per side)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "bench_drt_online")
    ap.add_argument("--horizon", type=float, default=1800.0, help="requests over [0, horizon) s")
    ap.add_argument("--drain", type=float, default=600.0, help="max s simulated after the horizon")
    ap.add_argument("--mover", default="taxi", choices=("taxi", "sumo", "python"),
                    help="our mover (taxi: SUMO persons and taxis, as drtOnline)")
    ap.add_argument("--ours-set", action="append", default=[], metavar="KEY=VALUE",
                    help="extra --set for our run")
    ap.add_argument("--drt-rtv-times", default="5,1",
                    help="drtOnline --rtv-time values, one run each (default 5,1)")
    ap.add_argument("--drt-ilp-time", type=float, default=5.0, help="drtOnline --ilp-time")
    ap.add_argument("--drt-timeout", type=float, default=3600.0, help="kill a run after this")
    ap.add_argument("--skip-drt", action="store_true", help="only run ours")
    args = ap.parse_args(argv)
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)

    shared = build_scenario(args, out)
    ours = run_ours(args, shared, out)
    rtv_times = [] if args.skip_drt else [float(x) for x in args.drt_rtv_times.split(",") if x]
    drts = [run_drt(args, shared, out, t) for t in rtv_times]
    failed = [r["error"] for r in [ours, *drts] if r.get("error")]
    result = {"vehicles": args.vehicles, "requests": args.requests, "grid": args.grid,
              "seed": args.seed, "horizon_s": args.horizon, "drain_s": args.drain,
              "mover": args.mover, "delta_s": DELTA, "omega_w_s": OMEGA_W, "omega_d_s": OMEGA_D,
              "drt_ilp_time": args.drt_ilp_time, "route_file": str(shared["routes"]),
              "load_average": os.getloadavg(), "drt_online": drts, "ours": ours,
              "failed": failed}
    if failed:
        for why in failed:
            print(f"FAILED: {why}", file=sys.stderr)
        print("no figures: a run failed", file=sys.stderr)
    else:
        result["ratios"] = print_table(args, drts, ours)
    (out / "bench_drt_online.json").write_text(json.dumps(result, indent=2, default=str))
    print(f"results: {out / 'bench_drt_online.json'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
