"""Quickstart of the Python API (docs/api.md): run a tiny scenario, read its tables, plot.

    python examples/quickstart.py [--workdir DIR]

Writes the built-in scenario's files into DIR (a 5 x 5 grid, 60 requests, 4 vehicles; the
python mover: 5-14 s wall measured on 2 busy cores, docs/api.md), runs it with
``sumo_ridepool.run``, prints the KPIs the CLI prints (JSON on stdout) and saves two figures next to the run. The test suite runs it
(tests/test_api.py) and checks that the CLI prints the same KPIs for the same scenario and seed.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import sumo_ridepool
from sumo_ridepool.builtin import write_builtin

#: The tiny scenario, as keyword overrides (section__key=value = --set section.key=value).
TINY = {"build__grid": 5, "build__n_requests": 60, "build__window_s": 900,
        "scenario__horizon_s": 900, "scenario__drain_s": 600, "fleet__size": 4,
        "scenario__mover": "python", "scenario__seed": 3}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workdir", type=Path, help="folder for the scenario and the run "
                   "(default: a temporary folder, removed at the end)")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="quickstart_") as tmp:
        work = args.workdir or Path(tmp)
        cfg = write_builtin(work / "scenario", dispatcher="greedy")

        result = sumo_ridepool.run(cfg, work / "run", overwrite=True, **TINY)
        print(result)  # one line: requests, served, rejected, mean wait

        req = result.requests  # pandas DataFrame, one row per request
        served = req[req["status"] == "served"]
        assert len(served) == result.summary["served"]
        ax = result.plot_wait()  # histogram of the waiting times (matplotlib axes)
        ax.figure.savefig(work / "run" / "wait.png")
        result.plot_requests().figure.savefig(work / "run" / "requests.png")

        again = sumo_ridepool.Result.load(work / "run")  # a finished run, read back
        assert again.kpis() == result.kpis()
        print(json.dumps(result.kpis(), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
