"""SUMO's mesoscopic model (``--mesosim``) as a mover: the SUMO adapter with legs as trips.

Measured with SUMO 1.28 (libsumo): in meso, ``vehicle.replaceStop`` and ``vehicle.remove`` of
a stopped vehicle crash the process (segmentation fault), ``vehicle.resume`` and
``isStopped`` are not implemented and stops never appear in
``simulation.getStopStartingVehiclesIDList``. So this mover gives SUMO no stop at all:

* every leg (the path to the next stop group, or to the repositioning target) is a route
  that *ends* on the stop's edge; the vehicle's arrival at the end of its route
  (``simulation.getArrivedIDList``) is the stop (one :class:`StopEvent` at the arrival time);
* if the plan goes on, the vehicle is inserted again at the end of that edge (``depart`` =
  arrival + ``dwell_s``) with the route of the next leg; otherwise it stays out of the
  network, idle where it arrived, until its next plan inserts it there;
* a new plan for a driving vehicle is ``vehicle.setRoute`` from its current edge (it has no
  stop to remove).

A leg's route starts on the edge after the stop's: meso inserts a vehicle at the start of
its route's first edge (whatever position is asked for), so a route starting on the stop's
edge would drive that edge a second time, ≈ 22 s per leg on Manhattan (measured with
``benchmarks/calibrate_sumo.py --mesosim``: +22.3 s per leg before, +1.1 s after, slope
1.000). Re-inserting a vehicle takes SUMO one step, so every intermediate stop lasts at
least 1 s longer than in the micro model. The odometer adds up the driven routes (a vehicle that
arrives is gone from SUMO with its own odometer).

Positions are never SUMO's interpolated ones: SUMO 1.28 computes those lazily, per edge, and
keeps each from falling behind the edge's *previous* computation through a map keyed by the
vehicle object's address; so the answer depends on when that edge was last read (a vehicle
back on an edge read while it was there before is put where it was then) and, since every leg
here is a new SUMO vehicle, on whether the memory of a vehicle that left is reused by another:
two runs of the same command at the same time read different positions (issue 21, sixth session
in docs/results.md). With ``--meso-interpolate-pos`` the mover interpolates itself from the
vehicle's own meso state, which drives the simulation and so is a function of it: its segment
(``getSegmentIndex``; segments as SUMO cuts them, ``--meso-edgelength``), the time it is due
to leave it (``getLastActionTime``, meso's event time) and its speed on it (segment length over
its time there): the segment's end minus ``(exit - now) * speed``, clipped to the segment. The
odometer adds up route lengths and these positions (SUMO's ``getDistance`` includes its
interpolated positions).

SUMO's meso options come from ``sumo.meso_options`` (added by ``compose``; default
``--meso-junction-control true --meso-junction-control.limited true --meso-minor-penalty 0.5
--meso-interpolate-pos true --meso-jam-threshold -3``). Plain junction control (without
``.limited``) locks double junctions: meso registers a vehicle at its next link whether or not
its next edge has room, so at two priority junctions joined by a short connector (Manhattan's
nodes 2559/2568, 23 m) the connectors' vehicles yield to cross-street vehicles that wait for
room in the other connector, and only SUMO's impatience (180 s) lets one through; the hour of
8x then jammed whenever that lock formed (docs/results.md, issue 21, seventh session).
``.limited`` keeps junction control only into jammed segments, the minor-link penalty gives
back the junction losses it drops in free traffic. A segment counts as jammed above SUMO's jam
threshold (by default the vehicles that can enter it before the first leaves at its speed);
``-3`` divides that by 3, so ``.limited`` switches junction control back on when the target
segment holds 1-2 vehicles instead of 3-4: at 4,000 x 6 under 8x demand the junction losses of
dense traffic come back (wait violations -27 % -> -2 % against micro, delay violations -57 % ->
-10 %, 4 paired seeds of the 900 s window) while the half hour at 1x hardly changes
(docs/results.md, issue 21, eighth session). Without the interpolation meso reports a vehicle's
position per segment (about 100 m), so the dispatcher planned from positions behind the real
ones and the fleet arrived early: against micro on 5 paired seeds of the Manhattan half hour,
wait violations 6.4 against 56.8 and +0.7 pp rejections; with junction control and the
interpolation +0.0 pp, +0.9 s mean wait, 50.8 violations, with ``.limited`` and the minor
penalty +0.1 pp, +0.9 s, 52.8, with the default above +0.2 pp, +1.2 s, 54.2 (docs/results.md,
issue 21). At 4,000 x 6 under 8x demand micro loses as much time on its legs (1.023-1.027 x the
matrix; meso with unlimited junction control 1.025-1.032, SUMO's meso defaults 1.003): that
calibration held in kind there, wait violations 28-43 % above micro's (docs/results.md, issue
21, fourth session).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..sumo_options import option_true, option_value
from .base import COLORS, StopEvent, VehicleColor
from .sumo_mover import VTYPE, SumoMover

log = logging.getLogger(__name__)

#: SUMO's default ``--meso-edgelength`` (m): the length meso aims at for its edge segments.
MESO_EDGELENGTH_M = 98.0


def meso_segments(length: float, target: float = MESO_EDGELENGTH_M) -> int:
    """How many segments SUMO cuts an edge of ``length`` m into (``MELoop::numSegmentsFor``:
    the nearest whole number of ``target``-m segments, at least one; all of equal length)."""
    return max(1, math.floor(length / target + 0.5))


class MesoSumoMover(SumoMover):
    """:class:`SumoMover` on SUMO's mesoscopic model (same parameters)."""

    def command(self) -> list[str]:
        """The SUMO command line used (the micro one plus ``--mesosim true``)."""
        return [*super().command(), "--mesosim", "true"]

    def start(self, start_edges: Sequence[int]) -> None:
        """Start SUMO; every vehicle starts idle, out of the network, at its start edge."""
        t0 = self._start_sumo(start_edges)
        n = len(start_edges)
        self._out = [True] * n
        self._color = [COLORS[VehicleColor.IDLE]] * n
        self._dist = np.zeros(n)
        self._odo0 = np.zeros(n)  # metres this SUMO vehicle drove before its current route
        self._rest = np.zeros(n)  # length from there to the end of that route
        self._n_insert = 0
        self._interpolate = option_true(self.extra_args, "meso-interpolate-pos")
        self._seg_target = float(option_value(self.extra_args, "meso-edgelength")
                                 or MESO_EDGELENGTH_M)
        self.sumo_seconds += time.perf_counter() - t0

    # ------------------------------------------------------------------ state
    def _where(self, i: int) -> tuple[int, float, bool]:
        if self._out[i]:
            return self._last_road[i], 0.0, True
        tc, vid, net = self.tc, self._ids[i], self.net
        road = tc.vehicle.getRoadID(vid)
        if not road or road.startswith(":") or not net.has_edge(road):
            route = tc.vehicle.getRoute(vid)
            k = tc.vehicle.getRouteIndex(vid)
            if k < 0 or not route:  # inserted but not departed yet: at its insertion edge
                return self._last_road[i], 0.0, True
            e = net.edge_index(route[k])
            return e, float(net.edge_time[e]), True
        e = net.edge_index(road)
        length = float(net.edge_length[e]) or 1.0
        remaining = length - self._pos(vid, length)
        speed = tc.vehicle.getSpeed(vid)
        brake = speed * speed / (2.0 * max(tc.vehicle.getDecel(vid), 0.1)) + 1.0
        return e, float(net.edge_time[e]) * remaining / length, remaining >= brake

    def _pos(self, vid: str, length: float) -> float:
        """Position on the current edge (``length`` m), within ``[0, length]``.

        With ``--meso-interpolate-pos``: interpolated from the vehicle's segment, the time it
        is due to leave it and its speed there (module docstring), never SUMO's own
        interpolation (which depends on earlier reads and on memory addresses); without it,
        the start of its segment, as SUMO reports it. A vehicle inserted but not departed yet
        (no segment; SUMO answers an invalid position) is at 0.
        """
        veh = self.tc.vehicle
        if not self._interpolate:
            return min(max(float(veh.getLanePosition(vid)), 0.0), length)
        k = int(veh.getSegmentIndex(vid))
        if k < 0:
            return 0.0
        n = meso_segments(length, self._seg_target)
        seg = length / n
        end = min(k + 1, n) * seg
        left = max(float(veh.getLastActionTime(vid)) - self.time, 0.0) * \
            max(float(veh.getSpeed(vid)), 0.0)
        return min(max(end - left, end - seg, 0.0), length)

    def _driven(self, i: int) -> float:
        """Metres vehicle ``i`` (in the network) has driven of the route it was last given:
        that route's length from where it was given (``_rest``) less what is left of it."""
        tc, net, vid = self.tc, self.net, self._ids[i]
        route = tc.vehicle.getRoute(vid)
        k = tc.vehicle.getRouteIndex(vid)
        if k < 0 or not route:  # not departed yet
            return 0.0
        e = net.edge_index(route[k])
        length = float(net.edge_length[e])
        on_it = tc.vehicle.getRoadID(vid) == route[k]
        left = (length - self._pos(vid, length)) if on_it else 0.0
        left += self._route_length([net.edge_index(x) for x in route[k + 1:]])
        return max(float(self._rest[i]) - left, 0.0)

    def _route_length(self, edges: Sequence[int]) -> float:
        return float(sum(self.net.edge_length[e] for e in edges))

    # ------------------------------------------------------------------ stepping
    def _step(self) -> list[str]:
        """One SUMO step (:meth:`SumoMover._step`); the teleports from SUMO's own total.

        In meso SUMO 1.28 never reports a teleport to ``getStartingTeleportNumber`` (0 while
        its log shows them), so the count is SUMO's statistic ``stats.teleports.total``.
        """
        arrived = super()._step()
        self.teleports = int(float(self.tc.simulation.getParameter("", "stats.teleports.total")))
        return arrived

    def advance(self, until: float) -> list[StopEvent]:
        """Step SUMO (1 s steps) up to ``until``; arrivals at route ends are the stops."""
        events: list[StopEvent] = []
        t0 = time.perf_counter()
        while self.time < until - 1e-9:
            for vid in self._step():
                i = self._index.get(vid)
                if i is not None:
                    ev = self._arrived(i)
                    if ev is not None:
                        events.append(ev)
        self.sumo_seconds += time.perf_counter() - t0
        events.sort(key=lambda ev: (ev.time, ev.vehicle))
        return events

    def _arrived(self, i: int) -> StopEvent | None:
        """Vehicle ``i`` reached the end of its route: its stop (or repositioning target)."""
        target, _ = self._target[i]
        self._out[i] = True
        self._dist[i] += self._odo0[i] + self._rest[i]
        self._odo0[i] = self._rest[i] = 0.0
        self._last_road[i] = target
        kind = self._arrival_kind(i)
        if kind is None:
            return None
        if kind == "stop" and self._legs[i]:
            nxt = self._legs[i].pop(0)
            try:
                self._insert(i, target, nxt, loop=False, last=not self._legs[i],
                             depart=self.time + self.dwell_s)
            except (self.tc.TraCIException, ValueError) as exc:
                self.errors += 1
                log.warning("t=%s: next leg of %s refused (%s)", self.time, self._ids[i], exc)
        return StopEvent(float(self.time), i, kind, target)

    # ------------------------------------------------------------------ plans
    def _insert(self, i: int, cur: int, target: int, *, loop: bool, last: bool,
                depart: float | None = None) -> None:
        """Insert vehicle ``i``, standing at the end of edge ``cur``, with a route to
        ``target``: on the start of the route's next edge (meso inserts a vehicle at the
        start of its first edge whatever the position asked for, so a route starting on
        ``cur`` would drive ``cur`` once more), or on ``cur`` if the route has no other."""
        net, vid = self.net, self._ids[i]
        edges = [cur, *self._leg(cur, target, loop)]
        self._n_insert += 1
        rid = f"rp_leg{i}_{self._n_insert}"
        self._call("route", "add", rid, [net.edge_ids[e] for e in (edges[1:] or edges)])
        pos = 0.0 if len(edges) > 1 else max(self._stop_pos(cur) - 0.1, 0.0)
        when = "now" if depart is None or depart <= self.time else str(depart)
        self._call("vehicle", "add", vid, rid, VTYPE, when, "best", str(pos), "0")
        self._call("vehicle", "setColor", vid, self._color[i])
        self._out[i] = False
        self._target[i] = (target, last)
        self._odo0[i] = 0.0
        self._rest[i] = self._route_length(edges[1:]) + (0.0 if len(edges) > 1 else 0.1)

    def _reroute(self, i: int, cur: int, target: int, *, loop: bool, last: bool) -> None:
        """New route from the current edge of a driving vehicle."""
        net, vid = self.net, self._ids[i]
        edges = [cur, *self._leg(cur, target, loop)]
        odo = self._odo0[i] + self._driven(i)
        length = float(net.edge_length[cur])
        here = length - self._pos(vid, length)
        self._call("vehicle", "setRoute", vid, [net.edge_ids[e] for e in edges])
        self._target[i] = (target, last)
        self._odo0[i] = odo
        self._rest[i] = here + self._route_length(edges[1:])

    def set_plan(self, vehicle: int, groups: Sequence[tuple[int, int]], reposition: int | None,
                 *, stops: Sequence[Any] = ()) -> None:
        """Apply a new plan: a route to the first stop group; the rest follow leg by leg."""
        t0 = time.perf_counter()
        i = vehicle
        cur, _, ok = self._where(i)
        targets = [e for e, _ in groups]
        if not targets and reposition is not None:
            targets = [int(reposition)]
        try:
            if not targets:  # an empty plan: stop at the end of the current edge
                if not self._out[i]:
                    self._reroute(i, cur, cur, loop=False, last=True)
                self._legs[i] = []
            elif self._out[i]:
                self._insert(i, cur, targets[0], loop=False, last=len(targets) == 1)
                self._legs[i] = targets[1:]
            else:
                self._reroute(
                    i, cur, targets[0], loop=not ok and targets[0] == cur, last=len(targets) == 1
                )
                self._legs[i] = targets[1:]
        except (self.tc.TraCIException, ValueError) as exc:
            self.errors += 1
            log.warning("t=%s: could not apply plan to %s (%s)", self.time, self._ids[i], exc)
            groups, reposition = (), None
            self._legs[i] = []
        self._pending[i] = len(groups)
        self._repos[i] = not groups and reposition is not None
        self.sumo_seconds += time.perf_counter() - t0

    def set_color(self, vehicle: int, state: VehicleColor) -> None:
        """Colour the vehicle by state (applied when it is next inserted if it is out)."""
        self._color[vehicle] = COLORS[state]
        if not self._out[vehicle]:
            self._call("vehicle", "setColor", self._ids[vehicle], COLORS[state])

    def distance_m(self) -> np.ndarray:
        """Odometer of every vehicle (m): finished routes plus the current one so far (route
        lengths and the mover's own positions, not SUMO's ``getDistance``)."""
        out = self._dist.copy()
        known = set(self.tc.vehicle.getIDList())
        for i, vid in enumerate(self._ids):
            if not self._out[i] and vid in known:
                out[i] += self._odo0[i] + self._driven(i)
        return out
