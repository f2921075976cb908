"""Rewards and artificial requests (paper §3.2-3.3) on constructed cases and tiny runs."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.stats import chisquare

from sumo_ridepool.anticipation import Anticipation, AnticipationSettings
from sumo_ridepool.anticipation.artificial import ArtificialRequests
from sumo_ridepool.anticipation.nodes import idle_node, last_node
from sumo_ridepool.compose import run_scenario
from sumo_ridepool.costs import CostParams
from sumo_ridepool.dispatch import DispatchContext
from sumo_ridepool.dispatch.rtv import RTVDispatcher
from sumo_ridepool.model import Request, Snapshot, Stop, StopKind, VehicleState
from sumo_ridepool.network import from_arrays
from sumo_ridepool.simulation import TIMING_KEYS

P, D = StopKind.PICKUP, StopKind.DROPOFF


def line(n=8, t=30.0):
    """Two-way line of n nodes; edge 2k: k -> k+1, edge 2k+1: k+1 -> k."""
    ids, ef, et = [], [], []
    for k in range(n - 1):
        ids += [f"f{k}", f"b{k}"]
        ef += [k, k + 1]
        et += [k + 1, k]
    xy = np.array([(k, 0) for k in range(n)], float)
    return from_arrays([str(k) for k in range(n)], xy, ids, ef, et, [t] * len(ids))


def fwd(k):
    """Edge ending at node k+1 going right."""
    return 2 * k


def req(net, i, t, o, d, pax=1):
    direct = net.loc_time(o, d)
    return Request(i, t, o, d, pax, direct, t + 300, t + direct + 600, 3.09)


def test_ln_and_in_on_the_paper_example():
    """Fig:LNVSIN: capacity 3, 1 on board; A +2, B -1, C -2 -> LN = C, IN = B."""
    net = line()
    A, B, C = fwd(1), fwd(3), fwd(5)  # nodes 2, 4, 6
    reqs = {0: req(net, 0, 0, fwd(0), C), 1: req(net, 1, 0, A, B), 2: req(net, 2, 0, A, C)}
    reqs[1] = Request(1, 0, A, B, 1, net.loc_time(A, B), 1e9, 1e9, 3.09)
    # on board: request 0 (1 pax); at A pick up 1 and 2 (+2), at B drop 1 (-1),
    # at C drop 0 and 2 (-2)
    veh = VehicleState(0, 3, fwd(0), 0.0, True, 1, onboard=(0,), load=1)
    stops = [Stop(1, P, A), Stop(2, P, A), Stop(1, D, B), Stop(0, D, C), Stop(2, D, C)]
    assert last_node(net, veh, stops) == 6
    assert idle_node(net, veh, stops, reqs) == 4
    # never full: the idle node is the first stop
    empty = VehicleState(0, 3, fwd(0), 0.0, True, 1)
    assert idle_node(net, empty, [Stop(1, P, A), Stop(1, D, B)], reqs) == 2
    assert last_node(net, empty, []) == 1 == idle_node(net, empty, [], reqs)


def _ctx(net, **params):
    return DispatchContext(net, CostParams(), 300.0, 600.0, seed=1, params=params)


def _anticipation(net, ctx, hot_nodes, **kw):
    s = AnticipationSettings(technique="rewards", rate="gen_b", **kw)
    a = Anticipation(s, {}, ctx)
    # one epoch whose new requests all start at the hot nodes: Gen_B = counts there
    into = {u: (fwd(u - 1) if u > 0 else 1) for u in set(hot_nodes)}  # an edge ending at u
    away = {u: (1 if u > 1 else fwd(3)) for u in set(hot_nodes)}
    reqs = {100 + k: req(net, 100 + k, 0, into[u], away[u]) for k, u in enumerate(hot_nodes)}
    a.begin_epoch(Snapshot(60.0, [], reqs, new=list(reqs)))
    return a


def test_reward_changes_route_order():
    """Two requests share one vehicle; a reward at node 0 makes it finish there."""
    net = line()
    ctx = _ctx(net)
    veh = VehicleState(0, 3, fwd(2), 0.0, True, 3)  # at node 3
    r1 = req(net, 1, 50, fwd(2), 2 * 6 + 1)   # node 3 -> b6 (ends at node 6)
    r2 = req(net, 2, 50, fwd(2), 2 * 0 + 1)   # node 3 -> b0 (ends at node 0)
    snap = Snapshot(60.0, [veh], {1: r1, 2: r2}, new=[1, 2])
    base = RTVDispatcher(ctx).dispatch(snap)
    last_base = base.routes[0][-1]
    hot = 6 if net.edge_to[last_base.edge] == 0 else 0
    antic = _anticipation(net, ctx, [hot] * 20, theta=5.0, node="ln")
    res = RTVDispatcher(_ctx(net), hooks=antic).dispatch(snap)
    assert {s.request for s in res.routes[0]} == {1, 2} == {s.request for s in base.routes[0]}
    assert net.edge_to[res.routes[0][-1].edge] == hot != net.edge_to[last_base.edge]


def test_reward_changes_vehicle_chosen():
    """c_A = c - Θ·R(LN): a busy vehicle whose route ends in the hot spot (node 0) takes the
    request, although an idle vehicle next to it is cheaper (its route would end at node 4)."""
    net = line()
    onboard = req(net, 0, 0, 2 * 5 + 1, 1)  # on board of A, to node 0 (edge b0)
    busy = VehicleState(0, 3, 2 * 5 + 1, 0.0, True, 5, onboard=(0,),
                        stops=(Stop(0, D, 1),), load=1)  # A at node 5, heading to node 0
    idle = VehicleState(1, 3, fwd(1), 0.0, True, 2)      # B at node 2
    r = req(net, 1, 50, fwd(2), fwd(3))  # node 3 -> node 4
    snap = Snapshot(60.0, [busy, idle], {0: onboard, 1: r}, new=[1], pickup_time={0: 10.0})
    base = RTVDispatcher(_ctx(net, rebalance=False)).dispatch(snap)
    assert 1 in {s.request for s in base.routes.get(1, ())}
    antic = _anticipation(net, _ctx(net), [0] * 10, theta=2.0, node="ln")
    res = RTVDispatcher(_ctx(net, rebalance=False), hooks=antic).dispatch(snap)
    route = res.routes[0]
    assert {s.request for s in route} == {0, 1} and 1 not in res.routes
    assert net.edge_to[route[-1].edge] == 0


def test_origins_follow_the_rate_and_destinations_the_mean():
    net = line(n=12)
    rng = np.random.default_rng(3)
    art = ArtificialRequests(net, rng, m=50, phi=60, gamma=0.02, p_ko=3.09, omega_w=300,
                             omega_d=600, tolerance=0.1)
    rates = np.zeros(net.n_nodes)
    rates[[2, 5, 9]] = [1.0, 3.0, 6.0]
    art.observe(np.array([150.0, 90.0, 120.0]))  # target mean direct time 120 s
    nodes, direct = [], []
    for _ in range(40):
        out = art.draw(600.0, rates)
        assert [r.t_request for r in out] == [600.0 + 60 * k for k in range(1, 51)]
        assert all(r.artificial and r.penalty == pytest.approx(0.02 * 3.09) for r in out)
        nodes += [int(net.edge_to[r.origin]) for r in out]
        direct += [r.direct_s for r in out]
    counts = np.bincount(nodes, minlength=net.n_nodes)[[2, 5, 9]]
    assert counts.sum() == 2000  # no origin outside the rate's support
    assert chisquare(counts, 2000 * np.array([0.1, 0.3, 0.6])).pvalue > 0.01
    assert abs(np.mean(direct) - 120.0) <= 0.1 * 120.0  # stated tolerance: 10 %
    assert art.draw(600.0, np.zeros(net.n_nodes)) == []  # a zero rate draws nothing


def test_settings_errors():
    with pytest.raises(ValueError, match=r"anticipation\.theta"):
        AnticipationSettings.from_mapping({"theta": -1})
    with pytest.raises(ValueError, match="generation rate"):
        AnticipationSettings.from_mapping({"technique": "artificial", "rate": "rej_b"})
    with pytest.raises(ValueError, match="unknown key"):
        AnticipationSettings.from_mapping({"thetaa": 1})


RTV_FAST = ["dispatcher.name=rtv", "scenario.mover=python", "build.n_requests=40",
            "scenario.horizon_s=600", "build.window_s=600", "scenario.drain_s=600"]


def _kpis(s):
    return {
        k: v for k, v in s.items() if k not in TIMING_KEYS and k not in {"settings", "anticipation"}
    }


def test_make_anticipation_validates_plain_tables():
    """mutmut (issue 23): plain ``[anticipation]``/``[rates]`` tables (the API's and the
    tests' way) are validated and typed, as the scenario loader does."""
    from sumo_ridepool.anticipation.plugin import make_anticipation
    from sumo_ridepool.rates.basic import BasicRate

    net = line()
    ctx = DispatchContext(net, CostParams(), 300.0, 600.0, seed=1, params={})
    a = make_anticipation({"technique": "rewards", "rate": "gen_b", "theta": 2.0}, {}, ctx, None)
    assert isinstance(a, Anticipation) and a.s.theta == 2.0 and isinstance(a.rate, BasicRate)
    with pytest.raises(ValueError, match=r"unknown \[rates\] key\(s\) rates\.nope"):
        make_anticipation({"technique": "rewards", "rate": "gen_b"}, {"nope": 1}, ctx, None)


def test_theta_zero_is_bit_identical_to_off(tiny, tmp_path):
    off = run_scenario(tiny(*RTV_FAST), tmp_path / "off", progress=False)
    zero = run_scenario(tiny(*RTV_FAST, "anticipation.technique=rewards", "anticipation.theta=0.0"),
                        tmp_path / "zero", progress=False)
    assert _kpis(off) == _kpis(zero)
    a = pd.read_parquet(tmp_path / "off" / "requests.parquet")
    b = pd.read_parquet(tmp_path / "zero" / "requests.parquet")
    pd.testing.assert_frame_equal(a, b)
    on = run_scenario(tiny(*RTV_FAST, "anticipation.technique=rewards", "anticipation.theta=6.0"),
                      tmp_path / "on", progress=False)
    assert on["requests"] == off["requests"]
    assert (tmp_path / "on" / "rates.parquet").is_file()
    c = pd.read_parquet(tmp_path / "on" / "requests.parquet")
    assert not a[["t_pickup", "vehicle"]].equals(c[["t_pickup", "vehicle"]])


@pytest.mark.parametrize("technique", ["artificial", "both"])
def test_artificial_requests_never_reach_outputs(tiny, tmp_path, technique):
    s = run_scenario(tiny(*RTV_FAST, f"anticipation.technique={technique}", "anticipation.m=10",
                          "anticipation.gamma=0.05", "anticipation.theta=2.0"),
                     tmp_path / "a", progress=False)
    req = pd.read_parquet(tmp_path / "a" / "requests.parquet")
    assert len(req) == s["requests"] == 40 - s["refused_rows"]
    assert req["request"].max() < 40
    ep = pd.read_parquet(tmp_path / "a" / "epochs.parquet")
    assert ep["d_n_artificial"].astype(float).sum() > 0
    assert ep["d_n_artificial_assigned"].astype(float).sum() > 0  # they took part
    # the simulation validates every plan: an artificial stop would raise DispatchError
    assert s["requests"] == s["served"] + s["rejected"] + s["open"]


def test_rates_table_is_shared_between_rates():
    from sumo_ridepool.anticipation.plugin import rate_parameters

    table = {"t_max": 120.0, "psi": 2.0, "eta": 50}
    assert rate_parameters("gen_b", table) == {}
    assert rate_parameters("rej_pf", table) == {"t_max": 120.0, "eta": 50}
    assert rate_parameters("gen_s", table) == {"psi": 2.0}
    with pytest.raises(ValueError, match=r"rates\.tmax"):
        rate_parameters("gen_b", {"tmax": 1})


def test_artificial_penalty_follows_the_ilp_penalty():
    """Γ multiplies the ILP's penalty (costs.ilp_p_ko when set), not the a-posteriori p_KO."""
    net = line(n=12)
    for costs, expected in ((CostParams(), 0.02 * 3.09),
                            (CostParams(ilp_p_ko=30.0), 0.02 * 30.0)):
        ctx = DispatchContext(net, costs, 300.0, 600.0, seed=1, params={})
        a = Anticipation(AnticipationSettings(technique="artificial", rate="gen_b", gamma=0.02),
                         {}, ctx)
        rates = np.ones(net.n_nodes)
        a.artificial.observe(np.array([120.0]))
        out = a.artificial.draw(600.0, rates)
        assert out and all(r.penalty == pytest.approx(expected) for r in out)
