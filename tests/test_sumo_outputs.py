"""SUMO's own outputs and a sumo-gui configuration in the run directory (issue 22, item 10)."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest
import sumolib

from sumo_ridepool.compose import run_scenario
from sumo_ridepool.config import ConfigError, load_scenario

SETS = ["build.grid=4", "build.n_requests=10", "scenario.horizon_s=300", "scenario.drain_s=300",
        "fleet.size=2"]


def test_sumo_outputs_in_the_run_dir_and_gui_config(tiny_dir, tmp_path):
    run = tmp_path / "run"
    scn = load_scenario(tiny_dir / "default.sumocfg",
                        [*SETS, 'sumo.outputs=["fcd", "summary", "edgedata", "emission"]'])
    run_scenario(scn, run, progress=False)
    for name, root in (("fcd.xml", "fcd-export"), ("sumo_summary.xml", "summary"),
                       ("edgedata.xml", "meandata"), ("emission.xml", "emission-export")):
        tree = ET.parse(run / name)
        assert tree.getroot().tag == root, name
    vehicles = {v.get("id") for v in ET.parse(run / "fcd.xml").getroot().iter("vehicle")}
    assert len(vehicles) == 2  # the fleet is in SUMO's floating car data
    # run.sumocfg names the run's own copies of the network and inputs, inside the run dir
    cfg = ET.parse(run / "run.sumocfg").getroot()
    net = cfg.find("input/net-file").get("value")
    assert net.startswith("sumo_inputs/") and (run / net).is_file()
    proc = subprocess.run([sumolib.checkBinary("sumo"), "-c", str(run / "run.sumocfg"),
                           "--end", "5", "--no-step-log", "true"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    # --overwrite clears them as run outputs
    run_scenario(load_scenario(tiny_dir / "default.sumocfg", SETS), run, progress=False,
                 overwrite=True)
    assert not (run / "fcd.xml").exists() and (run / "run.sumocfg").is_file()


def test_unknown_sumo_output_is_a_config_error(tiny_dir):
    with pytest.raises(ConfigError, match=r"sumo\.outputs"):
        load_scenario(tiny_dir / "default.sumocfg", ['sumo.outputs=["fcd", "../../x"]'])


def test_cli_sumo_outputs_error(tiny_dir):
    proc = subprocess.run([sys.executable, "-m", "sumo_ridepool", str(tiny_dir / "default.sumocfg"),
                           "--set", 'sumo.outputs=["nope"]'], capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 2
    assert "error: --set sumo.outputs=" in proc.stderr and "fcd" in proc.stderr
