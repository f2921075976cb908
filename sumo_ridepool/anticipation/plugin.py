"""The anticipation plug-in handed to the RTV through its hook seam.

The simulation calls :meth:`Anticipation.begin_epoch` before each assignment (the rate is
updated with the requests that emerged since the last assignment and the origins rejected in
the previous one) and :meth:`Anticipation.end_epoch` after it. The RTV calls
:meth:`extra_requests` (artificial requests) and :meth:`node_adjustment` (rewards −Θ·R at LN
or IN) through :mod:`sumo_ridepool.dispatch.rtv.hooks`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd

from ..dispatch.base import DispatchContext
from ..dispatch.rtv.hooks import NodeAdjustment
from ..model import DispatchResult, Request, Snapshot
from ..rates import make_rate
from ..rates.record import RateRecorder
from .artificial import ArtificialRequests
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
        msg = f"unknown [rates] key(s) {', '.join('rates.' + k for k in unknown)}; known: {', '.join(sorted(known))}"
        raise ValueError(msg)
    own = DEFAULT_PARAMS[rate.lower()]
    return {k: v for k, v in table.items() if k in own}


class Anticipation:
    """Rewards and/or artificial requests for one run.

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
        self.ctx = ctx
        net = ctx.net
        params = rate_parameters(settings.rate, rate_params)
        self.rate = make_rate(settings.rate, net, seed=ctx.seed, params=params, history=history)
        self.recorder = RateRecorder(self.rate.name, net.n_nodes)
        self.values = np.zeros(net.n_nodes)
        self._rejected_nodes = np.zeros(0, dtype=np.int64)
        self._epoch = 0
        self.artificial = None
        if settings.artificial:
            self.artificial = ArtificialRequests(
                net, ctx.rng(salt=4242), m=settings.m, phi=settings.phi, gamma=settings.gamma,
                p_ko=ctx.costs.p_ko, omega_w=ctx.omega_w, omega_d=ctx.omega_d,
                window_epochs=settings.dest_window_epochs, tolerance=settings.dest_tolerance)
        self._extra: list[Request] = []

    # ------------------------------------------------------------------ simulation side
    def begin_epoch(self, snap: Snapshot) -> None:
        """Update the rate with this epoch's events (before the assignment)."""
        self._epoch += 1
        net = self.ctx.net
        new = [snap.requests[i] for i in snap.new]
        generated = net.edge_to[np.array([r.origin for r in new], dtype=np.int64)]
        self.values = self.rate.update(snap.time, generated, self._rejected_nodes)
        self.recorder.record(self._epoch, snap.time, self.values)
        self._extra = []
        if self.artificial is not None:
            self.artificial.observe(np.array([r.direct_s for r in new]))
            self._extra = self.artificial.draw(snap.time, self.values)

    def end_epoch(self, snap: Snapshot, result: DispatchResult) -> None:
        """Remember the origins rejected in this assignment (for the next rejection rate)."""
        origins = [snap.requests[i].origin for i in result.rejected if i in snap.requests]
        self._rejected_nodes = self.ctx.net.edge_to[np.array(origins, dtype=np.int64)]

    def write(self, out_dir: Path) -> None:
        """Write ``rates.parquet`` (the rate per node and epoch, nonzero entries)."""
        self.recorder.write(Path(out_dir) / "rates.parquet")

    # ------------------------------------------------------------------ RTV hooks
    def extra_requests(self, snapshot: Snapshot) -> list[Request]:
        """This epoch's artificial requests (none without the technique)."""
        return list(self._extra)

    def node_adjustment(self, snapshot: Snapshot) -> NodeAdjustment | None:
        """Rewards: −Θ·R per node at LN or IN (``None`` when off or Θ = 0)."""
        if not self.s.rewards or self.s.theta == 0:
            return None
        return NodeAdjustment(-self.s.theta * self.values, "last" if self.s.node == "ln" else "idle")


def make_anticipation(settings: Mapping[str, Any], rate_params: Mapping[str, Any],
                      ctx: DispatchContext, scn: Any) -> Anticipation:
    """Build the plug-in from the scenario's ``[anticipation]`` and ``[rates]`` tables.

    Also tightens the RTV's per-request vehicle pruning when artificial requests are on
    (``anticipation.prune_k``).
    """
    s = AnticipationSettings.from_mapping(settings, str(getattr(scn, "sidecar", "[anticipation]")))
    history = None
    if s.rate.lower() == "gen_h":
        files = list(rate_params.get("history_files", []))
        if not files:
            msg = f"{getattr(scn, 'sidecar', '')}: rate gen_h needs rates.history_files (past days)"
            raise ValueError(msg)
        history = load_history(files, scn.sidecar.parent, ctx,
                               float(scn.settings["scenario"]["horizon_s"]),
                               float(rate_params.get("history_snap_max_m", 200.0)))
    if s.artificial and s.prune_k > 0:
        ctx.params["max_vehicles_per_request"] = s.prune_k
    if rate_params.get("zones_file") and hasattr(scn, "path"):  # relative to the sidecar
        rate_params = {**rate_params, "zones_file": str(scn.path(str(rate_params["zones_file"])))}
    return Anticipation(s, rate_params, ctx, history)
