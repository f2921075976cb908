"""Dispatchers: one protocol, one module per family.

A dispatcher is built once per run from a :class:`DispatchContext` and then called every
epoch with a :class:`~sumo_ridepool.model.Snapshot`; it returns a
:class:`~sumo_ridepool.model.DispatchResult`. It never touches SUMO.
"""

from __future__ import annotations

from .base import DispatchContext, Dispatcher, make_dispatcher, register

__all__ = ["DispatchContext", "Dispatcher", "make_dispatcher", "register"]
