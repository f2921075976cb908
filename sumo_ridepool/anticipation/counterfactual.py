"""Counterfactual diagnostics: what the anticipation changed, epoch by epoch (issue 13).

With ``anticipation.counterfactual = true``, after each assignment the same snapshot is
dispatched again by a second RTV with no hooks (no rewards, no artificial requests; the
dispatcher's own settings, including the tightened pruning of the artificial technique,
are kept), and the two results are compared. The run follows the anticipatory result only:
the counterfactual never touches the simulation, so a run with the diagnostics makes the
same decisions as one without (tested).

Per epoch (columns ``d_cf_*`` of ``epochs.parquet``):

``cf_plans_differ``
    vehicles whose returned plan differs.
``cf_stop_orders_differ``
    of those, vehicles serving the same requests in another order.
``cf_vehicle_choices_differ``
    pool requests (new or reassignable) served in both but by different vehicles.
``cf_rejections_differ``
    pool requests rejected in exactly one of the two; ``cf_rejected`` the counterfactual's
    rejections (``rejected`` is the run's).
``cf_repositions_differ``
    vehicles sent to a different (or no) rebalancing target.
``cf_reward_usd``
    Θ·R of the chosen plans (vehicles whose plan serves a pool request: those with a chosen
    trip), evaluated on the returned real plans (artificial stops are stripped before the
    result is returned, so with artificial requests this is approximate).
``cf_objective_usd``, ``cf_objective_plain_usd``
    Adjusted ILP objective of the run's choice (including every pool rejection penalty) and
    the plain objective of the counterfactual's.
``cf_reward_ratio``, ``cf_reward_share``
    With ``U = cf_objective_usd + cf_reward_usd`` the chosen solution's cost without the
    reward: ``cf_reward_usd / U`` (may exceed 1: the reward outweighs the costs it is added
    to) and the reward's share of the objective's terms, ``cf_reward_usd / (|cf_reward_usd|
    + U)`` (in [0, 1] for a reward).

:meth:`Counterfactual.summary` gives the run totals for ``summary.json`` (``cf_*``; the
medians of the reward share and ratio are over the epochs that paid a reward,
``cf_epochs_rewarded``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..dispatch.rtv.hooks import AssignmentHooks, NodeAdjustment
from ..model import DispatchResult, Request, Snapshot, Stop, StopKind
from ..network import RoadNetwork
from .nodes import idle_node, last_node


def final_plans(snap: Snapshot, res: DispatchResult) -> list[tuple[Stop, ...]]:
    """Every vehicle's plan after ``res`` (unchanged vehicles keep theirs)."""
    return [tuple(res.routes.get(v.id, v.stops)) for v in snap.vehicles]


def pool_requests(snap: Snapshot) -> list[int]:
    """Requests the assignment re-decides: not on board and not a vehicle's fixed next pickup."""
    fixed = set()
    for v in snap.vehicles:
        first = next((s for s in v.stops if s.kind == StopKind.PICKUP), None)
        if first is not None:
            fixed.add(first.request)
    return [i for i in snap.requests if i not in snap.pickup_time and i not in fixed]


def compare_results(snap: Snapshot, a: DispatchResult, b: DispatchResult) -> dict[str, int]:
    """Counts of differing decisions between two results for the same snapshot."""
    pa, pb = final_plans(snap, a), final_plans(snap, b)
    plans = orders = 0
    for x, y in zip(pa, pb, strict=False):
        if x != y:
            plans += 1
            if {(s.request, s.kind) for s in x} == {(s.request, s.kind) for s in y}:
                orders += 1
    own_a = {s.request: v for v, p in enumerate(pa) for s in p}
    own_b = {s.request: v for v, p in enumerate(pb) for s in p}
    rej_a, rej_b = set(a.rejected), set(b.rejected)
    choices = rejections = 0
    for r in pool_requests(snap):
        va = -1 if r in rej_a else own_a.get(r, -1)
        vb = -1 if r in rej_b else own_b.get(r, -1)
        if (va < 0) != (vb < 0):
            rejections += 1
        elif va >= 0 and va != vb:
            choices += 1
    repos = sum(1 for v in set(a.reposition) | set(b.reposition)
                if a.reposition.get(v) != b.reposition.get(v))
    return {"cf_plans_differ": plans, "cf_stop_orders_differ": orders,
            "cf_vehicle_choices_differ": choices, "cf_rejections_differ": rejections,
            "cf_rejected": len(rej_b), "cf_repositions_differ": repos}


def plan_node(net: RoadNetwork, snap: Snapshot, v: int, plan: tuple[Stop, ...], at: str,
              requests: dict[int, Request]) -> int:
    """LN (``at = "last"``) or IN (``"idle"``) of a vehicle's plan."""
    veh = snap.vehicles[v]
    if at == "last":
        return last_node(net, veh, plan)
    return idle_node(net, veh, plan, requests)


def reward_of(net: RoadNetwork, snap: Snapshot, res: DispatchResult,
              adj: NodeAdjustment | None) -> float:
    """Θ·R ($, positive for a reward) of the plans that took a trip in ``res``."""
    if adj is None:
        return 0.0
    pool = set(pool_requests(snap))
    total = 0.0
    for v, plan in enumerate(final_plans(snap, res)):
        if not any(s.request in pool for s in plan):
            continue  # no trip chosen: no reward (hooks.py)
        a = float(adj.values[plan_node(net, snap, v, plan, adj.at, snap.requests)])
        if adj.relative:
            cur = snap.vehicles[v].stops
            a -= float(adj.values[plan_node(net, snap, v, cur, adj.at, snap.requests)])
        total -= a
    return total


class Counterfactual:
    """Re-dispatches each snapshot without anticipation and accumulates the differences.

    Parameters
    ----------
    ctx
        The run's dispatch context (its ``params`` as the run's RTV sees them).
    """

    def __init__(self, ctx: Any) -> None:
        from ..dispatch.rtv import RTVDispatcher

        self.net = ctx.net
        self.dispatcher = RTVDispatcher(ctx, hooks=AssignmentHooks())
        self.rows: list[dict[str, float]] = []

    def epoch(self, snap: Snapshot, res: DispatchResult, adj: NodeAdjustment | None,
              extra: list[Request]) -> dict[str, float]:
        """Compare ``res`` with the plain result for ``snap``; return the epoch's entries."""
        plain = self.dispatcher.dispatch(snap)
        row: dict[str, float] = dict(compare_results(snap, res, plain))
        pens = sum(snap.requests[i].penalty for i in pool_requests(snap))
        obj = float(res.stats.get("ilp_objective", math.nan)) + pens + sum(r.penalty for r in extra)
        reward = reward_of(self.net, snap, res, adj)
        cost = obj + reward  # the chosen solution's cost without the adjustment
        row["cf_reward_usd"] = reward
        row["cf_objective_usd"] = obj
        row["cf_objective_plain_usd"] = float(plain.stats.get("ilp_objective", math.nan)) + pens
        row["cf_reward_ratio"] = reward / cost if cost > 0 else math.nan
        row["cf_reward_share"] = (reward / (abs(reward) + cost)
                                  if abs(reward) + cost > 0 else math.nan)
        row["cf_changed"] = int(any(row[k] for k in ("cf_plans_differ", "cf_rejections_differ",
                                                     "cf_repositions_differ")))
        self.rows.append(row)
        return row

    def summary(self) -> dict[str, float]:
        """Run totals (``summary.json``)."""
        if not self.rows:
            return {"cf_epochs": 0}
        keys = ("cf_plans_differ", "cf_stop_orders_differ", "cf_vehicle_choices_differ",
                "cf_rejections_differ", "cf_rejected", "cf_repositions_differ", "cf_changed")
        out: dict[str, float] = {"cf_epochs": len(self.rows)}
        for k in keys:
            out[f"{k}_total"] = int(sum(r[k] for r in self.rows))
        out["cf_plans_differ_per_epoch"] = out["cf_plans_differ_total"] / len(self.rows)
        paid = [r for r in self.rows if r["cf_reward_usd"] != 0]  # epochs with a reward
        out["cf_epochs_rewarded"] = len(paid)
        for k in ("cf_reward_share", "cf_reward_ratio"):
            vals = np.array([r[k] for r in paid], dtype=float)
            out[f"{k}_median"] = float(np.nanmedian(vals)) if np.isfinite(vals).any() else math.nan
        out["cf_reward_usd_total"] = float(sum(r["cf_reward_usd"] for r in self.rows))
        return out
