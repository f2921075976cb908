"""Sweeps from plain scripts and what a failing sweep says (issue 22, items 2 and 3)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest

import sumo_ridepool
from sumo_ridepool.batch.sweep import SweepFailedError

ROOT = Path(__file__).resolve().parents[2]
TINY = {"build__grid": 5, "build__n_requests": 40, "scenario__horizon_s": 600,
        "scenario__drain_s": 300, "scenario__mover": "python", "fleet__size": 3}


def test_example_plain_script_sweep_runs(tmp_path):
    """examples/sweep_script.py has no main guard and calls sumo_ridepool.sweep at top level."""
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "sweep_script.py"),
                           str(tmp_path)], capture_output=True, text=True, timeout=600,
                          check=False, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Nanny" not in proc.stderr
    t = pd.read_parquet(tmp_path / "sweep" / "sweep.parquet")
    assert list(t["status"]) == ["done", "done"]
    assert sorted(t["fleet.size"]) == [2, 4]
    assert (t["served"] > 0).all()
    for rid in t["run_id"]:
        assert rid in proc.stdout


def test_worker_isolation_from_unguarded_script_fails_at_once(tmp_path, tiny_dir):
    script = tmp_path / "unguarded.py"
    script.write_text(textwrap.dedent(f"""
        import sumo_ridepool
        sumo_ridepool.sweep({str(tiny_dir / 'default.sumocfg')!r}, {str(tmp_path / 'sw')!r},
                            grid={{"fleet.size": [2, 3]}}, isolate="worker",
                            scenario__mover="python")
    """))
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=300, check=False)
    assert proc.returncode == 1
    last = proc.stderr.strip().splitlines()[-1]
    assert "ValueError" in last and 'if __name__ == "__main__":' in last
    assert "Nanny" not in proc.stderr
    assert not (tmp_path / "sw" / "runs" / "fleet.size-2").joinpath("summary.json").exists()


def test_all_failed_sweep_raises_with_first_error(tmp_path, tiny_dir):
    with pytest.raises(SweepFailedError, match=r"all 2 runs .* failed; first, .*fleet") as exc:
        sumo_ridepool.sweep(tiny_dir / "default.sumocfg", tmp_path / "sw",
                            grid={"fleet.size": [0, -1]}, **{k: v for k, v in TINY.items()
                                                             if k != "fleet__size"})
    assert len(exc.value.table) == 2
    proc = subprocess.run([sys.executable, "-m", "sumo_ridepool", "sweep",
                           str(tiny_dir / "default.sumocfg"), "--grid", "fleet.size=0,-1",
                           "--out", str(tmp_path / "cli"), "--quiet"],
                          capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 1
    assert "error: all 2 runs of the sweep failed; first" in proc.stderr


def test_own_requests_file_when_changing_the_horizon(tmp_path, tiny_dir):
    """docs/batch.md: a sweep changing the horizon gets its own requests.file, built once."""
    own = tmp_path / "h300" / "default.requests.csv"  # the builtin recipe keeps the name
    table = sumo_ridepool.sweep(
        tiny_dir / "default.sumocfg", tmp_path / "sw", grid={"fleet.size": [2, 3]},
        requests__file=str(own), scenario__horizon_s=300, scenario__drain_s=300,
        scenario__mover="python")  # no build.* override: the horizon alone makes it built
    assert list(table["status"]) == ["done", "done"]
    assert own.is_file()
    times = pd.read_csv(own)["time_s"]
    assert times.max() < 300  # built for the sweep's horizon
    assert (table["requests"] == len(times)).all()
