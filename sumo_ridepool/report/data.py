"""What a report is built from: the runs of a sweep (or one run), their axes and roles.

A *sweep directory* holds ``sweep.parquet`` (see :mod:`sumo_ridepool.batch.sweep`); a *run
directory* holds ``summary.json``. Only finished runs (``status = done``; a run directory whose
``summary.json`` does not say ``status: complete`` is unfinished) are used.

Roles
-----
The paper's figures need particular axes; each role is found among the table's columns:

=========  ============================================================
theta      ``anticipation.theta`` (Θ of the rewards)
gamma      ``anticipation.gamma`` (Γ of the artificial requests)
rate       ``anticipation.rate`` (one of the seven rates)
node       ``anticipation.node`` (``ln`` last node / ``in`` idle node)
technique  ``anticipation.technique``
variant    ``variant`` (named bundles, ``--variant``)
day        ``day``, else ``build.window_start``, else ``requests.file``
seed       ``scenario.seed`` (replicates: averaged over)
=========  ============================================================

A role counts when its column varies over the finished runs (an *axis*). A sweep with any of
the anticipation roles (theta, gamma, rate, node, technique, variant, day) is an *anticipation
sweep*: a figure whose axis is missing is skipped with the reason. A sweep with none of them
(e.g. ``fleet.size`` × ``scenario.seed``) is *generic*: unless ``strict``, a figure draws its
KPIs against the first other axis instead (Θ → e.g. ``fleet.size``, days → seeds), and its
page entry says so.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..parquet import read_frame
from .paper import VECTOR_FORMATS, check_formats

log = logging.getLogger(__name__)

ROLE_COLUMNS: dict[str, tuple[str, ...]] = {
    "theta": ("anticipation.theta",),
    "gamma": ("anticipation.gamma",),
    "rate": ("anticipation.rate",),
    "node": ("anticipation.node",),
    "technique": ("anticipation.technique",),
    "variant": ("variant",),
    "day": ("day", "build.window_start", "requests.file"),
    "seed": ("scenario.seed",),
}
ANTICIPATION_ROLES = ("theta", "gamma", "rate", "node", "technique", "variant", "day")

RATE_LABELS = {
    "gen_b": "Gen_B",
    "rej_b": "Rej_B",
    "gen_s": "Gen_S",
    "rej_s": "Rej_S",
    "gen_pf": "Gen_PF",
    "rej_pf": "Rej_PF",
    "gen_h": "Gen_H",
}
NODE_LABELS = {"ln": "LN (last node)", "in": "IN (idle node)"}
SHORT = {
    "anticipation.theta": "Θ",
    "anticipation.gamma": "Γ",
    "anticipation.rate": "rate",
    "anticipation.node": "node",
    "anticipation.technique": "technique",
    "scenario.seed": "seed",
    "fleet.size": "fleet",
    "fleet.capacity": "capacity",
}

# columns that are bookkeeping, never axes
NOT_AXES = {
    "run_id",
    "status",
    "ran",
    "error",
    "run_dir",
    "sumocfg",
    "scenario.name",
    "sumo.gui",
    "sumo.draw_requests",
}


#: Fewest zones a zone map should have (fewer: a one-colour map, warned about).
MIN_ZONES = 3

#: Smallest ``t_M`` (s) :meth:`ReportData.zones` goes down to for a map with enough zones.
MIN_MAP_T_MAX = 20.0
#: Rates that use zones (a run with one of them is drawn on its own zones).
ZONE_RATES = ("gen_pf", "rej_pf", "gen_h")


def _used_zones(summary: dict[str, Any]) -> bool:
    """Whether the run's anticipation used particle-filter zones (then the maps use them)."""
    a = (summary.get("settings") or {}).get("anticipation") or {}
    return a.get("technique", "none") != "none" and str(a.get("rate", "")).lower() in ZONE_RATES


@dataclass
class ReportOptions:
    """Options of a report.

    Attributes
    ----------
    strict
        Never substitute another axis for a missing one (skip instead).
    t_max
        ``t_M`` (s) of the zones (default: the runs' ``rates.t_max``, else 150 s as the paper).
    zones_time_limit
        Time limit (s) of the zones ILP.
    mismatch_window_s
        ``r_z`` counts the requests that emerged in this window before the snapshot
        (default 10 epochs, 10·δ).
    dpi
        Resolution of the PNGs.
    vector
        Formats of the paper-ready copies written beside every PNG (:mod:`.paper`): ``pdf``,
        ``svg`` (both by default); empty for PNGs only (a quicker report).
    """

    strict: bool = False
    t_max: float | None = None
    zones_time_limit: float = 3600.0
    mismatch_window_s: float | None = None
    dpi: int = 110
    vector: tuple[str, ...] = VECTOR_FORMATS

    def __post_init__(self) -> None:
        self.vector = check_formats(self.vector)


def label_value(col: str, value: Any) -> str:
    """Human label of one axis value (``Gen_B``, ``LN (last node)``, ``Θ=2``...)."""
    if col == "anticipation.rate":
        return RATE_LABELS.get(str(value).lower(), str(value))
    if col == "anticipation.node":
        return NODE_LABELS.get(str(value), str(value))
    if col in ("variant", "anticipation.technique", "day"):
        return str(value)
    name = SHORT.get(col, col)
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, str) and "/" in value:
        value = Path(value).name
    return f"{name}={value}"


def axis_label(col: str) -> str:
    """Axis title of a column."""
    return {
        "anticipation.theta": "Θ",
        "anticipation.gamma": "Γ",
        "scenario.seed": "seed",
        "day": "day",
    }.get(col, col)


def _unflatten(settings: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for section, keys in settings.items():
        if isinstance(keys, dict):
            for k, v in keys.items():
                out[f"{section}.{k}"] = (
                    json.dumps(v, sort_keys=True) if isinstance(v, (list, dict)) else v
                )
    return out


def _run_status(summary: dict[str, Any]) -> str:
    """``done`` for a complete run; else the run's own status (``running`` for a run killed
    before it wrote one, ``interrupted``, ``failed``)."""
    st = summary.get("status")
    if st == "complete" or (st is None and summary.get("complete") is True):
        return "done"
    return str(st) if isinstance(st, str) else "running"


@dataclass
class ReportData:
    """The runs of a report and everything read from their directories (cached per report).

    Attributes
    ----------
    root
        The run or sweep directory.
    kind
        ``"run"`` or ``"sweep"``.
    table
        Finished runs, one row each (settings flattened as ``section.key``, KPIs, ``run_dir``
        absolute).
    axes
        Columns that vary over the finished runs (see :func:`infer_axes`).
    n_rows, n_failed
        Rows of the sweep table and failed runs in it.
    options
        Report options.
    """

    root: Path
    kind: str
    table: pd.DataFrame
    axes: list[str]
    n_rows: int = 0
    n_failed: int = 0
    options: ReportOptions = field(default_factory=ReportOptions)
    _cache: dict[tuple, Any] = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, path: str | Path, options: ReportOptions | None = None) -> ReportData:
        """Read a sweep directory (``sweep.parquet``) or a run directory (``summary.json``).

        Raises
        ------
        FileNotFoundError
            If ``path`` is neither.
        ValueError
            If no run in it finished.
        """
        root = Path(path).resolve()
        options = options or ReportOptions()
        if (root / "sweep.parquet").is_file() and (root / "summary.json").exists():
            msg = (f"{root}: holds both sweep.parquet and summary.json: a run and a sweep were "
                   "written into one directory, so neither can be trusted; report on a "
                   "directory holding one of them")
            raise ValueError(msg)
        if (root / "sweep.parquet").is_file():
            raw = read_frame(root / "sweep.parquet")
            kind = "sweep"
            meta_axes: list[str] = []
            meta = root / "sweep.json"
            if meta.is_file():
                meta_axes = list(json.loads(meta.read_text()).get("axes", []))
        elif (root / "summary.json").is_file():
            from ..rundata import check_run

            summary, _ = check_run(root)  # the same check as Result.load
            row = {
                "run_id": root.name,
                "status": _run_status(summary),
                "run_dir": str(root),
                **_unflatten(summary.get("settings", {})),
                **{
                    k: v
                    for k, v in summary.items()
                    if k not in ("settings", "status") and not isinstance(v, (dict, list))
                },
            }
            raw = pd.DataFrame([row])
            kind, meta_axes = "run", []
        else:
            msg = (
                f"{root}: neither a sweep directory (sweep.parquet) "
                "nor a run directory (summary.json)"
            )
            raise FileNotFoundError(msg)
        n_rows = len(raw)
        status = raw["status"] if "status" in raw.columns else pd.Series("done", index=raw.index)
        n_failed = int((status == "failed").sum())
        ok = raw[status == "done"].copy()
        if ok.empty:
            if kind == "run":
                msg = (f"{root}: the run is not finished (status {status.iloc[0]!r}); "
                       "its KPIs would be partial, so there is nothing to report")
            else:
                msg = (f"{root}: no finished run to report on ({n_rows} rows, {n_failed} failed, "
                       f"{int(status.isin(['interrupted', 'running', 'pending']).sum())} "
                       "unfinished)")
            raise ValueError(msg)
        if "run_dir" in ok.columns:
            ok["run_dir"] = [
                str(p if Path(p).is_absolute() else (root / p).resolve())
                for p in ok["run_dir"].astype(str)
            ]
        else:
            ok["run_dir"] = ""
        ok = ok.reset_index(drop=True)
        _fill_defaults(ok)
        axes = infer_axes(ok, meta_axes)
        return cls(root, kind, ok, axes, n_rows, n_failed, options)

    # ------------------------------------------------------------------ roles
    def col(self, role: str) -> str | None:
        """The column playing ``role`` if it is an axis (varies over the runs)."""
        for c in ROLE_COLUMNS[role]:
            if c in self.axes:
                return c
        return None

    def column(self, role: str) -> str | None:
        """The column of ``role`` if present at all (axis or constant)."""
        for c in ROLE_COLUMNS[role]:
            if c in self.table.columns:
                return c
        return None

    @property
    def anticipation_sweep(self) -> bool:
        """Whether any anticipation role is an axis."""
        return any(self.col(r) for r in ANTICIPATION_ROLES)

    @property
    def seed_col(self) -> str | None:
        """The replicate column (averaged over)."""
        return self.col("seed")

    def other_axes(self, *exclude: str | None) -> list[str]:
        """Axes except the seed and ``exclude``."""
        skip = {c for c in exclude if c} | {self.seed_col}
        return [a for a in self.axes if a not in skip]

    def fallback_x(self, numeric: bool = True) -> str | None:
        """The axis used in place of a missing one in a generic sweep (``None`` if not allowed)."""
        if self.options.strict or self.anticipation_sweep:
            return None
        for a in self.other_axes():
            if not numeric or pd.api.types.is_numeric_dtype(self.table[a]):
                return a
        return None

    # ------------------------------------------------------------------ per-run files
    def _read(self, run_dir: str, name: str) -> pd.DataFrame:
        key = ("table", run_dir, name)
        if key not in self._cache:
            path = Path(run_dir) / name
            if not path.is_file():
                msg = f"{path} does not exist"
                raise FileNotFoundError(msg)
            self._cache[key] = read_frame(path)
        return self._cache[key]

    def requests(self, run_dir: str) -> pd.DataFrame:
        """``requests.parquet`` of a run."""
        return self._read(run_dir, "requests.parquet")

    def epochs(self, run_dir: str) -> pd.DataFrame:
        """``epochs.parquet`` of a run."""
        return self._read(run_dir, "epochs.parquet")

    def positions(self, run_dir: str) -> pd.DataFrame:
        """``positions.parquet`` of a run."""
        return self._read(run_dir, "positions.parquet")

    def summary(self, run_dir: str) -> dict[str, Any]:
        """``summary.json`` of a run."""
        key = ("summary", run_dir)
        if key not in self._cache:
            self._cache[key] = json.loads((Path(run_dir) / "summary.json").read_text())
        return self._cache[key]

    def network(self, run_dir: str):
        """The run's road network (same file and network settings as the run)."""
        from ..config import read_sumocfg
        from ..network import load_network

        s = self.summary(run_dir)
        nc = s.get("settings", {}).get("network", {})
        net_file, _, _, _ = read_sumocfg(Path(s["sumocfg"]))
        key = ("net", str(net_file), json.dumps(nc, sort_keys=True))
        if key not in self._cache:
            self._cache[key] = load_network(
                net_file,
                vclass=nc.get("vclass", "passenger"),
                time_factor=nc.get("time_factor", 1.0),
                edge_penalty_s=nc.get("edge_penalty_s", 0.0),
                turn_aware=bool(nc.get("turn_aware", False)),
            )
        return self._cache[key]

    def zones(self, run_dir: str):
        """Zones of the particle filter on the run's network: the run's ``rates.zones_file``,
        else computed (once per network and ``t_M``, cached) with ``t_M`` of
        :class:`ReportOptions` or the run's ``rates.t_max``."""
        from ..rates.zones import compute_zones

        net = self.network(run_dir)
        t_max = self.options.t_max
        s = self.summary(run_dir)
        zfile = s.get("settings", {}).get("rates", {}).get("zones_file")
        if t_max is None and zfile:  # the zones the run used (relative to its scenario)
            from ..rates.zones import read_zones_csv

            path = Path(zfile) if Path(zfile).is_absolute() else Path(s["sumocfg"]).parent / zfile
            key = ("zones-file", id(net), str(path))
            if key not in self._cache:
                self._cache[key] = read_zones_csv(net, path)
            return self._cache[key]
        if t_max is None:
            t_max = float(
                self.summary(run_dir).get("settings", {}).get("rates", {}).get("t_max", 150.0)
            )
        rates = self.summary(run_dir).get("settings", {}).get("rates", {})
        node_limit = rates.get("node_limit", 1000)
        if isinstance(node_limit, bool) or not isinstance(node_limit, int) or node_limit < 0:
            msg = f"{run_dir}/summary.json: settings.rates.node_limit must be an int >= 0"
            raise ValueError(msg)
        zkey = ("zones", id(net), t_max, node_limit)
        if zkey not in self._cache:  # the same zones as the run's (same cache key)
            zones = compute_zones(net, t_max=t_max, time_limit=self.options.zones_time_limit,
                                  node_limit=node_limit)
            if self.options.t_max is None and not _used_zones(s):
                zones = self._enough_zones(net, zones, node_limit)
            self._cache[zkey] = zones
        return self._cache[zkey]

    def _enough_zones(self, net: Any, zones: Any, node_limit: int) -> Any:
        """Zones for a map, for a run that used none: ``t_M`` halved (down to
        :data:`MIN_MAP_T_MAX` s) until there are ``MIN_ZONES`` (a small network such as the
        built-in grid has 2 zones at 150 s, and its zone maps would be one colour)."""
        from ..rates.zones import compute_zones

        t_max = float(zones.t_max)
        while zones.n_zones < MIN_ZONES and t_max / 2 >= MIN_MAP_T_MAX:
            t_max /= 2
            zones = compute_zones(net, t_max=t_max, time_limit=self.options.zones_time_limit,
                                  node_limit=node_limit)
        if zones.t_max != self.options.t_max:
            log.info("zone maps: t_M = %g s gives %d zones on this network (the run used no "
                     "zones; --t-max fixes it)", zones.t_max, zones.n_zones)
        return zones

    def horizon(self, run_dir: str) -> float:
        """``scenario.horizon_s`` of a run."""
        return float(
            self.summary(run_dir).get("settings", {}).get("scenario", {}).get("horizon_s", 3600)
        )

    def delta(self, run_dir: str) -> float:
        """``constraints.delta_s`` of a run."""
        return float(
            self.summary(run_dir).get("settings", {}).get("constraints", {}).get("delta_s", 60)
        )


def _anticipation_defaults() -> dict[str, Any]:
    try:
        from ..anticipation.settings import AnticipationSettings
    except ImportError:  # pragma: no cover - the package ships with it
        return {"theta": 0.0, "gamma": 1.0 / 60.0, "rate": "gen_b", "node": "ln"}
    d = AnticipationSettings()
    return {"theta": d.theta, "gamma": d.gamma, "rate": d.rate, "node": d.node}


def _fill_defaults(df: pd.DataFrame) -> None:
    """Missing anticipation settings take their defaults; Θ, Γ = 0 where the technique is off."""
    if not any(c.startswith("anticipation.") for c in df.columns):
        return
    d = _anticipation_defaults()
    tech = (
        df["anticipation.technique"].fillna("none")
        if "anticipation.technique" in df.columns
        else pd.Series("none", index=df.index)
    )
    for key, on in (("theta", ("rewards", "both")), ("gamma", ("artificial", "both"))):
        col = f"anticipation.{key}"
        if col not in df.columns:
            continue
        vals = pd.to_numeric(df[col], errors="coerce")
        active = tech.isin(on)
        vals = vals.where(vals.notna() | ~active, d[key]).where(vals.notna() | active, 0.0)
        df[col] = vals
    for key in ("rate", "node"):
        col = f"anticipation.{key}"
        if col in df.columns:
            df[col] = df[col].where(df[col].notna(), d[key])


def _groups(s: pd.Series) -> np.ndarray:
    return pd.factorize(s.astype(str))[0]


def infer_axes(df: pd.DataFrame, preferred: list[str] | None = None) -> list[str]:
    """Columns that vary over the runs: the sweep's own axes, the role columns, then settings.

    A column that is a function of an already chosen axis (``requests.file`` of a ``day``, Θ
    of a ``variant``) is left out; so are KPI columns (those without a dot, except ``day`` and
    ``variant``).
    """
    roles = [
        c
        for r in ("variant", "day", "technique", "rate", "node", "theta", "gamma", "seed")
        for c in ROLE_COLUMNS[r]
    ]
    cands = [c for c in (preferred or []) if c in df.columns]
    cands += [c for c in roles if c in df.columns and c not in cands]
    cands += [
        c
        for c in df.columns
        if c not in cands
        and ("." in c or c in ("day", "variant"))
        and c not in NOT_AXES
        and not c.startswith("d_")
    ]
    axes: list[str] = []
    chosen: list[np.ndarray] = []
    for c in cands:
        if c in NOT_AXES or df[c].astype(str).nunique() < 2:
            continue
        g = _groups(df[c])
        # a function of an axis already chosen (requests.file of a day, theta of a variant)
        if any(len(set(zip(h, g, strict=False))) == len(set(h)) for h in chosen):
            continue
        axes.append(c)
        chosen.append(g)
    return axes


def aggregate(df: pd.DataFrame, keys: list[str], metric: str, factor: float = 1.0) -> pd.DataFrame:
    """Mean, standard deviation and count of ``metric`` per ``keys`` (over replicates)."""
    vals = pd.to_numeric(df[metric], errors="coerce") * factor
    g = df.assign(_v=vals).groupby(keys, dropna=False, sort=True)["_v"]
    out = g.agg(["mean", "std", "count"]).reset_index()
    out["std"] = out["std"].fillna(0.0)
    return out


def series_label(cols: list[str], values: tuple) -> str:
    """Legend label of a series."""
    if not cols:
        return "all runs"
    return ", ".join(label_value(c, v) for c, v in zip(cols, values, strict=False))


def finite(x: float) -> bool:
    """Whether ``x`` is a finite number."""
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False
