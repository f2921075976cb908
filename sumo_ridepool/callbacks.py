"""What the loop tells a run's plug-ins besides dispatching: one object, no-op defaults.

:class:`~sumo_ridepool.simulation.Simulation` calls these methods on the ``callbacks`` object
it is given (PyVRP style: override what you need, nothing is looked up with ``getattr``).
The anticipation dispatcher (:class:`~sumo_ridepool.anticipation.dispatcher.
AnticipatingDispatcher`) is one: it writes ``rates.parquet`` and adds its ``cf_*`` entries.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


class RunCallbacks:
    """No-op callbacks of a run (the default)."""

    def write(self, out_dir: Path) -> None:
        """Write extra outputs into the run directory (every flush of the run's tables)."""

    def summary(self) -> dict[str, Any]:
        """Extra entries for ``summary.json`` (every flush)."""
        return {}
