"""One typed Settings, validated once before anything runs (issue 19).

Every setting is checked when the scenario loads (sidecar, ``--set``, API), before a network is
built or a file or directory is created; ``scenario.horizon_s`` only ends the request window;
``requests.scale`` resamples the demand; one alias table serves ``run --set`` and sweeps.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from sumo_ridepool.batch import grid as grid_module
from sumo_ridepool.batch.grid import Variant, resolve_key
from sumo_ridepool.builtin import write_builtin
from sumo_ridepool.compose import prepare
from sumo_ridepool.config import ConfigError, load_scenario, parse_override
from sumo_ridepool.network import load_network
from sumo_ridepool.requests import RequestTable, load_requests, resample_demand, scale_demand
from sumo_ridepool.settings import ALIASES, Settings

TINY = ["build.grid=5", "build.n_requests=60", "build.window_s=900", "scenario.horizon_s=900",
        "scenario.drain_s=600", "fleet.size=4", "scenario.mover=python",
        "dispatcher.name=greedy"]


def _fresh(tmp_path: Path) -> Path:
    """A new copy of the tiny scenario's files (nothing derived built yet)."""
    folder = tmp_path / "scn"
    write_builtin(folder, dispatcher="greedy")
    return folder / "default.sumocfg"


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sumo_ridepool", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600, check=False)


def _sets(*overrides: str) -> list[str]:
    return [a for o in (*TINY, *overrides) for a in ("--set", o)]


def test_a_typo_is_refused_before_any_file_and_the_corrected_run_works(tmp_path):
    cfg = _fresh(tmp_path)
    before = sorted(p.name for p in cfg.parent.iterdir())
    out = tmp_path / "run"
    bad = _cli(str(cfg), "--quiet", "--out", str(out), *_sets("dispatcher.name=rtvv"),
               cwd=tmp_path)
    assert bad.returncode == 2, bad.stderr
    assert "--set dispatcher.name=rtvv" in bad.stderr and "dispatcher.name" in bad.stderr
    assert "Traceback" not in bad.stderr
    assert not out.exists()  # no run directory ...
    assert sorted(p.name for p in cfg.parent.iterdir()) == before  # ... and nothing built
    good = _cli(str(cfg), "--quiet", "--out", str(out), *_sets("dispatcher.name=greedy"),
                cwd=tmp_path)
    assert good.returncode == 0, good.stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "complete"


@pytest.mark.parametrize(
    ("overrides", "names"),
    [
        (["anticipation.thetaa=1"], "anticipation.thetaa"),
        (["dispatcher.name=rtv", "dispatcher.max_trip_sise=2"], "dispatcher.max_trip_sise"),
        (["dispatcher.name=rtv", "dispatcher.max_trip_size=2.5"], "dispatcher.max_trip_size"),
        (["dispatcher.name=rtv", "dispatcher.solver=gurobi"], "dispatcher.solver"),
        (["dispatcher.max_trip_size=2"], "dispatcher.max_trip_size"),  # greedy takes none
        (["anticipation.technique=rewards"], "anticipation.technique"),  # needs the RTV
        (["dispatcher.name=rtv", "technique=artificial", "rate=rej_b"], "anticipation.rate"),
        (["dispatcher.name=rtv", "technique=rewards", "rate=gen_h"], "rates.history_files"),
        (["rates.eta=0"], "rates.eta"),
        (["rates.node_limt=3"], "rates.node_limt"),
        (["requests.scale=0"], "requests.scale"),
        (["build.recipe=atlantis"], "build.recipe"),
    ],
)
def test_every_section_is_checked_when_the_scenario_loads(tmp_path, overrides, names):
    cfg = _fresh(tmp_path)
    with pytest.raises(ConfigError, match=names.replace(".", r"\.")) as err:
        load_scenario(cfg, TINY + overrides)
    assert str(err.value).startswith("--set ")  # names the override it came from


def test_a_sidecar_error_names_the_file_and_key(tmp_path):
    cfg = _fresh(tmp_path)
    side = cfg.with_suffix(".toml")
    side.write_text(side.read_text() + "\n[anticipation]\nthetaa = 1.0\n")
    with pytest.raises(ConfigError, match=r"default\.toml: unknown key\(s\) anticipation\.thetaa"):
        load_scenario(cfg)
    side.write_text(side.read_text().replace("thetaa = 1.0", 'theta = "high"'))
    with pytest.raises(ConfigError, match=r"default\.toml: anticipation\.theta must be int or "
                                          r"float, got 'high'"):
        load_scenario(cfg)


def test_the_api_refuses_before_the_run_directory_exists(tmp_path):
    import sumo_ridepool

    cfg = _fresh(tmp_path)
    out = tmp_path / "api-run"
    with pytest.raises(ConfigError, match=r"dispatcher\.name = 'rtvv'"):
        sumo_ridepool.run(cfg, out, dispatcher__name="rtvv", scenario__mover="python")
    assert not out.exists()


def test_the_settings_are_typed_once_with_every_default():
    st = Settings.from_mapping({"dispatcher": {"name": "rtv", "max_trip_size": 2},
                                "anticipation": {"technique": "rewards", "theta": 2},
                                "rates": {"t_max": 60}})
    assert st.dispatcher.rtv.max_trip_size == 2 and st.dispatcher.rtv.solver == "highs"
    assert st.anticipation.theta == 2.0 and isinstance(st.anticipation.theta, float)
    assert st.rates.for_rate("rej_pf")["t_max"] == 60.0 and "psi" not in st.rates.for_rate("gen_h")
    assert st.requests.scale == 1.0 and st.technique == "rewards"


# -------------------------------------------------------------- one meaning of the horizon
def test_the_horizon_cuts_the_builtin_demand_instead_of_compressing_it(tmp_path):
    cfg = _fresh(tmp_path)
    long = load_scenario(cfg, TINY)
    prepare(long, progress=False)
    file = long.path(long.st.requests.file)
    text = file.read_text()
    short = load_scenario(cfg, [*TINY, "scenario.horizon_s=300"])
    prepare(short, progress=False)
    assert file.read_text() == text  # the same demand: not regenerated into 300 s
    net = load_network(short.net_file)
    t = load_requests(file, net, horizon_s=short.st.scenario.horizon_s)
    late = int((pd.read_csv(file)["time_s"] >= 300).sum())
    assert late > 0 and t.refused_counts().get("outside_horizon") == late
    assert t.accepted["time_s"].max() < 300


# ------------------------------------------------------------------------ requests.scale
def _table(n: int = 40) -> RequestTable:
    acc = pd.DataFrame({"id": [f"r{i}" for i in range(n)], "time_s": [20.0 * i for i in range(n)],
                        "origin": range(n), "destination": range(1, n + 1),
                        "passengers": 1, "direct_s": 60.0, "row": range(n)})
    return RequestTable(accepted=acc, refused=acc.iloc[:0][["row", "id"]], source="x")


def test_scale_resamples_the_demand_seeded():
    t = _table()
    two = scale_demand(t, 2, seed=1, horizon_s=800).accepted
    assert len(two) == 80 and two["id"].is_unique
    assert set(t.accepted["id"]) <= set(two["id"])  # every request kept, 40 copies added
    assert two["time_s"].is_monotonic_increasing and two["time_s"].between(0, 800 - 1e-9).all()
    half = scale_demand(t, 0.5, seed=1, horizon_s=800).accepted
    assert len(half) == 20 and set(half["id"]) < set(t.accepted["id"])
    again = scale_demand(t, 2, seed=1, horizon_s=800).accepted
    assert again.equals(two)
    assert not scale_demand(t, 2, seed=2, horizon_s=800).accepted.equals(two)
    assert scale_demand(t, 1, seed=1, horizon_s=800) is t  # 1 = the table as it is


def test_resample_with_a_window_draws_uniform_times():
    df = _table().accepted
    out = resample_demand(df, n=100, seed=3, window_s=600)
    assert len(out) == 100 and out["id"].is_unique
    assert out["time_s"].is_monotonic_increasing and out["time_s"].between(0, 600).all()


def test_scale_two_runs_twice_the_requests_through_the_cli(tmp_path):
    cfg = _fresh(tmp_path)
    runs = {}
    for scale in (1, 2):
        out = tmp_path / f"run{scale}"
        p = _cli(str(cfg), "--quiet", "--out", str(out), *_sets(f"requests.scale={scale}"),
                 cwd=tmp_path)
        assert p.returncode == 0, p.stderr
        runs[scale] = json.loads((out / "summary.json").read_text())
    assert runs[1]["requests"] == 60
    assert runs[2]["requests"] == 120


@pytest.mark.slow
def test_scale_two_on_the_builtin_default(tmp_path):
    """``python -m sumo_ridepool --set requests.scale=2``: twice the default's 500 requests."""
    p = _cli("--quiet", "--out", str(tmp_path / "r"), "--set", "requests.scale=2", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["requests"] == 1000


# ---------------------------------------------------------------------------- one alias table
def test_one_alias_table_for_run_and_sweep():
    assert grid_module.ALIASES is ALIASES
    assert parse_override("technique=rewards") == ("anticipation", "technique", "rewards")
    assert parse_override("scale=2") == ("requests", "scale", 2)
    assert resolve_key("technique") == "anticipation.technique"
    assert resolve_key("scale") == "requests.scale"  # a demand-intensity sweep axis
    v = Variant.parse("r:technique=rewards,theta=2")
    assert dict(v.settings) == {"anticipation.technique": "rewards", "anticipation.theta": 2}
    with pytest.raises(ConfigError, match=r"expected section\.key=value"):
        parse_override("nonsense=1")


def test_run_set_takes_an_alias(tmp_path):
    cfg = _fresh(tmp_path)
    scn = load_scenario(cfg, [*TINY, "dispatcher=rtv", "technique=rewards", "theta=2"])
    assert scn.st.technique == "rewards" and scn.st.anticipation.theta == 2.0
    assert scn.settings["anticipation"] == {"technique": "rewards", "theta": 2}
