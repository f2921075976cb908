"""--gui without a display (issue 22, item 6): checked first, with what to do."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import time

import pytest

from sumo_ridepool import replay as replay_mod
from sumo_ridepool.compose import run_scenario
from sumo_ridepool.config import load_scenario
from sumo_ridepool.display import display_problem
from sumo_ridepool.errors import ToolError

SETS = ["build.grid=4", "build.n_requests=10", "scenario.horizon_s=300", "scenario.drain_s=300",
        "fleet.size=2"]


def _no_x(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)


def test_display_problem(monkeypatch):
    _no_x(monkeypatch)
    assert "DISPLAY is not set" in display_problem()
    assert "does not exist" in display_problem(":87")


def test_cli_gui_without_display_fails_at_once(tiny_dir):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    args = [sys.executable, "-m", "sumo_ridepool", str(tiny_dir / "default.sumocfg"), "--gui"]
    for s in SETS:
        args += ["--set", s]
    t0 = time.monotonic()
    proc = subprocess.run(args, env=env, capture_output=True, text=True, timeout=120, check=False)
    assert time.monotonic() - t0 < 40  # TraCI's retries alone took about 45 s
    assert proc.returncode == 2
    assert "error: --gui needs a display" in proc.stderr
    assert "run without --gui" in proc.stderr and "Xvfb" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_setting_gui_without_display_fails_before_sumo(tiny_dir, tmp_path, monkeypatch):
    _no_x(monkeypatch)
    scn = load_scenario(tiny_dir / "default.sumocfg", [*SETS, "sumo.gui=true"])
    with pytest.raises(ToolError, match=r"sumo-gui .* needs a display"):
        run_scenario(scn, tmp_path / "run", progress=False)


@pytest.fixture(scope="module")
def sumo_run(tiny_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("guirun") / "run"
    run_scenario(load_scenario(tiny_dir / "default.sumocfg", SETS), out, progress=False)
    return out


def test_replay_gui_without_display(sumo_run, tmp_path, monkeypatch, caplog):
    _no_x(monkeypatch)
    monkeypatch.setattr(replay_mod, "xvfb_available", lambda: False)
    with pytest.raises(ToolError, match=r"--headless.*Xvfb is not installed"):
        replay_mod.replay(sumo_run, tmp_path / "r1", progress=False)
    # with Xvfb there: sumo-gui runs under a virtual display, and the log says so
    seen = {}

    @contextlib.contextmanager
    def fake_display(size):
        yield ":93"

    def fake_run(cmd, commands, t_end, result, **kw):
        seen.update(kw)

    monkeypatch.setattr(replay_mod, "xvfb_available", lambda: True)
    monkeypatch.setattr(replay_mod, "virtual_display", fake_display)
    monkeypatch.setattr(replay_mod, "_run", fake_run)
    replay_mod.replay(sumo_run, tmp_path / "r2", progress=False)
    assert seen["display"] == ":93" and seen["gui"] is True
    assert "virtual display (Xvfb)" in caplog.text

