"""Plain SUMO DRT scenarios (persons with taxi rides, taxis with the taxi device).

On a netgenerate grid: read with sumolib, run without a sidecar through the CLI under the
taxi-device mover and the plain-vehicle mover, outputs agree with SUMO's own personinfo,
and bad input is an error or a refused row with its reason.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import sumolib

from sumo_ridepool.config import ConfigError, load_scenario
from sumo_ridepool.drt import DrtError, read_drt, write_drt_routes

SUMOCFG = """<configuration><input><net-file value="grid.net.xml"/>
<route-files value="{routes}"/></input><time><step-length value="1"/></time></configuration>
"""


@pytest.fixture(scope="module")
def grid(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("drtgrid")
    subprocess.run([sumolib.checkBinary("netgenerate"), "--grid", "--grid.number", "4",
                    "--grid.length", "200", "--no-internal-links", "--no-turnarounds", "false",
                    "-o", str(folder / "grid.net.xml")], check=True, capture_output=True)
    return folder


def _scenario(folder: Path, *, n: int = 16, taxis: int = 3, seed: int = 3,
              background: tuple[str, ...] = ()) -> Path:
    net = sumolib.net.readNet(str(folder / "grid.net.xml"))
    edges = sorted(e.getID() for e in net.getEdges())
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        o, d = rng.choice(edges, size=2, replace=False)
        rows.append({"id": f"p{i}", "time_s": 5.0 + 25 * i, "origin_edge": o,
                     "destination_edge": d})
    fleet = [(f"taxi{k}", edges[(7 * k) % len(edges)]) for k in range(taxis)]
    write_drt_routes(folder / "drt.rou.xml", pd.DataFrame(rows), fleet, capacity=3, net=net,
                     background=background)
    cfg = folder / "run.sumocfg"
    cfg.write_text(SUMOCFG.format(routes="drt.rou.xml"))
    return cfg


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sumo_ridepool", *args], capture_output=True,
                          text=True, timeout=300, check=False)


def _personinfo(path: Path) -> dict[str, dict[str, str]]:
    out = {}
    for p in sumolib.xml.parse(str(path), "personinfo"):
        ride = p.ride[0] if p.hasChild("ride") else None
        out[p.id] = {} if ride is None else {"waiting": float(ride.waitingTime),
                                             "vehicle": ride.vehicle,
                                             "depart": float(ride.depart),
                                             "arrival": float(ride.arrival)}
    return out


def test_read_drt_finds_persons_taxis_and_background(grid, tmp_path):
    folder = tmp_path / "s"
    folder.mkdir()
    (folder / "grid.net.xml").symlink_to(grid / "grid.net.xml")
    walk = '    <person id="w0" depart="0.00"><walk from="A0A1" to="A1A2"/></person>'
    car = '    <vehicle id="bg0" depart="0"><route edges="A0A1 A1A2"/></vehicle>'
    cfg = _scenario(folder, n=5, background=(car, walk))
    drt = read_drt([cfg.parent / "drt.rou.xml"])
    assert list(drt.requests["id"]) == [f"p{i}" for i in range(5)]
    assert [t.id for t in drt.taxis] == ["taxi0", "taxi1", "taxi2"]
    assert drt.capacity == 3
    assert drt.background_persons == 1
    assert drt.background_vehicles == 1
    assert drt.requests["origin_edge"].str.len().min() > 0  # "from" read (sumolib: attr_from)


def test_sidecar_less_run_taxi_device_agrees_with_personinfo(grid, tmp_path):
    folder = tmp_path / "s"
    folder.mkdir()
    (folder / "grid.net.xml").symlink_to(grid / "grid.net.xml")
    cfg = _scenario(folder)
    out = tmp_path / "run"
    proc = _cli(str(cfg), "--out", str(out), "--set", "dispatcher.name=rtv")
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["mover"] == "taxi"
    assert summary["fleet"] == 3
    req = pd.read_parquet(out / "requests.parquet")
    assert len(req) == 16
    assert set(req["status"]) <= {"served", "rejected", "open"}
    served = req[req["status"] == "served"]
    assert len(served) >= 10
    info = _personinfo(out / "tripinfo.xml")
    for row in served.itertuples():
        ride = info[row.id]
        assert ride["vehicle"] == f"taxi{row.vehicle}"
        assert abs(ride["waiting"] - row.wait_s) <= 1.0
        assert abs((ride["arrival"] - ride["depart"]) - row.in_vehicle_s) <= 1.0
    for row in req[req["status"] == "rejected"].itertuples():
        assert info[row.id]["vehicle"] == "NULL"  # SUMO removed the person, no ride
    assert not (out / "refused.parquet").exists() or pd.read_parquet(
        out / "refused.parquet").empty
    calls = [json.loads(line)[2] for line in (out / "commands.jsonl").read_text().splitlines()]
    assert "dispatchTaxi" in calls


def test_same_drt_scenario_under_the_plain_mover(grid, tmp_path):
    folder = tmp_path / "s"
    folder.mkdir()
    (folder / "grid.net.xml").symlink_to(grid / "grid.net.xml")
    cfg = _scenario(folder)
    out = tmp_path / "run"
    proc = _cli(str(cfg), "--out", str(out), "--set", "dispatcher.name=rtv",
                "--set", "scenario.mover=sumo")
    assert proc.returncode == 0, proc.stderr[-2000:]
    req = pd.read_parquet(out / "requests.parquet")
    assert len(req) == 16 and (req["status"] == "served").sum() >= 10
    info = _personinfo(out / "tripinfo.xml")
    assert not info  # the persons are requests, not SUMO persons
    ids = {t.id for t in sumolib.xml.parse(str(out / "tripinfo.xml"), "tripinfo")}
    assert not any(i.startswith("taxi") for i in ids)  # the fleet is the project's vehicles


def _write(folder: Path, body: str, grid: Path) -> Path:
    folder.mkdir(exist_ok=True)
    if not (folder / "grid.net.xml").exists():
        (folder / "grid.net.xml").symlink_to(grid / "grid.net.xml")
    (folder / "drt.rou.xml").write_text(f"<routes>\n{body}\n</routes>\n")
    cfg = folder / "run.sumocfg"
    cfg.write_text(SUMOCFG.format(routes="drt.rou.xml"))
    return cfg


TAXI_TYPE = ('<vType id="t" vClass="taxi" personCapacity="{cap}">'
             '<param key="has.taxi.device" value="true"/></vType>')
TAXI = '<vehicle id="taxi0" type="t" depart="0"><route edges="A0A1"/></vehicle>'
PERSON = '<person id="p0" depart="5"><ride from="B1B2" to="C2C3" lines="taxi"/></person>'


def test_no_taxi_is_an_error(grid, tmp_path):
    cfg = _write(tmp_path / "s", PERSON, grid)
    with pytest.raises(ConfigError, match="no vehicle with the taxi device"):
        load_scenario(cfg)


def test_capacity_zero_is_an_error(grid, tmp_path):
    cfg = _write(tmp_path / "s", TAXI_TYPE.format(cap=0) + TAXI + PERSON, grid)
    with pytest.raises(ConfigError, match="personCapacity 0"):
        load_scenario(cfg)


def test_no_taxi_person_without_sidecar_is_the_missing_sidecar_error(grid, tmp_path):
    walk = '<person id="w0" depart="5"><walk from="B1B2" to="C2C3"/></person>'
    cfg = _write(tmp_path / "s", TAXI_TYPE.format(cap=2) + TAXI + walk, grid)
    with pytest.raises(ConfigError, match=r"settings file run\.toml is missing"):
        load_scenario(cfg)
    with pytest.raises(DrtError, match="no person with a taxi stage"):
        read_drt([cfg.parent / "drt.rou.xml"])


def test_unsorted_route_file_is_an_error(grid, tmp_path):
    late = '<person id="p1" depart="1"><ride from="B1B2" to="C2C3" lines="taxi"/></person>'
    cfg = _write(tmp_path / "s", TAXI_TYPE.format(cap=2) + TAXI + PERSON + late, grid)
    with pytest.raises(ConfigError, match="sorted"):
        load_scenario(cfg)


def test_other_dispatch_algorithm_is_an_error(grid, tmp_path):
    cfg = _write(tmp_path / "s", TAXI_TYPE.format(cap=2) + TAXI + PERSON, grid)
    out = tmp_path / "run"
    proc = _cli(str(cfg), "--out", str(out), "--set",
                'sumo.extra_args=["--device.taxi.dispatch-algorithm", "greedy"]')
    assert proc.returncode == 2
    assert "dispatch-algorithm = 'greedy'" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_bad_persons_are_refused_with_reasons(grid, tmp_path):
    bad = ('<person id="p1" depart="6"><ride from="nope" to="C2C3" lines="taxi"/></person>'
           '<person id="p2" depart="7"><ride from="B1B2" to="B1B2" lines="taxi"/></person>'
           '<person id="p3" depart="8"><ride to="C2C3" lines="taxi"/></person>')
    cfg = _write(tmp_path / "s", TAXI_TYPE.format(cap=2) + TAXI + PERSON + bad, grid)
    out = tmp_path / "run"
    proc = _cli(str(cfg), "--out", str(out), "--set", "dispatcher.name=rtv")
    assert proc.returncode == 0, proc.stderr[-2000:]
    refused = pd.read_parquet(out / "refused.parquet").set_index("id")["reason"].to_dict()
    assert refused == {"p1": "unknown_edge", "p2": "same_origin_destination",
                       "p3": "missing_field"}
    req = pd.read_parquet(out / "requests.parquet")
    assert list(req["id"]) == ["p0"] and req["status"].iloc[0] == "served"
    info = _personinfo(out / "tripinfo.xml")
    assert info["p0"]["vehicle"] == "taxi0"
    # a refused person is removed from SUMO (never left waiting for a taxi)
    assert all(info.get(p, {}).get("vehicle", "NULL") == "NULL" for p in ("p1", "p2", "p3"))


def test_anticipation_with_idle_repositioning_on_taxis(grid, tmp_path):
    folder = tmp_path / "s"
    folder.mkdir()
    (folder / "grid.net.xml").symlink_to(grid / "grid.net.xml")
    cfg = _scenario(folder, n=12, taxis=3)
    out = tmp_path / "run"
    proc = _cli(str(cfg), "--out", str(out), "--set", "dispatcher.name=rtv",
                "--set", "anticipation.technique=rewards", "--set", "anticipation.rate=gen_s",
                "--set", "anticipation.theta=1.0", "--set", "anticipation.idle_reposition=true",
                "--set", "anticipation.route_rewards=false")
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["anticipation"] == "rewards" and summary["status"] == "complete"
    req = pd.read_parquet(out / "requests.parquet")
    assert set(req["status"]) <= {"served", "rejected", "open"}
    calls = [json.loads(line) for line in (out / "commands.jsonl").read_text().splitlines()]
    assert any(c[2] == "changeTarget" for c in calls)  # idle taxis were repositioned
    veh = pd.read_parquet(out / "vehicles.parquet")
    assert veh["repositioning_s"].sum() > 0
    info = _personinfo(out / "tripinfo.xml")
    for row in req[req["status"] == "served"].itertuples():
        assert abs(info[row.id]["waiting"] - row.wait_s) <= 1.0


def test_replay_of_a_taxi_run_reproduces_persons(grid, tmp_path):
    folder = tmp_path / "s"
    folder.mkdir()
    (folder / "grid.net.xml").symlink_to(grid / "grid.net.xml")
    cfg = _scenario(folder, n=8)
    out = tmp_path / "run"
    assert _cli(str(cfg), "--out", str(out), "--set", "dispatcher.name=rtv").returncode == 0
    rep = tmp_path / "replay"
    proc = _cli("replay", str(out), "--headless", "--out", str(rep))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "0 refused" in proc.stdout + proc.stderr
    a, b = _personinfo(out / "tripinfo.xml"), _personinfo(rep / "tripinfo.xml")
    assert a and a == b  # every person waits, boards and rides as in the run
    assert "persons: 0 of 8 differ" in proc.stdout  # the replay's own comparison says so
    from sumo_ridepool.replay import compare_outputs

    text = (rep / "tripinfo.xml").read_text()
    i = text.index('waitingTime="', text.index("<personinfo"))
    j = text.index('"', i + len('waitingTime="'))
    (rep / "tripinfo.xml").write_text(text[:i] + 'waitingTime="999' + text[j:])
    cmp = compare_outputs(out, rep)
    assert cmp["personinfo"] == 8 and cmp["personinfo_differ"] == 1


def test_export_of_the_builtin_scenario_reproduces_it_under_the_plain_mover(tiny_dir, tmp_path):
    from sumo_ridepool.compose import run_scenario
    from sumo_ridepool.drt_export import export_scenario

    tiny = ["build.grid=5", "build.n_requests=30", "build.window_s=600",
            "scenario.horizon_s=600", "scenario.drain_s=300", "fleet.size=3"]
    src = load_scenario(tiny_dir / "default.sumocfg", tiny)
    base = run_scenario(src, tmp_path / "base", progress=False)
    info = export_scenario(src, tmp_path / "drt" / "tiny-drt")
    assert info["requests"] == 30 and info["taxis"] == 3
    drt = load_scenario(tmp_path / "drt" / "tiny-drt.sumocfg",
                        ["build.grid=5", "scenario.mover=sumo", "dispatcher.name=greedy"])
    assert drt.settings["fleet"]["size"] == 3
    got = run_scenario(drt, tmp_path / "plain", progress=False)
    for key in ("served", "rejected", "open", "mean_wait_s", "vht_h"):
        assert got[key] == pytest.approx(base[key]), key


def test_a_plan_withdrawing_a_committed_request_is_refused():
    from sumo_ridepool.model import Snapshot, Stop, StopKind
    from sumo_ridepool.simulation import DispatchError, Simulation

    class _Veh:
        def __init__(self, plan: list) -> None:
            self.plan, self.onboard = plan, []

    class _Sim:
        def __init__(self) -> None:
            self.veh = [_Veh([Stop(0, StopKind.PICKUP, 1), Stop(0, StopKind.DROPOFF, 2)]),
                        _Veh([])]
            self.r_status = np.array([2], dtype=np.int8)  # ASSIGNED
            self.counters = {"double_assignment": 0}

    from sumo_ridepool.dispatch.base import DispatchResult

    snap = Snapshot(60.0, [], {0: None}, [], assigned={0: 0}, committed={0: 0})
    moved = DispatchResult(routes={0: (), 1: (Stop(0, StopKind.PICKUP, 1),
                                              Stop(0, StopKind.DROPOFF, 2))})
    with pytest.raises(DispatchError, match="committed to vehicle 0"):
        Simulation._validate(_Sim(), snap, moved)


def test_run_sumocfg_keeps_outputs_inside_the_run_directory(grid, tmp_path):
    from sumo_ridepool.drt import write_sumocfg

    folder = tmp_path / "s"
    cfg = _write(folder, TAXI_TYPE.format(cap=2) + TAXI + PERSON, grid)
    (folder / "fcd.xml").write_text("<old/>")  # an output of an earlier SUMO run of the user
    cfg.write_text(cfg.read_text().replace(
        "</configuration>", '<output><fcd-output value="fcd.xml"/></output></configuration>'))
    out = write_sumocfg(cfg, tmp_path / "run" / "drt" / "run.sumocfg", route_files=None,
                        taxi_device=True)
    text = out.read_text()
    assert 'value="fcd.xml"' in text  # relative to the run's copy, not the user's file
    assert str((folder / "grid.net.xml").resolve()) in text
    assert 'device.taxi.dispatch-algorithm value="traci"' in text


def test_a_group_sharing_a_ride_is_one_request_of_its_size(grid, tmp_path):
    group = ('<person id="g1" depart="5" departPos="200"><ride from="B1B2" to="C2C3" '
             'lines="taxi" group="fam"/></person>'
             '<person id="g2" depart="5" departPos="200"><ride from="B1B2" to="C2C3" '
             'lines="taxi" group="fam"/></person>')
    cfg = _write(tmp_path / "s", TAXI_TYPE.format(cap=3) + TAXI + group, grid)
    out = tmp_path / "run"
    proc = _cli(str(cfg), "--out", str(out), "--set", "dispatcher.name=rtv")
    assert proc.returncode == 0, proc.stderr[-2000:]
    req = pd.read_parquet(out / "requests.parquet")
    assert list(req["id"]) == ["g1"] and int(req["passengers"].iloc[0]) == 2
    assert req["status"].iloc[0] == "served"
    info = _personinfo(out / "tripinfo.xml")
    for p in ("g1", "g2"):  # both rode the taxi, boarding when the request was picked up
        assert info[p]["vehicle"] == "taxi0"
        assert abs(info[p]["depart"] - req["t_pickup"].iloc[0]) <= 1.0


@pytest.mark.data
def test_shipped_bologna_drt_runs_while_traffic_delays_a_taxi(tmp_path):
    """In the shipped Bologna DRT scenario traffic delays taxi5's insertion past its depart
    time, when TraCI does not know it: it was coloured at its first assignment and a 120-s run
    ended in a traceback ("Vehicle 'taxi5' is not known"). Also: the exported sumocfg named
    ``../../shared/data/...`` as its network (skips without the data)."""
    from sumo_ridepool.datadirs import default_data_root as data_root

    if not (data_root() / "sumo-bologna-acosta" / "acosta.rou.xml").is_file():
        pytest.skip(f"sumo-bologna-acosta not found under {data_root()}")
    repo = Path(__file__).resolve().parents[1]
    out = tmp_path / "run"
    proc = _cli(str(repo / "scenarios" / "bologna-acosta-drt.sumocfg"), "--out", str(out),
                "--set", "scenario.horizon_s=120", "--set", "scenario.drain_s=0")
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "complete" and summary["adapter_errors"] == 0
    calls = [json.loads(line) for line in (out / "commands.jsonl").read_text().splitlines()]
    assert not any(a and a[0] == "taxi5" for _, _, _, a in calls)  # never in within 120 s
