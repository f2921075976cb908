"""Movers: what moves the vehicles between epochs.

``sumo`` drives them in SUMO (libsumo in-process, or traci for sumo-gui); ``python`` moves
them along the matrix shortest paths with exactly the dispatcher's travel times (the paper's
static-travel-time setting). Both implement :class:`~sumo_ridepool.movers.base.Mover`.
"""

from __future__ import annotations

from .base import Mover, MoverStats, StopEvent, VehicleColor, group_stops

__all__ = ["Mover", "MoverStats", "StopEvent", "VehicleColor", "group_stops"]
