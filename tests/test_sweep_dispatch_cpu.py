"""``benchmarks/sweep_dispatch_cpu.py``: dispatch CPU per setting from a sweep's epoch tables."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]


def _sweep(tmp: Path) -> Path:
    """Two settings x two seeds; ``fast`` takes half the CPU of ``base`` in every epoch."""
    rows = []
    for variant, factor in (("base", 1.0), ("fast", 0.5)):
        for seed in (1, 2):
            run_id = f"variant-{variant}_seed-{seed}"
            rows.append({"run_id": run_id, "status": "done", "variant": variant,
                         "scenario.seed": seed})
            cpu = [factor * (seed + k) for k in range(20)]
            ep = pd.DataFrame({"time_s": [60.0 * (k + 1) for k in range(20)],
                               "d_t_dispatch_cpu_s": cpu,
                               "d_t_routes_cpu_s": [0.25 * c for c in cpu],
                               "d_t_ilp_cpu_s": [0.75 * c for c in cpu],
                               "d_n_route_tasks": [int(100 * factor) + k for k in range(20)]})
            (tmp / "runs" / run_id).mkdir(parents=True)
            ep.to_parquet(tmp / "runs" / run_id / "epochs.parquet")
    rows.append({"run_id": "variant-fast_seed-3", "status": "failed", "variant": "fast",
                 "scenario.seed": 3})
    pd.DataFrame(rows).to_parquet(tmp / "sweep.parquet")
    return tmp


def test_pooled_quantiles_and_paired_changes(tmp_path: Path) -> None:
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        from sweep_dispatch_cpu import read_runs, render
    finally:
        sys.path.pop(0)
    runs, pooled = read_runs([_sweep(tmp_path)], "variant", "scenario.seed", ["routes", "ilp"])
    assert len(runs) == 4  # the failed run is left out
    base = runs[runs["variant"] == "base"].set_index("scenario.seed")
    assert base.loc[1, "total"] == sum(1 + k for k in range(20))
    assert base.loc[2, "routes"] == 0.25 * sum(2 + k for k in range(20))
    assert len(pooled["base"]) == 40
    text = render(runs, pooled, "variant", "scenario.seed", "base", ["routes", "ilp"])
    pooled_table, paired_table = text.split("\n\n")
    assert "| fast | 2 | 40 | 5.50 / 10.00 / 10.50 | 110.0 |" in pooled_table
    fast = next(line for line in paired_table.splitlines() if line.startswith("| fast |"))
    assert fast.count("-50.0 % [-50.0, -50.0]") == 5  # total, p50, p95, routes, ilp: halved
    runs, pooled = read_runs([tmp_path], "variant", "scenario.seed", [],
                             counts=("n_route_tasks", "n_missing"))
    base = runs[runs["variant"] == "base"].set_index("scenario.seed")
    assert base.loc[1, "n_route_tasks"] == 100 * 20 + sum(range(20))
    assert base["n_missing"].isna().all()  # a counter the epochs lack: NaN, not 0
    text = render(runs, pooled, "variant", "scenario.seed", "base", [], ("n_route_tasks",))
    pooled_table, paired_table = text.split("\n\n")
    base_line = next(line for line in pooled_table.splitlines() if line.startswith("| base |"))
    assert base_line.endswith("| 220.0 | 11.00 / 19.55 | 2,190 |")  # mean of 2,190 and 2,190
    fast = next(line for line in paired_table.splitlines() if line.startswith("| fast |"))
    assert fast.endswith(f"| {100 * (1190 / 2190 - 1):+.1f} % [{100 * (1190 / 2190 - 1):+.1f}, "
                         f"{100 * (1190 / 2190 - 1):+.1f}] |")
    early, _ = read_runs([tmp_path], "variant", "scenario.seed", [], until_s=600.0)
    assert early.set_index(["variant", "scenario.seed"]).loc[("base", 1), "total"] == 55.0


def test_cli_refuses_a_missing_baseline(tmp_path: Path) -> None:
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "sweep_dispatch_cpu.py"),
                        str(_sweep(tmp_path)), "--baseline", "nope"], cwd=ROOT,
                       capture_output=True, text=True, check=False)
    assert r.returncode == 2
    assert "variant = nope" in r.stderr
