"""NYC TLC taxi trip files -> the project's request table (see :mod:`sumo_ridepool.requests`).

Supported formats (detected from the first line; column names are matched after stripping
spaces and lower-casing, so the 2013 FOIL files' leading spaces do not matter)
---------------------------------------------------------------------------------------------
``foil2013``
    2013 FOIL ``trip_data_*.csv`` (header ``medallion, hack_license, vendor_id, rate_code,
    store_and_fwd_flag, pickup_datetime, dropoff_datetime, passenger_count, ...,
    pickup_longitude, pickup_latitude, dropoff_longitude, dropoff_latitude``), also the
    TLC's own 2010-2014 yellow files, which use the same names.
``debs2015``
    The header-less ACM DEBS 2015 Grand Challenge file (2013 trip+fare data sorted by drop-off
    time; 17 columns ``medallion, hack_license, pickup_datetime, dropoff_datetime,
    trip_time_in_secs, trip_distance, pickup_longitude, pickup_latitude, dropoff_longitude,
    dropoff_latitude, payment_type, fare_amount, surcharge, mta_tax, tip_amount,
    tolls_amount, total_amount``). It has no passenger count: every request gets 1.
``yellow2009``
    2009 yellow files: ``Trip_Pickup_DateTime, Trip_Dropoff_DateTime, Passenger_Count,
    Start_Lon, Start_Lat, End_Lon, End_Lat``.
``yellow2015``
    2015 - June 2016 yellow files: ``tpep_pickup_datetime, tpep_dropoff_datetime,
    passenger_count, pickup_longitude, pickup_latitude, dropoff_longitude, dropoff_latitude``.
``green``
    2013 - June 2016 green files: ``lpep_pickup_datetime, Lpep_dropoff_datetime,
    Passenger_count, Pickup_longitude, Pickup_latitude, Dropoff_longitude, Dropoff_latitude``.

Not supported: files from July 2016 on (and all Parquet trip files) carry only taxi-zone ids
(``PULocationID``/``DOLocationID``), no coordinates; they are refused with a clear error.
Times are read as ``YYYY-MM-DD HH:MM:SS`` (also ``M/D/YYYY H:MM[:SS]``, as in spreadsheet-saved
copies). Plain or gzip-compressed CSV (``.csv.gz``).

Filtering
---------
Each input row is counted once, at the first check it fails, in this order:

==================  =====================================================================
``unparseable``     pickup time or a coordinate cannot be parsed, or the line is malformed
``bad_time``        drop-off time missing/unparseable or before the pickup
``outside_window``  pickup not in ``[window_start, window_end)``
``zero_coordinates`` a coordinate is 0 (the TLC's "no GPS fix")
``outside_polygon`` pickup or drop-off outside the service polygon
``too_far_to_snap`` pickup or drop-off farther than ``snap_max_m`` from every usable edge
``same_edge``       pickup and drop-off snap to the same edge
==================  =====================================================================

``rows_in == written + sum(dropped.values())`` always holds (checked before writing). The
counts, with the snapping distances and passenger-count fixes, go to ``<out>.counts.json``
(e.g. ``x.requests.parquet`` -> ``x.requests.counts.json``).

Output columns: ``id`` (0-based data-row number in the file), ``time_s`` (seconds from
``window_start``), ``origin_edge``, ``destination_edge``, ``origin_lon``, ``origin_lat``,
``destination_lon``, ``destination_lat``, ``passengers`` (from the data, clipped to >= 1;
missing -> 1), sorted by ``time_s`` then ``id``.
"""

from __future__ import annotations

import gzip
import importlib.util
import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pandas as pd

from ..errors import ToolError
from ..network import RoadNetwork, load_network
from ..requests import snap_points, write_request_table
from .common import hash_inputs, say, write_json
from .polygon import contains, read_polygons

log = logging.getLogger(__name__)

DROP_REASONS = (
    "unparseable",
    "bad_time",
    "outside_window",
    "zero_coordinates",
    "outside_polygon",
    "too_far_to_snap",
    "same_edge",
)

OUTPUT_COLUMNS = (
    "id",
    "time_s",
    "origin_edge",
    "destination_edge",
    "origin_lon",
    "origin_lat",
    "destination_lon",
    "destination_lat",
    "passengers",
)

#: Column names of the header-less DEBS 2015 file.
DEBS_COLUMNS = (
    "medallion",
    "hack_license",
    "pickup_datetime",
    "dropoff_datetime",
    "trip_time_in_secs",
    "trip_distance",
    "pickup_longitude",
    "pickup_latitude",
    "dropoff_longitude",
    "dropoff_latitude",
    "payment_type",
    "fare_amount",
    "surcharge",
    "mta_tax",
    "tip_amount",
    "tolls_amount",
    "total_amount",
)

#: Field -> accepted (stripped, lower-case) column names (read-only).
ALIASES: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "pickup": (
            "pickup_datetime",
            "tpep_pickup_datetime",
            "lpep_pickup_datetime",
            "trip_pickup_datetime",
        ),
        "dropoff": (
            "dropoff_datetime",
            "tpep_dropoff_datetime",
            "lpep_dropoff_datetime",
            "trip_dropoff_datetime",
        ),
        "passengers": ("passenger_count",),
        "o_lon": ("pickup_longitude", "start_lon"),
        "o_lat": ("pickup_latitude", "start_lat"),
        "d_lon": ("dropoff_longitude", "end_lon"),
        "d_lat": ("dropoff_latitude", "end_lat"),
    }
)

TIME_FORMATS = ("%Y-%m-%d %H:%M:%S", "%m/%d/%Y %H:%M", "%m/%d/%Y %H:%M:%S", "%Y-%m-%d %H:%M")


@dataclass(frozen=True)
class TaxiFormat:
    """A detected trip-file layout.

    Attributes
    ----------
    name
        ``foil2013``, ``debs2015``, ``yellow2009``, ``yellow2015`` or ``green``.
    header
        Whether the first line is a header.
    columns
        Field (``pickup``, ``dropoff``, ``passengers``, ``o_lon`` ...) -> 0-based column index;
        ``passengers`` may be absent.
    n_columns
        Number of columns of the header (or of the first line).
    """

    name: str
    header: bool
    columns: dict[str, int]
    n_columns: int


@dataclass
class ImportResult:
    """Outcome of :func:`import_trips`.

    Attributes
    ----------
    table
        The written request table.
    counts
        The counts report (also in ``counts_file``).
    out_file, counts_file
        Paths written.
    """

    table: pd.DataFrame
    counts: dict[str, Any]
    out_file: Path
    counts_file: Path


def _open_text(path: Path):
    if path.suffix == ".gz":
        return gzip.open(path, "rt", encoding="utf-8", errors="replace", newline="")
    return open(path, encoding="utf-8", errors="replace", newline="")


def _split_csv_line(line: str) -> list[str]:
    import csv

    return next(csv.reader([line]))


def detect_format(path: str | Path) -> TaxiFormat:
    """Detect the layout of a trip file from its first line.

    Raises
    ------
    FileNotFoundError
        If the file is missing.
    ValueError
        If the file is empty, has taxi-zone ids instead of coordinates, or is not recognised.
    """
    path = Path(path)
    if not path.is_file():
        msg = f"trip file not found: {path}"
        raise FileNotFoundError(msg)
    with _open_text(path) as fh:
        first = fh.readline().strip("\r\n")
    if not first.strip():
        msg = f"{path}: empty file (no header or data line)"
        raise ValueError(msg)
    fields = _split_csv_line(first)
    names = [f.strip().lower() for f in fields]
    if "pulocationid" in names or "dolocationid" in names:
        msg = (
            f"{path}: this TLC file has taxi-zone ids (PULocationID/DOLocationID) and no "
            "coordinates (format of July 2016 onwards); it cannot be snapped to a road network"
        )
        raise ValueError(msg)
    cols: dict[str, int] = {}
    for field_name, aliases in ALIASES.items():
        for i, n in enumerate(names):
            if n in aliases:
                cols[field_name] = i
                break
    if cols:
        missing = [f for f in ALIASES if f != "passengers" and f not in cols]
        if missing:
            msg = (
                f"{path}: header lacks column(s) for {', '.join(missing)}; header: {first[:200]!r}"
            )
            raise ValueError(msg)
        if "tpep_pickup_datetime" in names:
            name = "yellow2015"
        elif "lpep_pickup_datetime" in names:
            name = "green"
        elif "trip_pickup_datetime" in names:
            name = "yellow2009"
        else:
            name = "foil2013"
        return TaxiFormat(name, True, cols, len(fields))
    if len(fields) == len(DEBS_COLUMNS):
        t = pd.to_datetime(
            pd.Series([fields[2].strip(), fields[3].strip()]),
            format="%Y-%m-%d %H:%M:%S",
            errors="coerce",
        )
        if t.notna().all():
            cols = {f: DEBS_COLUMNS.index(a[0]) for f, a in ALIASES.items() if a[0] in DEBS_COLUMNS}
            return TaxiFormat("debs2015", False, cols, len(fields))
    msg = (
        f"{path}: unrecognised trip file (no known header and not the 17-column DEBS 2015 "
        f"layout); first line: {first[:200]!r}"
    )
    raise ValueError(msg)


def count_data_lines(path: str | Path, header: bool) -> int:
    """Number of non-blank lines of a (possibly gzipped) file, minus the header line."""
    path = Path(path)
    opener = gzip.open if path.suffix == ".gz" else open
    n = 0
    with opener(path, "rb") as fh:
        for line in fh:
            if line.strip():
                n += 1
    return max(n - (1 if header else 0), 0)


def parse_times(s: pd.Series) -> pd.Series:
    """Parse trip time stamps (:data:`TIME_FORMATS`); unparseable -> ``NaT``."""
    s = s.astype(str).str.strip()
    out = pd.to_datetime(s, format=TIME_FORMATS[0], errors="coerce")
    for fmt in TIME_FORMATS[1:]:
        todo = out.isna() & (s != "")
        if not todo.any():
            break
        out[todo] = pd.to_datetime(s[todo], format=fmt, errors="coerce")
    return out


def _num(s: pd.Series) -> np.ndarray:
    return pd.to_numeric(s.astype(str).str.strip(), errors="coerce").to_numpy(dtype=float)


def check_geo_support(net: RoadNetwork, *, progress: bool = True) -> None:
    """Fail early (clear message) if lon/lat cannot be snapped to ``net``.

    Raises
    ------
    RuntimeError
        If ``pyproj`` (needed by sumolib's geo projection) is not installed.
    ValueError
        If the net has no geo projection.
    """
    if importlib.util.find_spec("pyproj") is None:
        msg = (
            "lon/lat snapping needs the Python package pyproj (sumolib's geo projection); "
            "install it with `pip install pyproj`"
        )
        raise ToolError(msg)
    if not net.sumo_net().hasGeoProj():
        msg = f"{net.net_file}: the net has no geo projection, so lon/lat cannot be snapped"
        raise ValueError(msg)
    if importlib.util.find_spec("rtree") is None:
        say(
            progress,
            "[taxi] warning: the Python package rtree is missing; sumolib snaps by "
            "brute force (every point against every edge, very slow); `pip install rtree`",
        )


def _dropper(reason: np.ndarray):
    """``drop(mask, why)``: mark the rows of ``mask`` not yet dropped with reason ``why``."""

    def drop(mask: np.ndarray, why: str) -> None:
        reason[mask & (reason == "")] = why

    return drop


@dataclass(frozen=True)
class ImportWindow:
    """The pickup window of an import: ``[start, end)``, local time stamps as in the data.

    Attributes
    ----------
    start, end
        Window bounds (anything :class:`pandas.Timestamp` parses; stored as ``Timestamp``);
        the imported ``time_s`` is measured from ``start``.

    Raises
    ------
    ValueError
        If a bound is not a time stamp or ``start`` is not before ``end``.
    """

    start: pd.Timestamp
    end: pd.Timestamp

    def __post_init__(self) -> None:
        w0, w1 = pd.Timestamp(self.start), pd.Timestamp(self.end)
        if pd.isna(w0) or pd.isna(w1) or not w0 < w1:
            msg = f"window_start {w0} must be before window_end {w1}"
            raise ValueError(msg)
        object.__setattr__(self, "start", w0)
        object.__setattr__(self, "end", w1)

    @classmethod
    def of_length(cls, start: str | pd.Timestamp, seconds: float) -> ImportWindow:
        """``[start, start + seconds)``."""
        w0 = pd.Timestamp(start)
        return cls(w0, w0 + pd.Timedelta(seconds=float(seconds)))


@dataclass(frozen=True)
class TaxiImportOptions:
    """Filters and limits of an import (:func:`import_trips`).

    Attributes
    ----------
    polygon
        Service area (``.kml`` or ``.geojson``); both trip ends must lie inside. ``None``: no
        polygon filter.
    snap_max_m
        Maximum distance from a trip end to its edge (m, > 0).
    chunksize
        Rows read at a time (memory bound for multi-GB files; >= 1).
    allow_empty
        Write an empty table when no trip is kept (a warning is logged either way); by default
        that is an error naming the window, since a run on it would simulate nothing.

    Raises
    ------
    ValueError
        If ``snap_max_m`` is not a positive number or ``chunksize < 1``.
    """

    polygon: str | Path | None = None
    snap_max_m: float = 150.0
    chunksize: int = 500_000
    allow_empty: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.snap_max_m) and self.snap_max_m > 0):
            msg = f"snap_max_m must be a positive number, got {self.snap_max_m!r}"
            raise ValueError(msg)
        if self.chunksize < 1:
            msg = f"chunksize must be >= 1, got {self.chunksize!r}"
            raise ValueError(msg)


def _screen_chunk(c: dict[str, pd.Series], n: int, polys: Any,
                  window: ImportWindow) -> tuple[pd.Series, dict[str, np.ndarray], np.ndarray]:
    """Pickup/drop-off times, coordinates and the drop reason of each row of one chunk
    (``""`` = kept), in the order of :data:`DROP_REASONS`'s checks."""
    w0, w1 = window.start, window.end
    pu = parse_times(c["pickup"])
    do = parse_times(c["dropoff"])
    coords = {f: _num(c[f]) for f in ("o_lon", "o_lat", "d_lon", "d_lat")}
    reason = np.full(n, "", dtype=object)
    drop = _dropper(reason)

    bad_coord = np.zeros(n, dtype=bool)
    for v in coords.values():
        bad_coord |= ~np.isfinite(v)
    drop(pu.isna().to_numpy() | bad_coord, "unparseable")
    drop((do.isna() | (do < pu)).to_numpy(), "bad_time")
    drop(((pu < w0) | (pu >= w1)).to_numpy(), "outside_window")
    zero = np.zeros(n, dtype=bool)
    for v in coords.values():
        zero |= v == 0
    drop(zero, "zero_coordinates")
    if polys is not None:
        todo = reason == ""
        inside = np.zeros(n, dtype=bool)
        if todo.any():
            idx = np.flatnonzero(todo)
            inside[idx] = contains(
                polys, coords["o_lon"][idx], coords["o_lat"][idx]
            ) & contains(polys, coords["d_lon"][idx], coords["d_lat"][idx])
        drop(~inside, "outside_polygon")
    return pu, coords, reason


def import_trips(
    trip_file: str | Path,
    net: RoadNetwork | str | Path,
    out_file: str | Path,
    *,
    window: ImportWindow,
    options: TaxiImportOptions | None = None,
    progress: bool = True,
    extra_counts: dict[str, Any] | None = None,
) -> ImportResult:
    """Import one TLC trip file into a request table.

    Parameters
    ----------
    trip_file
        CSV (or ``.csv.gz``) in one of the supported formats (module docstring).
    net
        The geo-referenced network (or its ``.net.xml``) to snap to.
    out_file
        ``.csv`` or ``.parquet`` to write; the counts go to ``<stem>.counts.json`` beside it.
    window
        Keep pickups in ``[window.start, window.end)``; ``time_s`` is measured from
        ``window.start`` (:class:`ImportWindow`).
    options
        Polygon, snapping distance, chunk size and whether an empty result is allowed
        (:class:`TaxiImportOptions`; default ``TaxiImportOptions()``: no polygon, 150 m).
    progress
        Print what is done and the counts.
    extra_counts
        More entries for the counts JSON (e.g. a cache key).

    Returns
    -------
    ImportResult

    Raises
    ------
    FileNotFoundError, ValueError
        Missing/unrecognised input, a bad output suffix, a net without geo projection, or no
        trip kept in the window (unless ``options.allow_empty``).
    RuntimeError
        If pyproj is not installed (see :func:`check_geo_support`).
    """
    t_start = time.perf_counter()
    opts = options if options is not None else TaxiImportOptions()
    polygon, snap_max_m, allow_empty = opts.polygon, opts.snap_max_m, opts.allow_empty
    trip_file = Path(trip_file)
    out_file = Path(out_file)
    if out_file.suffix.lower() not in (".csv", ".parquet"):
        msg = f"{out_file}: output must end in .csv or .parquet"
        raise ValueError(msg)
    w0, w1 = window.start, window.end
    fmt = detect_format(trip_file)
    if isinstance(net, (str, Path)):
        net = load_network(net)
    check_geo_support(net, progress=progress)
    polys = read_polygons(polygon) if polygon is not None else None
    say(progress, f"[taxi] {trip_file.name}: format {fmt.name}, counting lines")
    rows_in = count_data_lines(trip_file, fmt.header)

    dropped = dict.fromkeys(DROP_REASONS, 0)
    kept: list[pd.DataFrame] = []
    rows_read = 0
    pax_defaulted = 0
    pax_clipped = 0
    use = sorted(set(fmt.columns.values()))
    reader = pd.read_csv(
        trip_file,
        header=None,
        skiprows=1 if fmt.header else 0,
        usecols=use,
        dtype=str,
        keep_default_na=False,
        chunksize=opts.chunksize,
        on_bad_lines="skip",
        engine="c",
        skip_blank_lines=True,
    )
    for chunk in reader:
        base = rows_read
        n = len(chunk)
        rows_read += n
        c = {f: chunk[i] for f, i in fmt.columns.items()}
        pu, coords, reason = _screen_chunk(c, n, polys, window)
        for r, k in pd.Series(reason[reason != ""]).value_counts().items():
            dropped[r] += int(k)
        ok = reason == ""
        if ok.any():
            pax = _num(c["passengers"])[ok] if "passengers" in c else np.ones(int(ok.sum()))
            pax_defaulted += int(np.isnan(pax).sum())
            pax = np.where(np.isnan(pax), 1.0, pax)
            pax_clipped += int((pax < 1).sum())
            pax = np.maximum(np.round(pax), 1).astype(np.int64)
            kept.append(
                pd.DataFrame(
                    {
                        "id": base + np.flatnonzero(ok),
                        "time_s": (pu[ok] - w0).dt.total_seconds().to_numpy(),
                        "origin_lon": coords["o_lon"][ok],
                        "origin_lat": coords["o_lat"][ok],
                        "destination_lon": coords["d_lon"][ok],
                        "destination_lat": coords["d_lat"][ok],
                        "passengers": pax,
                    }
                )
            )
        say(
            progress,
            f"[taxi] read {rows_read}/{rows_in} rows, {sum(len(k) for k in kept)} in window/area",
        )
    bad_lines = rows_in - rows_read
    if bad_lines < 0:
        msg = f"{trip_file}: pandas read {rows_read} rows but the file has {rows_in} data lines"
        raise ValueError(msg)
    dropped["unparseable"] += bad_lines

    cand = (
        pd.concat(kept, ignore_index=True)
        if kept
        else pd.DataFrame(
            columns=[
                "id",
                "time_s",
                "origin_lon",
                "origin_lat",
                "destination_lon",
                "destination_lat",
                "passengers",
            ]
        )
    )
    snap_stats: dict[str, float] = {}
    if len(cand):
        say(progress, f"[taxi] snapping {2 * len(cand)} trip ends (max {snap_max_m} m)")
        t_snap = time.perf_counter()
        oe, od, _ = snap_points(
            net, cand["origin_lon"].to_numpy(), cand["origin_lat"].to_numpy(), snap_max_m
        )
        de, dd, _ = snap_points(
            net, cand["destination_lon"].to_numpy(), cand["destination_lat"].to_numpy(), snap_max_m
        )
        far = (oe < 0) | (de < 0)
        same = ~far & (oe == de)
        dropped["too_far_to_snap"] += int(far.sum())
        dropped["same_edge"] += int(same.sum())
        ok = ~far & ~same
        dist = np.concatenate([od[ok], dd[ok]])
        if len(dist):
            snap_stats = {
                "mean": float(np.mean(dist)),
                "p50": float(np.median(dist)),
                "p95": float(np.percentile(dist, 95)),
                "max": float(np.max(dist)),
            }
        cand = cand[ok].copy()
        cand["origin_edge"] = [net.edge_ids[i] for i in oe[ok]]
        cand["destination_edge"] = [net.edge_ids[i] for i in de[ok]]
        say(progress, f"[taxi] snapped in {time.perf_counter() - t_snap:.1f} s")
    else:
        cand["origin_edge"] = pd.Series(dtype=str)
        cand["destination_edge"] = pd.Series(dtype=str)
    table = cand.sort_values(["time_s", "id"], kind="stable", ignore_index=True)[
        list(OUTPUT_COLUMNS)
    ]
    table = table.astype(
        {
            "id": np.int64,
            "time_s": float,
            "passengers": np.int64,
            "origin_edge": str,
            "destination_edge": str,
        }
    )

    written = len(table)
    if rows_in != written + sum(dropped.values()):
        msg = (
            f"{trip_file}: row accounting failed: rows_in {rows_in} != written {written} + "
            f"dropped {sum(dropped.values())}"
        )
        raise RuntimeError(msg)
    if written == 0:
        top = ", ".join(f"{r} {k}" for r, k in sorted(dropped.items(), key=lambda x: -x[1]) if k)
        msg = (
            f"{trip_file}: no trip kept in the request window [{w0}, {w1}) out of {rows_in} rows "
            f"(dropped: {top or 'none'}); set build.window_start (and build.window_s) to a "
            "period the file covers"
        )
        log.warning("EMPTY REQUEST WINDOW: %s", msg)
        if not allow_empty:
            msg += ", or build.allow_empty_window = true to build an empty request table anyway"
            raise ValueError(msg)
    write_request_table(table, out_file)
    counts_file = out_file.with_suffix(".counts.json")
    counts: dict[str, Any] = {
        "source": str(trip_file),
        "format": fmt.name,
        "window": [str(w0), str(w1)],
        "polygon": str(polygon) if polygon is not None else None,
        "net": str(net.net_file) if net.net_file else None,
        "snap_max_m": float(snap_max_m),
        "rows_in": int(rows_in),
        "written": int(written),
        "dropped": dropped,
        "dropped_total": int(sum(dropped.values())),
        "malformed_lines": int(bad_lines),
        "passengers_defaulted_to_1": pax_defaulted,
        "passengers_clipped_to_1": pax_clipped,
        "snap_distance_m": snap_stats,
        "seconds": round(time.perf_counter() - t_start, 3),
        **(extra_counts or {}),
    }
    write_json(counts_file, counts)
    say(progress, format_counts(counts))
    return ImportResult(table=table, counts=counts, out_file=out_file, counts_file=counts_file)


def format_counts(counts: dict[str, Any]) -> str:
    """One human-readable block of an import's counts."""
    head = (
        f"[taxi] {Path(counts['source']).name} ({counts['format']}): rows in {counts['rows_in']}, "
        f"written {counts['written']}, dropped {counts['dropped_total']}"
    )
    lines = [head]
    for r, k in counts["dropped"].items():
        lines.append(f"[taxi]   {r:<17} {k}")
    return "\n".join(lines)


def import_inputs_hash(
    trip_file: Path, net_file: Path, polygon: Path | None, params: dict[str, Any]
) -> str:
    """Hash of an import's inputs (trip file, net, polygon, parameters) for caching."""
    files = [trip_file, net_file] + ([polygon] if polygon is not None else [])
    return hash_inputs(files, params)


def pickup_completeness(
    pickup_s: np.ndarray,
    duration_s: np.ndarray,
    cut_s: float,
    horizons_s: list[float],
    *,
    ref_window_s: float = 600.0,
) -> pd.DataFrame:
    """Estimate how complete the pickups of a drop-off-sorted, truncated trip file are.

    A file that holds every trip with drop-off before ``cut_s`` misses a trip picked up at
    ``t`` iff its duration is ``>= cut_s - t``. The duration distribution is estimated from the
    pickups in ``[0, ref_window_s)`` (complete for durations below ``cut_s - ref_window_s``).

    Parameters
    ----------
    pickup_s, duration_s
        Pickup time (s from the window start) and trip duration (s) of the trips in the file.
    cut_s
        Drop-off time (s from the window start) before which the file is complete.
    horizons_s
        Candidate window lengths ``H`` (pickups in ``[0, H)``).
    ref_window_s
        Pickups used to estimate the duration distribution.

    Returns
    -------
    pandas.DataFrame
        Per horizon: ``horizon_s, observed`` (trips in the file), ``missing_frac`` (estimated
        share of the window's trips that are missing) and ``missing_frac_last_minute``.
    """
    pickup_s = np.asarray(pickup_s, dtype=float)
    duration_s = np.asarray(duration_s, dtype=float)
    ref = np.sort(duration_s[(pickup_s >= 0) & (pickup_s < ref_window_s)])
    if len(ref) == 0:
        msg = "no trips in the reference window: cannot estimate the duration distribution"
        raise ValueError(msg)

    def surv(d: np.ndarray) -> np.ndarray:
        return 1.0 - np.searchsorted(ref, d, side="left") / len(ref)

    rows = []
    for h in horizons_s:
        t = np.arange(0.0, float(h), 1.0)
        rows.append(
            {
                "horizon_s": float(h),
                "observed": int(((pickup_s >= 0) & (pickup_s < h)).sum()),
                "missing_frac": float(surv(cut_s - t).mean()),
                "missing_frac_last_minute": float(surv(cut_s - np.arange(h - 60.0, h)).mean()),
                "max_duration_ref_s": float(ref[-1]),
            }
        )
    return pd.DataFrame(rows)
