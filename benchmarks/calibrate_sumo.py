"""Measure SUMO's driven times against the dispatcher's matrix times and fit a calibration.

Each of N vehicles starts parked at the end of a random edge, drives the matrix shortest path
to a random edge and stops at its end (as a pickup would). We compare SUMO's arrival time
with ``loc_time`` and fit ``sumo ≈ slope · matrix + intercept`` (intercept = start/stop losses per leg).

Usage::

    python benchmarks/calibrate_sumo.py NET.net.xml [--pairs 200] [--seed 1]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from sumo_ridepool.network import load_network


def measure(net_file: Path, pairs: int, seed: int, time_factor: float = 1.0,
            edge_penalty_s: float = 0.0) -> dict:
    import libsumo as tc

    net = load_network(net_file, time_factor=time_factor, edge_penalty_s=edge_penalty_s)
    rng = np.random.default_rng(seed)
    edges = net.largest_scc_edges()
    a = rng.choice(edges, pairs)
    b = rng.choice(edges, pairs)
    keep = a != b
    a, b = a[keep], b[keep]
    with tempfile.TemporaryDirectory() as tmp:
        tc.start(["sumo", "-n", str(net_file), "--step-length", "1", "--no-step-log", "true",
                  "--no-warnings", "true", "--log", str(Path(tmp) / "log")])
        tc.vehicletype.copy("DEFAULT_VEHTYPE", "cal")
        tc.vehicletype.setSpeedDeviation("cal", 0.0)
        tc.vehicletype.setImperfection("cal", 0.0)
        n_edges, arrive = [], {}
        for k, (x, y) in enumerate(zip(a, b)):
            route = [int(x)] + net.path_edges(int(x), int(y))
            n_edges.append(len(route) - 1)
            ids = [net.edge_ids[e] for e in route]
            tc.route.add(f"c{k}", ids)
            tc.vehicle.add(f"c{k}", f"c{k}", "cal", "0", "best", "stop", "0")
            tc.vehicle.setStop(f"c{k}", ids[0], tc.lane.getLength(ids[0] + "_0"), 0, 0.0, 0)
            tc.vehicle.setStop(f"c{k}", ids[-1], tc.lane.getLength(ids[-1] + "_0"), 0, 5.0, 0)
        start = {}
        while len(arrive) < len(a) and tc.simulation.getTime() < 7200:
            tc.simulationStep()
            for v in tc.simulation.getStopEndingVehiclesIDList():
                start.setdefault(v, tc.simulation.getTime())
            for v in tc.simulation.getStopStartingVehiclesIDList():
                if v in start and v not in arrive:
                    arrive[v] = tc.vehicle.getStops(v, 1)[0].arrival
        tc.close()
    idx = [k for k in range(len(a)) if f"c{k}" in arrive]
    sumo_t = np.array([arrive[f"c{k}"] - start[f"c{k}"] for k in idx])
    mat = np.array([net.loc_time(int(a[k]), int(b[k])) for k in idx])
    ne = np.array([n_edges[k] for k in idx], dtype=float)
    coef, *_ = np.linalg.lstsq(np.c_[mat, np.ones_like(mat)], sumo_t, rcond=None)
    ratio = float(sumo_t.sum() / mat.sum())
    rel = (sumo_t - mat) / mat
    return {"pairs": len(idx), "mean_matrix_s": float(mat.mean()), "mean_sumo_s": float(sumo_t.mean()),
            "mean_rel_error": float(rel.mean()), "p90_abs_error_s": float(np.percentile(np.abs(sumo_t - mat), 90)),
            "mean_edges": float(ne.mean()), "ratio_sumo_over_matrix": ratio,
            "fit_slope": float(coef[0]), "fit_intercept_s": float(coef[1])}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("net", type=Path)
    p.add_argument("--pairs", type=int, default=200)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--time-factor", type=float, default=1.0)
    p.add_argument("--edge-penalty", type=float, default=0.0)
    args = p.parse_args()
    print(measure(args.net, args.pairs, args.seed, args.time_factor, args.edge_penalty))


if __name__ == "__main__":
    main()
