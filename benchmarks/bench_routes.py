"""CPU seconds per route-search task of a package tree (not a test): the single-request tasks
of the cold 4,000 x 6 epoch at 8x demand (``bench_dispatch.py``'s first snapshot: 116,806
prefilter pairs), routed three times after one call that loads the compiled kernels.

``--root`` selects the source tree to import (default: this one), so two commits can be
compared at the same load, e.g. ``git archive COMMIT | tar -x -C /tmp/old`` then
``python benchmarks/bench_routes.py --root /tmp/old`` and ``python benchmarks/bench_routes.py``
one after the other.

``--tasks FILE`` routes recorded tasks instead (``record_route_tasks.py``: every route task of
one epoch of the hour of 8x, the loaded fleet's) and prints the CPU by number of free stops;
``--save OUT.npz`` keeps the routed costs and orders, ``--check REF.npz`` asserts they are
bit for bit those of an earlier ``--save`` (e.g. of another tree).

Usage::

    python benchmarks/bench_routes.py [--root TREE] [--repeat 3]
    python benchmarks/bench_routes.py --tiny     # 8 x 8 grid, 40 vehicles, 30 requests (tests)
    python benchmarks/bench_routes.py --tasks runs/route-tasks/route-tasks-epoch10.npz \
        [--root TREE] [--save OUT.npz | --check REF.npz]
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
    ap.add_argument("--tasks", type=Path, help="recorded tasks (record_route_tasks.py)")
    ap.add_argument("--save", type=Path, help="--tasks: write the routed tasks here")
    ap.add_argument("--check", type=Path, help="--tasks: compare with this --save")
    args = ap.parse_args(argv)
    root = str(args.root.resolve())
    if args.tasks is not None:
        return recorded(args, root)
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


def _unflatten(cls, data, prefix: str):
    """The NamedTuple ``cls`` from the ``prefix``-keyed arrays of ``record_route_tasks``."""
    from sumo_ridepool.dispatch.rtv import arrays as A

    nested = {"road": A.RoadArrays, "fleet": A.FleetArrays, "base": A.BaseDropoffs,
              "pool": A.PoolArrays}
    vals = []
    for name in cls._fields:
        if name in nested:
            vals.append(_unflatten(nested[name], data, f"{prefix}{name}."))
        else:
            v = data[f"{prefix}{name}"]
            vals.append(v.item() if v.ndim == 0 else v)
    return cls(*vals)


def recorded(args: argparse.Namespace, root: str) -> int:
    """``--tasks``: route the recorded tasks with the tree's kernels."""
    sys.path.insert(0, root)
    import numpy as np

    import sumo_ridepool
    from sumo_ridepool.dispatch.rtv.arrays import EpochArrays, SearchOut, Tasks, adjustment
    from sumo_ridepool.dispatch.rtv.kernels import search_batch
    from sumo_ridepool.dispatch.rtv.routing import _gather

    if not str(Path(sumo_ridepool.__file__).resolve()).startswith(root):
        print(f"imported {sumo_ridepool.__file__}, not the tree {root}", file=sys.stderr)
        return 2
    with np.load(args.tasks, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    arr = _unflatten(EpochArrays, data, "arrays.")
    veh, sizes, req = data["veh"], data["sizes"], data["req"]
    max_exh = int(data["max_exh"])
    nst = (arr.base.ptr[veh + 1] - arr.base.ptr[veh]) + 2 * sizes
    adj = adjustment()

    def run(idx):
        sz = sizes[idx]
        rp = np.concatenate(([0], np.cumsum(sz))).astype(np.int64)
        rq = _gather(req, np.concatenate(([0], np.cumsum(sizes)))[idx], sz)
        sp = np.concatenate(([0], np.cumsum(nst[idx]))).astype(np.int64)
        t = Tasks(vehicle=veh[idx], req_ptr=rp, req=rq.astype(np.int64), stop_ptr=sp)
        o = SearchOut(tot=np.empty(len(idx)), cost=np.empty(len(idx)),
                      duration=np.empty(len(idx)), order=np.empty(int(sp[-1]), dtype=np.int64))
        c0 = time.process_time()
        search_batch(t, arr, adj, max_exh, o)
        return time.process_time() - c0, o

    everything = np.arange(len(veh))
    run(everything[:10])  # loads (or compiles) the kernels
    cpu = [run(everything)[0] for _ in range(args.repeat)]
    _, out = run(everything)
    print(f"{root}: {len(veh)} recorded tasks, CPU {', '.join(f'{c:.3f}' for c in cpu)} s, "
          f"best {min(cpu) / len(veh) * 1e6:.2f} us per task")
    for n in np.unique(nst).tolist():
        idx = np.flatnonzero(nst == n)
        c = run(idx)[0]
        print(f"  {n:2d} free stops: {len(idx):7d} tasks, CPU {c:.3f} s, "
              f"{c / len(idx) * 1e6:.1f} us per task")
    got = {"tot": out.tot, "cost": out.cost, "duration": out.duration, "order": out.order}
    if args.save:
        np.savez(args.save, **got)
    if args.check:
        with np.load(args.check, allow_pickle=False) as z:
            same = all(np.array_equal(got[k], z[k], equal_nan=got[k].dtype.kind == "f")
                       for k in got)
        print(f"same costs and orders as {args.check}: {'yes' if same else 'NO'}")
        return 0 if same else 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
