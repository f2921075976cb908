"""``python -m benchmarks --compare OLD.json``: each figure's seconds against an earlier run."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _result(commit: str, cpu95: float, compile_s: float, load: float) -> dict:
    return {"environment": {"git_commit": commit, "load_average": [load, 0, 0]},
            "command": "python -m benchmarks",
            "benchmarks": {
                "compile": {"compile_s": compile_s, "status": "ok"},
                "dispatch": {"cases": [
                    {"case": "1000x3", "dispatch_cpu_p50_s": 0.05, "dispatch_cpu_p95_s": cpu95,
                     "dispatch_p95_s": 2 * cpu95},
                    {"case": "4000x6", "dispatch_cpu_p50_s": 4.0, "dispatch_cpu_p95_s": 4.5,
                     "dispatch_p95_s": 9.0}]},
                "meso": {"status": "failed", "error": "exit 1"}}}


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "benchmarks", *args], cwd=ROOT,
                          capture_output=True, text=True, check=False)


def test_compare_prints_ratios_and_marks_slowdowns(tmp_path):
    old, new = tmp_path / "old.json", tmp_path / "new.json"
    old.write_text(json.dumps(_result("aaaaaaa1", 0.10, 20.0, 1.0)))
    new.write_text(json.dumps(_result("bbbbbbb2", 0.25, 10.0, 3.0)))
    p = _run("--report", str(new), "--compare", str(old))
    assert p.returncode == 0, p.stderr
    rows = {line.split("|")[1].strip(): line for line in p.stdout.splitlines()
            if line.startswith("| ") and "figure" not in line}
    assert "| 2.50 **slower** |" in rows["dispatch: CPU p95 [1000x3]"]
    assert rows["dispatch: CPU p95 [4000x6]"].endswith("| 1.00 | - | - |")  # no gauges
    assert rows["compile: compile"].endswith("| 0.50 | - | - |")
    assert "commit aaaaaaa, load 1.0" in p.stdout and "commit bbbbbbb, load 3.0" in p.stdout
    # CPU figures come first
    names = list(rows)
    assert all(rows[n].split("|")[2].strip() == "cpu" for n in names[:4])
    assert "Warning" not in p.stdout  # both full runs


def test_compare_warns_when_a_quick_run_meets_a_full_one(tmp_path):
    old, new = tmp_path / "old.json", tmp_path / "new.json"
    old.write_text(json.dumps({**_result("aaaaaaa1", 0.10, 20.0, 1.0), "quick": True}))
    new.write_text(json.dumps({**_result("bbbbbbb2", 0.10, 20.0, 1.0), "quick": False}))
    p = _run("--report", str(new), "--compare", str(old))
    assert p.returncode == 0, p.stderr
    assert "**Warning: a quick run against a full run**" in p.stdout
    assert "load 1.0, quick; new" in p.stdout


def test_compare_refuses_a_file_that_is_not_a_result(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("[1, 2")
    good = tmp_path / "good.json"
    good.write_text(json.dumps(_result("c", 1.0, 1.0, 0.0)))
    p = _run("--report", str(good), "--compare", str(bad))
    assert p.returncode == 2
    assert "bad.json: not a readable result JSON" in p.stderr
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"x": 1}))
    p = _run("--report", str(good), "--compare", str(other))
    assert p.returncode == 2 and "no 'benchmarks' table" in p.stderr


def _with_gauge(result: dict, gauge: dict, factor: float) -> dict:
    """``result`` with the host gauge ``gauge`` (a real one) scaled by ``factor`` around each
    benchmark, as the runner stores it."""
    scaled = {**gauge, "cpu_s": gauge["cpu_s"] * factor}
    for fig in result["benchmarks"].values():
        fig["host_gauge"] = {"before": scaled, "after": scaled}
    return result


def test_compare_divides_the_cpu_ratios_by_the_gauge_ratio_and_reads_old_files(tmp_path):
    if str(ROOT / "benchmarks") not in sys.path:
        sys.path.insert(0, str(ROOT / "benchmarks"))
    from host_gauge import gauge_dict

    gauge = gauge_dict(repeats=1)
    old, new, bare = tmp_path / "old.json", tmp_path / "new.json", tmp_path / "bare.json"
    old.write_text(json.dumps(_with_gauge(_result("aaaaaaa1", 0.10, 20.0, 1.0), gauge, 1.0)))
    # the new run: 2.5x the CPU on a host 2x slower by the gauge -> 1.25 per gauge
    new.write_text(json.dumps(_with_gauge(_result("bbbbbbb2", 0.25, 10.0, 3.0), gauge, 2.0)))
    bare.write_text(json.dumps(_result("ccccccc3", 0.10, 20.0, 1.0)))  # before the gauge
    p = _run("--report", str(new), "--compare", str(old))
    assert p.returncode == 0, p.stderr
    rows = {line.split("|")[1].strip(): line for line in p.stdout.splitlines()
            if line.startswith("| ") and "figure" not in line}
    assert rows["dispatch: CPU p95 [1000x3]"].endswith("| 2.50 **slower** | 2.00 | 1.25 |")
    assert rows["dispatch: CPU p95 [4000x6]"].endswith("| 1.00 | 2.00 | 0.50 |")
    assert rows["compile: compile"].endswith("| 0.50 | - | - |")  # wall: not corrected
    assert "*new / old per gauge* is the CPU ratio divided by it" in p.stdout
    # an old result without a gauge still loads and compares, and says so
    p = _run("--report", str(new), "--compare", str(bare))
    assert p.returncode == 0, p.stderr
    assert "Gauge: the old result has no host gauge" in p.stdout
    assert "| 2.50 **slower** | - | - |" in p.stdout
    p = _run("--report", str(bare), "--compare", str(bare))
    assert "Gauge: neither result has a host gauge" in p.stdout
