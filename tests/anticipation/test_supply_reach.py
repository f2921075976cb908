"""The deficit's coverage reach and its slot cut (issue 24, docs/fidelity.md §19): a vehicle
covers the regions within ``deficit_reach_s`` of its own, weighted by ``1 − t / reach``; the
values are checked against an independent Poisson computation, and a tiny run shows both
settings change the decisions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import poisson

from sumo_ridepool.anticipation.settings import AnticipationSettings
from sumo_ridepool.anticipation.supply import DeficitModel, Regions
from sumo_ridepool.compose import run_scenario
from sumo_ridepool.errors import ConfigError

# three regions on a line: centres 0, 1, 2; 100 s between neighbours, 200 s end to end
TIMES = np.array([[0.0, 100.0, 200.0], [100.0, 0.0, 100.0], [200.0, 100.0, 0.0]])
REGIONS = Regions(np.arange(3), np.arange(3))


def _tail(s, mu):
    """P(N ≥ s) for N ~ Poisson(mu), s an integer ≥ 1 (κ = 1)."""
    return float(poisson.sf(s - 1, mu))


def test_the_kernel_weights_fall_linearly_to_the_reach():
    src, dst, w = REGIONS.reach_kernel(TIMES, 150.0)
    got = {(int(a), int(b)): float(x) for a, b, x in zip(src, dst, w, strict=True)}
    third = 1 - 100 / 150
    assert got == pytest.approx({(0, 0): 1.0, (1, 1): 1.0, (2, 2): 1.0, (0, 1): third,
                                 (1, 0): third, (1, 2): third, (2, 1): third})
    # beyond the reach (200 s > 150 s) no pair; a reach under every distance: identity
    src, dst, _ = REGIONS.reach_kernel(TIMES, 50.0)
    assert (src == dst).all() and len(src) == 3


def test_covered_supply_and_region_value_against_a_hand_computation():
    kernel = REGIONS.reach_kernel(TIMES, 200.0)  # weights 1, 0.5 (neighbours), 0 (ends)
    d = DeficitModel(REGIONS, horizon_s=100.0, kernel=kernel)
    d.rate_s = np.array([0.03, 0.01, 0.0])  # mean 3, 1, 0 requests over the horizon
    supply = np.array([1.0, 0.0, 2.0])
    cov = d.covered(supply)
    assert cov == pytest.approx([1.0, 0.5 + 1.0, 2.0])  # region 1 sees half of 0 and of 2
    # the k-th vehicle added at region 1: its own marginal plus half of region 0's
    mu = d.mean_demand
    for k in (1, 2):
        want = _tail(int(np.ceil(1.5 + k - 1e-9)), mu[1])
        want += 0.5 * _tail(int(np.ceil(1.0 + 0.5 * k - 1e-9)), mu[0])
        assert d.region_value(cov, float(k))[1] == pytest.approx(want)
    # without a kernel: the plain marginal of the region
    plain = DeficitModel(REGIONS, horizon_s=100.0)
    plain.rate_s = d.rate_s
    assert plain.covered(supply) is supply
    assert plain.region_value(supply, 1.0) == pytest.approx(
        plain.marginal(np.arange(3), supply + 1.0))


def test_a_region_covered_by_its_neighbour_is_worth_less_with_the_reach():
    """Demand in region 1 only; one vehicle in region 0, 100 s away. Without the reach a
    vehicle sent to region 1 is its first; with it, region 1 already holds half a vehicle,
    so the slot is worth less and a vehicle at 0 is worth something for covering 1."""
    supply = np.array([1.0, 0.0, 0.0])
    plain = DeficitModel(REGIONS, horizon_s=100.0)
    plain.rate_s = np.array([0.0, 0.02, 0.0])
    reach = DeficitModel(REGIONS, horizon_s=100.0,
                         kernel=REGIONS.reach_kernel(TIMES, 200.0))
    reach.rate_s = plain.rate_s
    _, w_plain = plain.slots(supply, max_slots=1)
    reg, w_reach = reach.slots(supply, max_slots=1)
    assert w_plain[0] == pytest.approx(_tail(1, 2.0))
    assert w_reach[list(reg).index(1)] < w_plain[0]
    assert reach.region_value(reach.covered(supply), 0.0)[0] > 0.0
    assert plain.region_value(supply, 0.0)[0] == 0.0
    # the cut: slots worth less than min_worth are not offered
    reg_cut, w_cut = reach.slots(supply, max_slots=3, min_worth=0.5)
    assert (w_cut >= 0.5).all() and len(reg_cut) < len(reach.slots(supply, max_slots=3)[0])


def test_the_settings_are_checked():
    assert AnticipationSettings.from_mapping({}).deficit_reach_s == 0.0
    assert AnticipationSettings.from_mapping({}).deficit_min_worth == 0.01
    with pytest.raises(ConfigError, match="deficit_reach_s"):
        AnticipationSettings.from_mapping({"deficit_reach_s": -1})
    with pytest.raises(ConfigError, match="deficit_min_worth"):
        AnticipationSettings.from_mapping({"deficit_min_worth": 0})


BASE = ["dispatcher.name=rtv", "scenario.mover=python", "fleet.size=6",
        "constraints.omega_w_s=40", "anticipation.technique=rewards", "anticipation.rate=gen_b",
        "anticipation.theta=2.0", "anticipation.idle_reposition=true",
        "anticipation.route_rewards=false", "anticipation.value=deficit",
        "anticipation.deficit_zone_s=60", "anticipation.commit_moves=true"]


def test_reach_and_cut_change_the_moves_of_a_run(tiny, tmp_path):
    plain = run_scenario(tiny(*BASE), tmp_path / "plain", progress=False)
    reach = run_scenario(tiny(*BASE, "anticipation.deficit_reach_s=240"), tmp_path / "reach",
                         progress=False)
    # over a 60 s horizon the slots are worth well under one request: a cut at 0.5 binds
    short = "anticipation.deficit_horizon_s=60"
    uncut = run_scenario(tiny(*BASE, short), tmp_path / "uncut", progress=False)
    cut = run_scenario(tiny(*BASE, short, "anticipation.deficit_min_worth=0.5"),
                       tmp_path / "cut", progress=False)
    for s in (plain, reach, uncut, cut):
        assert s["requests"] == s["served"] + s["rejected"] + s["open"]
    keys = ("reposition_moves_anticipatory", "reposition_vh_h_anticipatory", "served")
    assert [reach[k] for k in keys] != [plain[k] for k in keys]
    assert cut["reposition_moves_anticipatory"] < uncut["reposition_moves_anticipatory"]


def test_the_move_book_counts_how_long_a_vehicle_has_been_idle():
    from sumo_ridepool.anticipation.supply import MoveBook
    from sumo_ridepool.model import Snapshot, Stop, StopKind, VehicleState

    def snap(time, busy):
        stops = (Stop(1, StopKind.PICKUP, 0),)
        vs = [VehicleState(v, 3, 0, 0.0, True, 0, (), stops if v in busy else (), 0)
              for v in range(2)]
        return Snapshot(time, vs, {}, [], {}, {})

    book = MoveBook()
    book.refresh(snap(0.0, busy={1}))
    book.refresh(snap(60.0, busy=set()))
    assert book.idle_for(0, 60.0) == 60.0 and book.idle_for(1, 60.0) == 0.0
    book.refresh(snap(120.0, busy={0}))  # a trip resets the clock
    book.refresh(snap(180.0, busy=set()))
    assert book.idle_for(0, 180.0) == 0.0 and book.idle_for(1, 180.0) == 120.0
    assert book.idle_for(7, 180.0) == 0.0  # never seen


def test_a_minimum_idle_time_holds_back_the_fresh_vehicles(tiny, tmp_path):
    args = [*BASE, "anticipation.joint_rebalance=true"]
    free = run_scenario(tiny(*args), tmp_path / "free", progress=False)
    # longer than the run (900 s + 600 s drain): no vehicle is ever old enough to be moved
    held = run_scenario(tiny(*args, "anticipation.reposition_min_idle_s=2000"),
                        tmp_path / "held", progress=False)
    assert held["requests"] == held["served"] + held["rejected"] + held["open"]
    assert free["reposition_moves"] > 0 and held["reposition_moves"] == 0
    with pytest.raises(ConfigError, match="reposition_min_idle_s"):
        AnticipationSettings.from_mapping({"reposition_min_idle_s": -5})


def test_a_reach_for_the_rejected_origins_limits_the_rebalancing_moves(tiny, tmp_path):
    """``rebalance_max_s`` (docs/fidelity.md §19.6): with the joint assignment a rejected
    origin farther than the reach from an idle vehicle is not its target; 0 keeps any
    distance."""
    args = [*BASE, "anticipation.joint_rebalance=true", "anticipation.rebalance_worth=5"]
    far = run_scenario(tiny(*args), tmp_path / "far", progress=False)
    near = run_scenario(tiny(*args, "anticipation.rebalance_max_s=60"), tmp_path / "near",
                        progress=False)
    for s in (far, near):
        assert s["requests"] == s["served"] + s["rejected"] + s["open"]
    assert far["reposition_moves_rebalance"] > 0
    assert (near["reposition_moves_rebalance"], near["reposition_vh_h_rebalance"]) != (
        far["reposition_moves_rebalance"], far["reposition_vh_h_rebalance"])
    # the far origins are left out: the moves to origins are shorter on average
    per_move = [s["reposition_vh_h_rebalance"] / max(s["reposition_moves_rebalance"], 1)
                for s in (far, near)]
    assert per_move[1] < per_move[0]
    assert AnticipationSettings.from_mapping({}).rebalance_max_s == 0.0
    with pytest.raises(ConfigError, match="rebalance_max_s"):
        AnticipationSettings.from_mapping({"rebalance_max_s": -1, "joint_rebalance": True})
    with pytest.raises(ConfigError, match="needs joint_rebalance"):
        AnticipationSettings.from_mapping({"rebalance_max_s": 300})


def test_a_minimum_idle_time_on_the_anticipatory_targets_only(tiny, tmp_path):
    """``reposition_min_idle_scope = "anticipatory"`` (docs/fidelity.md §19.7): a minimum idle
    time longer than the run holds back every order by default, but with the scope only the
    anticipatory targets: the fresh vehicles still take the rejected origins."""
    args = [*BASE, "anticipation.joint_rebalance=true", "anticipation.rebalance_worth=5",
            "anticipation.reposition_min_idle_s=2000"]
    held = run_scenario(tiny(*args), tmp_path / "held", progress=False)
    scoped = run_scenario(tiny(*args, "anticipation.reposition_min_idle_scope=anticipatory"),
                          tmp_path / "scoped", progress=False)
    for s in (held, scoped):
        assert s["requests"] == s["served"] + s["rejected"] + s["open"]
    assert held["reposition_moves"] == 0
    assert scoped["reposition_moves_rebalance"] > 0
    assert scoped["reposition_moves_anticipatory"] == 0
    assert AnticipationSettings.from_mapping({}).reposition_min_idle_scope == "all"
    with pytest.raises(ConfigError, match="reposition_min_idle_scope"):
        AnticipationSettings.from_mapping({"reposition_min_idle_scope": "rebalance",
                                           "joint_rebalance": True})
    with pytest.raises(ConfigError, match="needs joint_rebalance"):
        AnticipationSettings.from_mapping({"reposition_min_idle_scope": "anticipatory"})
