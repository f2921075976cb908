"""Named presets (issue 24 item 5): shipped bundles of settings, sidecar < preset < --set."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import TINY

from sumo_ridepool import preset as presets
from sumo_ridepool.cli import main, parse_args
from sumo_ridepool.config import load_scenario
from sumo_ridepool.errors import ConfigError

#: The settings each shipped preset must hold (docs/fidelity.md §17; the paper's §3 form).
EXPECTED = {
    "anticipation": {"anticipation.technique": "rewards", "anticipation.rate": "gen_b",
                     "anticipation.theta": 1.0, "anticipation.idle_reposition": True,
                     "anticipation.route_rewards": False, "anticipation.value": "deficit",
                     "anticipation.commit_moves": True, "anticipation.hysteresis_usd": 0.1,
                     "anticipation.joint_rebalance": True, "dispatcher.name": "rtv"},
    "paper-ln": {"anticipation.technique": "rewards", "anticipation.rate": "gen_b",
                 "anticipation.node": "ln", "anticipation.theta": 6.0, "dispatcher.name": "rtv"},
}


def test_shipped_presets_hold_the_documented_settings():
    assert presets.available() == sorted(EXPECTED)
    for name, want in EXPECTED.items():
        p = presets.load_preset(name)
        assert dict(p.items()) == want
        assert p.description


def test_presets_command_lists_every_preset_with_its_settings(capsys):
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    for name, want in EXPECTED.items():
        assert f"{name}: " in out
        for key, value in want.items():
            assert f"    {key} = {json.dumps(value)}" in out


def test_order_sidecar_then_preset_then_set(tiny_dir):
    cfg = tiny_dir / "default.sumocfg"
    plain = load_scenario(cfg, TINY)
    assert plain.st.dispatcher.name == "greedy" and plain.preset == ""  # the sidecar's
    scn = load_scenario(cfg, TINY, preset="anticipation")
    a = scn.st.anticipation
    assert scn.st.dispatcher.name == "rtv"  # the preset beats the sidecar
    assert (a.technique, a.rate, a.theta, a.idle_reposition, a.route_rewards, a.value) == (
        "rewards", "gen_b", 1.0, True, False, "deficit")
    assert scn.preset == "anticipation"
    assert scn.st.fleet.size == 4  # what the preset does not set stays the sidecar's/--set's
    # --set beats the preset, wherever preset= stands among the overrides
    scn = load_scenario(cfg, ["theta=2.5", *TINY, "preset=anticipation"])
    assert scn.st.anticipation.theta == 2.5 and scn.st.anticipation.value == "deficit"
    assert scn.preset == "anticipation"
    assert "anticipation.value" not in scn.overridden  # a preset key is not a --set one
    with pytest.raises(ConfigError, match="more than one preset"):
        load_scenario(cfg, ["preset=paper-ln"], preset="anticipation")
    with pytest.raises(ConfigError, match=r"unknown preset 'nope'.*anticipation, paper-ln"):
        load_scenario(cfg, TINY, preset="nope")


def test_an_error_set_over_a_preset_names_the_set(tiny_dir):
    with pytest.raises(ConfigError, match=r"--set anticipation.theta=-1.*theta"):
        load_scenario(tiny_dir / "default.sumocfg", [*TINY, "anticipation.theta=-1"],
                      preset="paper-ln")


@pytest.mark.parametrize(("text", "match"), [
    ('[anticipation]\ntheta = -1.0\n', r"anticipation.theta = -1.0 is not allowed"),
    ('[anticipation]\nthetaa = 1.0\n', r"unknown key\(s\) anticipation.thetaa"),
    ('[anticipation]\ntheta = "big"\n', r"anticipation.theta must be int or float"),
    ('[anticipation]\ntechnique = "rewards"\n', r"needs dispatcher.name = 'rtv'"),
    ('[preset]\ncolour = "red"\n', r"\[preset\] must be a table with only the key description"),
    ('[anticipation\n', r"invalid TOML"),
])
def test_a_bad_preset_file_names_the_file_and_the_key(tmp_path, text, match):
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(ConfigError, match=match) as exc:
        presets.load_preset("bad", tmp_path)
    assert str(tmp_path / "bad.toml") in str(exc.value)


def test_run_with_a_preset_through_the_cli_records_it(tiny_dir, tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "sumo_ridepool", str(tiny_dir / "default.sumocfg"), "--quiet",
           "--out", str(out), "--preset", "anticipation"]
    # regions of 60 s and a tight wait on the tiny grid, so that some vehicle is short somewhere
    for s in [*TINY, "scenario.mover=python", "scenario.horizon_s=600",
              "anticipation.deficit_zone_s=60", "fleet.size=6", "constraints.omega_w_s=40"]:
        cmd += ["--set", s]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
    kpis = json.loads(proc.stdout)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["preset"] == "anticipation"
    assert summary["anticipation"] == "rewards"
    ant = summary["settings"]["anticipation"]
    assert ant["value"] == "deficit" and ant["idle_reposition"] is True
    assert summary["settings"]["dispatcher"]["name"] == "rtv"
    assert kpis["requests"] == kpis["served"] + kpis["rejected"] + kpis["open"]
    # the moves of idle repositioning, counted apart (issue 24 item 2: counting only)
    import pandas as pd

    epochs = pd.read_parquet(out / "epochs.parquet")
    vehicles = pd.read_parquet(out / "vehicles.parquet")
    assert summary["reposition_moves"] >= 1
    assert epochs["reposition_moves"].sum() == summary["reposition_moves"]
    assert epochs["reposition_retargets"].sum() == summary["reposition_retargets"]
    # every move or re-target is an order of the dispatcher, not every order is one of them
    orders = epochs["repositioned"].sum()
    assert summary["reposition_moves"] + summary["reposition_retargets"] <= orders
    assert summary["reposition_vh_h"] == pytest.approx(vehicles["repositioning_s"].sum() / 3600)
    assert 0 < summary["reposition_vh_h"] <= summary["vht_h"]
    # by kind: the rebalancer's and the anticipatory moves add up to the totals
    for what in ("moves", "retargets"):
        assert (summary[f"reposition_{what}_rebalance"] + summary[f"reposition_{what}_anticipatory"]
                == summary[f"reposition_{what}"])
    assert summary["reposition_moves_anticipatory"] >= 1
    assert (summary["reposition_vh_h_rebalance"] + summary["reposition_vh_h_anticipatory"]
            == pytest.approx(summary["reposition_vh_h"]))


def test_an_unknown_preset_is_one_error_line(tiny_dir, tmp_path):
    cmd = [sys.executable, "-m", "sumo_ridepool", str(tiny_dir / "default.sumocfg"), "--quiet",
           "--out", str(tmp_path / "run"), "--preset", "fastest"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith("error: unknown preset 'fastest'")
    assert not (tmp_path / "run").exists()


def test_sweep_preset_is_under_the_grid(tiny_dir, tmp_path):
    from sumo_ridepool.batch.sweep import config_from_args

    cfg = tiny_dir / "default.sumocfg"
    args = parse_args(["sweep", str(cfg), "--preset", "paper-ln", "--grid", "theta=0.5,6.0",
                       "--out", str(tmp_path / "sw"), *[a for s in TINY for a in ("--set", s)]])
    sweep = config_from_args(args)
    specs = sweep.grid.runs()
    assert [s.overrides[0] for s in specs] == ["preset=paper-ln"] * len(specs)
    thetas = set()
    for spec in specs:
        scn = load_scenario(cfg, spec.overrides)  # what a run of the sweep loads
        assert scn.preset == "paper-ln" and scn.st.anticipation.rate == "gen_b"
        thetas.add(scn.st.anticipation.theta)
    assert thetas == {0.5, 6.0}  # the grid beats the preset


def test_sweep_can_compare_presets(tiny_dir, tmp_path):
    from sumo_ridepool.batch.sweep import config_from_args

    cfg = tiny_dir / "default.sumocfg"
    args = parse_args(["sweep", str(cfg), "--grid", "preset=anticipation,paper-ln",
                       "--seeds", "1", "--out", str(tmp_path / "sw"),
                       *[a for s in TINY for a in ("--set", s)]])
    got = {load_scenario(cfg, s.overrides).st.anticipation.value
           for s in config_from_args(args).grid.runs()}
    assert got == {"deficit", "rate"}


def test_api_takes_a_preset(tiny_dir, tmp_path):
    from sumo_ridepool.api import _scenario

    scn = _scenario(Path(tiny_dir / "default.sumocfg"), TINY, "paper-ln")
    assert scn.preset == "paper-ln" and scn.st.anticipation.theta == 6.0


def test_a_move_is_counted_once_and_a_re_target_apart():
    from sumo_ridepool.simulation import Simulation, _Vehicle

    sim = Simulation.__new__(Simulation)  # only the bookkeeping of _count_move
    keys = [f"reposition_{w}{k}" for w in ("moves", "retargets")
            for k in ("", "_rebalance", "_anticipatory")]
    sim.epoch_moves = dict.fromkeys(keys, 0)
    idle, driving = _Vehicle(3), _Vehicle(3, repositioning=True, target=7)
    sim._count_move(idle, 5)      # an idle vehicle sent off: a new move
    sim._count_move(driving, 7)   # the same target again: the same move
    sim._count_move(driving, 9, "anticipatory")   # sent elsewhere while driving: a re-target
    sim._count_move(idle, None)   # no repositioning order
    sim._count_move(idle, 4, "nonsense")  # an unknown kind counts as the rebalancer's
    assert sim.epoch_moves == {
        "reposition_moves": 2, "reposition_moves_rebalance": 2, "reposition_moves_anticipatory": 0,
        "reposition_retargets": 1, "reposition_retargets_rebalance": 0,
        "reposition_retargets_anticipatory": 1}
