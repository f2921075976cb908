"""CPU seconds per route-search task of a package tree (not a test): the single-request tasks
of the cold 4,000 x 6 epoch at 8x demand (``bench_dispatch.py``'s first snapshot: 116,806
prefilter pairs), routed three times after one call that loads the compiled kernels.

``--root`` selects the source tree to import (default: this one), so two commits can be
compared at the same load, e.g. ``git archive COMMIT | tar -x -C /tmp/old`` then
``python benchmarks/bench_routes.py --root /tmp/old`` and ``python benchmarks/bench_routes.py``
one after the other.

Usage::

    python benchmarks/bench_routes.py [--root TREE] [--repeat 3]
    python benchmarks/bench_routes.py --tiny     # 8 x 8 grid, 40 vehicles, 30 requests (tests)
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=Path(__file__).resolve().parents[1])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--tiny", action="store_true",
                    help="an 8 x 8 grid, 40 vehicles, 30 synthetic requests (the test suite's)")
    args = ap.parse_args(argv)
    root = str(args.root.resolve())
    for sub in ("tests/dispatch/rtv", "benchmarks", ""):
        sys.path.insert(0, str(Path(root) / sub))
    import numpy as np

    import sumo_ridepool
    bd = __import__("bench_dispatch")
    from rtv_helpers import vehicle

    from sumo_ridepool.costs import CostParams
    from sumo_ridepool.dispatch.rtv.epoch import build_epoch
    from sumo_ridepool.dispatch.rtv.routing import Router
    from sumo_ridepool.dispatch.rtv.rv import prefilter
    from sumo_ridepool.model import Snapshot

    if not str(Path(sumo_ridepool.__file__).resolve()).startswith(root):
        print(f"imported {sumo_ridepool.__file__}, not the tree {root}", file=sys.stderr)
        return 2
    net = bd.grid(8) if args.tiny else bd.manhattan()
    demand = bd.Demand(net, 0) if args.tiny else bd.TaxiDemand(net, 0)
    rng = np.random.default_rng(1)
    fleet, n_new = (40, 30) if args.tiny else (4000, 1300)
    starts = rng.choice(demand.edges, fleet)
    vehicles = [vehicle(i, int(e), cap=6, net=net) for i, e in enumerate(starts)]
    new = demand.draw(3600.0, n_new, 60.0)
    ep = build_epoch(Snapshot(3600.0, vehicles, dict(new), sorted(new)), net, CostParams())
    veh, q = prefilter(ep)
    if not len(veh):  # nothing to route: no figure
        print("no route-search task (empty prefilter): no figure", file=sys.stderr)
        return 1
    router = Router(ep, 10)
    router.route(veh[:10], np.arange(11), q[:10])  # loads (or compiles) the kernels
    cpu = []
    for _ in range(args.repeat):
        t0 = time.process_time()
        router.route(veh, np.arange(len(veh) + 1), q)
        cpu.append(time.process_time() - t0)
    print(f"{root}: {len(veh)} tasks, CPU {', '.join(f'{c:.3f}' for c in cpu)} s, "
          f"best {min(cpu) / len(veh) * 1e6:.2f} us per task")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
