"""Historical generation rate Gen_H (paper §4, after Alonso-Mora et al. 2017, predictive).

.. math::

    Gen_H(z, \\tau_i) = \\sum_{u \\in z} \\sum_{d \\in \\mathcal{D}}
        \\frac{G(u, d, \\tau_{i-1}, \\tau_i)}{|\\mathcal{D}|},
    \\qquad Gen_H(u, \\tau_i) = Gen_H(z, \\tau_i)\\ \\forall u \\in z,

the mean over the ``D`` past days (default 9) of the requests that emerged from zone ``z`` in
the window ``[tau_{i-1}, tau_i)`` (left-closed, right-open) of those days. "All the zones
begin with a nil generation rate": the first call returns zeros (it has no ``tau_{i-1}``),
unless ``start_time`` is given, in which case the first window is ``[start_time, tau_1)``.

History input: a list of past days in chronological order (the **last** ``days`` entries
are used), each either an ``(k, 2)`` array of ``(time_s, origin_node)`` rows, a pair
``(time_s, origin_node)`` of arrays, or a DataFrame with columns ``time_s`` and
``origin_node``. ``time_s`` must use the same clock as the ``time`` passed to
:meth:`HistoricalRate.update` (e.g. seconds since the scenario start, the same hour of day).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .base import check_time, node_array
from .zones import Zones


def _day_arrays(day: Any, index: int, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """``(time_s, origin_node)`` arrays of one day, validated."""
    if hasattr(day, "columns"):
        missing = {"time_s", "origin_node"} - set(day.columns)
        if missing:
            msg = f"history day {index}: missing column(s) {sorted(missing)}"
            raise ValueError(msg)
        t, nodes = day["time_s"].to_numpy(), day["origin_node"].to_numpy()
    elif isinstance(day, tuple) and len(day) == 2:
        t, nodes = np.asarray(day[0]), np.asarray(day[1])
    else:
        arr = np.asarray(day)
        if arr.size == 0:
            return np.zeros(0), np.zeros(0, dtype=np.int64)
        if arr.ndim != 2 or arr.shape[1] != 2:
            msg = (
                f"history day {index}: expected (k, 2) rows of (time_s, origin_node), "
                f"got shape {arr.shape}"
            )
            raise ValueError(msg)
        t, nodes = arr[:, 0], arr[:, 1]
    t = np.asarray(t, dtype=np.float64)
    if t.shape != np.shape(nodes) or t.ndim != 1:
        msg = f"history day {index}: time_s and origin_node must be 1-D of equal length"
        raise ValueError(msg)
    if not np.all(np.isfinite(t)):
        msg = f"history day {index}: time_s has non-finite values"
        raise ValueError(msg)
    nodes = node_array(nodes, n_nodes, f"history day {index}: origin_node")
    order = np.argsort(t, kind="stable")
    return t[order], nodes[order]


class HistoricalRate:
    """Gen_H: per-zone mean count of past days in the epoch's window.

    Parameters
    ----------
    zones
        The zones.
    history
        Past days (see the module docstring); at least ``days`` of them.
    days
        ``|D|``, the number of most recent days averaged (default 9).
    start_time
        Start of the first window; ``None`` (default) makes the first epoch's rate 0.

    Raises
    ------
    ValueError
        If ``history`` has fewer than ``days`` days or a day is malformed.
    """

    kind = "gen"
    name = "gen_h"

    def __init__(
        self,
        zones: Zones,
        history: Sequence[Any],
        *,
        days: int = 9,
        start_time: float | None = None,
    ) -> None:
        if history is None or len(history) < days:
            got = 0 if history is None else len(history)
            msg = f"rate 'gen_h' needs history of at least days={days} past days, got {got}"
            raise ValueError(msg)
        self.zones = zones
        self.n_nodes = len(zones.node_zone)
        self.days = int(days)
        used = list(history)[-self.days :]
        self._times: list[np.ndarray] = []
        self._zone_of: list[np.ndarray] = []
        for i, day in enumerate(used):
            t, nodes = _day_arrays(day, i, self.n_nodes)
            self._times.append(t)
            self._zone_of.append(zones.node_zone[nodes])
        self._last: float | None = None if start_time is None else float(start_time)
        self._started = start_time is not None

    def window_rate(self, t0: float, t1: float) -> np.ndarray:
        """Mean per-zone count over the days in ``[t0, t1)`` (zone values, length M)."""
        total = np.zeros(self.zones.n_zones, dtype=np.float64)
        for t, z in zip(self._times, self._zone_of, strict=True):
            lo, hi = np.searchsorted(t, [t0, t1], side="left")
            total += np.bincount(z[lo:hi], minlength=self.zones.n_zones)
        return total / self.days

    def update(self, time: float, generated: np.ndarray, rejected: np.ndarray) -> np.ndarray:
        """Rate of every node for the window since the previous epoch (arrays are ignored)."""
        t = check_time(self.name, self._last, time)
        if not self._started:
            self._started = True
            self._last = t
            return np.zeros(self.n_nodes, dtype=np.float64)
        t0, self._last = float(self._last or 0.0), t
        return self.zones.spread(self.window_rate(t0, t))
