"""Pure-Python mover: vehicles follow matrix shortest paths with the matrix's edge times.

This is the paper's static-travel-time setting, and a fast way to test or benchmark a
dispatcher without SUMO. A vehicle on edge ``e`` always finishes ``e`` before turning onto
a new route (as in SUMO), so its state is exactly the ``(edge, offset)`` the dispatcher uses.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..network import RoadNetwork
from .base import MoverStats, StopEvent, VehicleColor


@dataclass(slots=True)
class _Seg:
    edge: int
    t_start: float
    t_end: float
    length: float
    kind: str | None = None  # "stop" | "reposition" | None


@dataclass
class _Veh:
    segs: list[_Seg] = field(default_factory=list)
    idx: int = 0
    parked_edge: int = -1


class PythonMover:
    """Moves vehicles along shortest paths of the dispatcher's matrix.

    Parameters
    ----------
    net
        Road network.
    dwell_s
        Seconds a vehicle stands at each stop group.
    """

    def __init__(self, net: RoadNetwork, dwell_s: float = 0.0) -> None:
        self.net = net
        self.dwell_s = float(dwell_s)
        self._static_time = np.array(net.edge_time, dtype=np.float64)  # what it drives
        self.time = 0.0
        self._veh: list[_Veh] = []
        self._dist: np.ndarray = np.zeros(0)
        self._heap: list[tuple[float, int, int]] = []  # (t_end, vehicle, plan version)
        self._version: list[int] = []

    # ------------------------------------------------------------------ protocol
    def start(self, start_edges: Sequence[int]) -> None:
        """Park vehicle ``i`` at the end of ``start_edges[i]``."""
        self._veh = [_Veh(parked_edge=int(e)) for e in start_edges]
        self._dist = np.zeros(len(start_edges))
        self._version = [0] * len(start_edges)

    def _current(self, v: _Veh) -> _Seg | None:
        return v.segs[v.idx] if v.idx < len(v.segs) else None

    def advance(self, until: float) -> list[StopEvent]:
        """Move to ``until`` and return the stop arrivals on the way."""
        events: list[StopEvent] = []
        heap = self._heap
        while heap and heap[0][0] <= until:
            _t, vid, ver = heapq.heappop(heap)
            if ver != self._version[vid]:
                continue
            v = self._veh[vid]
            seg = v.segs[v.idx]
            self._dist[vid] += seg.length
            v.idx += 1
            if seg.kind is not None:
                events.append(StopEvent(seg.t_end, vid, seg.kind, seg.edge))
            nxt = self._current(v)
            if nxt is None:
                v.parked_edge = seg.edge
                v.segs = []
                v.idx = 0
            else:
                heapq.heappush(heap, (nxt.t_end, vid, ver))
        self.time = float(until)
        events.sort(key=lambda e: (e.time, e.vehicle))
        return events

    def positions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Edge, seconds to its end, and ``stop_here_ok`` (always True here)."""
        n = len(self._veh)
        edge = np.empty(n, dtype=np.int64)
        off = np.zeros(n)
        for i, v in enumerate(self._veh):
            seg = self._current(v)
            if seg is None:
                edge[i] = v.parked_edge
            else:
                edge[i] = seg.edge
                off[i] = max(seg.t_end - self.time, 0.0)
        return edge, off, np.ones(n, dtype=bool)

    def set_plan(self, vehicle: int, groups: Sequence[tuple[int, int]], reposition: int | None,
                 *, stops: Sequence[Any] = ()) -> None:
        """Replace the route of ``vehicle`` by one through ``groups`` (or to ``reposition``)."""
        net = self.net
        v = self._veh[vehicle]
        now = self.time
        seg = self._current(v)
        if seg is None:
            cur, t = v.parked_edge, now
            segs: list[_Seg] = []
        else:
            # count the part of the current edge already driven; finish the edge first
            done = (now - seg.t_start) / max(seg.t_end - seg.t_start, 1e-9)
            self._dist[vehicle] += seg.length * min(max(done, 0.0), 1.0)
            cur, t = seg.edge, seg.t_end
            segs = [_Seg(cur, now, t, seg.length * (1 - min(max(done, 0.0), 1.0)))]
        targets = [(e, "stop") for e, _ in groups]
        if not targets and reposition is not None:
            targets = [(int(reposition), "reposition")]
        for target, kind in targets:
            if target == cur:
                if segs:
                    segs[-1].kind = kind
                else:
                    segs.append(_Seg(cur, t, t, 0.0, kind))
            else:
                for e in net.path_edges(cur, target):
                    dt = float(self._static_time[e])
                    segs.append(_Seg(e, t, t + dt, float(net.edge_length[e])))
                    t += dt
                segs[-1].kind = kind
                cur = target
            if kind == "stop" and self.dwell_s > 0:
                segs.append(_Seg(cur, t, t + self.dwell_s, 0.0))
                t += self.dwell_s
        if seg is None:
            v.parked_edge = cur
        v.segs, v.idx = segs, 0
        self._version[vehicle] += 1
        if segs:
            heapq.heappush(self._heap, (segs[0].t_end, vehicle, self._version[vehicle]))

    def set_color(self, vehicle: int, state: VehicleColor) -> None:
        """Nothing is drawn."""

    def committed(self) -> dict[int, int]:
        """Nothing is committed: every plan can be replaced."""
        return {}

    def reject(self, request: int) -> None:
        """Nothing to remove (requests are not simulated)."""

    def mark_request(self, request: int, edge: int, show: bool) -> None:
        """Nothing is drawn."""

    def distance_m(self) -> np.ndarray:
        """Distance driven per vehicle (m)."""
        return self._dist.copy()

    def edge_travel_times(self) -> np.ndarray:
        """The static edge times it drives (there is no traffic to measure)."""
        return self._static_time.copy()

    def stats(self) -> MoverStats:
        """Nothing to count: no SUMO behind this mover."""
        return MoverStats()

    def close(self) -> None:
        """Nothing to flush."""
