"""Check a converted net: SUMO's driven travel times against reference edge times.

One probe vehicle per random origin/destination edge pair drives the route
``simulation.findRoute`` gives (libsumo, step length 1 s, departures spaced so that the probes
hardly meet); its tripinfo ``duration`` is compared with the sum of the reference times of the
route's edges (first and last edge included: a probe departs at position 0 of its first edge
with speed 0 and arrives at the end of its last edge).

The probes run in :mod:`sumo_ridepool.movers.probes` (only ``movers/`` talks to SUMO).
libsumo runs in-process and allows one simulation per process at a time, so call
:func:`measure_driven_times` from a process that runs no other simulation (the CLI
``tools/manhattan_net.py --check N`` does).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..movers.probes import measure_driven_times

__all__ = ["measure_driven_times", "summarize"]


def summarize(df: pd.DataFrame) -> dict[str, float]:
    """Summary of :func:`measure_driven_times`: counts, mean/median/p90 errors, total ratio."""
    ok = df[np.isfinite(df["sumo_s"])]
    return {
        "pairs": len(df),
        "arrived": len(ok),
        "mean_ref_s": float(ok["ref_s"].mean()),
        "mean_sumo_s": float(ok["sumo_s"].mean()),
        "mean_diff_s": float(ok["diff_s"].mean()),
        "mean_abs_diff_s": float(ok["diff_s"].abs().mean()),
        "mean_rel_err": float(ok["rel_err"].mean()),
        "median_rel_err": float(ok["rel_err"].median()),
        "p90_abs_rel_err": float(ok["rel_err"].abs().quantile(0.9)),
        "total_ratio": float(ok["sumo_s"].sum() / ok["ref_s"].sum()),
        "router_vs_ref_max_abs_s": float((ok["router_s"] - ok["ref_s"]).abs().max()),
    }
