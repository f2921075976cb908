"""The command line prints a clean JSON summary (no solver banner on stdout)."""

from __future__ import annotations

import json
import subprocess
import sys

from conftest import TINY


def test_run_prints_json_summary(tiny_dir, tmp_path):
    cmd = [sys.executable, "-m", "sumo_ridepool", str(tiny_dir / "default.sumocfg"), "--quiet",
           "--out", str(tmp_path / "run")]
    for s in [*TINY, "dispatcher.name=rtv", "scenario.mover=python"]:
        cmd += ["--set", s]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    summary = json.loads(out.stdout)
    assert summary["requests"] == summary["served"] + summary["rejected"] + summary["open"]


def test_build_command_and_force(tmp_path, capsys):
    import shutil
    from pathlib import Path

    from sumo_ridepool.cli import main

    root = Path(__file__).resolve().parents[1]
    scn = tmp_path / "scenarios"
    scn.mkdir()
    for ext in ("sumocfg", "toml"):
        shutil.copy(root / "scenarios" / f"default.{ext}", scn / f"default.{ext}")
    cfg = scn / "default.sumocfg"
    small = ["--set", "build.grid=4", "--set", "build.n_requests=20"]
    assert main(["build", str(cfg), *small]) == 0
    assert "are ready" in capsys.readouterr().out
    req = tmp_path / "networks" / "generated" / "default.requests.csv"
    net = tmp_path / "networks" / "generated" / "default.net.xml"
    before = (req.stat().st_mtime_ns, net.stat().st_mtime_ns)
    assert main(["build", str(cfg), *small]) == 0  # up to date: nothing rebuilt
    assert (req.stat().st_mtime_ns, net.stat().st_mtime_ns) == before
    assert main(["build", str(cfg), *small, "--force"]) == 0
    assert req.stat().st_mtime_ns > before[0] and net.stat().st_mtime_ns > before[1]
    assert main(["build", str(tmp_path / "nope.sumocfg")]) == 2
    assert "scenario not found" in capsys.readouterr().err


def test_sumo_refusing_its_arguments_is_one_error_line(tiny_dir, tmp_path, capsys):
    from sumo_ridepool.cli import main

    args = [str(tiny_dir / "default.sumocfg"), "--quiet", "--out", str(tmp_path / "run")]
    for s in [
        *TINY,
        "scenario.mover=sumo",
        'sumo.extra_args=["--default.carfollowmodel", "NoSuchModel"]',
    ]:
        args += ["--set", s]
    assert main(args) == 2  # SumoError is a ToolError: the user's input, not a bug
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    assert last.startswith("error: SUMO failed to start") and "Traceback" not in err


def test_a_bug_is_a_traceback_and_exit_code_1(tmp_path):
    code = ("import sys, sumo_ridepool.cli as cli\n"
            "def run_build(args):\n"
            "    return {}['a bug']\n"
            "cli.run_build = run_build\n"
            "sys.exit(cli.main(['build', 'x.sumocfg']))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path, check=False)
    assert out.returncode == 1
    assert "Traceback" in out.stderr and "KeyError: 'a bug'" in out.stderr
    assert "error: " not in out.stderr.splitlines()[-1]
