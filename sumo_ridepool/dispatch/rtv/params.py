"""Settings of the RTV dispatcher (the scenario's ``[dispatcher]`` table)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

SOLVERS = ("highs", "pulp-highs", "cbc")


@dataclass(frozen=True)
class RTVParams:
    """Parameters of :class:`~sumo_ridepool.dispatch.rtv.RTVDispatcher`.

    Attributes
    ----------
    max_vehicles_per_request
        RV pruning: keep for every request only the ``k`` feasible vehicles with the cheapest
        single-request trip (its current vehicle is always kept). ``0`` or ``None``: exact.
    max_trip_size
        Largest trip; trips are also limited by each vehicle's capacity.
    exhaustive_max_stops
        Tasks with at most this many free stops (base drop-offs + 2 per trip request) are
        routed by exhaustive search, larger ones by cheapest insertion.
    max_trips_per_vehicle
        Optional cap (``0``/``None``: none) on a vehicle's trips: once reached, no larger
        trips are built for it and the level that crossed it keeps its cheapest trips.
    max_candidates_per_vehicle
        Deterministic trip budget (``0``/``None``: none), the count analogue of
        Alonso-Mora's time-bounded trip search: at most this many candidate trips of each
        size are routed per vehicle, those whose two parent trips are the cheapest (see
        :mod:`.trips`). Every vehicle and size it cuts is counted (``trip_budget_hits``).
    solver
        ``"highs"`` (highspy's API directly, default), ``"pulp-highs"`` (``pulp.HiGHS``) or
        ``"cbc"`` (``pulp.COIN_CMD`` with CBC on the PATH or PuLP's bundled binary).
    time_limit_s
        Wall-clock safety net of the ILP solver per epoch. It should never
        shape a decision (the run would then depend on the machine's load): the ILP is
        bounded by ``ilp_max_nodes`` instead, and every epoch that still hits the wall-clock
        limit is counted (``ilp_time_limit_hits`` in the epoch stats and ``summary.json``).
    ilp_max_columns_per_vehicle
        Deterministic column budget (``0``/``None``: none): only each vehicle's this many
        columns of lowest reduced cost (plus the warm start's) enter the ILP; the greedy warm
        start still sees every column. Cuts are counted (``ilp_column_budget_hits``
        vehicles, ``ilp_columns_cut`` columns).
    ilp_max_nodes
        Deterministic work limit of the ILP: branch-and-bound nodes of HiGHS (``0``: none);
        the incumbent at the limit is used (it is never worse than the warm start).
    mip_rel_gap
        Relative MIP gap at which the solver stops.
    ilp_presolve
        HiGHS presolve (``"highs"`` solver only). Off by default: on these set-packing models
        (many columns, few rows) it costs more than it saves (measured 1.76 s vs 0.39 s for
        10k columns, same optimum) and HiGHS does not interrupt it at the time limit.
    ilp_decompose
        Solve the ILP by independent components of the request-trip-vehicle graph, largest
        first, each warm-started from the better of the current trips and the greedy packing
        on it (:mod:`.decompose`; the same optimum as the single ILP, ``ilp_components`` in
        the epoch stats).
    ilp_lp_start
        With ``ilp_decompose``: also start each component from its LP relaxation (the
        columns at 1 fixed, the residual solved as an ILP) and skip branch-and-bound where
        that start is within ``mip_rel_gap`` of the LP bound (:mod:`.decompose`: the same
        guarantee, possibly another solution within the gap; ``ilp_lp_closed`` counts them).
    worker_threads
        Threads of the route search (``0``: one per core): the tasks are split into fixed
        chunks routed at the same time (the compiled kernels release the GIL), so the answer
        is the same for any value.
    rebalance
        Send vehicles idle before and after the assignment to the rejected origins.
    use_numba
        Use the compiled route-search kernels when numba is importable (results are identical
        without; only slower).
    """

    max_vehicles_per_request: int | None = 30
    max_trip_size: int = 3
    exhaustive_max_stops: int = 10
    max_trips_per_vehicle: int | None = 1000
    max_candidates_per_vehicle: int | None = 200
    solver: str = "highs"
    time_limit_s: float = 60.0
    ilp_max_columns_per_vehicle: int | None = 0
    ilp_max_nodes: int | None = 500
    mip_rel_gap: float = 1e-4
    ilp_presolve: bool = False
    ilp_decompose: bool = True
    ilp_lp_start: bool = False
    worker_threads: int = 1
    rebalance: bool = True
    use_numba: bool = True

    @classmethod
    def from_mapping(cls, params: Mapping[str, Any]) -> RTVParams:
        """Build from the ``[dispatcher]`` table (``name`` ignored).

        Raises
        ------
        ValueError
            On an unknown key or an invalid value.
        """
        known = {f.name for f in fields(cls)}
        kwargs = {}
        for key in sorted(params):
            if key == "name":
                continue
            if key not in known:
                msg = (
                    f"dispatcher 'rtv' has no parameter {key!r}; "
                    f"known: {', '.join(sorted(known))}"
                )
                raise ValueError(msg)
            kwargs[key] = params[key]
        p = cls(**kwargs)
        p.validate()
        return p

    def validate(self) -> None:
        """Check the values.

        Raises
        ------
        ValueError
            If a value is out of range.
        """
        if self.max_vehicles_per_request is not None and int(self.max_vehicles_per_request) < 0:
            msg = f"max_vehicles_per_request must be >= 0, got {self.max_vehicles_per_request}"
            raise ValueError(msg)
        if int(self.max_trip_size) < 1:
            msg = f"max_trip_size must be >= 1, got {self.max_trip_size}"
            raise ValueError(msg)
        if int(self.exhaustive_max_stops) < 0:
            msg = f"exhaustive_max_stops must be >= 0, got {self.exhaustive_max_stops}"
            raise ValueError(msg)
        if self.max_trips_per_vehicle is not None and int(self.max_trips_per_vehicle) < 0:
            msg = f"max_trips_per_vehicle must be >= 0, got {self.max_trips_per_vehicle}"
            raise ValueError(msg)
        for key in ("max_candidates_per_vehicle", "ilp_max_nodes", "ilp_max_columns_per_vehicle",
                    "worker_threads"):
            val = getattr(self, key)
            if val is not None and (isinstance(val, bool) or int(val) != val or int(val) < 0):
                msg = f"{key} must be an integer >= 0, got {val!r}"
                raise ValueError(msg)
        if self.solver not in SOLVERS:
            msg = f"solver must be one of {', '.join(SOLVERS)}, got {self.solver!r}"
            raise ValueError(msg)
        if not float(self.time_limit_s) >= 0:
            msg = f"time_limit_s must be >= 0, got {self.time_limit_s}"
            raise ValueError(msg)
        if not 0 <= float(self.mip_rel_gap) < 1:
            msg = f"mip_rel_gap must be in [0, 1), got {self.mip_rel_gap}"
            raise ValueError(msg)

    @property
    def k_vehicles(self) -> int:
        """RV pruning size, 0 = exact."""
        return int(self.max_vehicles_per_request or 0)

    @property
    def trip_budget(self) -> int:
        """Candidates routed per vehicle and size, 0 = all."""
        return int(self.max_candidates_per_vehicle or 0)

    @property
    def threads(self) -> int:
        """Worker threads (``worker_threads``, 0 = one per core)."""
        import os

        return int(self.worker_threads) or (os.cpu_count() or 1)

    @property
    def trip_cap(self) -> int:
        """Trips-per-vehicle cap, 0 = none."""
        return int(self.max_trips_per_vehicle or 0)
