"""Reward forms (absolute / relative / smoothed), adaptive Θ/Γ and the counterfactual
diagnostics on hand-made cases and tiny runs."""

from __future__ import annotations

import dataclasses

import pandas as pd
import pytest
from test_anticipation import RTV_FAST, _kpis, fwd, line, req

from sumo_ridepool.anticipation import Anticipation, AnticipationSettings
from sumo_ridepool.anticipation.adaptive import RejectionController
from sumo_ridepool.anticipation.plugin import reach_matrix
from sumo_ridepool.compose import run_scenario
from sumo_ridepool.costs import CostParams
from sumo_ridepool.dispatch import DispatchContext
from sumo_ridepool.dispatch.rtv import RTVDispatcher
from sumo_ridepool.model import Snapshot, Stop, StopKind, VehicleState

D = StopKind.DROPOFF


def _ctx(net):
    return DispatchContext(net, CostParams(), 300.0, 600.0, seed=1,
                           params={"rebalance": False})


def _plugin(net, ctx, hot_nodes, **kw):
    s = AnticipationSettings(technique="rewards", rate="gen_b", **kw)
    a = Anticipation(s, {}, ctx)
    into = {u: (fwd(u - 1) if u > 0 else 1) for u in set(hot_nodes)}
    away = {u: (1 if u > 1 else fwd(3)) for u in set(hot_nodes)}
    reqs = {100 + k: req(net, 100 + k, 0, into[u], away[u]) for k, u in enumerate(hot_nodes)}
    a.begin_epoch(Snapshot(60.0, [], reqs, new=list(reqs)))
    return a


def _busy_vs_idle(net):
    """A busy vehicle already heading to node 0 and an idle one; a request 3 -> 4."""
    onboard = req(net, 0, 0, 2 * 5 + 1, 1)
    busy = VehicleState(0, 3, 2 * 5 + 1, 0.0, True, 5, onboard=(0,), stops=(Stop(0, D, 1),), load=1)
    idle = VehicleState(1, 3, fwd(1), 0.0, True, 2)
    r = req(net, 1, 50, fwd(2), fwd(3))
    return Snapshot(60.0, [busy, idle], {0: onboard, 1: r}, new=[1], pickup_time={0: 10.0})


def _server(res, r=1):
    return next((v for v, plan in res.routes.items() if any(s.request == r for s in plan)), -1)


def test_settings_of_the_variants():
    s = AnticipationSettings.from_mapping({"reward_form": "relative", "adaptive": True,
                                           "counterfactual": True, "smooth_t": 120})
    assert s.reward_form == "relative" and s.adaptive and s.counterfactual and s.smooth_t == 120.0
    for bad, key in (({"reward_form": "soft"}, "reward_form"), ({"adaptive": 1}, "adaptive"),
                     ({"adapt_max": 0.5}, "adapt_max"), ({"smooth_t": -1.0}, "smooth_t"),
                     ({"counterfactual": "yes"}, "counterfactual")):
        with pytest.raises(ValueError, match=f"anticipation.{key}"):
            AnticipationSettings.from_mapping(bad)


def test_relative_reward_does_not_subsidise_what_the_vehicle_does_anyway():
    """Absolute: the busy vehicle (ending at the hot node 0 anyway) is paid Θ·R(0) for taking
    the request and takes it. Relative: its end node does not change, so no reward: the
    cheaper idle vehicle serves it, as without anticipation."""
    net = line()
    snap = _busy_vs_idle(net)
    plain = RTVDispatcher(_ctx(net)).dispatch(snap)
    assert _server(plain) == 1
    ctx = _ctx(net)
    absolute = RTVDispatcher(ctx, hooks=_plugin(net, ctx, [0] * 10, theta=2.0)).dispatch(snap)
    assert _server(absolute) == 0
    ctx = _ctx(net)
    rel = RTVDispatcher(ctx, hooks=_plugin(net, ctx, [0] * 10, theta=2.0,
                                           reward_form="relative")).dispatch(snap)
    assert _server(rel) == 1 and rel.routes == plain.routes


def test_relative_reward_still_steers_the_route_order():
    """One idle vehicle at node 3, two requests ending at nodes 6 and 0: a reward at the end
    node the plain route does not use flips the order, in the relative form too."""
    net = line()
    veh = VehicleState(0, 3, fwd(2), 0.0, True, 3)
    r1, r2 = req(net, 1, 50, fwd(2), 2 * 6 + 1), req(net, 2, 50, fwd(2), 2 * 0 + 1)
    snap = Snapshot(60.0, [veh], {1: r1, 2: r2}, new=[1, 2])
    base_end = net.edge_to[RTVDispatcher(_ctx(net)).dispatch(snap).routes[0][-1].edge]
    hot = 6 if base_end == 0 else 0
    ctx = _ctx(net)
    res = RTVDispatcher(ctx, hooks=_plugin(net, ctx, [hot] * 20, theta=5.0,
                                           reward_form="relative")).dispatch(snap)
    assert net.edge_to[res.routes[0][-1].edge] == hot != base_end


def test_smoothed_reward_sums_the_rate_within_reach():
    net = line(n=8, t=30.0)
    reach = reach_matrix(net, 60.0)
    assert sorted(reach[3].indices.tolist()) == [1, 2, 3, 4, 5]
    ctx = _ctx(net)
    a = _plugin(net, ctx, [0] * 4 + [2] * 3, theta=1.0, reward_form="smoothed", smooth_t=60.0)
    absolute = _plugin(net, _ctx(net), [0] * 4 + [2] * 3, theta=1.0)
    r = -absolute.node_adjustment(None).values
    assert r[0] == 4 and r[2] == 3 and r[1] == 0
    s = -a.node_adjustment(None).values
    assert s.tolist() == [7, 7, 7, 3, 3, 0, 0, 0]  # node 1 reaches 0 and 2 within 60 s


def test_rejection_controller_moves_theta_to_busy_periods():
    c = RejectionController(window_epochs=2, max_factor=3.0)
    assert c.factor == 1.0
    c.observe(10, 0)
    assert c.factor == 1.0  # nothing rejected yet
    c.observe(10, 2)  # recent 2/20, mean 2/20
    assert c.factor == pytest.approx(1.0)
    c.observe(10, 6)  # recent 8/20 = 0.4, mean 8/30
    assert c.factor == pytest.approx(0.4 / (8 / 30))
    c.observe(10, 0)
    c.observe(10, 0)  # quiet: recent 0 -> no reward
    assert c.factor == 0.0
    c.observe(1, 1)
    c.observe(1, 1)  # recent 100 % vs mean 10/52: clipped
    assert c.factor == 3.0
    with pytest.raises(ValueError):
        RejectionController(window_epochs=0)


def test_counterfactual_names_the_decision_the_reward_changed():
    net = line()
    snap = _busy_vs_idle(net)
    ctx = _ctx(net)
    a = _plugin(net, ctx, [0] * 10, theta=2.0, counterfactual=True)
    res = RTVDispatcher(ctx, hooks=a).dispatch(snap)
    a.end_epoch(snap, res)
    st = res.stats
    assert st["cf_vehicle_choices_differ"] == 1  # request 1: vehicle 0 instead of 1
    assert st["cf_plans_differ"] == 2 and st["cf_stop_orders_differ"] == 0
    assert st["cf_rejections_differ"] == 0 and st["cf_rejected"] == 0 and st["cf_changed"] == 1
    assert st["cf_reward_usd"] == pytest.approx(2.0 * 10)  # Θ·Gen_B(0) for the one trip
    cost = st["cf_objective_usd"] + st["cf_reward_usd"]  # the plain cost of the choice
    assert st["cf_reward_ratio"] == pytest.approx(20.0 / cost) and st["cf_reward_ratio"] > 1
    assert st["cf_reward_share"] == pytest.approx(20.0 / (20.0 + cost))
    # the anticipatory choice costs more than the plain one, without the reward
    assert cost >= st["cf_objective_plain_usd"] - 1e-9
    # a reward too small to matter: the counterfactual says nothing changed
    ctx2 = _ctx(net)
    b = _plugin(net, ctx2, [0] * 10, theta=1e-4, counterfactual=True)
    res2 = RTVDispatcher(ctx2, hooks=b).dispatch(snap)
    b.end_epoch(snap, res2)
    assert res2.stats["cf_plans_differ"] == 0 and res2.stats["cf_changed"] == 0
    assert b.summary()["cf_epochs"] == 1 and b.summary()["cf_plans_differ_total"] == 0


def test_counterfactual_rejections_differ_when_only_the_reward_serves():
    """A request nobody serves at plain cost (it is far and its penalty tiny) is served with a
    reward at its destination: the counterfactual counts one rejection that differs."""
    net = line(n=8)
    veh = VehicleState(0, 3, fwd(0), 0.0, True, 1)
    far = req(net, 1, 50, fwd(5), 2 * 0 + 1)
    far = dataclasses.replace(far, penalty=0.05)
    snap = Snapshot(60.0, [veh], {1: far}, new=[1])
    assert RTVDispatcher(_ctx(net)).dispatch(snap).rejected == [1]
    ctx = _ctx(net)
    a = _plugin(net, ctx, [0] * 10, theta=1.0, counterfactual=True)
    res = RTVDispatcher(ctx, hooks=a).dispatch(snap)
    a.end_epoch(snap, res)
    assert res.rejected == [] and res.stats["cf_rejections_differ"] == 1
    assert res.stats["cf_rejected"] == 1
    # the plain choice serves nobody: its objective is the one rejection penalty (issue 23)
    assert res.stats["cf_objective_plain_usd"] == pytest.approx(0.05)


@pytest.mark.parametrize("extra", [["anticipation.reward_form='relative'"],
                                   ["anticipation.reward_form='smoothed'"],
                                   ["anticipation.adaptive=true"]])
def test_theta_zero_is_the_baseline_for_every_form(tiny, tmp_path, extra):
    off = run_scenario(tiny(*RTV_FAST), tmp_path / "off", progress=False)
    zero = run_scenario(tiny(*RTV_FAST, "anticipation.technique=rewards", "anticipation.theta=0.0",
                             *extra), tmp_path / "zero", progress=False)
    assert _kpis(off) == _kpis(zero)
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "off" / "requests.parquet"),
                                  pd.read_parquet(tmp_path / "zero" / "requests.parquet"))


def test_counterfactual_run_decides_the_same_and_records_the_differences(tiny, tmp_path):
    on = ["anticipation.technique=rewards", "anticipation.theta=6.0"]
    plain = run_scenario(tiny(*RTV_FAST, *on), tmp_path / "a", progress=False)
    diag = run_scenario(tiny(*RTV_FAST, *on, "anticipation.counterfactual=true"),
                        tmp_path / "b", progress=False)
    assert _kpis(plain) == {k: v for k, v in _kpis(diag).items() if not k.startswith("cf_")}
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "a" / "requests.parquet"),
                                  pd.read_parquet(tmp_path / "b" / "requests.parquet"))
    ep = pd.read_parquet(tmp_path / "b" / "epochs.parquet")
    assert diag["cf_epochs"] == len(ep)
    assert diag["cf_plans_differ_total"] == ep["d_cf_plans_differ"].sum() > 0
    assert (ep["d_cf_rejected"] >= 0).all() and "d_cf_reward_share" in ep
    # Θ = 0: the counterfactual is the same procedure on the same snapshot: nothing differs
    zero = run_scenario(tiny(*RTV_FAST, "anticipation.technique=rewards", "anticipation.theta=0.0",
                             "anticipation.counterfactual=true"), tmp_path / "c", progress=False)
    assert zero["cf_epochs"] > 0 and zero["cf_changed_total"] == 0
    assert zero["cf_reward_usd_total"] == 0.0


def test_adaptive_theta_follows_the_controller_in_a_run(tiny, tmp_path):
    s = run_scenario(tiny(*RTV_FAST, "anticipation.technique=both", "anticipation.theta=2.0",
                          "anticipation.gamma=0.05", "anticipation.m=5",
                          "anticipation.adaptive=true", "anticipation.adapt_window_epochs=3",
                          "fleet.size=1"),
                     tmp_path / "a", progress=False)
    ep = pd.read_parquet(tmp_path / "a" / "epochs.parquet")
    c = RejectionController(window_epochs=3, max_factor=4.0)
    want = []
    for new, rej in zip(ep["new"], ep["d_n_rejected"], strict=True):
        want.append(c.factor)
        c.observe(int(new), int(rej))
    assert ep["d_a_theta"].tolist() == pytest.approx([2.0 * f for f in want])
    assert ep["d_a_gamma"].tolist() == pytest.approx([0.05 * f for f in want])
    assert s["rejected"] > 0 and ep["d_a_theta"].nunique() > 1


def test_plan_node_is_the_last_or_the_idle_node_of_the_plan():
    """mutmut (issue 23): ``plan_node(..., "idle")`` was never called with a plan whose idle
    node differs from its last node. Capacity 3, 1 on board: +2, -1, -2 -> LN = C, IN = B."""
    from test_anticipation import line

    from sumo_ridepool.anticipation.counterfactual import plan_node

    net = line()
    A, B, C = fwd(1), fwd(3), fwd(5)
    reqs = {0: req(net, 0, 0, fwd(0), B), 1: req(net, 1, 0, A, C, pax=2)}
    plan = (Stop(1, StopKind.PICKUP, A), Stop(0, D, B), Stop(1, D, C))
    v = VehicleState(0, 3, fwd(0), 0.0, True, 1, onboard=(0,), load=1)
    snap = Snapshot(60.0, [v], reqs, new=[1], pickup_time={0: 0.0})
    assert plan_node(net, snap, 0, plan, "last", reqs) == int(net.edge_to[C]) == 6
    assert plan_node(net, snap, 0, plan, "idle", reqs) == int(net.edge_to[B]) == 4


def test_controller_bounds_and_the_supply_model_edge_cases():
    """A one-epoch window is valid (the documented bound is >= 1); ``slots`` with no slot
    allowed is empty; ``node_worth`` before ``begin()`` says what it needs."""
    import numpy as np

    from sumo_ridepool.anticipation.reposition import Repositioner
    from sumo_ridepool.anticipation.supply import DeficitModel, Regions

    c = RejectionController(window_epochs=1, max_factor=1.0)
    c.observe(10, 1)
    assert c.factor == 1.0
    with pytest.raises(ValueError, match=r"window_epochs must be >= 1 and max_factor >= 1"):
        RejectionController(window_epochs=1, max_factor=0.5)
    net = line()
    model = DeficitModel(Regions.cover(net.times, 1e9))
    reg, worth = model.slots(np.zeros(model.regions.n), max_slots=0)
    assert reg.dtype == np.int64 and reg.shape == (0,) and worth.shape == (0,)
    rep = Repositioner(AnticipationSettings(technique="rewards", rate="gen_b",
                                            value="deficit"), _ctx(net))
    with pytest.raises(RuntimeError, match=r"^node_worth needs value = 'deficit' and begin\(\)$"):
        rep.node_worth()


def test_counterfactual_summary_of_known_epochs():
    """Totals over the recorded epochs; the medians over the rewarded epochs only."""
    from sumo_ridepool.anticipation.counterfactual import Counterfactual

    cf = Counterfactual(_ctx(line()))
    keys = ("cf_plans_differ", "cf_stop_orders_differ", "cf_vehicle_choices_differ",
            "cf_rejections_differ", "cf_rejected", "cf_repositions_differ", "cf_changed")
    base = dict.fromkeys(keys, 1)
    cf.rows = [{**base, "cf_reward_usd": 2.0, "cf_reward_share": 0.2, "cf_reward_ratio": 1.0},
               {**base, "cf_reward_usd": 4.0, "cf_reward_share": 0.6, "cf_reward_ratio": 3.0},
               {**base, "cf_reward_usd": 0.0, "cf_reward_share": 0.9, "cf_reward_ratio": 9.0}]
    s = cf.summary()
    assert s["cf_epochs"] == 3 and s["cf_epochs_rewarded"] == 2
    assert all(s[f"{k}_total"] == 3 for k in keys) and s["cf_plans_differ_per_epoch"] == 1.0
    assert s["cf_reward_share_median"] == pytest.approx(0.4)
    assert s["cf_reward_ratio_median"] == pytest.approx(2.0)
    assert s["cf_reward_usd_total"] == 6.0


def test_compare_results_and_the_relative_reward_of_known_plans():
    """mutmut (issue 23): a changed stop order counted down, a request served in both
    results counted as a changed rejection, and ``reward_of`` of a relative adjustment
    (which takes the current plan's node too) never run."""
    import numpy as np
    from test_anticipation import line

    from sumo_ridepool.anticipation.counterfactual import compare_results, reward_of
    from sumo_ridepool.dispatch.rtv.hooks import NodeAdjustment
    from sumo_ridepool.model import DispatchResult

    net = line()
    P = StopKind.PICKUP
    reqs = {1: req(net, 1, 0, fwd(1), fwd(3)), 2: req(net, 2, 0, fwd(2), fwd(4)),
            3: req(net, 3, 0, fwd(0), fwd(5))}
    vs = [VehicleState(0, 3, fwd(0), 0.0, True, 1), VehicleState(1, 3, fwd(5), 0.0, True, 6)]
    snap = Snapshot(60.0, vs, reqs, new=[1, 2, 3])
    p1, d1, p2, d2 = Stop(1, P, fwd(1)), Stop(1, D, fwd(3)), Stop(2, P, fwd(2)), Stop(2, D, fwd(4))
    a = DispatchResult(routes={0: (p1, p2, d1, d2), 1: (Stop(3, P, fwd(0)), Stop(3, D, fwd(5)))})
    b = DispatchResult(routes={0: (p1, d1, p2, d2)}, rejected=[3])
    got = compare_results(snap, a, b)
    assert got == {"cf_plans_differ": 2, "cf_stop_orders_differ": 1,
                   "cf_vehicle_choices_differ": 0, "cf_rejections_differ": 1,
                   "cf_rejected": 1, "cf_repositions_differ": 0}
    # relative: a(LN of the new plan) - a(LN of the current plan); vehicle 0 is at node 1
    values = -np.arange(net.n_nodes, dtype=float)  # a reward of k $ at node k
    only_1 = DispatchResult(routes={0: (p1, d1)})  # LN = node 4
    assert reward_of(net, snap, only_1, NodeAdjustment(values)) == 4.0
    assert reward_of(net, snap, only_1, NodeAdjustment(values, relative=True)) == 4.0 - 1.0
    assert reward_of(net, snap, only_1, None) == 0.0
