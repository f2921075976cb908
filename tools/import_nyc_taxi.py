#!/usr/bin/env python3
"""Import an NYC TLC trip file into the project's request table.

Thin CLI over :func:`sumo_ridepool.cities.nyc_taxi.import_trips` (formats, filters and drop
reasons are documented there). Prints the counts and writes them to ``<out>.counts.json``.

Examples
--------
    python tools/import_nyc_taxi.py \\
        DATA/nyc-taxi-2013-01-samples/debs2015_sorted_data_2013-01-01_first10004.csv \\
        --net networks/generated/manhattan-week-h13.net.xml \\
        --start "2013-01-01 00:00:00" --end "2013-01-01 00:30:00" \\
        --out networks/generated/manhattan-2013-01-01.requests.parquet --completeness
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sumo_ridepool.datadirs import default_data_root


def main(argv: list[str] | None = None) -> int:
    """Parse arguments and import; returns the exit code."""
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("trip_file", type=Path, help="TLC trip CSV (.csv or .csv.gz)")
    p.add_argument("--net", type=Path, required=True, help="geo-referenced SUMO .net.xml")
    p.add_argument("--out", type=Path, required=True, help="output .csv or .parquet")
    p.add_argument("--start", required=True, help='window start, e.g. "2013-01-15 13:00:00"')
    p.add_argument("--end", required=True, help="window end (exclusive)")
    p.add_argument(
        "--polygon",
        type=Path,
        default=None,
        help="service area .kml/.geojson (default: the wallar Manhattan polygon "
        "nyc_poly.kml under the data root, if present)",
    )
    p.add_argument("--no-polygon", action="store_true", help="do not filter by polygon")
    p.add_argument("--snap-max-m", type=float, default=150.0)
    p.add_argument(
        "--completeness",
        action="store_true",
        help="for a DROP-OFF-sorted, truncated file: estimate how complete the "
        "pickups of windows of increasing length are",
    )
    a = p.parse_args(argv)

    from sumo_ridepool.cities.nyc_taxi import ImportWindow, TaxiImportOptions, import_trips

    polygon = None
    if not a.no_polygon:
        polygon = a.polygon or default_data_root() / "manhattan-network-wallar" / "nyc_poly.kml"
        if not polygon.is_file():
            print(
                f"error: polygon {polygon} not found (use --polygon or --no-polygon)",
                file=sys.stderr,
            )
            return 2
    try:
        res = import_trips(
            a.trip_file,
            a.net,
            a.out,
            window=ImportWindow(a.start, a.end),
            options=TaxiImportOptions(polygon=polygon, snap_max_m=a.snap_max_m),
        )
    except (FileNotFoundError, ValueError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {res.out_file} and {res.counts_file}")
    if a.completeness:
        _completeness(a.trip_file, a.start, polygon)
    return 0


def _completeness(trip_file: Path, start: str, polygon: Path | None) -> None:
    import numpy as np
    import pandas as pd

    from sumo_ridepool.cities.nyc_taxi import detect_format, parse_times, pickup_completeness
    from sumo_ridepool.cities.polygon import contains, read_polygons

    fmt = detect_format(trip_file)
    df = pd.read_csv(
        trip_file,
        header=None,
        skiprows=1 if fmt.header else 0,
        dtype=str,
        usecols=sorted(fmt.columns.values()),
        keep_default_na=False,
    )
    c = {f: df[i] for f, i in fmt.columns.items()}
    pu, do = parse_times(c["pickup"]), parse_times(c["dropoff"])
    ok = pu.notna() & do.notna()
    if polygon is not None:
        num = {
            f: pd.to_numeric(c[f], errors="coerce") for f in ("o_lon", "o_lat", "d_lon", "d_lat")
        }
        polys = read_polygons(polygon)
        ok &= contains(polys, num["o_lon"], num["o_lat"]) & contains(
            polys, num["d_lon"], num["d_lat"]
        )
    t0 = pd.Timestamp(start)
    cut = (do[ok].max().floor("min") - t0).total_seconds()  # the last minute is cut mid-way
    ps = (pu[ok] - t0).dt.total_seconds().to_numpy()
    dur = (do[ok] - pu[ok]).dt.total_seconds().to_numpy()
    print(
        f"drop-off cut at {t0 + pd.Timedelta(seconds=cut)} (last minute excluded); trip duration "
        f"p50/p99/max {np.percentile(dur[ps < 600], [50, 99, 100]).round().tolist()} s"
    )
    hs = [600, 900, 1020, 1200, 1500, 1800, 2100, 2400, 3000, 3600]
    print(
        pickup_completeness(ps, dur, cut, [h for h in hs if h < cut])
        .round(4)
        .to_string(index=False)
    )


if __name__ == "__main__":
    sys.exit(main())
