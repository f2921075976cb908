"""Plain data exchanged between the simulation and a dispatcher (no SUMO objects).

A dispatcher receives a :class:`Snapshot` every epoch and returns a :class:`DispatchResult`.
All times are seconds of simulation time; all locations are edge numbers of the
:class:`~sumo_ridepool.network.RoadNetwork` (a stop sits at the end of its edge).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum


class StopKind(IntEnum):
    """Kind of a planned stop."""

    PICKUP = 0
    DROPOFF = 1


@dataclass(frozen=True, slots=True)
class Stop:
    """One planned stop: pick up or drop off ``request`` at the end of ``edge``."""

    request: int
    kind: StopKind
    edge: int


@dataclass(frozen=True, slots=True)
class Request:
    """A request as the dispatcher sees it.

    Attributes
    ----------
    id
        Internal request number (unique in the run).
    t_request
        Time the request emerged.
    origin, destination
        Edge numbers.
    passengers
        Seats it needs.
    direct_s
        Direct travel time origin -> destination.
    latest_pickup
        ``t_request + omega_w``.
    latest_dropoff
        ``t_request + direct_s + omega_d`` (total delay = wait + detour <= omega_d).
    penalty
        Cost of rejecting it ($); ``p_KO`` for real requests.
    artificial
        True for artificial future requests (never served, never reported).
    """

    id: int
    t_request: float
    origin: int
    destination: int
    passengers: int
    direct_s: float
    latest_pickup: float
    latest_dropoff: float
    penalty: float
    artificial: bool = False


@dataclass(frozen=True, slots=True)
class VehicleState:
    """A vehicle at the epoch.

    Attributes
    ----------
    id
        Vehicle number.
    capacity
        Seats.
    edge
        Edge whose end the vehicle reaches next (on a junction: the next edge).
    offset_s
        Seconds until the vehicle reaches the end of ``edge`` (0 when parked there).
    stop_here_ok
        Whether a stop at the end of ``edge`` can still be made without looping round
        (False when inside the braking distance of the edge end).
    next_node
        ``to(edge)``: the next node and ``offset_s`` the time to reach it.
    onboard
        Requests on board.
    stops
        The vehicle's current plan (ordered stops not yet made).
    load
        Seats taken now.
    """

    id: int
    capacity: int
    edge: int
    offset_s: float
    stop_here_ok: bool
    next_node: int
    onboard: tuple[int, ...] = ()
    stops: tuple[Stop, ...] = ()
    load: int = 0

    @property
    def idle(self) -> bool:
        """No request on board and no stop planned."""
        return not self.onboard and not self.stops


@dataclass(slots=True)
class Snapshot:
    """State handed to a dispatcher at epoch time ``time``.

    Attributes
    ----------
    time
        Epoch time.
    vehicles
        Every vehicle, index = vehicle number.
    requests
        Every request a dispatcher may need: new, assigned-not-picked-up and on board.
    new
        Requests that emerged since the previous epoch (waiting to be assigned).
    assigned
        ``request -> vehicle`` for requests assigned but not yet picked up.
    pickup_time
        Actual pickup time of every on-board request.
    committed
        ``request -> vehicle`` for assigned requests the mover can no longer move or reject
        (SUMO's taxi device: dispatched to the taxi, not yet picked up). A plan must keep each
        with its vehicle (any order); the RTV's fixed next pickup and the greedy's
        never-withdrawn assignments always do. Empty with the plain movers.
    """

    time: float
    vehicles: list[VehicleState]
    requests: dict[int, Request]
    new: list[int]
    assigned: dict[int, int] = field(default_factory=dict)
    pickup_time: dict[int, float] = field(default_factory=dict)
    committed: dict[int, int] = field(default_factory=dict)


@dataclass(slots=True)
class DispatchResult:
    """What a dispatcher decides.

    Attributes
    ----------
    routes
        ``vehicle -> new ordered stops`` for every vehicle whose plan changes; vehicles not
        listed keep their plan. A plan must keep every on-board request's drop-off.
    rejected
        Requests (new or previously assigned) that are rejected and leave the system.
        Every new or reassignable request must be in exactly one route or here.
    reposition
        ``vehicle -> edge`` for idle vehicles sent somewhere without a request.
    stats
        Per-epoch numbers (counts, seconds per stage, solver status) for ``epochs.parquet``.
    reasons
        Optional ``request -> reason`` for rejected requests (the RTV dispatcher's are listed
        in :mod:`sumo_ridepool.dispatch.rtv.reasons`); a rejected request without one gets
        the simulation's generic reason.
    reason_gap_usd
        Optional ``request -> $`` that quantifies the reason where it has a cost (e.g. how
        much more serving the request would have cost than what the ILP chose).
    reposition_kind
        Optional ``vehicle -> kind`` of a ``reposition`` entry: ``"rebalance"`` (towards
        rejected origins; the default for an entry without one) or ``"anticipatory"`` (idle
        repositioning, artificial-only routes); the run counts the moves and their
        vehicle-hours by kind.
    """

    routes: dict[int, tuple[Stop, ...]] = field(default_factory=dict)
    rejected: list[int] = field(default_factory=list)
    reposition: dict[int, int] = field(default_factory=dict)
    stats: dict[str, float | int | str] = field(default_factory=dict)
    reasons: dict[int, str] = field(default_factory=dict)
    reason_gap_usd: dict[int, float] = field(default_factory=dict)
    reposition_kind: dict[int, str] = field(default_factory=dict)
