"""Record the route-search tasks of one epoch of the hour of 8x demand (not a test).

Runs the run of ``bench_end_to_end.py --hour8x`` (4,000 x 6, meso, ``requests.scale = 8``, the
8x dispatcher settings; the same resampled request table, written into ``--out``) in this
process up to epoch ``--epoch`` (0-based; default 10, t = 660 s, a fleet of loaded vehicles:
348,172 route tasks at commit 31e97ae), and saves every route task the dispatcher routed in
that epoch, with the epoch's kernel arrays, into ``--out/route-tasks-epoch<K>.npz`` (plain
arrays, no pickle). Then the run is stopped. ``bench_routes.py --tasks FILE`` routes them with
the kernels of any source tree (CPU per task and by number of free stops; ``--save`` /
``--check`` compare the routed orders of two trees bit for bit).

Cost: the epochs before ``--epoch`` are dispatched for real (about 10 CPU s each at 8x).

Usage::

    nice -n 10 python benchmarks/record_route_tasks.py --epoch 10 --out runs/route-tasks
    python benchmarks/record_route_tasks.py --tiny --out /tmp/rt   # built-in scenario (tests)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))


class _Done(Exception):
    """Raised inside the run once the epoch is recorded."""


def flatten(arrays: Any, prefix: str = "") -> dict[str, np.ndarray]:
    """The fields of a (nested) NamedTuple of arrays and scalars, ``a.b`` keys."""
    out: dict[str, np.ndarray] = {}
    for name, value in zip(arrays._fields, arrays, strict=True):
        key = f"{prefix}{name}"
        if hasattr(value, "_fields"):
            out.update(flatten(value, key + "."))
        else:
            out[key] = np.asarray(value)
    return out


def _run_args(args: argparse.Namespace, out: Path) -> list[str]:
    """The CLI arguments of the run (``bench_end_to_end.py``'s, in-process)."""
    import bench_end_to_end as e2e

    ns = argparse.Namespace(tiny=args.tiny, hour8x=True, set=[], requests=0, horizon=3600.0)
    real, info = e2e._trips(ns, out)
    n_real = len(__import__("pandas").read_parquet(real))
    if ns.requests == 0:
        ns.requests = round(n_real * ns.horizon / info["window_s"])
    requests = e2e.resample_hour(real, out, ns.requests, 1, ns.horizon)
    argv = [str(ns.scenario), "--quiet", "--overwrite", "--out", str(out / "run"),
            "--set", "dispatcher.name=rtv", "--set", f"scenario.horizon_s={ns.horizon:g}",
            "--set", f"requests.file={requests.resolve()}", "--set", 'build.recipe=""',
            "--set", "scenario.mover=sumo"]
    for extra in [*e2e.HOUR8X_SET, *ns.set]:
        argv += ["--set", extra]
    return argv


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--epoch", type=int, default=None, help="0-based epoch (default 10; 1 tiny)")
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "route-tasks")
    ap.add_argument("--tiny", action="store_true", help="the built-in scenario, tiny (tests)")
    args = ap.parse_args(argv)
    epoch = args.epoch if args.epoch is not None else (1 if args.tiny else 10)
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    from sumo_ridepool import cli
    from sumo_ridepool.dispatch.rtv import routing
    from sumo_ridepool.dispatch.rtv.dispatcher import RTVDispatcher

    run_argv = _run_args(args, out)
    seen = {"epoch": 0}
    tasks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    epochs: list[Any] = []
    max_exh: list[int] = []
    route, init, dispatch = routing.Router.route, routing.Router.__init__, RTVDispatcher.dispatch

    def rec_init(self, ep, mx, **kw):
        init(self, ep, mx, **kw)
        if seen["epoch"] == epoch:
            epochs.append(ep)
            max_exh.append(int(mx))

    def rec_route(self, veh, req_ptr, req):
        if seen["epoch"] == epoch:
            sizes = np.diff(np.asarray(req_ptr, dtype=np.int64)).astype(np.int64)
            tasks.append((np.asarray(veh, dtype=np.int64), sizes, np.asarray(req, np.int64)))
        return route(self, veh, req_ptr, req)

    def rec_dispatch(self, snapshot):
        res = dispatch(self, snapshot)
        seen["epoch"] += 1
        if seen["epoch"] > epoch:
            raise _Done
        return res

    patches = ((routing.Router, "__init__", rec_init, init),
               (routing.Router, "route", rec_route, route),
               (RTVDispatcher, "dispatch", rec_dispatch, dispatch))
    for cls, name, new, _ in patches:
        setattr(cls, name, new)
    try:
        cli.main(run_argv)
    except _Done:
        pass
    finally:
        for cls, name, _, old in patches:
            setattr(cls, name, old)
    if not epochs or not tasks:
        print(f"no route task in epoch {epoch}: nothing recorded", file=sys.stderr)
        return 1
    data = flatten(epochs[-1].arrays, "arrays.")
    data["veh"] = np.concatenate([t[0] for t in tasks])
    data["sizes"] = np.concatenate([t[1] for t in tasks])
    data["req"] = np.concatenate([t[2] for t in tasks])
    data["max_exh"] = np.array(max_exh[-1])
    dst = out / f"route-tasks-epoch{epoch}.npz"
    np.savez(dst, **data)  # type: ignore[arg-type]  # numpy's stub of **kwds
    print(f"epoch {epoch}: {len(data['veh'])} route tasks -> {dst}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
