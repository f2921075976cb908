"""ensure_built / the build command and the shipped scenarios."""

from __future__ import annotations

import json
import logging
import shutil
import subprocess
import sys

import pytest

from sumo_ridepool.cities.build import ensure_built
from sumo_ridepool.cli import main as cli_main

from .conftest import REPO, need_geo

SCENARIOS = REPO / "scenarios"


@pytest.mark.parametrize("name", ["manhattan", "manhattan-2000x4", "small-city"])
def test_scenarios_validate(name):
    from sumo_ridepool.config import load_scenario

    scn = load_scenario(SCENARIOS / f"{name}.sumocfg")
    s = scn.settings
    assert s["constraints"]["delta_s"] == 60
    if name.startswith("manhattan"):
        assert scn.net_file.name == "manhattan-week-h13.net.xml"
        assert s["build"]["recipe"] == "manhattan"
        assert (s["fleet"]["size"], s["fleet"]["capacity"]) == (
            (1000, 3) if name == "manhattan" else (2000, 4)
        )
    else:
        assert s["build"]["recipe"] == "small_city" and s["scenario"]["horizon_s"] == 43_200
        assert (s["fleet"]["size"], s["fleet"]["capacity"]) == (10, 5)


def _copy_scenario(tmp_path, name, data_root=None):
    """A copy of a shipped scenario whose generated files go to tmp_path/gen."""
    scn = tmp_path / "scenarios"
    scn.mkdir(exist_ok=True)
    shutil.copy(SCENARIOS / f"{name}.sumocfg", scn)
    text = (SCENARIOS / f"{name}.toml").read_text()
    if data_root is not None:
        text = text.replace('data_root = ""', f'data_root = "{data_root}"')
    (scn / f"{name}.toml").write_text(text)
    (tmp_path / "networks" / "generated").mkdir(parents=True, exist_ok=True)
    return scn / f"{name}.sumocfg"


def _sidecar(cfg):
    import tomllib

    return tomllib.loads(cfg.with_suffix(".toml").read_text())


def test_missing_data_names_folder(tmp_path):
    cfg = _copy_scenario(tmp_path, "manhattan", data_root=str(tmp_path / "no-data"))
    with pytest.raises(FileNotFoundError) as exc:
        ensure_built(_sidecar(cfg), cfg.parent, progress=False)
    msg = str(exc.value)
    assert "manhattan-network-wallar" in msg and "tools/download_data.py" in msg


def test_unknown_and_empty_recipe(tmp_path):
    with pytest.raises(ValueError, match="unknown"):
        ensure_built({"build": {"recipe": "paris"}}, tmp_path)
    ensure_built({"build": {"recipe": ""}}, tmp_path)  # nothing to do
    ensure_built({}, tmp_path)


def test_manhattan_recipe(data, tmp_path, caplog):
    need_geo()
    caplog.set_level(logging.INFO, logger="sumo_ridepool")
    cfg = _copy_scenario(tmp_path, "manhattan", data_root=str(data))
    side = _sidecar(cfg)
    ensure_built(side, cfg.parent, sumocfg=cfg)
    out = caplog.text
    assert "[build] network" in out and "[build] requests" in out
    net = tmp_path / "networks" / "generated" / "manhattan-week-h13.net.xml"
    req = tmp_path / "networks" / "generated" / "manhattan-2013-01-01.requests.parquet"
    assert net.is_file() and req.is_file()
    counts = json.loads(req.with_suffix(".counts.json").read_text())
    assert counts["rows_in"] == counts["written"] + sum(counts["dropped"].values())
    assert counts["window"] == ["2013-01-01 00:00:00", "2013-01-01 00:30:00"]
    mtime = req.stat().st_mtime_ns
    caplog.clear()
    ensure_built(side, cfg.parent)  # finds the sumocfg by [scenario] name; cached
    assert "up to date" in caplog.text
    assert req.stat().st_mtime_ns == mtime
    # a run with a shorter horizon reads the same table (build.window_s): no rebuild
    side["scenario"]["horizon_s"] = 900
    ensure_built(side, cfg.parent, sumocfg=cfg, progress=False)
    assert req.stat().st_mtime_ns == mtime
    assert cli_main(["build", str(cfg), "--quiet"]) == 0
    # a sumocfg naming another hour than [build] is an error
    side["build"]["hour"] = 8
    with pytest.raises(ValueError, match="net-file"):
        ensure_built(side, cfg.parent, sumocfg=cfg, progress=False)


def test_small_city_recipe(tmp_path):
    cfg = _copy_scenario(tmp_path, "small-city")
    assert cli_main(["build", str(cfg), "--quiet"]) == 0
    gen = tmp_path / "networks" / "generated"
    req = gen / "small-city.requests.csv"
    assert (gen / "small-city.net.xml").is_file() and req.is_file()
    mtime = req.stat().st_mtime_ns
    # another run seed or a shorter horizon uses the same city and demand
    side = _sidecar(cfg)
    side["scenario"].update(seed=7, horizon_s=3600)
    ensure_built(side, cfg.parent, progress=False)
    assert req.stat().st_mtime_ns == mtime
    assert cli_main(["build", str(tmp_path / "missing.sumocfg")]) == 2


def test_download_fails_clearly_without_network(tmp_path):
    # a closed local port stands in for "no internet" (no traffic leaves the machine)
    proc = subprocess.run(
        [
            sys.executable,
            str(REPO / "tools" / "download_data.py"),
            "--dest",
            str(tmp_path),
            "--mirror",
            "http://127.0.0.1:9",
            "--timeout",
            "5",
        ],
        capture_output=True,
        check=False,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 1
    assert "cannot download" in proc.stderr and "no internet" in proc.stderr
    assert not list(tmp_path.rglob("*.csv"))
