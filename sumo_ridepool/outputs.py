"""Run outputs: tables written as the run goes and the summary KPIs (SPEC §6).

Files in the run directory
--------------------------
``requests.parquet``   one row per accepted request: times of request, (first) assignment,
                       pickup and drop-off; wait, in-vehicle time, direct time, detour, delay;
                       final ``status`` (served / rejected / open) and ``reason``.
``refused.parquet``    input rows that never became requests, with the reason.
``vehicles.parquet``   per vehicle: VHT (h), distance, time idle / to pickup / occupied /
                       repositioning, end edge.
``epochs.parquet``     per epoch: counts and seconds per stage (one row group appended per
                       flush with ``pyarrow.parquet.ParquetWriter``; the file gets its footer
                       when the run ends, so after a ``kill -9`` it is unreadable and
                       ``summary.json`` still says ``status: running``).
``summary.json``       the KPIs below and ``status``: ``running`` while the run goes on,
                       ``complete``, ``interrupted`` (SIGINT/SIGTERM) or ``failed`` (with
                       ``error``); ``simulated_until_s`` is the simulation time reached.
                       Strict JSON: a KPI without a value (e.g. no request served) is ``null``.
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

import contextlib
import json
import math
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from .costs import CostParams
from .parquet import read_arrow


def write_failed(path: Path, tmp: Path, exc: OSError) -> OSError:
    """The error of a failed atomic write, naming ``path``; the temporary file is removed."""
    with contextlib.suppress(OSError):  # the folder became read-only: nothing more to clean
        tmp.unlink(missing_ok=True)
    why = exc.strerror or str(exc)
    return OSError(exc.errno, f"could not write {path} ({why})")


def write_table(df: pd.DataFrame, path: Path) -> None:
    """Write ``df`` as Parquet atomically (a killed run never leaves half a file).

    Raises
    ------
    OSError
        Naming ``path`` (disk full, file size limit, read-only folder); no temporary file
        is left behind.
    """
    tmp = path.with_suffix(".tmp")
    try:
        df.to_parquet(tmp, index=False)
        tmp.replace(path)
    except OSError as exc:
        raise write_failed(path, tmp, exc) from exc


def write_json(data: dict[str, Any], path: Path) -> None:
    """Write strict JSON atomically (NaN and ±inf become ``null``); errors: :func:`write_table`."""
    tmp = path.with_suffix(".tmp")
    text = json.dumps(strict_json(data), indent=2, allow_nan=False)
    try:
        tmp.write_text(text)
        tmp.replace(path)
    except OSError as exc:
        raise write_failed(path, tmp, exc) from exc


def strict_json(x: Any) -> Any:
    """``x`` with numpy scalars as Python numbers, paths as text and non-finite floats as None."""
    if isinstance(x, dict):
        return {str(k): strict_json(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [strict_json(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, Path):
        return str(x)
    if x is None or isinstance(x, str):
        return x
    msg = f"cannot write {type(x).__name__} to JSON"
    raise TypeError(msg)


def onboard_profile(req: pd.DataFrame) -> pd.DataFrame:
    """Passengers on board of each vehicle after each pickup, from the realised times only.

    Independent of any plan: every request with a pickup time adds its passengers to the
    vehicle that picked it up at ``t_pickup`` and removes them at ``t_dropoff`` (drop-offs
    at the same instant first). Returns columns ``vehicle, time_s, load`` (one row per pickup).
    """
    picked = req[np.isfinite(req["t_pickup"].to_numpy(float)) & (req["vehicle"] >= 0)]
    if picked.empty:
        return pd.DataFrame({"vehicle": [], "time_s": [], "load": []})
    pax = picked["passengers"].to_numpy(np.int64)
    veh = picked["vehicle"].to_numpy(np.int64)
    t_up = picked["t_pickup"].to_numpy(float)
    t_down = picked["t_dropoff"].to_numpy(float)
    has_down = np.isfinite(t_down)
    ev = pd.DataFrame({
        "vehicle": np.concatenate([veh, veh[has_down]]),
        "time_s": np.concatenate([t_up, t_down[has_down]]),
        "order": np.concatenate([np.ones(len(veh)), np.zeros(int(has_down.sum()))]),
        "delta": np.concatenate([pax, -pax[has_down]]),
    }).sort_values(["vehicle", "time_s", "order"], kind="stable")
    ev["load"] = ev.groupby("vehicle")["delta"].cumsum()
    ups = ev[ev["order"] == 1]
    return ups[["vehicle", "time_s", "load"]].reset_index(drop=True)


class EpochWriter:
    """Writes epoch rows to ``epochs.parquet``, one row group per :meth:`flush`.

    The schema is fixed by the first flush: ``epoch`` int64, every other numeric or boolean
    stat float64, anything else text. A stat that first appears later (or does not fit its
    column) goes into the text column ``extra`` as JSON, so nothing is dropped.

    Crash safety: each flush writes its rows as one complete Parquet file
    ``epochs.parts/part-NNNNN.parquet`` (atomically: written aside, then renamed), so after a
    ``kill -9`` every flushed epoch is still readable (``pandas.read_parquet`` of the folder).
    :meth:`close` joins the parts into ``epochs.parquet`` (one row group per part, nothing
    rewritten in between) and removes the folder.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.parts = self.path.with_suffix(".parts")
        self.rows: list[dict[str, Any]] = []
        self._all: list[dict[str, Any]] = []
        self._n_parts = 0
        self._schema: pa.Schema | None = None

    def add(self, row: dict[str, Any]) -> None:
        """Queue one epoch row."""
        self.rows.append(row)

    @staticmethod
    def _kind(values: list[Any]) -> pa.DataType:
        if all(v is None or isinstance(v, (bool, int, float, np.bool_, np.integer, np.floating))
               for v in values):
            return pa.float64()
        return pa.string()

    def _fit(self, name: str, typ: pa.DataType, value: Any) -> tuple[bool, Any]:
        if value is None:
            return True, None
        if name == "epoch" or typ == pa.float64():
            if isinstance(value, (bool, int, float, np.bool_, np.integer, np.floating)):
                return True, int(value) if name == "epoch" else float(value)
            return False, None
        return True, str(value)

    def flush(self) -> None:
        """Append the queued rows as one row group."""
        if not self.rows:
            return
        rows, self.rows = self.rows, []
        self._all.extend(rows)
        if self._schema is None:
            names = list(dict.fromkeys(k for r in rows for k in r if k != "extra"))
            fields = [pa.field(n, pa.int64() if n == "epoch" else
                               self._kind([r.get(n) for r in rows])) for n in names]
            self._schema = pa.schema([*fields, pa.field("extra", pa.string())])
        cols: dict[str, list[Any]] = {f.name: [] for f in self._schema}
        for r in rows:
            extra: dict[str, Any] = {}
            for f in self._schema:
                if f.name == "extra":
                    continue
                ok, v = self._fit(f.name, f.type, r.get(f.name))
                cols[f.name].append(v)
                if not ok:
                    extra[f.name] = r[f.name]
            extra.update({k: v for k, v in r.items() if k not in cols})
            cols["extra"].append(json.dumps(strict_json(extra), default=str) if extra else "")
        table = pa.table(cols, schema=self._schema)
        self.parts.mkdir(parents=True, exist_ok=True)
        part = self.parts / f"part-{self._n_parts:05d}.parquet"
        tmp = part.with_name(part.name + f".tmp{os.getpid()}")
        try:
            pq.write_table(table, tmp)
            os.replace(tmp, part)
        except OSError as exc:
            raise write_failed(part, tmp, exc) from exc
        self._n_parts += 1

    def close(self) -> None:
        """Write the queued rows and join the parts into ``epochs.parquet``."""
        self.flush()
        if self._n_parts:
            tmp = self.path.with_name(self.path.name + f".tmp{os.getpid()}")
            try:
                with pq.ParquetWriter(tmp, self._schema) as writer:
                    for k in range(self._n_parts):
                        part = self.parts / f"part-{k:05d}.parquet"
                        writer.write_table(read_arrow(part))  # `k=v` folders: no column
                os.replace(tmp, self.path)
            except OSError as exc:
                raise write_failed(self.path, tmp, exc) from exc
            shutil.rmtree(self.parts, ignore_errors=True)
        elif not self.path.exists():  # a run with no epoch still gets a readable (empty) table
            write_table(pd.DataFrame({"epoch": pd.Series([], dtype="int64")}), self.path)

    def frame(self) -> pd.DataFrame:
        """All rows so far."""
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
