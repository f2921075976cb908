"""The node of a route a reward looks at (paper §3.2, ``Fig:LNVSIN``).

``LN(π)``: the last node of the route. ``IN(v, T, π)``: the first node of the route after
which the vehicle has idle capacity and never gets full again. A route with no stop has the
vehicle's next node for both; a route on which the vehicle is never full has its first stop
as idle node. (The RTV evaluates the same definitions inside its compiled route search; these
functions are the reference for tests and for the generic ``adjust`` path.)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ..model import Request, Stop, StopKind, VehicleState
from ..network import RoadNetwork


def last_node(net: RoadNetwork, vehicle: VehicleState, stops: Sequence[Stop]) -> int:
    """``LN(π)``: node of the last stop (the vehicle's next node when there is none)."""
    if not stops:
        return vehicle.next_node
    return int(net.edge_to[stops[-1].edge])


def idle_node(
    net: RoadNetwork,
    vehicle: VehicleState,
    stops: Sequence[Stop],
    requests: Mapping[int, Request],
) -> int:
    """``IN(v, T, π)``: first stop node after which the vehicle is never full again."""
    if not stops:
        return vehicle.next_node
    load = vehicle.load
    loads = []
    for s in stops:
        pax = requests[s.request].passengers
        load += pax if s.kind == StopKind.PICKUP else -pax
        loads.append(load)
    k = len(stops) - 1
    while k > 0 and loads[k - 1] < vehicle.capacity:
        k -= 1
    # k is the first index such that the vehicle is below capacity after every stop from k on
    return int(net.edge_to[stops[k].edge])
