"""Every benchmark of ``benchmarks/`` runs at a tiny size (issue 23), and a benchmark whose run
failed fails (exit code 1) and prints no figure.

Each script is run as a user runs it (a subprocess from the repository root) in its tiny mode:
``--tiny`` (the built-in scenario written into its ``--out``, or a small grid) or the built-in
scenario's files as its input. ``bench_greedy_scale.py`` and ``bench_drt_online.py`` have
their own test files. None needs ``/work/shared/data``.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from sumo_ridepool.builtin import write_builtin
from sumo_ridepool.compose import prepare
from sumo_ridepool.config import load_scenario

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"
#: a built-in scenario run of a few seconds (the form of the scripts' own --tiny)
SMALL = ["build.grid=5", "build.n_requests=20", "build.window_s=120", "scenario.horizon_s=120",
         "scenario.drain_s=300", "fleet.size=3"]
BAD = "constraints.delta_s=0"  # refused by the settings: every run with it fails


def _bench(script: str, *args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    cmd = [sys.executable, *(["-m", "benchmarks"] if script == "-m" else [str(BENCH / script)]),
           *args]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False,
                          timeout=600, env=env)


def _ok(proc: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr
    return proc


@pytest.fixture(scope="module")
def builtin(tmp_path_factory) -> Path:
    """The built-in scenario (12 x 12 grid) with its network and requests built."""
    folder = tmp_path_factory.mktemp("builtin")
    cfg = write_builtin(folder)
    prepare(load_scenario(cfg), progress=False)
    return folder


def test_bench_ilp_components_tiny(tmp_path):
    """The components on 1 and 2 threads: identical answers (the figures measure nothing)."""
    _ok(_bench("bench_ilp_components.py", "--tiny", "--per-block", "--json",
               str(tmp_path / "c.json")))
    res = json.loads((tmp_path / "c.json").read_text())
    assert [r["threads"] for r in res["runs"]] == [1, 2] and res["components"] == 3
    assert all(r["identical"] and r["status"] == "Optimal" for r in res["runs"])
    assert res["runs"][0]["components_solved"] == 3 and len(res["block_wall_s"]) == 3


def test_bench_compile_tiny(tmp_path):
    _ok(_bench("bench_compile.py", "--tiny", "--json", str(tmp_path / "c.json")))
    res = json.loads((tmp_path / "c.json").read_text())
    assert res["tiny"] and res["cold_cache"] is None and res["compile_s"] is None
    for run in ("warm_cache", "pure_python"):
        assert res[run]["first_dispatch_s"] > 0 and res[run]["second_dispatch_s"] > 0


def test_bench_dispatch_tiny(tmp_path):
    p = _ok(_bench("bench_dispatch.py", "--tiny", "--summary-json", str(tmp_path / "s.json")))
    res = json.loads((tmp_path / "s.json").read_text())
    assert (res["vehicles"], res["epochs_measured"], res["warmup"]) == (6, 2, 1)
    assert res["new_requests"] == 8 and res["assigned"] + res["rejected"] <= 8 + 4
    assert res["dispatch_p50_s"] > 0 and "network: 36 nodes" in p.stdout


def test_bench_routes_tiny():
    p = _ok(_bench("bench_routes.py", "--tiny", "--repeat", "2"))
    m = re.search(r"(\d+) tasks, CPU .* best ([\d.]+) us per task", p.stdout)
    assert m and int(m.group(1)) > 0


def test_bench_traffic_update_on_the_builtin_scenario(builtin):
    p = _ok(_bench("bench_traffic_update.py", str(builtin / "default.sumocfg"), "--repeat", "2"))
    assert "default: 144 nodes, 528 edges: median" in p.stdout and "(2 updates)" in p.stdout


def test_bench_end_to_end_tiny_and_a_failed_run(tmp_path):
    p = _ok(_bench("bench_end_to_end.py", "--tiny", "--out", str(tmp_path / "ok")))
    res = json.loads((tmp_path / "ok" / "bench_end_to_end.json").read_text())
    assert [r["mover"] for r in res["runs"]] == ["sumo", "python"]
    for r in res["runs"]:
        assert "error" not in r and r["returncode"] == 0 and r["requests"] == 20
        assert r["served"] + r["rejected"] + r["open"] == 20 and r["epochs"] > 0
    assert "wall <= 600 s (met)" in p.stdout
    # the host gauge just before and after the runs, and each run's CPU per gauge second
    g = res["host_gauge"]
    assert g["before"]["checksum"] == g["after"]["checksum"]
    assert g["before"]["cpu_s"] > 0 and g["after"]["cpu_s"] > 0
    mean = (g["before"]["cpu_s"] + g["after"]["cpu_s"]) / 2
    assert all(r["cpu_per_gauge_s"] == pytest.approx(r["cpu_s"] / mean) for r in res["runs"])
    assert re.search(r"host gauge [\d.]+ s before / [\d.]+ s after \(CPU\); the run's CPU per "
                     r"gauge second: sumo \d+, python \d+", p.stdout)
    # the logs are beside the run directory, which holds only the run's outputs
    assert (tmp_path / "ok" / "run-sumo.stderr").is_file()
    names = {f.name for f in (tmp_path / "ok" / "run-sumo").iterdir()}
    assert "summary.json" in names
    assert not {"run.stdout", "run.stderr", "time-v.txt", "run.time-v.txt"} & names
    p = _bench("bench_end_to_end.py", "--tiny", "--movers", "python", "--set", BAD,
               "--out", str(tmp_path / "bad"))
    assert p.returncode == 1 and "mover=python FAILED: exit code 2" in p.stderr
    assert "wall time" not in p.stdout and "met" not in p.stdout


def test_bench_meso_tiny_and_a_failed_run(tmp_path):
    _ok(_bench("bench_meso.py", "--tiny", "--out", str(tmp_path / "ok"),
               "--json", str(tmp_path / "m.json")))
    res = json.loads((tmp_path / "m.json").read_text())
    for key in ("micro", "meso"):
        assert res[key]["requests"] == 20 and res[key]["served"] > 0
    assert res["paired"]["served_by_both"] > 0 and res["speedup_wall"] > 0
    p = _bench("bench_meso.py", "--tiny", "--set", BAD, "--out", str(tmp_path / "bad"))
    assert p.returncode == 1 and "micro {" not in p.stdout and "speedup" not in p.stdout


def test_calibrate_sumo_on_the_builtin_net(builtin, tmp_path):
    net = str(builtin / "default.net.xml")
    for model in ([], ["--mesosim"]):
        p = _ok(_bench("calibrate_sumo.py", net, "--pairs", "6", *model))
        assert "'pairs': 6" in p.stdout and "'fit_slope'" in p.stdout
    p = _bench("calibrate_sumo.py", net, "--pairs", "1")
    assert p.returncode == 1 and "FAILED: " in p.stderr and "fit_slope" not in p.stdout


def test_late_pickups_on_the_builtin_scenario(tmp_path):
    sets = [a for kv in SMALL for a in ("--set", kv)]
    cfg = str(write_builtin(tmp_path / "scenario"))  # its own: build.grid=5 rebuilds the net
    p = _ok(_bench("late_pickups.py", cfg, "--out", str(tmp_path / "ok"), *sets))
    legs = pd.read_csv(tmp_path / "ok" / "legs.csv")
    assert len(legs) > 0 and set(legs["status"]) <= {"arrived", "superseded", "open"}
    assert "legs: " in p.stdout and f"{len(legs)} sent" in p.stdout
    p = _bench("late_pickups.py", cfg, "--out", str(tmp_path / "bad"), *sets, "--set", BAD)
    assert p.returncode == 1 and "FAILED: " in p.stderr and "legs:" not in p.stdout


def test_manhattan_anticipation_and_paired_table_tiny(tmp_path):
    out = tmp_path / "sweep"
    p = _ok(_bench("manhattan_anticipation.py", "--tiny", "--out", str(out)))
    rows = json.loads((out / "table.json").read_text())
    assert [r["run"] for r in rows] == ["baseline", "rewards_gen_b_LN_theta=2",
                                       "artificial_gen_b_gamma=0.5"]
    assert all(0 <= r["rejection_rate"] <= 1 for r in rows) and "| baseline |" in p.stdout
    p = _ok(_bench("paired_table.py", str(out), "--by", "variant", "--baseline",
                   "variant=baseline", "--pair", "scenario.seed", "--relative", "rejection_rate"))
    assert "(baseline)" in p.stdout and "rewards_gen_b_LN_theta=2" in p.stdout
    # a failed run fails the benchmark, and a sweep with no finished run gives no table
    bad = tmp_path / "bad"
    p = _bench("manhattan_anticipation.py", "--tiny", "--variants", "baseline",
               "--set", BAD, "--out", str(bad))
    assert p.returncode == 1 and "FAILED: baseline" in p.stderr and "| run |" not in p.stdout
    p = _bench("paired_table.py", str(bad), "--by", "variant", "--baseline", "variant=baseline")
    assert p.returncode == 1 and "no finished run" in p.stderr and "|" not in p.stdout


def test_zones_on_the_builtin_net(builtin):
    p = _ok(_bench("zones_manhattan.py", "--net", str(builtin / "default.net.xml"),
                   "--t-max", "60", "--time-limit", "20", "--no-cache"))
    m = re.search(r"zones: (\d+) .* status=(\w+)", p.stdout)
    assert m and int(m.group(1)) > 1 and m.group(2) == "Optimal"
    t = re.search(r"centre->node time max ([\d.]+) s", p.stdout)
    assert t and float(t.group(1)) <= 60.0


def test_the_runner_tiny_and_a_failed_benchmark(tmp_path):
    out = tmp_path / "bench.json"
    p = _ok(_bench("-m", "--tiny", "--only", "dispatch", "--out", str(out)))
    res = json.loads(out.read_text())
    assert res["tiny"] and {b["status"] for b in res["benchmarks"].values()} == {"ok"}
    assert res["benchmarks"]["dispatch"]["cases"][0]["vehicles"] == 6
    assert "[dispatch] ok" in p.stdout
    report = _ok(_bench("-m", "--report", str(out))).stdout
    assert "tiny (6 x 6 grid) | 6 × 3" in report
    # the host gauge around each benchmark; --compare uses it, and reads results without it
    g = res["benchmarks"]["dispatch"]["host_gauge"]
    assert g["before"]["cpu_s"] > 0 and g["before"]["checksum"] == g["after"]["checksum"]
    assert "Host gauge" in report
    cmp = _ok(_bench("-m", "--report", str(out), "--compare", str(out))).stdout
    assert "| 1.00 | 1.00 | 1.00 |" in cmp and "new / old per gauge" in cmp
    bare = tmp_path / "bare.json"
    del res["benchmarks"]["dispatch"]["host_gauge"]
    bare.write_text(json.dumps(res))
    cmp = _ok(_bench("-m", "--report", str(out), "--compare", str(bare))).stdout
    assert "Gauge: the old result has no host gauge" in cmp and "| 1.00 | - | - |" in cmp
    # the full dispatch case reads the shared data: without it the benchmark fails
    env = {**__import__("os").environ, "SUMO_RIDEPOOL_DATA": str(tmp_path / "no-data")}
    p = _bench("-m", "--only", "dispatch", "--out", str(tmp_path / "fail.json"), env=env)
    assert p.returncode == 1 and "[dispatch] failed" in p.stdout and "p50" not in p.stdout
    assert json.loads((tmp_path / "fail.json").read_text())["benchmarks"]["dispatch"][
        "status"] == "failed"


def test_record_route_tasks_and_route_them_tiny(tmp_path):
    """record_route_tasks.py --tiny saves one epoch's route tasks; bench_routes.py --tasks
    routes them, by number of free stops, and --check finds its own --save identical."""
    p = _ok(_bench("record_route_tasks.py", "--tiny", "--out", str(tmp_path)))
    m = re.search(r"epoch 1: (\d+) route tasks -> (\S+)", p.stdout)
    assert m and int(m.group(1)) > 0
    saved = tmp_path / "routed.npz"
    p = _ok(_bench("bench_routes.py", "--tasks", m.group(2), "--repeat", "1", "--save",
                   str(saved)))
    assert re.search(rf"{m.group(1)} recorded tasks, CPU .* us per task", p.stdout)
    assert "free stops:" in p.stdout and saved.is_file()
    p = _ok(_bench("bench_routes.py", "--tasks", m.group(2), "--repeat", "1", "--check",
                   str(saved)))
    assert "same costs and orders as" in p.stdout and p.stdout.rstrip().endswith("yes")


def test_mover_compare_reads_micro_and_meso_runs(tmp_path):
    """The legs of a micro run (late_pickups.py's legs.csv) and of a meso run (one SUMO trip
    per leg, from commands.jsonl and tripinfo.xml) against the matrix, SUMO's summary output
    per bin; a directory that is not a run fails with no figure."""
    sets = [a for kv in [*SMALL, 'sumo.outputs=["summary"]'] for a in ("--set", kv)]
    cfg = str(write_builtin(tmp_path / "scenario"))
    micro, meso = tmp_path / "micro", tmp_path / "meso"
    _ok(_bench("late_pickups.py", cfg, "--out", str(micro), *sets))
    _ok(subprocess.run([sys.executable, "-m", "sumo_ridepool", cfg, "--quiet", "--out", str(meso),
                        *sets, "--set", "sumo.mesosim=true"], cwd=ROOT, capture_output=True,
                       text=True, check=False, timeout=600))
    p = _ok(_bench("mover_compare.py", str(micro), str(meso), "--bin", "60",
                   "--json", str(tmp_path / "c.json")))
    res = json.loads((tmp_path / "c.json").read_text())
    assert [r["model"] for r in res] == ["micro", "meso"] and "leg_ratio_at_stop" in p.stdout
    arrived = pd.read_csv(micro / "legs.csv").query("status == 'arrived'")
    assert res[0]["legs"] == len(arrived)
    assert res[0]["leg_ratio"] == pytest.approx(arrived.realised_s.sum() / arrived.planned_s.sum())
    adds = sum('"vehicle", "add"' in ln for ln in (meso / "commands.jsonl").open())
    assert 0 < res[1]["legs"] <= adds  # one SUMO trip per leg, those without a new plan
    for r in res:
        summary = json.loads((tmp_path / r["run"] / "summary.json").read_text())
        assert r["served"] == summary["served"] and r["wait_violations"] == summary[
            "wait_violations"]
        assert 0.5 < r["leg_ratio"] < 2 and 0 <= r["time_loss_share"] < 1
        rows = [b for b in r["per_bin"] if b.get("driving") == b.get("driving")]  # not NaN
        assert rows and all(b["driving"] >= b["halting"] >= 0 <= b["speed"] for b in rows)
        assert any(b["speed"] > 0 for b in rows)
    p = _bench("mover_compare.py", str(micro), str(tmp_path / "scenario"))
    assert p.returncode == 1 and "FAILED: " in p.stderr and "no summary.json" in p.stderr
    assert "leg_ratio" not in p.stdout
