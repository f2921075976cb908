"""Replay of a saved run from commands.jsonl: headless (libsumo) equality, sumo-gui screenshot."""

from __future__ import annotations

import argparse
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from sumo_ridepool import replay as rp
from sumo_ridepool.compose import run_scenario


@pytest.fixture(scope="module")
def run_dir(tiny_dir, tmp_path_factory) -> Path:
    """A tiny SUMO-mover run with rejections, colours and request POIs."""
    from conftest import TINY  # the top-level tests/conftest.py

    from sumo_ridepool.config import load_scenario

    out = tmp_path_factory.mktemp("run")
    scn = load_scenario(
        tiny_dir / "default.sumocfg", [*TINY, "fleet.size=2", "sumo.draw_requests=true"]
    )
    s = run_scenario(scn, out, progress=False)
    assert s["complete"] and s["rejected"] > 0 and s["served"] > 0
    return out


def _records(path: Path, tag: str) -> list[dict]:
    return [dict(e.attrib) for e in ET.parse(path).getroot().iter(tag)]


def test_headless_replay_reproduces_the_run(run_dir, tmp_path):
    res = rp.replay(run_dir, tmp_path / "rep", gui=False, progress=False)
    calls = sum(1 for line in (run_dir / "commands.jsonl").read_text().splitlines() if line)
    assert res.commands == calls
    kinds = {json.loads(line)[2] for line in (run_dir / "commands.jsonl").read_text().splitlines()}
    assert {"setRoute", "setStop", "setColor", "add"} <= kinds  # poi.add included
    summary = json.loads((run_dir / "summary.json").read_text())
    assert res.end_time == summary.get("simulated_until_s", 1500.0)  # at most horizon + drain
    stops_a = _records(run_dir / "stops.xml", "stopinfo")
    stops_b = _records(tmp_path / "rep" / "stops.xml", "stopinfo")
    assert len(stops_a) > 20
    assert [(s["id"], s["lane"], s["started"], s["ended"]) for s in stops_a] == [
        (s["id"], s["lane"], s["started"], s["ended"]) for s in stops_b
    ]
    assert stops_a == stops_b
    assert _records(run_dir / "tripinfo.xml", "tripinfo") == _records(
        tmp_path / "rep" / "tripinfo.xml", "tripinfo"
    )
    assert rp.compare_outputs(run_dir, tmp_path / "rep") == {
        "tripinfo": 2,
        "tripinfo_differ": 0,
        "stops": len(stops_a),
        "stops_differ": 0,
        "personinfo": 0,
        "personinfo_differ": 0,
    }


def test_cli_headless_exit_code(run_dir, tmp_path, capsys):
    p = argparse.ArgumentParser()
    rp.add_arguments(p)
    args = p.parse_args([str(run_dir), "--headless", "--out", str(tmp_path / "r"), "--quiet"])
    assert rp.run(args) == 0
    assert "stops: 0 of" in capsys.readouterr().out
    with pytest.raises(ValueError, match="headless"):
        rp.run(p.parse_args([str(run_dir), "--headless", "--screenshot", "x.png"]))


def test_commands_log_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"commands\.jsonl"):
        rp.read_commands(tmp_path / "commands.jsonl")
    bad = tmp_path / "commands.jsonl"
    bad.write_text('[0.0, "route", "add", ["r", ["e"]]]\n[0.0, "vehicle", "add", '
                   '["a", "r", "t", "0", "best", "stop", "0"]]\n'
                   '[1.0, "vehicle", "setRoute", ["a", []]]\n{"not": "a list"}\n')
    with pytest.raises(ValueError, match=":4:"):
        rp.read_commands(bad)
    bad.write_text('[0.0, "route", "add", ["r", ["e"]]]\n[0.0, "vehicle", "add", '
                   '["a", "r", "t", "0", "best", "stop", "0"]]\n'
                   '[5.0, "vehicle", "resume", ["a"]]\n[4.0, "vehicle", "resume", ["a"]]\n')
    with pytest.raises(ValueError, match="before"):
        rp.read_commands(bad)
    with pytest.raises(FileNotFoundError, match=r"summary\.json"):
        rp.replay(tmp_path, gui=False)


def test_screenshot_under_xvfb(run_dir, tmp_path):
    if not rp.xvfb_available():
        pytest.skip(
            "Xvfb is not installed (Debian: apt-get install -y xvfb); "
            "the headless sumo-gui screenshot needs it"
        )
    shot = tmp_path / "shot.png"
    res = rp.replay(
        run_dir,
        tmp_path / "gui",
        screenshot=shot,
        at=300,
        view=rp.ReplayView(window_size=(640, 400)),
        progress=False,
    )
    assert res.screenshot == shot.resolve() and shot.stat().st_size > 1000
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert res.end_time == 300.0
    import matplotlib.image as mpimg

    img = mpimg.imread(shot)
    assert img.shape[:2] == (400, 640) and img.std() > 0.01
    view = (tmp_path / "gui" / "view.xml").read_text()
    assert 'scheme name="sumo_ridepool"' in view and "vehicle_exaggeration" in view


def test_gui_replay_through_traci_reproduces_the_run(run_dir, tmp_path):
    """The sumo-gui (traci) replay applies the same calls: same stops and trips as the run."""
    if not rp.xvfb_available():
        pytest.skip(
            "Xvfb is not installed (Debian: apt-get install -y xvfb); sumo-gui needs a display"
        )
    with rp.virtual_display((640, 400)) as display:
        res = rp.replay(
            run_dir, tmp_path / "gui", gui=True, view=rp.ReplayView(display=display), progress=False
        )
    assert res.screenshot is None and not res.refused
    assert "-g" in res.command_line and any("sumo-gui" in c for c in res.command_line)
    assert rp.compare_outputs(run_dir, tmp_path / "gui")["stops_differ"] == 0
    assert rp.compare_outputs(run_dir, tmp_path / "gui")["tripinfo_differ"] == 0


def test_replay_view_validates():
    assert rp.ReplayView(window_size=[640, 400]).window_size == (640, 400)
    for bad in ((0, 400), (640,), (640.5, 400)):
        with pytest.raises(ValueError, match="window_size"):
            rp.ReplayView(window_size=bad)
    with pytest.raises(ValueError, match="exaggeration"):
        rp.ReplayView(exaggeration=0)
    with pytest.raises(ValueError, match="delay_ms"):
        rp.ReplayView(delay_ms=-1)
