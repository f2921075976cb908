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
    assert "manhattan-network-wallar" in msg
    assert "python -m sumo_ridepool data fetch manhattan-network-wallar" in msg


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


# ------------------------------------------------------------------ defaults = config.SCHEMA
class _Built(Exception):
    """Raised by the stand-in builders once they have recorded their arguments."""


def _minimal_sidecars(root):
    """Per recipe: the fewest keys a sidecar needs (everything else takes its default)."""
    (root / "manhattan-network-wallar").mkdir(parents=True)
    (root / "manhattan-network-wallar" / "nyc_poly.kml").write_text("<kml/>")  # hashed only
    (root / "taxi.csv").write_text("x\n")
    (root / "shenzhen-futian-osmnx").mkdir()
    (root / "shenzhen-futian-osmnx" / "G.graphml").write_text("<graphml/>")
    (root / "bologna").mkdir()
    taxi = {"data_root": str(root), "taxi_file": "taxi.csv", "window_start": "2013-01-15 13:00"}
    return {
        "manhattan": {"build": {"recipe": "manhattan", **taxi},
                      "requests": {"file": "m.requests.csv"}},
        "manhattan_weekday": {"build": {"recipe": "manhattan_weekday", **taxi},
                              "requests": {"file": "w.requests.csv"}},
        "small_city": {"build": {"recipe": "small_city"}, "requests": {"file": "s.requests.csv"}},
        "shenzhen": {"build": {"recipe": "shenzhen", "data_root": str(root)},
                     "requests": {"file": "z.requests.csv"}},
        "sumo_scenario": {"build": {"recipe": "sumo_scenario", "data_root": str(root),
                                    "data_folder": "bologna"},
                          "requests": {"file": "b.requests.csv"},
                          "fleet": {"placement": "file", "placement_file": "b.fleet.csv"}},
    }


def _recorded(monkeypatch, sidecar, scenario_dir):
    """The arguments every builder of ``sidecar``'s recipe is called with."""
    import sumo_ridepool.cities.build as b
    import sumo_ridepool.cities.manhattan as m
    import sumo_ridepool.cities.weekday as w

    calls: dict = {}

    def record(name, stop=False, ret=None):
        def fn(*args, **kw):
            calls[name] = (args, kw)
            if stop:
                raise _Built
            return ret

        return fn

    net = scenario_dir / "manhattan-week-h13.net.xml"
    net.write_text("<net/>")
    monkeypatch.setattr(b, "build_manhattan_net", record("net", ret=net))
    monkeypatch.setattr(m, "build_manhattan_net", record("net", ret=net))
    monkeypatch.setattr(b, "import_trips", record("import", stop=True))
    monkeypatch.setattr(b, "build_small_city", record("small_city", stop=True))
    monkeypatch.setattr(b, "build_shenzhen", record("shenzhen", stop=True))
    monkeypatch.setattr(b, "build_sumo_scenario", record("sumo_scenario", stop=True))
    monkeypatch.setattr(w, "hash_inputs", record("weekday", stop=True))  # its parameters
    cfg = scenario_dir / "x.sumocfg"
    sumocfg = cfg if sidecar["build"]["recipe"] == "sumo_scenario" else None
    with pytest.raises(_Built):
        ensure_built(sidecar, scenario_dir, sumocfg=sumocfg, progress=False)
    return calls


@pytest.mark.parametrize(
    "recipe", ["manhattan", "manhattan_weekday", "small_city", "shenzhen", "sumo_scenario"]
)
def test_recipe_defaults_are_the_schema_defaults(recipe, tmp_path, monkeypatch):
    """A raw sidecar builds what the validated one (SCHEMA's defaults filled in) builds."""
    from sumo_ridepool.config import SCHEMA, validate

    raw = _minimal_sidecars(tmp_path / "data")[recipe]
    validated = validate(json.loads(json.dumps(raw)), "minimal.toml")
    got_raw = _recorded(monkeypatch, raw, tmp_path)
    got_validated = _recorded(monkeypatch, validated, tmp_path)
    assert got_raw == got_validated
    (args, kw), = [v for k, v in got_raw.items() if k != "net"]
    n_default = SCHEMA["build"]["n_requests"][1]
    snap_default = float(SCHEMA["requests"]["snap_max_m"][1])
    if recipe == "manhattan":
        assert kw["options"].snap_max_m == snap_default
        horizon = SCHEMA["scenario"]["horizon_s"][1]
        assert (kw["window"].end - kw["window"].start).total_seconds() == horizon
    elif recipe == "manhattan_weekday":
        params = args[1]
        assert (params["n"], params["snap_max_m"]) == (n_default, snap_default)
    elif recipe == "sumo_scenario":
        d = kw["demand"]
        assert (d.n_requests, d.seed) == (n_default, SCHEMA["build"]["seed"][1])
        assert d.fleet_size == SCHEMA["fleet"]["size"][1]
        assert d.vclass == SCHEMA["network"]["vclass"][1]
    else:
        assert kw["n_requests"] == n_default
    if "net" in got_raw:  # day and hour of the travel times
        net_args, _ = got_raw["net"]
        assert net_args[2:4] == (SCHEMA["build"]["day"][1], SCHEMA["build"]["hour"][1])


@pytest.mark.parametrize("cfg", sorted(SCENARIOS.glob("*.sumocfg")), ids=lambda p: p.stem)
def test_shipped_sumocfg_names_only_the_checkout(cfg):
    """A shipped sumocfg names its own folder or ``../networks/generated/`` (which
    ``scenarios copy`` rewrites), never a data folder of one machine: bologna-acosta-drt named
    ``../../shared/data/...`` until the exporter kept the source's own net-file."""
    import xml.etree.ElementTree as ET

    root = ET.parse(cfg).getroot()
    for el in root.iter():
        if el.tag.endswith("-files") or el.tag.endswith("-file"):
            for value in filter(None, (v.strip() for v in el.get("value", "").split(","))):
                assert not value.startswith("/"), (cfg.name, el.tag, value)
                assert value.startswith("../networks/generated/") or ".." not in value, (
                    cfg.name, el.tag, value)
