"""Helpers shared by the city builders: data location, input hashing, running SUMO tools.

Nothing here holds state: every function takes what it needs and returns a value.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import subprocess
import time
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..datadirs import default_data_root
from ..errors import ConfigError, ToolError

if TYPE_CHECKING:
    from ..settings import Settings

#: Mean Earth radius (m) used for haversine lengths (IUGG).
EARTH_RADIUS_M = 6_371_008.8

def say(progress: bool, msg: str) -> None:
    """Log a progress line (``INFO`` on ``sumo_ridepool.cities``) when ``progress`` is true.

    The command line shows ``INFO`` on stderr by default (``--log-level WARNING`` hides it).
    """
    if progress:
        logging.getLogger("sumo_ridepool.cities").info(msg)


def hash_inputs(files: Iterable[str | Path], params: dict[str, Any]) -> str:
    """SHA-256 (hex, 16 characters) over the bytes of ``files`` and the JSON of ``params``.

    Raises
    ------
    FileNotFoundError
        If one of the files is missing.
    """
    h = hashlib.sha256()
    for name in files:
        f = Path(name)
        if not f.is_file():
            msg = f"input file not found: {f}"
            raise FileNotFoundError(msg)
        h.update(f.name.encode())
        with open(f, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
    h.update(json.dumps(params, sort_keys=True, default=str).encode())
    return h.hexdigest()[:16]


def read_stamp(path: Path) -> dict[str, Any] | None:
    """Read a build report JSON; ``None`` if missing or unreadable."""
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def stamp_file(target: Path) -> Path:
    """The build report of a derived file: ``<target>.build.json`` next to it."""
    return target.with_name(target.name + ".build.json")


def current_stamp(
    stamp: Path, key: str, *targets: Path, force: bool = False
) -> dict[str, Any] | None:
    """The build report ``stamp`` when the files it describes can be reused as they are.

    The one stamp scheme of every recipe: a derived file is reused when it exists and its
    build report (JSON) records ``inputs_hash == key`` (:func:`hash_inputs` of the input
    files and the build settings); otherwise (or with ``force``) it is rebuilt.

    Returns
    -------
    dict or None
        The report, or ``None`` when ``force`` is set, a target is missing, or the report is
        missing, unreadable or records another hash.
    """
    if force or not all(Path(t).is_file() for t in targets):
        return None
    report = read_stamp(stamp)
    if not report or report.get("inputs_hash") != key:
        return None
    return report


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write JSON atomically (temporary file + rename)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=1, sort_keys=False, default=str)
        fh.write("\n")
    os.replace(tmp, path)


def sumo_binary(name: str) -> str:
    """Path of a SUMO binary (``netconvert``, ``netgenerate``, ``sumo``) via sumolib."""
    import sumolib

    return sumolib.checkBinary(name)


def sumo_version(binary: str) -> str:
    """First line of ``BINARY --version`` (e.g. ``Eclipse SUMO netconvert Version 1.28.0``)."""
    out = subprocess.run([binary, "--version"], capture_output=True, text=True, check=False)
    return (out.stdout or out.stderr).splitlines()[0].strip() if (out.stdout or out.stderr) else ""


def run_tool(args: list[str], log_file: Path, *, what: str) -> float:
    """Run a SUMO command line tool, write its output to ``log_file``, return seconds taken.

    Raises
    ------
    RuntimeError
        If the tool exits non-zero (the message holds the log's last lines).
    """
    t0 = time.perf_counter()
    proc = subprocess.run(args, capture_output=True, text=True, check=False)
    dt = time.perf_counter() - t0
    log_file.write_text("$ " + " ".join(args) + "\n" + proc.stdout + proc.stderr, encoding="utf-8")
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-15:])
        msg = f"{what} failed (exit {proc.returncode}); log {log_file}:\n{tail}"
        raise ToolError(msg)
    return dt


def count_warnings(log_file: Path) -> int:
    """Number of ``Warning:`` lines in a tool log."""
    try:
        return sum(
            1
            for line in log_file.read_text(encoding="utf-8").splitlines()
            if line.startswith("Warning")
        )
    except OSError:
        return 0


def haversine_m(
    lon1: np.ndarray, lat1: np.ndarray, lon2: np.ndarray, lat2: np.ndarray
) -> np.ndarray:
    """Great-circle distance (m) between WGS84 points (degrees), vectorised.

    :meth:`pyproj.Geod.inv` on the sphere of radius :data:`EARTH_RADIUS_M` (the haversine
    distance; the sphere is kept so that built networks keep their edge lengths; the WGS84
    ellipsoid would differ by up to 0.5 %).
    """
    from pyproj import Geod

    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (lon1, lat1, lon2, lat2)))
    lo1, la1, lo2, la2 = (a.ravel() for a in arrays)
    _, _, dist = Geod(a=EARTH_RADIUS_M, f=0.0).inv(lo1, la1, lo2, la2)
    return np.asarray(dist, dtype=float).reshape(arrays[0].shape)


# --- shared by the recipes of build.py and weekday.py
DOWNLOAD_HINT = (
    "get the data with `python -m sumo_ridepool data fetch NAME` (needs internet; "
    "`python -m sumo_ridepool data list` names the data sets and where they are looked for) "
    "or point [build] data_root / $SUMO_RIDEPOOL_DATA at a folder that has it"
)


def download_hint(folder: Path) -> str:
    """:data:`DOWNLOAD_HINT` naming the data set of ``folder`` (or a parent) where known."""
    from ..datasets import DATASETS

    names = {d.name for d in DATASETS}
    for part in (folder, *folder.parents):
        if part.name in names:
            return DOWNLOAD_HINT.replace("fetch NAME", f"fetch {part.name}")
    return DOWNLOAD_HINT


def sumocfg_net_file(sumocfg: Path, *, built: bool = False) -> Path:
    """The ``<net-file>`` of a ``.sumocfg``, resolved against its folder.

    ``built``: the recipe builds this network, so it may not reach out of the folder through
    a symbolic link (:func:`build_target`).

    Raises
    ------
    ValueError
        If the file cannot be parsed or names no net file (:class:`ConfigError` for a link
        out when ``built``).
    """
    try:
        root = ET.parse(sumocfg).getroot()
    except (ET.ParseError, OSError) as exc:
        msg = f"{sumocfg}: not a readable SUMO configuration ({exc})"
        raise ValueError(msg) from exc
    for el in root.iter("net-file"):
        value = (el.get("value") or "").split(",")[0].strip()
        if value:
            if built:
                return build_target(sumocfg.parent, value)
            p = Path(value)
            return p if p.is_absolute() else (sumocfg.parent / p).resolve()
    msg = f"{sumocfg}: no <net-file> in the configuration"
    raise ValueError(msg)


def resolve_path(scenario_dir: Path, value: str) -> Path:
    p = Path(value).expanduser()
    return p if p.is_absolute() else (scenario_dir / p).resolve()


def build_target(scenario_dir: Path, value: str) -> Path:
    """:func:`resolve_path` of a file a recipe writes: never through a link out of the folder.

    The scenario folder is untrusted input (docs/reliability.md): a derived file, or a
    folder on its way (``networks/generated``), that is a symbolic link to elsewhere would
    make the build write wherever it points. A path that resolves to where it is named (the
    shipped ``../networks/generated/``) and a link that stays inside ``scenario_dir`` are
    fine.

    Raises
    ------
    ConfigError
        Naming the path, the link's target and the folder.
    """
    folder = Path(scenario_dir).resolve()
    p = Path(value).expanduser()
    named = Path(os.path.normpath(p if p.is_absolute() else folder / p))
    resolved = named.resolve()
    if resolved != named and not resolved.is_relative_to(folder):
        msg = (f"{named}: a derived file the recipe would build through a symbolic link to "
               f"{resolved}, outside the scenario folder {folder}; it never builds through a "
               "link")
        raise ConfigError(msg)
    return resolved


def data_root_of(st: Settings, scenario_dir: Path) -> Path:
    """``build.data_root`` resolved against the scenario folder, else the default root."""
    value = st.build.data_root
    if value:
        return resolve_path(scenario_dir, value)
    return default_data_root()


def need_folder(folder: Path, what: str) -> None:
    if not folder.is_dir():
        msg = f"{what}: data folder {folder} not found; {download_hint(folder)}"
        raise FileNotFoundError(msg)


def build_window_s(st: Settings, default_s: float | None = None) -> float:
    """The request window a recipe builds: ``build.window_s``, else ``default_s`` (the
    recipe's own demand span) or, for an import, ``scenario.horizon_s``."""
    if st.build.window_s:
        return float(st.build.window_s)
    return float(default_s) if default_s is not None else float(st.scenario.horizon_s)
