"""The anticipation plug-in handed to the RTV through its hook seam.

The simulation calls :meth:`Anticipation.begin_epoch` before each assignment (the rate is
updated with the requests that emerged since the last assignment and the origins rejected in
the previous one) and :meth:`Anticipation.end_epoch` after it. The RTV calls
:meth:`extra_requests` (artificial requests) and :meth:`node_adjustment` (rewards −Θ·R at LN
or IN, in the ``absolute``, ``relative`` or ``smoothed`` form) through
:mod:`sumo_ridepool.dispatch.rtv.hooks`. ``end_epoch`` also runs the adaptive Θ/Γ controller
(:mod:`.adaptive`) and the counterfactual diagnostics (:mod:`.counterfactual`), and adds
their entries to the result's ``stats`` (``epochs.parquet`` columns ``d_a_*``, ``d_cf_*``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from ..dispatch.base import DispatchContext
from ..dispatch.rtv.hooks import AssignmentHooks, IdleValues, NodeAdjustment
from ..model import DispatchResult, Request, Snapshot
from ..rates import make_rate
from ..rates.historical import HistoricalRate
from ..rates.particle import ParticleFilterRate
from ..rates.record import RateRecorder
from .adaptive import RejectionController
from .artificial import ArtificialRequests

if TYPE_CHECKING:
    from .alternatives import Alternatives
    from .counterfactual import Counterfactual
    from .reposition import Repositioner
from ..settings import RatesSettings, Settings
from .settings import AnticipationSettings

RATE_SETTING_KEYS = ("history_files", "history_snap_max_m")


def load_history(files: list[str], base: Path, ctx: DispatchContext, horizon_s: float,
                 snap_max_m: float) -> list[pd.DataFrame]:
    """Past days for ``gen_h``: request tables in the project format → (time_s, origin_node)."""
    from ..requests import load_requests

    days = []
    for f in files:
        p = Path(f) if Path(f).is_absolute() else base / f
        t = load_requests(p, ctx.net, horizon_s=horizon_s, snap_max_m=snap_max_m)
        days.append(pd.DataFrame({"time_s": t.accepted["time_s"].to_numpy(),
                                  "origin_node": ctx.net.edge_to[t.accepted["origin"].to_numpy()]}))
    return days


def rate_parameters(rate: str, table: Mapping[str, Any]) -> dict[str, Any]:
    """The ``[rates]`` keys that ``rate`` takes.

    ``[rates]`` may hold parameters of several rates (a sweep over ``anticipation.rate``
    shares one table): each rate gets its own, and a key that no rate knows is an error.
    """
    from ..rates.factory import DEFAULT_PARAMS

    known = set().union(*(set(p) for p in DEFAULT_PARAMS.values())) | set(RATE_SETTING_KEYS)
    unknown = sorted(set(table) - known)
    if unknown:
        msg = (f"unknown [rates] key(s) {', '.join('rates.' + k for k in unknown)}; known: "
               f"{', '.join(sorted(known))}")
        raise ValueError(msg)
    own = DEFAULT_PARAMS[rate.lower()]
    return {k: v for k, v in table.items() if k in own}


class Anticipation(AssignmentHooks):
    """Rewards and/or artificial requests for one run (the RTV's hook object).

    Parameters
    ----------
    settings
        Validated ``[anticipation]`` settings.
    rate_params
        The ``[rates]`` table: parameters of the chosen rate (see
        :data:`sumo_ridepool.rates.factory.DEFAULT_PARAMS`) plus ``history_files`` for
        ``gen_h``.
    ctx
        The dispatch context (network, costs, constraints, seed).
    history
        Past days for ``gen_h``.
    """

    def __init__(self, settings: AnticipationSettings, rate_params: Mapping[str, Any],
                 ctx: DispatchContext, history: list[pd.DataFrame] | None = None) -> None:
        self.s = settings
        # the paper tightens the RV pruning when artificial requests are on (§6.3.3)
        self.max_vehicles_per_request = settings.prune_k if settings.artificial else 0
        self.ctx = ctx
        net = ctx.net
        params = rate_parameters(settings.rate, rate_params)
        self.rate = make_rate(settings.rate, net, seed=ctx.seed, params=params, history=history)
        # zone-level rates give every node of a zone its rate: the node count of each node's
        # zone turns that into a per-node demand (idle_objective = "coverage")
        self._zone_size = None
        if isinstance(self.rate, (ParticleFilterRate, HistoricalRate)):
            z = self.rate.zones
            self._zone_size = np.maximum(
                np.bincount(z.node_zone, minlength=z.n_zones).astype(float)[z.node_zone], 1.0)
        self.recorder = RateRecorder(self.rate.name, net.n_nodes)
        self.values = np.zeros(net.n_nodes)
        self._rejected_nodes = np.zeros(0, dtype=np.int64)
        self._epoch = 0
        self.artificial = None
        if settings.artificial:
            self.artificial = ArtificialRequests(
                net, ctx.rng(salt=4242), m=settings.m, phi=settings.phi, gamma=settings.gamma,
                p_ko=ctx.costs.ilp_penalty, omega_w=ctx.omega_w, omega_d=ctx.omega_d,
                window_epochs=settings.dest_window_epochs, tolerance=settings.dest_tolerance)
        self._extra: list[Request] = []
        self._reach = reach_matrix(net, settings.smooth_t) if (
            settings.rewards and settings.reward_form == "smoothed") else None
        self.controller = RejectionController(
            window_epochs=settings.adapt_window_epochs, max_factor=settings.adapt_max
        ) if settings.adaptive else None
        self.theta_now, self.gamma_now = settings.theta, settings.gamma
        self._adj: NodeAdjustment | None = None
        # built at the first epoch (ctx.params are final then)
        self.counterfactual: Counterfactual | None = None
        self._cover = None  # reach matrix of idle_objective = "coverage", built when first used
        self.alternatives: Alternatives | None = None  # likewise
        #: supply-aware values / committed moves / joint rebalancing (``value = "deficit"``,
        #: ``commit_moves``, ``move_budget_per_h``, ``joint_rebalance``)
        self.repositioner: Repositioner | None = None
        if settings.rewards and (settings.value == "deficit" or (
                settings.idle_reposition and settings.assigns_idle)):
            from .reposition import Repositioner

            self.repositioner = Repositioner(settings, ctx)

    # ------------------------------------------------------------------ simulation side
    def begin_epoch(self, snap: Snapshot) -> None:
        """Update the rate with this epoch's events (before the assignment)."""
        self._epoch += 1
        net = self.ctx.net
        new = [snap.requests[i] for i in snap.new]
        generated = net.edge_to[np.array([r.origin for r in new], dtype=np.int64)]
        self.values = self.rate.update(snap.time, generated, self._rejected_nodes)
        self.recorder.record(self._epoch, snap.time, self.values)
        if self.repositioner is not None:
            self.repositioner.begin(snap, self._demand_counts(generated))
        self._extra = []
        self._adj = None
        if self.controller is not None:
            f = self.controller.factor
            self.theta_now, self.gamma_now = self.s.theta * f, self.s.gamma * f
            if self.artificial is not None:
                self.artificial.gamma = self.gamma_now
        if self.artificial is not None:
            self.artificial.observe(np.array([r.direct_s for r in new]))
            self._extra = self.artificial.draw(snap.time, self.values)

    def end_epoch(self, snap: Snapshot, result: DispatchResult) -> None:
        """Remember the origins rejected in this assignment (for the next rejection rate)."""
        origins = [snap.requests[i].origin for i in result.rejected if i in snap.requests]
        self._rejected_nodes = self.ctx.net.edge_to[np.array(origins, dtype=np.int64)]
        stats: dict[str, Any] = {}
        if self.repositioner is not None:
            self.repositioner.end(result)
            stats.update(self.repositioner.stats)
        if self.controller is not None:
            stats["a_theta"], stats["a_gamma"] = self.theta_now, self.gamma_now
            self.controller.observe(len(snap.new), len(result.rejected))
        if self.s.counterfactual:
            from .counterfactual import Counterfactual

            if self.counterfactual is None:
                self.counterfactual = Counterfactual(self.ctx)
            stats.update(self.counterfactual.epoch(snap, result, self._adj, self._extra))
        if self.s.alternatives:
            from .alternatives import Alternatives

            if self.alternatives is None:
                self.alternatives = Alternatives(self.ctx)
            stats.update(self.alternatives.epoch(snap, self._epoch))
        if stats:
            result.stats = {**result.stats, **stats}

    def summary(self) -> dict[str, Any]:
        """Entries for ``summary.json``: counterfactual totals (``cf_*``), mean adaptive Θ/Γ."""
        out: dict[str, Any] = {}
        if self.counterfactual is not None:
            out.update(self.counterfactual.summary())
        if self.alternatives is not None:
            out.update(self.alternatives.summary())
        return out

    def write(self, out_dir: Path) -> None:
        """Write ``rates.parquet`` (the rate per node and epoch, nonzero entries) and, with
        the diagnostics on, ``alternatives.parquet``."""
        self.recorder.write(Path(out_dir) / "rates.parquet")
        if self.alternatives is not None:
            self.alternatives.write(Path(out_dir))

    # ------------------------------------------------------------------ RTV hooks
    def extra_requests(self, snapshot: Snapshot) -> list[Request]:
        """This epoch's artificial requests (none without the technique)."""
        return list(self._extra)

    def node_adjustment(self, snapshot: Snapshot) -> NodeAdjustment | None:
        """Rewards: −Θ·R per node at LN or IN (``None`` when off or Θ = 0).

        ``smoothed``: ``R`` summed over the nodes within ``smooth_t`` of the node;
        ``relative``: the RTV subtracts the adjustment of the vehicle's current plan
        (``NodeAdjustment.relative``); adaptive: Θ of this epoch (``theta_now``).
        """
        if not (self.s.rewards and self.s.route_rewards) or self.theta_now == 0:
            return None
        values = self._reward_values()
        where = "last" if self.s.node == "ln" else "idle"
        self._adj = NodeAdjustment(-self.theta_now * values, where,
                                   relative=self.s.reward_form == "relative")
        return self._adj

    def _reward_values(self) -> np.ndarray:
        """``R`` per node as the reward uses it (the rate, or its sum within ``smooth_t``;
        with ``value = "deficit"`` the worth of one more vehicle there)."""
        values = self.values
        if self.s.value == "deficit" and self.repositioner is not None:
            values = self.repositioner.node_worth()
        return values if self._reach is None else self._reach @ values

    def _demand_counts(self, generated: np.ndarray) -> np.ndarray:
        """This epoch's per-node counts of the configured rate (the deficit's demand): the
        emerged origins for gen_b/gen_s, the last rejected ones for rej_b/rej_s, the rate
        itself (per node) for the particle-filter and historical rates."""
        n = self.ctx.net.n_nodes
        name = self.rate.name.lower()
        if name in ("gen_b", "gen_s"):
            return np.bincount(generated, minlength=n).astype(float)
        if name in ("rej_b", "rej_s"):
            return np.bincount(self._rejected_nodes, minlength=n).astype(float)
        return self._node_demand()

    def _solve_idle(self, ep: Any, idle: list[int], origins: list[int],
                    result: DispatchResult) -> tuple[dict[int, int], dict[int, str]]:
        """The supply-aware assignment of the idle vehicles (``IdleValues.solve``)."""
        assert self.repositioner is not None
        rate_values = self._reward_values() if self.s.value == "rate" else self.values
        return self.repositioner.solve(ep, idle, origins, result, theta=self.theta_now,
                                       rate_values=rate_values)

    def idle_values(self, snapshot: Snapshot) -> IdleValues | None:
        """Idle repositioning (``anticipation.idle_reposition``): ``Θ·R`` per node, the reward
        a route ending there would earn, offered to the vehicles left idle (``None`` when off
        or Θ = 0)."""
        if not (self.s.rewards and self.s.idle_reposition) or self.theta_now == 0:
            return None
        if self.s.assigns_idle:
            return IdleValues(np.zeros(0), self.s.reposition_max_s, solve=self._solve_idle,
                              joint=self.s.joint_rebalance)
        if self.s.idle_objective == "coverage":
            if self._cover is None:
                self._cover = reach_matrix(self.ctx.net, self.s.cover_s)
            demand = np.maximum(self.theta_now * self._node_demand(), 0.0)
            return IdleValues(demand, self.s.reposition_max_s, cover=self._cover)
        values = np.maximum(self.theta_now * np.asarray(self._reward_values(), dtype=float), 0.0)
        return IdleValues(values, self.s.reposition_max_s)

    def _node_demand(self) -> np.ndarray:
        """The rate per node: a zone rate (given to every node of its zone) is divided by
        the zone's number of nodes, so that summing over nodes counts each zone once."""
        values = np.asarray(self.values, dtype=float)
        return values if self._zone_size is None else values / self._zone_size


def reach_matrix(net: Any, t_s: float):
    """Sparse 0/1 ``(n, n)``: entry ``(u, w)`` is 1 when ``t_V(u, w) <= t_s`` (from u to w)."""
    from scipy import sparse

    times = np.asarray(net.times)
    rows, cols = np.nonzero(times <= float(t_s))
    n = net.n_nodes
    return sparse.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))


def make_anticipation(settings: AnticipationSettings | Mapping[str, Any],
                      rates: RatesSettings | Mapping[str, Any], ctx: DispatchContext,
                      scn: Any) -> Anticipation:
    """Build the plug-in from the scenario's typed ``[anticipation]`` and ``[rates]`` sections
    (plain tables are validated first, as the loader does).

    Also tightens the RTV's per-request vehicle pruning when artificial requests are on
    (``anticipation.prune_k``).
    """
    source = str(getattr(scn, "sidecar", "[anticipation]"))
    s = (settings if isinstance(settings, AnticipationSettings)
         else AnticipationSettings.from_mapping(settings, source))
    if not isinstance(rates, RatesSettings):
        rate_parameters(s.rate, rates)  # unknown keys
        rates = Settings.from_mapping({"rates": dict(rates)}, source).rates
    rate_params: dict[str, Any] = rates.for_rate(s.rate)
    history = None
    if s.rate.lower() == "gen_h":
        if not rates.history_files:
            msg = f"{getattr(scn, 'sidecar', '')}: rate gen_h needs rates.history_files (past days)"
            raise ValueError(msg)
        history = load_history(list(rates.history_files), scn.sidecar.parent, ctx,
                               float(scn.st.scenario.horizon_s), rates.history_snap_max_m)
    if rate_params.get("zones_file") and hasattr(scn, "path"):  # relative to the sidecar
        rate_params = {**rate_params, "zones_file": str(scn.path(str(rate_params["zones_file"])))}
    return Anticipation(s, rate_params, ctx, history)
