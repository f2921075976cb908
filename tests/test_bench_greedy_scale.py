"""The 200,000-row greedy benchmark end to end (slow: minutes; run with ``-m slow``)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_greedy_dispatches_a_200k_row_table(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_greedy_scale.py"),
                           "--rows", "200000", "--out", str(tmp_path)],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    res = json.loads((tmp_path / "bench_greedy_scale.json").read_text())
    assert res["status"] == "complete" and res["first_epoch_new"] > 6000
    assert res["served"] + res["rejected"] >= 199_000  # every request was dispatched
