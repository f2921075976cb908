"""Per-request alternatives (anticipation.alternatives): counts on cases built by hand."""

from __future__ import annotations

import math

import pandas as pd
import pytest
from test_anticipation import D, P, _ctx, fwd, line, req

from sumo_ridepool.anticipation.alternatives import Alternatives
from sumo_ridepool.compose import run_scenario
from sumo_ridepool.model import Request, Snapshot, Stop, VehicleState


def _rows(alt: Alternatives) -> dict[int, dict]:
    return {int(r["request"]): r for r in alt.frame().to_dict("records")}


def test_two_idle_vehicles_one_request():
    """Both vehicles can serve it, each with the one order (pickup, drop-off), both routes
    ending at its destination: two vehicles, one distinct LN."""
    net = line()
    r = req(net, 0, 50, fwd(2), fwd(4))  # node 3 -> node 5
    a = VehicleState(0, 3, fwd(1), 0.0, True, 2)
    b = VehicleState(1, 3, fwd(5), 0.0, True, 6)
    alt = Alternatives(_ctx(net, rebalance=False))
    ep = alt.epoch(Snapshot(60.0, [a, b], {0: r}, new=[0]), 1)
    row = _rows(alt)[0]
    assert (row["feasible_vehicles"], row["feasible_trips"], row["feasible_routes"]) == (2, 2, 2)
    assert row["single_order_trips"] == 2 and row["distinct_ln"] == 1
    assert row["ln_at_destination"] == 1.0
    assert ep["alt_one_ln_share"] == 1.0 and ep["alt_feasible_vehicles_mean"] == 2.0


def test_a_passenger_on_board_gives_three_orders_and_two_last_nodes():
    """A vehicle carrying a passenger to node 7 and a new request 3 -> 5: the drop-off of
    the passenger can come before the pickup, between, or last (3 orders); the route ends
    at the new request's destination (node 5) in the first two and at node 7 in the last."""
    net = line()
    onboard = Request(0, 0.0, fwd(0), fwd(6), 1, net.loc_time(fwd(0), fwd(6)), 1e9, 1e9, 3.09)
    r = Request(1, 50.0, fwd(2), fwd(4), 1, net.loc_time(fwd(2), fwd(4)), 1e9, 1e9, 3.09)
    veh = VehicleState(0, 3, fwd(1), 0.0, True, 2, onboard=(0,), stops=(Stop(0, D, fwd(6)),),
                       load=1)
    alt = Alternatives(_ctx(net, rebalance=False))
    alt.epoch(Snapshot(60.0, [veh], {0: onboard, 1: r}, new=[1], pickup_time={0: 10.0}), 1)
    rows = _rows(alt)
    assert list(rows) == [1]  # the on-board passenger is not in the pool
    row = rows[1]
    assert (row["feasible_vehicles"], row["feasible_trips"], row["feasible_routes"]) == (1, 1, 3)
    assert row["single_order_trips"] == 0 and row["distinct_ln"] == 2
    assert row["ln_at_destination"] == pytest.approx(2 / 3)
    s = alt.summary()
    assert s["alt_single_order_trip_share"] == 0.0 and s["alt_one_ln_share"] == 0.0


def test_a_request_out_of_reach_has_no_alternative():
    net = line()
    r = Request(0, 50.0, fwd(6), fwd(5), 1, 30.0, 50.0 + 40.0, 1e9, 3.09)  # 40 s to be picked up
    veh = VehicleState(0, 3, fwd(0), 0.0, True, 1)
    alt = Alternatives(_ctx(net, rebalance=False))
    ep = alt.epoch(Snapshot(60.0, [veh], {0: r}, new=[0]), 1)
    row = _rows(alt)[0]
    assert row["feasible_vehicles"] == 0 and math.isnan(row["ln_at_destination"])
    assert ep["alt_requests"] == 0 and alt.summary()["alt_no_feasible_share"] == 1.0


def test_counters_and_keys_of_an_epoch_and_of_the_run():
    """Request 0 has two vehicles (one trip each, one order each), request 1 only vehicle 1
    (out of vehicle 0's reach); the shared trip {0, 1} is counted for both requests."""
    from sumo_ridepool.anticipation.alternatives import _Recorder

    net = line()
    r0 = req(net, 0, 50, fwd(2), fwd(4))
    r1 = Request(1, 50.0, fwd(6), fwd(5), 1, 30.0, 50.0 + 40.0, 1e9, 3.09)
    a = VehicleState(0, 3, fwd(1), 0.0, True, 2)
    b = VehicleState(1, 3, fwd(5), 0.0, True, 6)
    alt = Alternatives(_ctx(net, rebalance=False))
    ep = alt.epoch(Snapshot(60.0, [a, b], {0: r0, 1: r1}, new=[0, 1]), 1)
    rows = _rows(alt)
    assert sorted(ep) == ["alt_feasible_vehicles_mean", "alt_one_ln_share",
                          "alt_one_vehicle_share", "alt_requests"]
    n_veh = [rows[0]["feasible_vehicles"], rows[1]["feasible_vehicles"]]
    assert ep["alt_requests"] == 2 and ep["alt_feasible_vehicles_mean"] == sum(n_veh) / 2
    assert ep["alt_one_vehicle_share"] == sum(n == 1 for n in n_veh) / 2
    assert rows[0]["feasible_vehicles"] == 2 and rows[1]["feasible_vehicles"] == 1
    trips = alt.recorder.tasks
    for r in (0, 1):  # every (vehicle, trip) holding r, counted once; its one-order ones
        mine = [orders for (_, trip), orders in trips.items() if r in trip]
        assert rows[r]["feasible_trips"] == len(mine) >= 1
        assert rows[r]["single_order_trips"] == sum(len(o) == 1 for o in mine)
        assert rows[r]["feasible_routes"] == sum(len(o) for o in mine)
    # {0} on vehicles 0 and 1, {1} and {0, 1} (three orders) on vehicle 1
    assert {k: len(o) for k, o in trips.items()} == {
        (0, frozenset({0})): 1, (1, frozenset({0})): 1, (1, frozenset({1})): 1,
        (1, frozenset({0, 1})): 3}
    assert [(rows[r]["feasible_trips"], rows[r]["single_order_trips"],
             rows[r]["feasible_routes"]) for r in (0, 1)] == [(3, 2, 5), (2, 1, 4)]
    s = alt.summary()
    assert sorted(s) == sorted(["alt_epochs", "alt_request_epochs", "alt_no_feasible_share",
                                "alt_feasible_vehicles_mean", "alt_one_vehicle_share",
                                "alt_one_ln_share", "alt_single_order_trip_share",
                                "alt_routes_at_destination_share"])
    single = sum(len(o) == 1 for o in trips.values())
    assert s["alt_single_order_trip_share"] == single / len(trips) == 0.75
    routes = sum(rows[r]["feasible_routes"] for r in (0, 1))
    at_dest = sum(rows[r]["ln_at_destination"] * rows[r]["feasible_routes"] for r in (0, 1))
    assert s["alt_routes_at_destination_share"] == pytest.approx(at_dest / routes)
    assert s["alt_epochs"] == 1 and s["alt_request_epochs"] == 2
    # the recorder only records: its adjustment of every candidate is zero
    stops = (Stop(0, P, fwd(2)), Stop(0, D, fwd(4)))
    rec = _Recorder(net)
    rec.start(frozenset({0}))
    assert rec.adjust(a, stops, None) == 0.0 and list(rec.tasks) == [(0, frozenset({0}))]


def test_a_run_writes_alternatives_and_keeps_its_decisions(tiny, tmp_path):
    """Θ = 0 rewards with the diagnostics: same KPIs as without, alternatives.parquet written."""
    # half the tiny scenario (30 requests over 450 s, the same density): the diagnostics
    # search every alternative in pure Python, 240,000 candidates on the whole one
    base = ["dispatcher.name=rtv", "scenario.mover=python", "anticipation.technique=rewards",
            "anticipation.theta=0.0", "build.n_requests=30", "build.window_s=450",
            "scenario.horizon_s=450"]
    off = run_scenario(tiny(*base), tmp_path / "off", progress=False)
    on = run_scenario(tiny(*base, "anticipation.alternatives=true"), tmp_path / "on",
                      progress=False)
    for k in ("served", "rejected", "open", "vht_h", "mean_wait_s"):
        assert on[k] == off[k]
    alt = pd.read_parquet(tmp_path / "on" / "alternatives.parquet")
    req = pd.read_parquet(tmp_path / "on" / "requests.parquet")
    assert len(alt) > 0 and set(alt["request"]) <= set(req["request"])
    assert (alt["feasible_routes"] >= alt["feasible_trips"]).all()
    assert (alt["feasible_trips"] >= alt["feasible_vehicles"]).all()
    assert 0 < on["alt_request_epochs"] == len(alt)
    ep = pd.read_parquet(tmp_path / "on" / "epochs.parquet")
    assert "d_alt_one_ln_share" in ep.columns


def test_idle_reposition_moves_idle_vehicles_in_a_run(tiny, tmp_path):
    """Rewards steering only the idle vehicles (route_rewards = false): some vehicles are
    repositioned by the anticipation, and no route is rewarded."""
    base = ["dispatcher.name=rtv", "scenario.mover=python", "anticipation.technique=rewards",
            "anticipation.rate=gen_s", "anticipation.theta=6.0"]
    s = run_scenario(tiny(*base, "anticipation.idle_reposition=true",
                          "anticipation.route_rewards=false", "anticipation.counterfactual=true"),
                     tmp_path / "idle", progress=False)
    ep = pd.read_parquet(tmp_path / "idle" / "epochs.parquet")
    assert ep["d_n_reposition_anticipatory"].sum() > 0
    assert s["cf_reward_usd_total"] == 0.0  # no route earned a reward
    assert s["cf_repositions_differ_total"] > 0
    assert s["requests"] == s["served"] + s["rejected"] + s["open"]


def test_idle_coverage_in_a_run_with_zone_rates(tiny, tmp_path):
    """Coverage placement with a particle-filter (zone) rate: vehicles are moved, and the
    per-node demand counts each zone's rate once."""
    from sumo_ridepool.anticipation.plugin import Anticipation  # noqa: F401 (import check)

    base = ["dispatcher.name=rtv", "scenario.mover=python", "anticipation.technique=rewards",
            "anticipation.rate=gen_pf", "anticipation.theta=6.0", "rates.t_max=60.0",
            "anticipation.idle_reposition=true", "anticipation.route_rewards=false",
            "anticipation.idle_objective=coverage", "anticipation.cover_s=120.0"]
    s = run_scenario(tiny(*base), tmp_path / "cov", progress=False)
    ep = pd.read_parquet(tmp_path / "cov" / "epochs.parquet")
    assert ep["d_n_reposition_anticipatory"].sum() > 0
    assert s["requests"] == s["served"] + s["rejected"] + s["open"]
