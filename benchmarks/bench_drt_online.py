"""SUMO's own RTV-style dispatcher (``tools/drt/drtOnline.py``) against ours (``dispatcher.name=rtv``).

Both run on ONE shared scenario written by this script into ``--out``:

* network: the built-in 12 x 12 grid (``sumo_ridepool.builtin``, netgenerate, 200 m blocks);
* requests: the built-in generator with ``--requests`` requests over ``--horizon`` s, seeded by
  ``--seed`` (``build.seed``), copied to ``OUT/requests.csv`` (columns
  id,time_s,origin_edge,destination_edge,passengers); both simulators read that file;
* fleet: ``--vehicles`` vehicles of capacity 3, start edges drawn without replacement (seeded)
  from the largest strongly connected component, written to ``OUT/placement.csv``
  (columns vehicle,edge). Ours reads it with ``fleet.placement=file``; for drtOnline every row
  becomes a ``<trip>`` of a taxi-device vType with ``personCapacity=3`` that waits at the end
  of its start edge (a ``triggered="person"`` stop, the form of SUMO's DRT documentation);
* every request becomes a SUMO ``<person depart=time_s>`` near the end of its origin edge with
  one ``<ride from=origin_edge to=destination_edge lines="taxi"/>``.

Constraints (ours: Ω_w = 300 s, Ω_d = 600 s as total delay = wait + detour, δ = 60 s):

=====================  ======================================  ================================
ours                   drtOnline                               effect in drtOnline's source
=====================  ======================================  ================================
Ω_w = 300 s            ``--max-wait 300``                      pickup_latest = depart + 300
Ω_d = 600 s            ``--drf 0 --drf-min 600``               ``direct*drf < drf_min`` always
                                                               holds, so dropoff_latest =
                                                               depart + direct + 600 (exactly
                                                               Ω_d; a factor ``--drf`` > 0
                                                               would give depart + drf*direct
                                                               for trips with direct >= 600/drf)
δ = 60 s               ``--sim-step 60``                       reservations collected and the
                                                               DARP solved every 60 s
dwell 0 s              vType params pickUpDuration =           no extra stop time
                       dropOffDuration = 0
horizon + drain        ``--end-time`` = horizon + drain        last dispatch step
=====================  ======================================  ================================

Remaining differences: ours keeps ``pickup_slack_s = 8`` s on every window (stricter) and its
travel times come from the network matrix (``time_factor`` 1.075), drtOnline's from SUMO's
``findRoute``; drtOnline bounds its trip search by ``--rtv-time`` s per vehicle and its ILP
(pulp/CBC) by ``--ilp-time`` s per step (defaults 5 s each, kept unless given); ours
rebalances idle vehicles to rejected origins (its default), drtOnline does not; SUMO vehicles
in both have ``speedDev = sigma = 0``, same seed, ``collision.action warn``.

Counting drtOnline's outcome from its tripinfo output (``--tripinfo-output.write-unfinished``):
a ``<personinfo>`` whose ``<ride>`` has a vehicle and ``depart``/``arrival`` >= 0 is *served*;
``vehicle="NULL"`` is *rejected* (drtOnline removes the stages of a person it cannot serve);
anything else (still waiting or riding at the end, or missing) is *open*. Wait = ride depart
(boarding) - request time_s; detour = ride duration - direct time of our network matrix
(the same direct time ours uses), so both columns use one definition.

Wall time is the elapsed time of each whole process (python start-up, network loading, SUMO,
dispatcher); CPU time is user + system of the process and its children (SUMO). The machine
may be shared, so both are printed.

Usage::

    python benchmarks/bench_drt_online.py                        # 20 vehicles, 300 requests (~10 min)
    python benchmarks/bench_drt_online.py --vehicles 10 --requests 200 --seed 2 --out runs/bench_drt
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

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sumo_ridepool.builtin import ensure_builtin, write_builtin
from sumo_ridepool.config import load_scenario
from sumo_ridepool.network import load_network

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
    with open(log.with_suffix(".stdout"), "w") as out, open(log.with_suffix(".stderr"), "w") as err:
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=out, stderr=err, start_new_session=True)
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
    """Write the shared scenario; return paths and the overrides that describe it."""
    scn_dir = out / "scenario"
    cfg = write_builtin(scn_dir, dispatcher="rtv")
    build = [f"build.n_requests={args.requests}", f"build.seed={args.seed}",
             f"scenario.horizon_s={args.horizon}", f"scenario.drain_s={args.drain}",
             f"scenario.seed={args.seed}", f"fleet.size={args.vehicles}",
             f"fleet.capacity={CAPACITY}"]
    scn = load_scenario(cfg, build)
    ensure_builtin(scn)
    req_file = out / "requests.csv"
    shutil.copyfile(scn.path(scn.settings["requests"]["file"]), req_file)  # no stamp: never rebuilt
    netcfg = scn.settings["network"]
    net = load_network(scn.net_file, vclass=netcfg["vclass"], time_factor=netcfg["time_factor"],
                       edge_penalty_s=netcfg["edge_penalty_s"])
    edges = net.largest_scc_edges()
    rng = np.random.default_rng([args.seed, 11])
    start = rng.choice(edges, size=args.vehicles, replace=False)
    place_file = out / "placement.csv"
    pd.DataFrame({"vehicle": [f"taxi{k}" for k in range(args.vehicles)],
                  "edge": [net.edge_ids[e] for e in start]}).to_csv(place_file, index=False)
    overrides = [*build, "dispatcher.name=rtv", "fleet.placement=file",
                 f"fleet.placement_file={place_file.resolve()}",
                 f"requests.file={req_file.resolve()}", f"scenario.mover={args.mover}"]
    return {"cfg": cfg, "net_file": scn.net_file, "requests": req_file, "placement": place_file,
            "overrides": overrides, "net": net}


def write_drt_inputs(shared: dict, drt_dir: Path, horizon: float) -> Path:
    """Routes (taxis + persons) and a .sumocfg for drtOnline; return the .sumocfg."""
    import sumolib

    drt_dir.mkdir(parents=True, exist_ok=True)
    snet = sumolib.net.readNet(str(shared["net_file"]))

    def lane(eid: str) -> tuple[str, float]:
        lanes = snet.getEdge(eid).getLanes()
        ln = next((x for x in lanes if x.allows("passenger")), lanes[0])
        return ln.getID(), ln.getLength()

    place = pd.read_csv(shared["placement"], dtype=str)
    req = pd.read_csv(shared["requests"], dtype={"id": str, "origin_edge": str,
                                                 "destination_edge": str})
    req = req[(req["time_s"] >= 0) & (req["time_s"] < horizon)].sort_values("time_s", kind="stable")
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<routes>",
             f'    <vType id="taxi" personCapacity="{CAPACITY}" speedDev="0" sigma="0">',
             '        <param key="has.taxi.device" value="true"/>',
             '        <param key="device.taxi.pickUpDuration" value="0"/>',
             '        <param key="device.taxi.dropOffDuration" value="0"/>',
             "    </vType>"]
    for row in place.itertuples():
        lid, length = lane(row.edge)
        lines.append(f'    <trip id="{row.vehicle}" type="taxi" depart="0" departPos="{length:.2f}">'
                     f'<stop lane="{lid}" triggered="person"/></trip>')
    for r in req.itertuples():
        _, length = lane(r.origin_edge)
        lines.append(f'    <person id="{r.id}" depart="{float(r.time_s):.2f}" '
                     f'departPos="{max(length - 0.5, 0.0):.2f}">'
                     f'<ride from="{r.origin_edge}" to="{r.destination_edge}" lines="taxi"/></person>')
    lines.append("</routes>")
    (drt_dir / "drt.rou.xml").write_text("\n".join(lines) + "\n")
    cfg = drt_dir / "drt.sumocfg"
    cfg.write_text(f"""<?xml version="1.0" encoding="UTF-8"?>
<configuration>
    <input>
        <net-file value="{Path(shared['net_file']).resolve()}"/>
        <route-files value="drt.rou.xml"/>
    </input>
    <time><step-length value="1"/></time>
    <processing><collision.action value="warn"/></processing>
    <output>
        <tripinfo-output value="tripinfo.xml"/>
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


def parse_drt(tripinfo: Path, requests: pd.DataFrame, direct: dict[str, float]) -> dict:
    """Served / rejected / open, waits and detours of drtOnline's persons (see module doc)."""
    rows = {}
    if tripinfo.is_file():
        try:
            root = ET.parse(tripinfo).getroot()
        except ET.ParseError:  # killed mid-write: take what is complete
            text = tripinfo.read_text()
            cut = text.rfind("</personinfo>")
            root = ET.fromstring(text[:cut + len("</personinfo>")] + "</tripinfos>") if cut > 0 \
                else ET.Element("tripinfos")
        for p in root.iter("personinfo"):
            ride = p.find("ride")
            rows[p.get("id")] = ride
    t_req = dict(zip(requests["id"].astype(str), requests["time_s"].astype(float)))
    served, rejected, waits, detours, late_pickup, late_dropoff = 0, 0, [], [], 0, 0
    for rid, t in t_req.items():
        ride = rows.get(rid)
        if ride is None:
            continue
        veh = ride.get("vehicle", "NULL")
        dep, arr = float(ride.get("depart", -1)), float(ride.get("arrival", -1))
        if veh == "NULL":
            rejected += 1
        elif dep >= 0 and arr >= 0:
            served += 1
            w = dep - t
            d = (arr - dep) - direct[rid]
            waits.append(w)
            detours.append(d)
            late_pickup += w > OMEGA_W
            late_dropoff += w + d > OMEGA_D
    n = len(t_req)
    return {"requests": n, "served": served, "rejected": rejected, "open": n - served - rejected,
            "service_rate": served / n if n else float("nan"),
            "rejection_rate": rejected / n if n else float("nan"),
            "mean_wait_s": float(np.mean(waits)) if waits else float("nan"),
            "mean_detour_s": float(np.mean(detours)) if detours else float("nan"),
            "served_wait_over_omega_w": int(late_pickup),
            "served_delay_over_omega_d": int(late_dropoff)}


def run_drt(args: argparse.Namespace, shared: dict, out: Path) -> dict:
    """drtOnline.py on the shared scenario."""
    home = sumo_home()
    tool = home / "tools" / "drt" / "drtOnline.py"
    drt_dir = out / "drt_online"
    if drt_dir.exists():
        shutil.rmtree(drt_dir)
    cfg = write_drt_inputs(shared, drt_dir, args.horizon)
    cmd = [sys.executable, str(tool), "--sumocfg", str(cfg),
           "--max-wait", str(OMEGA_W), "--drf", "0", "--drf-min", str(OMEGA_D),
           "--sim-step", str(DELTA), "--end-time", str(int(args.horizon + args.drain)),
           "--rtv-time", str(args.drt_rtv_time), "--ilp-time", str(args.drt_ilp_time),
           "--seed", str(args.seed)]
    env = {**os.environ, "SUMO_HOME": str(home)}
    print(f"[drtOnline] {' '.join(cmd)}  (cwd {drt_dir})", flush=True)
    res = timed(cmd, cwd=drt_dir, env=env, log=drt_dir / "drtOnline", timeout=args.drt_timeout)
    stdout = (drt_dir / "drtOnline.stdout").read_text(errors="replace")
    stderr = (drt_dir / "drtOnline.stderr").read_text(errors="replace")
    res["exact_solution"] = "Exact solution found." in stdout
    if res["returncode"] != 0 or res["timed_out"]:
        tail = [ln for ln in stderr.strip().splitlines() if ln.strip()][-8:]
        why = (f"timed out after {args.drt_timeout:.0f} s" if res["timed_out"]
               else f"exit code {res['returncode']}")
        res["error"] = why + (": " + " | ".join(tail) if tail else "")
    req = pd.read_csv(shared["requests"], dtype={"id": str, "origin_edge": str, "destination_edge": str})
    net = shared["net"]
    o = np.array([net.edge_index(e) for e in req["origin_edge"]])
    d = np.array([net.edge_index(e) for e in req["destination_edge"]])
    direct = dict(zip(req["id"], net.loc_times(o, d).tolist()))
    res.update(parse_drt(drt_dir / "tripinfo.xml", req, direct))
    return res


def run_ours(args: argparse.Namespace, shared: dict, out: Path) -> dict:
    """Our simulation with the RTV dispatcher on the shared scenario."""
    run_dir = out / "ours_rtv"
    if run_dir.exists():
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True)
    cmd = [sys.executable, "-m", "sumo_ridepool", str(shared["cfg"]), "--quiet", "--overwrite", "--out", str(run_dir)]
    for o in shared["overrides"]:
        cmd += ["--set", o]
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    print(f"[ours] {' '.join(cmd)}", flush=True)
    res = timed(cmd, cwd=ROOT, env=env, log=run_dir / "run", timeout=None)
    summ_file = run_dir / "summary.json"
    if res["returncode"] != 0 or not summ_file.is_file():
        err = (run_dir / "run.stderr").read_text(errors="replace").strip().splitlines()[-8:]
        res["error"] = f"exit code {res['returncode']}: " + " | ".join(err)
        return res
    s = json.loads(summ_file.read_text())
    reqs = pd.read_parquet(run_dir / "requests.parquet")
    srv = reqs[reqs["status"] == "served"]
    res.update({k: s[k] for k in ("requests", "served", "rejected", "open", "rejection_rate",
                                  "mean_wait_s", "mean_detour_s", "dispatch_s", "sumo_s")})
    res["internal_wall_s"] = s["wall_s"]
    res["service_rate"] = s["served"] / s["requests"] if s["requests"] else float("nan")
    res["served_wait_over_omega_w"] = int((srv["wait_s"] > OMEGA_W).sum())
    res["served_delay_over_omega_d"] = int((srv["delay_s"] > OMEGA_D).sum())
    return res


def fmt(v: object, spec: str) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "-"
    return format(v, spec)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vehicles", type=int, default=20)
    ap.add_argument("--requests", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "bench_drt_online")
    ap.add_argument("--horizon", type=float, default=1800.0, help="requests over [0, horizon) s")
    ap.add_argument("--drain", type=float, default=600.0, help="max s simulated after the horizon")
    ap.add_argument("--mover", default="sumo", choices=("sumo", "python"), help="our mover")
    ap.add_argument("--drt-rtv-time", type=float, default=5.0, help="drtOnline --rtv-time")
    ap.add_argument("--drt-ilp-time", type=float, default=5.0, help="drtOnline --ilp-time")
    ap.add_argument("--drt-timeout", type=float, default=3600.0, help="kill drtOnline after this")
    ap.add_argument("--skip-drt", action="store_true", help="only run ours")
    args = ap.parse_args(argv)
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)

    shared = build_scenario(args, out)
    ours = run_ours(args, shared, out)
    drt = {"skipped": True} if args.skip_drt else run_drt(args, shared, out)

    rows = [("wall time (s)", "wall_s", ".1f"), ("CPU time (s)", "cpu_s", ".1f"),
            ("requests", "requests", "d"), ("served", "served", "d"), ("rejected", "rejected", "d"),
            ("open at end", "open", "d"), ("service rate", "service_rate", ".3f"),
            ("rejection rate", "rejection_rate", ".3f"), ("mean wait (s)", "mean_wait_s", ".1f"),
            ("mean detour (s)", "mean_detour_s", ".1f"),
            ("served with wait > 300 s", "served_wait_over_omega_w", "d"),
            ("served with delay > 600 s", "served_delay_over_omega_d", "d")]
    print()
    print(f"bench_drt_online: {args.vehicles} vehicles (capacity {CAPACITY}), {args.requests} requests "
          f"over {args.horizon:.0f} s, seed {args.seed}, grid 12x12, δ = {DELTA} s, "
          f"Ω_w = {OMEGA_W} s, Ω_d = {OMEGA_D} s; our mover: {args.mover}")
    print(f"{'':28s} {'drtOnline.py':>14s} {'ours (rtv)':>14s}")
    for label, key, spec in rows:
        print(f"{label:28s} {fmt(drt.get(key), spec):>14s} {fmt(ours.get(key), spec):>14s}")
    speed = {}
    if drt.get("wall_s") and ours.get("wall_s"):
        speed = {"wall": drt["wall_s"] / ours["wall_s"], "cpu": drt["cpu_s"] / ours["cpu_s"]}
        print(f"{'speed-up (wall)':28s} {speed['wall']:>14.1f}x")
        print(f"{'speed-up (CPU)':28s} {speed['cpu']:>14.1f}x")
        ok = speed["wall"] >= 100 and ours.get("service_rate", 0) >= drt.get("service_rate", 1)
        print(f"target (>= 100x less wall time at a service rate at least as high): "
              f"{'met' if ok else 'NOT met'}")
    if "internal_wall_s" in ours:
        print(f"ours internally: wall {ours['internal_wall_s']:.1f} s, dispatch {ours['dispatch_s']:.1f} s, "
              f"SUMO {ours['sumo_s']:.1f} s")
    if "exact_solution" in drt:
        print(f"drtOnline: {'exact' if drt['exact_solution'] else 'approximate (search time limits hit)'}"
              " solution")
    for name, r in (("drtOnline", drt), ("ours", ours)):
        if r.get("error"):
            print(f"{name} FAILED: {r['error']}")
    result = {"vehicles": args.vehicles, "requests": args.requests, "seed": args.seed,
              "horizon_s": args.horizon, "drain_s": args.drain, "mover": args.mover,
              "delta_s": DELTA, "omega_w_s": OMEGA_W, "omega_d_s": OMEGA_D,
              "drt_rtv_time": args.drt_rtv_time, "drt_ilp_time": args.drt_ilp_time,
              "load_average": os.getloadavg(), "drt_online": drt, "ours_rtv": ours, "speed_up": speed}
    (out / "bench_drt_online.json").write_text(json.dumps(result, indent=2, default=str))
    print(f"results: {out / 'bench_drt_online.json'}")
    return 0 if not (drt.get("error") or ours.get("error")) else 1


if __name__ == "__main__":
    sys.exit(main())
