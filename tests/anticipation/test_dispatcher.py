"""Anticipation as a dispatcher: the wrapper owns the epoch (rates -> inner dispatch -> record)."""

from __future__ import annotations

import numpy as np
from test_anticipation import fwd, line, req

from sumo_ridepool.anticipation import Anticipation, AnticipationSettings
from sumo_ridepool.anticipation.dispatcher import AnticipatingDispatcher
from sumo_ridepool.callbacks import RunCallbacks
from sumo_ridepool.compose import build_dispatcher, prepare
from sumo_ridepool.costs import CostParams
from sumo_ridepool.dispatch import DispatchContext
from sumo_ridepool.dispatch.rtv import RTVDispatcher
from sumo_ridepool.dispatch.rtv.hooks import AssignmentHooks
from sumo_ridepool.model import DispatchResult, Snapshot
from sumo_ridepool.network import load_network


class _RejectAll:
    """Inner dispatcher that sees the rates of this epoch and rejects every request."""

    name = "reject-all"

    def __init__(self, anticipation):
        self.anticipation = anticipation
        self.seen = []

    def dispatch(self, snap):
        self.seen.append((self.anticipation._epoch, self.anticipation.values.copy()))
        return DispatchResult(rejected=list(snap.requests))


def test_wrapper_updates_rates_before_and_records_after_the_inner_dispatch(tmp_path):
    net = line()
    ctx = DispatchContext(net, CostParams(), 300.0, 600.0, seed=1)
    a = Anticipation(AnticipationSettings(technique="rewards", rate="rej_b"), {}, ctx)
    inner = _RejectAll(a)
    d = AnticipatingDispatcher(inner, a)
    assert d.name == "reject-all" and isinstance(d, RunCallbacks)
    r = req(net, 1, 10.0, fwd(2), fwd(3))
    snap = Snapshot(60.0, [], {1: r}, new=[1])
    d.dispatch(snap)
    assert inner.seen[0][0] == 1 and not inner.seen[0][1].any()  # no rejection seen yet
    d.dispatch(Snapshot(120.0, [], {}, new=[]))
    origin = net.edge_to[fwd(2)]  # the rejection of epoch 1 feeds the rate of epoch 2
    assert inner.seen[1][0] == 2 and inner.seen[1][1][origin] > 0
    assert np.count_nonzero(inner.seen[1][1]) == 1
    d.write(tmp_path)
    assert (tmp_path / "rates.parquet").is_file() and d.summary() == {}


def test_composition_root_wraps_the_rtv_only_with_anticipation_on(tiny):
    scn = tiny("dispatcher.name=rtv", "anticipation.technique=rewards")
    prepare(scn, progress=False)  # the tiny scenario's network is built on first use
    net = load_network(scn.net_file)
    d, cb = build_dispatcher(scn, net)
    assert isinstance(d, AnticipatingDispatcher) and cb is d
    assert isinstance(d.inner, RTVDispatcher) and d.inner.hooks is d.anticipation
    plain, cb = build_dispatcher(tiny("dispatcher.name=rtv"), net)
    assert isinstance(plain, RTVDispatcher) and type(plain.hooks) is AssignmentHooks  # no-op
    assert type(cb) is RunCallbacks
