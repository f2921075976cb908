"""Seconds per traffic-aware matrix update (``sumo_ridepool.traffic.reweight``) on a net.

    python benchmarks/bench_traffic_update.py scenarios/manhattan.sumocfg \
        scenarios/bologna-acosta.sumocfg

Builds the scenario if needed, loads its network, then re-weights it ``--repeat`` times with
edge times scaled by seeded random factors in [1, 2) (as measured congestion would) and prints
the median and maximum seconds per update. Timings on a shared machine are upper bounds.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenarios", nargs="+", type=Path)
    p.add_argument("--repeat", type=int, default=5)
    a = p.parse_args(argv)
    from sumo_ridepool.compose import prepare
    from sumo_ridepool.config import load_scenario
    from sumo_ridepool.network import load_network
    from sumo_ridepool.traffic import reweight

    for cfg in a.scenarios:
        scn = load_scenario(cfg)
        prepare(scn, progress=False)
        net = load_network(scn.net_file, vclass=scn.settings["network"]["vclass"],
                           turn_aware=scn.settings["network"]["turn_aware"])
        static = np.array(net.edge_time, dtype=np.float64)
        rng = np.random.default_rng(1)
        secs = []
        for _ in range(a.repeat):
            t = static * rng.uniform(1.0, 2.0, size=len(static))
            secs.append(reweight(net, t))
        print(
            f"{scn.name}: {net.n_nodes} nodes, {net.n_edges} edges: median "
            f"{statistics.median(secs):.3f} s, max {max(secs):.3f} s per update "
            f"({a.repeat} updates)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
