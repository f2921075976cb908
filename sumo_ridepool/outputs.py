"""Run outputs: tables written as the run goes and the summary KPIs (SPEC §6).

Files in the run directory
--------------------------
``requests.parquet``   one row per accepted request: times of request, (first) assignment,
                       pickup and drop-off; wait, in-vehicle time, direct time, detour, delay;
                       final ``status`` (served / rejected / open) and ``reason``.
``refused.parquet``    input rows that never became requests, with the reason.
``vehicles.parquet``   per vehicle: VHT (h), distance, time idle / to pickup / occupied /
                       repositioning, end edge.
``epochs.parquet``     per epoch: counts and seconds per stage (one row group per flush).
``summary.json``       the KPIs below (``complete: false`` while the run is going on).
``commands.jsonl``     every state-changing SUMO call (SUMO mover), for replay.
``tripinfo.xml``, ``stops.xml``, ``sumo.log``   SUMO's own outputs.

KPI definitions
---------------
``rejection_rate`` = rejected / requests. ``mean_wait_s``, ``mean_detour_s`` (in-vehicle
time − direct time) and ``mean_delay_s`` (wait + detour) over served requests.
``vht_h`` = vehicle-hours with a plan or repositioning (idle parked time excluded).
``users_cost`` = (Σ_served [p_w·wait + p_v·detour] + p_KO·rejected) / requests: the paper's
average users' cost in $ per request. ``aposteriori_cost`` = Eq. 5:
Σ_served c_U + p_KO·rejected + p_O·VHT.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from .costs import CostParams


def write_table(df: pd.DataFrame, path: Path) -> None:
    """Write ``df`` as Parquet atomically (a killed run never leaves half a file)."""
    tmp = path.with_suffix(".tmp")
    df.to_parquet(tmp, index=False)
    tmp.replace(path)


def write_json(data: dict[str, Any], path: Path) -> None:
    """Write JSON atomically."""
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=2, default=_jsonable))
    tmp.replace(path)


def _jsonable(x: Any) -> Any:
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, Path):
        return str(x)
    msg = f"cannot write {type(x).__name__} to JSON"
    raise TypeError(msg)


class EpochWriter:
    """Appends epoch rows to ``epochs.parquet`` in row groups (schema fixed by the first)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.rows: list[dict[str, Any]] = []
        self._all: list[dict[str, Any]] = []

    def add(self, row: dict[str, Any]) -> None:
        """Queue one epoch row."""
        self.rows.append(row)

    def flush(self) -> None:
        """Rewrite the file with every row so far (cheap: one row per δ)."""
        if not self.rows:
            return
        self._all.extend(self.rows)
        self.rows = []
        df = pd.DataFrame(self._all)
        for c in df.columns:  # mixed stats (a solver name here, a number there) stay readable
            if df[c].dtype == object:
                df[c] = df[c].astype(str)
        write_table(df, self.path)

    def frame(self) -> pd.DataFrame:
        """All rows written so far."""
        return pd.DataFrame(self._all + self.rows)


def _mean(x: np.ndarray) -> float:
    return float(np.mean(x)) if len(x) else math.nan


def summarize(
    req: pd.DataFrame,
    veh: pd.DataFrame,
    costs: CostParams,
    *,
    refused_rows: int,
    omega_w: float,
    omega_d: float,
) -> dict[str, Any]:
    """Compute the summary KPIs from the request and vehicle tables (see module docstring)."""
    served = req[req["status"] == "served"]
    n = len(req)
    n_served = len(served)
    n_rej = int((req["status"] == "rejected").sum())
    n_open = int((req["status"] == "open").sum())
    wait = served["wait_s"].to_numpy(float)
    detour = served["detour_s"].to_numpy(float)
    delay = wait + detour
    cu = costs.w_s * wait.sum() + costs.v_s * detour.sum()
    vht = float(veh["vht_h"].sum()) if len(veh) else 0.0
    return {
        "requests": n,
        "served": n_served,
        "rejected": n_rej,
        "open": n_open,
        "refused_rows": int(refused_rows),
        "rejection_rate": n_rej / n if n else math.nan,
        "mean_wait_s": _mean(wait),
        "mean_detour_s": _mean(detour),
        "mean_delay_s": _mean(delay),
        "p95_wait_s": float(np.percentile(wait, 95)) if n_served else math.nan,
        "vht_h": vht,
        "distance_km": float(veh["distance_m"].sum()) / 1000.0 if len(veh) else 0.0,
        "users_cost": (cu + costs.p_ko * n_rej) / n if n else math.nan,
        "aposteriori_cost": cu + costs.p_ko * n_rej + costs.p_o * vht,
        "wait_violations": int((wait > omega_w + 1e-6).sum()),
        "delay_violations": int((delay > omega_d + 1e-6).sum()),
        "max_wait_excess_s": float(max(wait.max() - omega_w, 0.0)) if n_served else 0.0,
        "max_delay_excess_s": float(max(delay.max() - omega_d, 0.0)) if n_served else 0.0,
    }
