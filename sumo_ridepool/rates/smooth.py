"""Smooth rates Gen_S and Rej_S (paper Eq. ``Eq:Smooth``).

.. math::

    Gen_S(u, \\tau_i) = \\sum_{w \\in V} \\frac{Gen_B(w, \\tau_i)}{\\psi + t_V(u, w)}

and likewise Rej_S from Rej_B. ``t_V(u, w)`` is the shortest travel time **from** ``u`` **to**
``w`` (row ``u`` of :attr:`RoadNetwork.times`): a vehicle at ``u`` is rewarded for the demand
it can reach. The node's own count enters with weight ``1/psi`` (``t_V(u, u) = 0``).
Unreachable pairs (``t_V = inf``) contribute 0.

Units
-----
``t_V`` and ``psi`` are in **seconds** by default. The paper lists ``psi = 1`` without a unit,
but its glossary gives the only travel-time-like parameter in seconds (``t_M`` = 150 [s]) and
the Manhattan graph it uses stores edge travel times in seconds; in seconds the smooth rate
keeps the scale of the basic rate (own node weight 1, a node one minute away ~1/61), which
fits the single Θ range (0-6) the paper sweeps for all rates. A different unit can be chosen
with the parameter ``time_unit_s`` (e.g. 60 for minutes), which divides ``t_V`` and is also
the unit of ``psi``.

Computation
-----------
Only nodes with a nonzero basic count matter, so the product is a dense matrix-vector product
over those columns: ``rates = (1 / (psi + T[:, nz] / unit)) @ counts[nz]`` in float64. It equals
the full ``n x n`` product (``1/(psi + inf) = 0`` handles unreachable pairs) without storing an
``n x n`` kernel.
"""

from __future__ import annotations

import numpy as np

from .base import check_time
from .basic import BasicRate


class SmoothRate:
    """Gen_S / Rej_S.

    Parameters
    ----------
    times
        ``(n, n)`` shortest travel times (s), ``inf`` when unreachable.
    kind
        ``"gen"`` or ``"rej"``.
    psi
        Tuning parameter ψ (> 0), in units of ``time_unit_s`` seconds (default 1 s).
    time_unit_s
        Seconds per time unit of ``t_V`` and ``psi`` (default 1: seconds).
    """

    def __init__(
        self, times: np.ndarray, kind: str, *, psi: float = 1.0, time_unit_s: float = 1.0
    ) -> None:
        times = np.asarray(times)
        if times.ndim != 2 or times.shape[0] != times.shape[1]:
            msg = f"times must be a square matrix, got shape {times.shape}"
            raise ValueError(msg)
        if not psi > 0 or not np.isfinite(psi):
            msg = f"psi must be finite and > 0, got {psi!r}"
            raise ValueError(msg)
        if not time_unit_s > 0 or not np.isfinite(time_unit_s):
            msg = f"time_unit_s must be finite and > 0, got {time_unit_s!r}"
            raise ValueError(msg)
        self._basic = BasicRate(times.shape[0], kind)
        self.kind = kind
        self.name = f"{kind}_s"
        self.times = times
        self.psi = float(psi)
        self.time_unit_s = float(time_unit_s)
        self._last: float | None = None

    def smooth(self, counts: np.ndarray) -> np.ndarray:
        """Smooth a per-node count vector (the kernel product; no state change)."""
        counts = np.asarray(counts, dtype=np.float64)
        nz = np.flatnonzero(counts)
        if nz.size == 0:
            return np.zeros(self.times.shape[0], dtype=np.float64)
        t = self.times[:, nz].astype(np.float64)
        if self.time_unit_s != 1.0:
            t /= self.time_unit_s
        kernel = 1.0 / (self.psi + t)  # inf -> 0: unreachable pairs contribute nothing
        return kernel @ counts[nz]

    def update(self, time: float, generated: np.ndarray, rejected: np.ndarray) -> np.ndarray:
        """Return the smooth rate of every node (see :class:`~.base.RateModel`)."""
        self._last = check_time(self.name, self._last, time)
        return self.smooth(self._basic.counts(generated, rejected))
