"""The synthetic weekday-hour demand (recipe manhattan_weekday, cities/weekday.py)."""

from __future__ import annotations

import json
import logging

import numpy as np
import pandas as pd
import pytest

from sumo_ridepool.cities.build import ensure_built
from sumo_ridepool.cities.weekday import (
    ODKernelModel,
    draw_seed,
    loo_log_likelihood,
    read_weekday_trips,
)

from .conftest import copy_converted_net, need_geo
from .test_build import _copy_scenario, _sidecar

SAMPLE = "nyc-taxi-2013-01-samples/trip_data_1_sample_1in1000_rhadoop.csv"


def _weekday_scenario(tmp_path, data, manhattan_net):
    """A copy of the weekday scenario whose generated folder already holds the session's
    converted net with its build report (the recipe finds it up to date instead of running
    netconvert again: the conversion itself is tested in test_build/test_manhattan)."""
    cfg = _copy_scenario(tmp_path, "manhattan-weekday13", data_root=str(data))
    copy_converted_net(manhattan_net, tmp_path / "networks" / "generated")
    return cfg


def test_fit_selects_the_true_kernel_width_and_draws_are_seeded():
    rng = np.random.default_rng(0)
    centres = np.array([[0, 0, 3000, 3000], [3000, 0, 0, 3000], [0, 3000, 3000, 0.0]])
    pts = centres[rng.integers(3, size=400)] + rng.normal(0, 250.0, size=(400, 4))
    # the LOO likelihood is maximal near the clusters' own spread, not at the extremes
    scores = {h: loo_log_likelihood(pts, h) for h in (25.0, 250.0, 5000.0)}
    assert max(scores, key=scores.get) == 250.0
    lon0, lat0 = -73.97, 40.76
    m0 = ODKernelModel(lon0, lat0, np.zeros((0, 4)), np.zeros(0, np.int64), 0.0, {})
    olon, olat = m0.to_lonlat(pts[:, 0], pts[:, 1])
    dlon, dlat = m0.to_lonlat(pts[:, 2], pts[:, 3])
    trips = pd.DataFrame({"o_lon": olon, "o_lat": olat, "d_lon": dlon, "d_lat": dlat,
                          "passengers": rng.integers(1, 4, size=400)})
    m = ODKernelModel.fit(trips)
    assert 100.0 <= m.bandwidth_m <= 400.0
    a = m.sample(500, np.random.default_rng([1, 20130115]))
    b = m.sample(500, np.random.default_rng([1, 20130115]))
    pd.testing.assert_frame_equal(a, b)
    c = m.sample(500, np.random.default_rng([1, 20130116]))
    assert not a.equals(c)
    # the OD pattern is kept: an origin near cluster k's origin goes to cluster k's destination
    ox, oy = m0.to_xy(a["o_lon"], a["o_lat"])
    dx, dy = m0.to_xy(a["d_lon"], a["d_lat"])
    k = np.argmin(((np.c_[ox, oy][:, None, :] - centres[None, :, :2]) ** 2).sum(2), axis=1)
    kd = np.argmin(((np.c_[dx, dy][:, None, :] - centres[None, :, 2:]) ** 2).sum(2), axis=1)
    assert (k == kd).mean() > 0.95
    assert set(a["passengers"]) <= {1, 2, 3}
    with pytest.raises(ValueError, match="at least 10"):
        ODKernelModel.fit(trips.iloc[:5])
    assert draw_seed(1, pd.Timestamp("2013-01-15 13:00")) == [1, 20130115]


def test_real_weekday_trips_of_hour_13(data):
    trips, counts = read_weekday_trips(
        data / SAMPLE, data / "manhattan-network-wallar" / "nyc_poly.kml", 13
    )
    assert counts["rows"] == 14777
    assert counts["rows"] == sum(v for k, v in counts.items() if k != "rows")
    assert (trips["pickup"].dt.day_of_week < 5).all() and (trips["pickup"].dt.hour == 13).all()
    days = set(trips["pickup"].dt.date.astype(str))
    assert "2013-01-01" not in days and "2013-01-21" not in days and len(days) == 21
    assert len(trips) == counts["fitted"] > 400


def test_recipe_builds_the_paper_volume_and_is_cached(data, manhattan_net, tmp_path, caplog):
    need_geo()
    cfg = _weekday_scenario(tmp_path, data, manhattan_net)
    side = _sidecar(cfg)
    side["build"]["n_requests"] = 800  # the shipped 7,748 takes the same path, 10x longer
    ensure_built(side, cfg.parent, sumocfg=cfg, progress=False)
    req = tmp_path / "networks" / "generated" / "manhattan-weekday13-2013-01-15.requests.parquet"
    t = pd.read_parquet(req)
    counts = json.loads(req.with_suffix(".counts.json").read_text())
    assert len(t) == 800 == counts["written"] and counts["synthetic"] is True
    assert (
        t["time_s"].is_monotonic_increasing and t["time_s"].min() >= 0 and t["time_s"].max() < 3600
    )
    assert (t["origin_edge"] != t["destination_edge"]).all()
    assert counts["seed"] == [1, 20130115] and counts["bandwidth_m"] in (
        150.0,
        200.0,
        300.0,
        400.0,
        600.0,
        800.0,
    )
    mtime = req.stat().st_mtime_ns
    with caplog.at_level(logging.INFO):
        ensure_built(side, cfg.parent, sumocfg=cfg)
    assert "up to date" in caplog.text and req.stat().st_mtime_ns == mtime
    # another synthetic day: another file name (the sweep's day axis), another draw
    side["build"]["window_start"] = "2013-01-16 13:00:00"
    side["requests"]["file"] = side["requests"]["file"].replace("2013-01-15", "2013-01-16")
    ensure_built(side, cfg.parent, sumocfg=cfg, progress=False)
    t2 = pd.read_parquet(str(req).replace("2013-01-15", "2013-01-16"))
    assert len(t2) == 800 and not t2["origin_edge"].equals(t["origin_edge"])
    # the scenario loads and its table passes the run's own validation
    from sumo_ridepool.config import load_scenario
    from sumo_ridepool.network import load_network
    from sumo_ridepool.requests import load_requests

    scn = load_scenario(cfg)
    net = load_network(scn.net_file)
    table = load_requests(req, net, horizon_s=3600, snap_max_m=150, max_passengers=3)
    assert len(table.accepted) + len(table.refused) == 800
    assert set(table.refused["reason"]) <= {"too_many_passengers", "unreachable"}


def test_sweep_day_axis_builds_each_days_table(data, manhattan_net, tmp_path):
    """The day axis names a per-day requests.file for the recipe to build; the check that a
    ``--set requests.file`` given by a user must exist does not apply to it."""
    need_geo()
    from sumo_ridepool.batch.grid import DayTemplate, Grid
    from sumo_ridepool.batch.sweep import prepare_builds
    from sumo_ridepool.config import load_scenario

    cfg = _weekday_scenario(tmp_path, data, manhattan_net)
    side = cfg.with_suffix(".toml")
    side.write_text(side.read_text().replace("n_requests = 7748", "n_requests = 300"))
    grid = Grid(base=["scenario.mover=python"])
    grid.add_grid_text("day=2013-01-16")
    grid.day = DayTemplate.default(load_scenario(cfg).settings)
    specs = list(grid.runs())
    assert any(o.startswith("requests.file=") for o in specs[0].overrides)
    errors = prepare_builds(specs, cfg, progress=False)
    assert errors == {}
    req = tmp_path / "networks" / "generated" / "manhattan-weekday13-2013-01-16.requests.parquet"
    assert len(pd.read_parquet(req)) == 300
    # a requests.file a user names on the command line is still never generated
    grid2 = Grid(base=["requests.file='../networks/generated/nope.parquet'"])
    assert "does not exist" in next(
        iter(prepare_builds(list(grid2.runs()), cfg, progress=False).values())
    )
