"""sumo_ridepool: ridepooling microsimulation on Eclipse SUMO with anticipatory dispatching.

Python API (``docs/api.md``): :func:`run` one scenario, :class:`Result` of a run (also
``Result.load(run_dir)``), :func:`sweep` a grid of variants. Imported on first use, so
``import sumo_ridepool`` stays light.
"""

from __future__ import annotations

from typing import Any

from ._version import __version__ as __version__

__all__ = ["Result", "run", "sweep"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from . import api

        return getattr(api, name)
    msg = f"module 'sumo_ridepool' has no attribute {name!r}"
    raise AttributeError(msg)
