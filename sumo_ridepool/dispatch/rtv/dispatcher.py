"""The RTV dispatcher: Alonso-Mora et al. (2017) as used in the paper (§6.1, SPEC §2).

Per epoch: new requests no vehicle can reach in their window are rejected at once
(:mod:`.backlog`) -> pool (new + reassignable + hook extras, fixed next pickups excluded) ->
RV graph and RR graph -> trips by size with their best routes -> ILP (at most one trip per vehicle,
every request in at most one trip, rejection penalties) -> plans; unassigned pool requests
are rejected and leave the system -> rebalancing of idle vehicles to rejected origins.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from typing import Any

import numpy as np

from ...model import DispatchResult, Snapshot, Stop, StopKind
from ..base import DispatchContext
from . import kernels, routing, rv, trips
from ._jit import HAVE_NUMBA, pending_compilation
from .backlog import unreachable
from .decompose import solve_components
from .epoch import Epoch, build_epoch
from .hooks import AssignmentHooks, NodeAdjustment
from .ilp import (
    Columns,
    Solution,
    column_budget,
    greedy,
    objective,
    prune_dominated,
    solve,
    take,
    tie_break,
)
from .params import RTVParams
from .reasons import SolveOutcome, explain
from .rebalance import rebalance, reposition_to_cover, reposition_to_values
from .routing import Routed, Router
from .rv import rv_edges, shareable
from .trips import build_trips


def kernels_pending() -> bool:
    """Whether a numba kernel of the RTV dispatcher has not run in this process yet
    (:func:`._jit.pending_compilation` of its kernel modules)."""
    return pending_compilation((kernels, routing, rv, trips))


log = logging.getLogger(__name__)


class _CpuLaps:
    """Process CPU seconds (every thread) of the dispatch stages, ``t_<stage>_cpu_s``."""

    def __init__(self, start: float) -> None:
        self.last = start
        self.done = 0.0  # CPU already attributed elsewhere (the route search)
        self.laps: dict[str, float] = {}

    def lap(self, name: str, *, minus: float | None = None) -> None:
        """Close stage ``name``; ``minus``: the route search's CPU so far (not this stage's)."""
        now = time.process_time()
        self.laps[name] = now - self.last
        if minus is not None:
            self.laps[name] -= minus - self.done
            self.done = minus
        self.last = now

    def stats(self, *, routes: float) -> dict[str, float]:
        """The stats entries (with the route search's own ``t_routes_cpu_s``)."""
        return {**{f"t_{k}_cpu_s": v for k, v in self.laps.items()}, "t_routes_cpu_s": routes}


class RTVDispatcher:
    """Request-trip-vehicle assignment with an ILP, reassignment and rebalancing.

    Parameters
    ----------
    ctx
        The run's context; ``ctx.params`` is the typed :class:`RTVParams` (or a mapping of
        its fields, validated here).
    hooks
        Optional :class:`~sumo_ridepool.dispatch.rtv.hooks.AssignmentHooks` (rewards,
        artificial requests). ``None``: the plain procedure (the no-op base class).

    Raises
    ------
    ValueError
        On an unknown or invalid parameter.
    """

    name = "rtv"

    def __init__(self, ctx: DispatchContext, hooks: AssignmentHooks | None = None) -> None:
        self.ctx = ctx
        p = ctx.params
        self.params = p if isinstance(p, RTVParams) else RTVParams.from_mapping(p)
        self.hooks = hooks if hooks is not None else AssignmentHooks()
        if not isinstance(self.hooks, AssignmentHooks):
            msg = (f"RTVDispatcher hooks must be an AssignmentHooks (subclass), got "
                   f"{type(self.hooks).__name__}")
            raise TypeError(msg)
        self.epochs = 0

    # ------------------------------------------------------------------ main entry
    def dispatch(self, snapshot: Snapshot) -> DispatchResult:
        """Assign, route, reject and rebalance for ``snapshot``."""
        t_start = time.perf_counter()
        cpu_start = time.process_time()
        p = self.params
        ctx = self.ctx
        hooks = self.hooks
        extra = list(hooks.extra_requests(snapshot) or ())
        node_adj: NodeAdjustment | None = hooks.node_adjustment(snapshot)
        adjust = hooks.adjust

        t0 = time.perf_counter()
        # a hopeless backlog costs no candidate work: what no vehicle reaches is rejected now
        hopeless = unreachable(snapshot, ctx.net, pickup_slack_s=ctx.pickup_slack_s)
        work = snapshot
        if hopeless:
            drop = set(hopeless)
            work = dataclasses.replace(snapshot, new=[r for r in snapshot.new if r not in drop])
        ep = build_epoch(work, ctx.net, ctx.costs, pickup_slack_s=ctx.pickup_slack_s,
                         extra=extra)
        router = Router(ep, p.exhaustive_max_stops, use_numba=p.use_numba, node_adj=node_adj,
                        adjust=adjust, threads=p.threads)
        t_epoch = time.perf_counter() - t0
        cpu = _CpuLaps(cpu_start)
        cpu.lap("setup")

        t0 = time.perf_counter()
        k_keep = int(hooks.max_vehicles_per_request or 0)
        compiled = bool(p.use_numba and HAVE_NUMBA)
        level1, rv_stats, rv_count = rv_edges(ep, router, k_keep or p.k_vehicles, compiled=compiled)
        share = shareable(ep, compiled=compiled, threads=p.threads)
        t_rv = time.perf_counter() - t0
        t_rv_routes = router.seconds
        cpu.lap("rv", minus=router.cpu_seconds)

        t0 = time.perf_counter()
        levels, trip_stats = build_trips(ep, router, level1, share, int(p.max_trip_size),
                                         p.trip_cap, p.trip_budget, compiled=compiled)
        t_trips = time.perf_counter() - t0 - (router.seconds - t_rv_routes)
        cpu.lap("trips", minus=router.cpu_seconds)

        t0 = time.perf_counter()
        cols, origin, x_keep = self._columns(ep, router, levels)
        n_cols = len(cols)
        keep = prune_dominated(cols, compiled=compiled)
        if len(keep) < n_cols:
            cols, origin, x_keep = take(cols, keep), origin[keep], x_keep[keep]
        t_cols = time.perf_counter() - t0
        cpu.lap("columns")
        nq = ep.n_pool
        nv = ep.n_vehicles
        x_greedy = greedy(cols, nv, nq, compiled=compiled)
        in_ilp, sub, sol = self._solve(cols, x_keep, x_greedy, nv, nq)
        if sub is not cols:
            chosen = np.zeros(len(cols), dtype=bool)
            chosen[in_ilp[sol.chosen]] = True
            sol.chosen = chosen
        sol.stats["ilp_columns_cut"] = len(cols) - len(in_ilp)
        cut = np.ones(len(cols), dtype=bool)  # a mask, not np.setdiff1d: numpy 2.4's hash
        cut[in_ilp] = False  # unique of arange(n) takes ~0.1 s per epoch at 8x
        sol.stats["ilp_column_budget_hits"] = len(np.unique(cols.veh[cut]))
        cpu.lap("ilp")

        t0 = time.perf_counter()
        result = self._result(ep, router, levels, cols, origin, sol.chosen)
        result.reasons, result.reason_gap_usd = explain(
            ep, rv_count, cols, sol.chosen, SolveOutcome.from_stats(sol.stats, in_ilp),
            [ep.pool_index[rid] for rid in result.rejected])
        n_rejected_pool = len(result.rejected)
        if hopeless:  # in the pool's order (ids), as if the pool had held them
            result.rejected = sorted(result.rejected + hopeless)
            result.reasons.update(dict.fromkeys(hopeless, "no_vehicle_in_reach"))
        t_result = time.perf_counter() - t0
        cpu.lap("result")

        t0 = time.perf_counter()
        idle_values = hooks.idle_values(snapshot)
        joint = idle_values is not None and idle_values.joint
        chosen_veh = set(cols.veh[sol.chosen].tolist())
        for v in result.reposition:  # artificial-only routes
            result.reposition_kind[v] = "anticipatory"
        n_idle = 0
        if p.rebalance and not joint:
            idle = [v.id for v in snapshot.vehicles
                    if v.idle and v.id not in chosen_veh and v.id not in result.reposition]
            n_idle = len(idle)
            origins = [ep.requests[r].origin for r in result.rejected]
            moves = rebalance(ep, idle, origins)
            result.reposition.update(moves)
            result.reposition_kind.update(dict.fromkeys(moves, "rebalance"))
        n_anticipatory = 0
        if idle_values is not None:
            left = [v.id for v in snapshot.vehicles
                    if v.idle and v.id not in chosen_veh and v.id not in result.reposition]
            if idle_values.solve is not None:
                origins = ([ep.requests[r].origin for r in result.rejected]
                           if joint and p.rebalance else [])
                if joint:
                    n_idle = len(left)
                moves, kinds = idle_values.solve(ep, left, origins, result)
                result.reposition_kind.update(kinds)
                n_anticipatory = sum(1 for k in kinds.values() if k == "anticipatory")
            elif idle_values.cover is None:
                moves = reposition_to_values(ep, left, idle_values.values, o_s=ctx.costs.o_s,
                                             max_s=idle_values.max_s)
            else:
                moves = reposition_to_cover(ep, left, idle_values.values, idle_values.cover,
                                            o_s=ctx.costs.o_s, max_s=idle_values.max_s)
            if idle_values.solve is None:
                n_anticipatory = len(moves)
                result.reposition_kind.update(dict.fromkeys(moves, "anticipatory"))
            result.reposition.update(moves)
        t_reb = time.perf_counter() - t0
        cpu.lap("rebalance")

        self.epochs += 1
        pool = ep.arrays.pool
        stats: dict[str, Any] = {
            "n_new": len(snapshot.new),
            "n_pool": nq,
            "n_reassignable": int((pool.kind == 1).sum()),
            "n_fixed": len(ep.fixed),
            "n_artificial": int(pool.artificial.sum()),
            **rv_stats,
            "n_rr_edges": int(share.sum()) // 2,
            **trip_stats,
            "n_trips": int(sum(len(lv) for lv in levels)),
            "n_route_tasks": router.n_tasks,
            "n_routes_enumerated": router.n_routes_enumerated,
            "n_columns": n_cols,
            "ilp_pruned_dominated": n_cols - len(cols),
            **sol.stats,
            "ilp_greedy_objective": objective(cols, x_greedy),
            "n_assigned": int(nq - pool.artificial.sum()) - n_rejected_pool,
            "n_unreachable": len(hopeless),
            "n_rejected": len(result.rejected),
            "n_idle_rebalanceable": n_idle,
            "n_reposition": len(result.reposition),
            "n_reposition_anticipatory": n_anticipatory,
            "t_setup_s": t_epoch,
            "t_rv_s": t_rv - t_rv_routes,
            "t_trips_s": t_trips,
            "t_routes_s": router.seconds,
            "t_columns_s": t_cols,
            "t_ilp_s": float(sol.stats.get("t_ilp_build_s", 0.0))
            + float(sol.stats.get("t_ilp_solve_s", 0.0)),
            "t_result_s": t_result,
            "t_rebalance_s": t_reb,
        }
        stats.update(result.stats)
        stats.update(cpu.stats(routes=router.cpu_seconds))
        stats["t_dispatch_s"] = time.perf_counter() - t_start
        stats["t_dispatch_cpu_s"] = time.process_time() - cpu_start  # load-independent cost
        result.stats = stats
        return result

    # ------------------------------------------------------------------ ILP
    def _solve(self, cols: Columns, x_keep: np.ndarray, x_greedy: np.ndarray, nv: int,
               nq: int) -> tuple[np.ndarray, Columns, Solution]:
        """The columns in the ILP (``in_ilp``, ``sub``) and its solution over ``sub``.

        The warm start is the better of the current trips and the greedy packing (per
        component with ``ilp_decompose``, see :mod:`.decompose`); the column budget keeps
        its columns.
        """
        p, ctx = self.params, self.ctx
        x0 = x_keep if objective(cols, x_keep) < objective(cols, x_greedy) else x_greedy
        # deterministic column budget: each vehicle's cheapest columns (and the warm start's)
        in_ilp = column_budget(cols, x0, int(p.ilp_max_columns_per_vehicle or 0))
        sub = take(cols, in_ilp) if len(in_ilp) < len(cols) else cols
        kw: dict[str, Any] = {"solver": p.solver, "time_limit_s": p.time_limit_s,
                              "mip_rel_gap": p.mip_rel_gap, "seed": ctx.seed,
                              "presolve": p.ilp_presolve, "max_nodes": int(p.ilp_max_nodes or 0)}
        # the tie-break perturbs the whole model, before any decomposition (ilp.tie_break)
        model = sub
        if p.ilp_tie_break:
            model = tie_break(sub)
        if not p.ilp_decompose:
            sol = solve(model, nv, nq, x0[in_ilp], **kw)
        else:
            kept = x_keep[in_ilp]
            # a warm start with a column cut by the budget is replaced by x0 (always kept)
            warm_keep = kept if kept.sum() == x_keep.sum() else x0[in_ilp]
            warm_greedy = (x_greedy[in_ilp] if x_greedy[in_ilp].sum() == x_greedy.sum()
                           else x0[in_ilp])
            sol = solve_components(model, nv, nq, (warm_keep, warm_greedy),
                                   lp_start=p.ilp_lp_start, threads=p.threads, **kw)
        if model is not sub:  # report the objectives of the true costs
            sol.objective = objective(sub, sol.chosen)
            sol.stats["ilp_objective"] = sol.objective
            if sol.warm is not None:
                sol.stats["ilp_warm_objective"] = objective(sub, sol.warm)
        return in_ilp, sub, sol

    # ------------------------------------------------------------------ ILP columns
    def _columns(self, ep: Epoch, router: Router, levels: list[Routed]
                 ) -> tuple[Columns, np.ndarray, np.ndarray]:
        """Every feasible trip with a negative reduced cost, plus the current plans.

        Returns
        -------
        cols, origin, x_keep
            ``origin[j] = (level, task)`` or ``(-1, vehicle)`` for a current plan (an
            ``(n, 2)`` array); ``x_keep`` the 0/1 vector that keeps every vehicle's current
            trip (where it is a column).
        """
        nv = ep.n_vehicles
        cur_len = np.fromiter((len(t) for t in ep.cur_trip), dtype=np.int64, count=nv)
        width = int(cur_len.max(initial=0))
        cur_pad = np.full((nv, max(width, 1)), -1, dtype=np.int64)
        for v, t in enumerate(ep.cur_trip):
            if t:
                cur_pad[v, : len(t)] = t
        veh_l, size_l, req_l, cost_l, orig_l, cur_l = [], [], [], [], [], []
        # vehicles whose current trip was also generated (and is at least as cheap there)
        cur_done = np.zeros(nv, dtype=bool)
        pen = ep.arrays.pool.penalty
        for li, lv in enumerate(levels):
            if not len(lv):
                continue
            size = li + 1
            c = lv.tot - router.base_tot[lv.veh]
            req2 = lv.req.reshape(-1, size)
            pens = pen[req2].sum(axis=1)
            red = c - pens
            # a generated trip equal to a vehicle's current trip competes with the current plan
            is_cur = cur_len[lv.veh] == size
            if size <= width:
                is_cur &= (req2 == cur_pad[lv.veh, :size]).all(axis=1)
            else:
                is_cur[:] = False
            k = np.flatnonzero(is_cur)
            if len(k):
                vk = lv.veh[k]
                cur_red = router.cur_tot[vk] - router.base_tot[vk] - pens[k]
                worse = cur_red < red[k]
                red[k[worse]] = math.inf  # the current plan (added below) is cheaper
                cur_done[vk[~worse]] = True
            keep = np.flatnonzero(red < 0)
            veh_l.append(lv.veh[keep])
            size_l.append(np.full(len(keep), size, dtype=np.int64))
            req_l.append(req2[keep].ravel())
            cost_l.append(red[keep])
            orig_l.append(np.column_stack([np.full(len(keep), li, dtype=np.int64), keep]))
            cur_l.append(is_cur[keep])
        for v, t in enumerate(ep.cur_trip):
            if not t or cur_done[v] or not math.isfinite(router.cur_tot[v]):
                continue
            red = router.cur_tot[v] - router.base_tot[v] - float(pen[list(t)].sum())
            if red < 0:
                veh_l.append(np.array([v], dtype=np.int64))
                size_l.append(np.array([len(t)], dtype=np.int64))
                req_l.append(np.array(t, dtype=np.int64))
                cost_l.append(np.array([red]))
                orig_l.append(np.array([[-1, v]], dtype=np.int64))
                cur_l.append(np.ones(1, dtype=bool))
        if veh_l:
            veh = np.concatenate(veh_l)
            sizes = np.concatenate(size_l)
            req = np.concatenate(req_l)
            cost = np.concatenate(cost_l)
            origin = np.concatenate(orig_l)
            x_keep = np.concatenate(cur_l)
        else:
            veh = np.zeros(0, dtype=np.int64)
            sizes = np.zeros(0, dtype=np.int64)
            req = np.zeros(0, dtype=np.int64)
            cost = np.zeros(0)
            origin = np.zeros((0, 2), dtype=np.int64)
            x_keep = np.zeros(0, dtype=bool)
        ptr = np.concatenate(([0], np.cumsum(sizes))).astype(np.int64)
        return Columns(veh, ptr, req, cost), origin, x_keep

    # ------------------------------------------------------------------ result
    def _result(self, ep: Epoch, router: Router, levels: list[Routed], cols: Columns,
                origin: np.ndarray, chosen: np.ndarray) -> DispatchResult:
        """Plans, rejections and artificial-only repositions of the chosen columns."""
        snapshot = ep.snapshot
        result = DispatchResult()
        served = np.zeros(ep.n_pool, dtype=bool)
        new_plan: dict[int, tuple[Stop, ...]] = {}
        n_art_assigned = 0
        for j in np.flatnonzero(chosen).tolist():
            li, k = (int(x) for x in origin[j])
            v = int(cols.veh[j])
            trip = tuple(cols.req[cols.ptr[j] : cols.ptr[j + 1]].tolist())
            served[list(trip)] = True
            free = ep.cur_free[v] if li == -1 else ep.decode(v, trip, levels[li].stops(k))
            new_plan[v] = ep.prefix[v] + free
        pool = ep.arrays.pool
        art_ids = {ep.pool[q] for q in np.flatnonzero(pool.artificial).tolist()}
        n_art_assigned = int((served & pool.artificial).sum())
        for v in range(ep.n_vehicles):
            plan = new_plan.get(v, ep.prefix[v] + ep.base_free[v])
            if art_ids:
                real = tuple(s for s in plan if s.request not in art_ids)
                if not real and len(plan) > 0:
                    first = next(s for s in plan if s.kind == StopKind.PICKUP)
                    result.reposition[v] = first.edge
                plan = real
            if plan != snapshot.vehicles[v].stops:
                result.routes[v] = plan
        result.rejected = [ep.pool[q] for q in range(ep.n_pool)
                           if not served[q] and not pool.artificial[q]]
        where = {s.request: v for v, plan in new_plan.items() for s in plan}
        n_reassigned = sum(1 for q in np.flatnonzero((pool.kind == 1) & served).tolist()
                           if where.get(ep.pool[q], -1) != pool.current_vehicle[q])
        result.stats = {
            "n_artificial_assigned": n_art_assigned,
            "n_reassigned": n_reassigned,
            "n_rejected_reassignable": int(((pool.kind == 1) & ~served).sum()),
            "n_routes_changed": len(result.routes),
            "n_artificial_reposition": sum(1 for v in result.reposition),
        }
        return result

