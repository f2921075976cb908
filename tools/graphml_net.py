#!/usr/bin/env python3
"""Build a ridepooling SUMO net (drivable roads, OSM speeds/lengths, largest SCC) from GraphML.

Thin CLI over :func:`sumo_ridepool.cities.graphml.build_graphml_net`; the conversion and its
reasons are documented there and in docs/scenarios.md.

Examples
--------
    python tools/graphml_net.py city.graphml networks/generated/city.net.xml
    python tools/graphml_net.py city.graphml networks/generated/city.net.xml --traffic-lights \
        --speed residential=40 --speed primary=60
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sumo_ridepool.cities.graphml import DRIVABLE, build_graphml_net


def main(argv: list[str] | None = None) -> int:
    """Parse arguments and build the net; return the exit code."""
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("graphml_file", type=Path, help="OSMnx GraphML (unprojected, lon/lat)")
    p.add_argument("out_file", type=Path, help="the .net.xml to write")
    p.add_argument("--internal-links", action="store_true", help="build internal junction lanes")
    p.add_argument(
        "--traffic-lights",
        action="store_true",
        help="make highway=traffic_signals nodes traffic lights",
    )
    p.add_argument(
        "--speed",
        action="append",
        default=[],
        metavar="CLASS=KMH",
        help="speed of a highway class without maxspeed (repeatable)",
    )
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    a = p.parse_args(argv)
    speeds = {}
    for item in a.speed:
        cls, _, kmh = item.partition("=")
        try:
            speeds[cls] = float(kmh)
        except ValueError:
            kmh = None
        if cls not in DRIVABLE or kmh is None or speeds[cls] <= 0:
            print(
                f"error: --speed {item!r}: expected CLASS=KMH with CLASS one of "
                f"{', '.join(sorted(DRIVABLE))}",
                file=sys.stderr,
            )
            return 2
    try:
        build_graphml_net(
            a.graphml_file,
            a.out_file,
            internal_links=a.internal_links,
            traffic_lights=a.traffic_lights,
            speeds_kmh=speeds,
            force=a.force,
        )
    except (FileNotFoundError, ValueError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
