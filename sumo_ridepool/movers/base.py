"""The mover protocol shared by the SUMO adapter and the pure-Python mover."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import Protocol

import numpy as np

from ..model import Stop


class VehicleColor(IntEnum):
    """Vehicle states (drawn as colours in sumo-gui)."""

    IDLE = 0
    TO_PICKUP = 1
    OCCUPIED = 2
    REPOSITIONING = 3


COLORS = {
    VehicleColor.IDLE: (160, 160, 160, 255),
    VehicleColor.TO_PICKUP: (255, 200, 0, 255),
    VehicleColor.OCCUPIED: (0, 160, 255, 255),
    VehicleColor.REPOSITIONING: (200, 0, 200, 255),
}


@dataclass(frozen=True, slots=True)
class StopEvent:
    """A vehicle reached its next stop group (``kind='stop'``) or its repositioning target.

    Attributes
    ----------
    time
        Arrival time (s).
    vehicle
        Vehicle number.
    kind
        ``"stop"`` or ``"reposition"``.
    edge
        Edge where the vehicle stopped.
    count
        Stops of the plan this event completes: ``0`` = the whole next stop group (the plain
        movers: one physical stop per group); the taxi-device mover reports each stop at its
        own time (``1``), since SUMO boards the persons of one group one by one.
    """

    time: float
    vehicle: int
    kind: str
    edge: int
    count: int = 0


@dataclass(frozen=True, slots=True)
class MoverStats:
    """A mover's counters so far (``summary.json``; 0 where a mover has nothing to count).

    Attributes
    ----------
    errors
        Commands SUMO refused (``adapter_errors``).
    teleports
        SUMO teleports of fleet vehicles.
    reinserted
        Vehicles re-inserted after SUMO removed them (``vehicles_reinserted``).
    collisions
        Collisions SUMO reported.
    router_fallbacks
        Routes SUMO's router could not follow and the fallback took.
    sumo_seconds
        Wall-clock seconds spent inside SUMO (``sumo_s``).
    external_vehicles
        SUMO ids of fleet vehicles the route files define (the taxi-device mover's taxis):
        ``summary.json`` lists them so a replay accepts the logged calls on them.
    """

    errors: int = 0
    teleports: int = 0
    reinserted: int = 0
    collisions: int = 0
    router_fallbacks: int = 0
    sumo_seconds: float = 0.0
    external_vehicles: tuple[str, ...] = ()


def group_stops(stops: Sequence[Stop]) -> list[tuple[int, int]]:
    """Merge consecutive stops on the same edge: ``[(edge, n_stops), ...]``.

    A mover makes one physical stop per group and reports one :class:`StopEvent` for it.
    """
    groups: list[tuple[int, int]] = []
    for s in stops:
        if groups and groups[-1][0] == s.edge:
            groups[-1] = (s.edge, groups[-1][1] + 1)
        else:
            groups.append((s.edge, 1))
    return groups


class Mover(Protocol):
    """Moves vehicles; knows nothing about requests."""

    time: float

    def start(self, start_edges: Sequence[int]) -> None:
        """Place vehicle ``i`` parked at the end of ``start_edges[i]`` at time 0."""
        ...

    def advance(self, until: float) -> list[StopEvent]:
        """Advance to time ``until``; return the stop arrivals in time order."""
        ...

    def positions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(edge, offset_s, stop_here_ok)`` per vehicle (see ``VehicleState``)."""
        ...

    def set_plan(self, vehicle: int, groups: Sequence[tuple[int, int]], reposition: int | None,
                 *, stops: Sequence[Stop] = ()) -> None:
        """Replace the vehicle's stops with ``groups`` (or send it idle to ``reposition``).

        ``stops`` is the plan itself (``groups`` = :func:`group_stops` of it), for a mover that
        needs the requests (the taxi-device mover); the plain movers use only ``groups``.
        """
        ...

    def committed(self) -> dict[int, int]:
        """``request -> vehicle`` of assigned requests the mover can no longer move or reject
        (given to SUMO's taxi device); the simulation hands them to the dispatcher in
        ``Snapshot.committed`` and refuses a plan that withdraws one. ``{}`` for the plain
        movers, which can re-plan anything."""
        ...

    def reject(self, request: int) -> None:
        """The request leaves the system unserved (SUMO persons: remove them); else no-op."""
        ...

    def set_color(self, vehicle: int, state: VehicleColor) -> None:
        """Show the vehicle's state (no-op where nothing is drawn)."""
        ...

    def mark_request(self, request: int, edge: int, show: bool) -> None:
        """Draw (``show``) or remove a waiting request's marker."""
        ...

    def distance_m(self) -> np.ndarray:
        """Distance driven per vehicle so far (m)."""
        ...

    def edge_travel_times(self) -> np.ndarray:
        """Travel time of every network edge (s) measured since the previous call.

        Index = edge number of the dispatcher's network; one finite value > 0 per edge.
        A mover that measures nothing returns its static (planning) times.
        """
        ...

    def stats(self) -> MoverStats:
        """The mover's counters so far."""
        ...

    def close(self) -> None:
        """End the simulation and flush outputs."""
        ...
