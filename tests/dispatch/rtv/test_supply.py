"""Supply-aware repositioning (issue 24): deficits, committed moves, the move budget and the
one assignment of the idle vehicles, on tiny grids against independent computations."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from rtv_helpers import context, grid, vehicle
from scipy.stats import poisson

from sumo_ridepool.anticipation.reposition import Repositioner
from sumo_ridepool.anticipation.settings import AnticipationSettings
from sumo_ridepool.anticipation.supply import (
    Columns,
    DeficitModel,
    MoveBook,
    Regions,
    assign_idle,
    plan_end,
)
from sumo_ridepool.dispatch.rtv.epoch import build_epoch
from sumo_ridepool.dispatch.rtv.rebalance import node_edges, travel_times
from sumo_ridepool.errors import ConfigError
from sumo_ridepool.model import DispatchResult, Snapshot, Stop, StopKind


def _edge_into(net, node):
    return int(np.flatnonzero(net.edge_to == node)[0])


def test_regions_cover_every_node_within_t_max():
    net = grid(5, seed=3)
    reg = Regions.cover(net.times, 90.0)
    centre_of = reg.centers[reg.node_region]
    assert (net.times[centre_of, np.arange(net.n_nodes)] <= 90.0).all()
    assert 1 < reg.n < net.n_nodes
    assert (reg.node_region[reg.centers] == np.arange(reg.n)).all()


def test_the_rate_is_an_exponential_average_per_region():
    net = grid(3)
    reg = Regions(np.array([0, 8]), (np.arange(9) >= 4).astype(np.int64))
    d = DeficitModel(reg, horizon_s=600.0, ema_epochs=4)
    d.observe(60.0, np.array([1, 2, 0, 0, 0, 0, 0, 0, 3], float))  # 3 / 60 s and 3 / 60 s
    assert d.rate_s == pytest.approx([3 / 60, 3 / 60])
    d.observe(120.0, np.array([0, 0, 0, 0, 6, 0, 0, 0, 0], float))
    assert d.rate_s == pytest.approx([3 / 60 * 0.75, 3 / 60 + (6 / 60 - 3 / 60) / 4])
    d.observe(120.0, np.ones(9))  # no time elapsed: ignored
    before = d.rate_s.copy()
    d.observe(121.0, np.ones(9))  # one second: 4 and 5 requests a second (issue 23)
    assert d.rate_s == pytest.approx(before + (np.array([4.0, 5.0]) - before) / 4)
    assert d.mean_demand == pytest.approx(d.rate_s * 600.0)
    assert net.n_nodes == 9


def test_supply_counts_idle_moving_and_busy_vehicles_where_they_will_be():
    net = grid(3, seed=1)
    reg = Regions(np.arange(9), np.arange(9))  # one region per node
    d = DeficitModel(reg, horizon_s=600.0)
    e_a, e_b, e_c = _edge_into(net, 0), _edge_into(net, 4), _edge_into(net, 8)
    idle = vehicle(0, e_a, net=net)
    moving = vehicle(1, e_a, net=net)
    stop = Stop(7, StopKind.DROPOFF, e_c)
    busy = vehicle(2, e_b, net=net, offset=5.0, onboard=(7,), stops=(stop,), load=1)
    far = vehicle(3, e_b, net=net, offset=590.0, onboard=(8,),
                  stops=(Stop(8, StopKind.DROPOFF, e_c),), load=1)
    s = d.supply(net, [idle, moving, busy, far], plans={}, at={1: 4})
    t_end = 5.0 + float(net.times[4, net.edge_from[e_c]]) + float(net.edge_time[e_c])
    assert plan_end(net, busy, busy.stops) == (8, pytest.approx(t_end))
    expected = np.zeros(9)
    expected[0] += 1  # idle where it is
    expected[4] += 1  # moving: at its target node
    expected[8] += 1 - t_end / 600.0  # busy: where its plan ends, for the horizon left
    assert s == pytest.approx(expected)  # the far one ends after the horizon: nothing
    # a plan given by the assignment replaces the snapshot's
    s2 = d.supply(net, [busy], plans={2: ()}, at={})
    assert s2[4] == 1.0 and s2.sum() == 1.0


@pytest.mark.parametrize("kappa", [1, 2, 3])
def test_marginal_worth_is_the_poisson_tail(kappa):
    reg = Regions(np.array([0, 1]), np.array([0, 1]))
    d = DeficitModel(reg, horizon_s=100.0, per_vehicle=kappa)
    d.rate_s = np.array([0.04, 0.0])  # mean 4 requests, and none
    for s in (1, 2, 3.5, 6):
        want = sum(1 - poisson.cdf(np.ceil(kappa * (s - 1) + j) - 1, 4.0)
                   for j in range(1, kappa + 1))
        assert d.marginal(np.array([0]), np.array([s]))[0] == pytest.approx(want)
    m = d.marginal(np.zeros(8, dtype=int), np.arange(1, 9, dtype=float))
    assert (np.diff(m) <= 1e-12).all() and m[0] <= kappa  # diminishing, at most κ each
    assert d.marginal(np.array([1]), np.array([1.0]))[0] == 0.0  # no demand: worth nothing
    # the slots are the marginals of the vehicles one could add, above the cut
    regions, worth = d.slots(np.array([1.0, 0.0]), max_slots=10, min_worth=0.05)
    assert (regions == 0).all()
    assert worth == pytest.approx(d.marginal(regions, 1.0 + np.arange(1, len(worth) + 1)))
    assert worth.min() >= 0.05


def test_assign_idle_is_optimal_and_respects_base_groups_and_budget():
    rng = np.random.default_rng(5)
    for _ in range(30):
        nv, nc = int(rng.integers(1, 4)), int(rng.integers(1, 5))
        t = rng.uniform(0, 500, (nv, nc))
        t[rng.random((nv, nc)) < 0.15] = np.inf
        cols = Columns(np.arange(nc) + 100, rng.uniform(0, 1, nc), rng.choice([300.0, np.inf], nc),
                       rng.integers(0, 2, nc), rng.integers(0, 3, nc))
        base = rng.uniform(0, 0.5, nv)
        own = rng.integers(-1, 3, (nv, 1))
        movable = rng.random(nv) < 0.8
        o_s = 1e-3
        pick = assign_idle(t, cols, base=base, own=own, movable=movable, o_s=o_s)
        gain = cols.value[None, :] - o_s * t

        def allowed(i, j, t=t, cols=cols, movable=movable, own=own, gain=gain, base=base):
            return (np.isfinite(t[i, j]) and t[i, j] <= cols.max_s[j] and movable[i]
                    and cols.group[j] != own[i, 0] and gain[i, j] > base[i] + 1e-12)

        def total(choice, gain=gain, base=base):
            return sum(base[i] if j < 0 else gain[i, j] for i, j in enumerate(choice))

        best = max(total(c) for c in itertools.product(range(-1, nc), repeat=nv)
                   if all(j < 0 or allowed(i, j) for i, j in enumerate(c))
                   and len({j for j in c if j >= 0}) == sum(1 for j in c if j >= 0))
        assert all(j < 0 or allowed(i, j) for i, j in enumerate(pick.tolist()))
        assert len({j for j in pick.tolist() if j >= 0}) == int((pick >= 0).sum())
        assert total(pick.tolist()) == pytest.approx(best)


def test_assign_idle_moves_a_vehicle_whose_stay_is_worth_far_less_than_nothing():
    """mutmut (issue 23): the big-M of the assignment must exceed every staying value; with
    ``|gain| - |base|`` a base of -100 made the forbidden cells the cheapest and nobody moved."""
    t = np.array([[1.0, np.inf], [np.inf, 1.0]])
    cols = Columns(np.array([100, 101]), np.array([2.0, -49.0]), np.full(2, np.inf),
                   np.zeros(2, dtype=np.int64), np.array([10, 11]))
    pick = assign_idle(t, cols, base=np.array([0.0, -100.0]), own=np.full((2, 1), -1),
                       movable=np.ones(2, dtype=bool), o_s=1.0)
    assert pick.tolist() == [0, 1]  # gains 1 > 0 and -50 > -100


def test_a_deficit_slot_is_worth_theta_times_the_requests_it_can_expect():
    """mutmut (issue 23): a vehicle moves to the short region iff Θ·w − o_s·t > 0, with w =
    P(N ≥ 1) the first slot's expected requests (Θ / w moved it below the threshold)."""
    net = grid(4, seed=2, lo=20.0, hi=30.0)
    ctx = context(net)
    e0 = _edge_into(net, 0)
    vehicles = [vehicle(0, e0, net=net)]
    got = []
    for share in (0.9, 1.1):
        rep = Repositioner(_settings(value="deficit", deficit_zone_s=60.0), ctx)
        regions = rep.deficit.regions
        hot = int(regions.node_region[int(np.argmax(net.times[0]))])
        counts = np.zeros(net.n_nodes)
        counts[regions.centers[hot]] = 0.1  # 0.1 request a minute: 1 expected in 600 s
        rep.begin(Snapshot(60.0, vehicles, {}, []), counts)
        ep = _epoch(net, vehicles, 60.0)
        centre_edge = int(node_edges(ep)[regions.centers[hot]])
        t = float(travel_times(ep, np.array([0]), np.array([centre_edge]))[0, 0])
        w = 1.0 - poisson.pmf(0, 1.0)
        theta = share * ctx.costs.o_s * t / w
        moves, _ = rep.solve(ep, [0], [], DispatchResult(), theta=theta, rate_values=counts)
        got.append(moves)
        assert rep.stats["s_moving"] == 0  # no move under way: no target
    assert got == [{}, {0: centre_edge}]


def test_move_book_forgets_finished_moves_and_counts_orders_per_hour():
    net = grid(3)
    book = MoveBook()
    book.record({}, {0: 5, 1: 6, 2: 7}, {0: "anticipatory"})
    assert book.kinds == {0: "anticipatory", 1: "rebalance", 2: "rebalance"}
    book.record({1: (Stop(3, StopKind.PICKUP, 2),)}, {}, {})  # vehicle 1 got a trip
    snap = Snapshot(60.0, [vehicle(0, 5, net=net), vehicle(2, 4, net=net)], {}, [])
    book.refresh(snap)  # vehicle 0 reached its target edge
    assert book.targets == {2: 7}
    for t in (0.0, 1000.0, 3000.0):
        book.order(2, t)
    assert book.orders_in_hour(2, 3500.0) == 3
    assert book.orders_in_hour(2, 3700.0) == 2  # the order at t = 0 left the window
    assert book.orders_in_hour(9, 3700.0) == 0


def _settings(**kw):
    base = {"technique": "rewards", "rate": "gen_b", "theta": 1.0, "idle_reposition": True,
            "route_rewards": False}
    return AnticipationSettings.from_mapping({**base, **kw})


def _epoch(net, vehicles, now=600.0):
    snap = Snapshot(now, vehicles, {}, [])
    return build_epoch(snap, net, context(net).costs)


def test_deficit_sends_an_idle_vehicle_to_the_short_region_only_while_it_is_short():
    net = grid(4, seed=2, lo=20.0, hi=30.0)
    ctx = context(net)
    rep = Repositioner(_settings(value="deficit", deficit_zone_s=60.0), ctx)
    regions = rep.deficit.regions
    far = int(np.argmax(net.times[0]))  # the node farthest from node 0
    hot = int(regions.node_region[far])
    counts = np.zeros(net.n_nodes)
    counts[regions.centers[hot]] = 1.0  # 1 request in the last minute: 10 expected in 600 s
    e0 = _edge_into(net, 0)
    vehicles = [vehicle(0, e0, net=net)]
    snap = Snapshot(60.0, vehicles, {}, [])
    rep.begin(snap, counts)
    ep = _epoch(net, vehicles, 60.0)
    moves, kinds = rep.solve(ep, [0], [], DispatchResult(), theta=1.0, rate_values=counts)
    centre_edge = node_edges(ep)[regions.centers[hot]]
    assert regions.node_region[0] != hot
    assert moves == {0: int(centre_edge)} and kinds == {0: "anticipatory"}
    # the same demand with that region already served by enough vehicles: nobody moves
    e_hot = _edge_into(net, int(regions.centers[hot]))
    crowd = [vehicle(0, e0, net=net), *[vehicle(i, e_hot, net=net) for i in range(1, 30)]]
    rep2 = Repositioner(_settings(value="deficit", deficit_zone_s=60.0), ctx)
    rep2.begin(Snapshot(60.0, crowd, {}, []), counts)
    ep2 = _epoch(net, crowd, 60.0)
    moves2, _ = rep2.solve(ep2, [0], [], DispatchResult(), theta=1.0, rate_values=counts)
    assert moves2 == {}
    assert rep2.stats["s_supply"] == pytest.approx(30.0)
    assert rep2.stats["s_demand"] == pytest.approx(10.0)


def test_commit_keeps_the_target_unless_the_new_one_gains_more_than_the_hysteresis():
    net = grid(4, seed=4)
    ctx = context(net)
    values = np.zeros(net.n_nodes)
    a, b = 5, 10
    values[a], values[b] = 0.8, 1.0
    e_start = _edge_into(net, 0)
    vehicles = [vehicle(0, e_start, net=net)]
    ep = _epoch(net, vehicles)
    edges = node_edges(ep)
    t_a = float(travel_times(ep, np.array([0]), np.array([edges[a]]))[0, 0])
    t_b = float(travel_times(ep, np.array([0]), np.array([edges[b]]))[0, 0])
    # gain of switching from a (the move under way) to b
    switch = (values[b] - ctx.costs.o_s * t_b) - (values[a] - ctx.costs.o_s * t_a)
    assert switch > 0
    for hyst, expect in ((0.0, {0: int(edges[b])}), (switch + 0.01, {})):
        rep = Repositioner(_settings(commit_moves=True, hysteresis_usd=hyst,
                                     reposition_max_s=1e5), ctx)
        rep.book.targets[0] = int(edges[a])
        moves, _ = rep.solve(ep, [0], [], DispatchResult(), theta=1.0, rate_values=values)
        assert moves == expect
        assert rep.stats["s_kept"] == (0 if expect else 1)
        assert rep.stats["s_moving"] == 1
    # without commit_moves, the vehicle is valued where it is and takes the best target
    rep = Repositioner(_settings(move_budget_per_h=10, reposition_max_s=1e5), ctx)
    rep.book.targets[0] = int(edges[a])
    moves, _ = rep.solve(ep, [0], [], DispatchResult(), theta=1.0, rate_values=values)
    assert moves == {0: int(edges[b])}


def test_the_move_budget_stops_a_vehicle_after_its_orders_of_the_hour():
    net = grid(4, seed=4)
    ctx = context(net)
    values = np.zeros(net.n_nodes)
    values[10] = 1.0
    rep = Repositioner(_settings(move_budget_per_h=2, reposition_max_s=1e5), ctx)
    e_start = _edge_into(net, 0)
    got = []
    for k, now in enumerate((600.0, 660.0, 720.0, 4300.0)):
        vehicles = [vehicle(0, e_start, net=net)]
        ep = _epoch(net, vehicles, now)
        rep.book.targets.clear()  # back at the start each time: a new move is worth it
        moves, _ = rep.solve(ep, [0], [], DispatchResult(), theta=1.0, rate_values=values)
        got.append(bool(moves))
        assert rep.stats["s_budget_blocked"] == (1 if k == 2 else 0)
    assert got == [True, True, False, True]  # two per hour; the hour after, one again


def test_joint_assignment_over_rejected_origins_and_anticipatory_targets():
    net = grid(4, seed=6)
    ctx = context(net)
    values = np.zeros(net.n_nodes)
    values[15] = 0.9
    vehicles = [vehicle(0, _edge_into(net, 0), net=net), vehicle(1, _edge_into(net, 14), net=net)]
    ep = _epoch(net, vehicles)
    edges = node_edges(ep)
    origin = int(edges[1])  # a rejected origin next to vehicle 0
    rep = Repositioner(_settings(joint_rebalance=True, rebalance_worth=1.0,
                                 reposition_max_s=1e5), ctx)
    moves, kinds = rep.solve(ep, [0, 1], [origin, origin], DispatchResult(), theta=1.0,
                             rate_values=values)
    # one assignment: vehicle 0 to the nearby rejected origin, vehicle 1 to the valued node
    assert moves == {0: origin, 1: int(edges[15])}
    assert kinds == {0: "rebalance", 1: "anticipatory"}
    assert rep.stats["s_moves_rebalance"] == 1 and rep.stats["s_moves_anticipatory"] == 1
    # the same in $: with a rejected origin worth nothing, no vehicle goes there
    rep0 = Repositioner(_settings(joint_rebalance=True, rebalance_worth=0.0,
                                  reposition_max_s=1e5), ctx)
    moves0, kinds0 = rep0.solve(ep, [0, 1], [origin], DispatchResult(), theta=1.0,
                                rate_values=values)
    assert set(kinds0.values()) == {"anticipatory"} and len(moves0) == 1


def test_new_settings_are_checked():
    with pytest.raises(ConfigError, match="coverage"):
        _settings(idle_objective="coverage", value="deficit")
    for bad in ({"value": "shortage"}, {"hysteresis_usd": -1.0}, {"deficit_per_vehicle": 0},
                {"move_budget_per_h": -2.0}, {"deficit_horizon_s": 0.0}):
        with pytest.raises(ConfigError):
            _settings(**bad)
    assert not _settings().assigns_idle
    assert _settings(commit_moves=True).assigns_idle
