"""The SUMO adapter: the only module that talks to libsumo / traci.

Vehicles are plain SUMO vehicles under full dispatcher control (SPEC §8): every new plan is
applied with ``vehicle.setRoute`` (the dispatcher's path) and one ``vehicle.setStop`` per
stop group, the last one a parking stop that keeps the vehicle idle until the next plan.
Handled cases: a stop behind the vehicle or inside its braking distance on its current edge
(the route loops back to it), a re-plan while on a junction (the route starts at the next
edge), several stops on one edge (merged into one SUMO stop by :func:`group_stops`).
Pickup/drop-off times are read back from SUMO's own stop arrival times.

Every state-changing call is appended to ``commands.jsonl`` (time, call, arguments) so a run
can be replayed exactly, e.g. in sumo-gui.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ToolError
from ..network import RoadNetwork
from .base import COLORS, MoverStats, StopEvent, VehicleColor

log = logging.getLogger(__name__)

PARK_S = 1.0e7  # duration of the idle parking stop

#: ``sumo.outputs`` names -> (SUMO option, file written into the run directory). The file
#: names are fixed here, so a setting can never make SUMO write outside the run directory.
SUMO_OUTPUTS: dict[str, tuple[str, str]] = {
    "fcd": ("--fcd-output", "fcd.xml"),
    "emission": ("--emission-output", "emission.xml"),
    "summary": ("--summary-output", "sumo_summary.xml"),
    "edgedata": ("--edgedata-output", "edgedata.xml"),
    "lanedata": ("--lanedata-output", "lanedata.xml"),
    "vehroute": ("--vehroute-output", "vehroutes.xml"),
    "queue": ("--queue-output", "queue.xml"),
    "netstate": ("--netstate-dump", "netstate.xml"),
    "lanechange": ("--lanechange-output", "lanechange.xml"),
    "collision": ("--collision-output", "collisions.xml"),
    "statistic": ("--statistic-output", "statistics.xml"),
}


def output_args(out_dir: Path, names: Sequence[str]) -> list[str]:
    """SUMO options writing the outputs ``names`` (``sumo.outputs``) into ``out_dir``.

    Raises
    ------
    ValueError
        On a name that is not in :data:`SUMO_OUTPUTS`.
    """
    args: list[str] = []
    for name in names:
        if name not in SUMO_OUTPUTS:
            msg = f"sumo.outputs: unknown output {name!r}; known: {', '.join(SUMO_OUTPUTS)}"
            raise ValueError(msg)
        option, file_name = SUMO_OUTPUTS[name]
        args += [option, str(Path(out_dir) / file_name)]
    return args
VTYPE = "rp_taxi"


def sumo_module(*, gui: bool) -> Any:
    """SUMO's control API: ``traci`` (a sumo-gui subprocess) or ``libsumo`` (in-process).

    The only place the package imports either (the adapter and ``replay`` drive SUMO with it).
    """
    try:
        if gui:
            import traci as tc
        else:
            import libsumo as tc
    except ImportError as exc:
        what = "traci (sumo-gui)" if gui else "libsumo"
        msg = (f"{what} is not importable ({exc}); install SUMO's Python packages "
               "(pip install eclipse-sumo libsumo, same version), or run without SUMO with "
               "--set scenario.mover=python")
        raise ToolError(msg) from exc
    return tc


class SumoError(ToolError):
    """SUMO could not be started or refused a command the adapter cannot recover from."""


class SumoMover:
    """Drive the fleet in SUMO.

    Parameters
    ----------
    net
        The dispatcher's network (edge ids must match the SUMO net).
    sumocfg
        The scenario's SUMO configuration.
    out_dir
        Run directory (tripinfo, stop output, SUMO log and command log go there).
    dwell_s
        Stop duration at pickups and drop-offs.
    gui
        Use sumo-gui through traci instead of libsumo.
    extra_args
        More SUMO options.
    log_commands
        Write ``commands.jsonl``.
    seed
        SUMO's own ``--seed`` (the simulation derives it from the scenario seed).
    traffic_sample_s
        Measure edge travel times every this many simulated seconds for
        :meth:`edge_travel_times` (0: measure nothing, return the static times).
    traffic_memory
        Pseudo-traversals of the previous estimate in each new one (see :class:`_TrafficMeter`).
    """

    def __init__(
        self,
        net: RoadNetwork,
        sumocfg: Path,
        out_dir: Path,
        *,
        dwell_s: float = 0.0,
        gui: bool = False,
        extra_args: Sequence[str] = (),
        log_commands: bool = True,
        seed: int = 42,
        traffic_sample_s: float = 0.0,
        traffic_memory: float = 1.0,
    ) -> None:
        self.net = net
        self._traffic = _TrafficMeter(net, float(traffic_sample_s), memory=float(traffic_memory))
        self.sumocfg = Path(sumocfg)
        self.out_dir = Path(out_dir)
        self.dwell_s = float(dwell_s)
        self.gui = gui
        self.extra_args = list(extra_args)
        self.seed = int(seed)
        self.time = 0.0
        self.errors = 0
        self.router_fallbacks = 0
        self.collisions = 0
        self.teleports = 0
        self._ids: list[str] = []
        self._index: dict[str, int] = {}
        self._pending: list[int] = []  # stop groups not yet reached, per vehicle
        self._repos: list[bool] = []
        self._legs: list[list[int]] = []  # stop groups after the one SUMO knows, per vehicle
        self._target: list[tuple[int, bool]] = []  # (edge, is_last) of the stop SUMO knows
        self.reinserted = 0
        self._last_road: list[int] = []
        self._lane: dict[int, int] = {}
        self._pois: set[int] = set()
        self._log_file = (self.out_dir / "commands.jsonl").open("w") if log_commands else None
        self.sumo_seconds = 0.0
        self.tc = sumo_module(gui=gui)

    # ------------------------------------------------------------------ logging
    def _call(self, domain: str, method: str, *args: Any) -> Any:
        if self._log_file is not None:
            self._log_file.write(json.dumps([self.time, domain, method, list(args)]) + "\n")
        return getattr(getattr(self.tc, domain), method)(*args)

    # ------------------------------------------------------------------ start / stop
    def command(self) -> list[str]:
        """The SUMO command line used (:meth:`command_line` with this mover's settings)."""
        return self.command_line(self.sumocfg, self.out_dir, gui=self.gui, seed=self.seed,
                                 extra_args=self.extra_args)

    @staticmethod
    def command_line(sumocfg: Path, out_dir: Path, *, gui: bool = False, seed: int = 42,
                     extra_args: Sequence[str] = ()) -> list[str]:
        """The SUMO command line of a run of ``sumocfg`` writing its outputs into ``out_dir``.

        ``replay`` rebuilds a run's command line with it (no mover, no SUMO started).
        """
        import sumolib

        binary = sumolib.checkBinary("sumo-gui" if gui else "sumo")
        out = Path(out_dir)
        cmd = [
            binary, "-c", str(sumocfg),
            "--step-length", "1",
            "--tripinfo-output", str(out / "tripinfo.xml"),
            "--tripinfo-output.write-unfinished", "true",
            "--stop-output", str(out / "stops.xml"),
            "--log", str(out / "sumo.log"),
            "--no-step-log", "true",
            "--duration-log.disable", "true",
            "--seed", str(int(seed)),
            # a collision must not teleport a fleet vehicle past its stops (it is reported)
            "--collision.action", "warn",
        ]
        if gui:
            cmd += ["--start", "--quit-on-end"]
        return cmd + list(extra_args)

    def start(self, start_edges: Sequence[int]) -> None:
        """Start SUMO and park one vehicle at the end of each start edge."""
        import time

        t0 = self._start_sumo(start_edges)
        for i, e in enumerate(start_edges):
            eid = self.net.edge_ids[int(e)]
            self._call("route", "add", f"rp_start{i}", [eid])
            self._call("vehicle", "add", self._ids[i], f"rp_start{i}", VTYPE, "0", "best", "stop",
                       "0")
            self._park(i, int(e))
            self._call("vehicle", "setColor", self._ids[i], COLORS[VehicleColor.IDLE])
        self.sumo_seconds += time.perf_counter() - t0

    def _launch(self) -> None:
        """Start SUMO with :meth:`command` (every mover on SUMO: micro, meso, taxi device).

        Raises
        ------
        ToolError
            sumo-gui without a display (said at once, not after TraCI's retries).
        SumoError
            SUMO did not start (naming its log).
        """
        if self.gui:
            from ..display import require_display

            require_display("sumo-gui (--gui / sumo.gui = true)",
                            "run without --gui (headless, in-process libsumo)")
        try:
            self.tc.start(self.command())
        except Exception as exc:  # libsumo raises its own exception types
            msg = (f"SUMO failed to start with {self.sumocfg} ({exc}); see "
                   f"{self.out_dir / 'sumo.log'}")
            raise SumoError(msg) from exc

    def _start_sumo(self, start_edges: Sequence[int]) -> float:
        """Start SUMO, add the fleet's vehicle type and the per-vehicle bookkeeping.

        Shared by the micro and meso movers (each then puts its vehicles in). Returns the
        ``perf_counter`` at which SUMO had started (the adapter's time counts from there).
        """
        import time

        self._launch()
        t0 = time.perf_counter()
        self._call("vehicletype", "copy", "DEFAULT_VEHTYPE", VTYPE)
        self._call("vehicletype", "setSpeedDeviation", VTYPE, 0.0)
        self._call("vehicletype", "setImperfection", VTYPE, 0.0)
        self._init_fleet([f"rp{i}" for i in range(len(start_edges))], start_edges)
        return t0

    def _init_fleet(self, ids: Sequence[str], start_edges: Sequence[int]) -> None:
        """The per-vehicle bookkeeping of vehicles ``ids`` starting on ``start_edges``
        (shared by the micro, meso and taxi-device movers)."""
        n = len(start_edges)
        self._ids = list(ids)
        self._index = {v: i for i, v in enumerate(self._ids)}
        self._pending = [0] * n
        self._repos = [False] * n
        self._legs = [[] for _ in range(n)]
        self._target = [(int(e), True) for e in start_edges]
        self._last_road = [int(e) for e in start_edges]

    def stats(self) -> MoverStats:
        """The adapter's counters so far (the meso mover shares them)."""
        return MoverStats(errors=self.errors, teleports=self.teleports,
                          reinserted=self.reinserted, collisions=self.collisions,
                          router_fallbacks=self.router_fallbacks,
                          sumo_seconds=self.sumo_seconds)

    def close(self) -> None:
        """Close SUMO (writes tripinfo/stop outputs) and the command log."""
        try:
            self.tc.close()
        except Exception as exc:  # noqa: BLE001 - closed or crashed: outputs as far as they got
            log.warning("closing SUMO: %s", exc)
        if self._log_file is not None:
            self._log_file.close()
            self._log_file = None

    # ------------------------------------------------------------------ helpers
    def lane_index(self, edge: int) -> int:
        """Rightmost lane of ``edge`` that allows the fleet's class."""
        if edge not in self._lane:
            lanes = self.net.sumo_net().getEdge(self.net.edge_ids[edge]).getLanes()
            idx = next((k for k, ln in enumerate(lanes) if ln.allows("passenger")), 0)
            self._lane[edge] = idx
        return self._lane[edge]

    def _stop_pos(self, edge: int) -> float:
        return float(self.tc.lane.getLength(f"{self.net.edge_ids[edge]}_{self.lane_index(edge)}"))

    def _park(self, i: int, edge: int) -> None:
        eid = self.net.edge_ids[edge]
        self._call("vehicle", "setStop", self._ids[i], eid, self._stop_pos(edge),
                   self.lane_index(edge), PARK_S, 1)

    def _where(self, i: int) -> tuple[int, float, bool]:
        """(edge, offset_s, stop_here_ok) of vehicle ``i``."""
        tc, vid, net = self.tc, self._ids[i], self.net
        road = tc.vehicle.getRoadID(vid)
        if road.startswith(":") or not road:
            route = tc.vehicle.getRoute(vid)
            k = tc.vehicle.getRouteIndex(vid)
            if k < 0 or not route:  # not inserted yet (or parked off the lane): where it waits
                return self._last_road[i], 0.0, True
            road = route[min(k + 1, len(route) - 1)] if road.startswith(":") else route[k]
            e = net.edge_index(road)
            return e, float(net.edge_time[e]), True
        if not net.has_edge(road):
            return self._last_road[i], 0.0, True
        e = net.edge_index(road)
        self._last_road[i] = e
        length = float(net.edge_length[e]) or 1.0
        remaining = max(length - tc.vehicle.getLanePosition(vid), 0.0)
        speed = tc.vehicle.getSpeed(vid)
        brake = speed * speed / (2.0 * max(tc.vehicle.getDecel(vid), 0.1)) + 1.0
        ok = remaining >= brake or tc.vehicle.isStopped(vid)
        return e, float(net.edge_time[e]) * remaining / length, ok

    def _step(self) -> list[str]:
        """One SUMO step: the clock, teleport and collision counters; the ids that arrived."""
        tc = self.tc
        tc.simulationStep()
        self.time = tc.simulation.getTime()
        self.teleports += tc.simulation.getStartingTeleportNumber()
        self.collisions += tc.simulation.getCollidingVehiclesNumber()
        return tc.simulation.getArrivedIDList()

    def _arrival_kind(self, i: int) -> str | None:
        """What vehicle ``i`` reached: a planned ``"stop"``, its ``"reposition"`` target, or
        ``None`` (nothing pending: e.g. the initial parking stop); consumes the pending one."""
        if self._pending[i] > 0:
            self._pending[i] -= 1
            return "stop"
        if self._repos[i]:
            self._repos[i] = False
            return "reposition"
        return None

    # ------------------------------------------------------------------ protocol
    def advance(self, until: float) -> list[StopEvent]:
        """Step SUMO (1 s steps) up to ``until``; return the stop arrivals."""
        import time

        tc = self.tc
        events: list[StopEvent] = []
        t0 = time.perf_counter()
        while self.time < until - 1e-9:
            arrived = self._step()
            for vid in arrived:
                if vid in self._index:
                    self._reinsert(self._index[vid])
            self._traffic.step(tc, self.time, arrived)
            for vid in tc.simulation.getStopStartingVehiclesIDList():
                i = self._index.get(vid)
                if i is None:
                    continue
                kind = self._arrival_kind(i)
                if kind is None:
                    continue  # the initial parking stop
                cur = tc.vehicle.getStops(vid, 1)
                t_arr = cur[0].arrival if cur and cur[0].arrival >= 0 else self.time
                road = cur[0].lane.rsplit("_", 1)[0] if cur else tc.vehicle.getRoadID(vid)
                e = self.net.edge_index(road) if self.net.has_edge(road) else self._last_road[i]
                events.append(StopEvent(float(t_arr), i, kind, e))
                if kind == "stop" and self._legs[i]:
                    nxt = self._legs[i].pop(0)
                    try:
                        self._send(i, e, nxt, loop=False, last=not self._legs[i])
                    except (self.tc.TraCIException, ValueError) as exc:
                        self.errors += 1
                        log.warning("t=%s: next leg of %s refused (%s)", self.time, vid, exc)
        self.sumo_seconds += time.perf_counter() - t0
        events.sort(key=lambda ev: (ev.time, ev.vehicle))
        return events

    def positions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Current (edge, offset_s, stop_here_ok) of every vehicle."""
        n = len(self._ids)
        edge = np.empty(n, dtype=np.int64)
        off = np.empty(n)
        ok = np.empty(n, dtype=bool)
        for i in range(n):
            edge[i], off[i], ok[i] = self._where(i)
        return edge, off, ok

    def _leg(self, a: int, b: int, loop: bool) -> list[int]:
        """Edges after ``a`` up to and including ``b`` (a loop back to ``a`` if ``loop``)."""
        net = self.net
        if a == b and not loop:
            return []
        if a == b:
            nodes = net.node_path(int(net.edge_to[a]), int(net.edge_from[a]))
            leg = [*net.node_path_edges(nodes), a]
        else:
            leg = net.path_edges(a, b)
        prev = a
        for e in leg:
            if not net.turn_allowed(prev, e):
                self.router_fallbacks += 1
                # logged: SUMO's router keeps state across queries, so a replay asks the same
                found = self._call("simulation", "findRoute", net.edge_ids[a],
                                   net.edge_ids[b]).edges
                if len(found) < 2 and a != b:
                    msg = f"SUMO finds no route {net.edge_ids[a]} -> {net.edge_ids[b]}"
                    raise self.tc.TraCIException(msg)
                return [net.edge_index(x) for x in found[1:]]
            prev = e
        return leg

    def set_plan(self, vehicle: int, groups: Sequence[tuple[int, int]], reposition: int | None,
                 *, stops: Sequence[Any] = ()) -> None:
        """Apply a new plan: a route to the first stop group; the rest follow leg by leg.

        SUMO binds a stop to the first occurrence of its edge on the remaining route, even
        one before the previous stop, so only the next stop group is ever given to SUMO; the
        adapter sends the next leg when the vehicle arrives (see :meth:`advance`).
        """
        import time

        t0 = time.perf_counter()
        tc, vid = self.tc, self._ids[vehicle]
        cur, _, ok = self._where(vehicle)
        targets = [e for e, _ in groups]
        if not targets:
            targets = [int(reposition)] if reposition is not None else [cur]
        try:
            if tc.vehicle.isStopped(vid):
                self._call("vehicle", "resume", vid)
            for _ in range(len(tc.vehicle.getStops(vid))):
                self._call("vehicle", "replaceStop", vid, 0, "")
            self._send(vehicle, cur, targets[0], loop=not ok and targets[0] == cur,
                       last=len(targets) == 1)
            self._legs[vehicle] = targets[1:]
        except (self.tc.TraCIException, ValueError) as exc:
            self.errors += 1
            log.warning("t=%s: could not apply plan to %s (%s); parking it", self.time, vid, exc)
            self._recover(vehicle)
            groups, reposition = (), None
            self._legs[vehicle] = []
        self._pending[vehicle] = len(groups)
        self._repos[vehicle] = not groups and reposition is not None
        self.sumo_seconds += time.perf_counter() - t0

    def _send(self, vehicle: int, cur: int, target: int, *, loop: bool, last: bool) -> None:
        """Route ``vehicle`` from edge ``cur`` to a stop at the end of ``target``."""
        net, vid = self.net, self._ids[vehicle]
        self._target[vehicle] = (target, last)
        edges = [cur, *self._leg(cur, target, loop)]
        self._last_road[vehicle] = edges[-1]  # where it is if it ever leaves the net
        self._call("vehicle", "setRoute", vid, [net.edge_ids[e] for e in edges])
        self._call("vehicle", "setStop", vid, net.edge_ids[target], self._stop_pos(target),
                   self.lane_index(target), PARK_S if last else self.dwell_s, 1 if last else 0)

    def _reinsert(self, i: int) -> None:
        """Put back a vehicle that left the network (e.g. teleported past its last stop)."""
        vid = self._ids[i]
        self.reinserted += 1
        where = self._last_road[i]  # end of the last route given: where it arrived
        log.warning("t=%s: %s left the network at %s; re-inserted there",
                    self.time, vid, self.net.edge_ids[where])
        rid = f"rp_back{i}_{self.reinserted}"
        self._call("route", "add", rid, [self.net.edge_ids[where]])
        self._call("vehicle", "add", vid, rid, VTYPE, "now", "best", "base", "0")
        target, last = self._target[i]
        try:
            self._send(i, where, target, loop=False, last=last)
        except (self.tc.TraCIException, ValueError) as exc:
            self.errors += 1
            log.warning("t=%s: could not re-route %s (%s)", self.time, vid, exc)
            self._park(i, where)

    def _recover(self, vehicle: int) -> None:
        """After a refused plan, park the vehicle where it is so it never leaves the net."""
        tc, vid = self.tc, self._ids[vehicle]
        try:
            for _ in range(len(tc.vehicle.getStops(vid))):
                self._call("vehicle", "replaceStop", vid, 0, "")
            route = tc.vehicle.getRoute(vid)
            last = self.net.edge_index(route[-1])
            self._park(vehicle, last)
        except (self.tc.TraCIException, KeyError) as exc:
            log.warning("t=%s: could not park %s (%s)", self.time, vid, exc)

    def committed(self) -> dict[int, int]:
        """Nothing is committed: every plan can be replaced (plain vehicles, SPEC §8)."""
        return {}

    def reject(self, request: int) -> None:
        """Nothing to remove (requests are not SUMO objects here)."""

    def set_color(self, vehicle: int, state: VehicleColor) -> None:
        """Colour the vehicle by state."""
        self._call("vehicle", "setColor", self._ids[vehicle], COLORS[state])

    def mark_request(self, request: int, edge: int, show: bool) -> None:
        """Add or remove a POI at a waiting request's origin."""
        pid = f"req{request}"
        if show and request not in self._pois:
            lane = f"{self.net.edge_ids[edge]}_{self.lane_index(edge)}"
            x, y = self.tc.simulation.convert2D(self.net.edge_ids[edge], self._stop_pos(edge),
                                                self.lane_index(edge))
            del lane
            self._call("poi", "add", pid, x, y, (255, 0, 0, 255), "request", 5)
            self._pois.add(request)
        elif not show and request in self._pois:
            self._call("poi", "remove", pid)
            self._pois.discard(request)

    def edge_travel_times(self) -> np.ndarray:
        """Edge travel times measured in SUMO since the previous call (see :class:`_TrafficMeter`).

        The same times become SUMO's router weights (``edge.adaptTraveltime``), so the routes
        SUMO finds around a turn the matrix does not know use them too (logged in
        ``commands.jsonl`` like every state-changing call, so a replay routes the same).
        """
        est = self._traffic.collect()
        if self._traffic.sample_s > 0:
            for e, eid in enumerate(self.net.edge_ids):
                self._call("edge", "adaptTraveltime", eid, float(est[e]))
        return est

    def distance_m(self) -> np.ndarray:
        """Odometer of every vehicle (m)."""
        known = set(self.tc.vehicle.getIDList())
        return np.array([max(self.tc.vehicle.getDistance(v), 0.0) if v in known else 0.0
                         for v in self._ids])


class _TrafficMeter:
    """Measured edge travel times from every vehicle in the simulation (fleet and background).

    Every ``sample_s`` seconds each moving vehicle adds ``sample_s`` vehicle-seconds and
    ``speed * sample_s`` vehicle-metres to the edge it is on (stopped vehicles, e.g. parked
    taxis or buses at a stop, are left out). Seconds on a junction's internal lanes are added
    to the normal edge the vehicle came from, so an edge's time includes crossing the junction
    at its end (waiting at a red light happens on the edge itself). With ``P = metres /
    length`` the number of traversals, the interval's mean traversal time is ``seconds / P``
    (SUMO's edgeData ``traveltime`` definition, junction time added). It is shrunk towards
    the previous estimate by ``memory`` pseudo-traversals (``network.traffic_memory``,
    default 1), ``(seconds + memory * prev) / (P + memory)``, so an edge nobody drove keeps
    its previous time (the static time at the start); a larger memory smooths the noise of
    short intervals (a queue at a red light) at the price of following changes more slowly.
    """

    def __init__(self, net: RoadNetwork | None, sample_s: float, *, memory: float = 1.0) -> None:
        if not memory > 0:
            msg = f"traffic memory must be > 0, got {memory!r}"
            raise ValueError(msg)
        self.net = net  # (None when the adapter only builds a command line, e.g. for replay)
        self.sample_s = sample_s
        self.memory = memory
        self.estimate = np.zeros(0)
        self.seconds = np.zeros(0)
        self.metres = np.zeros(0)
        self.last_edge: dict[str, int] = {}
        self.samples = 0
        if net is not None:
            self.estimate = np.array(net.edge_time, dtype=np.float64)
            self.length = np.maximum(np.asarray(net.edge_length, dtype=np.float64), 0.1)
            self.seconds = np.zeros(net.n_edges)
            self.metres = np.zeros(net.n_edges)

    def step(self, tc: Any, now: float, arrived: Sequence[str]) -> None:
        """Sample after a simulation step (every ``sample_s`` s)."""
        if self.sample_s <= 0 or self.net is None:
            return
        for vid in arrived:
            self.last_edge.pop(vid, None)
        if now % self.sample_s > 1e-6:
            return
        self.samples += 1
        dt, net, last = self.sample_s, self.net, self.last_edge
        veh = tc.vehicle
        for vid in veh.getIDList():
            road = veh.getRoadID(vid)
            if not road:
                continue
            if road.startswith(":"):
                e = last.get(vid)
                if e is not None:
                    self.seconds[e] += dt
                continue
            e = net._edge_index.get(road)
            if e is None:
                continue
            last[vid] = e
            if veh.isStopped(vid):
                continue
            self.seconds[e] += dt
            self.metres[e] += veh.getSpeed(vid) * dt

    def collect(self) -> np.ndarray:
        """The current estimate; starts a new interval."""
        if self.net is None:
            return self.estimate.copy()
        passes = self.metres / self.length
        k = self.memory
        self.estimate = (self.seconds + k * self.estimate) / (passes + k)
        self.estimate = np.maximum(self.estimate, 1e-3)
        self.seconds[:] = 0.0
        self.metres[:] = 0.0
        return self.estimate.copy()
