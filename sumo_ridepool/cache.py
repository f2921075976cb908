"""The on-disk cache: what is in it, cleaning it, and its size bound.

The cache folder (:func:`~sumo_ridepool.network.cache_dir`: ``$SUMO_RIDEPOOL_CACHE`` or
``~/.cache/sumo_ridepool``) holds travel-time matrices (``net-*.npz``, one per network file
and network settings: 134 MB for Manhattan), particle-filter zones (``zones-*.npz``, one per
matrix, ``t_M`` and node limit) and the built-in scenario (``builtin-v*/``). Every entry
can be rebuilt; reading one marks it used (its modification time), so the least recently
used go first when the cache is over its bound, ``$SUMO_RIDEPOOL_CACHE_MAX_MB`` (default
:data:`DEFAULT_MAX_MB`; ``0``: no bound), checked after every write.

``python -m sumo_ridepool cache list`` shows what each entry is for (network file, settings),
its size and last use; ``cache clean`` applies the bound, ``--older-than 7d`` removes what was
not used for a week, ``--all`` everything.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import re
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

log = logging.getLogger(__name__)

#: Environment variable bounding the cache (MB); ``0`` means no bound.
MAX_ENV = "SUMO_RIDEPOOL_CACHE_MAX_MB"
DEFAULT_MAX_MB = 2048.0
#: A crashed write leaves ``*.tmp.npz``; one older than this is garbage.
STALE_TMP_S = 3600.0


@dataclass(frozen=True)
class CacheEntry:
    """One entry of the cache folder.

    Attributes
    ----------
    path
        File or folder.
    kind
        ``network matrix``, ``zones``, ``builtin scenario``, ``partial write`` or ``other``.
    what
        What it is for (network file and settings, ``t_M``...), as far as it says.
    size
        Bytes (a folder: every file in it).
    last_used
        Seconds since the epoch of the last read or write (modification time).
    """

    path: Path
    kind: str
    what: str
    size: int
    last_used: float


def max_bytes() -> float:
    """The size bound in bytes (``inf`` without one).

    Raises
    ------
    ValueError
        If ``$SUMO_RIDEPOOL_CACHE_MAX_MB`` is not a non-negative number.
    """
    text = os.environ.get(MAX_ENV, "").strip()
    try:
        mb = float(text) if text else DEFAULT_MAX_MB
    except ValueError:
        mb = -1.0
    if not mb >= 0:
        msg = f"${MAX_ENV}={text!r}: expected a number of megabytes >= 0 (0: no bound)"
        raise ValueError(msg)
    return float("inf") if mb == 0 else mb * 1e6


def touch(path: Path) -> None:
    """Mark an entry used now (a cache hit); a read-only cache is left as it is."""
    with contextlib.suppress(OSError):
        os.utime(path)


def _meta(path: Path) -> dict:
    import numpy as np

    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
    except Exception:  # noqa: BLE001 - an unreadable entry is listed as such
        return {"unreadable": True}
    return meta if isinstance(meta, dict) else {}


def _describe(path: Path) -> tuple[str, str]:
    name = path.name
    if path.is_dir():
        return ("builtin scenario" if name.startswith("builtin-v") else "other"), name
    if ".tmp." in name:
        return "partial write", "left by a write that did not finish"
    meta = _meta(path) if name.endswith(".npz") else {}
    if meta.get("unreadable"):
        return "other", "unreadable (rebuilt on next use)"
    if name.startswith("net-"):
        s = meta.get("settings") or {}
        net = meta.get("net_file") or f"network sha256 {str(meta.get('net_hash', '?'))[:12]}"
        keys = ", ".join(f"{k}={v}" for k, v in s.items()) if isinstance(s, dict) else ""
        return "network matrix", f"{net} ({keys})"
    if name.startswith("zones-"):
        net = meta.get("net_file") or f"{meta.get('n_nodes', '?')} nodes"
        return "zones", (f"{net} (t_M={meta.get('t_max', '?')} s, node_limit="
                         f"{meta.get('node_limit', '?')}, {meta.get('objective', '?')} zones)")
    return "other", name


def _size(path: Path) -> int:
    if path.is_dir():
        return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())
    return path.stat().st_size


def entries(root: Path | None = None) -> list[CacheEntry]:
    """Every entry of the cache folder, least recently used first."""
    from .network import cache_dir

    root = cache_dir() if root is None else root
    out = []
    for p in root.iterdir():
        try:
            kind, what = _describe(p)
            out.append(CacheEntry(p, kind, what, _size(p), p.stat().st_mtime))
        except OSError:  # removed meanwhile by another process
            continue
    return sorted(out, key=lambda e: (e.last_used, e.path.name))


def _remove(entry: CacheEntry) -> bool:
    try:
        if entry.path.is_dir():
            shutil.rmtree(entry.path)
        else:
            entry.path.unlink()
    except FileNotFoundError:
        return True
    except OSError as exc:
        log.warning("cache: could not remove %s (%s)", entry.path, exc)
        return False
    return True


def enforce_limit(keep: Path | None = None, root: Path | None = None) -> list[CacheEntry]:
    """Remove the least recently used files until the cache fits its bound; return them.

    ``keep`` (the entry just written) and folders (the built-in scenario) are never removed
    here; a write that did not finish and is older than an hour always is.
    """
    limit = max_bytes()
    all_entries = entries(root)
    now = time.time()
    removed = [e for e in all_entries
               if e.kind == "partial write" and now - e.last_used > STALE_TMP_S and _remove(e)]
    total = sum(e.size for e in all_entries if e not in removed)
    for e in all_entries:
        if total <= limit:
            break
        if e in removed or e.path.is_dir() or (keep is not None and e.path == keep):
            continue
        if _remove(e):
            removed.append(e)
            total -= e.size
            log.info("cache over %.0f MB: removed %s (%s, %.1f MB, last used %s)", limit / 1e6,
                     e.path.name, e.what, e.size / 1e6, time.strftime(
                         "%Y-%m-%d %H:%M", time.localtime(e.last_used)))
    return removed


def parse_age(text: str) -> float:
    """``"7d"``, ``"12h"``, ``"30m"``, ``"90s"`` or a number of days → seconds.

    Raises
    ------
    ValueError
        On anything else.
    """
    m = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*([dhms]?)\s*", str(text))
    if not m:
        msg = f"--older-than {text!r}: expected e.g. 7d, 12h, 30m, 90s or a number of days"
        raise ValueError(msg)
    unit = {"d": 86400.0, "": 86400.0, "h": 3600.0, "m": 60.0, "s": 1.0}[m.group(2)]
    return float(m.group(1)) * unit


# ---------------------------------------------------------------------- command line
def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``python -m sumo_ridepool cache``."""
    sub = p.add_subparsers(dest="cache_command", metavar="ACTION", required=True,
                           help="list or clean")
    sub.add_parser("list", help="every entry: what, for which network/settings, size, last use",
                   description="every entry: what, for which network/settings, size, last use")
    c = sub.add_parser("clean", help="remove entries (default: down to the size bound)",
                       description="remove entries: without options the least recently used "
                       f"until the cache fits ${MAX_ENV} (default {DEFAULT_MAX_MB:.0f} MB)")
    c.add_argument("--older-than", metavar="AGE",
                   help="remove what was not used for AGE (7d, 12h, 30m; a number: days)")
    c.add_argument("--all", action="store_true", help="remove every entry")


def _fmt(e: CacheEntry) -> str:
    when = time.strftime("%Y-%m-%d %H:%M", time.localtime(e.last_used))
    return f"{e.size / 1e6:9.1f} MB  {when}  {e.kind:16s} {e.path.name}  {e.what}"


def run(args: argparse.Namespace) -> int:
    """Run ``cache list`` / ``cache clean``."""
    from .network import cache_dir

    root = cache_dir()
    limit = max_bytes()
    bound = "no bound" if limit == float("inf") else f"bound {limit / 1e6:.0f} MB"
    if args.cache_command == "list":
        found = entries(root)
        print(f"cache {root}: {len(found)} entries, "
              f"{sum(e.size for e in found) / 1e6:.1f} MB ({bound}, ${MAX_ENV}); "
              "least recently used first")
        for e in found:
            print(_fmt(e))
        return 0
    if args.all:
        gone = [e for e in entries(root) if _remove(e)]
    elif args.older_than is not None:
        cutoff = time.time() - parse_age(args.older_than)
        gone = [e for e in entries(root) if e.last_used < cutoff and _remove(e)]
    else:
        gone = enforce_limit(root=root)
    for e in gone:
        print(f"removed {_fmt(e)}")
    left = entries(root)
    print(f"removed {len(gone)} entries ({sum(e.size for e in gone) / 1e6:.1f} MB); "
          f"{len(left)} left ({sum(e.size for e in left) / 1e6:.1f} MB, {bound})")
    return 0
