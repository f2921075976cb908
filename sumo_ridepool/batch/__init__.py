"""Batch comparisons: grids of scenario variants run on Dask (:mod:`.sweep`, :mod:`.grid`)."""

from .grid import ALIASES, DayTemplate, Grid, RunSpec, Variant, resolve_key
from .sweep import SweepConfig, SweepResult, execute_run, run_sweep

__all__ = [
    "ALIASES",
    "DayTemplate",
    "Grid",
    "RunSpec",
    "SweepConfig",
    "SweepResult",
    "Variant",
    "execute_run",
    "resolve_key",
    "run_sweep",
]
