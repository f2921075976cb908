"""Basic rates Gen_B and Rej_B (paper Eq. ``EqBasic``).

.. math::

    Gen_B(u, \\tau_i) = |\\{r \\in \\mathcal{R}_{e,\\tau_i} : o_r = u\\}|, \\qquad
    Rej_B(u, \\tau_i) = Rej(\\tau_{i-1}, u),

i.e. the number of requests that emerged at ``u`` since the last assignment, and the number of
requests from ``u`` rejected in the previous assignment (zero at the first epoch, which the
caller's empty ``rejected`` array gives).
"""

from __future__ import annotations

import numpy as np

from .base import check_time, node_array, node_counts


class BasicRate:
    """Per-node count of the epoch's emerged (``kind="gen"``) or rejected (``"rej"``) requests.

    Parameters
    ----------
    n_nodes
        Number of network nodes.
    kind
        ``"gen"`` for Gen_B, ``"rej"`` for Rej_B.
    """

    def __init__(self, n_nodes: int, kind: str) -> None:
        if kind not in ("gen", "rej"):
            msg = f"kind must be 'gen' or 'rej', got {kind!r}"
            raise ValueError(msg)
        self.kind = kind
        self.name = f"{kind}_b"
        self.n_nodes = int(n_nodes)
        self._last: float | None = None

    def counts(self, generated: np.ndarray, rejected: np.ndarray) -> np.ndarray:
        """Basic rate of every node for this epoch's events (no state change)."""
        nodes = generated if self.kind == "gen" else rejected
        what = f"rate {self.name!r}: {'generated' if self.kind == 'gen' else 'rejected'}"
        return node_counts(node_array(nodes, self.n_nodes, what), self.n_nodes)

    def update(self, time: float, generated: np.ndarray, rejected: np.ndarray) -> np.ndarray:
        """Return the counts per node (see :class:`~sumo_ridepool.rates.base.RateModel`)."""
        self._last = check_time(self.name, self._last, time)
        return self.counts(generated, rejected)
