"""The ILP components on threads, where they are balanced (issue 21, goal 3).

``python benchmarks/bench_ilp_components.py --components 4 --threads 1,2`` builds
``--components`` disjoint set-packing blocks of the same size (``--vehicles`` vehicles,
``--requests`` requests and ``--columns`` columns each, sizes 1-3, continuous random costs,
block ``b`` drawn from seed ``--seed + b``: no exact ties), solves them with
:func:`sumo_ridepool.dispatch.rtv.decompose.solve_components` once per thread count, and
prints the wall and CPU seconds of each, the speed-up against the first count and whether
the assignment, the objective and every ``ilp_*`` stat are identical to the first. The
first solve is preceded by a warm-up (the numba greedy, HiGHS's first model). ``--json``
writes the figures. ``--tiny`` runs a few seconds' version (the suite checks it runs).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from sumo_ridepool.dispatch.rtv.decompose import solve_components
from sumo_ridepool.dispatch.rtv.ilp import Columns, greedy, take


def blocks(n_blocks: int, *, n_veh: int, n_req: int, n_cols: int, seed: int) -> Columns:
    """``n_blocks`` disjoint random set-packing blocks, their columns interleaved."""
    veh, size, req, cost = [], [], [], []
    for b in range(n_blocks):
        rng = np.random.default_rng(seed + b)
        for _ in range(n_cols):
            k = int(rng.integers(1, 4))
            reqs = np.sort(rng.choice(n_req, k, replace=False)) + b * n_req
            veh.append(int(rng.integers(n_veh)) + b * n_veh)
            size.append(k)
            req.extend(reqs.tolist())
            cost.append(-float(rng.uniform(0.5, 4.0)) * k)
    cols = Columns(np.array(veh, dtype=np.int64),
                   np.concatenate(([0], np.cumsum(size))).astype(np.int64),
                   np.array(req, dtype=np.int64), np.array(cost))
    return take(cols, np.random.default_rng(seed).permutation(len(cols)))


def _per_block(cols: Columns, warm: tuple[np.ndarray, np.ndarray], nb: int, per_veh: int,
               nv: int, nq: int, kw: dict) -> list[float]:
    """Wall seconds of each block solved alone."""
    out = []
    for b in range(nb):
        idx = np.flatnonzero(cols.veh // per_veh == b)
        t0 = time.perf_counter()
        solve_components(take(cols, idx), nv, nq, (warm[0][idx], warm[1][idx]), **kw)
        out.append(round(time.perf_counter() - t0, 3))
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; return 0."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--components", type=int, default=4, help="disjoint blocks")
    p.add_argument("--vehicles", type=int, default=40, help="vehicles per block")
    p.add_argument("--requests", type=int, default=70, help="requests per block")
    p.add_argument("--columns", type=int, default=300, help="columns per block")
    p.add_argument("--threads", default="1,2", help="comma list of thread counts")
    p.add_argument("--gap", type=float, default=0.0, help="mip_rel_gap")
    p.add_argument("--max-nodes", type=int, default=0, help="ilp_max_nodes (0: none)")
    p.add_argument("--lp-start", action="store_true", help="ilp_lp_start")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--per-block", action="store_true",
                   help="also solve each block alone (serially): the balance of the work")
    p.add_argument("--json", type=Path, help="write the figures here")
    p.add_argument("--tiny", action="store_true", help="a few seconds' version")
    args = p.parse_args(argv)
    if args.tiny:
        args.components, args.vehicles, args.requests, args.columns = 3, 8, 12, 40
    counts = [int(t) for t in args.threads.split(",")]
    nb = args.components
    nv, nq = nb * args.vehicles, nb * args.requests
    cols = blocks(nb, n_veh=args.vehicles, n_req=args.requests, n_cols=args.columns,
                  seed=args.seed)
    x0 = greedy(cols, nv, nq)
    warm = (np.zeros(len(cols), bool), x0)
    kw = {"mip_rel_gap": args.gap, "max_nodes": args.max_nodes, "lp_start": args.lp_start,
          "time_limit_s": 3600.0, "seed": 0}
    small = blocks(2, n_veh=4, n_req=6, n_cols=20, seed=args.seed)  # warm-up
    g = greedy(small, 8, 12)
    solve_components(small, 8, 12, (g, g), threads=max(counts), **kw)
    rows, ref = [], None
    for t in counts:
        w0, c0 = time.perf_counter(), time.process_time()
        sol = solve_components(cols, nv, nq, warm, threads=t, **kw)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        stats = {k: v for k, v in sol.stats.items() if not k.startswith("t_")}
        if ref is None:
            ref = (sol, stats, wall)
        same = bool(np.array_equal(sol.chosen, ref[0].chosen)
                    and sol.objective == ref[0].objective and stats == ref[1])
        rows.append({"threads": t, "wall_s": round(wall, 3), "cpu_s": round(cpu, 3),
                     "speedup": round(ref[2] / wall, 3), "identical": same,
                     "components_solved": int(sol.stats["ilp_components_solved"]),
                     "status": sol.stats["ilp_status"], "nodes": int(sol.stats["ilp_nodes"]),
                     "objective": sol.objective})
        print(f"threads {t}: wall {wall:.2f} s, CPU {cpu:.2f} s, speed-up "
              f"{ref[2] / wall:.2f}x, identical {same}, {rows[-1]['components_solved']} "
              f"components solved, {rows[-1]['nodes']} nodes, {sol.stats['ilp_status']}")
    out = {"columns": len(cols), "components": nb, "vehicles": nv, "requests": nq,
           "cores": os.cpu_count(), "loadavg": os.getloadavg(), "runs": rows}
    if args.per_block:
        out["block_wall_s"] = _per_block(cols, warm, nb, args.vehicles, nv, nq, kw)
        print("each block alone: " + ", ".join(f"{w:.2f}" for w in out["block_wall_s"])
              + " s wall")
    print(f"{len(cols)} columns in {nb} blocks; load average {os.getloadavg()[0]:.2f}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
