"""Benchmark of the RTV dispatcher on a Manhattan-scale synthetic run (not a test).

Network: the real Manhattan graph (``shared/data/manhattan-network-wallar``, weekday hour-13
travel times; 4,091 nodes / 9,452 edges) or a synthetic ``--grid N`` x N grid. Fleet: 1,000
vehicles of capacity 3 placed at random. Demand: ``--requests`` new requests per epoch
(default 130 ≈ 7,800 per hour), origins drawn with a mild hotspot, destinations at a direct
time of 2-20 min. Epochs of δ = 60 s; between epochs vehicles advance along their plans
(``tests/dispatch/rtv/rtv_helpers.advance``: stops reached are served, a vehicle en route is
placed so that it reaches its next stop when planned). The first ``--warmup`` epochs fill
the plans and are not counted.

Usage::

    python benchmarks/bench_dispatch.py                    # Manhattan, 16 epochs
    python benchmarks/bench_dispatch.py --grid 64          # 64 x 64 grid
    python benchmarks/bench_dispatch.py --tiny             # 6 x 6 grid, 6 vehicles (tests)
    python benchmarks/bench_dispatch.py --param max_vehicles_per_request=0 --compare-pulp
    python benchmarks/bench_dispatch.py --vehicles 4000 --capacity 6 --requests 1300 \
        --param ilp_max_columns_per_vehicle=15 --param mip_rel_gap=0.002 --summary-json s.json

``python -m benchmarks --only dispatch`` runs the scaling table (fleet x demand) through this
script. Data: ``$SUMO_RIDEPOOL_DATA`` (else ``../shared/data``).
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

# run as a script from a checkout: the repository and the RTV tests' helpers on the path
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "dispatch" / "rtv"))

from rtv_helpers import advance, request, vehicle

from sumo_ridepool.cities.manhattan import read_wallar_graph, wallar_network
from sumo_ridepool.costs import CostParams
from sumo_ridepool.datadirs import default_data_root
from sumo_ridepool.dispatch.base import DispatchContext
from sumo_ridepool.dispatch.rtv import RTVDispatcher
from sumo_ridepool.model import Snapshot
from sumo_ridepool.network import RoadNetwork

ROOT = Path(__file__).resolve().parents[1]
DATA_ROOT = default_data_root()  # $SUMO_RIDEPOOL_DATA, else ../shared/data
DATA = DATA_ROOT / "manhattan-network-wallar"
STAGES = ("t_setup_s", "t_rv_s", "t_trips_s", "t_routes_s", "t_columns_s", "t_ilp_build_s",
          "t_ilp_solve_s", "t_result_s", "t_rebalance_s", "t_dispatch_s")
#: process CPU seconds of the stages (every thread; load-independent)
CPU_STAGES = ("t_setup_cpu_s", "t_rv_cpu_s", "t_trips_cpu_s", "t_routes_cpu_s",
              "t_columns_cpu_s", "t_ilp_cpu_s", "t_result_cpu_s", "t_rebalance_cpu_s",
              "t_dispatch_cpu_s")


def manhattan(hour: int = 13) -> RoadNetwork:
    """The Manhattan graph with weekday travel times (s) of ``hour`` (edges >= 0.5 s)."""
    return wallar_network(DATA, "week", hour, min_time_s=0.5)


def grid(n: int, seed: int = 0) -> RoadNetwork:
    """``n x n`` grid with 10-40 s edges."""
    from rtv_helpers import grid as g

    return g(n, seed=seed, lo=10.0, hi=40.0)


class Demand:
    """Random requests with a hotspot and 2-20 min direct times."""

    def __init__(self, net: RoadNetwork, seed: int) -> None:
        self.net = net
        self.rng = np.random.default_rng(seed)
        self.edges = net.largest_scc_edges()
        xy = net.node_xy[net.edge_to[self.edges]]
        c = xy.mean(axis=0)
        d = np.linalg.norm(xy - c, axis=1)
        w = np.exp(-d / (d.std() + 1e-9))
        self.p = w / w.sum()
        self.next_id = 0

    def draw(self, t: float, n: int, delta: float) -> dict:
        out: dict[int, Any] = {}
        net = self.net
        while len(out) < n:
            o = int(self.rng.choice(self.edges, p=self.p))
            cand = self.rng.choice(self.edges, 20)
            tt = net.loc_times(np.full(len(cand), o), cand)
            ok = np.flatnonzero((tt >= 120) & (tt <= 1200))
            if not len(ok):
                continue
            d = int(cand[ok[0]])
            rid = self.next_id
            self.next_id += 1
            out[rid] = request(net, rid, t - float(self.rng.uniform(0, delta)), o, d)
        return out


class TaxiDemand(Demand):
    """Origins/destinations resampled from the real NYC taxi trips of the shared sample
    (2013-01-01 00:00-00:56, both ends snapped within 150 m of a Manhattan node)."""

    def __init__(self, net: RoadNetwork, seed: int) -> None:
        from scipy.spatial import cKDTree

        super().__init__(net, seed)
        f = DATA_ROOT / "nyc-taxi-2013-01-samples" / \
            "debs2015_sorted_data_2013-01-01_first10004.csv"
        raw = np.genfromtxt(f, delimiter=",", usecols=(6, 7, 8, 9))
        raw = raw[np.all(np.isfinite(raw), axis=1) & np.all(raw != 0, axis=1)]
        lat0 = np.deg2rad(40.75)
        scale = np.array([111320.0 * np.cos(lat0), 110540.0])
        g = read_wallar_graph(DATA)  # node order = the network's (wallar_network)
        tree = cKDTree(np.column_stack([g.lon, g.lat]) * scale)
        do, io = tree.query(raw[:, [0, 1]] * scale)
        dd, idd = tree.query(raw[:, [2, 3]] * scale)
        in_edge: dict[int, int] = {}
        scc = set(self.edges.tolist())
        for e in range(net.n_edges):
            if e in scc:
                in_edge.setdefault(int(net.edge_to[e]), e)
        od = []
        for a, b, da, db in zip(io.tolist(), idd.tolist(), do.tolist(), dd.tolist(), strict=True):
            if da < 150 and db < 150 and a != b and a in in_edge and b in in_edge:
                o, d = in_edge[a], in_edge[b]
                if net.loc_time(o, d) >= 60:
                    od.append((o, d))
        self.od = np.array(od, dtype=np.int64)
        print(f"taxi demand: {len(self.od)} usable OD pairs")

    def draw(self, t: float, n: int, delta: float) -> dict:
        out = {}
        for k in self.rng.choice(len(self.od), n).tolist():
            o, d = (int(x) for x in self.od[k])
            rid = self.next_id
            self.next_id += 1
            out[rid] = request(self.net, rid, t - float(self.rng.uniform(0, delta)), o, d)
        return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=0, help="N x N grid instead of Manhattan")
    ap.add_argument("--vehicles", type=int, default=1000)
    ap.add_argument("--capacity", type=int, default=3)
    ap.add_argument("--requests", type=int, default=130, help="new requests per epoch")
    ap.add_argument("--epochs", type=int, default=16)
    ap.add_argument("--warmup", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--demand", choices=("taxi", "synthetic"), default="taxi",
                    help="taxi: real NYC OD pairs (Manhattan only); synthetic: hotspot + 2-20 min")
    ap.add_argument("--param", action="append", default=[], help="dispatcher key=value")
    ap.add_argument("--compare-pulp", action="store_true",
                    help="also time building the last epoch's ILP with pulp")
    ap.add_argument("--json", type=Path, help="write per-epoch stats here")
    ap.add_argument("--summary-json", type=Path,
                    help="write the aggregated figures (p50/p95, ILP size, memory, rejections)")
    ap.add_argument("--tiny", action="store_true",
                    help="the test suite's size: --grid 6 --vehicles 6 --requests 4 --epochs 3 "
                         "--warmup 1 --demand synthetic")
    args = ap.parse_args(argv)
    if args.tiny:
        args.grid, args.vehicles, args.requests, args.epochs, args.warmup = 6, 6, 4, 3, 1
        args.demand = "synthetic"

    t0 = time.perf_counter()
    net = grid(args.grid, args.seed) if args.grid else manhattan()
    print(f"network: {net.n_nodes} nodes, {net.n_edges} edges ({time.perf_counter() - t0:.1f} s)")
    params = {}
    for kv in args.param:
        k, _, v = kv.partition("=")
        params[k] = json.loads(v) if v not in ("highs", "cbc", "pulp-highs") else v
    ctx = DispatchContext(net, CostParams(), 300.0, 600.0, seed=args.seed, params=params)
    disp = RTVDispatcher(ctx)
    print("params:", disp.params)
    demand = (TaxiDemand(net, args.seed) if args.demand == "taxi" and not args.grid
              else Demand(net, args.seed))
    rng = np.random.default_rng(args.seed + 1)
    starts = rng.choice(demand.edges, args.vehicles)
    now = 3600.0
    vehicles = [vehicle(i, int(e), cap=args.capacity, net=net) for i, e in enumerate(starts)]
    new = demand.draw(now, args.requests, 60.0)
    snap = Snapshot(now, vehicles, dict(new), sorted(new))
    rows: list[dict[str, Any]] = []
    for ep in range(args.epochs):
        res = disp.dispatch(snap)
        st: dict[str, Any] = dict(res.stats)
        st["epoch"] = ep
        st["n_onboard"] = sum(len(v.onboard) for v in snap.vehicles)
        st["n_busy"] = sum(not v.idle for v in snap.vehicles)
        rows.append(st)
        print(f"epoch {ep:2d}{'*' if ep < args.warmup else ' '} "
              f"pool {st['n_pool']:4d} (new {st['n_new']}, reas {st['n_reassignable']}) "
              f"busy {st['n_busy']:4d} rv {st['n_rv_edges']:6d} trips {st['n_trips']:6d} "
              f"ilp {st['ilp_vars']:6d}x{st['ilp_rows']:5d} {st['ilp_status'][:12]:12s} "
              f"rej {st['n_rejected']:3d} | rv {st['t_rv_s']:.2f} trips {st['t_trips_s']:.2f} "
              f"routes {st['t_routes_s']:.2f} ilp {st['t_ilp_build_s']:.2f}+"
              f"{st['t_ilp_solve_s']:.2f} reb {st['t_rebalance_s']:.3f} "
              f"total {st['t_dispatch_s']:.2f} s", flush=True)
        snap = advance(net, snap, res, 60.0, demand.draw(snap.time + 60.0, args.requests, 60.0))
    meas = rows[args.warmup:] or rows
    tot = np.array([r["t_dispatch_s"] for r in meas])
    print(f"\ndispatch seconds over {len(meas)} epochs: p50 {np.percentile(tot, 50):.2f}  "
          f"p95 {np.percentile(tot, 95):.2f}  max {tot.max():.2f}")
    for k in STAGES + CPU_STAGES:
        vals = np.array([float(r.get(k, 0.0)) for r in meas])
        print(f"  {k:16s} mean {vals.mean():6.3f}  p95 {np.percentile(vals, 95):6.3f}")
    for k in ("n_pool", "n_rv_edges", "n_rr_edges", "n_trips_1", "n_trips_2", "n_trips_3",
              "n_route_tasks", "ilp_vars", "ilp_rows", "ilp_nnz", "n_rejected", "n_reassigned",
              "n_reposition"):
        vals = np.array([float(r.get(k, 0)) for r in meas])
        print(f"  {k:16s} mean {vals.mean():9.1f}  max {vals.max():9.0f}")
    statuses = sorted({r["ilp_status"] for r in meas})
    gaps = [r["ilp_gap"] for r in meas]
    print(f"  ilp statuses {statuses}, max gap {max(gaps):.2e}, "
          f"fallbacks {sum(r['ilp_fallback'] for r in meas)}")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS {rss:.0f} MiB")
    if args.compare_pulp:
        _compare_pulp(disp, snap)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1, default=float))
    if args.summary_json:
        args.summary_json.write_text(json.dumps(summarize(args, meas, rss, first=rows[0]),
                                                indent=1))
    return 0


def summarize(args: argparse.Namespace, meas: list[dict], rss_mib: float, *,
              first: dict | None = None) -> dict:
    """The figures of the measured epochs (after the warm-up); ``first``: the first epoch
    (the whole fleet idle), reported apart."""
    def col(k):
        return np.array([float(r.get(k, 0) or 0) for r in meas])

    tot = col("t_dispatch_s")
    new = col("n_new").sum()
    return {
        "vehicles": args.vehicles, "capacity": args.capacity, "requests_per_epoch": args.requests,
        "epochs_measured": len(meas), "warmup": args.warmup, "params": args.param,
        "dispatch_p50_s": float(np.percentile(tot, 50)),
        "dispatch_p95_s": float(np.percentile(tot, 95)), "dispatch_max_s": float(tot.max()),
        "dispatch_cpu_p50_s": float(np.percentile(col("t_dispatch_cpu_s"), 50)),
        "dispatch_cpu_p95_s": float(np.percentile(col("t_dispatch_cpu_s"), 95)),
        "stage_mean_s": {k: float(col(k).mean()) for k in STAGES},
        "stage_cpu_mean_s": {k: float(col(k).mean()) for k in CPU_STAGES},
        "ilp_cpu_share": float(col("t_ilp_cpu_s").sum() / max(col("t_dispatch_cpu_s").sum(),
                                                                1e-12)),
        "first_epoch_cpu_s": float((first or meas[0]).get("t_dispatch_cpu_s", 0.0)),
        "rv_reach_dropped": int(col("rv_reach_dropped").sum()),
        "ilp_components_mean": float(col("ilp_components").mean()),
        "ilp_largest_component_share": float(col("ilp_largest_component").sum()
                                             / max(col("ilp_vars").sum(), 1.0)),
        "ilp_vars_mean": float(col("ilp_vars").mean()), "ilp_vars_max": int(col("ilp_vars").max()),
        "ilp_rows_mean": float(col("ilp_rows").mean()),
        "columns_mean": float(col("n_columns").mean()),
        "trips_mean": float(col("n_trips").mean()),
        "pool_mean": float(col("n_pool").mean()),
        "busy_vehicles_last": int(meas[-1].get("n_busy", 0)),
        "rejected": int(col("n_rejected").sum()), "new_requests": int(new),
        "rejection_rate": float(col("n_rejected").sum() / new) if new else float("nan"),
        "assigned": int(col("n_assigned").sum()),
        "ilp_time_limit_hits": int(col("ilp_time_limit_hits").sum()),
        "ilp_node_limit_hits": int(col("ilp_node_limit_hits").sum()),
        "ilp_fallbacks": int(col("ilp_fallbacks").sum()),
        "ilp_column_budget_hits": int(col("ilp_column_budget_hits").sum()),
        "trip_budget_hits": int(col("trip_budget_hits").sum()),
        "ilp_statuses": sorted({str(r.get("ilp_status")) for r in meas}),
        "peak_rss_mib": float(rss_mib),
    }


def _compare_pulp(disp: RTVDispatcher, snap: Snapshot) -> None:
    """Time the ILP of one more epoch with each solver."""
    base = dict(disp.ctx.params)
    for solver in ("highs", "pulp-highs", "cbc"):
        ctx = DispatchContext(disp.ctx.net, disp.ctx.costs, 300.0, 600.0,
                              params={**base, "solver": solver})
        st = RTVDispatcher(ctx).dispatch(snap).stats
        print(f"  {solver:10s} vars {st['ilp_vars']:6d} build {st['t_ilp_build_s']:.2f} s "
              f"solve {st['t_ilp_solve_s']:.2f} s status {st['ilp_status']} "
              f"obj {st['ilp_objective']:.4f}")


if __name__ == "__main__":
    raise SystemExit(main())
