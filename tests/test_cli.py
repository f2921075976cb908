"""The command line prints a clean JSON summary (no solver banner on stdout)."""

from __future__ import annotations

import json
import subprocess
import sys

from conftest import TINY


def test_run_prints_json_summary(tiny_dir, tmp_path):
    cmd = [sys.executable, "-m", "sumo_ridepool", str(tiny_dir / "default.sumocfg"), "--quiet",
           "--out", str(tmp_path / "run")]
    for s in TINY + ["dispatcher.name=rtv", "scenario.mover=python"]:
        cmd += ["--set", s]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    summary = json.loads(out.stdout)
    assert summary["requests"] == summary["served"] + summary["rejected"] + summary["open"]
