"""Run directories: one run per directory, locked while it writes (issue 11).

A run directory must be new or empty; ``--overwrite`` clears the outputs of an earlier run
(only a run's own files, :data:`RUN_OUTPUTS`). While a run writes, ``RUN_DIR/.lock`` holds its
pid and host: a second writer is refused, a lock left by a dead process is taken over.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import socket
import time
from pathlib import Path

from .config import ConfigError

log = logging.getLogger(__name__)

#: Files and folders a run writes into its run directory (what ``--overwrite`` clears).
RUN_OUTPUTS = (
    "requests.parquet", "refused.parquet", "vehicles.parquet", "epochs.parquet", "epochs.parts",
    "positions.parquet", "rates.parquet", "alternatives.parquet", "summary.json", "commands.jsonl",
    "tripinfo.xml",
    "stops.xml", "sumo.log", "view.xml", "sumo_inputs", "replay", "report", "run.sumocfg",
    # sumo.outputs (movers.sumo_mover.SUMO_OUTPUTS)
    "fcd.xml", "emission.xml", "sumo_summary.xml", "edgedata.xml", "lanedata.xml",
    "vehroutes.xml", "queue.xml", "netstate.xml", "lanechange.xml", "collisions.xml",
    "statistics.xml",
)
#: Files a sweep keeps next to a run's outputs (never a reason to refuse the directory).
SWEEP_FILES = ("run.json", "run.log", "error.txt", "run.pid")
LOCK = ".lock"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class RunLock:
    """``RUN_DIR/.lock`` (pid, host) held while a run writes its directory.

    A second writer is refused; a lock left by a killed process (same host, pid gone) is
    stale and taken over.
    """

    def __init__(self, folder: Path) -> None:
        self.path = Path(folder) / LOCK
        self.held = False

    def acquire(self) -> None:
        """Take the lock or raise :class:`ConfigError` naming the process that holds it."""
        me = {"pid": os.getpid(), "host": socket.gethostname(), "since": time.time()}
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                try:
                    other = json.loads(self.path.read_text() or "{}")
                except (OSError, ValueError):
                    other = {}
                pid = other.get("pid") if isinstance(other, dict) else None
                same_host = isinstance(other, dict) and other.get("host") == me["host"]
                if isinstance(pid, int) and (not same_host or _pid_alive(pid)):
                    msg = (f"{self.path.parent}: another run (pid {pid} on {other.get('host')}) "
                           f"is writing this run directory (if none is, delete {self.path})")
                    raise ConfigError(msg) from None
                try:
                    young = time.time() - self.path.stat().st_mtime < 10.0
                except OSError:
                    young = False
                if pid is None and young:  # just created by a run that has not written it yet
                    msg = f"{self.path.parent}: another run is starting in this run directory"
                    raise ConfigError(msg) from None
                log.warning("%s: removing a stale lock (%s)", self.path, other or "unreadable")
                self.path.unlink(missing_ok=True)
                continue
            with os.fdopen(fd, "w") as fh:
                json.dump(me, fh)
            self.held = True
            return
        msg = f"{self.path}: could not take the run directory's lock"
        raise ConfigError(msg)

    def release(self) -> None:
        """Remove the lock file (if this process holds it)."""
        if self.held:
            self.path.unlink(missing_ok=True)
            self.held = False


def claim_run_dir(out: Path, *, overwrite: bool) -> RunLock:
    """Create and lock ``out``; refuse a run directory that already holds outputs.

    Parameters
    ----------
    out
        The run directory.
    overwrite
        Clear the outputs of an earlier run in ``out`` first (``--overwrite``). Only a run's
        own files (:data:`RUN_OUTPUTS`) are ever deleted: a folder holding anything else is
        refused even then.

    Raises
    ------
    ConfigError
        If ``out`` is not empty (without ``overwrite``), holds foreign files, or is being
        written by another run.
    OSError
        If ``out`` cannot be created or written (e.g. read-only).
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        msg = f"--out {out} exists and is not a directory"
        raise ConfigError(msg)
    out.mkdir(parents=True, exist_ok=True)
    lock = RunLock(out)
    lock.acquire()
    try:
        present = sorted(p.name for p in out.iterdir() if p.name not in (*SWEEP_FILES, LOCK))
        if present:
            foreign = [n for n in present if n not in RUN_OUTPUTS and not n.endswith(".tmp")]
            if not overwrite:
                msg = (f"--out {out} is not empty ({', '.join(present[:5])}"
                       f"{', ...' if len(present) > 5 else ''}); give an empty or new directory, "
                       "or --overwrite to clear the earlier run's outputs")
                raise ConfigError(msg)
            if foreign:
                msg = (f"--out {out} holds files that are not run outputs "
                       f"({', '.join(foreign[:5])}); --overwrite only clears a run directory")
                raise ConfigError(msg)
            for name in present:
                p = out / name
                if p.is_dir() and not p.is_symlink():
                    shutil.rmtree(p)
                else:
                    p.unlink()
    except BaseException:
        lock.release()
        raise
    return lock
