"""Routing of (vehicle, trip) pairs: batches of tasks through the kernels, the hook adjustment.

A :class:`Router` is built once per epoch. :meth:`Router.route` takes tasks as arrays
(``veh``, CSR ``req_ptr``/``req`` of pool indices, every trip sorted) and returns a
:class:`Routed` with, per task, ``tot = F(pi) + a(pi)`` of its best route (``inf`` when no
feasible route exists), ``F``, the duration and the order of its free stops.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...costs import RouteEval
from ...model import Stop, StopKind
from ._jit import HAVE_NUMBA, pure
from .arrays import EnumerateOut, SearchOut, Tasks, adjustment
from .epoch import Epoch
from .hooks import NodeAdjustment
from .kernels import enumerate_batch, search_batch

AdjustFn = Callable[..., float]

#: Tasks per chunk of the threaded route search (fixed: the chunks never depend on the load).
CHUNK = 2048


@dataclass
class Routed:
    """Routed tasks (one row per task)."""

    veh: np.ndarray
    req_ptr: np.ndarray
    req: np.ndarray
    tot: np.ndarray
    f: np.ndarray
    dur: np.ndarray
    ord_ptr: np.ndarray
    order: np.ndarray

    def __len__(self) -> int:
        return len(self.veh)

    def trip(self, k: int) -> tuple[int, ...]:
        """Pool indices of task ``k``."""
        return tuple(self.req[self.req_ptr[k] : self.req_ptr[k + 1]].tolist())

    def stops(self, k: int) -> np.ndarray:
        """Free-stop order of task ``k``."""
        return self.order[self.ord_ptr[k] : self.ord_ptr[k + 1]]

    def take(self, idx: np.ndarray) -> Routed:
        """The tasks ``idx`` (in that order)."""
        idx = np.asarray(idx, dtype=np.int64)
        sizes = self.req_ptr[idx + 1] - self.req_ptr[idx]
        osz = self.ord_ptr[idx + 1] - self.ord_ptr[idx]
        return Routed(
            veh=self.veh[idx],
            req_ptr=np.concatenate(([0], np.cumsum(sizes))).astype(np.int64),
            req=_gather(self.req, self.req_ptr[idx], sizes),
            tot=self.tot[idx],
            f=self.f[idx],
            dur=self.dur[idx],
            ord_ptr=np.concatenate(([0], np.cumsum(osz))).astype(np.int64),
            order=_gather(self.order, self.ord_ptr[idx], osz),
        )


def _gather(arr: np.ndarray, starts: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """Concatenate ``arr[s:s+n]`` for every ``(s, n)``."""
    total = int(sizes.sum())
    if total == 0:
        return np.zeros(0, dtype=arr.dtype)
    offs = np.repeat(starts - np.concatenate(([0], np.cumsum(sizes)[:-1])), sizes)
    return arr[np.arange(total) + offs]


def empty_routed() -> Routed:
    """A :class:`Routed` with no task."""
    z = np.zeros(0, dtype=np.int64)
    f = np.zeros(0)
    return Routed(z, np.zeros(1, dtype=np.int64), z, f, f, f, np.zeros(1, dtype=np.int64), z)


class Router:
    """Routes tasks of one epoch.

    Parameters
    ----------
    ep
        The epoch.
    max_exh
        ``exhaustive_max_stops``.
    use_numba
        Use the compiled kernels (if numba is importable).
    node_adj
        Fast-path adjustment (or ``None``).
    adjust
        Generic adjustment callback (or ``None``); ignored when ``node_adj`` is given.
    threads
        Threads of the compiled search: a batch of tasks is cut into chunks of
        :data:`CHUNK` tasks routed at the same time (the kernels hold no GIL); every task is
        independent, so the result is the one of ``threads = 1``.
    """

    def __init__(
        self,
        ep: Epoch,
        max_exh: int,
        *,
        use_numba: bool = True,
        node_adj: NodeAdjustment | None = None,
        adjust: AdjustFn | None = None,
        threads: int = 1,
    ) -> None:
        self.ep = ep
        self.threads = max(int(threads), 1)
        self.compiled = bool(use_numba and HAVE_NUMBA)
        self.max_exh = int(max_exh)
        compiled = use_numba and HAVE_NUMBA
        self._search = search_batch if compiled else pure(search_batch)
        self._enumerate = enumerate_batch if compiled else pure(enumerate_batch)
        self.node_adj = node_adj
        self.adjust = adjust if node_adj is None else None
        if node_adj is not None:
            self._adj = adjustment(node_adj.values, node_adj.at)
            if self._adj.values.shape != (ep.net.n_nodes,):
                msg = (f"NodeAdjustment.values must have shape ({ep.net.n_nodes},), "
                       f"got {self._adj.values.shape}")
                raise ValueError(msg)
        else:
            self._adj = adjustment()
        self.seconds = 0.0
        self.cpu_seconds = 0.0  # process CPU (all threads) of the route search
        self.n_tasks = 0
        self.n_routes_enumerated = 0
        # reference costs: the empty trip (pi_base: F only, as the paper's c_A = c - Theta R
        # rewards the routes of assigned trips and an unassigned vehicle gets none) and the
        # current plan (F + a: it is a trip like any other)
        nv = ep.n_vehicles
        self.base_tot = np.array(ep.base_cost, dtype=np.float64)
        self.cur_tot = np.array(ep.current_cost, dtype=np.float64)
        if self._adj.mode or self.adjust is not None:
            for v in range(nv):
                if math.isfinite(self.cur_tot[v]):
                    self.cur_tot[v] += self.plan_adjust(v, ep.cur_free[v])
        # relative rewards (anticipation/settings.py)
        if node_adj is not None and node_adj.relative:
            self.base_tot += [self.plan_adjust(v, ep.cur_free[v]) for v in range(nv)]

    @property
    def plain_costs(self) -> bool:
        """No hook adjusts the routes' costs (``tot = F``)."""
        return not self._adj.mode and self.adjust is None

    # ------------------------------------------------------------------ adjustments
    def plan_adjust(self, v: int, free: tuple[Stop, ...]) -> float:
        """Adjustment ``a`` of the plan ``prefix[v] + free``."""
        ep = self.ep
        full = ep.prefix[v] + tuple(free)
        if self._adj.mode:
            return float(self._adj.values[self._node_of(v, full)])
        if self.adjust is None:
            return 0.0
        ev = ep.eval_free(v, free)
        assert ev is not None  # a kernel-feasible order
        deps = ep.prefix_deps[v] + ev[2]
        return float(self.adjust(ep.snapshot.vehicles[v], full, RouteEval(ev[0], ev[1], deps)))

    def _node_of(self, v: int, full: tuple[Stop, ...]) -> int:
        """LN or IN of a full plan (mirrors :func:`kernels.route_adjust`)."""
        ep = self.ep
        fleet, eto = ep.arrays.fleet, ep.arrays.road.edge_to
        if not full:
            idle = int(fleet.idle_node[v])
            return idle if self._adj.mode == 2 and idle >= 0 else int(fleet.last_node[v])
        if self._adj.mode == 1:
            return int(eto[full[-1].edge])
        veh = ep.snapshot.vehicles[v]
        load = veh.load
        lastfull = -1
        for j, s in enumerate(full):
            pax = ep.requests[s.request].passengers
            load += pax if s.kind == StopKind.PICKUP else -pax
            if load >= veh.capacity:
                lastfull = j
        if lastfull >= 0:
            return int(eto[full[min(lastfull + 1, len(full) - 1)].edge])
        return int(eto[full[0].edge])

    # ------------------------------------------------------------------ routing
    def route(self, veh: np.ndarray, req_ptr: np.ndarray, req: np.ndarray) -> Routed:
        """Best route of every task."""
        ep = self.ep
        veh = np.ascontiguousarray(veh, dtype=np.int64)
        req_ptr = np.ascontiguousarray(req_ptr, dtype=np.int64)
        req = np.ascontiguousarray(req, dtype=np.int64)
        k = len(veh)
        if k == 0:
            return empty_routed()
        t0 = time.perf_counter()
        c0 = time.process_time()
        vb_ptr = ep.arrays.base.ptr
        nstops = (vb_ptr[veh + 1] - vb_ptr[veh]) + 2 * (req_ptr[1:] - req_ptr[:-1])
        ord_ptr = np.concatenate(([0], np.cumsum(nstops))).astype(np.int64)
        tasks = Tasks(vehicle=veh, req_ptr=req_ptr, req=req, stop_ptr=ord_ptr)
        out = SearchOut(tot=np.empty(k), cost=np.empty(k), duration=np.empty(k),
                        order=np.empty(int(ord_ptr[-1]), dtype=np.int64))
        if self.adjust is not None:
            self._route_generic(tasks, out)
        elif self.threads > 1 and self.compiled and k > CHUNK:
            self._search_threads(tasks, out)
        else:
            self._search(tasks, ep.arrays, self._adj, self.max_exh, out)
        self.seconds += time.perf_counter() - t0
        self.cpu_seconds += time.process_time() - c0
        self.n_tasks += k
        return Routed(veh, req_ptr, req, out.tot, out.cost, out.duration, ord_ptr, out.order)

    def _search_threads(self, tasks: Tasks, out: SearchOut) -> None:
        """The compiled search on chunks of :data:`CHUNK` tasks, ``threads`` at a time."""
        from concurrent.futures import ThreadPoolExecutor

        k = len(tasks.vehicle)
        sp, rp = tasks.stop_ptr, tasks.req_ptr
        arrays = self.ep.arrays

        def run(lo: int) -> None:
            hi = min(lo + CHUNK, k)
            sub = Tasks(vehicle=tasks.vehicle[lo:hi], req_ptr=rp[lo : hi + 1] - rp[lo],
                        req=tasks.req[rp[lo] : rp[hi]], stop_ptr=sp[lo : hi + 1] - sp[lo])
            view = SearchOut(tot=out.tot[lo:hi], cost=out.cost[lo:hi],
                             duration=out.duration[lo:hi], order=out.order[sp[lo] : sp[hi]])
            self._search(sub, arrays, self._adj, self.max_exh, view)

        with ThreadPoolExecutor(max_workers=self.threads) as pool:
            list(pool.map(run, range(0, k, CHUNK)))

    def _route_generic(self, tasks: Tasks, out: SearchOut) -> None:
        """Enumerate every feasible order and pick the argmin of ``F + adjust``."""
        ep = self.ep
        veh, req_ptr, req, ord_ptr = tasks.vehicle, tasks.req_ptr, tasks.req, tasks.stop_ptr
        tot, f, dur, order = out.tot, out.cost, out.duration, out.order
        k = len(veh)
        zi = np.zeros(1, dtype=np.int64)
        zf = np.zeros(1)
        counted = EnumerateOut(count=np.zeros(k, dtype=np.int64), route_ptr=zi, block_ptr=zi,
                               orders=zi, cost=zf, duration=zf)
        self._enumerate(tasks, ep.arrays, self.max_exh, False, counted)
        count = counted.count
        nst = ord_ptr[1:] - ord_ptr[:-1]
        route_ptr = np.concatenate(([0], np.cumsum(count))).astype(np.int64)
        blk_ptr = np.concatenate(([0], np.cumsum(count * nst))).astype(np.int64)
        e_f = np.zeros(max(int(route_ptr[-1]), 1))
        filled = EnumerateOut(count=count, route_ptr=route_ptr, block_ptr=blk_ptr,
                              orders=np.zeros(max(int(blk_ptr[-1]), 1), dtype=np.int64),
                              cost=e_f, duration=np.zeros_like(e_f))
        self._enumerate(tasks, ep.arrays, self.max_exh, True, filled)
        e_orders, e_dur = filled.orders, filled.duration
        self.n_routes_enumerated += int(route_ptr[-1])
        vehicles = ep.snapshot.vehicles
        for j in range(k):
            v = int(veh[j])
            trip = tuple(req[req_ptr[j] : req_ptr[j + 1]].tolist())
            n = int(nst[j])
            best = math.inf
            tot[j] = f[j] = dur[j] = math.inf
            order[ord_ptr[j] : ord_ptr[j + 1]] = -1
            for i in range(int(count[j])):
                r = int(route_ptr[j]) + i
                seq = e_orders[blk_ptr[j] + i * n : blk_ptr[j] + (i + 1) * n]
                free = ep.decode(v, trip, seq)
                ev = ep.eval_free(v, free)
                assert ev is not None and self.adjust is not None  # kernel-feasible; generic hook
                full = ep.prefix[v] + free
                deps = ep.prefix_deps[v] + ev[2]
                a = float(self.adjust(vehicles[v], full, RouteEval(float(e_f[r]),
                                                                   float(e_dur[r]), deps)))
                val = float(e_f[r]) + a
                if val < best:
                    best = val
                    tot[j] = val
                    f[j] = e_f[r]
                    dur[j] = e_dur[r]
                    order[ord_ptr[j] : ord_ptr[j + 1]] = seq
