#!/usr/bin/env python3
"""Download the public data the real-city scenarios use (needs internet).

Data sets (folder names as in ``shared/data``; each file is saved byte-for-byte)
-------------------------------------------------------------------------------
``manhattan-network-wallar``
    The paper's Manhattan graph (4,091 nodes, 9,452 edges, hourly travel times) from
    github.com/wallarelvo/nyc-taxi-analysis at commit 6d166f2b (``data/nyc-graph/*.csv``,
    ``data/nyc_poly.kml``, ``data/stations*.csv``).
``nyc-taxi-2013-01-samples``
    The 10,004-line DEBS 2015 file of 2013-01-01 (github.com/mangalaman93/debs2015, commit
    0cf99de2, ``out/sorted_data.csv``) and the first 999 rows of the FOIL ``trip_data_1.csv``
    (github.com/samzrat/debs2015, commit ea9c28c2, ``src/main/resources/1.csv``).
``nyc-tlc``  (``--tlc YYYY-MM``, repeatable)
    A month of NYC TLC yellow-taxi trips as CSV from the historical TLC bucket
    (``https://s3.amazonaws.com/nyc-tlc/trip+data/yellow_tripdata_YYYY-MM.csv``; 1-2.5 GB a
    month). The TLC now publishes Parquet files that carry taxi-zone ids instead of
    coordinates for most years; those cannot be snapped and are not fetched. The complete 2013
    FOIL release (``trip_data_*.csv``) is also archived at the Illinois Data Bank (Donovan &
    Work, "New York City Taxi Trip Data (2010-2013)", doi:10.13012/J8PN93H8).

Examples
--------
    python tools/download_data.py --dest ../shared/data
    python tools/download_data.py --dest ~/data --only nyc-taxi-2013-01-samples --tlc 2013-01

Without internet every download fails at once and the tool exits with status 1 and a message.
``--mirror URL`` replaces the ``https://host`` part of every URL (for a local mirror).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

RAW = "https://raw.githubusercontent.com"
WALLAR = f"{RAW}/wallarelvo/nyc-taxi-analysis/6d166f2b6cc22a8ded20ab0930db4ee9c2f54db7"
DEBS = f"{RAW}/mangalaman93/debs2015/0cf99de2ef6a1fa58269a51daff81acf7c376ac8"
SAMZRAT = f"{RAW}/samzrat/debs2015/ea9c28c2eaf9a567d3d54b5d9e4dab0dbff274f3"
TLC = "https://s3.amazonaws.com/nyc-tlc/trip+data/yellow_tripdata_{month}.csv"


def datasets() -> dict[str, list[tuple[str, str]]]:
    """Folder -> list of (URL, file name)."""
    return {
        "manhattan-network-wallar": [
            (f"{WALLAR}/data/nyc-graph/points.csv", "points.csv"),
            (f"{WALLAR}/data/nyc-graph/edges.csv", "edges.csv"),
            (f"{WALLAR}/data/nyc-graph/week.csv", "week.csv"),
            (f"{WALLAR}/data/nyc-graph/sat.csv", "sat.csv"),
            (f"{WALLAR}/data/nyc-graph/sun.csv", "sun.csv"),
            (f"{WALLAR}/data/nyc_poly.kml", "nyc_poly.kml"),
            (f"{WALLAR}/data/stations.csv", "stations.csv"),
            (f"{WALLAR}/data/stations_mod.csv", "stations_mod.csv"),
        ],
        "nyc-taxi-2013-01-samples": [
            (f"{DEBS}/out/sorted_data.csv", "debs2015_sorted_data_2013-01-01_first10004.csv"),
            (f"{SAMZRAT}/src/main/resources/1.csv", "trip_data_1_head999_samzrat_1.csv"),
        ],
    }


def with_mirror(url: str, mirror: str | None) -> str:
    """Replace ``scheme://host`` of ``url`` with ``mirror`` (if given)."""
    if not mirror:
        return url
    rest = url.split("://", 1)[1].split("/", 1)[1]
    return mirror.rstrip("/") + "/" + rest


def fetch(url: str, dest: Path, *, timeout: float) -> int:
    """Download ``url`` to ``dest`` (atomically); return the number of bytes.

    Raises
    ------
    OSError
        On any network or file error (``urllib.error.URLError`` is a subclass).
    """
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(f".{dest.name}.{os.getpid()}.part")
    req = urllib.request.Request(url, headers={"User-Agent": "sumo_ridepool-download"})
    try:
        with urllib.request.urlopen(req, timeout=timeout) as resp, open(tmp, "wb") as fh:
            shutil.copyfileobj(resp, fh, length=1 << 20)
        os.replace(tmp, dest)
    finally:
        if tmp.exists():
            tmp.unlink()
    return dest.stat().st_size


def main(argv: list[str] | None = None) -> int:
    """Parse arguments and download; returns the exit code (1 on any failed download)."""
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--dest", type=Path, required=True, help="data root to fill (e.g. ../shared/data)"
    )
    p.add_argument(
        "--only",
        action="append",
        choices=sorted(datasets()),
        default=None,
        help="download only this data set (repeatable)",
    )
    p.add_argument(
        "--tlc",
        action="append",
        default=[],
        metavar="YYYY-MM",
        help="also download this month of TLC yellow-taxi CSV (large)",
    )
    p.add_argument("--force", action="store_true", help="download files that already exist")
    p.add_argument("--timeout", type=float, default=30.0, help="seconds per connection attempt")
    p.add_argument("--mirror", default=None, help="replace https://host of every URL with this")
    a = p.parse_args(argv)

    jobs: list[tuple[str, Path]] = []
    for folder, files in datasets().items():
        if a.only and folder not in a.only:
            continue
        jobs += [(with_mirror(url, a.mirror), a.dest / folder / name) for url, name in files]
    for month in a.tlc:
        if len(month) != 7 or month[4] != "-" or not (month[:4] + month[5:]).isdigit():
            print(f"error: --tlc {month!r}: expected YYYY-MM, e.g. 2013-01", file=sys.stderr)
            return 2
        jobs.append(
            (
                with_mirror(TLC.format(month=month), a.mirror),
                a.dest / "nyc-tlc" / f"yellow_tripdata_{month}.csv",
            )
        )
    failed = 0
    for url, dest in jobs:
        if dest.is_file() and not a.force:
            print(f"skip {dest} (exists)")
            continue
        t0 = time.perf_counter()
        print(f"get  {url}", flush=True)
        try:
            size = fetch(url, dest, timeout=a.timeout)
        except (OSError, ValueError) as exc:
            failed += 1
            reason = getattr(exc, "reason", exc)
            print(f"error: cannot download {url}: {reason}", file=sys.stderr)
            if (
                failed == 1
                and isinstance(exc, urllib.error.URLError)
                and not isinstance(exc, urllib.error.HTTPError)
            ):
                print(
                    "error: no internet connection (or the host is unreachable); copy the "
                    "data folders from a machine that has them, or use --mirror",
                    file=sys.stderr,
                )
                return 1
            continue
        print(f"     -> {dest} ({size / 1e6:.1f} MB, {time.perf_counter() - t0:.1f} s)")
    if failed:
        print(f"error: {failed} of {len(jobs)} downloads failed", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
