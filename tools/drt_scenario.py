#!/usr/bin/env python3
"""Write a project scenario as a plain SUMO DRT scenario (persons with taxi rides + taxis).

Thin CLI over :func:`sumo_ridepool.drt_export.export_scenario`: the scenario's requests (its
request table, built by its recipe if needed) become ``<person>`` elements with a
``<ride lines="taxi"/>``, its fleet (placed as a run with ``scenario.seed`` places it)
``<vehicle>`` taxis with the taxi device; the ``.sumocfg`` keeps the source's net and
background traffic. The shipped examples were made with it (docs/drt.md):

Examples
--------
    python tools/drt_scenario.py scenarios/default.sumocfg scenarios/default-drt
    python tools/drt_scenario.py scenarios/bologna-acosta.sumocfg scenarios/bologna-acosta-drt
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sumo_ridepool.config import load_scenario
from sumo_ridepool.drt_export import export_scenario


def main(argv: list[str] | None = None) -> int:
    """Parse arguments, export the scenario; return the exit code."""
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("sumocfg", type=Path, help="the project scenario (.sumocfg with a sidecar)")
    p.add_argument("out", type=Path, help="output stem: writes OUT.sumocfg, OUT.rou.xml, OUT.toml")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a setting of the source scenario (e.g. fleet.size=20)")
    a = p.parse_args(argv)
    try:
        scn = load_scenario(a.sumocfg, a.set)
        info = export_scenario(scn, a.out, progress=True)
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(info, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
