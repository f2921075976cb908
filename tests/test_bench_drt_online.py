"""bench_drt_online.py at a tiny size: drtOnline (its default and --rtv-time 1) and ours on one
route file in one invocation; a failed run fails the benchmark and prints no figure."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--grid", "4", "--vehicles", "2", "--requests", "6", "--horizon", "300",
        "--drain", "300"]


def _bench(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_drt_online.py"),
                           *TINY, *args], capture_output=True, text=True, check=False,
                          timeout=600)


def test_tiny_benchmark_runs_both_tools_on_one_route_file(tmp_path):
    proc = _bench("--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr[-2000:]
    res = json.loads((tmp_path / "bench_drt_online.json").read_text())
    assert not res["failed"]
    assert [d["rtv_time"] for d in res["drt_online"]] == [5.0, 1.0]
    for d in res["drt_online"]:  # drtOnline read the shared route file
        cfg = (tmp_path / f"drt_online_rtv{d['rtv_time']:g}" / "drt.sumocfg").read_text()
        assert res["route_file"] in cfg
        assert d["requests"] == 6 and d["served"] + d["rejected"] + d["open"] == 6
    ours = res["ours"]
    assert ours["requests"] == 6 and ours["served"] >= 1
    assert "wall" in res["ratios"]["rtv5"] and "drtOnline rtv 1s / ours" in proc.stdout
    assert not any(p.name.startswith("ours.") for p in (tmp_path / "ours").iterdir())


def test_a_failed_run_fails_the_benchmark_without_figures(tmp_path):
    proc = _bench("--out", str(tmp_path), "--skip-drt", "--ours-set", "constraints.delta_s=0")
    assert proc.returncode == 1
    assert "FAILED: ours" in proc.stderr
    assert "wall time" not in proc.stdout and "/ ours" not in proc.stdout
    res = json.loads((tmp_path / "bench_drt_online.json").read_text())
    assert res["failed"] and "ratios" not in res
