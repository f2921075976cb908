"""Anticipation as a dispatcher: owns the whole epoch around an inner (RTV) dispatcher.

Every epoch: update the rates with the epoch's events (``begin_epoch``), let the inner
dispatcher assign with this epoch's adjustment (rewards, artificial requests: it holds the
plug-in as its hooks), then record the outcome (``end_epoch``: rejected origins, adaptive Θ/Γ,
counterfactual diagnostics). The loop sees one dispatcher and one callbacks object.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..callbacks import RunCallbacks
from ..dispatch.base import Dispatcher
from ..model import DispatchResult, Snapshot
from .plugin import Anticipation


class AnticipatingDispatcher(RunCallbacks):
    """``inner`` dispatching with the anticipation plug-in ``anticipation``.

    Parameters
    ----------
    inner
        The dispatcher that assigns (the RTV, built with ``hooks=anticipation``).
    anticipation
        The plug-in (rates, rewards, artificial requests).
    """

    def __init__(self, inner: Dispatcher, anticipation: Anticipation) -> None:
        self.inner = inner
        self.anticipation = anticipation
        self.name = inner.name

    def dispatch(self, snapshot: Snapshot) -> DispatchResult:
        """Update the rates, assign with the inner dispatcher, record the outcome."""
        self.anticipation.begin_epoch(snapshot)
        result = self.inner.dispatch(snapshot)
        self.anticipation.end_epoch(snapshot, result)
        return result

    def write(self, out_dir: Path) -> None:
        """``rates.parquet``."""
        self.anticipation.write(out_dir)

    def summary(self) -> dict[str, Any]:
        """Counterfactual totals (``cf_*``) when on."""
        return self.anticipation.summary()
