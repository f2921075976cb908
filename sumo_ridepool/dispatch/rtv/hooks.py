"""The one seam through which the anticipatory techniques (SPEC §3, §4) plug into the RTV.

Pass an :class:`AssignmentHooks` (a subclass overriding what it needs) to
``RTVDispatcher(ctx, hooks=...)``. The base class is the plain procedure: every method is a
no-op, so the dispatcher calls them all and never probes the object. With ``hooks=None`` (or
a subclass whose methods all return "nothing") the result is exactly that of the plain
procedure.

``extra_requests(snapshot) -> Sequence[Request]``
    Called once per epoch, first. The returned requests join the pool of the epoch: they take
    part in the RV graph, the trips, the routes and the ILP exactly like real ones, with their
    own ``penalty`` as the ILP's rejection cost (artificial requests: ``Request(...,
    artificial=True, penalty=Gamma * p_KO)``). Their ``id`` must not clash with any id in
    ``snapshot.requests``; ``t_request`` may lie in the future: a vehicle arriving early waits
    (the waiting cost is then 0), ``latest_pickup`` / ``latest_dropoff`` are enforced as for
    real requests. Whatever the ILP decides, requests with ``artificial=True`` are stripped
    from every returned route and never listed in ``rejected``; ``stats["n_artificial"]`` and
    ``stats["n_artificial_assigned"]`` count them. A vehicle whose chosen route serves only
    artificial requests is sent (``reposition``) to the first artificial pickup of that route
    and is not rebalanced. (Non-artificial extra requests would be treated as real.)

``node_adjustment(snapshot) -> NodeAdjustment | None``
    Fast path for an adjustment that depends on one node of the route only (the rewards
    ``-Theta * R(LN)`` / ``-Theta * R(IN)``). Return ``NodeAdjustment(values, at)`` with
    ``values[node]`` (float, $, one per network node) and ``at`` = ``"last"`` (``LN``: node of
    the route's last stop) or ``"idle"`` (``IN``: node of the first stop after which the
    vehicle has idle capacity and never gets full again; the first stop if it is never full).
    For a route with no stop the node is the one the vehicle reaches next. It is evaluated
    inside the compiled route search (exact, with branch-and-bound using ``values.min()``),
    so it costs nothing measurable. When it returns a value, ``adjust`` is not called.

``adjust(vehicle, stops, route_eval) -> float``
    Generic adjustment, in $, added to the cost of a candidate route: ``vehicle`` is the
    :class:`~sumo_ridepool.model.VehicleState`, ``stops`` the whole candidate plan (fixed
    prefix included, artificial stops included), ``route_eval`` its
    :class:`~sumo_ridepool.costs.RouteEval` (``cost`` = F(pi), ``duration``, ``arrivals``:
    departure time at each stop, i.e. the pickup time for pickups). Exact but slow: every
    feasible stop order of every (vehicle, trip) is enumerated and passed through Python
    (trips routed by the insertion heuristic contribute their single route).

``idle_values(snapshot) -> IdleValues | None``
    Anticipatory repositioning of idle vehicles (beyond the paper: the reward of a route
    ending at a node, given to a vehicle that has no route). Return
    ``IdleValues(values, max_s)`` with ``values[node]`` ($, >= 0) the worth of an idle vehicle
    waiting at the node; after the assignment and the rebalancing to rejected origins, the
    vehicles still idle are matched (``linear_sum_assignment``, one vehicle per node) to the
    nodes reachable within ``max_s`` seconds, maximising ``values[w] - p_O * t(v, w)``, and a
    vehicle stays where it is unless a node beats ``values`` at its own position. See
    :func:`~sumo_ridepool.dispatch.rtv.rebalance.reposition_to_values`. With
    ``IdleValues(values, max_s, cover=reach)`` the vehicles are instead placed greedily where
    they cover the most uncovered ``values`` within reach
    (:func:`~sumo_ridepool.dispatch.rtv.rebalance.reposition_to_cover`).
    With ``IdleValues(values, max_s, solve=f)`` the hook assigns them itself (the
    supply-aware repositioning of :mod:`sumo_ridepool.anticipation.supply`); with
    ``joint=True`` also the rebalancing to rejected origins (the dispatcher's own step is
    skipped). The result's ``reposition_kind`` names each move ``"rebalance"`` or
    ``"anticipatory"``.

``max_vehicles_per_request`` (attribute, int)
    When > 0, replaces the dispatcher's RV pruning ``k`` (the paper tightens it with
    artificial requests, §6.3.3). 0 (the default): the dispatcher's own setting.

The dispatcher takes its hooks from ``RTVDispatcher(ctx, hooks=...)`` (what
:func:`~sumo_ridepool.dispatch.make_dispatcher` passes).

How the adjustment enters
    For a vehicle ``v`` and a trip ``T`` with route ``pi``, the ILP cost is
    ``F(pi) + a(pi) - F(pi_base)`` where ``pi_base`` is the vehicle's plan restricted to its
    on-board requests and fixed next pickup (the "empty trip", cost 0 and no adjustment) and
    ``a`` the adjustment: the paper's ``c_A(v, T, pi) = c(v, T, pi) - Theta R(v, T, pi)``
    (Eq. ``Eq:C_A``) with ``c`` of Eq. 6; a vehicle left without a trip gets no reward. So
    the adjustment drives both the choice of ``pi`` within ``(v, T)`` (argmin of ``F + a``)
    and the ILP. A vehicle's current plan, always offered as a choice, is a trip like any
    other: ``F(pi_v) + a(pi_v) - F(pi_base)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...costs import RouteEval
from ...model import Request, Snapshot, Stop, VehicleState

ADJUST_AT = ("last", "idle")


@dataclass(frozen=True)
class NodeAdjustment:
    """A per-node cost adjustment taken at the route's last node or idle node.

    Attributes
    ----------
    values
        ``(n_nodes,)`` $ added to a route's cost, by node (negative = reward).
    at
        ``"last"`` or ``"idle"``.
    """

    values: np.ndarray
    at: str = "last"
    relative: bool = False  # pi_base carries the adjustment of the current plan: a(pi) - a(pi_v)

    def __post_init__(self) -> None:
        if self.at not in ADJUST_AT:
            msg = f"NodeAdjustment.at must be one of {ADJUST_AT}, got {self.at!r}"
            raise ValueError(msg)


@dataclass(frozen=True)
class IdleValues:
    """Worth ($) of an idle vehicle waiting at each node, for anticipatory repositioning.

    Attributes
    ----------
    values
        ``(n_nodes,)`` $, >= 0.
    max_s
        Largest travel time (s) of a repositioning move.
    """

    values: np.ndarray
    max_s: float = 600.0
    #: ``None``: each vehicle is worth ``values`` at its node (one vehicle per node). A sparse
    #: ``(n, n)`` 0/1 matrix, entry ``(w, u)`` = 1 when ``u`` is within reach of a vehicle
    #: waiting at ``w``: coverage — ``values[u]`` is the worth of covering node ``u`` once,
    #: and the vehicles are placed greedily where they cover the most uncovered worth.
    cover: Any = None
    #: ``None``: one of the two rules above. Otherwise the hook's own assignment, called as
    #: ``solve(ep, idle, origins, result) -> (moves, kinds)`` with the vehicles still idle,
    #: the origin edges of this epoch's rejections (only with ``joint``, else empty) and the
    #: result so far (its ``routes`` and ``reposition``); it returns ``vehicle -> edge`` and
    #: ``vehicle -> "rebalance" | "anticipatory"`` (``values`` and ``cover`` are then unused).
    solve: Callable[..., tuple[dict[int, int], dict[int, str]]] | None = None
    #: With ``solve``: the dispatcher's rebalancing step is skipped and ``solve`` receives the
    #: rejected origins (one assignment over both kinds of targets).
    joint: bool = False

    def __post_init__(self) -> None:
        if self.joint and self.solve is None:
            msg = "IdleValues.joint needs IdleValues.solve"
            raise ValueError(msg)
        if not self.max_s > 0:
            msg = f"IdleValues.max_s must be > 0, got {self.max_s!r}"
            raise ValueError(msg)


class AssignmentHooks:
    """The hook object: every hook a no-op (see the module docstring); subclass to plug in.

    Attributes
    ----------
    max_vehicles_per_request
        When > 0, replaces the dispatcher's RV pruning ``k``.
    adjust
        ``None`` (no generic adjustment), or a method ``adjust(vehicle, stops, route_eval)
        -> float`` ($ added to the candidate plan's cost) defined by a subclass.
    """

    max_vehicles_per_request: int = 0
    adjust: Callable[[VehicleState, tuple[Stop, ...], RouteEval], float] | None = None

    def extra_requests(self, snapshot: Snapshot) -> Sequence[Request]:
        """Requests added to this epoch's pool (artificial ones are stripped afterwards)."""
        return ()

    def node_adjustment(self, snapshot: Snapshot) -> NodeAdjustment | None:
        """Per-node adjustment at LN/IN for this epoch, or ``None``."""
        return None

    def idle_values(self, snapshot: Snapshot) -> IdleValues | None:
        """Worth of idle vehicles by node for anticipatory repositioning, or ``None`` (off)."""
        return None
