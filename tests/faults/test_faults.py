"""Fault injection (issue 11): signals and kill -9 mid-run, corrupt caches, unwritable --out,
two writers on one run directory, an ILP time limit of 1e-6 s.

Runs go through the real CLI in a subprocess (``python -m sumo_ridepool``) on the tiny
scenario with the SUMO mover, made long enough (3000 requests over 1 h) to be caught mid-run.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from conftest import TINY, sets

from sumo_ridepool.cli import main
from sumo_ridepool.compose import build_simulation, run_scenario
from sumo_ridepool.config import load_scenario
from sumo_ridepool.network import cache_dir
from sumo_ridepool.report.data import ReportData

LONG = [
    *TINY,
    "build.n_requests=3000",
    "scenario.horizon_s=3600",
    "build.window_s=3600",
    "fleet.size=6",
]


def _start(tiny_dir: Path, out: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "sumo_ridepool", str(tiny_dir / "default.sumocfg"),
           "--out", str(out), "--quiet"]
    for o in LONG + list(extra):
        cmd += ["--set", o]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ})


def _wait_mid_run(proc: subprocess.Popen, out: Path, t_min: float = 600.0) -> None:
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        try:
            s = json.loads((out / "summary.json").read_text())
            if s["status"] == "running" and s["simulated_until_s"] >= t_min:
                return
        except (OSError, ValueError, KeyError):
            pass
        if proc.poll() is not None:
            pytest.fail(f"the run ended before it could be interrupted: {proc.stderr.read()}")
        time.sleep(0.05)
    proc.kill()
    pytest.fail("the run did not get to mid-run in time")


def _lifecycle(out: Path) -> dict:
    s = json.loads((out / "summary.json").read_text())
    req = pd.read_parquet(out / "requests.parquet")
    assert s["requests"] == s["served"] + s["rejected"] + s["open"] == len(req)
    assert s["input_rows"] == s["requests"] + s["refused_rows"]
    return s


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_signal_mid_run_flushes_an_interrupted_run(tiny_dir, tmp_path, sig):
    out = tmp_path / "run"
    proc = _start(tiny_dir, out)
    _wait_mid_run(proc, out)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    s = _lifecycle(out)
    assert s["status"] == "interrupted" and s["complete"] is False
    assert 600.0 <= s["simulated_until_s"] < 3600.0 + 600.0  # the true time, not the end
    assert s["open"] > 0
    import xml.etree.ElementTree as ET

    ET.parse(out / "tripinfo.xml")  # SUMO was closed: well-formed
    ep = pd.read_parquet(out / "epochs.parquet")
    assert ep["time_s"].max() <= s["simulated_until_s"] + 1e-9
    assert not (out / ".lock").exists()
    with pytest.raises(ValueError, match="not finished"):
        ReportData.load(out)


def test_kill_9_leaves_a_running_status_that_nobody_takes_for_finished(tiny_dir, tmp_path):
    out = tmp_path / "run"
    proc = _start(tiny_dir, out)
    _wait_mid_run(proc, out)
    proc.kill()
    proc.communicate(timeout=60)
    s = _lifecycle(out)  # the last flush is readable (atomic writes)
    assert s["status"] == "running" and s["complete"] is False
    # every flushed epoch survives a kill -9 (one complete Parquet file per flush)
    ep = pd.read_parquet(out / "epochs.parts")
    assert len(ep) >= 10 and ep["epoch"].is_monotonic_increasing
    with pytest.raises(ValueError, match="not finished"):
        ReportData.load(out)
    from sumo_ridepool.batch.sweep import is_finished, run_status

    assert run_status(out) == "running" and not is_finished(out, [])
    # the dead run's lock is stale: a new run on the directory needs --overwrite, then works
    assert (out / ".lock").exists()
    scn = load_scenario(tiny_dir / "default.sumocfg", [*TINY, "scenario.mover=python"])
    with pytest.raises(Exception, match="--overwrite"):
        run_scenario(scn, out, progress=False)
    assert run_scenario(scn, out, progress=False, overwrite=True)["status"] == "complete"


def test_corrupt_cache_then_a_full_cli_run(tiny_dir, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("SUMO_RIDEPOOL_CACHE", str(tmp_path / "cache"))
    args = [str(tiny_dir / "default.sumocfg"), "--quiet", *sets([*TINY, "scenario.mover=python"])]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    for f in cache_dir().glob("net-*.npz"):
        f.write_bytes(f.read_bytes()[:100])  # truncated: BadZipFile/EOFError on read
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    a = json.loads((tmp_path / "a" / "summary.json").read_text())
    b = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert a["rejection_rate"] == b["rejection_rate"] and a["served"] == b["served"]


def test_unwritable_out_is_an_error_without_traceback(tiny_dir, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    args = [str(tiny_dir / "default.sumocfg"), "--quiet", *sets([*TINY, "scenario.mover=python"])]
    for out in (blocker / "run", Path("/proc/sumo_ridepool_run")):  # not a dir; read-only fs
        assert main([*args, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        lines = err.strip().splitlines()
        assert lines[-1].startswith("error:") and str(out) in lines[-1] and "Traceback" not in err


def test_two_writers_on_one_run_directory(tiny_dir, tmp_path, capsys):
    out = tmp_path / "run"
    scn = load_scenario(tiny_dir / "default.sumocfg", [*TINY, "scenario.mover=python"])
    first = build_simulation(scn, out, progress=False)  # holds the lock
    args = [str(tiny_dir / "default.sumocfg"), "--quiet", "--overwrite", "--out", str(out)]
    assert main(args + sets(TINY)) == 2
    assert "another run (pid" in capsys.readouterr().err
    s = first.run()  # the first writer is untouched by the refused second one
    assert s["status"] == "complete" and not (out / ".lock").exists()
    # and a real concurrent writer: a subprocess run holds the lock while it writes
    out2 = tmp_path / "run2"
    proc = _start(tiny_dir, out2)
    _wait_mid_run(proc, out2, t_min=60.0)
    with pytest.raises(Exception, match="another run"):
        run_scenario(scn, out2, progress=False, overwrite=True)
    proc.kill()
    proc.communicate(timeout=60)


def test_ilp_time_limit_falls_back_and_is_counted(tiny, tmp_path):
    s = run_scenario(tiny("dispatcher.name=rtv", "scenario.mover=python", "build.n_requests=40",
                          "scenario.horizon_s=600", "build.window_s=600",
                          "dispatcher.time_limit_s=1e-6"),
                     tmp_path / "r", progress=False)
    ep = pd.read_parquet(tmp_path / "r" / "epochs.parquet")
    statuses = ep["d_ilp_status"].astype(str)
    assert s["ilp_epochs"] == int((ep["d_ilp_status"].notna()).sum()) > 0
    not_optimal = int((~statuses.str.lower().isin(["optimal", "empty"])).sum())
    assert s["ilp_not_optimal"] == not_optimal > 0  # the limit was hit and counted
    assert s["ilp_fallbacks"] == int(ep["d_ilp_fallback"].fillna(0).astype(bool).sum())
    assert s["status"] == "complete"
    assert s["requests"] == s["served"] + s["rejected"] + s["open"]


def test_killing_a_sweep_worker_stops_its_run_subprocess(tiny_dir, tmp_path):
    """The run subprocess of a sweep dies with the process that started it (no orphan)."""
    run_dir = tmp_path / "runs" / "r0"
    run_dir.mkdir(parents=True)
    task = {"run_id": "r0", "scenario": str(tiny_dir / "default.sumocfg"), "overrides": LONG,
            "run_dir": str(run_dir), "isolate": "process"}
    parent = subprocess.Popen([sys.executable, "-c",
                               "import json, sys; from sumo_ridepool.batch.sweep import "
                               "execute_run; execute_run(json.loads(sys.argv[1]))",
                               json.dumps(task)])
    _wait_mid_run(parent, run_dir, t_min=60.0)
    child = json.loads((run_dir / ".lock").read_text())["pid"]
    parent.kill()  # kill -9 of the sweep's worker
    parent.wait(30)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        os.kill(child, signal.SIGKILL)
        pytest.fail("the run subprocess outlived the sweep worker")
    s = json.loads((run_dir / "summary.json").read_text())
    assert s["status"] == "interrupted"  # it got SIGTERM and flushed
    from sumo_ridepool.batch.sweep import is_finished

    assert not is_finished(run_dir, LONG)


# ---------------------------------------------------------------- issue 23
SLOW_SETUP = ("import sys, time, runpy\n"
              "import sumo_ridepool.compose as c\n"
              "real = c.load_network\n"
              "def slow(*a, **k):\n"
              "    print('setup', file=sys.stderr, flush=True)\n"
              "    time.sleep(60)\n"
              "    return real(*a, **k)\n"
              "c.load_network = slow\n"
              "sys.argv = ['sumo_ridepool'] + sys.argv[1:]\n"
              "runpy.run_module('sumo_ridepool', run_name='__main__')\n")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_signal_during_setup_is_an_interrupted_run(tiny_dir, tmp_path, sig):
    out = tmp_path / "run"
    cmd = [sys.executable, "-c", SLOW_SETUP, str(tiny_dir / "default.sumocfg"), "--out",
           str(out), "--quiet"]
    for o in [*TINY, "scenario.mover=python"]:
        cmd += ["--set", o]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = [proc.stderr.readline().strip()]
    while lines[-1] != "setup" and len(lines) < 20 and proc.poll() is None:
        lines.append(proc.stderr.readline().strip())
    assert lines[-1] == "setup", lines  # in the setup, after the claim
    s = json.loads((out / "summary.json").read_text())  # written before the setup started
    assert s["status"] == "running" and s["phase"] == "setup"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["phase"] == "setup" and s["complete"] is False
    assert not (out / ".lock").exists()
    # nothing was computed: the same command runs again in the same directory
    args = [str(tiny_dir / "default.sumocfg"), "--out", str(out), "--quiet"]
    for o in [*TINY, "scenario.mover=python"]:
        args += ["--set", o]
    assert main(args) == 0
    assert json.loads((out / "summary.json").read_text())["status"] == "complete"


def test_a_setup_failure_says_failed_and_the_rerun_is_not_refused(tiny_dir, tmp_path, capsys):
    out = tmp_path / "run"
    args = [str(tiny_dir / "default.sumocfg"), "--out", str(out), "--quiet"]
    for o in [*TINY, "scenario.mover=python", "requests.snap_max_m=1"]:
        args += ["--set", o]
    bad = tmp_path / "bad.csv"
    bad.write_text("id,time_s,origin_x\n1,2,3\n")  # no usable columns: an error in the setup
    code = main([*args, "--set", f"requests.file={json.dumps(str(bad))}"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and s["phase"] == "setup" and "bad.csv" in s["error"]
    assert main(args) == 0  # the same directory is reused: nothing was computed in it


FSIZE_RUN = ("import resource, runpy, sys\n"
             "lim = int(sys.argv.pop(1))\n"
             "resource.setrlimit(resource.RLIMIT_FSIZE, (lim, lim))\n"
             "sys.argv = ['sumo_ridepool'] + sys.argv[1:]\n"
             "runpy.run_module('sumo_ridepool', run_name='__main__')\n")


def test_a_write_failure_mid_run_ends_failed_naming_the_file(tiny_dir, tmp_path):
    """A file size limit (as a full disk) hit by a growing table: status failed, the file
    named, no temporary file and no lock left, exit code 2."""
    out = tmp_path / "run"
    cmd = [sys.executable, "-c", FSIZE_RUN, "90000", str(tiny_dir / "default.sumocfg"),
           "--out", str(out), "--quiet"]
    for o in [*LONG, "scenario.mover=python"]:
        cmd += ["--set", o]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "could not write" in proc.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and "could not write" in s["error"]
    assert str(out) in s["error"] and ".lock" not in s["error"]
    assert s["simulated_until_s"] > 0 and "phase" not in s  # mid-run, not in the setup
    left = [p.name for p in out.rglob("*") if ".tmp" in p.name or p.name == ".lock"]
    assert left == []
