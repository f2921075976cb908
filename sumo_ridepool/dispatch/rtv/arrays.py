"""The arrays the compiled kernels read, as named tuples: one structure per concept.

Every kernel of :mod:`.kernels` (and the compiled prefilter of :mod:`.rv`) takes these
structures instead of long positional argument lists. numba compiles a heterogeneous
``NamedTuple`` of arrays and scalars as one argument (reading a field costs nothing), and the
pure-Python reference path (``NUMBA_DISABLE_JIT=1``, :func:`._jit.pure`) reads the very same
objects, by name, so no two places can disagree on an order of arguments.

Who builds what (nowhere else):

* :class:`EpochArrays` (with :class:`RoadArrays`, :class:`FleetArrays`, :class:`BaseDropoffs`,
  :class:`PoolArrays`): :func:`~.epoch.build_epoch`, once per epoch;
* :class:`Adjustment`: :func:`adjustment` (called by :class:`~.routing.Router`);
* :class:`Tasks`, :class:`SearchOut`, :class:`EnumerateOut`: :class:`~.routing.Router`;
* :class:`Stops` and :class:`Start` (scratch of one task): :func:`~.kernels.scratch_stops` and
  :func:`~.kernels.vehicle_start`, inside the kernels.

numba compiles one specialisation per combination of field types, so every field has one
fixed dtype (noted below); the builders convert. Times are seconds of simulation time (``_s``)
or seconds of travel; costs are in $. Vehicles are indexed by id, pool requests by their pool
index ``q``, stops of a task by their free-stop number (see :mod:`.kernels`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class RoadArrays(NamedTuple):
    """The road network's travel times (one per network, shared by every epoch)."""

    #: ``(n_nodes, n_nodes)`` float32: shortest travel time between nodes (s), ``inf`` if none.
    times: np.ndarray
    #: int64 per edge: its start node.
    edge_from: np.ndarray
    #: int64 per edge: its end node (a stop on an edge is at its end).
    edge_to: np.ndarray
    #: float64 per edge: seconds to drive it.
    edge_time: np.ndarray


class FleetArrays(NamedTuple):
    """Where each vehicle's free part starts: the end of its fixed prefix, else its position.

    Every field has one entry per vehicle (vehicle id = index).
    """

    #: float64 s: time at which the vehicle is at its start (end of the prefix, else now +
    #: the offset to its next node).
    start_s: np.ndarray
    #: float64 s: end of the route with no free stop (end of the prefix, else now).
    empty_end_s: np.ndarray
    #: int64: node the vehicle drives from at its start.
    start_node: np.ndarray
    #: int64: edge of its start (a stop on it costs no time when ``stop_here_ok``).
    start_edge: np.ndarray
    #: bool: a stop on ``start_edge`` can be served without driving.
    stop_here_ok: np.ndarray
    #: int64: passengers on board at the start.
    load: np.ndarray
    #: int64: seats.
    capacity: np.ndarray
    #: float64 $: cost ``F`` accrued before the start (waits of on-board requests, prefix).
    prefix_cost: np.ndarray
    #: int64: the route's last node when it has no free stop (``LN``).
    last_node: np.ndarray
    #: int64: its idle node (``IN``) when no free stop follows, ``-1`` if it is full at the end
    #: of the prefix (then the free stops decide).
    idle_node: np.ndarray


class BaseDropoffs(NamedTuple):
    """The drop-offs every route of a vehicle must keep (on board and fixed requests), CSR.

    The base drop-offs of vehicle ``v`` are rows ``ptr[v]:ptr[v+1]``, in plan order.
    """

    #: int64, ``n_vehicles + 1``: row offsets.
    ptr: np.ndarray
    #: int64: edge of the drop-off.
    edge: np.ndarray
    #: int64: passengers of the request.
    passengers: np.ndarray
    #: float64 s: its pickup time (realised, or in the fixed prefix).
    pickup_s: np.ndarray
    #: float64 s: its direct travel time.
    direct_s: np.ndarray
    #: float64 s: latest drop-off (``- pickup_slack_s``; relaxed when already late).
    deadline_s: np.ndarray


class PoolArrays(NamedTuple):
    """The epoch's pool requests (index ``q``): new, reassignable and the hook's extras."""

    #: int64: origin edge.
    origin: np.ndarray
    #: int64: destination edge.
    destination: np.ndarray
    #: int64: passengers.
    passengers: np.ndarray
    #: float64 s: request time (a pickup never happens earlier).
    request_s: np.ndarray
    #: float64 s: direct travel time.
    direct_s: np.ndarray
    #: float64 s: latest pickup (``- pickup_slack_s``).
    latest_pickup_s: np.ndarray
    #: float64 s: latest drop-off (``- pickup_slack_s``).
    latest_dropoff_s: np.ndarray
    #: float64 s: least detour of any route (origin-to-destination matrix time minus
    #: ``direct_s``), a lower bound of the branch-and-bound.
    min_detour_s: np.ndarray
    #: float64 $: ILP cost of leaving it unserved.
    penalty: np.ndarray
    #: bool: an artificial future request.
    artificial: np.ndarray
    #: int64: vehicle it is currently assigned to (reassignable), else ``-1``.
    current_vehicle: np.ndarray
    #: int64: 0 new, 1 reassignable, 2 extra (hook).
    kind: np.ndarray


class EpochArrays(NamedTuple):
    """Everything the route search of one epoch reads (built by :func:`~.epoch.build_epoch`)."""

    road: RoadArrays
    fleet: FleetArrays
    base: BaseDropoffs
    pool: PoolArrays
    #: float s: the epoch's time.
    now_s: float
    #: float $/s: cost of waiting (``CostParams.w_s``).
    wait_cost: float
    #: float $/s: cost of detour (``CostParams.v_s``).
    detour_cost: float
    #: float $/s: operator's cost of route duration (``CostParams.o_s``).
    operator_cost: float


class Adjustment(NamedTuple):
    """A node adjustment inside the search: ``values[node]`` ($) at the route's LN or IN."""

    #: float64 per node ($); ``zeros(1)`` when there is none.
    values: np.ndarray
    #: int64: 0 none, 1 at the last node (LN), 2 at the idle node (IN).
    mode: int
    #: float $: ``values.min()`` (0 with none), the lower bound of the branch-and-bound.
    minimum: float


def adjustment(values: np.ndarray | None = None, at: str = "last") -> Adjustment:
    """The :class:`Adjustment` of ``values`` (per node, $) at ``"last"`` or ``"idle"``.

    ``values=None``: no adjustment (mode 0).
    """
    if values is None:
        return Adjustment(np.zeros(1), 0, 0.0)
    vals = np.ascontiguousarray(values, dtype=np.float64)
    mode = 1 if at == "last" else 2
    return Adjustment(vals, mode, float(vals.min()) if len(vals) else 0.0)


class Tasks(NamedTuple):
    """A batch of tasks: task ``k`` is vehicle ``vehicle[k]`` with the trip
    ``req[req_ptr[k]:req_ptr[k+1]]`` (pool indices, sorted); its free stops are numbered
    ``0..n_k-1``, ``n_k = stop_ptr[k+1] - stop_ptr[k]``. All int64."""

    vehicle: np.ndarray
    req_ptr: np.ndarray
    req: np.ndarray
    stop_ptr: np.ndarray


class SearchOut(NamedTuple):
    """Output of :func:`~.kernels.search_batch`, one row per task."""

    #: float64 $: ``F + adjustment`` of the best order, ``inf`` if none is feasible.
    tot: np.ndarray
    #: float64 $: ``F`` of that order.
    cost: np.ndarray
    #: float64 s: its duration (now to the last stop).
    duration: np.ndarray
    #: int64: the order, rows ``Tasks.stop_ptr[k]:stop_ptr[k+1]`` (``-1`` if infeasible).
    order: np.ndarray


class EnumerateOut(NamedTuple):
    """Output of :func:`~.kernels.enumerate_batch` (see there for the layout)."""

    #: int64 per task: number of feasible orders.
    count: np.ndarray  # type: ignore[assignment]  # the field shadows tuple.count
    #: int64 per task: its first route (``fill`` only).
    route_ptr: np.ndarray
    #: int64 per task: its first entry in ``orders`` (``fill`` only).
    block_ptr: np.ndarray
    #: int64: the orders, route after route.
    orders: np.ndarray
    #: float64 $ per route: ``F``.
    cost: np.ndarray
    #: float64 s per route: duration.
    duration: np.ndarray


class Start(NamedTuple):
    """Scratch: the scalars the search of one vehicle's task reads (its row of
    :class:`FleetArrays` and the cost weights of :class:`EpochArrays`, same units)."""

    start_s: float
    empty_end_s: float
    start_node: int
    start_edge: int
    stop_here_ok: bool
    load: int
    capacity: int
    prefix_cost: float
    last_node: int
    idle_node: int
    now_s: float
    wait_cost: float
    detour_cost: float
    operator_cost: float


class Stops(NamedTuple):
    """Scratch: the free stops of the task being searched (index = free-stop number)."""

    #: int64: edge.
    edge: np.ndarray
    #: bool: a pickup (else a drop-off).
    pickup: np.ndarray
    #: int64: passengers of its request.
    passengers: np.ndarray
    #: float64 s: request time of its request (0 for base drop-offs, never read).
    request_s: np.ndarray
    #: float64 s: direct time of its request.
    direct_s: np.ndarray
    #: float64 s: deadline (latest pickup or drop-off).
    deadline_s: np.ndarray
    #: float64 s: known pickup time (base drop-offs), else 0.
    pickup0_s: np.ndarray
    #: int64: the other stop of its request in the task (``-1``: a base drop-off).
    partner: np.ndarray
    #: float64 s: least detour of a trip drop-off (0 otherwise).
    min_detour_s: np.ndarray
