"""Artificial future requests (paper §3.3, SPEC §4).

Each epoch τ_i, ``m`` requests are drawn: origins from the generation rate (a node with
probability proportional to its rate, then one of the edges entering it), destinations so that
their direct travel time matches the mean direct time of the real requests of the recent
epochs (uniform among edges within ``tolerance`` of that mean, else the closest), request
times τ_i + k·φ for k = 1..m, rejection penalty Γ·p_KO. When the rate is zero everywhere, or
no real request has been seen yet, no artificial request is drawn that epoch.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ..model import Request
from ..network import RoadNetwork

ARTIFICIAL_ID0 = 1_000_000_000
"""Artificial request ids start here (real ids are row numbers of the request table)."""


class ArtificialRequests:
    """Draws the artificial requests of each epoch.

    Parameters
    ----------
    net
        Road network.
    rng
        Seeded generator.
    m, phi, gamma
        Number per epoch, spacing of their request times (s), penalty ratio Γ.
    p_ko, omega_w, omega_d
        Rejection cost and the constraints, as for real requests.
    window_epochs
        Number of recent epochs whose real requests set the target direct time.
    tolerance
        Relative tolerance of the destination's direct time.
    """

    def __init__(self, net: RoadNetwork, rng: np.random.Generator, *, m: int, phi: float,
                 gamma: float, p_ko: float, omega_w: float, omega_d: float,
                 window_epochs: int = 10, tolerance: float = 0.1) -> None:
        self.net = net
        self.rng = rng
        self.m, self.phi, self.gamma = int(m), float(phi), float(gamma)
        self.p_ko, self.omega_w, self.omega_d = float(p_ko), float(omega_w), float(omega_d)
        self.tolerance = float(tolerance)
        self._recent: deque[tuple[float, int]] = deque(maxlen=int(window_epochs))
        self._next_id = ARTIFICIAL_ID0
        edges = net.largest_scc_edges()
        self.edges = edges
        self._into: dict[int, np.ndarray] = {}
        order = np.argsort(net.edge_to[edges], kind="stable")
        to_sorted = net.edge_to[edges][order]
        nodes, starts = np.unique(to_sorted, return_index=True)
        ends = np.append(starts[1:], len(order))
        for u, a, b in zip(nodes.tolist(), starts.tolist(), ends.tolist(), strict=True):
            self._into[u] = edges[order[a:b]]
        self.node_ok = np.zeros(net.n_nodes, dtype=bool)
        self.node_ok[nodes] = True

    def observe(self, direct_times: np.ndarray) -> None:
        """Record the direct times of one epoch's new real requests."""
        d = np.asarray(direct_times, dtype=float)
        self._recent.append((float(d.sum()), len(d)))

    @property
    def target_direct_s(self) -> float:
        """Mean direct time of the real requests of the recent epochs (nan if none)."""
        total = sum(s for s, _ in self._recent)
        n = sum(k for _, k in self._recent)
        return total / n if n else float("nan")

    def draw(self, now: float, rates: np.ndarray) -> list[Request]:
        """The artificial requests of epoch ``now`` for a generation rate per node."""
        w = np.where(self.node_ok, np.maximum(np.asarray(rates, dtype=float), 0.0), 0.0)
        target = self.target_direct_s
        if self.m == 0 or w.sum() <= 0 or not np.isfinite(target):
            return []
        nodes = self.rng.choice(self.net.n_nodes, size=self.m, p=w / w.sum())
        out = []
        for k, u in enumerate(nodes.tolist(), start=1):
            cands = self._into[u]
            o = int(cands[self.rng.integers(len(cands))])
            t = self.net.loc_times(np.full(len(self.edges), o), self.edges)
            good = np.flatnonzero(np.isfinite(t) & (np.abs(t - target) <= self.tolerance * target)
                                  & (self.edges != o))
            if len(good):
                d = int(self.edges[good[self.rng.integers(len(good))]])
            else:
                dev = np.where(np.isfinite(t) & (self.edges != o), np.abs(t - target), np.inf)
                d = int(self.edges[int(np.argmin(dev))])
            direct = self.net.loc_time(o, d)
            tr = now + k * self.phi
            out.append(Request(self._next_id, tr, o, d, 1, direct, tr + self.omega_w,
                               tr + direct + self.omega_d, self.gamma * self.p_ko, artificial=True))
            self._next_id += 1
        return out
