"""A sweep from a plain script: no ``if __name__ == "__main__":`` guard needed (docs/api.md).

    python examples/sweep_script.py [WORKDIR]

Writes the built-in scenario into WORKDIR (default: a new temporary folder), shrinks it to a
5 x 5 grid with 60 requests and the python mover, and runs two fleet sizes with
``sumo_ridepool.sweep``: every run is a ``python -m sumo_ridepool`` subprocess started by a
worker thread, so nothing re-imports this script. Prints the sweep table; the test suite runs
it (tests/batch/test_sweep_script.py).
"""

import sys
import tempfile
from pathlib import Path

import sumo_ridepool
from sumo_ridepool.builtin import write_builtin

work = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="sweep_"))
cfg = write_builtin(work / "scenario", dispatcher="greedy")
table = sumo_ridepool.sweep(
    cfg, work / "sweep", grid={"fleet.size": [2, 4]}, workers=2,
    build__grid=5, build__n_requests=60, scenario__horizon_s=900, scenario__drain_s=600,
    scenario__mover="python",
)
print(table[["run_id", "status", "fleet.size", "served", "rejected"]].to_string(index=False))
