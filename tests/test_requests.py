"""Request tables: every bad row is refused with its reason, nothing is lost."""

from __future__ import annotations

import pandas as pd
import pytest

from sumo_ridepool.compose import prepare
from sumo_ridepool.network import load_network
from sumo_ridepool.requests import load_requests


@pytest.fixture
def net(tiny):
    scn = tiny()
    prepare(scn, progress=False)
    return load_network(scn.net_file)


def test_bad_rows_are_refused_with_reasons(net, tmp_path):
    e = net.edge_ids
    rows = [
        ("ok1", "5", e[0], e[10], "1"),
        ("badtime", "soon", e[0], e[10], "1"),
        ("nan", "nan", e[0], e[10], "1"),
        ("late", "99999", e[0], e[10], "1"),
        ("neg", "-1", e[0], e[10], "1"),
        ("noedge", "5", "ZZZ", e[10], "1"),
        ("same", "5", e[3], e[3], "1"),
        ("ok1", "6", e[1], e[11], "1"),
        ("", "6", e[1], e[11], "1"),
        ("pax", "6", e[1], e[11], "x"),
        ("big", "6", e[1], e[11], "9"),
        ("ok2", "7", e[2], e[12], "2"),
    ]
    path = tmp_path / "r.csv"
    pd.DataFrame(
        rows, columns=["id", "time_s", "origin_edge", "destination_edge", "passengers"]
    ).to_csv(path, index=False)
    t = load_requests(path, net, horizon_s=3600, max_passengers=3)
    assert list(t.accepted["id"]) == ["ok1", "ok2"]
    reasons = dict(zip(t.refused["id"], t.refused["reason"], strict=True))
    assert reasons == {
        "badtime": "unparseable",
        "nan": "unparseable",
        "late": "outside_horizon",
        "neg": "outside_horizon",
        "noedge": "unknown_edge",
        "same": "same_origin_destination",
        "ok1": "duplicate_id",
        "": "missing_field",
        "pax": "unparseable",
        "big": "too_many_passengers",
    }
    assert len(t.accepted) + len(t.refused) == len(rows)
    assert t.accepted["direct_s"].gt(0).all()


def test_missing_columns_and_files(net, tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("id,origin_edge\n1,a\n")
    with pytest.raises(ValueError, match="missing column"):
        load_requests(p, net, horizon_s=10)
    with pytest.raises(FileNotFoundError, match="request file not found"):
        load_requests(tmp_path / "none.csv", net, horizon_s=10)


def test_coordinates_need_a_geo_net(net, tmp_path):
    p = tmp_path / "ll.csv"
    p.write_text("id,time_s,origin_lon,origin_lat,destination_lon,destination_lat\n1,1,0,0,1,1\n2,1,bad,1,1,1\n")
    # zero and unparseable coordinates are refused before snapping is needed
    t = load_requests(p, net, horizon_s=10)
    assert sorted(t.refused["reason"]) == ["outside_net", "unparseable"]
