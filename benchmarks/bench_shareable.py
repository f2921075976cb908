"""CPU and wall seconds of the request-request shareability of the RV graph (not a test):
the numpy form (``rv.shareable_numpy``, ``nq x nq`` float temporaries) against the compiled
kernel (``rv.shareable``) on 1 and more threads, on a pool of ``--requests`` real taxi OD
pairs on the Manhattan graph (``bench_dispatch.py``'s demand; the 8x epochs pool 1,300 new
requests plus the reassignable ones). Checks that every form gives the same matrix.

Usage::

    python benchmarks/bench_shareable.py [--requests 1300,3000] [--threads 1,2] [--repeat 3]
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def _time(fn, repeat: int) -> tuple[float, float, Any]:
    """Least CPU and wall seconds of ``repeat`` calls, and the last result."""
    cpu, wall, out = [], [], None
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - t0)
    return min(cpu), min(wall), out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", default="1300,3000")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    for sub in ("tests/dispatch/rtv", "benchmarks"):
        sys.path.insert(0, str(ROOT / sub))
    import numpy as np
    from bench_dispatch import TaxiDemand, manhattan
    from rtv_helpers import vehicle

    from sumo_ridepool.costs import CostParams
    from sumo_ridepool.dispatch.rtv import rv
    from sumo_ridepool.dispatch.rtv.epoch import build_epoch
    from sumo_ridepool.model import Snapshot

    net = manhattan()
    threads = [int(x) for x in args.threads.split(",")]
    for n in (int(x) for x in args.requests.split(",")):
        demand = TaxiDemand(net, 0)
        new = demand.draw(3600.0, n, 60.0)
        vehicles = [vehicle(0, int(demand.edges[0]), cap=6, net=net)]
        ep = build_epoch(Snapshot(3600.0, vehicles, dict(new), sorted(new)), net, CostParams())
        rv.shareable(ep)  # loads (or compiles) the kernel
        cpu, wall, ref = _time(lambda ep=ep: rv.shareable_numpy(ep), args.repeat)
        print(f"pool {n}: numpy        CPU {cpu:6.3f} s  wall {wall:6.3f} s  "
              f"pairs {int(ref.sum()) // 2}", flush=True)
        for t in threads:
            cpu, wall, got = _time(lambda ep=ep, t=t: rv.shareable(ep, threads=t), args.repeat)
            same = bool(np.array_equal(got, ref))
            print(f"pool {n}: compiled, {t} thread(s)  CPU {cpu:6.3f} s  wall {wall:6.3f} s  "
                  f"same matrix {same}", flush=True)
            if not same:
                return 1
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS {rss:.0f} MiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
