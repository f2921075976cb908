"""The simulation loop: requests' lifecycle, epochs, dispatching, outputs.

The simulation owns the requests (who serves them, when they are picked up and dropped
off); a :class:`~sumo_ridepool.movers.base.Mover` moves the vehicles; a dispatcher decides
every δ from a plain :class:`~sumo_ridepool.model.Snapshot`. Every request ends served,
rejected, or open at the end of the run, and every input row is either a request or a
counted refused row. The run is put together by :mod:`sumo_ridepool.compose` (files,
network, requests, vehicles, dispatcher, mover); this module only runs the loop.
"""

from __future__ import annotations

import logging
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from .callbacks import RunCallbacks
from .config import Scenario
from .model import DispatchResult, Request, Snapshot, Stop, StopKind, VehicleState
from .movers.base import Mover, StopEvent, VehicleColor, group_stops
from .network import RoadNetwork
from .outputs import EpochWriter, onboard_profile, summarize, write_json, write_table

if TYPE_CHECKING:  # the loop gets its inputs from the composition root (compose.py)
    from .requests import RequestTable

log = logging.getLogger(__name__)

FUTURE, WAITING, ASSIGNED, ONBOARD, SERVED, REJECTED, OPEN = range(7)
STATUS = {FUTURE: "open", WAITING: "open", ASSIGNED: "open", ONBOARD: "open",
          SERVED: "served", REJECTED: "rejected", OPEN: "open"}
TIMING_KEYS = ("wall_s", "sumo_s", "dispatch_s", "setup_s")
#: kinds of repositioning move counted apart (towards rejected origins; anticipation)
MOVE_KINDS = ("rebalance", "anticipatory")
#: dispatcher stats summed over the epochs into summary.json: how often a deterministic budget
#: cut the search and how often the wall-clock safety net or a fallback was used (0 = never)
BUDGET_STATS = ("ilp_time_limit_hits", "ilp_node_limit_hits", "ilp_fallbacks",
                "ilp_column_budget_hits", "trip_budget_hits", "trip_candidates_dropped",
                "trip_cap_hits", "rv_reach_dropped")


class DispatchError(RuntimeError):
    """A dispatcher returned plans that break the contract of ``DispatchResult``."""


class RunInterrupted(KeyboardInterrupt):
    """The run got SIGTERM or SIGHUP (handled like SIGINT: outputs flushed,
    ``status = interrupted``)."""


#: Signals that stop a run like Ctrl-C: SIGINT, SIGTERM (kill) and SIGHUP (terminal closed).
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP")
                     if hasattr(signal, name))


@contextmanager
def interrupt_on_signals() -> Iterator[None]:
    """While the block runs (setup), a stop signal raises :class:`RunInterrupted` at once.

    Only in the main thread (elsewhere signals cannot be handled); the previous handlers
    are restored afterwards.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def _raise(signum: int, frame: Any) -> None:
        msg = f"signal {signum} during setup"
        raise RunInterrupted(msg)

    old = {sig: signal.signal(sig, _raise) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


@dataclass
class _Vehicle:
    capacity: int
    plan: list[Stop] = field(default_factory=list)
    onboard: list[int] = field(default_factory=list)
    load: int = 0
    repositioning: bool = False
    target: int | None = None  # edge of the repositioning move being driven (bookkeeping)
    kind: str = "rebalance"  # kind of that move ("rebalance" or "anticipatory")
    repos_s: dict[str, float] = field(default_factory=dict)  # repositioning seconds by kind
    state: VehicleColor = VehicleColor.IDLE
    since: float = 0.0
    acc: np.ndarray = field(default_factory=lambda: np.zeros(4))


@dataclass(frozen=True)
class RunParts:
    """The loop's collaborators, built by the composition root (:mod:`sumo_ridepool.compose`).

    Attributes
    ----------
    net
        The dispatcher's road network.
    table
        The loaded request table (accepted and refused rows).
    start_edges
        Start edge (index into ``net``) of every vehicle; one per vehicle, at least one.
    dispatcher
        Decides every δ from a :class:`~sumo_ridepool.model.Snapshot`.
    mover
        Moves the vehicles (:class:`~sumo_ridepool.movers.base.Mover`).
    callbacks
        Told to write its outputs and summary entries at every flush (default: no-op).
    replay_sumocfg
        Replay ``.sumocfg`` relative to the run directory (SUMO movers), recorded in the
        summary; ``None`` for movers that cannot be replayed.
    sumo_inputs_sha256
        ``{file: sha256}`` of the run's ``sumo_inputs/`` (recorded in the summary, checked
        by replay), ``None`` without them.

    Raises
    ------
    ValueError
        If ``start_edges`` is empty, not one-dimensional or names an edge ``net`` lacks.
    """

    net: RoadNetwork
    table: RequestTable
    start_edges: np.ndarray
    dispatcher: Any
    mover: Mover
    callbacks: RunCallbacks = field(default_factory=RunCallbacks)
    replay_sumocfg: Path | None = None
    sumo_inputs_sha256: dict[str, str] | None = None

    def __post_init__(self) -> None:
        edges = np.asarray(self.start_edges, dtype=np.int64)
        if edges.ndim != 1 or len(edges) == 0:
            msg = ("start_edges must be a non-empty 1-D array of edge indices, got shape "
                   f"{edges.shape}")
            raise ValueError(msg)
        bad = (edges < 0) | (edges >= self.net.n_edges)
        if bad.any():
            msg = (f"start_edges: vehicle {int(np.flatnonzero(bad)[0])} starts on edge index "
                   f"{int(edges[bad][0])}, the network has {self.net.n_edges} edges")
            raise ValueError(msg)
        object.__setattr__(self, "start_edges", edges)
        if self.callbacks is None:
            object.__setattr__(self, "callbacks", RunCallbacks())


class Simulation:
    """One run of a scenario: the loop over epochs, given every piece it needs.

    Built by :func:`sumo_ridepool.compose.build_simulation` (the composition root), which
    claims the run directory, prepares and loads the inputs and builds dispatcher and mover.

    Parameters
    ----------
    scn
        The loaded scenario (its settings).
    out_dir
        Run directory (claimed: ``lock`` is held).
    parts
        Network, requests, start edges, dispatcher, mover, callbacks (:class:`RunParts`).
    lock
        The run directory's lock; released when :meth:`run` ends.
    progress
        Show a progress bar.
    started
        ``time.perf_counter()`` when the setup began (``setup_s``, ``wall_s``).
    """

    def __init__(
        self,
        scn: Scenario,
        out_dir: Path,
        parts: RunParts,
        *,
        lock: Any,
        progress: bool = True,
        started: float | None = None,
    ) -> None:
        self.t_wall0 = time.perf_counter() if started is None else float(started)
        self.scn = scn
        self.out = Path(out_dir)
        self.lock = lock
        self.progress = progress
        self.status = "running"
        self._stopping = False  # writing the final outputs: further signals are ignored
        self._signal: int | None = None  # SIGINT/SIGTERM noted, acted on at the next safe point
        self.error = ""
        self.settings = st = scn.st
        self.net = parts.net
        c = st.constraints
        self.delta, self.omega_w, self.omega_d = c.delta_s, c.omega_w_s, c.omega_d_s
        self.horizon = st.scenario.horizon_s
        self.t_end = self.horizon + st.scenario.drain_s
        self.costs = st.costs
        self.table = parts.table
        self.sumo_seed = sumo_seed(st.scenario.seed)
        from .version import code_version

        self.code = code_version()  # summary.json: package version, commit, dirty flag
        self.start_edges = parts.start_edges
        self.callbacks = parts.callbacks
        self.dispatcher = parts.dispatcher
        self.mover = parts.mover
        self.replay_sumocfg = parts.replay_sumocfg
        self.sumo_inputs_sha256 = parts.sumo_inputs_sha256
        self.t_stop = 0.0
        self._dist: np.ndarray | None = None  # odometers, read once when the run ends
        self.commands_logged: int | None = None
        self.commands_sha256: str | None = None
        self.update_every = st.network.update_every_epochs  # traffic-aware times (traffic.py)
        self.traffic_updates, self.traffic_update_s = 0, 0.0
        self.draw = st.sumo.draw_requests or st.sumo.gui
        self._last_summary: dict[str, Any] = setup_summary(scn, "running")
        self._init_records()
        self.setup_s = time.perf_counter() - self.t_wall0

    # ------------------------------------------------------------------ records
    def _init_records(self) -> None:
        acc = self.table.accepted
        n = len(acc)
        self.n_req = n
        self.r_time = acc["time_s"].to_numpy(float)
        self.r_orig = acc["origin"].to_numpy(np.int64)
        self.r_dest = acc["destination"].to_numpy(np.int64)
        self.r_pax = acc["passengers"].to_numpy(np.int64)
        self.r_direct = acc["direct_s"].to_numpy(float)
        self.r_status = np.full(n, FUTURE, dtype=np.int8)
        self.r_assigned = np.full(n, np.nan)
        self.r_pickup = np.full(n, np.nan)
        self.r_dropoff = np.full(n, np.nan)
        self.r_vehicle = np.full(n, -1, dtype=np.int64)
        self.r_reason = np.full(n, "", dtype=object)
        self.r_reason_gap = np.full(n, np.nan)
        self.requests: dict[int, Request] = {}
        self.next_release = 0
        cap = self.settings.fleet.capacity
        self.veh = [_Vehicle(cap) for _ in range(len(self.start_edges))]
        self.counters = {"capacity_violations": 0, "dropped_by_dispatcher": 0,
                         "stop_edge_mismatch": 0, "double_assignment": 0}
        #: distinct repositioning moves (an idle vehicle sent off) and re-targets (a vehicle
        #: still driving a move sent elsewhere), over the run and in the current epoch
        self.moves = {"reposition_moves": 0, "reposition_retargets": 0,
                      **{f"reposition_{what}_{kind}": 0 for what in ("moves", "retargets")
                         for kind in MOVE_KINDS}}
        self.epoch_moves = dict(self.moves)
        self.epochs = EpochWriter(self.out / "epochs.parquet")
        self.ilp = {"ilp_epochs": 0, "ilp_fallbacks": 0, "ilp_not_optimal": 0}
        self.positions_rows: list[pd.DataFrame] = []
        self.dispatch_s = 0.0
        self.cum_rejected = 0
        self.budget_counts = dict.fromkeys(BUDGET_STATS, 0)

    def _request(self, i: int) -> Request:
        r = self.requests.get(i)
        if r is None:
            t = float(self.r_time[i])
            r = Request(i, t, int(self.r_orig[i]), int(self.r_dest[i]), int(self.r_pax[i]),
                        float(self.r_direct[i]), t + self.omega_w,
                        t + float(self.r_direct[i]) + self.omega_d, self.costs.ilp_penalty)
            self.requests[i] = r
        return r

    def _touch(self, v: int, t: float) -> None:
        """Account time in the vehicle's current state up to ``t`` and refresh the state."""
        veh = self.veh[v]
        veh.acc[int(veh.state)] += max(t - veh.since, 0.0)
        if veh.state == VehicleColor.REPOSITIONING:
            veh.repos_s[veh.kind] = veh.repos_s.get(veh.kind, 0.0) + max(t - veh.since, 0.0)
        veh.since = t
        if veh.repositioning:
            state = VehicleColor.REPOSITIONING
        elif veh.load > 0:
            state = VehicleColor.OCCUPIED
        elif veh.plan:
            state = VehicleColor.TO_PICKUP
        else:
            state = VehicleColor.IDLE
        if state != veh.state:
            veh.state = state
            self.mover.set_color(v, state)

    # ------------------------------------------------------------------ events
    def _on_event(self, ev: StopEvent) -> None:
        veh = self.veh[ev.vehicle]
        if ev.kind == "reposition":
            self._touch(ev.vehicle, ev.time)
            veh.repositioning = False
            veh.target = None
            self._touch(ev.vehicle, ev.time)
            return
        groups = group_stops(veh.plan)
        if not groups:
            log.warning("t=%s: vehicle %s reported a stop with no plan", ev.time, ev.vehicle)
            return
        edge, count = groups[0]
        if ev.count:  # the mover reports single stops (taxi device)
            count = min(ev.count, len(veh.plan))
            edge = veh.plan[0].edge
        if edge != ev.edge:
            self.counters["stop_edge_mismatch"] += 1
        self._touch(ev.vehicle, ev.time)
        done, veh.plan = veh.plan[:count], veh.plan[count:]
        for s in done:
            i = s.request
            if s.kind == StopKind.PICKUP:
                self.r_status[i] = ONBOARD
                self.r_pickup[i] = ev.time
                veh.onboard.append(i)
                veh.load += int(self.r_pax[i])
                if veh.load > veh.capacity:
                    self.counters["capacity_violations"] += 1
                if self.draw:
                    self.mover.mark_request(i, int(self.r_orig[i]), False)
            else:
                self.r_status[i] = SERVED
                self.r_dropoff[i] = ev.time
                veh.onboard.remove(i)
                veh.load -= int(self.r_pax[i])
                self.requests.pop(i, None)
        self._touch(ev.vehicle, ev.time)

    # ------------------------------------------------------------------ epoch
    def _release(self, t: float) -> list[int]:
        new = []
        while self.next_release < self.n_req and self.r_time[self.next_release] < t:
            i = self.next_release
            self.r_status[i] = WAITING
            new.append(i)
            if self.draw:
                self.mover.mark_request(i, int(self.r_orig[i]), True)
            self.next_release += 1
        return new

    def snapshot(self, t: float, new: list[int]) -> Snapshot:
        """The plain state handed to the dispatcher."""
        edge, off, ok = self.mover.positions()
        eto = self.net.edge_to
        vehicles = [
            VehicleState(v, veh.capacity, int(edge[v]), float(off[v]), bool(ok[v]),
                         int(eto[edge[v]]), tuple(veh.onboard), tuple(veh.plan), veh.load)
            for v, veh in enumerate(self.veh)
        ]
        live = np.flatnonzero((self.r_status == WAITING) | (self.r_status == ASSIGNED)
                              | (self.r_status == ONBOARD))
        requests = {int(i): self._request(int(i)) for i in live}
        assigned = {int(i): int(self.r_vehicle[i]) for i in live if self.r_status[i] == ASSIGNED}
        pickup = {int(i): float(self.r_pickup[i]) for i in live if self.r_status[i] == ONBOARD}
        committed = {int(i): int(v) for i, v in self.mover.committed().items()
                     if int(i) in assigned}
        return Snapshot(t, vehicles, requests, list(new), assigned, pickup, committed)

    def _validate(self, snap: Snapshot, res: DispatchResult) -> dict[int, list[Stop]]:
        plans: dict[int, list[Stop]] = {v: list(veh.plan) for v, veh in enumerate(self.veh)}
        for v, route in res.routes.items():
            if not 0 <= v < len(self.veh):
                msg = f"t={snap.time}: route for unknown vehicle {v}"
                raise DispatchError(msg)
            plans[v] = list(route)
        owner: dict[int, int] = {}
        for v, stops in plans.items():
            seen_pickup: set[int] = set()
            for s in stops:
                if s.request not in snap.requests:
                    msg = f"t={snap.time}: vehicle {v} plans request {s.request} that is not live"
                    raise DispatchError(msg)
                if owner.setdefault(s.request, v) != v:
                    self.counters["double_assignment"] += 1
                    msg = (f"t={snap.time}: request {s.request} planned in vehicles "
                           f"{owner[s.request]} and {v}")
                    raise DispatchError(msg)
                if s.kind == StopKind.PICKUP:
                    if self.r_status[s.request] == ONBOARD:
                        msg = f"t={snap.time}: vehicle {v} picks up on-board request {s.request}"
                        raise DispatchError(msg)
                    seen_pickup.add(s.request)
                elif self.r_status[s.request] != ONBOARD and s.request not in seen_pickup:
                    msg = f"t={snap.time}: vehicle {v} drops off {s.request} before picking it up"
                    raise DispatchError(msg)
            for i in self.veh[v].onboard:
                if not any(s.request == i and s.kind == StopKind.DROPOFF for s in stops):
                    msg = f"t={snap.time}: vehicle {v} plan drops on-board request {i}"
                    raise DispatchError(msg)
        _check_committed(snap, owner)
        for i in res.rejected:
            if i in owner:
                msg = f"t={snap.time}: request {i} both rejected and planned in vehicle {owner[i]}"
                raise DispatchError(msg)
        return plans

    def _apply(self, snap: Snapshot, res: DispatchResult) -> int:
        t = snap.time
        plans = self._validate(snap, res)
        owner = {s.request: v for v, stops in plans.items() for s in stops}
        rejected = set(res.rejected)
        n_rej = 0
        for i in snap.requests:
            st = self.r_status[i]
            if st not in (WAITING, ASSIGNED):
                continue
            if i in owner:
                self.r_status[i] = ASSIGNED
                self.r_vehicle[i] = owner[i]
                if np.isnan(self.r_assigned[i]):
                    self.r_assigned[i] = t
                continue
            if i in rejected:
                default = "no_feasible_assignment" if st == WAITING else "rejected_on_reassignment"
                self.r_reason[i] = res.reasons.get(i, default)
                self.r_reason_gap[i] = res.reason_gap_usd.get(i, np.nan)
            else:
                self.counters["dropped_by_dispatcher"] += 1
                self.r_reason[i] = "dropped_by_dispatcher"
                log.warning("t=%s: request %s neither planned nor rejected: rejected", t, i)
            self.r_status[i] = REJECTED
            self.r_vehicle[i] = -1
            self.requests.pop(i, None)
            self.mover.reject(i)
            n_rej += 1
            if self.draw:
                self.mover.mark_request(i, int(self.r_orig[i]), False)
        self.cum_rejected += n_rej
        self.epoch_moves = dict.fromkeys(self.moves, 0)
        for v, stops in plans.items():
            veh = self.veh[v]
            repos = res.reposition.get(v)
            if stops != veh.plan or (repos is not None and not stops):
                self._touch(v, t)
                self._count_move(veh, None if stops else repos,
                                 res.reposition_kind.get(v, "rebalance"))
                veh.plan = stops
                veh.repositioning = repos is not None and not stops
                veh.target = repos if veh.repositioning else None
                if veh.repositioning:
                    veh.kind = res.reposition_kind.get(v, "rebalance")
                self.mover.set_plan(v, group_stops(stops), repos if veh.repositioning else None,
                                    stops=tuple(stops))
                self._touch(v, t)
        for key, n in self.epoch_moves.items():
            self.moves[key] += n
        return n_rej

    def _count_move(self, veh: _Vehicle, target: int | None, kind: str = "rebalance") -> None:
        """Count a repositioning order: a new move, a re-target, or the same move again (in
        total and by ``kind``, "rebalance" or "anticipatory")."""
        if target is None:
            return
        kind = kind if kind in MOVE_KINDS else "rebalance"
        if not veh.repositioning:
            self.epoch_moves["reposition_moves"] += 1
            self.epoch_moves[f"reposition_moves_{kind}"] += 1
        elif veh.target != target:
            self.epoch_moves["reposition_retargets"] += 1
            self.epoch_moves[f"reposition_retargets_{kind}"] += 1

    # ------------------------------------------------------------------ run
    def run(self) -> dict[str, Any]:
        """Run to the end; write every output; return the summary.

        SIGINT, SIGTERM and SIGHUP are handled alike (when called from the main thread): the first
        signal is noted and the loop stops at the next safe point of the epoch (after SUMO's
        advance or after the dispatch), so it can never be swallowed by library code that
        happens to run when it arrives; a second signal before that point stops at once.
        The outputs are then flushed with ``status = "interrupted"`` and
        :class:`RunInterrupted` (a ``KeyboardInterrupt``) is raised. Any other error flushes
        with ``status = "failed"``.
        """
        old: dict[int, Any] = {}
        if threading.current_thread() is threading.main_thread():
            def _on_signal(signum: int, frame: Any) -> None:
                if self._stopping:
                    return  # already writing the final outputs: a second signal must not cut them
                if self._signal is not None:
                    msg = f"signal {signum}"
                    raise RunInterrupted(msg)
                self._signal = signum

            for sig in STOP_SIGNALS:
                old[sig] = signal.signal(sig, _on_signal)
        try:
            return self._run()
        finally:
            for signum, handler in old.items():
                signal.signal(signum, handler)
            self.lock.release()

    def _check_signal(self) -> None:
        """Raise :class:`RunInterrupted` if SIGINT/SIGTERM arrived since the run started."""
        if self._signal is not None:
            msg = f"signal {self._signal}"
            raise RunInterrupted(msg)

    def epoch_times(self) -> np.ndarray:
        """Decision times ``k·δ``: up to horizon + drain, and always one at or after the horizon.

        Every request is released (``time_s < t``) at the first epoch after its time, so the
        requests of the last partial epoch before the horizon are dispatched even when δ does
        not divide the horizon and there is no drain.
        """
        n = max(int(np.floor(self.t_end / self.delta + 1e-9)),
                int(np.ceil(self.horizon / self.delta - 1e-9)))
        return self.delta * np.arange(1, n + 1)

    def _kernels_pending(self) -> bool:
        """Whether the RTV dispatcher's numba kernels still compile in this process."""
        if self.settings.dispatcher.name != "rtv":
            return False
        from .dispatch.rtv.dispatcher import kernels_pending

        return kernels_pending()

    def _run(self) -> dict[str, Any]:
        from tqdm import tqdm

        times = self.epoch_times()
        n_epochs = len(times)
        self.t_stop = 0.0
        bar = tqdm(total=n_epochs, unit="epoch", disable=not self.progress,
                   desc=f"{self.scn.name} [{self.dispatcher.name}]")
        compiling = self.progress and self._kernels_pending()
        if compiling:  # the first epoch compiles the numba kernels: no ETA from it
            bar.set_postfix_str("compiling (once)")
        t = 0.0
        try:
            self.flush(status="running")
            self.mover.start([int(e) for e in self.start_edges])
            for k in range(1, n_epochs + 1):
                t = float(times[k - 1])
                for ev in self.mover.advance(t):
                    self._on_event(ev)
                self.t_stop = float(self.mover.time)
                self._check_signal()
                if self.update_every and k % self.update_every == 0:
                    from .traffic import reweight

                    self.traffic_update_s += reweight(self.net, self.mover.edge_travel_times())
                    self.traffic_updates += 1
                new = self._release(t)
                snap = self.snapshot(t, new)
                t0 = time.perf_counter()
                res = self.dispatcher.dispatch(snap)
                dt = time.perf_counter() - t0
                self.dispatch_s += dt
                for key in BUDGET_STATS:
                    self.budget_counts[key] += int(res.stats.get(key, 0) or 0)
                n_rej = self._apply(snap, res)
                self._epoch_row(k, t, snap, res, dt, n_rej)
                self._check_signal()
                if compiling:  # restart the clock: the ETA comes from the compiled epochs
                    bar.reset(total=n_epochs)
                    compiling = False
                    bar.update(k)
                else:
                    bar.update(1)
                bar.set_postfix(t=f"{t:.0f}s", served=int((self.r_status == SERVED).sum()),
                                rejected=self.cum_rejected, refresh=False)
                if k % 10 == 0:
                    self.flush(status="running")
                if t >= self.horizon and self._nothing_live():
                    bar.total = k  # every epoch run is counted: the bar ends at 100 %
                    bar.refresh()
                    break  # every request is finished: the rest of the drain is idle time
            else:
                if self.mover.time < self.t_end:
                    for ev in self.mover.advance(self.t_end):
                        self._on_event(ev)
            self._finish(t)
            self.t_stop = float(max(t, self.mover.time)) if n_epochs else float(self.mover.time)
            return self.flush(status="complete")
        except BaseException as exc:
            self._stopping = True
            interrupted = isinstance(exc, (KeyboardInterrupt, SystemExit))
            self.status = "interrupted" if interrupted else "failed"
            self.error = f"{type(exc).__name__}: {exc}"
            self.t_stop = float(self.mover.time)
            try:
                self._finish(t)
            except Exception as exc2:  # noqa: BLE001 - e.g. the disk is still full
                log.warning("finishing the run after %s: %s", self.error, exc2)
            finally:
                self._final_flush()  # a failed or interrupted run keeps what it computed
            raise
        finally:
            bar.close()

    def _final_flush(self) -> None:
        """Flush with the failed/interrupted status; if a table cannot be written (disk full,
        read-only folder), still write ``summary.json`` saying so (the last summary, updated)."""
        try:
            self.flush(status=self.status)
            return
        except Exception as exc:  # noqa: BLE001 - the status must be written whatever failed
            self.error += f"; the final outputs could not be written: {exc}"
        summary = dict(self._last_summary)
        summary.update({"status": self.status, "error": self.error, "complete": False,
                        "simulated_until_s": float(self.t_stop)})
        try:
            write_json(summary, self.out / "summary.json")
        except OSError as exc:
            log.error("%s: could not write the run's status either (%s)", self.out, exc)

    def _finish(self, t: float) -> None:
        if self._dist is not None:
            return
        for v in range(len(self.veh)):
            self._touch(v, min(max(t, self.mover.time), self.t_end))
        try:
            self._dist = self.mover.distance_m()
        except Exception as exc:  # noqa: BLE001 - SUMO already gone: distances unknown
            log.warning("could not read the odometers (%s)", exc)
            self._dist = np.full(len(self.veh), np.nan)
        self.mover.close()
        self.epochs.close()
        cmd_log = self.out / "commands.jsonl"
        if cmd_log.is_file():
            from .replay import log_digest

            self.commands_logged, self.commands_sha256 = log_digest(cmd_log)

    def _nothing_live(self) -> bool:
        st = self.r_status
        return self.next_release >= self.n_req and not np.any(
            (st == WAITING) | (st == ASSIGNED) | (st == ONBOARD))

    def _epoch_row(self, k, t, snap, res, dt, n_rej) -> None:
        st = self.r_status
        row = {"epoch": k, "time_s": t, "new": len(snap.new),
               "waiting_or_assigned": int(((st == WAITING) | (st == ASSIGNED)).sum()),
               "onboard": int((st == ONBOARD).sum()), "served_cum": int((st == SERVED).sum()),
               "rejected": n_rej, "rejected_cum": self.cum_rejected,
               "routes_changed": len(res.routes), "repositioned": len(res.reposition),
               **self.epoch_moves,
               "idle_vehicles": sum(1 for v in self.veh if not v.plan and not v.onboard),
               "dispatch_s": dt, "sumo_s": self.mover.stats().sumo_seconds}
        for key, val in res.stats.items():
            row[f"d_{key}"] = val
        if "ilp_status" in res.stats:
            self.ilp["ilp_epochs"] += 1
            self.ilp["ilp_fallbacks"] += int(bool(res.stats.get("ilp_fallback", 0)))
            ilp_status = str(res.stats["ilp_status"]).lower()
            self.ilp["ilp_not_optimal"] += int(ilp_status not in ("optimal", "empty"))
        self.epochs.add(row)
        edge, _, _ = self.mover.positions() if k % 5 == 0 else (None, None, None)
        if edge is not None:
            self.positions_rows.append(pd.DataFrame({"epoch": k, "time_s": t,
                                                     "vehicle": np.arange(len(edge)),
                                                     "edge": [self.net.edge_ids[e] for e in edge],
                                                     "state": [int(v.state) for v in self.veh]}))

    # ------------------------------------------------------------------ outputs
    def request_frame(self, final: bool) -> pd.DataFrame:
        """The ``requests.parquet`` table."""
        acc = self.table.accepted
        status = np.array([STATUS[int(s)] for s in self.r_status], dtype=object)
        reason = self.r_reason.copy()
        if final:
            openm = status == "open"
            reason[openm & (reason == "")] = "not_finished_at_end"
        wait = self.r_pickup - self.r_time
        inveh = self.r_dropoff - self.r_pickup
        detour = inveh - self.r_direct
        ids = self.net.edge_ids
        return pd.DataFrame({
            "id": acc["id"].astype(str), "request": np.arange(self.n_req), "row": acc["row"],
            "time_s": self.r_time, "origin_edge": [ids[e] for e in self.r_orig],
            "destination_edge": [ids[e] for e in self.r_dest], "passengers": self.r_pax,
            "direct_s": self.r_direct, "t_assigned": self.r_assigned, "t_pickup": self.r_pickup,
            "t_dropoff": self.r_dropoff, "vehicle": self.r_vehicle, "wait_s": wait,
            "in_vehicle_s": inveh, "detour_s": detour, "delay_s": wait + detour,
            "status": status, "reason": reason, "reason_gap_usd": self.r_reason_gap})

    def rejected_reasons(self) -> dict[str, int]:
        """``reason -> count`` over the rejected requests (``summary.json``)."""
        rej = self.r_status == REJECTED
        names, n = np.unique(self.r_reason[rej].astype(str), return_counts=True)
        return {str(k): int(v) for k, v in zip(names, n, strict=True)}

    def vehicle_frame(self) -> pd.DataFrame:
        """The ``vehicles.parquet`` table."""
        acc = np.array([v.acc for v in self.veh]).reshape(-1, 4)
        dist = self._dist if self._dist is not None else np.zeros(len(self.veh))
        if len(dist) != len(self.veh):  # the mover never started (a failure before epoch 1)
            dist = np.full(len(self.veh), np.nan)
        edge = [self.net.edge_ids[int(e)] for e in self.start_edges]
        return pd.DataFrame({
            "vehicle": np.arange(len(self.veh)), "start_edge": edge,
            "vht_h": acc[:, 1:].sum(axis=1) / 3600.0, "distance_m": dist,
            "idle_s": acc[:, 0], "to_pickup_s": acc[:, 1], "occupied_s": acc[:, 2],
            "repositioning_s": acc[:, 3]})

    def flush(self, status: str) -> dict[str, Any]:
        """Write every table and ``summary.json`` with ``status``; return the summary.

        ``status`` is ``running`` (periodic flushes), ``complete``, ``interrupted`` or
        ``failed``.
        """
        complete = status == "complete"
        req = self.request_frame(final=complete)
        veh = self.vehicle_frame()
        write_table(req, self.out / "requests.parquet")
        write_table(veh, self.out / "vehicles.parquet")
        self.epochs.flush()
        self.callbacks.write(self.out)
        if self.positions_rows:
            write_table(pd.concat(self.positions_rows, ignore_index=True),
                        self.out / "positions.parquet")
        st = self.settings
        summary = summarize(req, veh, self.costs, refused_rows=len(self.table.refused),
                            omega_w=self.omega_w, omega_d=self.omega_d)
        prof = onboard_profile(req)
        cap = st.fleet.capacity
        counters: dict[str, float] = {**self.counters, **self.moves}
        counters["reposition_vh_h"] = float(sum(v.acc[3] for v in self.veh)) / 3600.0
        for kind in MOVE_KINDS:
            counters[f"reposition_vh_h_{kind}"] = float(
                sum(v.repos_s.get(kind, 0.0) for v in self.veh)) / 3600.0
        # capacity from what the vehicles really carried (pickup/drop-off times), not the plans
        counters["capacity_violations"] = int((prof["load"] > cap).sum())
        ms = self.mover.stats()
        summary.update({
            "status": status, "error": self.error, **self.code,
            "complete": complete, "scenario": self.scn.name, "sumocfg": str(self.scn.sumocfg),
            "replay_sumocfg": str(self.replay_sumocfg) if self.replay_sumocfg else None,
            "sumo_inputs_sha256": self.sumo_inputs_sha256,
            "sumo_seed": self.sumo_seed,
            "commands_logged": self.commands_logged, "commands_sha256": self.commands_sha256,
            "max_onboard": int(prof["load"].max()) if len(prof) else 0,
            **self.ilp,
            "dispatcher": st.dispatcher.name, "mover": st.scenario.mover,
            "anticipation": st.technique, "seed": st.scenario.seed, "fleet": len(self.veh),
            "capacity": st.fleet.capacity,
            "input_rows": len(self.table.accepted) + len(self.table.refused),
            "refused_by_reason": self.table.refused_counts(),
            # rows outside [0, horizon) are valid input the run does not cover, not bad input
            "refused_outside_horizon": self.table.refused_counts().get("outside_horizon", 0),
            "refused_bad_input": len(self.table.refused)
            - self.table.refused_counts().get("outside_horizon", 0),
            **counters,
            "rejected_by_reason": self.rejected_reasons(),
            "adapter_errors": ms.errors, "teleports": ms.teleports,
            "vehicles_reinserted": ms.reinserted, "collisions": ms.collisions,
            "router_fallbacks": ms.router_fallbacks,
            **({"external_vehicles": list(ms.external_vehicles)} if ms.external_vehicles else {}),
            **self.budget_counts,
            "simulated_until_s": float(self.t_stop),
            "traffic_updates": self.traffic_updates, "traffic_update_s": self.traffic_update_s,
            "setup_s": self.setup_s, "dispatch_s": self.dispatch_s,
            "sumo_s": ms.sumo_seconds,
            "wall_s": time.perf_counter() - self.t_wall0, "settings": self.scn.settings,
            "preset": self.scn.preset,
        })
        summary.update(self.callbacks.summary())  # anticipation: counterfactual cf_*, if on
        self._last_summary = summary
        write_json(summary, self.out / "summary.json")
        return summary


def setup_summary(scn: Scenario, status: str, error: str = "") -> dict[str, Any]:
    """``summary.json`` of a run still in its setup (written before anything is loaded).

    ``phase = "setup"``: nothing was computed yet; a run directory holding only such a
    failed or interrupted setup is reused by the next run (:func:`~.rundir.claim_run_dir`).
    """
    return {"status": status, "complete": False, "phase": "setup", "error": error,
            "scenario": scn.name, "sumocfg": str(scn.sumocfg), "simulated_until_s": 0.0,
            "settings": scn.settings}


def _check_committed(snap: Snapshot, owner: dict[int, int]) -> None:
    """Every committed request stays planned in its vehicle (``Snapshot.committed``)."""
    for i, v in snap.committed.items():
        if owner.get(i) != v:
            what = f"move it to vehicle {owner[i]}" if i in owner else "drop it"
            msg = (f"t={snap.time}: request {i} is committed to vehicle {v} (the mover cannot "
                   f"withdraw it) but the plans {what}")
            raise DispatchError(msg)


def default_out_dir(scn: Scenario) -> Path:
    """``runs/<scenario>-<timestamp>`` in the current folder.

    Raises
    ------
    ValueError
        If the scenario's name is not a plain name (a folder, ``..``: it would put the run
        elsewhere; the settings refuse such a ``scenario.name`` already).
    """
    from .settings import plain_name

    name = scn.name
    if not plain_name(name):
        msg = (f"scenario name {name!r} is not a plain name (no '/', no '..'); it names the "
               "run directory runs/<name>-<time>")
        raise ValueError(msg)
    return Path("runs") / f"{name}-{datetime.now():%Y%m%d-%H%M%S}"


def sumo_seed(seed: int) -> int:
    """SUMO's ``--seed`` for a scenario seed (so seed sweeps vary SUMO's own randomness too)."""
    return int(np.random.SeedSequence([int(seed), 0x53554D4F]).generate_state(1)[0] % (2**31 - 1))
