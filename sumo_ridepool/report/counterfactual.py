"""``fig:Counterfactual``: decisions the anticipation changed over time (issue 13).

Built from the ``d_cf_*`` columns of ``epochs.parquet`` that runs with
``anticipation.counterfactual = true`` write (:mod:`sumo_ridepool.anticipation.counterfactual`).
Three panels, one line per group of runs (every axis but the seed; mean over seeds):
plans that differ from the plain procedure's per epoch, the accumulated rejections that
differ, and beside them the paper's accumulated-rejections curve (``rejected_cum``, the
baseline runs included).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from .data import ReportData, series_label
from .figures import FigureResult, Skip, _figure, _save

LABEL = "fig:Counterfactual"


def _mean_curve(data: ReportData, rows: pd.DataFrame, col: str,
                cum: bool = False) -> pd.Series | None:
    curves = []
    for d in rows["run_dir"]:
        ep = data.epochs(d)
        if col not in ep.columns:
            return None
        s = ep.set_index("epoch")[col].astype(float)
        curves.append(s.cumsum() if cum else s)
    return pd.concat(curves, axis=1).sort_index().ffill().mean(axis=1) if curves else None


def fig_counterfactual(data: ReportData, out: Path) -> FigureResult:
    """``fig:Counterfactual``: plans and rejections changed by the anticipation, over the epochs."""
    res = FigureResult(LABEL, "Decisions changed by the anticipation (counterfactual) and "
                              "accumulated rejections, over the epochs")
    keys = data.other_axes()
    df = data.table
    groups = list(df.groupby(keys, dropna=False, sort=True)) if keys else [((), df)]
    fig, axes = _figure(3, 4.3, 3.6)
    n_cf = 0
    for k, (group_key, g) in enumerate(groups):
        key = group_key if isinstance(group_key, tuple) else (group_key,)
        label = series_label(keys, key) if keys else "runs"
        style = {"linestyle": "-" if k % 2 == 0 else ":", "linewidth": 1.6, "label": label,
                 "color": f"C{k % 10}"}
        plans = _mean_curve(data, g, "d_cf_plans_differ")
        if plans is not None:
            n_cf += 1
            axes[0].plot(plans.index, plans.to_numpy(), **style)
            rej = _mean_curve(data, g, "d_cf_rejections_differ", cum=True)
            if rej is not None:
                axes[1].plot(rej.index, rej.to_numpy(), **style)
        cum = _mean_curve(data, g, "rejected_cum")
        if cum is not None:
            axes[2].plot(cum.index, cum.to_numpy(), **style)
    if n_cf == 0:
        raise Skip("no run has counterfactual diagnostics (anticipation.counterfactual = true)")
    ylabels = ("plans differing from the plain procedure", "rejections differing (accumulated)",
               "accumulated rejections")
    for ax, ylab in zip(axes, ylabels, strict=False):
        ax.set_xlabel("iteration (epoch)")
        ax.set_ylabel(ylab)
        ax.grid(alpha=0.3)
    axes[2].legend(fontsize=7)
    res.notes.append(f"{n_cf} of {len(groups)} groups with counterfactual diagnostics; mean over "
                     "seeds")
    res.file = _save(fig, out, LABEL, data.options)
    return res
