"""EpochWriter appends row groups (issue 15) and keeps stats that appear late; strict JSON."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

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


def test_every_summary_kpi_of_known_tables():
    """Each KPI of summarize on hand-made tables (kills the mutation survivors of
    docs/reliability.md: key names, window margins, p95, rates, the empty cases)."""
    from sumo_ridepool.costs import CostParams
    from sumo_ridepool.outputs import summarize

    w = [10.0, 20.0, 300.0 + 5e-7, 300.0 + 2e-6, 50.0, 50.0]  # at Ω_w: only the 4th violates
    d = [0.0, 5.0, 0.0, 0.0, 553.0, 550.0]  # delays 603 (a violation) and exactly Ω_d (not)
    req = pd.DataFrame({
        "status": ["served"] * 6 + ["rejected"] * 2 + ["open"] * 3,
        "wait_s": w + [np.nan] * 5, "detour_s": d + [np.nan] * 5,
    })
    veh = pd.DataFrame({"vht_h": [1.0, 2.0, 0.5], "distance_m": [100.0, 200.0, 700.0]})
    costs = CostParams(p_w=3600.0, p_v=3600.0, p_o=1.0, p_ko=10.0)
    s = summarize(req, veh, costs, refused_rows=4, omega_w=300.0, omega_d=600.0)
    delay = np.array(w) + np.array(d)
    expect = {
        "requests": 11, "served": 6, "rejected": 2, "open": 3, "refused_rows": 4,
        "rejection_rate": 2 / 11, "mean_wait_s": float(np.mean(w)),
        "mean_detour_s": float(np.mean(d)), "mean_delay_s": float(np.mean(delay)),
        "p95_wait_s": float(np.percentile(w, 95)), "vht_h": 3.5, "distance_km": 1.0,
        "wait_violations": 1, "delay_violations": 1,
        "max_wait_excess_s": pytest.approx(2e-6, abs=1e-9), "max_delay_excess_s": 3.0,
    }
    for key, value in expect.items():
        assert s[key] == value, key
    users = sum(w) + sum(d)
    assert s["users_cost"] == pytest.approx((users + 10.0 * 2) / 11)
    assert s["aposteriori_cost"] == pytest.approx(users + 10.0 * 2 + 1.0 * 3.5)
    assert s["p95_wait_s"] != float(np.percentile(w, 96))
    # nothing served: means and p95 are NaN, excesses 0; no vehicles: VHT and km 0
    none = summarize(req[req["status"] != "served"], veh.iloc[:0], costs, refused_rows=0,
                     omega_w=300.0, omega_d=600.0)
    assert math.isnan(none["mean_wait_s"]) and math.isnan(none["p95_wait_s"])
    assert none["max_wait_excess_s"] == 0.0 and none["max_delay_excess_s"] == 0.0
    assert none["vht_h"] == 0.0 and none["distance_km"] == 0.0 and none["served"] == 0
    assert none["rejection_rate"] == 0.4 and none["wait_violations"] == 0
    assert none["delay_violations"] == 0
    empty = summarize(req.iloc[:0], veh, costs, refused_rows=0, omega_w=300.0, omega_d=600.0)
    assert math.isnan(empty["rejection_rate"]) and math.isnan(empty["users_cost"])
    assert empty["aposteriori_cost"] == pytest.approx(3.5)


def test_margins_empty_profiles_and_an_epoch_table_without_epochs(tmp_path):
    """mutmut (issue 23, second run): a delay 0.5 s over Ω_d counted with a 1-s margin, the
    columns of an empty on-board profile, the epoch table of a run with no epoch."""
    from sumo_ridepool.costs import CostParams
    from sumo_ridepool.outputs import EpochWriter, onboard_profile, summarize

    req = pd.DataFrame({"status": ["served", "served"], "wait_s": [100.0, 100.0],
                        "detour_s": [500.5, 500.0]})  # delays Ω_d + 0.5 s and exactly Ω_d
    s = summarize(req, pd.DataFrame({"vht_h": [1.0], "distance_m": [1.0]}), CostParams(),
                  refused_rows=0, omega_w=300.0, omega_d=600.0)
    assert s["delay_violations"] == 1 and s["max_delay_excess_s"] == pytest.approx(0.5)
    empty = onboard_profile(pd.DataFrame({"t_pickup": [np.nan], "vehicle": [-1],
                                          "passengers": [1], "t_dropoff": [np.nan]}))
    assert list(empty.columns) == ["vehicle", "time_s", "load"] and empty.empty
    w = EpochWriter(tmp_path / "epochs.parquet")
    w.close()
    table = pd.read_parquet(tmp_path / "epochs.parquet")
    assert list(table.columns) == ["epoch"] and str(table["epoch"].dtype) == "int64"


def test_a_failed_write_names_its_file_and_leaves_no_temporary(tmp_path):
    """write_table, write_json and EpochWriter.flush: the OSError names the file that could
    not be written (not the temporary beside it), and the temporary is gone (a target that
    is a non-empty folder makes the atomic rename fail, as a read-only folder would)."""
    from sumo_ridepool.outputs import write_table

    for name, write in (("t.parquet", lambda p: write_table(pd.DataFrame({"a": [1]}), p)),
                        ("s.json", lambda p: write_json({"a": 1}, p))):
        target = tmp_path / name
        (target / "keep").mkdir(parents=True)
        with pytest.raises(OSError, match=f"could not write {target} ") as err:
            write(target)
        assert ".tmp" not in str(err.value)
        assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(name[0])) == [name]
    ep = EpochWriter(tmp_path / "epochs.parquet")
    part = ep.parts / "part-00000.parquet"
    (part / "keep").mkdir(parents=True)
    ep.add({"epoch": 0, "t": 1.0})
    with pytest.raises(OSError, match=f"could not write {part} ") as err:
        ep.flush()
    assert ".tmp" not in str(err.value)
    assert sorted(p.name for p in ep.parts.iterdir()) == ["part-00000.parquet"]


def test_strict_json_names_what_it_cannot_write():
    from sumo_ridepool.outputs import strict_json

    assert strict_json({"a": np.float32(1.5), "b": [np.int64(2), np.bool_(True)],
                        "c": float("nan"), 3: None}) == {"a": 1.5, "b": [2, True],
                                                          "c": None, "3": None}
    with pytest.raises(TypeError, match=r"^cannot write complex to JSON$"):
        strict_json({"x": [1j]})
    with pytest.raises(TypeError, match=r"^cannot write set to JSON$"):
        strict_json({1, 2})
