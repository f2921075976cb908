"""Particle-filter rates Gen_PF and Rej_PF (paper §4, after Wallar et al. 2018).

Per zone ``z`` there are ``eta`` particles :math:`\\lambda_{z\\ell}` with weights
:math:`w_{z\\ell}`. At every epoch, with :math:`G(z)` the zone's basic count (emerged requests
for Gen_PF, requests rejected in the previous assignment for Rej_PF):

1. resample ``eta`` particles per zone with replacement, probabilities = weights
   (multinomial resampling);
2. perturb: :math:`\\lambda = \\max(\\bar\\lambda + N(0, \\sigma^2), \\varepsilon)` - the
   paper's "almost-zero lower bound" (``floor``, default ``1e-6``);
3. weight by the Poisson pmf :math:`e^{-\\lambda}\\lambda^{G}/G!`, computed in log space;
4. normalise per zone (subtracting the zone's maximum log-weight first, so the weights can
   never all underflow to zero; a zone whose log-weights are not finite falls back to
   uniform weights);
5. zone rate :math:`= \\sum_\\ell w_{z\\ell}\\lambda_{z\\ell}`; every node of the zone gets it.

Initialisation: :math:`\\lambda_{z\\ell} \\sim U(\\varepsilon, \\lambda_{0})` independently
(``init_high`` :math:`= \\lambda_0`, default 10 requests per epoch, which covers the per-zone,
per-minute counts of Manhattan), :math:`w_{z\\ell} = 1/\\eta`. All randomness comes from one
``numpy.random.Generator`` seeded with ``seed``. Zones without nodes are allowed (their
``G`` is always 0; their rate reaches no node).
"""

from __future__ import annotations

import numpy as np
from scipy.special import gammaln

from .base import check_time, node_array
from .zones import Zones


class ParticleFilterRate:
    """Gen_PF / Rej_PF over a zone partition.

    Parameters
    ----------
    zones
        The zones (:func:`~sumo_ridepool.rates.zones.compute_zones`).
    kind
        ``"gen"`` or ``"rej"``.
    seed
        Seed of the random generator (initial particles, resampling, perturbation).
    eta
        Particles per zone (default 100).
    sigma2
        Perturbation variance σ² (default 0.05).
    floor
        Lower bound ε > 0 of the particles (default 1e-6).
    init_high
        Upper end of the uniform initial particles (default 10).
    """

    def __init__(
        self,
        zones: Zones,
        kind: str,
        *,
        seed: int,
        eta: int = 100,
        sigma2: float = 0.05,
        floor: float = 1e-6,
        init_high: float = 10.0,
    ) -> None:
        if kind not in ("gen", "rej"):
            msg = f"kind must be 'gen' or 'rej', got {kind!r}"
            raise ValueError(msg)
        if int(eta) < 1:
            msg = f"eta must be >= 1, got {eta!r}"
            raise ValueError(msg)
        if not (np.isfinite(sigma2) and sigma2 >= 0):
            msg = f"sigma2 must be finite and >= 0, got {sigma2!r}"
            raise ValueError(msg)
        if not (np.isfinite(floor) and floor > 0):
            msg = f"floor must be finite and > 0, got {floor!r}"
            raise ValueError(msg)
        if not (np.isfinite(init_high) and init_high > floor):
            msg = f"init_high must be finite and > floor={floor}, got {init_high!r}"
            raise ValueError(msg)
        self.kind = kind
        self.name = f"{kind}_pf"
        self.zones = zones
        self.n_nodes = len(zones.node_zone)
        self.eta = int(eta)
        self.sigma = float(np.sqrt(sigma2))
        self.floor = float(floor)
        self.rng = np.random.default_rng(seed)
        m = zones.n_zones
        self.particles = self.rng.uniform(self.floor, float(init_high), size=(m, self.eta))
        self.weights = np.full((m, self.eta), 1.0 / self.eta)
        self.zone_rate = (self.weights * self.particles).sum(axis=1)
        self._last: float | None = None

    # ------------------------------------------------------------------ steps
    def _resample(self) -> None:
        """Multinomial resampling of every zone's particles by weight (vectorised)."""
        m, eta = self.particles.shape
        cum = np.cumsum(self.weights, axis=1)
        cum /= cum[:, -1:]  # exact 1 at the end of every row
        offset = np.arange(m, dtype=np.float64)[:, None]
        u = self.rng.random((m, eta)) + offset
        idx = np.searchsorted((cum + offset).ravel(), u.ravel(), side="right")
        lo = (np.arange(m) * eta)[:, None]
        idx = np.clip(idx.reshape(m, eta), lo, lo + eta - 1)
        self.particles = self.particles.ravel()[idx]

    def step(self, counts: np.ndarray) -> np.ndarray:
        """One filter step with the zones' observed counts ``G(z)``; returns zone rates."""
        counts = np.asarray(counts, dtype=np.float64)
        self._resample()
        if self.sigma > 0:
            self.particles = self.particles + self.rng.normal(
                0.0, self.sigma, size=self.particles.shape
            )
        np.maximum(self.particles, self.floor, out=self.particles)
        g = counts[:, None]
        logw = -self.particles + g * np.log(self.particles) - gammaln(g + 1.0)
        logw -= logw.max(axis=1, keepdims=True)
        w = np.exp(logw)
        total = w.sum(axis=1, keepdims=True)
        bad = ~np.isfinite(total[:, 0]) | (total[:, 0] <= 0)
        w[bad] = 1.0
        total[bad] = self.eta
        self.weights = w / total
        self.zone_rate = (self.weights * self.particles).sum(axis=1)
        return self.zone_rate

    def update(self, time: float, generated: np.ndarray, rejected: np.ndarray) -> np.ndarray:
        """Filter step for epoch ``time``; returns the zone rate of every node."""
        self._last = check_time(self.name, self._last, time)
        nodes = generated if self.kind == "gen" else rejected
        what = f"rate {self.name!r}: {'generated' if self.kind == 'gen' else 'rejected'}"
        nodes = node_array(nodes, self.n_nodes, what)
        return self.zones.spread(self.step(self.zones.zone_counts(nodes)))
