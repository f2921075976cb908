"""The Python API (docs/api.md): run, Result, Result.load, sweep, and the quickstart example."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import TINY

import sumo_ridepool
from sumo_ridepool.api import CLI_KPIS, Result, overrides_from_kwargs

ROOT = Path(__file__).resolve().parents[1]
TIMING = ("wall_s", "sumo_s", "dispatch_s")
PY = {"scenario__mover": "python"}


def _kwargs(overrides: list[str]) -> dict:
    """``["build.grid=5"]`` -> ``{"build__grid": 5}`` (the test suite's TINY as API overrides)."""
    out = {}
    for text in overrides:
        key, value = text.split("=", 1)
        out[key.replace(".", "__")] = json.loads(value) if value[0].isdigit() else value
    return out


def _no_timing(kpis: dict) -> dict:
    return {k: v for k, v in kpis.items() if k not in TIMING}


def test_quickstart_example_prints_the_kpis_of_the_cli(tmp_path):
    work = tmp_path / "qs"
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "quickstart.py"),
                          "--workdir", str(work)], capture_output=True, text=True, check=True)
    first, _, rest = out.stdout.partition("\n")
    assert first.startswith("Result(") and "60 requests" in first
    api = json.loads(rest)
    assert list(api) == list(CLI_KPIS)
    assert (work / "run" / "wait.png").stat().st_size > 0
    # the same scenario and seed through the command line
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        from quickstart import TINY as QS
    finally:
        sys.path.remove(str(ROOT / "examples"))
    cmd = [sys.executable, "-m", "sumo_ridepool", str(work / "scenario" / "default.sumocfg"),
           "--quiet", "--out", str(tmp_path / "cli")]
    for set_text in overrides_from_kwargs(QS):
        cmd += ["--set", set_text]
    cli = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
    assert cli.pop("run_dir") == str(tmp_path / "cli")
    assert _no_timing(cli) == _no_timing(api)
    assert api["requests"] == 60 and api["served"] > 0


def test_run_returns_the_tables_of_the_run(tiny_dir, tmp_path):
    r = sumo_ridepool.run(tiny_dir / "default.sumocfg", tmp_path / "r", **_kwargs(TINY), **PY)
    s = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert r.summary == s and r.run_dir == tmp_path / "r"
    assert len(r.requests) == s["requests"] == s["served"] + s["rejected"] + s["open"]
    assert len(r.vehicles) == s["fleet"] == 4 and len(r.epochs) > 0
    assert r.vehicles["vht_h"].sum() == pytest.approx(s["vht_h"])
    assert isinstance(r.refused, pd.DataFrame) and len(r.refused) == s["refused_rows"]
    assert r.summary["settings"]["fleet"]["size"] == 4
    # figures: the drawn counts are the table's
    served = r.requests[r.requests["status"] == "served"]
    ax = r.plot_wait()
    assert sum(p.get_height() for p in ax.patches) == np.isfinite(served["wait_s"]).sum()
    ax = r.plot_requests(bin_s=300)
    assert sum(p.get_height() for p in ax.patches) == len(r.requests)
    assert r.plot_occupancy().patches and r.plot_detour().patches
    page = r.dashboard(tmp_path / "dash")  # docs/api.md: the path of dashboard.html
    assert page == tmp_path / "dash" / "dashboard.html" and page.is_file()
    with pytest.raises(ValueError, match="bin_s"):
        r.plot_requests(bin_s=-1)


def test_overrides_are_validated(tiny_dir, tmp_path, tiny):
    cfg = tiny_dir / "default.sumocfg"
    with pytest.raises(ValueError, match="section__key"):
        sumo_ridepool.run(cfg, tmp_path / "a", fleetsize=3)
    with pytest.raises(ValueError, match=r"fleet\.size must be int"):
        sumo_ridepool.run(cfg, tmp_path / "b", fleet__size="many")
    with pytest.raises(ValueError, match="overrides need a scenario path"):
        sumo_ridepool.run(tiny(), tmp_path / "c", fleet__size=3)
    assert overrides_from_kwargs({"sumo__extra_args": ["--threads", "1"], "x__y": True}) == [
        'sumo.extra_args=["--threads", "1"]', "x.y=true"]
    # a loaded Scenario object runs as it is
    r = sumo_ridepool.run(tiny("scenario.mover=python", "fleet.size=2"), tmp_path / "d")
    assert r.summary["fleet"] == 2


def test_result_load_refuses_unfinished_and_inconsistent_runs(tiny_dir, tmp_path):
    sumo_ridepool.run(tiny_dir / "default.sumocfg", tmp_path / "ok", **_kwargs(TINY), **PY)
    assert Result.load(tmp_path / "ok").kpis()["requests"] > 0

    def broken(name: str, edit) -> Path:
        d = tmp_path / name
        shutil.copytree(tmp_path / "ok", d)
        edit(d)
        return d

    def summary(d: Path, **change) -> None:
        s = json.loads((d / "summary.json").read_text())
        s.update(change)
        (d / "summary.json").write_text(json.dumps(s))

    cases = [
        ("running", lambda d: summary(d, status="running", complete=False), ValueError,
         "not finished"),
        ("failed", lambda d: summary(d, status="failed", complete=False), ValueError,
         "not finished"),
        ("served", lambda d: summary(d, served=10**6), ValueError, "served"),
        ("kpi", lambda d: summary(d, mean_wait_s="fast"), ValueError, "mean_wait_s"),
        ("list", lambda d: (d / "summary.json").write_text("[1, 2]"), ValueError, "JSON object"),
        ("json", lambda d: (d / "summary.json").write_text("{"), ValueError, "not valid JSON"),
        ("noreq", lambda d: (d / "requests.parquet").unlink(), FileNotFoundError,
         "requests.parquet"),
        ("garbage", lambda d: (d / "vehicles.parquet").write_bytes(b"PAR1 not parquet"),
         ValueError, "vehicles.parquet"),
        ("column", lambda d: pd.DataFrame({"epoch": [1]}).to_parquet(d / "epochs.parquet"),
         ValueError, "time_s"),
    ]
    for name, edit, exc, match in cases:
        with pytest.raises(exc, match=match):
            Result.load(broken(name, edit))
    with pytest.raises(FileNotFoundError, match="not a run directory"):
        Result.load(tmp_path / "nothing")


def test_sweep_returns_the_sweep_table(tiny_dir, tmp_path):
    table = sumo_ridepool.sweep(tiny_dir / "default.sumocfg", tmp_path / "sw",
                                grid={"fleet.size": [1, 3]}, workers=1, isolate="worker",
                                **_kwargs(TINY), **PY)
    assert len(table) == 2 and set(table["status"]) == {"done"}
    assert table.equals(pd.read_parquet(tmp_path / "sw" / "sweep.parquet"))
    for _, row in table.iterrows():
        res = Result.load(tmp_path / "sw" / row["run_dir"])  # relative to the sweep folder
        assert res.summary["fleet"] == row["fleet.size"]
        assert res.summary["served"] == row["served"]
