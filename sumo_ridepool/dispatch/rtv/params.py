"""Settings of the RTV dispatcher (the scenario's ``[dispatcher]`` table).

The parameters are defined with every other setting in :mod:`sumo_ridepool.settings`
(:class:`~sumo_ridepool.settings.RTVParams`: defaults, help texts and checks beside each
field); this module keeps the name where the dispatcher reads it.
"""

from __future__ import annotations

from ...settings import SOLVERS, RTVParams

__all__ = ["SOLVERS", "RTVParams"]
