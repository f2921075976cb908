"""Request tables: loading, validation, snapping to the network, refused rows.

Format (CSV or Parquet, one row per request)
--------------------------------------------
=====================  ========  ===========================================================
column                 required  meaning
=====================  ========  ===========================================================
``id``                 yes       unique request id (text or integer)
``time_s``             yes       request time, seconds from the scenario start (float)
``origin_edge``        one of    SUMO edge id of the origin ...
``origin_lon/_lat``    the two   ... or WGS84 coordinates snapped to the nearest usable edge
``destination_edge``   one of    likewise for the destination
``destination_lon/_lat``
``passengers``         no        seats needed (default 1)
=====================  ========  ===========================================================

When both an edge and coordinates are given, the edge wins. Rows that cannot become a request
are *refused* with one of :data:`REFUSAL_REASONS` and written to ``refused.parquet`` of the run.
A null (Parquet) or empty (CSV) id or edge is a missing field; ``passengers`` must be a whole
number written as such (``2``, ``2.0``; not ``1e0`` or ``+2``) between 1 and
:data:`MAX_PASSENGERS` (``inf``,
``1e400`` or ``99999999999999999999`` are refused as unparseable, never cast). A CSV must be
UTF-8; a byte that is not is an error naming the line.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .network import RoadNetwork
from .parquet import read_frame

#: Largest ``passengers`` value parsed (anything larger is refused as unparseable).
MAX_PASSENGERS = 1_000

REFUSAL_REASONS = (
    "unparseable",
    "missing_field",
    "duplicate_id",
    "unknown_edge",
    "outside_net",
    "too_far_to_snap",
    "same_origin_destination",
    "unreachable",
    "outside_horizon",
    "too_many_passengers",
)


@dataclass
class RequestTable:
    """Accepted requests (sorted by time) and refused rows with reasons.

    Attributes
    ----------
    accepted
        Columns ``id, time_s, origin, destination, passengers, direct_s, row`` (origin and
        destination are edge numbers, ``row`` the 0-based input row).
    refused
        Columns ``row, id, reason, detail``.
    source
        The file read.
    """

    accepted: pd.DataFrame
    refused: pd.DataFrame
    source: str

    def refused_counts(self) -> dict[str, int]:
        """Number of refused rows per reason."""
        return {k: int(v) for k, v in self.refused["reason"].value_counts().items()}


def read_table(path: str | Path) -> pd.DataFrame:
    """Read a CSV or Parquet request table as text-preserving columns.

    Raises
    ------
    FileNotFoundError
        If the file is missing.
    ValueError
        If the file cannot be parsed or lacks required columns.
    """
    path = Path(path)
    if not path.is_file():
        msg = f"request file not found: {path}"
        raise FileNotFoundError(msg)
    try:
        if path.suffix.lower() in (".parquet", ".pq"):
            df = read_frame(path)  # the file, not a hive folder
        else:
            _check_utf8(path)
            df = pd.read_csv(path, dtype=str, keep_default_na=False)
    except ValueError as exc:
        if str(path) in str(exc):
            raise
        msg = f"{path}: cannot read request table ({exc})"
        raise ValueError(msg) from exc
    except Exception as exc:
        msg = f"{path}: cannot read request table ({type(exc).__name__}: {exc})"
        raise ValueError(msg) from exc
    if path.suffix.lower() not in (".parquet", ".pq"):
        _check_csv_header(path)
    if df.columns.duplicated().any():
        dup = sorted(set(df.columns[df.columns.duplicated()].astype(str)))
        msg = f"{path}: duplicate column(s) {', '.join(dup)}"
        raise ValueError(msg)
    missing = [c for c in ("id", "time_s") if c not in df.columns]
    for end in ("origin", "destination"):
        if f"{end}_edge" not in df.columns and not {f"{end}_lon", f"{end}_lat"} <= set(df.columns):
            missing.append(f"{end}_edge or {end}_lon/{end}_lat")
    if missing:
        msg = f"{path}: missing column(s) {', '.join(missing)}; see sumo_ridepool.requests"
        raise ValueError(msg)
    return df


def _check_csv_header(path: Path) -> None:
    """Refuse a CSV whose header names a column twice (pandas would rename the second)."""
    import csv

    with path.open(encoding="utf-8", newline="") as fh:
        header = next(csv.reader(fh), [])
    from collections import Counter

    dup = sorted(h for h, k in Counter(header).items() if k > 1)
    if dup:
        msg = f"{path}:1: duplicate column(s) {', '.join(dup)}; each column must be named once"
        raise ValueError(msg)


def _check_utf8(path: Path) -> None:
    """Raise ``ValueError`` naming the line of the first byte that is not UTF-8."""
    line = 1
    with path.open("rb") as fh:
        tail = b""
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            data = tail + chunk
            try:
                data.decode("utf-8")
                tail = b""
            except UnicodeDecodeError as exc:
                if exc.start >= len(data) - 3 and exc.reason == "unexpected end of data":
                    tail = data[exc.start:]  # a character cut by the chunk boundary
                    data = data[: exc.start]
                else:
                    line += data[: exc.start].count(b"\n")
                    msg = f"{path}:{line}: not UTF-8 text ({exc.reason} at byte {exc.start})"
                    raise ValueError(msg) from None
            line += data.count(b"\n")
        if tail:
            msg = f"{path}:{line}: not UTF-8 text (truncated character at the end)"
            raise ValueError(msg)


def _text(col: pd.Series, *, strip: bool = True) -> np.ndarray:
    """A column as text; nulls (None, NaN, NaT, pd.NA) and blank text become ``""``.

    ``strip=False`` keeps the text as written (ids and edge ids: ``"e1 "`` is not ``"e1"``,
    so an edge id with a stray space is an unknown edge, never silently another one).
    """
    null = col.isna().to_numpy()
    text = col.astype(str)
    stripped = text.str.strip()
    out = (stripped if strip else text).to_numpy(dtype=object)
    out[null | (stripped == "").to_numpy()] = ""
    return out


def parse_count(col: pd.Series, *, upper: int) -> tuple[np.ndarray, np.ndarray]:
    """Strict whole numbers in ``1..upper``: ``(values, ok)``; never casts inf/huge values.

    A value is accepted if it is an integer, or a finite float (or its text) equal to a
    whole number in range. Everything else (text, NaN, inf, 1e400, huge integers, 2.5,
    booleans) is not ok and gets the value 1.
    """
    n = len(col)
    vals = np.ones(n, dtype=np.int64)
    ok = np.zeros(n, dtype=bool)
    for i, v in enumerate(col.tolist()):
        if isinstance(v, (bool, np.bool_)) or v is None:
            continue
        if isinstance(v, (int, np.integer)):
            x: float | int = int(v)
        elif isinstance(v, (float, np.floating)):  # a float column (Parquet): 2.0 is 2
            if not np.isfinite(v) or v != round(v):
                continue
            x = int(v)
        else:  # text is a whole number written as digits (2 or 2.0): not 1e0, +2, 0x2
            m = re.fullmatch(r"([0-9]{1,6})(\.0*)?", str(v).strip())
            if m is None:
                continue
            x = int(m.group(1))
        if 1 <= x <= upper:
            vals[i] = x
            ok[i] = True
    return vals, ok


def snap_points(
    net: RoadNetwork, lon: np.ndarray, lat: np.ndarray, max_dist_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Snap WGS84 points to the nearest usable edge.

    Parameters
    ----------
    net
        Network with a geo-referenced ``.net.xml``.
    lon, lat
        Coordinates (degrees).
    max_dist_m
        Search radius.

    Returns
    -------
    edge, dist, reason
        Edge number (-1 if refused), distance in m (nan if refused) and the reason code
        (``""``, ``"outside_net"`` or ``"too_far_to_snap"``) per point.
    """
    sumo_net = net.sumo_net()
    if not sumo_net.hasGeoProj():
        msg = f"{net.net_file}: has no geo projection, so lon/lat cannot be snapped; use edge ids"
        raise ValueError(msg)
    xmin, ymin, xmax, ymax = sumo_net.getBoundary()
    n = len(lon)
    edge = np.full(n, -1, dtype=np.int64)
    dist = np.full(n, np.nan)
    reason = np.full(n, "", dtype=object)
    for i in range(n):
        x, y = sumo_net.convertLonLat2XY(float(lon[i]), float(lat[i]))
        if not (xmin - max_dist_m <= x <= xmax + max_dist_m
                and ymin - max_dist_m <= y <= ymax + max_dist_m):
            reason[i] = "outside_net"
            continue
        cands = sumo_net.getNeighboringEdges(x, y, max_dist_m, includeJunctions=False)
        best = None
        for e, d in cands:
            if net.has_edge(e.getID()) and (best is None or d < best[1]):
                best = (e.getID(), d)
        if best is None:
            reason[i] = "too_far_to_snap"
            continue
        edge[i] = net.edge_index(best[0])
        dist[i] = best[1]
    return edge, dist, reason


def _to_float(col: pd.Series) -> np.ndarray:
    """Finite floats; anything else (text, null, ±inf, 1e400) is NaN."""
    if col.dtype == bool:
        return np.full(len(col), np.nan)
    x = pd.to_numeric(_text(col), errors="coerce")
    x = np.asarray(x, dtype=float)
    x[~np.isfinite(x)] = np.nan
    return x


def load_requests(
    path: str | Path,
    net: RoadNetwork,
    *,
    horizon_s: float,
    snap_max_m: float = 200.0,
    max_passengers: int | None = None,
) -> RequestTable:
    """Load, validate and snap a request table.

    Parameters
    ----------
    path
        CSV or Parquet file in the format of this module.
    net
        The network.
    horizon_s
        Requests must have ``0 <= time_s < horizon_s``.
    snap_max_m
        Maximum snapping distance for coordinates.
    max_passengers
        Rows needing more seats than this (the vehicle capacity) are refused.

    Returns
    -------
    RequestTable
    """
    df = read_table(path)
    n = len(df)
    reason = np.full(n, "", dtype=object)
    detail = np.full(n, "", dtype=object)

    def refuse(mask: np.ndarray, why: str, what: str) -> None:
        m = mask & (reason == "")
        reason[m] = why
        detail[m] = what

    ids = _text(df["id"], strip=False)
    refuse(ids == "", "missing_field", "id")
    dup = pd.Series(ids).duplicated(keep="first").to_numpy()
    refuse(dup, "duplicate_id", "id")
    t = _to_float(df["time_s"])
    refuse(np.isnan(t), "unparseable", "time_s")
    refuse(~np.isnan(t) & ((t < 0) | (t >= horizon_s)), "outside_horizon", "time_s")
    if "passengers" in df.columns:
        pax, good = parse_count(df["passengers"], upper=MAX_PASSENGERS)
        refuse(~good, "unparseable", "passengers")
    else:
        pax = np.ones(n, dtype=np.int64)
    if max_passengers is not None:
        refuse(pax > max_passengers, "too_many_passengers", "passengers")

    ends = {}
    for end in ("origin", "destination"):
        e = np.full(n, -1, dtype=np.int64)
        has_edge = np.zeros(n, dtype=bool)
        if f"{end}_edge" in df.columns:
            col = _text(df[f"{end}_edge"], strip=False)
            has_edge = col != ""
            for i in np.flatnonzero(has_edge):
                if net.has_edge(col[i]):
                    e[i] = net.edge_index(col[i])
                else:
                    refuse(np.arange(n) == i, "unknown_edge", f"{end}_edge={col[i]}")
        need = ~has_edge & (reason == "")
        if need.any():
            if f"{end}_lon" not in df.columns:
                refuse(need, "missing_field", f"{end}_edge")
            else:
                lon = _to_float(df[f"{end}_lon"])
                lat = _to_float(df[f"{end}_lat"])
                bad = need & (np.isnan(lon) | np.isnan(lat))
                refuse(bad, "unparseable", f"{end}_lon/{end}_lat")
                zero = need & ~bad & ((lon == 0) | (lat == 0))
                refuse(zero, "outside_net", f"{end} at zero coordinates")
                idx = np.flatnonzero(need & (reason == ""))
                if len(idx):
                    se, _, sr = snap_points(net, lon[idx], lat[idx], snap_max_m)
                    e[idx] = se
                    for k, i in enumerate(idx):
                        if sr[k]:
                            reason[i] = sr[k]
                            detail[i] = f"{end} ({lon[i]:.6f}, {lat[i]:.6f})"
        ends[end] = e
    o, d = ends["origin"], ends["destination"]
    ok = reason == ""
    refuse(ok & (o == d), "same_origin_destination", "origin_edge == destination_edge")
    ok = reason == ""
    direct = np.full(n, np.nan)
    if ok.any():
        direct[ok] = net.loc_times(o[ok], d[ok])
    refuse(ok & ~np.isfinite(direct), "unreachable", "no path origin -> destination")
    ok = reason == ""
    accepted = pd.DataFrame(
        {
            "id": ids[ok],
            "time_s": t[ok],
            "origin": o[ok],
            "destination": d[ok],
            "passengers": pax[ok],
            "direct_s": direct[ok],
            "row": np.flatnonzero(ok),
        }
    ).sort_values(["time_s", "row"], kind="stable", ignore_index=True)
    refused = pd.DataFrame(
        {"row": np.flatnonzero(~ok), "id": ids[~ok], "reason": reason[~ok], "detail": detail[~ok]}
    )
    return RequestTable(accepted=accepted, refused=refused, source=str(path))


#: Half-width (s) of the time jitter of the extra copies drawn by :func:`resample_demand`.
JITTER_S = 30.0


def resample_demand(table: pd.DataFrame, *, n: int, seed: int | list[int],
                    window_s: float | None = None, end_s: float | None = None) -> pd.DataFrame:
    """``n`` requests resampled from ``table`` (any request table with ``id`` and ``time_s``).

    Parameters
    ----------
    table
        The demand to resample (its other columns are carried with each row).
    n
        Number of requests wanted.
    seed
        Seed of every draw (``numpy.random.default_rng(seed)``).
    window_s
        ``None`` (the run's ``requests.scale``): ``n <= len(table)`` keeps a random subset of
        the rows (their times as they are); ``n > len(table)`` keeps every row and adds
        ``n - len(table)`` rows drawn with replacement, each at its own time jittered by
        ``U(-JITTER_S, JITTER_S)`` and clipped to ``[0, end_s)``. A number: the rows drawn
        with replacement and new times uniform in ``[0, window_s)`` (the benchmarks' scaled
        hours).
    end_s
        Upper bound of the jittered times (default: just after the table's last time).

    Returns
    -------
    pandas.DataFrame
        Sorted by time; ids of added rows are ``<id>~<k>``.
    """
    rng = np.random.default_rng(seed)
    m = len(table)
    if m == 0 or n <= 0:
        return table.iloc[:0].copy()
    if window_s is not None:
        pick = rng.integers(0, m, n)
        times = np.sort(rng.uniform(0.0, window_s, n)).round(1)
        out = table.iloc[pick].reset_index(drop=True)
        out["time_s"] = times
        out["id"] = [f"{i}~{k}" for k, i in enumerate(out["id"].astype(str))]
        return out
    if n <= m:
        keep = np.sort(rng.choice(m, size=n, replace=False))
        return table.iloc[keep].reset_index(drop=True)
    extra = rng.integers(0, m, n - m)
    copies = table.iloc[extra].reset_index(drop=True)
    t = pd.to_numeric(copies["time_s"]).to_numpy(float)
    hi = float(end_s) if end_s is not None else float(pd.to_numeric(table["time_s"]).max()) + 1.0
    jitter = rng.uniform(-JITTER_S, JITTER_S, len(t))
    copies["time_s"] = np.clip(np.round(t + jitter, 1), 0.0, max(hi - 0.1, 0.0))
    copies["id"] = [f"{i}~{k}" for k, i in enumerate(copies["id"].astype(str))]
    out = pd.concat([table, copies], ignore_index=True)
    return out.sort_values("time_s", kind="stable", ignore_index=True)


def scale_demand(table: RequestTable, scale: float, *, seed: int,
                 horizon_s: float) -> RequestTable:
    """The accepted requests resampled by ``scale`` (``requests.scale``; 1 = unchanged).

    About ``scale × len(accepted)`` requests (:func:`resample_demand`, seeded by ``seed``;
    added copies stay inside ``[0, horizon_s)``); refused rows are kept as they are.
    """
    if scale == 1:
        return table
    acc = table.accepted
    n = round(scale * len(acc))
    out = resample_demand(acc, n=n, seed=[int(seed), 0x5CA1E], end_s=horizon_s)
    out = out.sort_values(["time_s", "row"], kind="stable", ignore_index=True)
    return RequestTable(accepted=out, refused=table.refused, source=table.source)


def write_request_table(df: pd.DataFrame, path: str | Path) -> Path:
    """Write a request table as Parquet (``.parquet``/``.pq``) or CSV, atomically.

    The file is written under a per-process temporary name and then renamed, so parallel
    runs never read half a table.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp{path.suffix}")
    if path.suffix.lower() in (".parquet", ".pq"):
        df.to_parquet(tmp, index=False)
    else:
        df.to_csv(tmp, index=False)
    os.replace(tmp, path)
    return path
