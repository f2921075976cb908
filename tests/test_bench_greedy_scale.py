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


def test_the_greedy_benchmark_runs_at_a_tiny_size(tmp_path):
    """The benchmark's own code path (table, run, figures) at 400 rows (seconds)."""
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_greedy_scale.py"),
                           "--rows", "400", "--fleet", "3", "--horizon", "120",
                           "--out", str(tmp_path)],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    res = json.loads((tmp_path / "bench_greedy_scale.json").read_text())
    assert res["status"] == "complete" and res["served"] + res["rejected"] == 400
    assert res["served"] > 0 and res["rejected"] > 0  # a backlog: 3 vehicles, 200 requests/min
