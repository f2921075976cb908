"""NYC taxi importer: formats, filters, and that every row is accounted for."""

from __future__ import annotations

import gzip
import json

import numpy as np
import pandas as pd
import pytest

from sumo_ridepool.cities.nyc_taxi import (
    DROP_REASONS,
    OUTPUT_COLUMNS,
    ImportWindow,
    TaxiImportOptions,
    detect_format,
    import_trips,
    pickup_completeness,
)

from .conftest import need_geo

SAMPLES = "nyc-taxi-2013-01-samples"
DEBS = "debs2015_sorted_data_2013-01-01_first10004.csv"
FOIL = "trip_data_1_head999_samzrat_1.csv"

# two points in midtown / downtown Manhattan (inside nyc_poly.kml, close to roads)
A = (-73.985130, 40.758896)
B = (-74.005941, 40.712784)


def _poly(data):
    return data / "manhattan-network-wallar" / "nyc_poly.kml"


def _check_counts(res, rows_in):
    c = res.counts
    assert c["rows_in"] == rows_in
    assert set(c["dropped"]) == set(DROP_REASONS)
    assert c["rows_in"] == c["written"] + sum(c["dropped"].values())
    assert c["written"] == len(res.table)
    on_disk = json.loads(res.counts_file.read_text())
    assert on_disk["dropped"] == c["dropped"] and on_disk["written"] == c["written"]


def test_detect_formats(data):
    assert detect_format(data / SAMPLES / DEBS).name == "debs2015"
    f = detect_format(data / SAMPLES / FOIL)
    assert f.name == "foil2013" and f.header and "passengers" in f.columns


def test_debs_counts_add_up(data, manhattan_road, tmp_path):
    need_geo()
    out = tmp_path / "debs.requests.parquet"
    res = import_trips(
        data / SAMPLES / DEBS,
        manhattan_road,
        out,
        window=ImportWindow("2013-01-01 00:00:00", "2013-01-01 00:30:00"),
        options=TaxiImportOptions(polygon=_poly(data), snap_max_m=150),
        progress=False,
    )
    _check_counts(res, 10004)
    c = res.counts
    assert c["dropped"]["outside_window"] > 3000
    assert c["dropped"]["zero_coordinates"] > 0 and c["dropped"]["outside_polygon"] > 0
    assert 4500 < c["written"] < 5100
    t = pd.read_parquet(out)
    assert list(t.columns) == list(OUTPUT_COLUMNS)
    assert t["time_s"].between(0, 1800, inclusive="left").all()
    assert t["time_s"].is_monotonic_increasing
    assert (t["origin_edge"] != t["destination_edge"]).all()
    assert (t["passengers"] == 1).all()  # the DEBS file has no passenger count
    assert out.with_suffix(".counts.json") == res.counts_file


def test_foil_counts_add_up(data, manhattan_road, tmp_path):
    need_geo()
    res = import_trips(
        data / SAMPLES / FOIL,
        manhattan_road,
        tmp_path / "foil.requests.csv",
        window=ImportWindow("2013-01-01", "2013-02-01"),
        options=TaxiImportOptions(polygon=_poly(data)),
        progress=False,
    )
    _check_counts(res, 999)
    assert res.counts["dropped"]["outside_window"] == 0
    assert res.counts["written"] > 600
    t = pd.read_csv(res.out_file, dtype={"origin_edge": str, "destination_edge": str})
    assert t["passengers"].min() >= 1 and t["passengers"].max() > 1  # real passenger counts


def test_table_loads_with_the_project_loader(data, manhattan_road, tmp_path):
    need_geo()
    from sumo_ridepool.requests import load_requests

    res = import_trips(
        data / SAMPLES / FOIL,
        manhattan_road,
        tmp_path / "r.csv",
        window=ImportWindow("2013-01-13", "2013-01-14"),
        options=TaxiImportOptions(polygon=_poly(data)),
        progress=False,
    )
    tab = load_requests(res.out_file, manhattan_road, horizon_s=86400)
    assert len(tab.accepted) == res.counts["written"] and len(tab.refused) == 0


def _rows(kind):
    """(header, rows) of a synthetic file in one of the later TLC layouts."""
    good = [("2013-01-15 13:00:10", "2013-01-15 13:10:00", "2", *A, *B)]
    if kind == "yellow2009":
        header = (
            "vendor_name,Trip_Pickup_DateTime,Trip_Dropoff_DateTime,Passenger_Count,"
            "Trip_Distance,Start_Lon,Start_Lat,Rate_Code,store_and_forward,End_Lon,End_Lat,"
            "Payment_Type,Fare_Amt,surcharge,mta_tax,Tip_Amt,Tolls_Amt,Total_Amt"
        )

        def fmt(pu, do, pax, olon, olat, dlon, dlat):
            return f"VTS,{pu},{do},{pax},1.0,{olon},{olat},,,{dlon},{dlat},CASH,5,0,0.5,0,0,5.5"
    elif kind == "yellow2015":
        header = (
            "VendorID,tpep_pickup_datetime,tpep_dropoff_datetime,passenger_count,"
            "trip_distance,pickup_longitude,pickup_latitude,RatecodeID,store_and_fwd_flag,"
            "dropoff_longitude,dropoff_latitude,payment_type,fare_amount"
        )

        def fmt(pu, do, pax, olon, olat, dlon, dlat):
            return f"2,{pu},{do},{pax},1.0,{olon},{olat},1,N,{dlon},{dlat},1,5"
    elif kind == "green":
        header = (
            "VendorID,lpep_pickup_datetime,Lpep_dropoff_datetime,Store_and_fwd_flag,"
            "RateCodeID,Pickup_longitude,Pickup_latitude,Dropoff_longitude,"
            "Dropoff_latitude,Passenger_count,Trip_distance"
        )

        def fmt(pu, do, pax, olon, olat, dlon, dlat):
            return f"2,{pu},{do},N,1,{olon},{olat},{dlon},{dlat},{pax},1.0"
    else:  # 2013 FOIL with the original leading spaces in the header
        header = (
            "medallion, hack_license, vendor_id, rate_code, store_and_fwd_flag, "
            "pickup_datetime, dropoff_datetime, passenger_count, trip_time_in_secs, "
            "trip_distance, pickup_longitude, pickup_latitude, dropoff_longitude, "
            "dropoff_latitude"
        )

        def fmt(pu, do, pax, olon, olat, dlon, dlat):
            return f"M,H,CMT,1,N,{pu},{do},{pax},590,1.0,{olon},{olat},{dlon},{dlat}"

    rows = [
        fmt(*good[0]),  # written
        fmt("2013-01-15 13:20:00", "2013-01-15 13:30:00", "0", *B, *A),  # written, pax 0->1
        fmt("not a time", "2013-01-15 13:10:00", "1", *A, *B),  # unparseable
        fmt("2013-01-15 13:00:00", "2013-01-15 12:00:00", "1", *A, *B),  # bad_time
        fmt("2013-01-15 14:00:00", "2013-01-15 14:10:00", "1", *A, *B),  # outside_window
        fmt("2013-01-15 13:05:00", "2013-01-15 13:10:00", "1", 0, 0, *B),  # zero_coordinates
        fmt("2013-01-15 13:05:00", "2013-01-15 13:10:00", "1", -73.80, 40.65, *B),  # JFK: polygon
        fmt("2013-01-15 13:05:00", "2013-01-15 13:10:00", "1", *A, *A),  # same_edge
        "this,line,has,too,many,fields," + ",".join(["x"] * 30),  # malformed
    ]
    return header, rows


@pytest.mark.parametrize("kind", ["foil2013", "yellow2009", "yellow2015", "green"])
def test_later_formats_and_every_reason(kind, data, manhattan_road, tmp_path):
    need_geo()
    header, rows = _rows(kind)
    src = tmp_path / f"{kind}.csv.gz"
    with gzip.open(src, "wt") as fh:
        fh.write(header + "\n" + "\n".join(rows) + "\n\n")
    assert detect_format(src).name == kind
    res = import_trips(
        src,
        manhattan_road,
        tmp_path / f"{kind}.parquet",
        window=ImportWindow("2013-01-15 13:00:00", "2013-01-15 14:00:00"),
        options=TaxiImportOptions(polygon=_poly(data)),
        progress=False,
    )
    _check_counts(res, len(rows))
    d = res.counts["dropped"]
    assert res.counts["written"] == 2
    assert d["unparseable"] == 2  # the bad time stamp and the garbage line
    for r in ("bad_time", "outside_window", "zero_coordinates", "outside_polygon", "same_edge"):
        assert d[r] == 1, r
    t = res.table
    assert t["time_s"].tolist() == [10.0, 1200.0]
    assert t["passengers"].tolist() == [2, 1] and res.counts["passengers_clipped_to_1"] == 1


def test_too_far_to_snap(data, manhattan_road, tmp_path):
    need_geo()
    header, rows = _rows("yellow2015")
    src = tmp_path / "far.csv"
    src.write_text(header + "\n" + rows[0] + "\n")
    res = import_trips(
        src,
        manhattan_road,
        tmp_path / "far.requests.csv",
        window=ImportWindow("2013-01-15 13:00", "2013-01-15 14:00"),
        options=TaxiImportOptions(snap_max_m=0.01, allow_empty=True),
        progress=False,
    )
    assert res.counts["dropped"]["too_far_to_snap"] == 1 and res.counts["written"] == 0


def test_empty_window_is_refused_by_default(data, manhattan_road, tmp_path, caplog):
    need_geo()
    header, rows = _rows("yellow2015")
    src = tmp_path / "day.csv"
    src.write_text(header + "\n" + "\n".join(rows[:2]) + "\n")
    out = tmp_path / "empty.requests.csv"
    kw = {"window": ImportWindow("2014-06-01 08:00", "2014-06-01 09:00"), "progress": False}
    with pytest.raises(ValueError, match=r"no trip kept.*build\.window_start.*allow_empty_window"):
        import_trips(src, manhattan_road, out, **kw)
    assert not out.exists()  # nothing written, nothing "ready"
    assert "EMPTY REQUEST WINDOW" in caplog.text
    caplog.clear()
    res = import_trips(src, manhattan_road, out, options=TaxiImportOptions(allow_empty=True), **kw)
    assert res.counts["written"] == 0 and res.counts["dropped"]["outside_window"] == 2
    assert out.is_file() and "EMPTY REQUEST WINDOW" in caplog.text


def test_refuses_zone_id_files_and_garbage(tmp_path):
    z = tmp_path / "zones.csv"
    z.write_text(
        "VendorID,tpep_pickup_datetime,tpep_dropoff_datetime,passenger_count,"
        "trip_distance,RatecodeID,store_and_fwd_flag,PULocationID,DOLocationID\n"
    )
    with pytest.raises(ValueError, match="taxi-zone ids"):
        detect_format(z)
    g = tmp_path / "garbage.csv"
    g.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(ValueError, match="unrecognised"):
        detect_format(g)
    with pytest.raises(FileNotFoundError):
        detect_format(tmp_path / "missing.csv")


def test_bad_window_and_suffix(data, manhattan_road, tmp_path):
    with pytest.raises(ValueError, match="before"):
        import_trips(
            data / SAMPLES / FOIL,
            manhattan_road,
            tmp_path / "x.csv",
            window=ImportWindow("2013-01-02", "2013-01-01"),
        )
    with pytest.raises(ValueError, match=r"\.csv or \.parquet"):
        import_trips(
            data / SAMPLES / FOIL,
            manhattan_road,
            tmp_path / "x.json",
            window=ImportWindow("2013-01-01", "2013-01-02"),
        )


def test_window_and_options_validate():
    w = ImportWindow.of_length("2013-01-01 00:00", 1800)
    assert w.end - w.start == pd.Timedelta(minutes=30)
    assert isinstance(ImportWindow("2013-01-01", "2013-01-02").start, pd.Timestamp)
    with pytest.raises(ValueError, match="before"):
        ImportWindow("", "2013-01-02")  # not a time stamp
    with pytest.raises(ValueError, match="before"):
        ImportWindow.of_length("2013-01-01", 0)
    with pytest.raises(ValueError, match="snap_max_m"):
        TaxiImportOptions(snap_max_m=0)
    with pytest.raises(ValueError, match="snap_max_m"):
        TaxiImportOptions(snap_max_m=float("nan"))
    with pytest.raises(ValueError, match="chunksize"):
        TaxiImportOptions(chunksize=0)


def test_pickup_completeness():
    rng = np.random.default_rng(0)
    pickup = rng.uniform(0, 3000, 20000)
    dur = rng.uniform(0, 1200, 20000)
    keep = pickup + dur < 3000  # a file cut by drop-off time at 3000 s
    df = pickup_completeness(pickup[keep], dur[keep], 3000.0, [1200, 1800, 2400])
    assert df["missing_frac"].iloc[0] == 0.0  # 1200 + 1200 <= 3000: complete
    assert df["missing_frac"].iloc[1] == pytest.approx(0.0, abs=1e-3)
    # [0, 2400): trips picked up at t > 1800 lose durations >= 3000 - t: 1/8 on average
    assert df["missing_frac"].iloc[2] == pytest.approx(600 / 2400 * 0.25, abs=0.01)
