"""Tests that catch the bugs a mutation spot check let through (issue 23).

- an *assigned* request reported as *served* at the end of a run cut at the horizon;
- a drop-off planned before its pickup (route enumeration and the loop's plan check).
(The p_O·VHT term of the a-posteriori cost: tests/test_outputs.py; the compiled RV
prefilter where seats / drop-off windows bind: tests/dispatch/rtv/test_rtv_trips.py.)
"""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

from sumo_ridepool.compose import run_scenario
from sumo_ridepool.costs import insertions
from sumo_ridepool.model import DispatchResult, Stop, StopKind
from sumo_ridepool.simulation import DispatchError

CUT = ["scenario.mover=python", "scenario.drain_s=0", "build.n_requests=200",
       "scenario.horizon_s=600", "fleet.size=3"]


def test_a_run_cut_at_the_horizon_reports_only_dropped_off_requests_as_served(tiny, tmp_path):
    out = tmp_path / "run"
    s = run_scenario(tiny(*CUT), out, progress=False)
    req = pd.read_parquet(out / "requests.parquet")
    served = req[req["status"] == "served"]
    open_ = req[req["status"] == "open"]
    # the cut leaves requests assigned or on board: they are open, not served
    assert (open_["t_assigned"].notna() & open_["t_dropoff"].isna()).sum() > 0
    assert (open_["t_pickup"].notna()).sum() > 0
    assert served["t_dropoff"].notna().all() and served["t_pickup"].notna().all()
    assert (served["t_pickup"] <= served["t_dropoff"]).all()
    assert s["served"] == len(served) == int(req["t_dropoff"].notna().sum())
    assert s["open"] == len(open_) and np.isfinite(s["mean_wait_s"])
    assert s["mean_wait_s"] == pytest.approx(served["wait_s"].mean())
    assert set(open_["reason"]) == {"not_finished_at_end"}


def test_insertions_put_every_drop_off_after_its_pickup():
    stops = [Stop(k, StopKind.PICKUP if k % 2 == 0 else StopKind.DROPOFF, k) for k in range(4)]
    pu, do = Stop(9, StopKind.PICKUP, 7), Stop(9, StopKind.DROPOFF, 8)
    routes = [list(r) for r in insertions(stops, pu, do)]
    pairs = {(r.index(pu), r.index(do)) for r in routes}
    n = len(stops) + 2
    assert pairs == {(i, j) for i, j in itertools.combinations(range(n), 2)}  # all, i < j
    assert all([s for s in r if s not in (pu, do)] == stops for r in routes)
    assert len(routes) == len(pairs)
    fixed = {(r.index(pu), r.index(do)) for r in insertions(stops, pu, do, first=2)}
    assert min(i for i, _ in fixed) == 2


class _DropBeforePickup:
    """Plans the first new request's drop-off before its pickup (a broken dispatcher)."""

    name = "broken"

    def dispatch(self, snap):
        res = DispatchResult()
        for rid in snap.new:
            r = snap.requests[rid]
            res.routes[0] = (Stop(rid, StopKind.DROPOFF, r.destination),
                             Stop(rid, StopKind.PICKUP, r.origin))
            res.rejected.extend(i for i in snap.new if i != rid)
            return res
        return res


def test_a_plan_dropping_off_before_the_pickup_is_refused(tiny, tmp_path):
    import json

    out = tmp_path / "run"
    with pytest.raises(DispatchError, match=r"drops off .* before picking it up"):
        run_scenario(tiny(*CUT), out, progress=False, dispatcher=_DropBeforePickup())
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and "before picking it up" in s["error"]
