"""Regression tests of issue 11: each defect found by the fuzz/fault campaign, on real runs."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import TINY, sets

from sumo_ridepool import replay as rp
from sumo_ridepool.cli import main
from sumo_ridepool.compose import run_scenario
from sumo_ridepool.config import ConfigError, load_scenario
from sumo_ridepool.network import cache_dir, load_network
from sumo_ridepool.requests import load_requests

PY = ["scenario.mover=python"]


@pytest.fixture(scope="module")
def sumo_run(tiny_dir, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("hrun")
    scn = load_scenario(tiny_dir / "default.sumocfg", [*TINY, "fleet.size=2"])
    s = run_scenario(scn, out, progress=False)
    assert s["status"] == "complete"
    return out


# ---------------------------------------------------------------- 1 replay allow-list
def test_replay_refuses_calls_outside_the_allow_list(sumo_run, tmp_path):
    log = tmp_path / "commands.jsonl"
    marker = tmp_path / "pwned"
    log.write_text(json.dumps([0.0, "os", "system", [f"touch {marker}"]]) + "\n")
    with pytest.raises(ValueError, match=r"commands.jsonl:1: call os.system is not one"):
        rp.read_commands(log)
    # a real run dir whose log gets a hostile line: replay refuses before starting SUMO
    lines = (sumo_run / "commands.jsonl").read_text().splitlines()
    bad = tmp_path / "bad"
    bad.mkdir()
    for f in ("summary.json",):
        (bad / f).write_text((sumo_run / f).read_text())
    (bad / "commands.jsonl").write_text(
        "\n".join(
            [*lines[:3], json.dumps([1.0, "simulation", "saveState", ["/tmp/x"]]), *lines[3:]]
        )
        + "\n"
    )
    with pytest.raises(ValueError, match=r":4: call simulation\.saveState"):
        rp.replay(bad, tmp_path / "rep", gui=False, progress=False)
    assert not marker.exists()


def test_replay_checks_argument_types_and_vehicle_ids(tmp_path):
    log = tmp_path / "commands.jsonl"
    head = ('[0.0, "route", "add", ["r", ["e"]]]\n'
            '[0.0, "vehicle", "add", ["rp0", "r", "t", "0", "best", "stop", "0"]]\n')
    log.write_text(head + '[1.0, "vehicle", "setColor", ["rp0", [1, 2, 3, 999]]]\n')
    with pytest.raises(ValueError, match=r":3: arguments of vehicle\.setColor"):
        rp.read_commands(log)
    log.write_text(head + '[1.0, "vehicle", "resume", ["ghost"]]\n')
    with pytest.raises(ValueError, match=":3: unknown vehicle id 'ghost'"):
        rp.read_commands(log)
    log.write_bytes(head.encode() + b'[1.0, "vehicle", "resume", ["\xff"]]\n')
    with pytest.raises(ValueError, match=":3: not UTF-8"):
        rp.read_commands(log)


def test_every_logged_call_is_allowed(sumo_run):
    cmds = rp.read_commands(sumo_run / "commands.jsonl")  # raises on anything not allowed
    assert len(cmds) > 20


def test_replay_of_an_edited_log_says_so(sumo_run, tmp_path, capsys):
    import argparse
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(sumo_run, copy)
    lines = (copy / "commands.jsonl").read_text().splitlines()
    kept = [ln for ln in lines if '"setColor"' not in ln]
    (copy / "commands.jsonl").write_text("\n".join(kept) + "\n")
    ns = argparse.Namespace(run_dir=copy, headless=True, screenshot=None, at=None,
                            out=tmp_path / "rep", display=None, window_size="1280,800",
                            exaggeration=None, delay=0.0, quiet=True)
    assert rp.run(ns) == 1
    out = capsys.readouterr().out
    assert "changed after the run" in out and "as in the run" not in out


# ---------------------------------------------------------------- issue 15: portable runs
def test_a_copied_run_directory_replays(sumo_run, tmp_path):
    import shutil

    moved = tmp_path / "elsewhere" / "run"
    shutil.copytree(sumo_run, moved)
    summary = json.loads((moved / "summary.json").read_text())
    summary["sumocfg"] = "/nonexistent/scenario.sumocfg"  # the original is gone
    (moved / "summary.json").write_text(json.dumps(summary))
    res = rp.replay(moved, tmp_path / "rep", gui=False, progress=False)
    assert res.log_intact is True
    cmp = rp.compare_outputs(moved, tmp_path / "rep")
    assert cmp["stops"] > 10 and cmp["stops_differ"] == 0 and cmp["tripinfo_differ"] == 0


def test_sumo_seed_follows_the_scenario_seed(sumo_run, tiny, tmp_path):
    a = json.loads((sumo_run / "summary.json").read_text())
    b = run_scenario(
        tiny(
            "fleet.size=2",
            "scenario.seed=2",
            "scenario.horizon_s=120",
            "build.window_s=120",
            "scenario.drain_s=0",
        ),
        tmp_path / "b",
        progress=False,
    )
    assert a["sumo_seed"] != b["sumo_seed"]
    assert f"--seed {b['sumo_seed']}" in " ".join(
        rp.sumo_command(b, tmp_path / "x", gui=False, run_dir=tmp_path / "b"))
    interactive = rp.sumo_command(b, tmp_path / "x", gui=True, run_dir=tmp_path / "b",
                                  quit_on_end=False)
    assert "--quit-on-end" not in interactive  # the GUI replay stays open at the end


# ---------------------------------------------------------------- 2 passengers, capacity
def test_huge_and_infinite_passengers_are_refused(tiny, tmp_path):
    scn = tiny(*PY)
    from sumo_ridepool.compose import prepare

    prepare(scn, progress=False)
    net = load_network(scn.net_file)
    e = net.largest_scc_edges()[:2]
    a, b = net.edge_ids[e[0]], net.edge_ids[e[1]]
    vals = ["inf", "1e400", "99999999999999999999", "-3", "2.5", "nan", "0", "2", "2.0", "x"]
    df = pd.DataFrame({"id": [f"r{k}" for k in range(len(vals))], "time_s": "10",
                       "origin_edge": a, "destination_edge": b, "passengers": vals})
    f = tmp_path / "pax.csv"
    df.to_csv(f, index=False)
    t = load_requests(f, net, horizon_s=900, max_passengers=3)
    assert sorted(t.accepted["id"]) == ["r7", "r8"]
    assert (t.accepted["passengers"] == 2).all()
    assert set(t.refused["reason"]) == {"unparseable"}
    assert len(t.refused) == len(vals) - 2


def test_capacity_is_counted_from_real_loads(tiny, tmp_path):
    s = run_scenario(tiny(*PY), tmp_path / "r", progress=False)
    from sumo_ridepool.outputs import onboard_profile

    req = pd.read_parquet(tmp_path / "r" / "requests.parquet")
    prof = onboard_profile(req)
    assert len(prof) == int(req["t_pickup"].notna().sum()) >= s["served"] > 0  # one per pickup
    assert s["max_onboard"] == int(prof["load"].max()) <= 3
    assert s["capacity_violations"] == 0
    # the count does not trust the plan: a forged table with 5 on board is counted
    forged = req.copy()
    served = forged[forged["status"] == "served"].index[:1]
    forged.loc[served, "passengers"] = 5
    assert (onboard_profile(forged)["load"] > 3).sum() >= 1


# ---------------------------------------------------------------- 3 cache
@pytest.mark.parametrize("damage", ["truncate", "garbage", "zero_times"])
def test_a_corrupt_or_wrong_cache_is_rebuilt_with_a_warning(tiny, damage, caplog, tmp_path,
                                                             monkeypatch):
    scn = tiny()
    from sumo_ridepool.compose import prepare

    prepare(scn, progress=False)
    monkeypatch.setenv("SUMO_RIDEPOOL_CACHE", str(tmp_path / "cache"))
    good = load_network(scn.net_file)
    (f,) = cache_dir().glob("net-*.npz")
    raw = f.read_bytes()
    if damage == "truncate":
        f.write_bytes(raw[: len(raw) // 2])
    elif damage == "garbage":
        f.write_bytes(b"PK\x03\x04" + os.urandom(200))
    else:
        with np.load(f) as z:
            arrays = {k: z[k] for k in z.files}
        arrays["times"] = np.zeros_like(arrays["times"])
        np.savez(f.with_suffix(".x.npz"), **arrays)
        f.with_suffix(".x.npz").replace(f)
    caplog.set_level("WARNING")
    net = load_network(scn.net_file)
    assert "rebuilding the network cache" in caplog.text
    np.testing.assert_array_equal(net.times, good.times)
    assert load_network(scn.net_file).times.max() > 0  # the rebuilt cache is good


# ---------------------------------------------------------------- 4 missing paths
def test_a_mistyped_request_file_is_an_error_not_synthetic_demand(tiny_dir, tmp_path, capsys):
    typo = tmp_path / "defualt.requests.csv"
    code = main([str(tiny_dir / "default.sumocfg"), *sets(TINY),
                 "--set", f'requests.file="{typo}"', "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "requests.file" in err and "does not exist" in err
    assert not typo.exists()


def test_builtin_recipe_does_not_generate_a_foreign_net(tiny_dir, tmp_path):
    (tmp_path / "x.toml").write_text((tiny_dir / "default.toml").read_text())
    (tmp_path / "x.sumocfg").write_text(
        (tiny_dir / "default.sumocfg").read_text().replace("default.net.xml", "typo.net.xml"))
    from sumo_ridepool.compose import prepare

    with pytest.raises(ConfigError, match=r"typo\.net\.xml does not exist"):
        prepare(load_scenario(tmp_path / "x.sumocfg"), progress=False)
    assert not (tmp_path / "typo.net.xml").exists()


# ---------------------------------------------------------------- 5 --out reuse
def test_non_empty_out_is_refused_unless_overwrite(tiny, tmp_path):
    out = tmp_path / "run"
    run_scenario(tiny(*PY), out, progress=False)
    (out / "commands.jsonl").write_text("stale\n")
    with pytest.raises(ConfigError, match=r"not empty.*--overwrite"):
        run_scenario(tiny(*PY), out, progress=False)
    s = run_scenario(tiny(*PY), out, progress=False, overwrite=True)
    assert s["status"] == "complete" and not (out / "commands.jsonl").exists()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="not run outputs"):
        run_scenario(tiny(*PY), out, progress=False, overwrite=True)
    assert (out / "notes.txt").read_text() == "mine"
    assert not (out / ".lock").exists()


# ---------------------------------------------------------------- 6 δ and times
@pytest.mark.parametrize(("override", "pattern"), [
    ("constraints.delta_s=inf", "finite"), ("constraints.delta_s=1e9", "more than"),
    ("constraints.delta_s=1e-9", "at least"), ("constraints.delta_s=901", "longer than"),
    ("scenario.horizon_s=nan", "finite"), ("constraints.pickup_slack_s=300", "less than"),
])
def test_delta_and_times_are_validated_against_each_other(tiny, override, pattern):
    with pytest.raises(ConfigError, match=pattern) as err:
        tiny(override)
    assert f"--set {override}" in str(err.value)


def test_requests_before_the_end_are_always_dispatched(tiny, tmp_path):
    # δ = 70 does not divide the 900 s horizon and there is no drain
    s = run_scenario(tiny(*PY, "constraints.delta_s=70", "scenario.drain_s=0"), tmp_path / "r",
                     progress=False)
    req = pd.read_parquet(tmp_path / "r" / "requests.parquet")
    late = req[req["time_s"] >= 840]
    # every one of them was offered to the dispatcher: assigned or rejected, none left unseen
    assert len(late) > 0 and (late["t_assigned"].notna() | (late["status"] == "rejected")).all()
    ep = pd.read_parquet(tmp_path / "r" / "epochs.parquet")
    assert ep["time_s"].max() >= 900 and ep["new"].sum() == s["requests"]


# ---------------------------------------------------------------- 8 smaller ones
def test_null_ids_and_edges_in_parquet_are_refused(tiny, tmp_path):
    scn = tiny()
    from sumo_ridepool.compose import prepare

    prepare(scn, progress=False)
    net = load_network(scn.net_file)
    e = net.largest_scc_edges()[:2]
    a, b = net.edge_ids[e[0]], net.edge_ids[e[1]]
    df = pd.DataFrame({"id": ["r0", None, "r2"], "time_s": [1.0, 2.0, 3.0],
                       "origin_edge": [a, a, None], "destination_edge": [b, b, b]})
    f = tmp_path / "nulls.parquet"
    df.to_parquet(f)
    t = load_requests(f, net, horizon_s=900)
    assert list(t.accepted["id"]) == ["r0"]
    assert sorted(t.refused["reason"]) == ["missing_field", "missing_field"]


def test_decoding_errors_name_the_line(tiny, tmp_path):
    from sumo_ridepool.compose import prepare

    scn = tiny()
    prepare(scn, progress=False)
    net = load_network(scn.net_file)
    f = tmp_path / "bad.csv"
    f.write_bytes(b"id,time_s,origin_edge,destination_edge\nr0,1,a,b\nr1,2,\xff\xfe,b\n")
    with pytest.raises(ValueError, match=r"bad.csv:3: not UTF-8"):
        load_requests(f, net, horizon_s=900)
    side = tmp_path / "s.toml"
    side.write_bytes(b"[scenario]\nname = 'x'\n# \xff\n")
    (tmp_path / "s.sumocfg").write_text(scn.sumocfg.read_text())
    with pytest.raises(ConfigError, match=r"s.toml:3: not UTF-8"):
        load_scenario(tmp_path / "s.sumocfg")


def test_bad_step_length_names_the_file(tiny_dir, tmp_path):
    (tmp_path / "s.toml").write_text((tiny_dir / "default.toml").read_text())
    (tmp_path / "s.sumocfg").write_text((tiny_dir / "default.sumocfg").read_text().replace(
        '<step-length value="1"/>', '<step-length value="one"/>'))
    with pytest.raises(ConfigError, match=r"s.sumocfg: <step-length value='one'>"):
        load_scenario(tmp_path / "s.sumocfg")


def test_summary_is_strict_json_when_nothing_is_served(tiny, tmp_path):
    s = run_scenario(tiny(*PY, "constraints.omega_w_s=1", "constraints.omega_d_s=1",
                           "constraints.pickup_slack_s=0"),
                     tmp_path / "r", progress=False)
    assert s["served"] == 0
    text = (tmp_path / "r" / "summary.json").read_text()
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in summary.json"))
    assert data["mean_wait_s"] is None and data["status"] == "complete"


def test_read_only_out_is_a_clear_error(tiny, tmp_path, capsys):
    if os.geteuid() == 0:
        pytest.skip("root ignores directory permissions; the read-only case cannot be made")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        code = main([str(tiny().sumocfg), "--out", str(ro / "run"), "--quiet"])
    finally:
        ro.chmod(0o700)
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and "ro" in err
