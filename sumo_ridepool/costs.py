"""Route evaluation and the cost of SPEC Eq. 6 (paper Eq. ``eq:CUCO``).

For a vehicle ``v`` and an ordered list of stops ``pi`` define

``F(pi) = sum_r [p_w * wait_r + p_v * detour_r] + p_O * L(pi)``

over every request ``r`` with a stop in ``pi`` or on board, where ``wait_r`` = pickup time -
request time (the realised one for on-board requests), ``detour_r`` = in-vehicle time -
direct time and ``L(pi)`` = time from now to the last stop. The cost of Eq. 6 of moving ``v``
from route ``pi_v`` to ``pi`` (serving the new trip ``T``) is then exactly
``F(pi) - F(pi_v)``: the terms of ``T`` appear only in ``F(pi)``, the Δ terms of ``Req_v``
are the differences, and the operator term is ``p_O (L(pi) - L(pi_v))``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .model import Request, Snapshot, Stop, StopKind, VehicleState
from .network import RoadNetwork


@dataclass(frozen=True, slots=True)
class CostParams:
    """Cost parameters (paper appendix), given per hour / per request.

    Attributes
    ----------
    p_w
        Cost of one hour of waiting ($/h).
    p_v
        Cost of one hour in the vehicle ($/h), applied to the detour.
    p_o
        Operator's cost of one vehicle-hour ($/h).
    p_ko
        Cost of one rejection ($): the paper's appendix value, used in the a-posteriori
        costs (``users_cost``, ``aposteriori_cost``) and, unless ``ilp_p_ko`` is set, as the
        assignment ILP's penalty for leaving a request unassigned.
    ilp_p_ko
        The assignment ILP's penalty for an unassigned request ($), when it should differ
        from ``p_ko``: a large "serve first" penalty in the manner of Alonso-Mora et al.
        (2017). ``0`` (the default) means ``p_ko``. Artificial requests are then penalised
        with ``Γ · ilp_p_ko``. The a-posteriori costs always use ``p_ko``.
    """

    # field metadata: the help text of docs/scenario.md (see sumo_ridepool.settings)
    p_w: float = field(default=4.64, metadata={"help": "$/h of waiting", "rule": ">= 0",
                                               "check": lambda x: x >= 0})
    p_v: float = field(default=2.32, metadata={"help": "$/h of detour", "rule": ">= 0",
                                               "check": lambda x: x >= 0})
    p_o: float = field(default=3.48, metadata={"help": "$/h of vehicle operation",
                                               "rule": ">= 0", "check": lambda x: x >= 0})
    p_ko: float = field(default=3.09, metadata={
        "help": "$ per rejection (a-posteriori costs; also the ILP's penalty unless ilp_p_ko "
        "is set)", "rule": ">= 0", "check": lambda x: x >= 0})
    ilp_p_ko: float = field(default=0.0, metadata={
        "help": "$ per unassigned request in the assignment ILP only, e.g. a serve-first "
        "penalty (0 = p_ko, the paper); artificial requests get Γ·ilp_p_ko", "rule": ">= 0",
        "check": lambda x: x >= 0})

    def __post_init__(self) -> None:
        for name in ("p_w", "p_v", "p_o", "p_ko", "ilp_p_ko"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                msg = f"costs.{name} must be a finite number >= 0, got {value!r}"
                raise ValueError(msg)

    @property
    def ilp_penalty(self) -> float:
        """The assignment ILP's penalty for an unassigned real request ($)."""
        return self.ilp_p_ko if self.ilp_p_ko > 0 else self.p_ko

    @property
    def w_s(self) -> float:
        """Waiting cost per second."""
        return self.p_w / 3600.0

    @property
    def v_s(self) -> float:
        """Detour cost per second."""
        return self.p_v / 3600.0

    @property
    def o_s(self) -> float:
        """Operator cost per second."""
        return self.p_o / 3600.0


@dataclass(frozen=True, slots=True)
class RouteEval:
    """Result of evaluating a route.

    Attributes
    ----------
    cost
        ``F(pi)`` in $.
    duration
        ``L(pi)``: seconds from now to the last stop.
    arrivals
        Arrival time at each stop.
    """

    cost: float
    duration: float
    arrivals: tuple[float, ...]


def vehicle_arrays(snapshot: Snapshot) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(edge, offset_s, stop_here_ok, next_node)`` of every vehicle as arrays (the inputs
    of :func:`first_leg` for the whole fleet at once)."""
    vs = snapshot.vehicles
    return (
        np.fromiter((v.edge for v in vs), dtype=np.int64, count=len(vs)),
        np.fromiter((v.offset_s for v in vs), dtype=np.float64, count=len(vs)),
        np.fromiter((v.stop_here_ok for v in vs), dtype=bool, count=len(vs)),
        np.fromiter((v.next_node for v in vs), dtype=np.int64, count=len(vs)),
    )


def first_leg(net: RoadNetwork, vehicle: VehicleState, edge: int) -> float:
    """Seconds for ``vehicle`` to reach a stop at the end of ``edge``."""
    if edge == vehicle.edge and vehicle.stop_here_ok:
        return vehicle.offset_s
    return float(
        vehicle.offset_s + net.times[vehicle.next_node, net.edge_from[edge]] + net.edge_time[edge]
    )


def evaluate_route(
    net: RoadNetwork,
    vehicle: VehicleState,
    stops: Sequence[Stop],
    now: float,
    requests: Mapping[int, Request],
    pickup_time: Mapping[int, float],
    params: CostParams,
    *,
    check_windows: bool = True,
    pickup_slack_s: float = 0.0,
) -> RouteEval | None:
    """Evaluate ``stops`` for ``vehicle`` starting at time ``now``.

    Parameters
    ----------
    net
        The road network.
    vehicle
        The vehicle (its position, load and on-board requests are used).
    stops
        The ordered stops; every on-board request must have its drop-off among them.
    now
        Epoch time.
    requests
        Request data by id.
    pickup_time
        Realised pickup times of on-board requests.
    params
        Cost parameters.
    check_windows
        Enforce ``latest_pickup`` / ``latest_dropoff``. The current plan of a vehicle is
        evaluated with ``False`` so it always stays a choice even when SUMO made it late.
    pickup_slack_s
        Safety margin subtracted from every time window.

    Returns
    -------
    RouteEval or None
        ``None`` when the route violates capacity or (if checked) a time window.
    """
    t = now
    load = vehicle.load
    cap = vehicle.capacity
    prev = -1
    arrivals: list[float] = []
    pu: dict[int, float] = {}
    user_cost = 0.0
    w_s, v_s = params.w_s, params.v_s
    times, efrom, eto, etime = net.times, net.edge_from, net.edge_to, net.edge_time
    for s in stops:
        e = s.edge
        if prev < 0:
            t += first_leg(net, vehicle, e)
        elif e != prev:
            t += float(times[eto[prev], efrom[e]] + etime[e])
        prev = e
        if not t < math.inf:
            return None
        arrivals.append(t)
        r = requests[s.request]
        if s.kind == StopKind.PICKUP:
            if check_windows and t > r.latest_pickup - pickup_slack_s:
                return None
            load += r.passengers
            if load > cap:
                return None
            pu[s.request] = t
            user_cost += w_s * (t - r.t_request)
        else:
            if check_windows and t > r.latest_dropoff - pickup_slack_s:
                return None
            load -= r.passengers
            p = pu.get(s.request)
            if p is None:
                p = pickup_time[s.request]
                user_cost += w_s * (p - r.t_request)
            user_cost += v_s * (t - p - r.direct_s)
    duration = t - now
    return RouteEval(user_cost + params.o_s * duration, duration, tuple(arrivals))


def insertions(stops: Sequence[Stop], pickup: Stop, dropoff: Stop, first: int = 0):
    """Yield every route with ``pickup`` then ``dropoff`` inserted into ``stops``.

    Positions before ``first`` are kept fixed (e.g. a vehicle's fixed next pickup).
    """
    n = len(stops)
    base = list(stops)
    for i in range(first, n + 1):
        with_pu = [*base[:i], pickup, *base[i:]]
        for j in range(i + 1, n + 2):
            yield [*with_pu[:j], dropoff, *with_pu[j:]]


def best_insertion(
    net: RoadNetwork,
    vehicle: VehicleState,
    stops: Sequence[Stop],
    request: Request,
    now: float,
    requests: Mapping[int, Request],
    pickup_time: Mapping[int, float],
    params: CostParams,
    *,
    first: int = 0,
    pickup_slack_s: float = 0.0,
) -> tuple[float, tuple[Stop, ...], RouteEval] | None:
    """Cheapest feasible insertion of ``request`` into ``stops``.

    Returns
    -------
    tuple or None
        ``(F of the new route, new stops, its evaluation)`` or ``None`` if none is feasible.
    """
    pickup = Stop(request.id, StopKind.PICKUP, request.origin)
    dropoff = Stop(request.id, StopKind.DROPOFF, request.destination)
    best = None
    for cand in insertions(stops, pickup, dropoff, first):
        ev = evaluate_route(
            net, vehicle, cand, now, requests, pickup_time, params, pickup_slack_s=pickup_slack_s
        )
        if ev is not None and (best is None or ev.cost < best[0]):
            best = (ev.cost, tuple(cand), ev)
    return best
