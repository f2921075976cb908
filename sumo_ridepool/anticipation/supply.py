"""Supply-aware values and the one assignment of the idle vehicles (beyond the paper).

The paper values a node by its rate R(node): where requests appear, whoever is already there.
After Wallar et al. (2018, "Vehicle rebalancing for mobility-on-demand systems with
ride-sharing", cited by the paper for its zones), the value of sending capacity somewhere is
its *shortage*: the demand expected there over a horizon minus the capacity expected there.

:class:`Regions`
    The nodes grouped around centres, every node within ``t_M`` of its centre (greedy set
    cover of :mod:`sumo_ridepool.rates.zones`, Wallar's regions; no ILP, so it is cheap and
    the same on every machine).
:class:`DeficitModel`
    Per region: the demand rate per second (an exponential average of the configured rate's
    per-node counts), the supply (idle vehicles, vehicles repositioning there, vehicles whose
    plans end there before the horizon, weighted by the share of the horizon left) and the
    worth of one more vehicle, ``Σ_{j=1..κ} P(N ≥ κ·(s−1) + j)`` for the ``s``-th vehicle,
    ``N ~ Poisson(rate · horizon)``: the requests it can expect to take.
:class:`MoveBook`
    The moves ordered so far (target, kind, order times): a vehicle repositioning is supply
    at its target, keeps it under ``commit_moves``, and has a move budget per hour.
:func:`assign_idle`
    One ``scipy.optimize.linear_sum_assignment`` of the idle vehicles to target columns ($
    value − p_O·t), each vehicle also offered its own "stay / keep" column.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.stats import poisson

from ..model import Snapshot, Stop, VehicleState
from ..rates.zones import assign_to_centers, coverage, greedy_cover

KINDS = ("rebalance", "anticipatory")


@dataclass(frozen=True)
class Regions:
    """A partition of the nodes: ``node_region[u]`` = index of ``u``'s centre in ``centers``."""

    centers: np.ndarray
    node_region: np.ndarray

    @property
    def n(self) -> int:
        """Number of regions."""
        return len(self.centers)

    @classmethod
    def cover(cls, times: np.ndarray, t_max: float) -> Regions:
        """Greedy cover within ``t_max`` seconds (ties: lowest node), nodes to their closest
        centre."""
        times = np.asarray(times)
        centers = greedy_cover(coverage(times, t_max))
        return cls(centers, assign_to_centers(times, centers))

    def reach_kernel(self, times: np.ndarray,
                     reach_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(src, dst, w)``: a vehicle in region ``src`` covers region ``dst`` with weight
        ``w = 1 − t(centre_src, centre_dst) / reach_s`` (pairs with ``w > 0``; every region
        covers itself with weight 1)."""
        c = np.asarray(self.centers, dtype=np.int64)
        t = np.asarray(times)[np.ix_(c, c)].astype(float)
        w = np.where(np.isfinite(t), 1.0 - t / float(reach_s), 0.0)
        np.fill_diagonal(w, 1.0)
        src, dst = np.nonzero(w > 0)
        return src.astype(np.int64), dst.astype(np.int64), w[src, dst]


def plan_end(net: Any, vehicle: VehicleState, stops: Sequence[Stop]) -> tuple[int, float]:
    """``(node, seconds)``: where and in how long ``stops`` end (shortest times, no dwell)."""
    node = int(vehicle.next_node)
    t = float(vehicle.offset_s)
    times, efrom, eto, etime = net.times, net.edge_from, net.edge_to, net.edge_time
    for s in stops:
        e = int(s.edge)
        if e == vehicle.edge and node == int(eto[e]) and t == vehicle.offset_s:
            continue  # the stop is at the end of the edge the vehicle is on
        t += float(times[node, int(efrom[e])]) + float(etime[e])
        node = int(eto[e])
    return node, t


@dataclass
class DeficitModel:
    """Demand, supply and the worth of one more vehicle, per region.

    Parameters
    ----------
    regions
        The regions.
    horizon_s
        Horizon of the expected demand and supply (s).
    per_vehicle
        κ: requests one vehicle is expected to take over the horizon.
    ema_epochs
        Memory of the exponential average of the rate (weight ``1/ema_epochs`` to the newest).
    kernel
        ``None`` (default): a vehicle counts only in its own region. Else
        :meth:`Regions.reach_kernel`'s ``(src, dst, w)``: a region's supply is the vehicles
        of every region covering it, weighted (:meth:`covered`), and a vehicle at a region
        is worth the sum over the regions it covers of ``w`` times their marginal
        (:meth:`region_value`), so a move to a region that nearby vehicles already cover
        gains little.
    """

    regions: Regions
    horizon_s: float = 600.0
    per_vehicle: int = 1
    ema_epochs: int = 10
    rate_s: np.ndarray | None = None  # requests per second per region
    _last_t: float = 0.0
    kernel: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def observe(self, time: float, node_counts: np.ndarray) -> None:
        """Fold the per-node counts since the last call (at ``time``) into the rate."""
        dt = float(time) - self._last_t
        if dt <= 0:
            return
        self._last_t = float(time)
        counts = np.bincount(self.regions.node_region, weights=np.asarray(node_counts, float),
                             minlength=self.regions.n)
        now = counts / dt
        if self.rate_s is None:
            self.rate_s = now
        else:
            self.rate_s = self.rate_s + (now - self.rate_s) / float(self.ema_epochs)

    @property
    def mean_demand(self) -> np.ndarray:
        """Expected requests per region over the horizon."""
        if self.rate_s is None:
            return np.zeros(self.regions.n)
        return self.rate_s * self.horizon_s

    def supply(self, net: Any, vehicles: Sequence[VehicleState], *,
               plans: Mapping[int, Sequence[Stop]], at: Mapping[int, int]) -> np.ndarray:
        """Vehicles expected per region within the horizon.

        ``at[v]``: the node a vehicle without stops is (or is going) at; ``plans[v]``: the
        stops of the others, each counted at its plan's end with weight
        ``(horizon − t_end) / horizon`` (0 past the horizon).
        """
        out = np.zeros(self.regions.n)
        reg = self.regions.node_region
        for v in vehicles:
            stops = plans.get(v.id, v.stops)
            if not stops:
                out[reg[int(at.get(v.id, v.next_node))]] += 1.0
                continue
            node, t_end = plan_end(net, v, stops)
            if t_end < self.horizon_s:
                out[reg[node]] += 1.0 - t_end / self.horizon_s
        return out

    def marginal(self, region: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Requests the ``s``-th vehicle of ``region`` can expect to take (``s >= 1``, may be
        fractional): ``Σ_{j=1..κ} P(N ≥ κ·(s − 1) + j)``, ``N ~ Poisson(mean_demand)``."""
        mu = self.mean_demand[np.asarray(region, dtype=np.int64)]
        base = self.per_vehicle * (np.maximum(np.asarray(s, dtype=float), 1.0) - 1.0)
        out = np.zeros(np.broadcast(mu, base).shape)
        for j in range(1, self.per_vehicle + 1):
            k = np.ceil(base + j - 1e-9) - 1.0  # P(N >= x) = P(N > ceil(x) - 1)
            out += poisson.sf(k, mu)
        return out

    def covered(self, supply: np.ndarray) -> np.ndarray:
        """Per region: the vehicles covering it (its own supply without a kernel; else
        ``Σ_src w(src, region) · supply[src]``)."""
        if self.kernel is None:
            return supply
        src, dst, w = self.kernel
        return np.bincount(dst, weights=w * np.asarray(supply, float)[src],
                           minlength=self.regions.n)

    def region_value(self, covered: np.ndarray, k: float) -> np.ndarray:
        """Per region ``a``: what the ``k``-th vehicle added at ``a`` can expect to take
        (``k = 0``: a vehicle already counted there), given the :meth:`covered` supply.

        Without a kernel the ``(covered + k)``-th marginal of ``a``; with one,
        ``Σ_b w(a, b) · marginal(b, covered[b] + k · w(a, b))``.
        """
        if self.kernel is None:
            return self.marginal(np.arange(self.regions.n), covered + k)
        src, dst, w = self.kernel
        part = w * self.marginal(dst, covered[dst] + k * w)
        return np.bincount(src, weights=part, minlength=self.regions.n)

    def node_worth(self, supply: np.ndarray) -> np.ndarray:
        """Per node: what one more vehicle in its region can expect to take."""
        return self.region_value(self.covered(supply), 1.0)[self.regions.node_region]

    def slots(self, supply: np.ndarray, *, max_slots: int,
              min_worth: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
        """``(region, worth)`` of the vehicles one could add: the ``k``-th added to a region is
        worth its :meth:`region_value` at ``k`` (without a kernel: its ``(supply + k)``-th
        marginal); slots worth less than ``min_worth`` (requests) and beyond
        ``max_slots`` per region are left out."""
        regions, worth = [], []
        if max_slots <= 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        idx = np.arange(self.regions.n)
        cov = self.covered(supply)
        for k in range(1, max_slots + 1):
            m = self.region_value(cov, float(k))[idx]
            keep = m >= min_worth
            if not keep.any():
                break
            regions.append(idx[keep])
            worth.append(m[keep])
            idx = idx[keep]
        if not regions:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        return np.concatenate(regions), np.concatenate(worth)


@dataclass
class MoveBook:
    """Moves under way (``vehicle -> target edge``, their kind) and each vehicle's order times."""

    targets: dict[int, int] = field(default_factory=dict)
    kinds: dict[int, str] = field(default_factory=dict)
    orders: dict[int, deque] = field(default_factory=dict)
    idle_since: dict[int, float] = field(default_factory=dict)

    def refresh(self, snapshot: Snapshot) -> None:
        """Forget the moves of vehicles that got stops or reached their target edge; note
        since when each vehicle has been idle (first seen without stops)."""
        for v in snapshot.vehicles:
            if v.idle:
                self.idle_since.setdefault(v.id, float(snapshot.time))
            else:
                self.idle_since.pop(v.id, None)
            e = self.targets.get(v.id)
            if e is not None and (not v.idle or v.edge == e):
                del self.targets[v.id]
                self.kinds.pop(v.id, None)

    def record(self, routes: Mapping[int, Sequence[Stop]], reposition: Mapping[int, int],
               kinds: Mapping[int, str]) -> None:
        """After an assignment: vehicles with a new plan drop their move; new moves start."""
        for v, stops in routes.items():
            if stops:
                self.targets.pop(v, None)
                self.kinds.pop(v, None)
        for v, e in reposition.items():
            if not routes.get(v):
                self.targets[v] = int(e)
                self.kinds[v] = kinds.get(v, "rebalance")

    def idle_for(self, v: int, time: float) -> float:
        """Seconds ``v`` has been idle at ``time`` (0 if not seen idle by :meth:`refresh`)."""
        return float(time) - self.idle_since.get(v, float(time))

    def order(self, v: int, time: float) -> None:
        """Count an order (a move or a re-target) of ``v`` at ``time``."""
        self.orders.setdefault(v, deque()).append(float(time))

    def orders_in_hour(self, v: int, time: float) -> int:
        """Orders of ``v`` in the hour up to ``time``."""
        q = self.orders.get(v)
        if not q:
            return 0
        while q and q[0] <= time - 3600.0:
            q.popleft()
        return len(q)


@dataclass(frozen=True)
class Columns:
    """Targets of an assignment: edge, $ value, largest travel time, kind (index into
    :data:`KINDS`) and group (a vehicle never takes a column of its own group)."""

    edge: np.ndarray
    value: np.ndarray
    max_s: np.ndarray
    kind: np.ndarray
    group: np.ndarray

    @classmethod
    def concat(cls, parts: Sequence[Columns]) -> Columns:
        """One set of columns from several."""
        return cls(*(np.concatenate([getattr(p, f) for p in parts])
                     for f in ("edge", "value", "max_s", "kind", "group")))


def assign_idle(t: np.ndarray, cols: Columns, *, base: np.ndarray, own: np.ndarray,
                movable: np.ndarray, o_s: float) -> np.ndarray:
    """Column chosen by each vehicle (``-1``: stay or keep its move).

    Maximises ``Σ (value_j − o_s · t[i, j])`` over the vehicles moved plus ``Σ base_i`` over
    the others (one column per vehicle, one vehicle per column;
    ``scipy.optimize.linear_sum_assignment``). A vehicle takes a column only if it is
    reachable within the column's ``max_s``, not of one of the vehicle's own groups, the
    vehicle is ``movable`` and it gains strictly more than ``base``.

    Parameters
    ----------
    t
        ``(n_vehicles, n_columns)`` travel times (s), ``inf`` unreachable.
    cols
        The columns.
    base
        ``(n_vehicles,)`` $ of staying (or keeping the move under way, hysteresis included).
    own
        ``(n_vehicles, g)`` groups each vehicle may not take (``-1`` pads).
    movable
        ``(n_vehicles,)`` whether the vehicle may be given an order (its move budget), or
        ``(n_vehicles, n_columns)`` whether it may take each column (a minimum idle time that
        holds back the anticipatory columns only).
    o_s
        $ per second of driving.
    """
    nv, nc = t.shape
    out = np.full(nv, -1, dtype=np.int64)
    if nv == 0 or nc == 0:
        return out
    gain = cols.value[None, :] - o_s * t
    ok = np.isfinite(t) & (t <= cols.max_s[None, :])
    ok &= movable[:, None] if movable.ndim == 1 else movable
    ok &= gain > base[:, None] + 1e-12
    for g in range(own.shape[1]):
        ok &= cols.group[None, :] != own[:, g][:, None]
    if not ok.any():
        return out
    rows_any = np.flatnonzero(ok.any(axis=1))
    cols_any = np.flatnonzero(ok.any(axis=0))
    sub_ok = ok[np.ix_(rows_any, cols_any)]
    sub_gain = np.where(sub_ok, gain[np.ix_(rows_any, cols_any)], 0.0)
    b = base[rows_any]
    big = float(np.abs(sub_gain).max(initial=0.0) + np.abs(b).max(initial=0.0) + 1.0) * 4
    n = len(rows_any)
    cost = np.full((n, len(cols_any) + n), big)
    cost[:, : len(cols_any)] = np.where(sub_ok, -sub_gain, big)
    cost[np.arange(n), len(cols_any) + np.arange(n)] = -b
    rows, picked = linear_sum_assignment(cost)
    for i, j in zip(rows.tolist(), picked.tolist(), strict=True):
        if j < len(cols_any) and sub_ok[i, j]:
            out[rows_any[i]] = cols_any[j]
    return out
