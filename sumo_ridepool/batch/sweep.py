"""Sweeps: many runs of one scenario on Dask distributed, one table of settings and KPIs.

``python -m sumo_ridepool sweep SCENARIO.sumocfg --grid theta=0,2,4,6 --grid rate=gen_b,rej_pf
--seeds 3 --out DIR`` runs the product of the axes (see :mod:`sumo_ridepool.batch.grid` for
axes, aliases, variants and the day axis), or ``--file sweep.toml`` holding the same
(see ``docs/batch.md``).

Execution
---------
- Default: a Dask ``LocalCluster(processes=False)`` with ``--workers`` threads (default 2)
  that start the run subprocesses (nothing re-imports the caller: a plain script without a
  main guard or a notebook works), or with ``--isolate worker`` ``processes=True``,
  ``threads_per_worker=1`` and ``--workers`` processes, or ``--scheduler ADDRESS`` for an
  existing cluster (its workers must see the same paths and have this package installed).
- Each task runs its simulation in a fresh ``python -m sumo_ridepool`` subprocess
  (``--isolate process``, the default): libsumo holds one simulation per process, a crash
  (e.g. a segfault in SUMO) fails that run only, and no process-wide state can leak from one
  run into the next (one did: a zones ILP solved in a process left every later RTV ILP of that
  process without a solution). ``--isolate worker`` runs the simulation in the worker process
  itself, one at a time (``threads_per_worker=1``; SUMO is closed after each run; two
  consecutive libsumo runs in one worker are independent, checked by the tests); it saves the
  ≈3 s start-up of a subprocess, which only matters for tiny runs. The local cluster does not
  retry a task whose worker died.

Before anything is submitted every run's settings are validated in this process, and each
distinct scenario build (network, request table, travel-time matrix and zone caches) is made
once here, so parallel runs never race to build the same files. A run whose settings are
invalid or whose build fails is recorded as failed without being submitted.

Run directories are ``DIR/runs/<run_id>``; a run whose ``summary.json`` says
``status: complete`` and whose ``run.json`` holds the same overrides is skipped on restart
(any other run directory is cleared and run again, ``--overwrite``). A failed run writes
``error.txt`` and gets ``status = failed`` and its ``error`` in the table; a run interrupted
by a signal, or whose ``summary.json`` does not say ``complete``, gets ``status =
interrupted``; the others go on. With ``isolate = "process"`` every run is a subprocess in
its own process group, writing its output to ``run.log``; it is stopped with the sweep and,
on Linux, gets SIGTERM (and flushes as interrupted) if the worker that started it dies. The
table ``DIR/sweep.parquet`` (+ ``sweep.csv``) has one row per run:
``run_id, status, ran`` (executed by this invocation), ``error, run_dir, worker_pid,
task_s``, one column per axis, every summary KPI and every setting
flattened as ``section.key``. ``DIR/sweep.json`` records the sweep itself. At the end,
``DIR/paired.md`` (+ ``paired.csv``) holds each method's mean paired difference from its
baseline with a 95 % t interval over the seeds (:mod:`.paired`); a sweep varying an
``anticipation.*`` setting without ``--seeds`` gets 5 seeds.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import logging
import math
import os
import re
import signal
import subprocess
import sys
import time
import traceback
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import pandas as pd

from ..preset import PRESET_KEY
from .grid import (
    ALIASES,
    DAY,
    SEED_KEY,
    VARIANT,
    DayTemplate,
    Grid,
    RunSpec,
    Variant,
    resolve_key,
    seed_major,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

log = logging.getLogger(__name__)

ZONE_RATES = ("gen_pf", "rej_pf", "gen_h")
#: Overrides a request build depends on: with one, a sweep's requests.file / placement_file
#: name what its recipe builds for those settings (otherwise they must exist).
BUILD_INPUTS = ("build.",)
FIRST_COLUMNS = ("run_id", "status", "ran", "error", "run_dir", "worker_pid", "task_s")


@dataclass
class SweepConfig:
    """A sweep to run.

    Attributes
    ----------
    scenario
        The scenario's ``.sumocfg``.
    out
        Sweep directory.
    grid
        Axes and base overrides.
    workers
        Worker processes of the local cluster.
    scheduler
        Address of an existing Dask scheduler (``None``: local cluster).
    isolate
        ``process`` (default: every run is a fresh ``python -m sumo_ridepool`` subprocess
        inside its task) or ``worker`` (the run executes in the worker process;
        faster for tiny runs, only on workers with one thread).
    progress
        Show a progress bar.
    """

    scenario: Path
    out: Path
    grid: Grid
    workers: int = 2
    scheduler: str | None = None
    isolate: str = "process"
    progress: bool = True

    def isolation(self) -> str:
        """The isolation actually used."""
        if self.isolate not in ("worker", "process"):
            msg = f"isolate must be process or worker, got {self.isolate!r}"
            raise ValueError(msg)
        return self.isolate


@dataclass
class SweepResult:
    """Outcome of :func:`run_sweep`.

    Attributes
    ----------
    table
        One row per run (also written to ``sweep.parquet`` / ``sweep.csv``).
    ran, skipped, failed
        Run ids executed now, skipped as already finished, and failed.
    wall_s
        Wall-clock seconds of the sweep.
    """

    table: pd.DataFrame
    ran: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    wall_s: float = 0.0


# ---------------------------------------------------------------------- the task
def execute_run(task: dict[str, Any]) -> dict[str, Any]:
    """Run one grid point (in a Dask worker); never raises.

    Parameters
    ----------
    task
        ``run_id``, ``scenario`` (absolute sumocfg), ``overrides``, ``run_dir`` (absolute),
        ``isolate`` (``worker`` | ``process``).

    Returns
    -------
    dict
        ``run_id``, ``status`` (``done`` | ``failed`` | ``interrupted``: the run's
        ``summary.json`` does not say ``complete``), ``error``, ``seconds``, ``pid``.
    """
    t0 = time.perf_counter()
    run_dir = Path(task["run_dir"])
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "error.txt").unlink(missing_ok=True)
    try:
        if task.get("isolate") == "process":
            _run_subprocess(task)
        else:
            from ..compose import run_scenario
            from ..config import load_scenario

            scn = load_scenario(task["scenario"], task["overrides"])
            run_scenario(scn, run_dir, progress=False, overwrite=True)
        status, error = "done", ""
    except RunInterruptedError as exc:
        status, error = "interrupted", str(exc)
        (run_dir / "error.txt").write_text(f"{error}\n")
    except Exception as exc:  # noqa: BLE001 - a failing run is reported, the sweep goes on
        status, error = "failed", f"{type(exc).__name__}: {exc}"
        (run_dir / "error.txt").write_text(f"{error}\n\n{traceback.format_exc()}")
    except KeyboardInterrupt as exc:  # SIGINT/SIGTERM of the run: reported as interrupted
        status, error = "interrupted", f"{type(exc).__name__}: {exc}"
        (run_dir / "error.txt").write_text(f"{error}\n")
    if status == "done":
        st = run_status(run_dir)
        if st != "complete":
            status, error = "interrupted", f"the run ended with status {st!r}"
    return {
        "run_id": task["run_id"],
        "status": status,
        "error": error,
        "seconds": time.perf_counter() - t0,
        "pid": os.getpid(),
    }


#: Run by the run's interpreter before the CLI: on Linux, ask for SIGTERM when the process
#: that started it dies (prctl PR_SET_PDEATHSIG), so a killed sweep leaves no run behind.
_CHILD = (
    "import ctypes, runpy, signal, sys\n"
    "try:\n"
    "    ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)\n"
    "except (OSError, AttributeError):\n"
    "    pass\n"
    "sys.argv[0] = 'sumo_ridepool'\n"
    "runpy.run_module('sumo_ridepool', run_name='__main__', alter_sys=True)\n"
)

#: Exit code of a run interrupted by SIGINT/SIGTERM (the CLI's).
INTERRUPTED_RC = 130
#: Process id of a running run subprocess, in its run directory.
RUN_PID = "run.pid"


class SweepFailedError(RuntimeError):
    """Every run of a sweep failed (:func:`sumo_ridepool.sweep`); the first failure's
    message is the error's.

    Attributes
    ----------
    table
        The sweep table (``sweep.parquet``), with every run's ``error``.
    """

    def __init__(self, message: str, table: pd.DataFrame) -> None:
        super().__init__(message)
        self.table = table


def all_failed_message(res: SweepResult) -> str | None:
    """``"all N runs failed; first: ..."`` when no run of the sweep is done, else ``None``."""
    t = res.table
    if t.empty or "status" not in t.columns or (t["status"] == "done").any():
        return None
    failed = t[t["status"] != "done"]
    first = failed.iloc[0]
    return (f"all {len(t)} runs of the sweep failed; first, {first['run_id']}: "
            f"{first.get('error') or first['status']}")


class RunInterruptedError(RuntimeError):
    """A run subprocess was interrupted (SIGINT/SIGTERM) before it finished."""


def _run_subprocess(task: dict[str, Any]) -> None:
    cmd = [
        sys.executable,
        "-c",
        _CHILD,
        str(task["scenario"]),
        "--out",
        str(task["run_dir"]),
        "--quiet",
        "--overwrite",
    ]
    for o in task["overrides"]:
        cmd += ["--set", o]
    # its own process group: a sweep that is stopped kills the whole group, never leaving a
    # run behind; a SIGTERM reaches the run, which flushes its outputs as interrupted. Its
    # output goes straight to run.log (a pipe to a dead worker would break the run's writes).
    log_file = Path(task["run_dir"]) / "run.log"
    with log_file.open("w") as fh:
        proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, text=True,
                                start_new_session=True)
        pid_file = Path(task["run_dir"]) / RUN_PID
        pid_file.write_text(f"{proc.pid}\n")  # the sweep stops it if it is interrupted
        try:
            proc.wait()
        except BaseException:
            _kill_group(proc)
            raise
        finally:
            pid_file.unlink(missing_ok=True)
    if proc.returncode != 0:
        err = log_file.read_text(errors="replace")
        lines = [ln for ln in err.strip().splitlines() if ln.strip()]
        last = lines[-1] if lines else f"exit code {proc.returncode}"
        msg = f"python -m sumo_ridepool exited with {proc.returncode}: {last}"
        if proc.returncode in (INTERRUPTED_RC, -signal.SIGTERM, -signal.SIGINT, -signal.SIGKILL):
            raise RunInterruptedError(msg)
        raise RuntimeError(msg)


def _kill_group(proc: subprocess.Popen) -> None:
    """SIGTERM the run's process group, then SIGKILL it if it has not ended within 10 s."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(10)
    except ProcessLookupError:
        return
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def run_status(run_dir: Path) -> str:
    """``status`` of a run directory's ``summary.json`` (``missing`` if none; runs made before
    the field existed: ``complete`` or ``running`` from ``complete``)."""
    summary = read_json(Path(run_dir) / "summary.json")
    if not isinstance(summary, dict):
        return "missing"
    st = summary.get("status")
    if isinstance(st, str):
        return st
    return "complete" if summary.get("complete") is True else "running"


# ---------------------------------------------------------------------- helpers
def read_json(path: Path) -> dict[str, Any] | None:
    """A JSON file, or ``None`` if missing or unreadable (e.g. being written)."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def is_finished(run_dir: Path, overrides: list[str]) -> bool:
    """Whether a run directory holds a complete run made with exactly these overrides."""
    summary = read_json(run_dir / "summary.json")
    meta = read_json(run_dir / "run.json")
    return bool(
        summary
        and summary.get("complete") is True
        and summary.get("status", "complete") == "complete"
        and meta
        and meta.get("overrides") == list(overrides)
    )


def flatten_settings(settings: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """``{section: {key: v}}`` → ``{"section.key": v}`` (lists and tables as JSON text)."""
    out: dict[str, Any] = {}
    for section, keys in settings.items():
        if not isinstance(keys, dict):
            continue
        for key, value in keys.items():
            out[f"{section}.{key}"] = (
                json.dumps(value, sort_keys=True) if isinstance(value, (list, dict)) else value
            )
    return out


def kpis(summary: dict[str, Any]) -> dict[str, Any]:
    """The summary's scalar entries (tables as JSON text, ``settings`` left out)."""
    return {
        k: (json.dumps(v, sort_keys=True) if isinstance(v, (list, dict)) else v)
        for k, v in summary.items()
        if k != "settings"
    }


def _build_key(settings: dict[str, dict[str, Any]], sumocfg: Path) -> str:
    s = settings
    return json.dumps(
        [
            str(sumocfg),
            s["build"],
            s["requests"],
            s["network"],
            s["scenario"]["horizon_s"],
            s["scenario"]["seed"] if s["build"].get("recipe") == "small_city" else 0,
        ],
        sort_keys=True,
        default=str,
    )


def _zone_key(settings: dict[str, dict[str, Any]]) -> tuple[float, float, int] | None:
    a = settings.get("anticipation", {})
    if (
        a.get("technique", "none") == "none"
        or str(a.get("rate", "gen_b")).lower() not in ZONE_RATES
    ):
        return None
    r = settings.get("rates", {})
    if r.get("zones_file"):  # the runs read their zones from that file
        return None
    from ..rates.factory import DEFAULT_PARAMS

    d = DEFAULT_PARAMS["rej_pf"]
    return (float(r.get("t_max", d["t_max"])), float(r.get("time_limit", d["time_limit"])),
            int(r.get("node_limit", d["node_limit"])))


def prepare_builds(specs: list[RunSpec], scenario: Path, progress: bool) -> dict[str, str]:
    """Validate every run's settings and build each distinct scenario once (in this process).

    Returns
    -------
    dict
        ``{run_id: error}`` of the runs that cannot start.
    """
    from ..compose import prepare
    from ..config import load_scenario
    from ..network import load_network

    errors: dict[str, str] = {}
    built: dict[str, str] = {}
    nets: dict[str, Any] = {}
    zones_done: set[tuple[str, tuple[float, float, int]]] = set()
    for spec in specs:
        try:
            scn = load_scenario(scenario, spec.overrides)
        except Exception as exc:  # noqa: BLE001 - ConfigError and friends: this run is invalid
            errors[spec.run_id] = f"{type(exc).__name__}: {exc}"
            continue
        if DAY in spec.values:
            # the day axis names the table its recipe builds for that day: not a user's file
            scn = dataclasses.replace(scn, overridden=scn.overridden - {"requests.file"})
        if any(o.startswith(BUILD_INPUTS) for o in spec.overrides):
            # a run with its own build settings (e.g. a variant's build.seed or build.window_s)
            # names the files its recipe builds with them: not a user's files (docs/batch.md)
            own = {"requests.file", "fleet.placement_file"}
            scn = dataclasses.replace(scn, overridden=scn.overridden - own,
                                      caller_builds=frozenset(own & scn.overridden))
        key = _build_key(scn.settings, scn.sumocfg)
        if key not in built:
            try:
                prepare(scn, progress=progress)
                nc = scn.st.network
                nets[key] = load_network(
                    scn.net_file,
                    vclass=nc.vclass,
                    time_factor=nc.time_factor,
                    edge_penalty_s=nc.edge_penalty_s,
                    turn_aware=nc.turn_aware,
                )
                built[key] = ""
            except Exception as exc:  # noqa: BLE001
                built[key] = f"{type(exc).__name__}: {exc}"
        if built[key]:
            errors[spec.run_id] = f"build failed: {built[key]}"
            continue
        zk = _zone_key(scn.settings)
        if zk is not None and (key, zk) not in zones_done:
            from ..rates.zones import compute_zones

            try:  # cached on disk: the runs read it instead of solving the ILP themselves
                compute_zones(nets[key], t_max=zk[0], time_limit=zk[1], node_limit=zk[2])
            except Exception as exc:  # noqa: BLE001 - the run itself will report it
                log.warning("zones for %s could not be precomputed: %s", spec.run_id, exc)
            zones_done.add((key, zk))
    return errors


def _clean(df: pd.DataFrame) -> pd.DataFrame:
    """Make object columns with mixed types Parquet-safe (non-null values as text)."""
    for c in df.columns:
        if df[c].dtype == object:
            types = {
                type(v)
                for v in df[c]
                if v is not None and not (isinstance(v, float) and math.isnan(v))
            }
            if len(types) > 1 or (types and not types <= {str}):
                df[c] = [
                    None if v is None or (isinstance(v, float) and math.isnan(v)) else str(v)
                    for v in df[c]
                ]
    return df


def build_table(
    out: Path, specs: list[RunSpec], status: dict[str, dict[str, Any]], axes: list[str]
) -> pd.DataFrame:
    """The sweep table from the run directories and the statuses of this invocation."""
    rows = []
    for spec in specs:
        run_dir = out / "runs" / spec.run_id
        st = status.get(spec.run_id, {})
        summary = read_json(run_dir / "summary.json") or {}
        row: dict[str, Any] = {
            "run_id": spec.run_id,
            "status": st.get("status", "pending"),
            "ran": bool(st.get("ran", False)),
            "error": st.get("error", ""),
            "run_dir": str(Path("runs") / spec.run_id),
            "worker_pid": st.get("worker_pid"),
            "task_s": st.get("task_s"),
        }
        if st.get("status") == "failed":
            summary = {}
        row.update(flatten_settings(summary.get("settings", {})) if summary else {})
        row.update(spec.values)
        row.update({k: v for k, v in kpis(summary).items() if k not in row})
        rows.append(row)
    df = pd.DataFrame(rows)
    front = [c for c in FIRST_COLUMNS if c in df.columns] + [a for a in axes if a in df.columns]
    df = df[front + [c for c in df.columns if c not in front]]
    return _clean(df)


def write_sweep_table(df: pd.DataFrame, out: Path) -> None:
    """Write ``sweep.parquet`` and ``sweep.csv`` atomically."""
    from ..outputs import write_table

    write_table(df, out / "sweep.parquet")
    tmp = out / "sweep.csv.tmp"
    df.to_csv(tmp, index=False)
    tmp.replace(out / "sweep.csv")


# ---------------------------------------------------------------------- the sweep
#: Matches the main guard of a script (``if __name__ == "__main__":``).
_MAIN_GUARD = re.compile(r"""__name__\s*==\s*['"]__main__['"]""")


def unguarded_script() -> str | None:
    """The running script's path if it has no ``if __name__ == "__main__":`` guard.

    Worker *processes* re-import the main script (multiprocessing's spawn): without the
    guard the script's sweep starts again in every worker. ``None`` for a notebook, an
    interactive session or a guarded script.
    """
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if not path:
        return None
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError:
        return None
    return None if _MAIN_GUARD.search(text) else str(path)


def _client(cfg: SweepConfig):
    """A Dask client: the scheduler's, else a local cluster.

    With ``isolate = "process"`` every run is a subprocess, so the local cluster is threads
    in this process (``--workers`` threads: at most that many runs at once); nothing
    re-imports the caller, so a plain script without a main guard or a notebook works. With
    ``isolate = "worker"`` the runs need worker processes.
    """
    import dask
    from dask.distributed import Client, LocalCluster

    if cfg.scheduler:
        return Client(cfg.scheduler), None
    if cfg.workers < 1:
        msg = f"--workers must be >= 1, got {cfg.workers}"
        raise ValueError(msg)
    threads = cfg.isolation() == "process"
    if not threads:
        script = unguarded_script()
        if script is not None:
            msg = (f"{script}: sweep(isolate='worker') starts worker processes, which re-import "
                   "this script; put the sweep under `if __name__ == \"__main__\":` or use "
                   "isolate='process' (the default)")
            raise ValueError(msg)
    # a crashed worker fails its run; it is not re-run on another worker
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = LocalCluster(
            n_workers=1 if threads else cfg.workers,
            threads_per_worker=cfg.workers if threads else 1,
            processes=not threads,
            dashboard_address=None if threads else ":0",
            silence_logs=logging.ERROR,
        )
    return Client(cluster), cluster


def _stop_runs(out: Path, run_ids: list[str]) -> None:
    """SIGTERM the run subprocesses still going (their ``run.pid``), e.g. after Ctrl-C."""
    for rid in run_ids:
        pid_file = out / "runs" / rid / RUN_PID
        try:
            pid = int(pid_file.read_text().strip())
            cmdline = Path(f"/proc/{pid}/cmdline")
            if cmdline.exists() and b"sumo_ridepool" not in cmdline.read_bytes():
                continue  # not our run any more (pid reused)
            os.killpg(pid, signal.SIGTERM)
        except (OSError, ValueError):
            continue


def _skip_finished(specs: list[RunSpec], out: Path, status: dict[str, dict[str, Any]],
                   result: SweepResult) -> list[RunSpec]:
    """The runs still to do; the finished ones are marked done (not run again)."""
    todo = []
    for spec in specs:
        if is_finished(out / "runs" / spec.run_id, spec.overrides):
            status[spec.run_id] = {"status": "done", "ran": False}
            result.skipped.append(spec.run_id)
        else:
            todo.append(spec)
    return todo


def _record_finished(fut: Any, rid: str, out: Path, status: dict[str, dict[str, Any]],
                     result: SweepResult, bar: Any) -> None:
    """Record one finished future (a lost worker counts as a failed run)."""
    try:
        res = fut.result()
    except Exception as exc:  # noqa: BLE001 - the worker died or was lost
        res = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
        err_file = out / "runs" / rid / "error.txt"
        err_file.write_text(res["error"] + "\n")
    status[rid] = {
        "status": res["status"],
        "ran": True,
        "error": res.get("error", ""),
        "worker_pid": res.get("pid"),
        "task_s": res.get("seconds"),
    }
    if res["status"] in ("failed", "interrupted"):
        result.failed[rid] = res["error"]
        if bar is not None:  # above the progress bar, else a logged warning
            bar.write(f"run {rid} {res['status']}: {res['error']}")
        else:
            log.warning("run %s %s: %s", rid, res["status"], res["error"])
    else:
        result.ran.append(rid)


def run_sweep(cfg: SweepConfig) -> SweepResult:
    """Run (or resume) a sweep; write its table.

    Parameters
    ----------
    cfg
        The sweep.

    Returns
    -------
    SweepResult

    Raises
    ------
    ValueError
        On an invalid grid (repeated axes, conflicting variants, ...).
    """
    from tqdm import tqdm

    t0 = time.perf_counter()
    scenario = Path(cfg.scenario).resolve()
    out = Path(cfg.out).resolve()
    isolate = cfg.isolation()
    specs = cfg.grid.runs()
    axes = list(cfg.grid.axes)
    if (out / "summary.json").exists() or (out / ".lock").exists():
        msg = (f"--out {out} is a run directory (it holds summary.json or a run's lock); a sweep "
               "needs its own directory (new, or an earlier sweep's)")
        raise ValueError(msg)
    out.mkdir(parents=True, exist_ok=True)
    (out / "runs").mkdir(exist_ok=True)
    meta: dict[str, Any] = {
        "scenario": str(scenario),
        "axes": axes,
        "grid": dict(cfg.grid.axes.items()),
        "variants": {v.name: dict(v.settings) for v in cfg.grid.variants},
        "day": vars(cfg.grid.day) if cfg.grid.day else None,
        "base_overrides": cfg.grid.base,
        "runs": len(specs),
        "isolate": isolate,
        "scheduler": cfg.scheduler,
        "workers": None if cfg.scheduler else cfg.workers,
        "started": datetime.now().isoformat(timespec="seconds"),
    }
    (out / "sweep.json").write_text(json.dumps(meta, indent=2, default=str))

    status: dict[str, dict[str, Any]] = {}
    result = SweepResult(table=pd.DataFrame())
    todo = _skip_finished(specs, out, status, result)
    if cfg.progress and result.skipped:
        print(
            f"sweep: {len(result.skipped)} of {len(specs)} runs already finished, skipped",
            file=sys.stderr,
        )
    invalid = prepare_builds(todo, scenario, cfg.progress) if todo else {}
    for rid, err in invalid.items():
        status[rid] = {"status": "failed", "ran": False, "error": err}
        result.failed[rid] = err
        log.warning("run %s cannot start: %s", rid, err)
    # seed by seed, so a sweep cut short keeps complete pairs (grid.seed_major)
    submit = seed_major([s for s in todo if s.run_id not in invalid])
    for spec in submit:
        run_dir = out / "runs" / spec.run_id
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "run.json").write_text(
            json.dumps(
                {
                    "run_id": spec.run_id,
                    "values": spec.values,
                    "overrides": spec.overrides,
                    "scenario": str(scenario),
                },
                indent=2,
                default=str,
            )
        )

    def flush() -> None:
        result.table = build_table(out, specs, status, axes)
        write_sweep_table(result.table, out)

    if submit:
        from dask.distributed import as_completed

        client, cluster = _client(cfg)
        bar = tqdm(total=len(submit), unit="run", desc="sweep", disable=not cfg.progress)
        futures = []
        try:
            token = f"{os.getpid()}-{time.time_ns()}"
            for spec in submit:
                task = {
                    "run_id": spec.run_id,
                    "scenario": str(scenario),
                    "overrides": spec.overrides,
                    "run_dir": str(out / "runs" / spec.run_id),
                    "isolate": isolate,
                }
                futures.append(
                    client.submit(
                        execute_run, task, key=f"run-{spec.run_id}-{token}", pure=False, retries=0
                    )
                )
            rid_of = {f.key: s.run_id for f, s in zip(futures, submit, strict=True)}
            last_flush = time.monotonic()
            for fut in as_completed(futures):
                _record_finished(fut, rid_of[fut.key], out, status, result,
                                 bar if cfg.progress else None)
                bar.update(1)
                bar.set_postfix(failed=len(result.failed), refresh=False)
                if time.monotonic() - last_flush > 10.0:
                    flush()
                    last_flush = time.monotonic()
        finally:
            bar.close()
            for f in futures:
                if not f.done():
                    f.cancel()
            _stop_runs(out, [s.run_id for s in submit if s.run_id not in status])
            client.close()
            if cluster is not None:
                cluster.close()
            flush()
    else:
        flush()
    from .paired import write_paired  # method - baseline over paired seeds, with 95 % t intervals

    try:
        paired = write_paired(result.table, axes, out)
        meta["paired"] = paired.name if paired is not None else ""  # in the sweep's folder
    except Exception as exc:  # noqa: BLE001 - the table is written; the comparison is extra
        log.warning("paired differences not written: %s", exc)
    result.wall_s = time.perf_counter() - t0
    meta["finished"] = datetime.now().isoformat(timespec="seconds")
    meta["wall_s"] = result.wall_s
    meta["counts"] = {
        "ran": len(result.ran),
        "skipped": len(result.skipped),
        "failed": len(result.failed),
    }
    (out / "sweep.json").write_text(json.dumps(meta, indent=2, default=str))
    return result


# ---------------------------------------------------------------------- sweep files / CLI
def load_sweep_file(path: str | Path) -> dict[str, Any]:
    """Read a sweep file (TOML; see ``docs/batch.md``); paths are made relative to it.

    Raises
    ------
    ValueError
        On invalid TOML or unknown keys.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        msg = f"{path}: cannot read the sweep file ({exc})"
        raise ValueError(msg) from exc
    known = {
        "scenario",
        "out",
        "seeds",
        "workers",
        "scheduler",
        "isolate",
        "set",
        "grid",
        "variant",
        "day",
        "preset",
    }
    unknown = sorted(set(data) - known)
    if unknown:
        msg = f"{path}: unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}"
        raise ValueError(msg)
    for key in ("scenario", "out"):
        if key in data:
            p = Path(str(data[key]))
            data[key] = p if p.is_absolute() else (path.parent / p)
    if isinstance(data.get("set"), dict):
        data["set"] = [f"{k}={_toml(v)}" for k, v in data["set"].items()]
    return data


def _alias_override(text: str) -> str:
    """``theta=2`` → ``anticipation.theta=2`` (aliases allowed in ``--set`` of a sweep)."""
    key, sep, value = text.partition("=")
    if sep and key.strip() in ALIASES:
        return f"{ALIASES[key.strip()]}={value}"
    return text


def _toml(v: Any) -> str:
    from .grid import toml_value

    return toml_value(v)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``python -m sumo_ridepool sweep``."""
    p.add_argument("scenario", nargs="?", type=Path, help="SUMO .sumocfg with a .toml sidecar")
    p.add_argument("--file", type=Path, help="sweep file (TOML) holding the same options")
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=V1,V2,...",
        help="an axis: section.key or alias (theta, gamma, rate, node, technique, m, "
        "phi, fleet, capacity, seed, dispatcher, mover, day)",
    )
    p.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="NAME:KEY=V,...",
        help="a named bundle of settings (the 'variant' axis)",
    )
    p.add_argument("--preset", default="", metavar="NAME",
                   help="a shipped bundle of settings for every run, applied over the sidecar "
                   "and under --set/--grid/--variant (`python -m sumo_ridepool presets`)")
    p.add_argument("--seeds", type=int, help="add scenario.seed = base seed + 0..N-1")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override for every run (as in the run command; aliases allowed)",
    )
    p.add_argument(
        "--day-start",
        default="",
        help="template of build.window_start for the day axis, e.g. '{day} 13:00:00'",
    )
    p.add_argument("--day-file", default="", help="template of requests.file for the day axis")
    p.add_argument("--workers", type=int, help="local worker processes (default 2)")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler")
    p.add_argument(
        "--isolate",
        choices=("process", "worker"),
        help="a fresh subprocess per run (process, the default) or the run inside "
        "the worker process (worker)",
    )
    p.add_argument("--out", type=Path, help="sweep directory (default sweeps/<scenario>-<time>)")
    p.add_argument("--dry-run", action="store_true", help="list the runs and exit")
    p.add_argument("--quiet", action="store_true", help="no progress output")


def config_from_args(args: argparse.Namespace) -> SweepConfig:
    """Build a :class:`SweepConfig` from the command line (and ``--file``).

    Command-line options override the file; ``--grid``/``--variant``/``--set`` add to it.

    Raises
    ------
    ValueError
        On missing scenario or invalid grid.
    """
    from ..catalog import resolve_scenario
    from ..config import load_scenario

    data = load_sweep_file(args.file) if args.file else {}
    scenario = args.scenario or data.get("scenario")
    if scenario is None:
        msg = "no scenario: give SCENARIO.sumocfg or 'scenario' in the sweep file"
        raise ValueError(msg)
    scenario = resolve_scenario(scenario)
    base = [_alias_override(o) for o in list(data.get("set", [])) + list(args.overrides)]
    preset = getattr(args, "preset", "") or data.get("preset") or ""
    if preset:
        if not isinstance(preset, str):
            msg = f"preset must be a preset name, got {preset!r}"
            raise ValueError(msg)
        base = [f"{PRESET_KEY}={preset}", *base]  # load_scenario applies it under the --set
    base_scn = load_scenario(scenario, base)
    grid = Grid(base=base)
    for name, values in (data.get("grid") or {}).items():
        grid.add_axis(name, values if isinstance(values, list) else [values])
    for text in args.grid:
        grid.add_grid_text(text)
    for entry in data.get("variant", []) or []:
        v = dict(entry)
        name = v.pop("name", "")
        grid.add_variant(Variant.make(name, v))
    for text in args.variant:
        grid.add_variant(Variant.parse(text))
    seeds = args.seeds if args.seeds is not None else data.get("seeds")
    if seeds is None and SEED_KEY not in grid.axes and _compares_anticipation(grid):
        seeds = DEFAULT_ANTICIPATION_SEEDS  # paired intervals need replicates (issue 13)
        print(f"sweep: anticipation comparison without --seeds: {seeds} seeds", file=sys.stderr)
    if seeds:
        grid.add_seeds(int(seeds), base_scn.st.scenario.seed)
    if DAY in grid.axes:
        day = data.get("day") or {}
        grid.day = DayTemplate.default(
            base_scn.settings,
            args.day_start or day.get("start", ""),
            args.day_file or day.get("file", ""),
        )
    out = (
        args.out
        or data.get("out")
        or Path("sweeps") / (f"{base_scn.name}-{datetime.now():%Y%m%d-%H%M%S}")
    )
    workers = args.workers or int(data.get("workers", 2))
    scheduler = args.scheduler or data.get("scheduler") or None
    isolate = args.isolate or data.get("isolate", "process")
    return SweepConfig(
        Path(scenario),
        Path(out),
        grid,
        workers=workers,
        scheduler=scheduler,
        isolate=isolate,
        progress=not args.quiet,
    )


DEFAULT_ANTICIPATION_SEEDS = 5


def _compares_anticipation(grid: Grid) -> bool:
    """Whether an axis (or a variant) varies an ``anticipation.*`` setting."""
    return any(a.startswith("anticipation.") for a in grid.axes) or any(
        k.startswith("anticipation.") for v in grid.variants for k in dict(v.settings))


def run(args: argparse.Namespace) -> int:
    """Run ``sweep``; exit code 0 when every run finished, 1 when some failed."""
    cfg = config_from_args(args)
    specs = cfg.grid.runs()
    if args.dry_run:
        for s in specs:
            print(s.run_id, " ".join(s.overrides[len(cfg.grid.base) :]))
        print(f"{len(specs)} runs")
        return 0
    import distributed  # noqa: F401  (configures its loggers on import; quiet them after)

    logging.getLogger("distributed").setLevel(logging.ERROR)
    res = run_sweep(cfg)
    print(
        f"sweep {cfg.out}: {len(specs)} runs, {len(res.ran)} ran, {len(res.skipped)} skipped "
        f"(finished before), {len(res.failed)} failed; {res.wall_s:.1f} s"
    )
    for rid, err in res.failed.items():
        print(f"  failed {rid}: {err}")
    every = all_failed_message(res)
    if every:
        print(f"error: {every}", file=sys.stderr)
    print(f"table: {Path(cfg.out) / 'sweep.parquet'} (+ sweep.csv)")
    if (Path(cfg.out) / "paired.md").is_file():
        print(f"paired differences: {Path(cfg.out) / 'paired.md'} (+ paired.csv)")
    return 1 if res.failed else 0


__all__ = [
    "SEED_KEY",
    "VARIANT",
    "SweepConfig",
    "SweepFailedError",
    "SweepResult",
    "add_arguments",
    "config_from_args",
    "execute_run",
    "load_sweep_file",
    "resolve_key",
    "run",
    "run_sweep",
]
