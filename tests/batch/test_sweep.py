"""Sweeps of tiny runs on a Dask LocalCluster: table, restart, failures, isolation."""

from __future__ import annotations

import argparse
import json

import pandas as pd
import pytest
from conftest import TINY  # the top-level tests/conftest.py

from sumo_ridepool.batch import sweep as sweep_mod
from sumo_ridepool.batch.grid import Grid
from sumo_ridepool.batch.sweep import SweepConfig, execute_run, run_sweep

PY = [*TINY, "scenario.mover=python"]


def _cfg(tiny_dir, out, axes, base=PY, **kw):
    g = Grid(base=list(base))
    for a in axes:
        g.add_grid_text(a)
    return SweepConfig(tiny_dir / "default.sumocfg", out, g, progress=False, **kw)


def test_2x2_sweep_table_and_restart(tiny_dir, tmp_path):
    """Default execution: LocalCluster, 2 workers, a fresh subprocess per run."""
    cfg = _cfg(tiny_dir, tmp_path / "sw", ["fleet=1,2", "seed=1,2"], workers=2)
    assert cfg.isolation() == "process"
    res = run_sweep(cfg)
    assert sorted(res.ran) == sorted(r.run_id for r in cfg.grid.runs()) and not res.failed
    t = pd.read_parquet(tmp_path / "sw" / "sweep.parquet")
    assert len(t) == 4 and (t["status"] == "done").all() and t["ran"].all()
    assert sorted(zip(t["fleet.size"], t["scenario.seed"], strict=True)) == [
        (1, 1),
        (1, 2),
        (2, 1),
        (2, 2),
    ]
    for col in ("requests", "served", "rejection_rate", "vht_h", "users_cost", "mean_wait_s"):
        assert t[col].notna().all(), col
    assert (t["requests"] == 60).all()
    assert len(pd.read_csv(tmp_path / "sw" / "sweep.csv")) == 4
    for d in t["run_dir"]:
        assert json.loads((tmp_path / "sw" / d / "summary.json").read_text())["complete"] is True
        assert (tmp_path / "sw" / d / "run.log").is_file()  # the subprocess's output
    assert json.loads((tmp_path / "sw" / "sweep.json").read_text())["axes"] == [
        "fleet.size",
        "scenario.seed",
    ]
    stamp = {d: (tmp_path / "sw" / d / "summary.json").stat().st_mtime_ns for d in t["run_dir"]}

    again = run_sweep(_cfg(tiny_dir, tmp_path / "sw", ["fleet=1,2", "seed=1,2"], workers=2))
    assert again.ran == [] and len(again.skipped) == 4 and not again.failed
    t2 = pd.read_parquet(tmp_path / "sw" / "sweep.parquet")
    assert len(t2) == 4 and not t2["ran"].any() and (t2["status"] == "done").all()
    assert t2["served"].tolist() == t["served"].tolist()
    assert {
        d: (tmp_path / "sw" / d / "summary.json").stat().st_mtime_ns for d in t["run_dir"]
    } == stamp


def test_failing_runs_are_reported_and_others_finish(tiny_dir, tmp_path):
    # fleet.size=0 and dispatcher 'bogus' are invalid settings: both caught before submission
    cfg = _cfg(
        tiny_dir,
        tmp_path / "sw",
        ["fleet=2,0", "dispatcher=greedy,bogus"],
        workers=1,  # one run is submitted: a second worker process would only start and stop
        isolate="worker",
    )
    res = run_sweep(cfg)
    t = pd.read_parquet(tmp_path / "sw" / "sweep.parquet").set_index("run_id")
    assert len(t) == 4
    ok = "fleet-2_dispatcher-greedy"
    assert t.loc[ok, "status"] == "done" and t.loc[ok, "served"] > 0 and res.ran == [ok]
    assert "unknown dispatcher 'bogus'" in t.loc["fleet-2_dispatcher-bogus", "error"]
    assert not t.loc["fleet-2_dispatcher-bogus", "ran"]  # refused when loaded: no worker ran it
    for rid in ("fleet-0_dispatcher-greedy", "fleet-0_dispatcher-bogus"):
        assert t.loc[rid, "status"] == "failed" and "fleet.size" in t.loc[rid, "error"]
    assert set(res.failed) == {
        "fleet-2_dispatcher-bogus",
        "fleet-0_dispatcher-greedy",
        "fleet-0_dispatcher-bogus",
    }
    assert not (tmp_path / "sw" / "runs" / "fleet-2_dispatcher-bogus").exists()  # nothing written
    # the CLI exit code says some failed (only invalid runs here: nothing is submitted)
    args = argparse.Namespace(
        scenario=tiny_dir / "default.sumocfg",
        file=None,
        grid=["fleet=0"],
        variant=[],
        seeds=None,
        overrides=PY,
        day_start="",
        day_file="",
        workers=2,
        scheduler=None,
        isolate=None,
        out=tmp_path / "sw2",
        dry_run=False,
        quiet=True,
    )
    assert sweep_mod.run(args) == 1


def test_two_libsumo_runs_in_one_worker_process(tiny_dir, tmp_path):
    """One worker, SUMO mover: consecutive simulations in one process are independent."""
    cfg = _cfg(
        tiny_dir, tmp_path / "sw", ["scenario.name=a,b"], base=TINY, workers=1, isolate="worker"
    )
    res = run_sweep(cfg)
    assert not res.failed
    t = pd.read_parquet(tmp_path / "sw" / "sweep.parquet")
    assert t["worker_pid"].nunique() == 1
    a, b = (json.loads((tmp_path / "sw" / d / "summary.json").read_text()) for d in t["run_dir"])
    assert a["mover"] == "sumo"
    for k in ("served", "rejected", "mean_wait_s", "vht_h", "distance_km"):
        assert a[k] == b[k], k
    sa, sb = (
        (tmp_path / "sw" / d / "stops.xml").read_text().split("-->", 1)[1] for d in t["run_dir"]
    )
    assert sa.replace("/a/", "/b/") == sb.replace("/a/", "/b/") or sa.count(
        "<stopinfo"
    ) == sb.count("<stopinfo")


def test_execute_run_never_raises(tiny_dir, tmp_path):
    out = execute_run(
        {
            "run_id": "x",
            "scenario": str(tiny_dir / "missing.sumocfg"),
            "overrides": [],
            "run_dir": str(tmp_path / "x"),
            "isolate": "worker",
        }
    )
    assert out["status"] == "failed" and "scenario not found" in out["error"]


def test_sweep_file_and_dry_run(tiny_dir, tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(f"""scenario = "{tiny_dir / "default.sumocfg"}"
out = "out"
seeds = 2
set = {json.dumps(PY)}
[grid]
fleet = [1, 2]
[[variant]]
name = "base"
"dispatcher.name" = "greedy"
""")
    p = argparse.ArgumentParser()
    sweep_mod.add_arguments(p)
    args = p.parse_args(["--file", str(f), "--dry-run"])
    cfg = sweep_mod.config_from_args(args)
    assert cfg.out == tmp_path / "out"
    assert list(cfg.grid.axes) == ["fleet.size", "variant", "scenario.seed"]
    assert sweep_mod.run(args) == 0
    assert "4 runs" in capsys.readouterr().out
    with pytest.raises(ValueError, match="unknown key"):
        (tmp_path / "bad.toml").write_text("grids = 1\n")
        sweep_mod.load_sweep_file(tmp_path / "bad.toml")
