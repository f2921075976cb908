"""Record assignment ILPs of the built-in scenario into ``data/ilp_epochs.npz`` (for
``test_rtv_decompose.py``; not a test).

Runs the built-in scenario on a sparser city (``build.grid = 24``: 4.6 km across instead of
2.2 km, so the request-trip-vehicle graph splits into components; python mover) and saves
the columns (vehicle, trip, reduced cost) of the ILP of every ``--every``-th epoch.

Usage::

    python tests/dispatch/rtv/record_ilp_epochs.py [--every 6]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

import sumo_ridepool
from sumo_ridepool.dispatch.rtv import dispatcher as disp_mod


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--every", type=int, default=6)
    args = ap.parse_args()
    seen: list[tuple] = []
    orig = disp_mod.RTVDispatcher._solve

    def record(self, cols, x_keep, x_greedy, nv, nq):
        seen.append((cols, nv, nq))
        return orig(self, cols, x_keep, x_greedy, nv, nq)

    disp_mod.RTVDispatcher._solve = record
    with tempfile.TemporaryDirectory() as tmp:
        sumo_ridepool.run(None, Path(tmp) / "run", dispatcher__name="rtv",
                          scenario__mover="python", build__grid=24)
    out: dict[str, np.ndarray] = {}
    k = 0
    for i, (cols, nv, nq) in enumerate(seen):
        if i % args.every or not len(cols):
            continue
        out.update({f"veh{k}": cols.veh, f"ptr{k}": cols.ptr, f"req{k}": cols.req,
                    f"cost{k}": cols.cost, f"shape{k}": np.array([nv, nq])})
        k += 1
    out["n_epochs"] = np.array(k)
    dst = Path(__file__).with_name("data") / "ilp_epochs.npz"
    np.savez_compressed(dst, **out)
    print(f"{k} epochs -> {dst} ({dst.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
