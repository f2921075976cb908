"""Python API for notebooks and scripts: :func:`run`, :class:`Result`, :func:`sweep`.

Built on the composition root (:mod:`sumo_ridepool.compose`): ``run`` is what
``python -m sumo_ridepool [SCENARIO] --set section.key=value ...`` does, returning the run's
tables instead of printing its summary. Settings are overridden with keyword arguments whose
name is ``section__key`` (two underscores), e.g. ``fleet__size=20`` for ``--set fleet.size=20``;
every key is in ``docs/scenario.md``. See ``docs/api.md``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from .config import Scenario, load_scenario
from .parquet import read_frame
from .rundata import CLI_KPIS, TABLES

__all__ = ["CLI_KPIS", "TABLES", "Result", "run", "sweep"]

log = logging.getLogger(__name__)


def overrides_from_kwargs(overrides: Mapping[str, Any]) -> list[str]:
    """``{"fleet__size": 20}`` → ``["fleet.size=20"]`` (the ``--set`` strings).

    Raises
    ------
    ValueError
        If a name is not ``section__key`` or a value cannot be a setting (NaN, a table).
    """
    from .batch.grid import toml_value

    out = []
    for name, value in overrides.items():
        section, sep, key = name.partition("__")
        if not sep or not section or not key:
            msg = (f"override {name}={value!r}: name it section__key (two underscores), "
                   "e.g. fleet__size=20 for --set fleet.size=20")
            raise ValueError(msg)
        text = str(value) if isinstance(value, Path) else value
        out.append(f"{section}.{key}={toml_value(text)}")
    return out


def check_arguments(*, scenario: Any = None, out: Any = None, **flags: Any) -> None:
    """Refuse API arguments of the wrong type with a :class:`TypeError`-free message.

    ``scenario`` must be ``None``, a path (``str`` / ``os.PathLike``) or a
    :class:`~sumo_ridepool.config.Scenario`; ``out`` ``None`` or a path; every flag a
    ``bool``.

    Raises
    ------
    ValueError
        Naming the argument and the type it got (the CLI's exit code 2).
    """
    import os

    if not (scenario is None or isinstance(scenario, (str, os.PathLike, Scenario))):
        msg = (f"scenario must be a .sumocfg path, a Scenario or None, got "
               f"{type(scenario).__name__} {scenario!r:.60}")
        raise ValueError(msg)
    if not (out is None or isinstance(out, (str, os.PathLike))):
        msg = f"out must be a folder path or None, got {type(out).__name__} {out!r:.60}"
        raise ValueError(msg)
    for name, value in flags.items():
        if not isinstance(value, bool):
            msg = f"{name} must be True or False, got {type(value).__name__} {value!r:.60}"
            raise ValueError(msg)


def _scenario(scenario: str | Path | Scenario | None, sets: list[str],
              preset: str = "") -> Scenario:
    if isinstance(scenario, Scenario):
        if sets or preset:
            msg = ("overrides need a scenario path (they are validated with the sidecar), and "
                   "so does a preset; pass the .sumocfg path, or give them to load_scenario")
            raise ValueError(msg)
        return scenario
    if scenario is None:
        from .builtin import builtin_scenario

        return builtin_scenario(sets, preset=preset)
    from .catalog import resolve_scenario

    return load_scenario(resolve_scenario(scenario), sets, preset=preset)


def run(scenario: str | Path | Scenario | None = None, out: str | Path | None = None, *,
        progress: bool = False, overwrite: bool = False, preset: str = "",
        **overrides: Any) -> Result:
    """Run one scenario and return its outputs.

    Parameters
    ----------
    scenario
        A ``.sumocfg`` path (with its ``.toml`` sidecar), a loaded
        :class:`~sumo_ridepool.config.Scenario`, or ``None`` for the built-in scenario.
    out
        Run directory (default ``runs/<scenario>-<time>``, as the CLI).
    progress
        Show the progress bar.
    overwrite
        Clear the outputs of an earlier run in ``out`` first.
    preset
        A shipped preset (``--preset``; ``python -m sumo_ridepool presets`` lists them),
        applied over the sidecar and under ``overrides``.
    **overrides
        Settings as ``section__key=value`` (``fleet__size=20``, ``dispatcher__name="rtv"``).

    Returns
    -------
    Result
        The run's summary and tables (read back from the run directory).

    Raises
    ------
    ValueError
        On a bad setting or input file (``ConfigError`` is one), as the CLI's exit code 2,
        or an argument of the wrong type (``run(123)``, ``overwrite="no"``).
    """
    from .compose import build_simulation
    from .simulation import default_out_dir

    check_arguments(scenario=scenario, out=out, progress=progress, overwrite=overwrite)
    if not isinstance(preset, str):
        msg = f"preset must be a preset name, got {type(preset).__name__} {preset!r:.60}"
        raise ValueError(msg)
    scn = _scenario(scenario, overrides_from_kwargs(overrides), preset)
    run_dir = Path(out) if out is not None else default_out_dir(scn)
    build_simulation(scn, run_dir, progress=progress, overwrite=overwrite).run()
    return Result.load(run_dir)


@dataclass(frozen=True)
class Result:
    """A finished run: its summary, tables and run directory.

    Attributes
    ----------
    run_dir
        The run directory.
    summary
        ``summary.json`` (every KPI and counter, ``settings``; see ``docs/outputs.md``).
    requests, vehicles, epochs, refused
        ``requests.parquet``, ``vehicles.parquet``, ``epochs.parquet``, ``refused.parquet``.
    """

    run_dir: Path
    summary: dict[str, Any]
    requests: pd.DataFrame
    vehicles: pd.DataFrame
    epochs: pd.DataFrame
    refused: pd.DataFrame

    @classmethod
    def load(cls, run_dir: str | Path) -> Result:
        """Read a finished run directory (untrusted input: every file is checked).

        Raises
        ------
        FileNotFoundError
            If ``run_dir`` or one of its tables does not exist.
        ValueError
            If the run is not finished (``status`` not ``complete``), a file is malformed,
            or the tables disagree with ``summary.json``.
        """
        import os

        from .rundata import check_run

        if not isinstance(run_dir, (str, os.PathLike)):
            msg = f"run_dir must be a folder path, got {type(run_dir).__name__} {run_dir!r:.60}"
            raise ValueError(msg)
        run_dir = Path(run_dir)
        summary, tables = check_run(run_dir)
        return cls(run_dir, summary, **tables)

    def kpis(self) -> dict[str, Any]:
        """The KPIs the CLI prints (:data:`CLI_KPIS`), same keys and values."""
        return {k: self.summary[k] for k in CLI_KPIS}

    def __repr__(self) -> str:
        s = self.summary
        return (f"Result({str(self.run_dir)!r}: {s['requests']} requests, {s['served']} served, "
                f"{s['rejected']} rejected, mean wait {s['mean_wait_s']:.1f} s)")

    # ------------------------------------------------------------------ figures
    def _ax(self, ax: Any) -> Any:
        if ax is not None:
            return ax
        from .report.dashboard import _fig

        return _fig()[1]

    def _settings(self, section: str) -> Mapping[str, Any]:
        s = self.summary.get("settings")
        sec = s.get(section) if isinstance(s, dict) else None
        return sec if isinstance(sec, dict) else {}

    def plot_fleet_status(self, ax: Any = None) -> Any:
        """Vehicles per state over time (``positions.parquet``); returns the axes."""
        from .report.dashboard import _draw_fleet, fleet_status

        ax = self._ax(ax)
        pos = _read_table_optional(self.run_dir, "positions")
        _draw_fleet(ax, fleet_status(pos), int(self.summary["fleet"]))
        return ax

    def plot_occupancy(self, ax: Any = None) -> Any:
        """Share of vehicle-time with 0, 1, ... passengers on board; returns the axes."""
        from .report.dashboard import _draw_occupancy, occupancy_distribution

        ax = self._ax(ax)
        t_end = float(self.summary.get("simulated_until_s") or 0.0)
        share = occupancy_distribution(self.requests, int(self.summary["fleet"]), t_end)
        _draw_occupancy(ax, share, int(self.summary.get("capacity") or 0))
        return ax

    def plot_requests(self, ax: Any = None, bin_s: float | None = None) -> Any:
        """Served/rejected/open requests per time bin (default: hours, 10 min under 2 h, or
        a shorter width dividing the horizon; a bin is cut at the horizon)."""
        from .report.dashboard import _draw_per_bin, requests_per_bin, time_bin

        ax = self._ax(ax)
        horizon = float(self._settings("scenario").get("horizon_s") or 0.0)
        if bin_s is None:
            bin_s = time_bin(horizon)
        if not (isinstance(bin_s, (int, float)) and math.isfinite(bin_s) and bin_s > 0):
            msg = f"bin_s must be a positive number of seconds, got {bin_s!r}"
            raise ValueError(msg)
        _draw_per_bin(ax, requests_per_bin(self.requests, float(bin_s)), float(bin_s),
                      horizon or None)
        return ax

    def plot_wait(self, ax: Any = None) -> Any:
        """Histogram of the served requests' waiting times (dashed: Ω_w); returns the axes."""
        from .report.dashboard import _draw_hist

        ax = self._ax(ax)
        served = self.requests[self.requests["status"] == "served"]
        _draw_hist(ax, served["wait_s"].to_numpy(float), "waiting time", "tab:orange",
                   self._settings("constraints").get("omega_w_s"))
        return ax

    def plot_detour(self, ax: Any = None) -> Any:
        """Histogram of the served requests' detours; returns the axes."""
        from .report.dashboard import _draw_hist

        ax = self._ax(ax)
        served = self.requests[self.requests["status"] == "served"]
        _draw_hist(ax, served["detour_s"].to_numpy(float),
                   "detour (in-vehicle − direct time)", "tab:purple", None)
        return ax

    def dashboard(self, out: str | Path | None = None) -> Path:
        """Write the single-run dashboard (``report`` command) into ``out`` (default
        ``RUN_DIR/report``); return the path of its ``dashboard.html``."""
        from .report.dashboard import write_dashboard
        from .report.data import ReportData

        data = ReportData.load(self.run_dir)
        run_dir = str(data.table["run_dir"].iloc[0])
        if out is None:
            from .rundir import own_folder

            out = own_folder(self.run_dir / "report")
        return write_dashboard(data, run_dir, Path(out)).html


def _read_table_optional(run_dir: Path, name: str) -> pd.DataFrame:
    path = run_dir / f"{name}.parquet"
    if not path.is_file():
        msg = f"{path} does not exist (positions are sampled every 5th epoch: a short run has none)"
        raise FileNotFoundError(msg)
    return read_frame(path)


def sweep(scenario: str | Path, out: str | Path, *, grid: Mapping[str, Sequence[Any]],
          seeds: int | None = None, workers: int = 2, isolate: str = "process",
          progress: bool = False, preset: str = "", **overrides: Any) -> pd.DataFrame:
    """Run a grid of variants of ``scenario`` (``sweep`` command) and return the sweep table.

    Parameters
    ----------
    scenario
        The ``.sumocfg``.
    out
        Sweep directory (a finished run in it is skipped when the sweep is run again).
    grid
        ``{axis: [values]}``; an axis is ``section.key`` or an alias of the ``sweep`` command
        (``theta``, ``technique``, ...).
    seeds
        Replicates: adds ``scenario.seed`` = base seed + 0 .. seeds-1.
    workers, isolate, progress
        As the ``sweep`` command (``--workers``, ``--isolate``, progress bar).
    preset
        A shipped preset for every run (``--preset``), under ``overrides`` and the grid.
    **overrides
        Settings of every run as ``section__key=value``.

    Returns
    -------
    pandas.DataFrame
        One row per run (``sweep.parquet``): its settings, status and KPIs; ``run_dir`` is
        relative to ``out`` (``Result.load(Path(out) / row.run_dir)`` reads a run). Some
        failed runs are logged as a warning (the first one's error) and kept in the table.

    Raises
    ------
    sumo_ridepool.batch.sweep.SweepFailedError
        If every run failed (the message is the first failure's; ``.table`` has them all).
    ValueError
        On an invalid grid or setting, or ``isolate="worker"`` from a script without a
        main guard (worker processes would re-import it).
    """
    from .batch.grid import Grid
    from .batch.sweep import SweepConfig, SweepFailedError, all_failed_message, run_sweep
    from .catalog import resolve_scenario
    from .preset import PRESET_KEY

    check_arguments(scenario=scenario, out=out, progress=progress)
    if isinstance(scenario, Scenario) or out is None:
        msg = "sweep needs a .sumocfg path and an out folder"
        raise ValueError(msg)
    for name, value in (("workers", workers), ("seeds", seeds)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                  or value < (1 if name == "workers" else 0)):
            msg = f"{name} must be a positive integer, got {value!r:.60}"
            raise ValueError(msg)
    scenario = resolve_scenario(scenario)
    base = overrides_from_kwargs(overrides)
    if preset:
        base = [f"{PRESET_KEY}={preset}", *base]
    base_scn = load_scenario(scenario, base)
    g = Grid(base=base)
    for name, values in grid.items():
        one = isinstance(values, (str, bytes)) or not isinstance(values, Sequence)
        g.add_axis(name, [values] if one else list(values))
    if seeds:
        g.add_seeds(int(seeds), base_scn.st.scenario.seed)
    cfg = SweepConfig(Path(scenario), Path(out), g, workers=int(workers), isolate=isolate,
                      progress=progress)
    res = run_sweep(cfg)
    every = all_failed_message(res)
    if every:
        raise SweepFailedError(every, res.table)
    if res.failed:
        rid, err = next(iter(res.failed.items()))
        log.warning("%d of %d runs of the sweep failed (sweep.parquet column 'error'); "
                    "first, %s: %s", len(res.failed), len(res.table), rid, err)
    return res.table
