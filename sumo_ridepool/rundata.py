"""Reading a finished run directory back: one check for ``Result.load`` and ``report``.

A run directory is untrusted input (it may have been copied, edited or mixed with another
run): :func:`check_run` reads ``summary.json`` and the tables and refuses, with a message
naming the file, a run that is not ``complete``, a summary of the wrong shape (not an
object, a count that is not a non-negative integer, a KPI that is not a number, settings
that are not tables) and tables that contradict the summary (a row removed, a count
edited, refused rows that do not add up to ``input_rows``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd

from .parquet import read_frame

#: The KPIs ``python -m sumo_ridepool`` prints (besides ``run_dir``), in its order.
CLI_KPIS = ("requests", "served", "rejected", "open", "refused_rows", "rejection_rate",
            "mean_wait_s", "mean_detour_s", "mean_delay_s", "vht_h", "users_cost",
            "aposteriori_cost", "wall_s", "sumo_s", "dispatch_s")
#: Tables of a finished run and the columns :func:`check_run` requires in each.
TABLES: dict[str, tuple[str, ...]] = {
    "requests": ("id", "request", "time_s", "status", "reason", "vehicle", "wait_s",
                 "detour_s", "t_pickup", "t_dropoff", "passengers"),
    "vehicles": ("vehicle", "vht_h", "distance_m"),
    "epochs": ("epoch", "time_s"),
    "refused": (),
}
#: Summary counts checked (type and consistency with the tables).
COUNTS = ("requests", "served", "rejected", "open", "fleet", "refused_rows")


def _count_ok(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def read_summary(run_dir: Path) -> dict[str, Any]:
    """``summary.json`` of a finished run, checked for shape (see the module docstring).

    Raises
    ------
    FileNotFoundError
        If ``run_dir`` or its ``summary.json`` does not exist.
    ValueError
        If the run is not finished or the summary has the wrong shape.
    """
    path = run_dir / "summary.json"
    if not run_dir.is_dir():
        msg = f"{run_dir}: not a run directory"
        raise FileNotFoundError(msg)
    if not path.is_file():
        msg = f"{path} does not exist (not a run directory, or the run never started)"
        raise FileNotFoundError(msg)
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        msg = f"{path}: not valid JSON ({exc})"
        raise ValueError(msg) from exc
    if not isinstance(summary, dict):
        msg = f"{path}: expected a JSON object, got {type(summary).__name__}"
        raise ValueError(msg)
    status = summary.get("status")
    if status != "complete" or summary.get("complete") is not True:
        shown = status if isinstance(status, str) else type(status).__name__
        msg = (f"{run_dir}: the run is not finished (status {shown!r}); its tables are "
               "partial, so it is refused (summary.json has what was computed)")
        raise ValueError(msg)
    for key in COUNTS:
        if not _count_ok(summary.get(key)):
            msg = f"{path}: {key} must be a non-negative integer, got {summary.get(key)!r:.80}"
            raise ValueError(msg)
    for key in CLI_KPIS:
        v = summary.get(key)
        if v is not None and (not isinstance(v, (int, float)) or isinstance(v, bool)):
            msg = f"{path}: {key} must be a number, got {v!r:.80}"
            raise ValueError(msg)
    settings = summary.get("settings", {})
    if not isinstance(settings, dict) or not all(isinstance(v, dict) for v in settings.values()):
        msg = f"{path}: settings must be an object of tables ({{section: {{key: value}}}})"
        raise ValueError(msg)
    for key in ("sumocfg", "scenario", "dispatcher"):
        if summary.get(key) is not None and not isinstance(summary[key], str):
            msg = f"{path}: {key} must be text, got {summary[key]!r:.80}"
            raise ValueError(msg)
    return summary


def read_table(run_dir: Path, name: str) -> pd.DataFrame:
    """``<name>.parquet`` of a run, with the columns of :data:`TABLES`.

    Raises
    ------
    FileNotFoundError
        If the table does not exist.
    ValueError
        If it is not Parquet or lacks a column.
    """
    path = run_dir / f"{name}.parquet"
    if not path.is_file():
        msg = f"{path} does not exist (a finished run writes it)"
        raise FileNotFoundError(msg)
    import pyarrow as pa

    try:
        df = read_frame(path)  # a `k=v` folder is no column
    except (OSError, ValueError, pa.ArrowException) as exc:  # a file that is not Parquet
        msg = f"{path}: not a readable Parquet table ({type(exc).__name__}: {exc})"
        raise ValueError(msg) from exc
    missing = [c for c in TABLES[name] if c not in df.columns]
    if missing:
        msg = f"{path}: missing column(s) {', '.join(missing)}"
        raise ValueError(msg)
    return df


def check_run(run_dir: str | Path) -> tuple[dict[str, Any], dict[str, pd.DataFrame]]:
    """Read a finished run directory and check that its files belong to one run.

    Returns
    -------
    (dict, dict)
        ``summary.json`` and ``{name: table}`` of :data:`TABLES`.

    Raises
    ------
    FileNotFoundError
        If ``run_dir`` or one of its files does not exist.
    ValueError
        If the run is not finished, a file is malformed, or the tables contradict the
        summary.
    """
    run_dir = Path(run_dir)
    summary = read_summary(run_dir)
    tables = {name: read_table(run_dir, name) for name in TABLES}
    req, veh, ref = tables["requests"], tables["vehicles"], tables["refused"]
    status = req["status"].astype(str)
    checks = [
        ("requests", len(req)),
        ("served", int((status == "served").sum())),
        ("rejected", int((status == "rejected").sum())),
        ("open", int((status == "open").sum())),
        ("fleet", len(veh)),
        ("refused_rows", len(ref)),
    ]
    if "input_rows" in summary:
        checks.append(("input_rows", len(req) + len(ref)))
    for key, n in checks:
        if summary[key] != n:
            msg = (f"{run_dir}: summary.json says {key} = {summary[key]!r:.40} but the tables "
                   f"have {n}: the files do not belong to one run")
            raise ValueError(msg)
    if summary["served"] + summary["rejected"] + summary["open"] != summary["requests"]:
        msg = f"{run_dir}: summary.json: served + rejected + open != requests"
        raise ValueError(msg)
    return summary, tables
