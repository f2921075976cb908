"""A paper-like weekday hour for Manhattan: synthetic requests fitted to real weekday trips.

The paper simulates 2013-01-15 13:00-14:00 (7,748 requests); that hour is not available
(``docs/scenarios.md``). What is: ``trip_data_1_sample_1in1000_rhadoop.csv``, a 1-in-1,000
sample of all January-2013 FOIL trips. This recipe (``[build] recipe =
"manhattan_weekday"``) fits a demand model to its weekday trips of the chosen hour and draws
one synthetic hour at the paper's volume. **The requests are synthetic**: real in their
origin-destination pattern, not real trips.

Fit
---
- Trips: pickups on Monday-Friday, US federal holidays excluded (2013-01-01, 2013-01-21),
  pickup hour = the hour of ``[build] window_start`` (13 for ``manhattan-weekday13``), both
  ends inside ``manhattan-network-wallar/nyc_poly.kml``, no zero coordinates (461 trips).
- Model: a Gaussian kernel density over the 4-D (origin x, y, destination x, y) in metres (a
  local equirectangular projection), isotropic bandwidth ``h`` chosen by leave-one-out
  log-likelihood among :data:`BANDWIDTHS_M` (every candidate and its score are recorded in the
  build report). A draw = a real trip chosen uniformly + N(0, h²) on each of the 4
  coordinates, so the OD *pattern* (which origins go to which destinations) is kept and the
  exact points are not repeated. Passengers: the chosen trip's count (>= 1).

Draw
----
``[build] n_requests`` requests (default 7,748 in the sidecar: the paper's volume) with
request times of a homogeneous Poisson process conditioned on the count (sorted uniform
times over ``[0, window_s)``); a drawn trip with an end outside the polygon, farther than
``[requests] snap_max_m`` from every edge, or with both ends on one edge is redrawn (counted
per reason in the report). Seeded by ``[build] seed`` and the date of
``[build] window_start``: the sweep's ``day`` axis (``--grid day=2013-01-14,2013-01-15,...``)
gives one synthetic weekday per date ("ten weekdays" of the paper), each in its own file.

The table (``[requests] file``) and ``<stem>.counts.json`` (fit and draw report, inputs
hash) are cached like the other recipes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..network import RoadNetwork, load_network
from ..requests import snap_points, write_request_table
from ..settings import Settings
from .common import (
    build_target,
    build_window_s,
    current_stamp,
    data_root_of,
    download_hint,
    hash_inputs,
    need_folder,
    say,
    sumocfg_net_file,
    write_json,
)
from .polygon import contains, read_polygons

#: Columns of the header-less 2013 FOIL ``trip_data_*.csv`` sample.
FOIL_COLUMNS = ("medallion", "hack_license", "vendor_id", "rate_code", "store_and_fwd_flag",
                "pickup_datetime", "dropoff_datetime", "passenger_count", "trip_time_in_secs",
                "trip_distance", "pickup_longitude", "pickup_latitude", "dropoff_longitude",
                "dropoff_latitude")

#: Candidate kernel bandwidths (m), chosen by leave-one-out likelihood.
BANDWIDTHS_M = (50.0, 100.0, 150.0, 200.0, 300.0, 400.0, 600.0, 800.0, 1200.0)

#: Bump when the fit or the draw changes so cached tables are rebuilt.
GENERATOR_VERSION = 2

M_PER_DEG_LAT = 110_574.0
M_PER_DEG_LON_EQ = 111_320.0


def read_weekday_trips(path: str | Path, polygon: str | Path,
                       hour: int) -> tuple[pd.DataFrame, dict[str, int]]:
    """The sample's weekday (non-holiday) trips with pickup in ``hour``, both ends in the polygon.

    Returns
    -------
    trips, counts
        ``pickup, o_lon, o_lat, d_lon, d_lat, passengers``; rows per reason of exclusion.

    Raises
    ------
    ValueError
        If the file does not have the 14 FOIL columns.
    """
    from pandas.tseries.holiday import USFederalHolidayCalendar

    path = Path(path)
    df = pd.read_csv(path, header=None, dtype=str, keep_default_na=False, on_bad_lines="skip")
    if df.shape[1] != len(FOIL_COLUMNS):
        msg = (f"{path}: expected the {len(FOIL_COLUMNS)} header-less trip_data columns "
               f"({', '.join(FOIL_COLUMNS)}), got {df.shape[1]}")
        raise ValueError(msg)
    df.columns = list(FOIL_COLUMNS)
    if df["pickup_datetime"].iloc[0].strip().lower() == "pickup_datetime":
        df = df.iloc[1:]
    pu = pd.to_datetime(df["pickup_datetime"].str.strip(), format="%Y-%m-%d %H:%M:%S",
                        errors="coerce")
    num = {k: pd.to_numeric(df[c], errors="coerce").to_numpy(float) for k, c in (
        ("o_lon", "pickup_longitude"), ("o_lat", "pickup_latitude"),
        ("d_lon", "dropoff_longitude"), ("d_lat", "dropoff_latitude"))}
    pax = pd.to_numeric(df["passenger_count"], errors="coerce").to_numpy(float)
    counts = {"rows": len(df)}
    bad = pu.isna().to_numpy() | ~np.all([np.isfinite(v) for v in num.values()], axis=0)
    counts["unparseable"] = int(bad.sum())
    keep = ~bad
    hol = USFederalHolidayCalendar().holidays(pu.min().normalize(), pu.max()) if keep.any() else []
    day_ok = (pu.dt.day_of_week < 5).to_numpy() & ~pu.dt.normalize().isin(hol).to_numpy()
    counts["not_weekday_or_holiday"] = int((keep & ~day_ok).sum())
    keep &= day_ok
    hour_ok = (pu.dt.hour == int(hour)).to_numpy()
    counts["other_hour"] = int((keep & ~hour_ok).sum())
    keep &= hour_ok
    zero = np.any([v == 0 for v in num.values()], axis=0)
    counts["zero_coordinates"] = int((keep & zero).sum())
    keep &= ~zero
    polys = read_polygons(polygon)
    idx = np.flatnonzero(keep)
    inside = np.zeros(len(df), dtype=bool)
    if len(idx):
        inside[idx] = (contains(polys, num["o_lon"][idx], num["o_lat"][idx])
                       & contains(polys, num["d_lon"][idx], num["d_lat"][idx]))
    counts["outside_polygon"] = int((keep & ~inside).sum())
    keep &= inside
    counts["fitted"] = int(keep.sum())
    trips = pd.DataFrame({"pickup": pu.to_numpy()[keep], **{k: v[keep] for k, v in num.items()},
                          "passengers": np.maximum(np.nan_to_num(pax[keep], nan=1.0).round(),
                                                   1).astype(np.int64)})
    return trips.reset_index(drop=True), counts


@dataclass(frozen=True)
class ODKernelModel:
    """Gaussian kernel density over (origin, destination) in local metres.

    Attributes
    ----------
    lon0, lat0
        Centre of the local projection.
    points
        ``(n, 4)`` fitted trips (ox, oy, dx, dy in m).
    passengers
        ``(n,)`` their passenger counts.
    bandwidth_m
        Kernel standard deviation per coordinate.
    scores
        Leave-one-out mean log-likelihood per candidate bandwidth.
    """

    lon0: float
    lat0: float
    points: np.ndarray
    passengers: np.ndarray
    bandwidth_m: float
    scores: dict[float, float]

    @classmethod
    def fit(cls, trips: pd.DataFrame,
            bandwidths: tuple[float, ...] = BANDWIDTHS_M) -> ODKernelModel:
        """Fit to trips (``o_lon, o_lat, d_lon, d_lat, passengers``).

        Raises
        ------
        ValueError
            With fewer than 10 trips.
        """
        if len(trips) < 10:
            msg = f"the demand model needs at least 10 trips to fit, got {len(trips)}"
            raise ValueError(msg)
        lon0 = float(np.mean(np.r_[trips["o_lon"], trips["d_lon"]]))
        lat0 = float(np.mean(np.r_[trips["o_lat"], trips["d_lat"]]))
        m = cls(lon0, lat0, np.zeros((0, 4)), np.zeros(0, np.int64), 0.0, {})
        pts = np.column_stack([*m.to_xy(trips["o_lon"], trips["o_lat"]),
                               *m.to_xy(trips["d_lon"], trips["d_lat"])])
        scores = {float(h): loo_log_likelihood(pts, float(h)) for h in bandwidths}
        best = max(scores, key=lambda h: (scores[h], -h))
        return cls(lon0, lat0, pts, trips["passengers"].to_numpy(np.int64), best, scores)

    def to_xy(self, lon: Any, lat: Any) -> tuple[np.ndarray, np.ndarray]:
        """Local metres of lon/lat."""
        k = M_PER_DEG_LON_EQ * np.cos(np.radians(self.lat0))
        return ((np.asarray(lon, float) - self.lon0) * k,
                (np.asarray(lat, float) - self.lat0) * M_PER_DEG_LAT)

    def to_lonlat(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lon/lat of local metres."""
        k = M_PER_DEG_LON_EQ * np.cos(np.radians(self.lat0))
        return self.lon0 + np.asarray(x) / k, self.lat0 + np.asarray(y) / M_PER_DEG_LAT

    def sample(self, n: int, rng: np.random.Generator) -> pd.DataFrame:
        """``n`` draws: ``o_lon, o_lat, d_lon, d_lat, passengers``."""
        pick = rng.integers(len(self.points), size=n)
        xy = self.points[pick] + rng.normal(0.0, self.bandwidth_m, size=(n, 4))
        olon, olat = self.to_lonlat(xy[:, 0], xy[:, 1])
        dlon, dlat = self.to_lonlat(xy[:, 2], xy[:, 3])
        return pd.DataFrame({"o_lon": olon, "o_lat": olat, "d_lon": dlon, "d_lat": dlat,
                             "passengers": self.passengers[pick]})


def loo_log_likelihood(points: np.ndarray, h: float) -> float:
    """Mean leave-one-out log density of ``points`` under the isotropic kernel of width ``h``."""
    from scipy.special import logsumexp

    n, d = points.shape
    sq = ((points[:, None, :] - points[None, :, :]) ** 2).sum(axis=2)
    logk = -sq / (2 * h * h) - d * np.log(np.sqrt(2 * np.pi) * h)
    np.fill_diagonal(logk, -np.inf)
    return float(np.mean(logsumexp(logk, axis=1) - np.log(n - 1)))


def draw_seed(seed: int, window_start: pd.Timestamp) -> list[int]:
    """Seed sequence of one synthetic day: the build seed and the date (YYYYMMDD)."""
    return [int(seed), int(window_start.strftime("%Y%m%d"))]


def generate_requests(model: ODKernelModel, net: RoadNetwork, polygon: str | Path, *, n: int,
                      window_s: float, seed: list[int], snap_max_m: float,
                      max_rounds: int = 50) -> tuple[pd.DataFrame, dict[str, int]]:
    """Draw ``n`` valid requests (module docstring); returns the table and the redraw counts.

    Raises
    ------
    RuntimeError
        If ``max_rounds`` rounds of draws do not give ``n`` valid requests.
    """
    rng = np.random.default_rng(seed)
    polys = read_polygons(polygon)
    redrawn = {"outside_polygon": 0, "too_far_to_snap": 0, "same_edge": 0}
    got: list[pd.DataFrame] = []
    need = n
    for _ in range(max_rounds):
        if need <= 0:
            break
        d = model.sample(int(need * 1.2) + 10, rng)
        inside = contains(polys, d["o_lon"].to_numpy(), d["o_lat"].to_numpy()) & contains(
            polys, d["d_lon"].to_numpy(), d["d_lat"].to_numpy())
        redrawn["outside_polygon"] += int((~inside).sum())
        d = d[inside].reset_index(drop=True)
        oe, _, _ = snap_points(net, d["o_lon"].to_numpy(), d["o_lat"].to_numpy(), snap_max_m)
        de, _, _ = snap_points(net, d["d_lon"].to_numpy(), d["d_lat"].to_numpy(), snap_max_m)
        far = (oe < 0) | (de < 0)
        same = ~far & (oe == de)
        redrawn["too_far_to_snap"] += int(far.sum())
        redrawn["same_edge"] += int(same.sum())
        ok = ~far & ~same
        d = d[ok].assign(origin_edge=[net.edge_ids[i] for i in oe[ok]],
                         destination_edge=[net.edge_ids[i] for i in de[ok]])
        got.append(d.iloc[:need])
        need -= len(got[-1])
    if need > 0:
        msg = f"could not draw {n} valid requests in {max_rounds} rounds ({redrawn})"
        raise ValueError(msg)
    od = pd.concat(got, ignore_index=True)
    times = np.sort(rng.uniform(0.0, float(window_s), size=n))
    table = pd.DataFrame({
        "id": np.arange(n, dtype=np.int64), "time_s": times,
        "origin_edge": od["origin_edge"].astype(str),
        "destination_edge": od["destination_edge"].astype(str),
        "origin_lon": od["o_lon"], "origin_lat": od["o_lat"],
        "destination_lon": od["d_lon"], "destination_lat": od["d_lat"],
        "passengers": od["passengers"].astype(np.int64)})
    return table, redrawn


def ensure_weekday(st: Settings, scenario_dir: Path, sumocfg: Path | None, *,
                   force: bool, progress: bool) -> None:
    """Recipe ``manhattan_weekday``: the Manhattan net and one synthetic weekday hour (cached)."""
    from .manhattan import DATA_FOLDER, build_manhattan_net, net_name

    day = str(st.build.day)
    hour_tt = int(st.build.hour)
    root = data_root_of(st, scenario_dir)
    wallar = root / DATA_FOLDER
    need_folder(wallar, "recipe 'manhattan_weekday' (network)")
    taxi = root / str(st.build.taxi_file)
    if not taxi.is_file():
        msg = f"recipe 'manhattan_weekday': taxi sample {taxi} not found; {download_hint(taxi)}"
        raise FileNotFoundError(msg)
    req_rel = st.requests.file
    if not req_rel:
        msg = ("recipe 'manhattan_weekday': [requests] file is empty; name the request table to "
               "build")
        raise ValueError(msg)
    out = build_target(scenario_dir, req_rel)
    start = pd.Timestamp(st.build.window_start)
    if pd.isna(start):
        msg = "recipe 'manhattan_weekday': [build] window_start is empty or not a time stamp"
        raise ValueError(msg)
    expected = f"{net_name(day, hour_tt)}.net.xml"
    net_file = (sumocfg_net_file(sumocfg, built=True) if sumocfg is not None
                else out.parent / expected)
    if net_file.name != expected:
        msg = f"{sumocfg}: <net-file> is {net_file.name} but [build] day/hour build {expected}"
        raise ValueError(msg)
    built = build_manhattan_net(wallar, net_file.parent, day, hour_tt, force=force,
                                progress=progress)
    window_s = build_window_s(st, 3600.0)  # one hour unless build.window_s says otherwise
    params: dict[str, Any] = {"generator_version": GENERATOR_VERSION, "hour": int(start.hour),
              "n": int(st.build.n_requests), "window_s": window_s,
              "seed": draw_seed(int(st.build.seed), start),
              "snap_max_m": float(st.requests.snap_max_m)}
    polygon = wallar / "nyc_poly.kml"
    built_path = Path(built)
    key = hash_inputs([taxi, built_path, polygon], params)
    counts_file = out.with_suffix(".counts.json")
    stamp = current_stamp(counts_file, key, out, force=force)
    if stamp:
        say(progress, f"[build] synthetic weekday {out} is up to date ({stamp.get('written')} "
                      "requests)")
        return
    t0 = time.perf_counter()
    trips, fit_counts = read_weekday_trips(taxi, polygon, params["hour"])
    model = ODKernelModel.fit(trips)
    say(progress, f"[build] fitted {len(trips)} weekday {params['hour']}:00 trips, "
                  f"bandwidth {model.bandwidth_m:.0f} m")
    net = load_network(built_path)
    table, redrawn = generate_requests(model, net, polygon, n=params["n"], window_s=window_s,
                                       seed=params["seed"], snap_max_m=params["snap_max_m"])
    write_request_table(table, out)
    write_json(counts_file, {
        "synthetic": True, "source": str(taxi), "fit": fit_counts,
        "fit_days": int(trips["pickup"].dt.normalize().nunique()),
        "bandwidth_m": model.bandwidth_m,
        "loo_log_likelihood": {str(k): v for k, v in model.scores.items()},
        "window_start": str(start), **params, "written": len(table), "redrawn": redrawn,
        "mean_beeline_km": float(np.mean(_beeline_km(table))),
        "fit_mean_beeline_km": float(np.mean(_beeline_km(trips.rename(columns={
            "o_lon": "origin_lon", "o_lat": "origin_lat", "d_lon": "destination_lon",
            "d_lat": "destination_lat"})))),
        "seconds": round(time.perf_counter() - t0, 3), "inputs_hash": key})
    say(progress, f"[build] synthetic weekday {out}: {len(table)} requests "
                  f"({time.perf_counter() - t0:.1f} s)")


def _beeline_km(t: pd.DataFrame) -> np.ndarray:
    from .common import haversine_m

    return haversine_m(t["origin_lon"].to_numpy(), t["origin_lat"].to_numpy(),
                       t["destination_lon"].to_numpy(), t["destination_lat"].to_numpy()) / 1000.0
