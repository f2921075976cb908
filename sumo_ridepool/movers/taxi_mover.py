"""SUMO's taxi device as the mover: passengers are SUMO persons, the fleet SUMO taxis.

The scenario's own route files are simulated as they are (persons with ``<ride
lines="taxi"/>``, taxis with the taxi device, background traffic), with
``--device.taxi.dispatch-algorithm traci``: SUMO models boarding, alighting, stop durations
and the persons' walks; the project's dispatcher decides, and this mover turns each plan into
``vehicle.dispatchTaxi`` with the reservations of ``person.getTaxiReservations``. It meets the
:class:`~sumo_ridepool.movers.base.Mover` protocol: the dispatcher does not know it runs.

Commitment (why and how, SPEC §8 / §8.1, SUMO issue #11619)
-----------------------------------------------------------
SUMO's taxi device cannot take back a reservation once it is dispatched to a taxi and not
yet picked up: a re-dispatch must mention every customer already given to that taxi, and the
re-create-reservation workaround lost taxis and left persons with ``vehicle="NULL"``. So this
mover never gives SUMO a reservation the dispatcher may still withdraw. It dispatches a taxi
with its plan **restricted to the committed requests**: those on board and the plan's first
pickup, the request the RTV dispatcher never moves or rejects (its *fixed next pickup*,
``dispatch/rtv/epoch.py``; the greedy dispatcher never withdraws any assignment). When that
person boards, the next pickup of the plan becomes the first one and is committed and
dispatched at once (the taxi is re-dispatched with the new order, which SUMO allows). The
plan's other pickups stay with the dispatcher, free to move or be rejected. The committed
requests are reported by :meth:`TaxiMover.committed` and handed to the dispatcher in
``Snapshot.committed``; the simulation refuses a plan that withdraws one (a dispatcher bug,
an error naming the request), so a passenger is never silently dropped or duplicated.

Events: a stop group is reported when every person of its stops has boarded (pickup) or
left the taxi (drop-off), at the step the last one did; pickup time = the step the person is
first seen in the taxi (SUMO's ``personinfo`` ride ``depart``), drop-off time = the last step
seen in it (the ride's ``arrival``). A rejected request's persons lose their stages
(``person.removeStages``: SUMO removes them; their ``personinfo`` has a ride with
``vehicle="NULL"``); persons with a taxi stage that are not requests (refused rows) are
removed the same way when they appear. Idle repositioning parks the idle taxi at its target
(its idling stop replaced, ``changeTarget`` and a parking stop).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..model import Stop, StopKind
from ..network import RoadNetwork
from .base import COLORS, MoverStats, StopEvent, VehicleColor
from .sumo_mover import PARK_S, SumoError, SumoMover

log = logging.getLogger(__name__)


class TaxiMover(SumoMover):
    """Drive SUMO taxis with the dispatcher's plans (see the module docstring).

    Parameters
    ----------
    net, sumocfg, out_dir
        As :class:`~sumo_ridepool.movers.sumo_mover.SumoMover` (``sumocfg`` holds the taxis
        and the persons and sets ``device.taxi.dispatch-algorithm`` to ``traci``).
    taxis
        SUMO id of vehicle ``i``.
    persons
        SUMO person ids of request ``i`` (several for a group sharing a reservation).
    refused_persons
        Persons with a taxi stage that are not requests: removed when they appear.
    **kwargs
        The other keyword arguments of ``SumoMover`` (dwell, gui, seed, ...).
    """

    def __init__(self, net: RoadNetwork, sumocfg: Path, out_dir: Path, *,
                 taxis: Sequence[str], persons: Sequence[Sequence[str]],
                 refused_persons: frozenset[str] = frozenset(), **kwargs: Any) -> None:
        super().__init__(net, sumocfg, out_dir, **kwargs)
        self.taxis = list(taxis)
        self.persons = [tuple(p) for p in persons]
        self._request_of = {p: i for i, ps in enumerate(self.persons) for p in ps}
        self.refused_persons = set(refused_persons)
        self._plan: list[list[Stop]] = []  # the dispatcher's remaining plan, per taxi
        self._sent: list[set[int]] = []  # requests given to SUMO, not yet picked up, per taxi
        self._onboard: list[set[int]] = []
        self._sumo_plan: list[list[tuple[int, int]]] = []  # (request, kind) SUMO still has
        self._first_in: dict[str, float] = {}  # person -> first step seen in its taxi
        self._last_in: dict[str, float] = {}  # person -> last step seen in its taxi
        self._reservation: dict[int, str] = {}
        self._ready: set[int] = set()  # taxis whose stop durations are set
        self._dirty: set[int] = set()  # taxis whose committed plan may have changed
        self._types: dict[str, str] = {}  # taxi -> its vType (for a re-insertion)
        self._present: set[str] = set()  # vehicle ids in the network after the last step

    # ------------------------------------------------------------------ start
    def start(self, start_edges: Sequence[int]) -> None:
        """Start SUMO; the taxis come from the route files (checked against ``taxis``)."""
        t0 = time.perf_counter()
        self._launch()
        n = len(start_edges)
        if n != len(self.taxis):
            msg = f"{n} start edges for {len(self.taxis)} taxis"
            raise ValueError(msg)
        self._init_fleet(self.taxis, start_edges)
        self._plan = [[] for _ in range(n)]
        self._sent = [set() for _ in range(n)]
        self._onboard = [set() for _ in range(n)]
        self._sumo_plan = [[] for _ in range(n)]
        self.sumo_seconds += time.perf_counter() - t0

    def _taxi_setup(self, vid: str) -> None:
        """Stop durations of the taxi device = the dispatcher's dwell time (SUMO's default
        drop-off takes 60 s, which the plans would not know)."""
        for key in ("device.taxi.pickUpDuration", "device.taxi.dropOffDuration"):
            self._call("vehicle", "setParameter", vid, key, str(self.dwell_s))

    # ------------------------------------------------------------------ protocol
    def stats(self) -> MoverStats:
        """The adapter's counters, and the taxis' ids (a replay may name them)."""
        return replace(super().stats(), external_vehicles=tuple(self.taxis))

    def committed(self) -> dict[int, int]:
        """``request -> vehicle`` of every request given to SUMO and not yet picked up."""
        return {r: v for v, sent in enumerate(self._sent) for r in sent}

    def set_plan(self, vehicle: int, groups: Sequence[tuple[int, int]],
                 reposition: int | None, *, stops: Sequence[Stop] = ()) -> None:
        """Keep the plan; dispatch its committed part (or reposition the idle taxi)."""
        t0 = time.perf_counter()
        plan = list(stops)
        if sum(n for _, n in groups) != len(plan):
            msg = "the taxi-device mover needs the plan's stops (set_plan(..., stops=...))"
            raise ValueError(msg)
        kept = {s.request for s in plan}
        missing = sorted(r for r in self._sent[vehicle] | self._onboard[vehicle] if r not in kept)
        if missing:
            msg = (f"t={self.time}: plan of taxi {self._ids[vehicle]} withdraws request(s) "
                   f"{missing} already dispatched to it; SUMO's taxi device cannot take them "
                   "back (see sumo_ridepool.movers.taxi_mover)")
            raise SumoError(msg)
        self._plan[vehicle] = plan
        self._pending[vehicle] = len(plan)
        self._repos[vehicle] = not plan and reposition is not None
        if plan:
            self._dirty.add(vehicle)
            self._dispatch(vehicle)
        elif reposition is not None:
            self._reposition(vehicle, int(reposition))
        self.sumo_seconds += time.perf_counter() - t0

    def _commit_set(self, vehicle: int) -> set[int]:
        """Requests of the plan SUMO may know: on board, already sent, the first pickup."""
        out = set(self._sent[vehicle]) | self._onboard[vehicle]
        first = next((s.request for s in self._plan[vehicle] if s.kind == StopKind.PICKUP), None)
        if first is not None:
            out.add(first)
        return out

    def _reservation_of(self, request: int) -> str | None:
        rid = self._reservation.get(request)
        if rid is not None:
            return rid
        for res in self.tc.person.getTaxiReservations(0):
            i = self._request_of.get(res.persons[0]) if res.persons else None
            if i is not None:
                self._reservation.setdefault(i, res.id)
        return self._reservation.get(request)

    def _dispatch(self, vehicle: int) -> None:
        """``dispatchTaxi`` with the committed part of the plan if it differs from what SUMO
        has (retried after every step while a person has no reservation yet, e.g. walking)."""
        commit = self._commit_set(vehicle)
        want = [(s.request, int(s.kind)) for s in self._plan[vehicle] if s.request in commit]
        if want == self._sumo_plan[vehicle]:
            self._dirty.discard(vehicle)
            return
        order: list[str] = []
        for r, _ in want:
            rid = self._reservation_of(r)
            if rid is None:
                return  # not reserved yet: tried again after the next step
            order.append(rid)
        vid = self._ids[vehicle]
        if vid not in self._present:
            return  # not in the network (yet): tried again after the next step
        self._dirty.discard(vehicle)
        try:
            if vehicle not in self._ready:
                self._taxi_setup(vid)
                self._ready.add(vehicle)
            self._unpark(vehicle)
            self._call("vehicle", "dispatchTaxi", vid, order)
        except self.tc.TraCIException as exc:
            self.errors += 1
            log.warning("t=%s: dispatchTaxi(%s, %s) refused (%s)", self.time, vid, order, exc)
            return
        self._sent[vehicle] |= commit - self._onboard[vehicle]
        self._sumo_plan[vehicle] = want

    def _unpark(self, vehicle: int) -> None:
        """Drop a repositioning parking stop so the dispatched plan is driven at once."""
        vid, tc = self._ids[vehicle], self.tc
        for k, s in reversed(list(enumerate(tc.vehicle.getStops(vid)))):
            if s.duration >= PARK_S / 2:
                if k == 0 and tc.vehicle.isStopped(vid):
                    self._call("vehicle", "resume", vid)
                else:
                    self._call("vehicle", "replaceStop", vid, k, "")

    def _reposition(self, vehicle: int, edge: int) -> None:
        vid, tc = self._ids[vehicle], self.tc
        try:
            for _ in range(len(tc.vehicle.getStops(vid))):
                self._call("vehicle", "replaceStop", vid, 0, "")
            self._call("vehicle", "changeTarget", vid, self.net.edge_ids[edge])
            self._call("vehicle", "setStop", vid, self.net.edge_ids[edge], self._stop_pos(edge),
                       self.lane_index(edge), PARK_S, 1)
            self._last_road[vehicle] = edge
        except self.tc.TraCIException as exc:
            self.errors += 1
            self._repos[vehicle] = False
            log.warning("t=%s: could not reposition %s (%s)", self.time, vid, exc)

    def reject(self, request: int) -> None:
        """The request left the system unserved: its persons lose their (taxi) stages."""
        for p in self.persons[request]:
            self._remove_person(p)

    def _remove_person(self, pid: str) -> None:
        if pid in set(self.tc.person.getIDList()):
            try:
                self._call("person", "removeStages", pid)
            except self.tc.TraCIException as exc:
                self.errors += 1
                log.warning("t=%s: could not remove person %s (%s)", self.time, pid, exc)

    def mark_request(self, request: int, edge: int, show: bool) -> None:
        """Nothing to draw: the waiting persons are SUMO persons (sumo-gui shows them)."""

    def set_color(self, vehicle: int, state: VehicleColor) -> None:
        """Colour the taxi by state (a taxi not in the network yet, its insertion delayed by
        traffic, keeps its colour from the route file)."""
        vid = self._ids[vehicle]
        if vid in self._present:
            self._call("vehicle", "setColor", vid, COLORS[state])

    # ------------------------------------------------------------------ advance
    def advance(self, until: float) -> list[StopEvent]:
        """Step SUMO to ``until``; report the stop groups completed (see the module docstring)."""
        t0 = time.perf_counter()
        events: list[StopEvent] = []
        while self.time < until - 1e-9:
            arrived = self._step()
            if not self._types:
                for vid in self._ids:
                    if vid in set(self.tc.vehicle.getIDList()):
                        self._types[vid] = self.tc.vehicle.getTypeID(vid)
            for vid in arrived:
                if vid in self._index:
                    self._reinsert_taxi(self._index[vid])
            self._present = set(self.tc.vehicle.getIDList())
            self._traffic.step(self.tc, self.time, arrived)
            self._drop_refused()
            for v in range(len(self._ids)):
                if self._plan[v] or self._repos[v]:
                    events.extend(self._progress(v))
            for v in sorted(self._dirty):
                self._dispatch(v)
        self.sumo_seconds += time.perf_counter() - t0
        return events  # per taxi in plan order (a stop's own time; not re-sorted)

    def _drop_refused(self) -> None:
        for pid in self.tc.simulation.getDepartedPersonIDList():
            if pid in self.refused_persons:
                self._remove_person(pid)

    def _progress(self, v: int) -> list[StopEvent]:
        """Boardings and alightings of taxi ``v`` this step: one event per stop made."""
        tc, vid, now = self.tc, self._ids[v], self.time
        if self._repos[v]:
            if tc.vehicle.isStopped(vid) and tc.vehicle.getRoadID(vid) == \
                    self.net.edge_ids[self._last_road[v]]:
                self._repos[v] = False
                return [StopEvent(now, v, "reposition", self._last_road[v])]
            return []
        if vid not in self._present:
            return []
        inside = set(tc.vehicle.getPersonIDList(vid))
        for p in inside:
            self._first_in.setdefault(p, now)
            self._last_in[p] = now
        out: list[StopEvent] = []
        while self._plan[v]:
            s = self._plan[v][0]
            t = self._stop_time(s, inside)
            if t is None:
                break
            self._plan[v].pop(0)
            self._pending[v] -= 1
            out.append(StopEvent(float(t), v, "stop", s.edge, count=1))
            entry = (s.request, int(s.kind))
            if entry in self._sumo_plan[v]:
                self._sumo_plan[v].remove(entry)
            if s.kind == StopKind.PICKUP:
                self._onboard[v].add(s.request)
                self._sent[v].discard(s.request)
                self._dirty.add(v)  # the next pickup is now the first: commit and dispatch it
            else:
                self._onboard[v].discard(s.request)
        return out

    def _stop_time(self, s: Stop, inside: set[str]) -> float | None:
        """When stop ``s`` was made (``None``: not yet): the last of its persons to board,
        or the last step its last person was seen in the taxi."""
        persons = self.persons[s.request]
        if s.kind == StopKind.PICKUP:
            if all(p in self._first_in for p in persons):
                return max(self._first_in[p] for p in persons)
            return None
        if any(p in inside for p in persons) or not all(p in self._last_in for p in persons):
            return None
        return max(self._last_in[p] for p in persons)

    def positions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Current (edge, offset_s, stop_here_ok) of every taxi (one not in the network yet,
        e.g. its insertion delayed by traffic: parked at the end of its start edge)."""
        self._present = set(self.tc.vehicle.getIDList())
        return super().positions()

    def _where(self, i: int) -> tuple[int, float, bool]:
        if self._ids[i] not in self._present:
            return self._last_road[i], 0.0, True
        return super()._where(i)

    def _reinsert_taxi(self, i: int) -> None:
        """Put back a taxi that left the network (SUMO's idle taxi found no place to stop)."""
        vid = self._ids[i]
        self.reinserted += 1
        where = self._last_road[i]
        log.warning("t=%s: taxi %s left the network at %s; re-inserted there", self.time, vid,
                    self.net.edge_ids[where])
        rid = f"rp_back{i}_{self.reinserted}"
        try:
            self._call("route", "add", rid, [self.net.edge_ids[where]])
            self._call("vehicle", "add", vid, rid, self._types.get(vid, "DEFAULT_VEHTYPE"),
                       "now", "best", "base", "0")
        except self.tc.TraCIException as exc:
            self.errors += 1
            log.warning("t=%s: could not re-insert %s (%s)", self.time, vid, exc)
            return
        self._ready.discard(i)
        self._sumo_plan[i] = []
        if self._plan[i]:
            self._dirty.add(i)
