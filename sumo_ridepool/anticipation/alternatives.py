"""Per-request alternatives: what a reward could choose among (issue 13 diagnostics).

With ``anticipation.alternatives = true`` each snapshot is also dispatched by a plain RTV
(no rewards, no artificial requests) whose hooks enumerate every feasible stop order of
every (vehicle, trip) candidate — the generic ``adjust`` path of
:mod:`sumo_ridepool.dispatch.rtv.hooks`, here with a zero adjustment that only records. The
run's own decisions are not touched (the recording dispatcher's result is discarded).

For every request of the pool (new or reassignable, not on board, not a vehicle's fixed next
pickup; artificial ones excluded) a row of ``alternatives.parquet``:

``epoch``, ``time_s``, ``request``
    Epoch number, decision time and the request (the ``request`` column of
    ``requests.parquet``).
``feasible_vehicles``
    Vehicles with at least one feasible candidate route serving it.
``feasible_trips``
    Feasible (vehicle, trip) candidates containing it.
``feasible_routes``
    Feasible stop orders over those candidates (trips with more free stops than the
    dispatcher's exhaustive limit contribute their single insertion-heuristic order).
``single_order_trips``
    Of its feasible candidates, those with exactly one feasible stop order.
``distinct_ln``
    Distinct last nodes (LN) among those routes: with one, an LN reward cannot tell its
    alternatives apart.
``ln_at_destination``
    Share of those routes whose LN is the request's own destination node.

Per epoch (``d_alt_*`` in ``epochs.parquet``) and per run (``alt_*`` in ``summary.json``): the
requests counted, the mean feasible vehicles, the shares of requests with one feasible
vehicle and with one distinct LN, the share of (vehicle, trip) candidates with one feasible
stop order, and the share of routes ending at the request's destination.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..costs import RouteEval
from ..dispatch.rtv.hooks import AssignmentHooks
from ..model import Snapshot, Stop, VehicleState
from ..network import RoadNetwork
from .counterfactual import pool_requests

COLUMNS = ("epoch", "time_s", "request", "feasible_vehicles", "feasible_trips",
           "feasible_routes", "single_order_trips", "distinct_ln", "ln_at_destination")


class _Recorder(AssignmentHooks):
    """Zero adjustment that records every feasible (vehicle, trip, order) it is shown."""

    def __init__(self, net: RoadNetwork) -> None:
        self.net = net
        self.pool: frozenset[int] = frozenset()
        # (vehicle, trip) -> {stop order: LN node} (a set: the current plan, offered as a
        # choice too, is not counted twice)
        self.tasks: dict[tuple[int, frozenset[int]], dict[tuple, int]] = {}

    def start(self, pool: frozenset[int]) -> None:
        self.pool = pool
        self.tasks = {}

    def adjust(self, vehicle: VehicleState, stops: tuple[Stop, ...],
               route_eval: RouteEval) -> float:
        trip = frozenset(s.request for s in stops if s.request in self.pool)
        if trip:
            orders = self.tasks.setdefault((vehicle.id, trip), {})
            order = tuple((s.request, s.kind) for s in stops)
            orders[order] = int(self.net.edge_to[stops[-1].edge])
        return 0.0


class Alternatives:
    """Counts each pool request's feasible alternatives, epoch by epoch.

    Parameters
    ----------
    ctx
        The run's dispatch context (its ``params`` as the run's RTV sees them).
    """

    def __init__(self, ctx: Any) -> None:
        from ..dispatch.rtv import RTVDispatcher

        self.net = ctx.net
        self.recorder = _Recorder(ctx.net)
        self.dispatcher = RTVDispatcher(ctx, hooks=self.recorder)
        self.rows: list[tuple] = []
        self.epochs = 0
        self.n_trips = 0
        self.n_single_order = 0
        self.n_routes = 0
        self.n_routes_at_dest = 0

    def epoch(self, snap: Snapshot, epoch: int) -> dict[str, float]:
        """Record the alternatives of ``snap``'s pool; return the epoch's ``alt_*`` entries."""
        pool = frozenset(i for i in pool_requests(snap) if not snap.requests[i].artificial)
        self.recorder.start(pool)
        self.dispatcher.dispatch(snap)
        self.epochs += 1
        per: dict[int, dict[str, Any]] = defaultdict(
            lambda: {"veh": set(), "trips": 0, "routes": 0, "single": 0, "ln": set(), "dest": 0})
        dest_node = {i: int(self.net.edge_to[snap.requests[i].destination]) for i in pool}
        for (v, trip), orders in self.recorder.tasks.items():
            n_orders = len(orders)
            lns = list(orders.values())
            self.n_trips += 1
            self.n_single_order += n_orders == 1
            for r in trip:
                d = per[r]
                d["veh"].add(v)
                d["trips"] += 1
                d["routes"] += n_orders
                d["single"] += n_orders == 1
                d["ln"].update(lns)
                d["dest"] += sum(1 for u in lns if u == dest_node[r])
        n_req = one_vehicle = one_ln = 0
        vehicles = []
        for r in sorted(pool):
            found = per.get(r)
            if found is None:  # no feasible candidate at all
                self.rows.append((epoch, snap.time, r, 0, 0, 0, 0, 0, math.nan))
                continue
            d = found
            share = d["dest"] / d["routes"] if d["routes"] else math.nan
            self.rows.append((epoch, snap.time, r, len(d["veh"]), d["trips"], d["routes"],
                              d["single"], len(d["ln"]), share))
            self.n_routes += d["routes"]
            self.n_routes_at_dest += d["dest"]
            n_req += 1
            vehicles.append(len(d["veh"]))
            one_vehicle += len(d["veh"]) == 1
            one_ln += len(d["ln"]) == 1
        return {
            "alt_requests": n_req,
            "alt_feasible_vehicles_mean": float(np.mean(vehicles)) if vehicles else math.nan,
            "alt_one_vehicle_share": one_vehicle / n_req if n_req else math.nan,
            "alt_one_ln_share": one_ln / n_req if n_req else math.nan,
        }

    def summary(self) -> dict[str, float]:
        """Run totals (``summary.json``)."""
        if not self.rows:
            return {"alt_epochs": self.epochs}
        df = self.frame()
        feas = df[df["feasible_vehicles"] > 0]
        return {
            "alt_epochs": self.epochs,
            "alt_request_epochs": len(df),
            "alt_no_feasible_share": float((df["feasible_vehicles"] == 0).mean()),
            "alt_feasible_vehicles_mean": float(feas["feasible_vehicles"].mean()),
            "alt_one_vehicle_share": float((feas["feasible_vehicles"] == 1).mean()),
            "alt_one_ln_share": float((feas["distinct_ln"] == 1).mean()),
            "alt_single_order_trip_share": (self.n_single_order / self.n_trips
                                            if self.n_trips else math.nan),
            "alt_routes_at_destination_share": (self.n_routes_at_dest / self.n_routes
                                                if self.n_routes else math.nan),
        }

    def frame(self) -> pd.DataFrame:
        """The per-request rows as a table (columns :data:`COLUMNS`)."""
        return pd.DataFrame.from_records(self.rows, columns=list(COLUMNS))

    def write(self, out_dir: Path) -> None:
        """Write ``alternatives.parquet`` (atomic: temporary file, then rename)."""
        path = Path(out_dir) / "alternatives.parquet"
        tmp = path.with_name(f".{path.name}.tmp")
        self.frame().to_parquet(tmp, index=False)
        tmp.replace(path)
