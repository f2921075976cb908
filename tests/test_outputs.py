"""EpochWriter appends row groups (issue 15) and keeps stats that appear late; strict JSON."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from sumo_ridepool.outputs import EpochWriter, write_json


def test_epoch_writer_appends_row_groups_and_keeps_late_stats(tmp_path):
    path = tmp_path / "epochs.parquet"
    w = EpochWriter(path)
    for k in range(1, 4):
        w.add({"epoch": k, "time_s": 60.0 * k, "d_ilp_status": "optimal", "d_n": k})
    w.flush()
    for k in range(4, 6):  # a stat that was not there at the first flush, a type change
        w.add({"epoch": k, "time_s": 60.0 * k, "d_ilp_status": "time limit", "d_n": "many",
               "d_n_trips_3": 7})
    w.flush()
    w.add({"epoch": 6, "time_s": 360.0, "d_n": np.int64(2)})
    # before close (a kill -9 here): every flushed epoch is readable from the parts
    parts = pd.read_parquet(tmp_path / "epochs.parts")
    assert parts["epoch"].tolist() == [1, 2, 3, 4, 5] and not path.exists()
    w.close()
    assert not (tmp_path / "epochs.parts").exists()
    f = pq.ParquetFile(path)
    assert f.metadata.num_row_groups == 3  # appended, never rewritten
    df = f.read().to_pandas()
    assert df["epoch"].tolist() == [1, 2, 3, 4, 5, 6]
    assert df["d_n"].tolist()[:3] == [1.0, 2.0, 3.0] and df["d_n"].tolist()[5] == 2.0
    extra = [json.loads(x) if x else {} for x in df["extra"]]
    assert extra[3] == {"d_n": "many", "d_n_trips_3": 7} and extra[0] == {}
    assert df["d_ilp_status"].tolist()[3] == "time limit"


def test_empty_epoch_writer_leaves_a_readable_table(tmp_path):
    w = EpochWriter(tmp_path / "e.parquet")
    w.close()
    assert pq.read_table(tmp_path / "e.parquet").num_rows == 0


def test_write_json_is_strict(tmp_path):
    write_json({"a": math.nan, "b": [np.float64(math.inf), 1], "c": np.int64(3)},
               tmp_path / "s.json")
    text = (tmp_path / "s.json").read_text()
    assert json.loads(text) == {"a": None, "b": [None, 1], "c": 3} and "NaN" not in text


def _tables():
    req = pd.DataFrame({
        "status": ["served", "served", "rejected", "open"],
        "wait_s": [60.0, 120.0, np.nan, np.nan],
        "detour_s": [30.0, 0.0, np.nan, np.nan],
    })
    veh = pd.DataFrame({"vht_h": [0.5, 1.5], "distance_m": [1000.0, 2500.0]})
    return req, veh


def test_aposteriori_cost_is_users_cost_plus_rejections_plus_operator_vht():
    """Eq. 5: Σ_served (p_w·wait + p_v·detour) + p_KO·rejected + p_O·VHT, each term checked."""
    from sumo_ridepool.costs import CostParams
    from sumo_ridepool.outputs import summarize

    req, veh = _tables()
    costs = CostParams(p_w=3600.0, p_v=7200.0, p_o=10.0, p_ko=100.0)  # $/s: 1, 2; $/h: 10
    s = summarize(req, veh, costs, refused_rows=0, omega_w=300.0, omega_d=600.0)
    users = 1.0 * (60 + 120) + 2.0 * (30 + 0)
    assert s["vht_h"] == 2.0
    assert s["aposteriori_cost"] == users + 100.0 * 1 + 10.0 * 2.0
    assert s["users_cost"] == (users + 100.0) / 4
    # the operator term alone: p_O doubles -> + p_O·VHT, the users' cost is unchanged
    s2 = summarize(req, veh, CostParams(p_w=3600.0, p_v=7200.0, p_o=20.0, p_ko=100.0),
                   refused_rows=0, omega_w=300.0, omega_d=600.0)
    assert s2["aposteriori_cost"] - s["aposteriori_cost"] == 10.0 * 2.0
    assert s2["users_cost"] == s["users_cost"]
    assert s["mean_wait_s"] == 90.0 and s["mean_detour_s"] == 15.0 and s["distance_km"] == 3.5
