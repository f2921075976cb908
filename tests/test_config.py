"""Scenario settings: defaults, overrides and the documented errors."""

from __future__ import annotations

import pytest

from sumo_ridepool.cli import main
from sumo_ridepool.config import ConfigError, load_scenario, parse_override


def test_override_types(tiny):
    scn = tiny("fleet.size=7", "dispatcher.name=rtv", "constraints.delta_s=30.5")
    assert scn.settings["fleet"]["size"] == 7
    assert scn.settings["dispatcher"]["name"] == "rtv"
    assert scn.settings["constraints"]["delta_s"] == 30.5
    assert parse_override("sumo.gui=true") == ("sumo", "gui", True)


@pytest.mark.parametrize(
    ("override", "pattern"),
    [
        ("fleet.capacity=0", r"fleet\.capacity = 0 is not allowed"),
        ("constraints.delta_s=0", r"constraints\.delta_s = 0 is not allowed"),
        ("constraints.delta_s=-5", r"constraints\.delta_s"),
        ("fleet.size=ten", r"fleet\.size must be int"),
        ("fleet.sise=3", r"unknown key\(s\) fleet\.sise"),
        ("flet.size=3", r"unknown section \[flet\]"),
        ("scenario.mover=carla", r"scenario\.mover"),
        ("constraints.omega_d_s=100", r"omega_d_s .* must be >= omega_w_s"),
    ],
)
def test_bad_settings_name_key_and_file(tiny, override, pattern):
    with pytest.raises(ConfigError, match=pattern) as err:
        tiny(override)
    # a value given on the command line is blamed on the command line, not the sidecar
    assert f"--set {override}" in str(err.value) and "default.toml" not in str(err.value)


def test_missing_files(tiny, tiny_dir, tmp_path, capsys):
    from sumo_ridepool.compose import prepare

    prepare(tiny(), progress=False)  # the network exists; the request file will not
    with pytest.raises(ConfigError, match="scenario not found"):
        load_scenario(tmp_path / "nope.sumocfg")
    lonely = tmp_path / "lonely.sumocfg"
    lonely.write_text((tiny_dir / "default.sumocfg").read_text())
    with pytest.raises(ConfigError, match=r"lonely\.toml is missing"):
        load_scenario(lonely)
    # through the CLI: a clear message, exit code 2, no traceback
    code = main([str(tiny_dir / "default.sumocfg"), "--set", 'requests.file="missing.csv"',
                 "--set", "build.recipe=\"\"", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "requests.file" in err and "does not exist" in err
    assert "Traceback" not in err


def test_cli_rejects_bad_override(tiny_dir, capsys):
    assert main([str(tiny_dir / "default.sumocfg"), "--set", "fleet.capacity=0"]) == 2
    assert "fleet.capacity" in capsys.readouterr().err


def test_settings_reference_is_current():
    from pathlib import Path

    from sumo_ridepool.docs import scenario_markdown

    doc = Path(__file__).resolve().parents[1] / "docs" / "scenario.md"
    assert doc.read_text().strip() == scenario_markdown().strip(), "regenerate docs/scenario.md"
