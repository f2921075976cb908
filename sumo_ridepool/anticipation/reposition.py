"""Idle repositioning with supply-aware values, committed moves, a move budget, and the
rebalancing in the same assignment (``anticipation.value = "deficit"``, ``commit_moves``,
``move_budget_per_h``, ``joint_rebalance``; beyond the paper).

:class:`Repositioner` is owned by the anticipation plug-in: it keeps the moves under way
(:class:`~.supply.MoveBook`) and the regions' demand (:class:`~.supply.DeficitModel`), and
solves, after the assignment, one :func:`~.supply.assign_idle` over the vehicles still idle.
Today's rule (``reposition_to_values``) is untouched: the plug-in uses this class only when one
of those settings asks for it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..dispatch.base import DispatchContext
from ..dispatch.rtv.rebalance import node_edges, travel_times
from ..model import DispatchResult, Snapshot
from .settings import AnticipationSettings
from .supply import KINDS, Columns, DeficitModel, MoveBook, Regions, assign_idle

#: per-epoch counts of the assignment (``epochs.parquet`` ``d_s_*``): idle vehicles offered,
#: those still driving a move, moves kept (commit_moves), vehicles at their move budget, and
#: the orders by kind
SOLVE_STATS = ("s_idle", "s_moving", "s_kept", "s_budget_blocked", "s_moves_rebalance",
               "s_moves_anticipatory")


class Repositioner:
    """The supply-aware repositioning of one run.

    Parameters
    ----------
    settings
        The ``[anticipation]`` settings.
    ctx
        The dispatch context (network, costs).
    """

    def __init__(self, settings: AnticipationSettings, ctx: DispatchContext) -> None:
        self.s = settings
        self.ctx = ctx
        self.book = MoveBook()
        self.deficit: DeficitModel | None = None
        if settings.value == "deficit":
            regions = Regions.cover(ctx.net.times, settings.deficit_zone_s)
            kernel = (regions.reach_kernel(ctx.net.times, settings.deficit_reach_s)
                      if settings.deficit_reach_s > 0 else None)
            self.deficit = DeficitModel(
                regions, horizon_s=settings.deficit_horizon_s,
                per_vehicle=settings.deficit_per_vehicle,
                ema_epochs=settings.deficit_ema_epochs, kernel=kernel)
        self.supply: np.ndarray | None = None
        self.stats: dict[str, float] = {}

    # ------------------------------------------------------------------ epoch
    def begin(self, snap: Snapshot, node_counts: np.ndarray) -> None:
        """Before the assignment: forget finished moves, update the demand and the supply."""
        self.book.refresh(snap)
        self.stats = dict.fromkeys(SOLVE_STATS, 0) if self.s.idle_reposition else {}
        if self.deficit is None:
            return
        self.deficit.observe(snap.time, node_counts)
        self.supply = self.deficit.supply(self.ctx.net, snap.vehicles, plans={},
                                          at=self._moving_at({}))
        self._supply_stats(self.supply)

    def _supply_stats(self, supply: np.ndarray) -> None:
        """``s_demand``, ``s_supply``, ``s_shortage`` (Σ max(demand − κ·supply, 0))."""
        d = self.deficit
        assert d is not None
        mu = d.mean_demand
        self.stats.update({"s_demand": float(mu.sum()), "s_supply": float(supply.sum()),
                           "s_shortage": float(np.maximum(mu - d.per_vehicle * supply,
                                                          0.0).sum())})

    def end(self, result: DispatchResult) -> None:
        """After the assignment: the moves under way."""
        self.book.record(result.routes, result.reposition, result.reposition_kind)

    def node_worth(self) -> np.ndarray:
        """Per node: the requests one more vehicle there can expect to take (route rewards)."""
        if self.deficit is None or self.supply is None:
            msg = "node_worth needs value = 'deficit' and begin()"
            raise RuntimeError(msg)
        return self.deficit.node_worth(self.supply)

    def _moving_at(self, extra: dict[int, int]) -> dict[int, int]:
        eto = self.ctx.net.edge_to
        moves = {**self.book.targets, **extra}
        return {v: int(eto[e]) for v, e in moves.items()}

    # ------------------------------------------------------------------ assignment
    def solve(self, ep: Any, idle: Sequence[int], origins: Sequence[int],
              result: DispatchResult, *, theta: float,
              rate_values: np.ndarray) -> tuple[dict[int, int], dict[int, str]]:
        """``(moves, kinds)`` for the vehicles still idle (see the module docstring)."""
        if not idle:
            return {}, {}
        snap = ep.snapshot
        eto = self.ctx.net.edge_to
        veh = np.array(sorted(set(idle)), dtype=np.int64)
        here = np.array([snap.vehicles[v].next_node for v in veh.tolist()], dtype=np.int64)
        target = np.array([self.book.targets.get(v, -1) for v in veh.tolist()], dtype=np.int64)
        moving = target >= 0
        where = here.copy()
        where[moving] = eto[target[moving]]
        if self.deficit is not None:
            cols, worth, own = self._deficit_columns(ep, veh, where, result, theta)
        else:
            cols, worth, own = self._rate_columns(ep, where if self.s.commit_moves else here,
                                                  here, theta, rate_values)
        if origins:
            cols = Columns.concat([cols, self._origin_columns(origins, theta)])
        base = worth.copy()
        if self.s.commit_moves and moving.any():
            t_keep = np.diag(travel_times(ep, veh[moving], target[moving]))
            base[moving] = worth[moving] - self.ctx.costs.o_s * t_keep + self.s.hysteresis_usd
        movable = np.ones(len(veh), dtype=bool)
        if self.s.move_budget_per_h > 0:
            movable = np.array([self.book.orders_in_hour(v, snap.time) < self.s.move_budget_per_h
                                for v in veh.tolist()])
        allowed, blocked = self._idle_gate(veh, snap.time, cols, movable)
        t = travel_times(ep, veh, cols.edge)
        pick = assign_idle(t, cols, base=base, own=own, movable=allowed, o_s=self.ctx.costs.o_s)
        moves: dict[int, int] = {}
        kinds: dict[int, str] = {}
        for i in np.flatnonzero(pick >= 0).tolist():
            e = int(cols.edge[pick[i]])
            if e == target[i]:
                continue
            v = int(veh[i])
            moves[v], kinds[v] = e, KINDS[int(cols.kind[pick[i]])]
            self.book.order(v, snap.time)
        self.stats.update({
            "s_idle": len(veh), "s_moving": int(moving.sum()),
            "s_kept": int((moving & (pick < 0)).sum()) if self.s.commit_moves else 0,
            "s_budget_blocked": int(blocked.sum()),
            "s_moves_rebalance": sum(1 for k in kinds.values() if k == "rebalance"),
            "s_moves_anticipatory": sum(1 for k in kinds.values() if k == "anticipatory")})
        return moves, kinds

    def _idle_gate(self, veh: np.ndarray, time: float, cols: Columns,
                   movable: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(allowed, blocked)``: ``(n_vehicles, n_columns)`` which columns each vehicle may
        take, and ``(n_vehicles,)`` the vehicles held back from every order. ``movable`` (the
        move budget) gates every column; ``reposition_min_idle_s`` gates every column
        (``reposition_min_idle_scope = "all"``) or the anticipatory ones only."""
        allowed = np.repeat(movable[:, None], len(cols.edge), axis=1)
        blocked = ~movable
        if self.s.reposition_min_idle_s <= 0:
            return allowed, blocked
        old = np.array([self.book.idle_for(v, time) >= self.s.reposition_min_idle_s
                        for v in veh.tolist()], dtype=bool)
        if self.s.reposition_min_idle_scope == "all":
            return allowed & old[:, None], blocked | ~old
        gated = cols.kind == KINDS.index("anticipatory")
        return allowed & (old[:, None] | ~gated[None, :]), blocked

    def _rate_columns(self, ep: Any, where: np.ndarray, here: np.ndarray, theta: float,
                      rate_values: np.ndarray) -> tuple[Columns, np.ndarray, np.ndarray]:
        """Today's worth (Θ·R at a node, one vehicle per node) as columns."""
        values = np.maximum(theta * np.asarray(rate_values, dtype=float), 0.0)
        edges_of = node_edges(ep)
        cand = np.flatnonzero((values > 0) & (edges_of >= 0))
        n = len(cand)
        cols = Columns(edges_of[cand], values[cand], np.full(n, self.s.reposition_max_s),
                       np.full(n, KINDS.index("anticipatory")), cand)
        return cols, values[where], np.stack([here, where], axis=1)

    def _deficit_columns(self, ep: Any, veh: np.ndarray, where: np.ndarray,
                         result: DispatchResult,
                         theta: float) -> tuple[Columns, np.ndarray, np.ndarray]:
        """Region slots: the k-th vehicle sent to a region is worth Θ times its k-th
        marginal; each vehicle's own worth is its marginal where it is counted."""
        d = self.deficit
        assert d is not None
        supply = d.supply(self.ctx.net, ep.snapshot.vehicles, plans=result.routes,
                          at=self._moving_at(dict(result.reposition)))
        reg = d.regions.node_region
        own_reg = reg[where]
        worth = theta * d.region_value(d.covered(supply), 0.0)[own_reg]
        slot_reg, slot_worth = d.slots(supply, max_slots=len(veh),
                                       min_worth=self.s.deficit_min_worth)
        centre_edge = node_edges(ep)[d.regions.centers]
        ok = centre_edge[slot_reg] >= 0
        slot_reg, slot_worth = slot_reg[ok], slot_worth[ok]
        n = len(slot_reg)
        cols = Columns(centre_edge[slot_reg], theta * slot_worth,
                       np.full(n, self.s.reposition_max_s),
                       np.full(n, KINDS.index("anticipatory")), slot_reg)
        self._supply_stats(supply)
        return cols, worth, own_reg[:, None]

    def _origin_columns(self, origins: Sequence[int], theta: float) -> Columns:
        """The rebalancer's targets (distinct rejected origins), worth Θ·rebalance_worth,
        within ``rebalance_max_s`` of a vehicle (0: any distance)."""
        edges = np.array(sorted({int(o) for o in origins}), dtype=np.int64)
        n = len(edges)
        reach = self.s.rebalance_max_s if self.s.rebalance_max_s > 0 else np.inf
        return Columns(edges, np.full(n, theta * self.s.rebalance_worth), np.full(n, reach),
                       np.full(n, KINDS.index("rebalance")), -2 - np.arange(n))
