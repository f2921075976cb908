"""Anticipatory repositioning of idle vehicles (AssignmentHooks.idle_values) on a line."""

from __future__ import annotations

import numpy as np
import pytest

from sumo_ridepool.costs import CostParams
from sumo_ridepool.dispatch import DispatchContext
from sumo_ridepool.dispatch.rtv import AssignmentHooks, IdleValues, RTVDispatcher
from sumo_ridepool.model import Snapshot, VehicleState
from sumo_ridepool.network import from_arrays


def line(n=8, t=30.0):
    """Two-way line of n nodes; edge 2k: k -> k+1, edge 2k+1: k+1 -> k."""
    ids, ef, et = [], [], []
    for k in range(n - 1):
        ids += [f"f{k}", f"b{k}"]
        ef += [k, k + 1]
        et += [k + 1, k]
    xy = np.array([(100.0 * k, 0) for k in range(n)], float)
    return from_arrays([str(k) for k in range(n)], xy, ids, ef, et, [t] * len(ids))


def fwd(k):
    return 2 * k  # edge k -> k+1


class Values(AssignmentHooks):
    def __init__(self, values, max_s=600.0):
        self.v = IdleValues(np.asarray(values, float), max_s)

    def idle_values(self, snapshot):
        return self.v


def _dispatch(net, vehicles, values, max_s=600.0):
    ctx = DispatchContext(net, CostParams(), 300.0, 600.0, seed=1, params={})
    return RTVDispatcher(ctx, hooks=Values(values, max_s)).dispatch(
        Snapshot(60.0, vehicles, {}, new=[]))


def _hot(net, nodes_values):
    v = np.zeros(net.n_nodes)
    for node, val in nodes_values.items():
        v[node] = val
    return v


def test_the_nearest_idle_vehicle_goes_to_the_valuable_node():
    net = line()
    a = VehicleState(0, 3, fwd(0), 0.0, True, 1)  # next node 1: 5 edges from node 6
    b = VehicleState(1, 3, fwd(1), 0.0, True, 2)  # next node 2: 4 edges from node 6
    res = _dispatch(net, [a, b], _hot(net, {6: 1.0}))
    assert res.reposition == {1: fwd(5)}  # the lowest-index edge into node 6
    assert res.stats["n_reposition_anticipatory"] == 1


def test_two_valuable_nodes_take_one_vehicle_each():
    net = line()
    a = VehicleState(0, 3, fwd(0), 0.0, True, 1)
    b = VehicleState(1, 3, fwd(1), 0.0, True, 2)
    res = _dispatch(net, [a, b], _hot(net, {5: 1.0, 6: 1.0}))
    assert sorted(net.edge_to[e] for e in res.reposition.values()) == [5, 6]
    assert set(res.reposition) == {0, 1}


@pytest.mark.parametrize(("values", "max_s"), [
    ({6: 1.0}, 60.0),    # too far for max_s
    ({6: 0.05}, 600.0),  # the drive (≈ 120 s at $3.48/h ≈ $0.12) costs more than it is worth
])
def test_no_move_when_it_does_not_pay_or_is_too_far(values, max_s):
    net = line()
    b = VehicleState(0, 3, fwd(1), 0.0, True, 2)
    res = _dispatch(net, [b], _hot(net, values), max_s=max_s)
    assert res.reposition == {}


def test_a_vehicle_at_the_best_node_stays_and_no_hook_means_no_move():
    net = line()
    at6 = VehicleState(0, 3, fwd(5), 0.0, True, 6)
    assert _dispatch(net, [at6], _hot(net, {6: 1.0, 5: 0.5})).reposition == {}
    ctx = DispatchContext(net, CostParams(), 300.0, 600.0, seed=1, params={})
    b = VehicleState(0, 3, fwd(1), 0.0, True, 2)
    assert RTVDispatcher(ctx).dispatch(Snapshot(60.0, [b], {}, new=[])).reposition == {}


def test_idle_values_must_have_a_positive_range():
    with pytest.raises(ValueError, match="max_s"):
        IdleValues(np.zeros(3), 0.0)
    with pytest.raises(ValueError, match=r"^IdleValues\.joint needs IdleValues\.solve$"):
        IdleValues(np.zeros(3), 60.0, joint=True)


def _reach(net, t_s):
    from scipy import sparse

    rows, cols = np.nonzero(np.asarray(net.times) <= t_s)
    return sparse.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(net.n_nodes,) * 2)


def _cover_dispatch(net, vehicles, demand, reach_s, max_s=600.0):
    class Cover(AssignmentHooks):
        def idle_values(self, snapshot):
            return IdleValues(np.asarray(demand, float), max_s, cover=_reach(net, reach_s))

    ctx = DispatchContext(net, CostParams(), 300.0, 600.0, seed=1, params={})
    return RTVDispatcher(ctx, hooks=Cover()).dispatch(Snapshot(60.0, vehicles, {}, new=[]))


def test_coverage_spreads_idle_vehicles_over_the_demand():
    """Demand at both ends of a line (nodes 0-1 and 6-7), two idle vehicles in the middle,
    reach 30 s (a node and its neighbours): one vehicle covers each end, where the plain
    per-node value would send both towards the same end."""
    net = line(n=8)
    demand = _hot(net, {0: 1.0, 1: 1.0, 6: 1.0, 7: 1.0})
    a = VehicleState(0, 3, fwd(2), 0.0, True, 3)
    b = VehicleState(1, 3, fwd(3), 0.0, True, 4)
    res = _cover_dispatch(net, [a, b], demand, reach_s=30.0)
    ends = sorted(int(net.edge_to[e]) for e in res.reposition.values())
    assert len(ends) == 2 and ends[0] <= 1 and ends[1] >= 6
    assert res.stats["n_reposition_anticipatory"] == 2


def test_coverage_keeps_a_vehicle_that_already_covers_and_moves_none_for_no_demand():
    net = line(n=8)
    at1 = VehicleState(0, 3, fwd(0), 0.0, True, 1)  # covers nodes 0-2 where all demand is
    assert _cover_dispatch(net, [at1], _hot(net, {0: 1.0, 1: 1.0}), 30.0).reposition == {}
    b = VehicleState(0, 3, fwd(3), 0.0, True, 4)
    assert _cover_dispatch(net, [b], np.zeros(net.n_nodes), 30.0).reposition == {}
