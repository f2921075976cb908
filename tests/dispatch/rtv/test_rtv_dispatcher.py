"""RTV + ILP against brute force, reassignment rules, time-out fallback, the hook seam."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest
from rtv_helpers import (
    brute_force_assignment,
    check_contract,
    context,
    grid,
    request,
    result_objective,
    simulate,
)

from sumo_ridepool.dispatch import make_dispatcher
from sumo_ridepool.dispatch.rtv import AssignmentHooks, NodeAdjustment, RTVDispatcher
from sumo_ridepool.dispatch.rtv import ilp as ilp_mod
from sumo_ridepool.dispatch.rtv.epoch import build_epoch
from sumo_ridepool.dispatch.rtv.routing import Router
from sumo_ridepool.dispatch.rtv.rv import rv_edges, shareable
from sumo_ridepool.dispatch.rtv.trips import build_trips
from sumo_ridepool.model import StopKind

EXACT = {"max_vehicles_per_request": 0, "max_trips_per_vehicle": 0, "exhaustive_max_stops": 12,
         "max_candidates_per_vehicle": 0, "ilp_max_nodes": 0,
         "mip_rel_gap": 0.0,
         "rebalance": False}


def _runs(seed, params=None, n_veh=3, n_new=3, n_epochs=4, hooks=None):
    net = grid(4, seed=seed)
    d = RTVDispatcher(context(net, **(params or EXACT)), hooks=hooks)
    return net, list(simulate(net, d, n_veh=n_veh, n_new=n_new, n_epochs=n_epochs, seed=seed))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rtv_ilp_matches_brute_force(seed):
    net, runs = _runs(seed)
    ctx = context(net)
    n_with_plans = 0
    for snap, res in runs:
        if sum(len(set(snap.new) | set(snap.assigned)) for _ in [0]) > 6:
            continue
        best = brute_force_assignment(net, snap, ctx.costs)
        got = result_objective(net, snap, res, ctx.costs)
        assert got == pytest.approx(best, abs=1e-6), (seed, snap.time)
        n_with_plans += bool(snap.assigned)
    assert n_with_plans >= 1


@pytest.mark.parametrize("solver", ["highs", "pulp-highs", "cbc"])
def test_solvers_agree(solver, capfd):
    """Same optimum from every solver, and no solver log on stdout (the CLI prints its JSON
    summary there)."""
    import warnings

    with warnings.catch_warnings():  # cbc: the supported interface (PULP_CBC_CMD is deprecated)
        warnings.simplefilter("error", DeprecationWarning)
        _net, runs = _runs(4, {**EXACT, "solver": solver}, n_veh=4, n_new=4, n_epochs=3)
    _, ref = _runs(4, EXACT, n_veh=4, n_new=4, n_epochs=3)
    for (_, a), (_, b) in zip(runs, ref, strict=True):
        assert a.stats["ilp_objective"] == pytest.approx(b.stats["ilp_objective"], abs=1e-7)
        assert a.stats["ilp_solver"] == solver
    assert capfd.readouterr().out == ""


def test_cbc_missing_is_a_tool_error_saying_what_to_install(monkeypatch):
    import shutil

    from pulp.apis import coin_api

    from sumo_ridepool.errors import ToolError

    monkeypatch.setattr(shutil, "which", lambda name: None)
    monkeypatch.setattr(coin_api, "pulp_cbc_path", None, raising=False)
    with pytest.raises(ToolError, match=r"needs the CBC binary: pip install 'pulp\[cbc\]'"):
        ilp_mod.cbc_binary()


@pytest.mark.parametrize("seed", [0, 3])
def test_contract_fixed_pickup_and_rejection(seed):
    _net, runs = _runs(seed, {"rebalance": True}, n_veh=5, n_new=6, n_epochs=6)
    n_fixed = n_reassignable = 0
    for snap, res in runs:
        check_contract(snap, res)
        n_fixed += res.stats["n_fixed"]
        n_reassignable += res.stats["n_reassignable"]
        for vid, edge in res.reposition.items():
            v = snap.vehicles[vid]
            assert v.idle and not res.routes.get(vid)
            assert edge in {snap.requests[r].origin for r in res.rejected}
    assert n_fixed > 0 and n_reassignable > 0


def test_subset_property_of_trips():
    net, runs = _runs(5, EXACT, n_veh=3, n_new=6, n_epochs=3)
    ctx = context(net)
    for snap, _ in runs:
        ep = build_epoch(snap, net, ctx.costs)
        router = Router(ep, 12)
        level1, _, _ = rv_edges(ep, router, 0)
        levels, _ = build_trips(ep, router, level1, shareable(ep), 3)
        feas = [{(int(lv.veh[k]), lv.trip(k)) for k in range(len(lv))} for lv in levels]
        for j in range(1, len(levels)):
            for v, t in feas[j]:
                for sub in itertools.combinations(t, j):
                    assert (v, sub) in feas[j - 1]
        # completeness: every feasible pair of the brute-force candidate set is found
        if len(levels) > 1:
            all_pairs = [(v, t) for v in range(ep.n_vehicles)
                         for t in itertools.combinations(range(ep.n_pool), 2)]
            routed = router.route(np.array([v for v, _ in all_pairs]),
                                  np.arange(0, 2 * len(all_pairs) + 1, 2),
                                  np.array([q for _, t in all_pairs for q in t]))
            truth = {all_pairs[k] for k in np.flatnonzero(np.isfinite(routed.tot))}
            assert truth == feas[1]


def _epoch_records(ep):
    """Everything build_epoch records, as comparable Python values."""
    a = ep.arrays
    arrays = [getattr(part, k).tolist() for part in (a.fleet, a.base, a.pool)
              for k in part._fields]
    return (arrays, ep.base_cost.tolist(), ep.current_cost.tolist(), ep.pool, ep.prefix,
            ep.base_free, ep.cur_free, ep.cur_trip, ep.fixed, ep.pu_prefix, ep.prefix_deps)


def test_empty_vehicles_shortcut_equals_the_walk(monkeypatch):
    """A vehicle with no plan and no one on board skips the prefix walk (``_add_empty``)
    and the second evaluation of its (empty) plan: the epoch is the walked one exactly."""
    from sumo_ridepool.dispatch.rtv import epoch as epoch_mod

    net, runs = _runs(3, EXACT, n_veh=6, n_new=4, n_epochs=4)
    ctx = context(net)
    snaps = [snap for snap, _ in runs]
    n_empty = sum(not v.stops and not v.onboard for s in snaps for v in s.vehicles)
    n_busy = sum(bool(v.stops or v.onboard) for s in snaps for v in s.vehicles)
    assert n_empty > 0 and n_busy > 0
    eps = [build_epoch(s, net, ctx.costs, pickup_slack_s=5.0) for s in snaps]
    for ep in eps:  # the current plan's cost of an empty plan, evaluated as any other
        for i, v in enumerate(ep.snapshot.vehicles):
            if not v.stops and not v.onboard:
                assert ep.current_cost[i] == ep.eval_free(i, ep.cur_free[i])[0]
    fast = [_epoch_records(ep) for ep in eps]
    monkeypatch.setattr(epoch_mod._FleetBuilder, "_add_empty", epoch_mod._FleetBuilder._add_walk)
    walked = [_epoch_records(build_epoch(s, net, ctx.costs, pickup_slack_s=5.0)) for s in snaps]
    assert fast == walked


def test_forced_timeout_falls_back_and_stays_valid(monkeypatch):
    _, runs = _runs(6, {"time_limit_s": 0.0}, n_veh=4, n_new=5, n_epochs=3)
    for snap, res in runs:
        check_contract(snap, res)
        assert res.stats["ilp_status"] in ("Time limit reached", "Optimal", "empty")

    def broken(*args, **kwargs):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(ilp_mod, "_solve_highs", broken)
    _, runs = _runs(6, {"ilp_decompose": False}, n_veh=4, n_new=5, n_epochs=3)
    for snap, res in runs:
        check_contract(snap, res)
        assert res.stats["ilp_fallback"] == 1
        assert res.stats["ilp_objective"] == pytest.approx(res.stats["ilp_warm_objective"])
    # decomposed: a component the solver fails on keeps its warm start; components with
    # mutually exclusive columns need no solver
    _net, runs = _runs(6, {}, n_veh=4, n_new=5, n_epochs=3)
    n_solved = 0
    for snap, res in runs:
        check_contract(snap, res)
        solved = res.stats["ilp_components_solved"]
        n_solved += solved
        assert res.stats["ilp_fallback"] == int(solved > 0)
        assert res.stats["ilp_objective"] <= res.stats["ilp_warm_objective"] + 1e-9
    assert n_solved > 0


class _NoOp(AssignmentHooks):
    """A hook that changes nothing."""

    def extra_requests(self, snapshot):
        return []

    def node_adjustment(self, snapshot):
        return None


def _signature(runs):
    return [(sorted((k, tuple(v)) for k, v in r.routes.items()), sorted(r.rejected),
             sorted(r.reposition.items())) for _, r in runs]


def test_no_hook_is_identity():
    _, a = _runs(7, {}, n_veh=4, n_new=5, n_epochs=4)
    _, b = _runs(7, {}, n_veh=4, n_new=5, n_epochs=4, hooks=_NoOp())
    net = grid(4, seed=7)
    zero = NodeAdjustment(np.zeros(net.n_nodes), "last")

    class Zero(_NoOp):
        def node_adjustment(self, snapshot):
            return zero

    class ZeroGeneric(AssignmentHooks):
        def adjust(self, vehicle, stops, route_eval):
            return 0.0

    _, c = _runs(7, {}, n_veh=4, n_new=5, n_epochs=4, hooks=Zero())
    _, d = _runs(7, {}, n_veh=4, n_new=5, n_epochs=4, hooks=ZeroGeneric())
    assert _signature(a) == _signature(b) == _signature(c) == _signature(d)


def test_node_adjustment_fast_path_equals_generic_adjust():
    net = grid(4, seed=8)
    vals = np.random.default_rng(0).uniform(-0.5, 0.0, net.n_nodes)
    for at in ("last", "idle"):
        adj = NodeAdjustment(vals, at)

        class Fast(AssignmentHooks):
            def node_adjustment(self, snapshot):
                return adj  # noqa: B023 (used within this iteration)

        class Slow(AssignmentHooks):
            def __init__(self):
                self.d = None

            def adjust(self, vehicle, stops, route_eval):
                load, lastfull = vehicle.load, -1
                for j, s in enumerate(stops):
                    pax = 1  # every test request has one passenger
                    load += pax if s.kind == StopKind.PICKUP else -pax
                    if load >= vehicle.capacity:
                        lastfull = j
                if not stops:
                    node = vehicle.next_node
                elif at == "last":  # noqa: B023 (used within this iteration)
                    node = int(net.edge_to[stops[-1].edge])
                elif lastfull >= 0:
                    node = int(net.edge_to[stops[min(lastfull + 1, len(stops) - 1)].edge])
                else:
                    node = int(net.edge_to[stops[0].edge])
                return float(vals[node])

        _, a = _runs(8, {}, n_veh=3, n_new=4, n_epochs=3, hooks=Fast())
        _, b = _runs(8, {}, n_veh=3, n_new=4, n_epochs=3, hooks=Slow())
        assert _signature(a) == _signature(b)
        for (_, ra), (_, rb) in zip(a, b, strict=True):
            assert ra.stats["ilp_objective"] == pytest.approx(rb.stats["ilp_objective"])


def test_adjustment_changes_route_choice():
    """A big reward at a request's destination node pulls a route's end there."""
    changed = 0
    for seed in range(9, 15):
        net = grid(4, seed=seed)
        _, plain = _runs(seed, {}, n_veh=2, n_new=5, n_epochs=1)
        snap0, res0 = plain[0]
        ends0 = {int(net.edge_to[p[-1].edge]) for p in res0.routes.values() if p}
        served = {s.request for p in res0.routes.values() for s in p}
        nodes = [int(net.edge_to[snap0.requests[r].destination]) for r in sorted(served)]
        cand = [n for n in nodes if n not in ends0]
        if not cand:
            continue
        vals = np.zeros(net.n_nodes)
        vals[cand[0]] = -100.0

        class Pull(AssignmentHooks):
            def node_adjustment(self, snapshot):
                return NodeAdjustment(vals, "last")  # noqa: B023 (used within this iteration)

        _, runs = _runs(seed, {}, n_veh=2, n_new=5, n_epochs=1, hooks=Pull())
        ends = [int(net.edge_to[p[-1].edge]) for p in runs[0][1].routes.values() if p]
        assert cand[0] in ends
        assert runs[0][1].stats["ilp_objective"] < res0.stats["ilp_objective"] - 50
        changed += 1
    assert changed >= 1


class _Artificial(AssignmentHooks):
    """Adds two artificial requests every epoch (cheap to serve: penalty 3.09)."""

    def __init__(self, net):
        self.net = net
        self.ids: set[int] = set()
        self.k = 10**6

    def extra_requests(self, snapshot):
        out = []
        ne = self.net.n_edges
        for j in range(2):
            self.k += 1
            o, d = (7 * self.k) % ne, (11 * self.k + 3) % ne
            if o == d:
                d = (d + 1) % ne
            r = request(self.net, self.k, snapshot.time + 60.0 * (j + 1), o, d,
                        penalty=3.09, artificial=True)
            out.append(r)
            self.ids.add(r.id)
        return out


def test_artificial_requests_never_returned():
    net = grid(4, seed=10)
    hook = _Artificial(net)
    d = RTVDispatcher(context(net), hooks=hook)
    n_assigned = 0
    for snap, res in simulate(net, d, n_veh=4, n_new=3, n_epochs=5, seed=10):
        check_contract(snap, res, artificial=hook.ids)
        assert res.stats["n_artificial"] == 2
        n_assigned += res.stats["n_artificial_assigned"]
        assert not set(res.rejected) & hook.ids
    assert n_assigned > 0


def test_hooks_through_the_registry():
    net = grid(4, seed=11)
    hooks = _Artificial(net)
    d = make_dispatcher("rtv", context(net), hooks=hooks)
    assert isinstance(d, RTVDispatcher) and d.hooks is hooks


def test_unknown_and_invalid_parameters():
    net = grid(3)
    with pytest.raises(ValueError, match="max_trip_sise"):
        RTVDispatcher(context(net, max_trip_sise=2))
    with pytest.raises(ValueError, match="solver"):
        RTVDispatcher(context(net, solver="gurobi"))


def test_deterministic():
    _, a = _runs(12, {}, n_veh=5, n_new=6, n_epochs=4)
    _, b = _runs(12, {}, n_veh=5, n_new=6, n_epochs=4)
    assert _signature(a) == _signature(b)


def test_late_vehicle_keeps_current_plan_as_choice():
    """A plan made late by the simulator stays feasible to keep (windows not checked)."""
    net, runs = _runs(13, {}, n_veh=3, n_new=4, n_epochs=2)
    snap, _ = runs[-1]
    # delay every vehicle by 400 s: every plan now misses its windows
    late = replace(snap, vehicles=[replace(v, offset_s=v.offset_s + 400.0)
                                   for v in snap.vehicles])
    res = RTVDispatcher(context(net)).dispatch(late)
    check_contract(late, res)


def test_hooks_must_be_an_assignment_hooks_object():
    """No duck typing: a hook object without the base class is refused, not probed."""
    net = grid(4, seed=12)

    class Loose:
        def node_adjustment(self, snapshot):
            return None

    with pytest.raises(TypeError, match="AssignmentHooks"):
        RTVDispatcher(context(net), hooks=Loose())
    base = AssignmentHooks()
    assert base.extra_requests(None) == () and base.node_adjustment(None) is None
    assert base.adjust is None and base.max_vehicles_per_request == 0


def test_ilp_times_add_up_and_an_empty_problem_says_so():
    """``t_ilp_s`` of an epoch is the ILP's build plus solve time, each recorded; an ILP
    without columns is not solved and says ``empty``."""
    _, runs = _runs(4, EXACT, n_veh=4, n_new=4, n_epochs=2)
    solved = [r.stats for _, r in runs if r.stats["ilp_status"] == "Optimal"
              and r.stats["ilp_components_solved"] > 0]
    assert solved
    for st in solved:
        assert st["t_ilp_solve_s"] > 0 and st["t_ilp_build_s"] > 0
        assert st["t_ilp_s"] == pytest.approx(st["t_ilp_build_s"] + st["t_ilp_solve_s"])
    empty = ilp_mod.Columns(veh=np.zeros(0, dtype=np.int64), ptr=np.zeros(1, dtype=np.int64),
                            req=np.zeros(0, dtype=np.int64), cost=np.zeros(0))
    sol = ilp_mod.solve(empty, 0, 0, np.zeros(0, dtype=bool))
    assert sol.stats["ilp_status"] == "empty" and sol.stats["ilp_objective"] == 0.0
    assert sol.stats["ilp_vars"] == 0 and sol.stats["ilp_fallback"] == 0
