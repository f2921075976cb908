"""End-to-end runs of the tiny scenario: lifecycle, capacity, single service, constraints."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from sumo_ridepool.callbacks import RunCallbacks
from sumo_ridepool.compose import build_simulation, run_scenario
from sumo_ridepool.model import DispatchResult, Stop, StopKind
from sumo_ridepool.simulation import TIMING_KEYS, DispatchError


def _max_load(req: pd.DataFrame) -> dict[int, int]:
    """Max simultaneous passengers per vehicle, rebuilt from pickup/drop-off times."""
    out = {}
    rows = req[req["t_pickup"].notna()]
    for v, g in rows.groupby("vehicle"):
        ev = [(t, +p) for t, p in zip(g["t_pickup"], g["passengers"], strict=True)]
        ev += [(t, -p) for t, p in zip(g["t_dropoff"].fillna(np.inf), g["passengers"], strict=True)]
        load = peak = 0
        for _, d in sorted(ev, key=lambda x: (x[0], x[1])):  # drop-offs first at equal times
            load += d
            peak = max(peak, load)
        out[int(v)] = peak
    return out


@pytest.mark.parametrize("mover", ["python", "sumo"])
@pytest.mark.parametrize("dispatcher", ["greedy"])
def test_lifecycle_capacity_and_single_service(tiny, tmp_path, mover, dispatcher):
    scn = tiny(f"scenario.mover={mover}", f"dispatcher.name={dispatcher}")
    s = run_scenario(scn, tmp_path / "run", progress=False)
    assert s["complete"]
    assert s["requests"] == s["served"] + s["rejected"] + s["open"]
    assert s["input_rows"] == s["requests"] + s["refused_rows"] == 60
    assert s["served"] > 20  # the fleet really serves people
    req = pd.read_parquet(tmp_path / "run" / "requests.parquet")
    assert len(req) == s["requests"]
    assert req["id"].is_unique
    served = req[req["status"] == "served"]
    assert (served["vehicle"] >= 0).all()
    assert (served["t_pickup"] >= served["time_s"]).all()
    assert (served["t_dropoff"] > served["t_pickup"]).all()
    assert all(peak <= scn.settings["fleet"]["capacity"] for peak in _max_load(req).values())
    assert s["capacity_violations"] == 0 and s["double_assignment"] == 0
    # violations are reported, and equal what the request table shows
    wv = int((served["wait_s"] > scn.settings["constraints"]["omega_w_s"] + 1e-6).sum())
    assert s["wait_violations"] == wv
    if mover == "python":  # the matrix is the truth here: no constraint is ever broken
        assert s["wait_violations"] == 0 and s["delay_violations"] == 0
        assert (served["detour_s"] >= -1e-3).all()
    for f in ("vehicles.parquet", "epochs.parquet", "refused.parquet", "summary.json"):
        assert (tmp_path / "run" / f).is_file()
    if mover == "sumo":
        assert (tmp_path / "run" / "tripinfo.xml").stat().st_size > 0
        assert (tmp_path / "run" / "commands.jsonl").stat().st_size > 0
        assert s["stop_edge_mismatch"] == 0 and s["adapter_errors"] == 0
    rej = req[req["status"] == "rejected"]
    assert set(rej["reason"]) <= {"no_vehicle_in_reach", "no_feasible_vehicle"}
    assert sum(s["rejected_by_reason"].values()) == s["rejected"]
    veh = pd.read_parquet(tmp_path / "run" / "vehicles.parquet")
    assert len(veh) == 4 and veh["vht_h"].sum() > 0
    ep = pd.read_parquet(tmp_path / "run" / "epochs.parquet")
    assert ep["rejected_cum"].iloc[-1] == s["rejected"]


def test_every_rtv_rejection_has_its_reason(tiny, tmp_path):
    from sumo_ridepool.dispatch.rtv.reasons import REASONS

    s = run_scenario(tiny("scenario.mover=python", "dispatcher.name=rtv", "fleet.size=2"),
                     tmp_path / "run", progress=False)
    assert s["rejected"] > 0
    assert sum(s["rejected_by_reason"].values()) == s["rejected"]
    req = pd.read_parquet(tmp_path / "run" / "requests.parquet")
    rej = req[req["status"] == "rejected"]
    assert set(rej["reason"]) <= set(REASONS)
    assert rej["reason"].value_counts().to_dict() == s["rejected_by_reason"]
    gap = rej["reason"].isin(["ilp_preferred_others", "serving_costs_more_than_penalty"])
    assert rej.loc[gap, "reason_gap_usd"].notna().all()
    assert req.loc[req["status"] != "rejected", "reason_gap_usd"].isna().all()


def test_same_seed_same_kpis(tiny, tmp_path):
    a = run_scenario(tiny(), tmp_path / "a", progress=False)
    b = run_scenario(tiny(), tmp_path / "b", progress=False)
    strip = lambda s: {k: v for k, v in s.items() if k not in TIMING_KEYS}  # noqa: E731
    assert strip(a) == strip(b)
    c = run_scenario(tiny("scenario.seed=2"), tmp_path / "c", progress=False)
    assert strip(c) != strip(a)


def test_sumo_and_python_movers_agree_on_one_vehicle(tiny_dir, tmp_path):
    """One vehicle, one request: SUMO's times match the matrix within 15 % + 10 s."""
    from sumo_ridepool.config import load_scenario
    from sumo_ridepool.network import load_network

    net = load_network(tiny_dir / "default.net.xml")
    edges = net.largest_scc_edges()
    o, d, start = (net.edge_ids[e] for e in (edges[3], edges[40], edges[20]))
    req = tmp_path / "one.csv"
    req.write_text(f"id,time_s,origin_edge,destination_edge\nr1,10,{o},{d}\n")
    place = tmp_path / "place.csv"
    place.write_text(f"vehicle,edge\n0,{start}\n")
    res = {}
    for mover in ("python", "sumo"):
        scn = load_scenario(tiny_dir / "default.sumocfg", [
            "build.grid=5", "fleet.size=1", "fleet.placement=file",
            f'fleet.placement_file="{place}"', f'requests.file="{req}"',
            "scenario.horizon_s=60", "scenario.drain_s=900", f"scenario.mover={mover}",
            "network.time_factor=1.0", "constraints.pickup_slack_s=0"])
        run_scenario(scn, tmp_path / mover, progress=False)
        res[mover] = pd.read_parquet(tmp_path / mover / "requests.parquet").iloc[0]
    py, su = res["python"], res["sumo"]
    assert py["status"] == su["status"] == "served"
    for col in ("t_pickup", "t_dropoff"):
        leg_py = py[col] - 60.0  # both are dispatched at the first epoch, t = 60 s
        leg_su = su[col] - 60.0
        assert leg_su >= leg_py - 1.0
        assert leg_su <= 1.15 * leg_py + 10.0, (col, leg_py, leg_su)


class _DoubleBooker:
    """A broken dispatcher: plans every new request in two vehicles."""

    name = "broken"

    def dispatch(self, snap):
        res = DispatchResult()
        for rid in snap.new[:1]:
            r = snap.requests[rid]
            stops = (
                Stop(rid, StopKind.PICKUP, r.origin),
                Stop(rid, StopKind.DROPOFF, r.destination),
            )
            res.routes = {0: stops, 1: stops}
        res.rejected = snap.new[1:]
        return res


def test_broken_dispatcher_is_caught(tiny, tmp_path):
    sim = build_simulation(tiny("scenario.mover=python"), tmp_path / "x", progress=False,
                           dispatcher=_DoubleBooker())
    with pytest.raises(DispatchError, match="planned in vehicles"):
        sim.run()
    # what was computed before the error is on disk
    partial = json.loads((tmp_path / "x" / "summary.json").read_text())
    assert partial["complete"] is False
    assert partial["requests"] == partial["served"] + partial["rejected"] + partial["open"]


class _FirstVehicleOnly:
    """A fake dispatcher: serves each request alone in vehicle 0 when idle, rejects the rest."""

    name = "first-vehicle-only"

    def __init__(self):
        self.calls = 0

    def dispatch(self, snap):
        self.calls += 1
        res = DispatchResult()
        v0 = snap.vehicles[0]
        rest = list(snap.new)
        if v0.idle and rest:
            rid = rest.pop(0)
            r = snap.requests[rid]
            res.routes = {0: (Stop(rid, StopKind.PICKUP, r.origin),
                              Stop(rid, StopKind.DROPOFF, r.destination))}
        res.rejected = rest
        res.reasons = dict.fromkeys(rest, "fake_busy")
        return res


def test_loop_runs_a_dispatcher_passed_in(tiny, tmp_path):
    fake = _FirstVehicleOnly()
    sim = build_simulation(tiny("scenario.mover=python", "fleet.size=2"), tmp_path / "f",
                           progress=False, dispatcher=fake)
    assert sim.dispatcher is fake and type(sim.callbacks) is RunCallbacks
    s = sim.run()
    req = pd.read_parquet(tmp_path / "f" / "requests.parquet")
    assert s["status"] == "complete" and fake.calls == len(
        pd.read_parquet(tmp_path / "f" / "epochs.parquet")
    )
    assert s["dispatcher"] == "greedy"  # the settings' name is recorded; the loop ran the fake
    served = req[req["status"] == "served"]
    assert len(served) > 0 and set(served["vehicle"]) == {0}
    assert (req.loc[req["status"] == "rejected", "reason"] == "fake_busy").all()
    assert s["served"] + s["rejected"] + s["open"] == s["requests"] == len(req)
    # vehicle 0 never carries two requests at once, vehicle 1 never moves
    veh = pd.read_parquet(tmp_path / "f" / "vehicles.parquet")
    assert s["max_onboard"] <= served["passengers"].max() and veh.loc[1, "occupied_s"] == 0


def test_builtin_recipe_rebuilds_only_its_own_files(tiny, tmp_path):
    from sumo_ridepool.compose import prepare

    scn = tiny("build.n_requests=30")
    prepare(scn, progress=False)
    own = scn.path(scn.settings["requests"]["file"])
    assert len(own.read_text().splitlines()) == 31
    prepare(tiny("build.n_requests=20"), progress=False)  # settings changed: rebuilt
    assert len(own.read_text().splitlines()) == 21
    mine = tmp_path / "mine.csv"
    mine.write_text("id,time_s,origin_edge,destination_edge\n")
    prepare(tiny(f'requests.file="{mine}"'), progress=False)  # a user's file is never touched
    assert mine.read_text() == "id,time_s,origin_edge,destination_edge\n"


def test_loop_runs_a_mover_passed_in_and_reports_its_stats(tiny, tmp_path):
    from sumo_ridepool.compose import prepare
    from sumo_ridepool.movers import MoverStats
    from sumo_ridepool.movers.python_mover import PythonMover
    from sumo_ridepool.network import load_network

    class _CountingMover(PythonMover):
        """The python mover, with made-up adapter counters (what summary.json must show)."""

        def stats(self):
            return MoverStats(errors=2, teleports=7, reinserted=1, collisions=3,
                              router_fallbacks=4, sumo_seconds=0.5)

    scn = tiny("scenario.mover=sumo")  # the scenario's mover is not used: the fake is
    prepare(scn, progress=False)
    mover = _CountingMover(load_network(scn.net_file))
    s = build_simulation(scn, tmp_path / "m", progress=False, mover=mover).run()
    assert s["status"] == "complete" and s["served"] > 0
    assert (s["adapter_errors"], s["teleports"], s["vehicles_reinserted"], s["collisions"],
            s["router_fallbacks"], s["sumo_s"]) == (2, 7, 1, 3, 4, 0.5)
    assert not (tmp_path / "m" / "commands.jsonl").exists()  # SUMO never started
    ep = pd.read_parquet(tmp_path / "m" / "epochs.parquet")
    assert (ep["sumo_s"] == 0.5).all()


def test_run_parts_validate_start_edges():
    """RunParts (the loop's collaborators) refuses start edges the network lacks."""
    import itertools

    from sumo_ridepool.network import from_arrays
    from sumo_ridepool.simulation import RunParts

    ids, ef, et = [], [], []
    for u, v in itertools.permutations(range(3), 2):
        ids.append(f"{u}-{v}")
        ef.append(u)
        et.append(v)
    net = from_arrays(["0", "1", "2"], np.zeros((3, 2)), ids, ef, et, [10.0] * len(ids))
    parts = RunParts(net=net, table=None, start_edges=[0, 5], dispatcher=None, mover=None,
                     callbacks=None)
    assert parts.start_edges.dtype == np.int64 and parts.start_edges.tolist() == [0, 5]
    assert isinstance(parts.callbacks, RunCallbacks) and parts.replay_sumocfg is None
    with pytest.raises(ValueError, match="vehicle 1 starts on edge index 6"):
        RunParts(net=net, table=None, start_edges=[0, 6], dispatcher=None, mover=None)
    with pytest.raises(ValueError, match="non-empty 1-D"):
        RunParts(net=net, table=None, start_edges=[], dispatcher=None, mover=None)
    with pytest.raises(ValueError, match="edge index -1"):
        RunParts(net=net, table=None, start_edges=np.array([-1]), dispatcher=None, mover=None)


def test_a_final_status_that_cannot_be_written_is_logged_naming_the_run(tmp_path, caplog):
    """The last resort of a failed run: the tables could not be written, then not even
    ``summary.json`` (here: its folder is gone): the error says both, the log names the run."""
    import logging
    from types import SimpleNamespace

    from sumo_ridepool.simulation import Simulation

    def flush(status):
        raise OSError(f"No space left on device ({status})")

    out = tmp_path / "gone"
    fake = SimpleNamespace(flush=flush, _last_summary={"requests": 3}, status="failed",
                           error="boom", t_stop=10.0, out=out)
    with caplog.at_level(logging.ERROR, logger="sumo_ridepool.simulation"):
        Simulation._final_flush(fake)
    assert fake.error == ("boom; the final outputs could not be written: "
                          "No space left on device (failed)")
    assert f"{out}: could not write the run's status either" in caplog.text
    # with its folder there, summary.json says failed, with the error and the time reached
    out.mkdir()
    Simulation._final_flush(fake)
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["complete"], s["simulated_until_s"], s["requests"]) == (
        "failed", False, 10.0, 3)
    assert s["error"].endswith("could not be written: No space left on device (failed)")


class _RejectAllNoReason:
    """A fake dispatcher that rejects every new request and gives no reason."""

    name = "reject-all"

    def dispatch(self, snap):
        res = DispatchResult()
        res.rejected = list(snap.new)
        return res


def test_a_rejection_without_a_reason_is_no_feasible_assignment(tiny, tmp_path):
    sim = build_simulation(tiny("scenario.mover=python", "fleet.size=1"), tmp_path / "r",
                           progress=False, dispatcher=_RejectAllNoReason())
    s = sim.run()
    req = pd.read_parquet(tmp_path / "r" / "requests.parquet")
    assert s["rejected"] == len(req) > 0
    assert set(req["reason"]) == {"no_feasible_assignment"}
    assert s["rejected_by_reason"] == {"no_feasible_assignment": len(req)}


def test_summary_says_running_while_the_dispatcher_runs(tiny, tmp_path):
    """What a reader of a run in progress sees (sweep restarts and report go by it)."""
    out = tmp_path / "s"
    seen = []

    class _ReadsStatus(_RejectAllNoReason):
        def dispatch(self, snap):
            seen.append(json.loads((out / "summary.json").read_text())["status"])
            return super().dispatch(snap)

    s = build_simulation(tiny("scenario.mover=python", "fleet.size=1"), out, progress=False,
                         dispatcher=_ReadsStatus()).run()
    assert len(seen) > 10 and set(seen) == {"running"}
    assert s["status"] == json.loads((out / "summary.json").read_text())["status"] == "complete"


def test_odometers_that_cannot_be_read_are_unknown_distances(tiny, tmp_path, monkeypatch,
                                                             caplog):
    """SUMO gone before the distances were read: the run completes, ``distance_m`` is NaN
    for every vehicle and the log says why; the table has the documented columns."""
    from sumo_ridepool.movers import python_mover

    def gone(self):
        raise RuntimeError("connection closed by SUMO")

    monkeypatch.setattr(python_mover.PythonMover, "distance_m", gone)
    out = tmp_path / "o"
    s = build_simulation(tiny("scenario.mover=python", "fleet.size=2"), out, progress=False,
                         dispatcher=_RejectAllNoReason()).run()
    assert s["status"] == "complete"
    veh = pd.read_parquet(out / "vehicles.parquet")
    assert list(veh.columns) == ["vehicle", "start_edge", "vht_h", "distance_m", "idle_s",
                                 "to_pickup_s", "occupied_s", "repositioning_s"]
    assert veh["vehicle"].tolist() == [0, 1] and veh["distance_m"].isna().all()
    assert "could not read the odometers (connection closed by SUMO)" in caplog.text
