"""Adaptive Θ / Γ: a multiplicative controller on the recent rejection rate (issue 13).

The paper leaves open how to choose Θ and Γ (§7). The controller keeps the configured value
as the weight of a typical epoch (the multiplier is about 1 on average over a run) and moves
it to the periods that reject more: at epoch k,

    ρ_W(k) = rejections / new requests over the last W epochs (before k),
    ρ̄(k)   = rejections / new requests over all epochs before k,
    f(k)   = clip(ρ_W(k) / ρ̄(k), 0, f_max)   (1 while nothing was rejected yet),

and the epoch uses Θ·f(k) (Γ·f(k)). It depends on counts only (deterministic, no wall
clock), has no target to tune per scenario (the reference is the run's own rate), and
``f = 0`` in a quiet period removes the reward entirely (the plain procedure for that
epoch).
"""

from __future__ import annotations

from collections import deque


class RejectionController:
    """The multiplier ``f(k)`` of Θ and Γ.

    Parameters
    ----------
    window_epochs
        ``W``.
    max_factor
        ``f_max``.
    """

    def __init__(self, *, window_epochs: int = 10, max_factor: float = 4.0) -> None:
        if window_epochs < 1 or max_factor < 1:
            msg = (f"window_epochs must be >= 1 and max_factor >= 1, got {window_epochs}, "
                   f"{max_factor}")
            raise ValueError(msg)
        self.max_factor = float(max_factor)
        self._recent: deque[tuple[int, int]] = deque(maxlen=int(window_epochs))
        self.total_new = 0
        self.total_rejected = 0

    def observe(self, n_new: int, n_rejected: int) -> None:
        """Record one epoch's new requests and rejections."""
        self._recent.append((int(n_new), int(n_rejected)))
        self.total_new += int(n_new)
        self.total_rejected += int(n_rejected)

    @property
    def factor(self) -> float:
        """``f`` for the next epoch."""
        if self.total_rejected == 0 or self.total_new == 0:
            return 1.0
        mean = self.total_rejected / self.total_new
        new = sum(n for n, _ in self._recent)
        rej = sum(r for _, r in self._recent)
        recent = rej / new if new else mean
        return min(max(recent / mean, 0.0), self.max_factor)
