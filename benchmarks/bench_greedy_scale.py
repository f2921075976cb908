"""Greedy dispatch of a huge request table on the built-in grid city (issue 11, defect 9).

``python benchmarks/bench_greedy_scale.py --rows 200000 --out /tmp/greedy_scale`` writes the
built-in scenario into ``--out``, a request table of ``--rows`` uniform random trips over its
horizon (seeded), and runs it with the greedy dispatcher and the matrix (python) mover
(``--fleet 10 --horizon 600``: the hopeless backlog of issue 23, 333 requests/s). It
prints (and writes ``bench_greedy_scale.json``) the load time, the dispatch seconds of the
first epoch and of the whole run, and the rate in new requests dispatched per second.
``--dispatcher rtv`` runs the same table with the RTV (its hopeless-backlog bound,
``dispatch/rtv/backlog.py``: ``unreachable`` counts the requests it rejected before building
the epoch).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

from sumo_ridepool.builtin import write_builtin
from sumo_ridepool.compose import build_simulation, prepare
from sumo_ridepool.config import load_scenario
from sumo_ridepool.network import load_network
from sumo_ridepool.parquet import read_frame
from sumo_ridepool.requests import write_request_table


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; return 0."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", type=int, default=200_000, help="rows of the request table")
    p.add_argument("--fleet", type=int, default=25, help="fleet.size")
    p.add_argument("--horizon", type=float, default=1800.0, help="scenario.horizon_s")
    p.add_argument("--out", type=Path, required=True, help="folder for the scenario and the run")
    p.add_argument("--seed", type=int, default=1, help="seed of the generated table")
    p.add_argument("--dispatcher", choices=("greedy", "rtv"), default="greedy")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="more overrides, e.g. --set build.grid=24")
    args = p.parse_args(argv)
    folder = args.out / "scenario"
    write_builtin(folder)
    base = ["scenario.mover=python", f"fleet.size={args.fleet}",
            f"dispatcher.name={args.dispatcher}", f"scenario.horizon_s={args.horizon}",
            "scenario.drain_s=600", *args.sets]
    prepare(load_scenario(folder / "default.sumocfg", base), progress=False)
    net = load_network(folder / "default.net.xml")
    rng = np.random.default_rng(args.seed)
    edges = net.largest_scc_edges()
    o = rng.choice(edges, args.rows)
    d = rng.choice(edges, args.rows)
    d[o == d] = rng.choice(edges, int((o == d).sum()))
    table = folder / "huge.requests.csv"
    write_request_table(pd.DataFrame({
        "id": [f"h{k}" for k in range(args.rows)],
        "time_s": np.sort(rng.uniform(0, args.horizon, args.rows)).round(1),
        "origin_edge": [net.edge_ids[e] for e in o],
        "destination_edge": [net.edge_ids[e] for e in d],
    }), table)
    scn = load_scenario(folder / "default.sumocfg", [*base, f'requests.file="{table}"'])
    t0 = time.perf_counter()
    sim = build_simulation(scn, args.out / "run", progress=False, overwrite=True)
    t_load = time.perf_counter() - t0
    summary = sim.run()
    if summary["status"] != "complete":  # a failed run gives no figure
        print(f"the run did not complete (status {summary['status']}): no figure")
        return 1
    ep = read_frame(args.out / "run" / "epochs.parquet")
    first = ep.iloc[0]
    res = {
        "rows": args.rows, "fleet": args.fleet, "dispatcher": args.dispatcher, "load_s": t_load,
        "unreachable": int(ep["d_n_unreachable"].sum()) if "d_n_unreachable" in ep else None,
        "max_pool": int(ep["d_n_pool"].max()) if "d_n_pool" in ep else None,
        "first_epoch_new": int(first["new"]), "first_epoch_dispatch_s": float(first["dispatch_s"]),
        "dispatch_s": summary["dispatch_s"], "wall_s": summary["wall_s"],
        "requests_per_s": summary["requests"] / max(summary["dispatch_s"], 1e-9),
        "served": summary["served"], "rejected": summary["rejected"], "status": summary["status"],
    }
    (args.out / "bench_greedy_scale.json").write_text(json.dumps(res, indent=2))
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
