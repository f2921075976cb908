#!/usr/bin/env python3
"""Convert the wallar Manhattan graph into a SUMO net (CLI over sumo_ridepool.cities.manhattan).

Examples
--------
    python tools/manhattan_net.py                       # week, hour 13 -> networks/generated/
    python tools/manhattan_net.py --day sun --hour 3 --check 50
    python tools/manhattan_net.py --internal-links --junction-type priority --force
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sumo_ridepool.cities.manhattan import (
    DATA_FOLDER,
    DAYS,
    JUNCTION_TYPES,
    build_manhattan_net,
    read_wallar_graph,
)
from sumo_ridepool.datadirs import default_data_root, repo_root


def main(argv: list[str] | None = None) -> int:
    """Parse arguments, build (and optionally check) the net; return the exit code."""
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--data-dir",
        type=Path,
        default=None,
        help=f"the {DATA_FOLDER} folder (default: <data root>/{DATA_FOLDER}; data root = "
        "$SUMO_RIDEPOOL_DATA or ../shared/data)",
    )
    p.add_argument("--out-dir", type=Path, default=repo_root() / "networks" / "generated")
    p.add_argument("--day", choices=DAYS, default="week")
    p.add_argument("--hour", type=int, default=13)
    p.add_argument("--internal-links", action="store_true", help="build internal junction lanes")
    p.add_argument("--junction-type", choices=JUNCTION_TYPES, default="priority")
    p.add_argument("--max-speed", type=float, default=25.0, help="speed cap in m/s (default 25)")
    p.add_argument("--lanes", type=int, default=1)
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    p.add_argument(
        "--check",
        type=int,
        default=0,
        metavar="N",
        help="drive N random routes with libsumo and compare with the data's times",
    )
    p.add_argument(
        "--sigma",
        type=float,
        default=0.0,
        help="Krauss imperfection of the check's probe vehicles (SUMO default 0.5)",
    )
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args(argv)
    data_dir = a.data_dir or default_data_root() / DATA_FOLDER
    if not data_dir.is_dir():
        print(
            f"error: data folder not found: {data_dir} (see tools/download_data.py)",
            file=sys.stderr,
        )
        return 2
    net = build_manhattan_net(
        data_dir,
        a.out_dir,
        a.day,
        a.hour,
        internal_links=a.internal_links,
        junction_type=a.junction_type,
        max_speed_ms=a.max_speed,
        lanes=a.lanes,
        force=a.force,
    )
    if a.check > 0:
        from sumo_ridepool.cities.drive_check import measure_driven_times, summarize

        g = read_wallar_graph(data_dir, a.day, a.hour)
        ref = dict(zip(g.edge_id.astype(str).tolist(), g.travel_time.tolist(), strict=True))
        df = measure_driven_times(net, ref, n_pairs=a.check, seed=a.seed, sigma=a.sigma)
        out = net.with_name(net.name.replace(".net.xml", f".check-sigma{a.sigma:g}.csv"))
        df.to_csv(out, index=False)
        print(json.dumps({"check": str(out), "sigma": a.sigma, **summarize(df)}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
