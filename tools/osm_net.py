#!/usr/bin/env python3
"""Build a ridepooling SUMO net (passenger roads, largest SCC) from an OSM file.

Thin CLI over :func:`sumo_ridepool.cities.osm.build_osm_net`; the netconvert options and their
reasons are documented there.

Examples
--------
    python tools/osm_net.py city.osm networks/generated/city.net.xml
    python tools/osm_net.py city.osm.pbf networks/generated/city.net.xml --no-tls -- --lefthand
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sumo_ridepool.cities.osm import build_osm_net


def main(argv: list[str] | None = None) -> int:
    """Parse arguments and build the net; return the exit code."""
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("osm_file", type=Path, help=".osm, .osm.gz or .osm.pbf (pbf needs osmium)")
    p.add_argument("out_file", type=Path, help="the .net.xml to write")
    p.add_argument("--internal-links", action="store_true", help="build internal junction lanes")
    p.add_argument("--no-tls", action="store_true", help="build no traffic lights")
    p.add_argument(
        "--keep-all",
        action="store_true",
        help="do not reduce to the largest strongly connected component",
    )
    p.add_argument("extra", nargs="*", help="more netconvert options (after --)")
    a = p.parse_args(argv)
    try:
        build_osm_net(
            a.osm_file,
            a.out_file,
            internal_links=a.internal_links,
            tls=not a.no_tls,
            keep_scc=not a.keep_all,
            extra_args=a.extra,
        )
    except (FileNotFoundError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
