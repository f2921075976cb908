"""Progress bar (issue 22, item 7): every epoch counted, 'compiling (once)' on the first."""

from __future__ import annotations

import re
import subprocess
import sys

import pandas as pd

from sumo_ridepool.builtin import write_builtin

SETS = ["build.grid=5", "build.n_requests=30", "scenario.horizon_s=600",
        "scenario.drain_s=1800", "fleet.size=4", "scenario.mover=python"]


def _run(tmp_path, dispatcher):
    cfg = write_builtin(tmp_path / "scn", dispatcher=dispatcher)
    args = [sys.executable, "-m", "sumo_ridepool", str(cfg), "--out", str(tmp_path / "run")]
    for s in SETS:
        args += ["--set", s]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stderr, pd.read_parquet(tmp_path / "run" / "epochs.parquet")


def _states(stderr):
    return re.findall(r"(\d+)/(\d+) \[", stderr.replace("\r", "\n"))


def test_bar_ends_at_every_epoch_run(tmp_path):
    err, epochs = _run(tmp_path, "greedy")
    done, total = map(int, _states(err)[-1])
    # the drain (30 min) ends early once every request is finished: the bar still ends full
    assert len(epochs) < (600 + 1800) // 60
    assert done == total == len(epochs)
    assert "compiling" not in err  # greedy has no compiled kernels


def test_rtv_first_epoch_says_compiling(tmp_path):
    err, epochs = _run(tmp_path, "rtv")
    assert "compiling (once)" in err
    done, total = map(int, _states(err)[-1])
    assert done == total == len(epochs)
