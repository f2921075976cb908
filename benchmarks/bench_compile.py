"""First-run JIT compile time of the numba kernels (not a test).

Runs, in fresh subprocesses, one small RTV dispatch (tiny grid, ``tests/dispatch/rtv``
helpers) three times: with an empty numba cache (``NUMBA_CACHE_DIR`` = a new temporary
folder: every kernel is compiled), again with that cache filled (kernels loaded from the
cache, the normal case after the first run) and with ``NUMBA_DISABLE_JIT=1`` (the pure-Python
reference, no compilation). Each reports the seconds of the import and of the first and
second dispatch.

``--tiny`` (the test suite's size) dispatches a 3 x 3 grid with 2 vehicles and 3 requests and
leaves out the empty-cache run (a full compile takes ~20 s): ``compile_s`` is then ``null``.

Usage::

    python benchmarks/bench_compile.py [--json OUT.json]
    python benchmarks/bench_compile.py --tiny
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = r"""
import json, sys, time
t0 = time.perf_counter()
sys.path.insert(0, {helpers!r})
from rtv_helpers import context, grid, random_snapshot
from sumo_ridepool.dispatch.rtv import RTVDispatcher
t1 = time.perf_counter()
net = grid({n}, seed=3)
d = RTVDispatcher(context(net, max_trip_size=3))
snap = random_snapshot(net, {vehicles}, {requests}, seed=2)
t2 = time.perf_counter()
d.dispatch(snap)
t3 = time.perf_counter()
d.dispatch(snap)
t4 = time.perf_counter()
print(json.dumps({{"import_s": t1 - t0, "first_dispatch_s": t3 - t2,
                  "second_dispatch_s": t4 - t3}}))
"""


def run(env_extra: dict[str, str], *, tiny: bool = False) -> dict[str, float]:
    """Time the script in a subprocess with ``env_extra`` set (``tiny``: a 3 x 3 grid)."""
    size = {"n": 3, "vehicles": 2, "requests": 3} if tiny else {"n": 5, "vehicles": 4,
                                                                   "requests": 8}
    code = SCRIPT.format(helpers=str(ROOT / "tests" / "dispatch" / "rtv"), **size)
    env = dict(os.environ, **env_extra)
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       check=True, cwd=ROOT)
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path)
    ap.add_argument("--tiny", action="store_true",
                    help="3 x 3 grid, the installed numba cache only (no empty-cache run)")
    args = ap.parse_args(argv)
    if args.tiny:  # the kernels as installed: no compile from an empty cache
        cold = None
        warm = run({}, tiny=True)
    else:
        with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
            cold = run({"NUMBA_CACHE_DIR": cache})
            warm = run({"NUMBA_CACHE_DIR": cache})
    pure = run({"NUMBA_DISABLE_JIT": "1"}, tiny=args.tiny)
    out = {"cold_cache": cold, "warm_cache": warm, "pure_python": pure, "tiny": args.tiny,
           "compile_s": None if cold is None
           else cold["first_dispatch_s"] - warm["first_dispatch_s"]}
    for k, v in out.items():
        print(f"{k:12s} {v if isinstance(v, float) else json.dumps(v)}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
