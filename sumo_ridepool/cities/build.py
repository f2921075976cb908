"""Build what a scenario's sidecar names: ``ensure_built`` (run loader and ``python -m sumo_ridepool build``).

Recipes (``[build] recipe``)
----------------------------
``"manhattan"``
    The SUMO net named by the ``.sumocfg`` (``manhattan-<day>-h<hour>.net.xml``, converted
    from ``<data_root>/manhattan-network-wallar`` by :func:`~.manhattan.build_manhattan_net`)
    and the request table ``[requests] file`` (imported from ``<data_root>/<taxi_file>`` by
    :func:`~.nyc_taxi.import_trips`: pickups in ``[window_start, window_start + horizon_s)``,
    both ends inside ``manhattan-network-wallar/nyc_poly.kml``, snapped within
    ``[requests] snap_max_m``).
``"small_city"``
    The seeded stand-in of :mod:`.small_city` (net named by the ``.sumocfg``, requests
    ``[requests] file``, ``[build] n_requests`` requests over the paper's 12 h
    (:data:`~.small_city.DEMAND_SPAN_S`, independent of ``horizon_s``, so a shorter horizon
    simulates the first part of the same demand). The city and its demand are fixed
    (generator seed :data:`~.small_city.CITY_SEED`): ``[scenario] seed`` varies the runs, not
    the city, so seed sweeps share one set of files.
``"shenzhen"``
    West Futian, Shenzhen, from the OSMnx GraphML ``<data_root>/[build] graphml_file``
    (default ``shenzhen-futian-osmnx/G.graphml``) by :func:`~.graphml.build_graphml_net`
    (net named by the ``.sumocfg``), and a seeded synthetic two-cluster demand of
    ``[build] n_requests`` over 12 h (:func:`~.shenzhen.build_shenzhen`; demand seed
    ``[build] seed``, fixed per scenario).
``"sumo_scenario"``
    An existing SUMO scenario under ``<data_root>/[build] data_folder`` (e.g. Bologna Andrea
    Costa) run as it is: every file the ``.sumocfg`` names in its own generated folder is a
    symbolic link to the file of that name in the data folder (nothing is copied), and a
    seeded uniform demand of ``[build] n_requests`` over ``horizon_s`` (or ``window_s``) is
    drawn on the edges a car can reach and leave, and, with ``[fleet] placement = "file"``,
    the fleet's start edges (``[build] seed``; :func:`~.sumo_scenario.build_sumo_scenario`).
``""`` (absent)
    Nothing to build.

All recipes are cached (input hashes in ``*.build.json`` / ``*.counts.json``): a second
call only checks. Relative paths in the sidecar are relative to the scenario folder;
``data_root = ""`` means ``$SUMO_RIDEPOOL_DATA``, else the per-user data folder, else
``../shared/data`` next to a checkout (:func:`~.common.default_data_root`).
"""

from __future__ import annotations

import copy
import time
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from ..config import SCHEMA
from .common import current_stamp, default_data_root, say
from .manhattan import DATA_FOLDER as MANHATTAN_FOLDER
from .manhattan import build_manhattan_net, net_name
from .nyc_taxi import ImportWindow, TaxiImportOptions, import_inputs_hash, import_trips
from .shenzhen import GRAPHML as SHENZHEN_GRAPHML
from .shenzhen import build_shenzhen
from .small_city import CITY_SEED, DEMAND_SPAN_S, build_small_city
from .sumo_scenario import UniformDemand, build_sumo_scenario

RECIPES = ("manhattan", "small_city", "shenzhen", "sumo_scenario", "manhattan_weekday")

#: Bump when the request import changes so cached tables are rebuilt.
IMPORT_VERSION = 1

DOWNLOAD_HINT = (
    "get the data with `python -m sumo_ridepool data fetch NAME` (needs internet; "
    "`python -m sumo_ridepool data list` names the data sets and where they are looked for) "
    "or point [build] data_root / $SUMO_RIDEPOOL_DATA at a folder that has it"
)


def _get(sidecar: Mapping[str, Any], section: str, key: str) -> Any:
    """``[section] key`` of a (raw or validated) sidecar, else its default in ``config.SCHEMA``.

    The schema is the one source of the defaults: a recipe given a raw sidecar builds what
    the run (which validates the sidecar first) would build.
    """
    default = copy.deepcopy(SCHEMA[section][key][1])
    value = (sidecar.get(section) or {}).get(key, default)
    return default if value is None else value


def sumocfg_net_file(sumocfg: Path) -> Path:
    """The ``<net-file>`` of a ``.sumocfg``, resolved against its folder.

    Raises
    ------
    ValueError
        If the file cannot be parsed or names no net file.
    """
    try:
        root = ET.parse(sumocfg).getroot()
    except (ET.ParseError, OSError) as exc:
        msg = f"{sumocfg}: not a readable SUMO configuration ({exc})"
        raise ValueError(msg) from exc
    for el in root.iter("net-file"):
        value = (el.get("value") or "").split(",")[0].strip()
        if value:
            p = Path(value)
            return p if p.is_absolute() else (sumocfg.parent / p).resolve()
    msg = f"{sumocfg}: no <net-file> in the configuration"
    raise ValueError(msg)


def _resolve(scenario_dir: Path, value: str) -> Path:
    p = Path(value).expanduser()
    return p if p.is_absolute() else (scenario_dir / p).resolve()


def _find_sumocfg(sidecar: dict[str, Any], scenario_dir: Path) -> Path | None:
    name = _get(sidecar, "scenario", "name")
    if name and (scenario_dir / f"{name}.sumocfg").is_file():
        return scenario_dir / f"{name}.sumocfg"
    return None


def _data_root(sidecar: dict[str, Any], scenario_dir: Path) -> Path:
    value = _get(sidecar, "build", "data_root")
    if value:
        return _resolve(scenario_dir, value)
    return default_data_root()


def download_hint(folder: Path) -> str:
    """:data:`DOWNLOAD_HINT` naming the data set of ``folder`` (or a parent) where known."""
    from ..datasets import DATASETS

    names = {d.name for d in DATASETS}
    for part in (folder, *folder.parents):
        if part.name in names:
            return DOWNLOAD_HINT.replace("fetch NAME", f"fetch {part.name}")
    return DOWNLOAD_HINT


def _need_folder(folder: Path, what: str) -> None:
    if not folder.is_dir():
        msg = f"{what}: data folder {folder} not found; {download_hint(folder)}"
        raise FileNotFoundError(msg)


def _ensure_manhattan(
    sidecar: dict[str, Any],
    scenario_dir: Path,
    sumocfg: Path | None,
    *,
    force: bool,
    progress: bool,
) -> None:
    day = str(_get(sidecar, "build", "day"))
    hour = int(_get(sidecar, "build", "hour"))
    root = _data_root(sidecar, scenario_dir)
    wallar = root / MANHATTAN_FOLDER
    _need_folder(wallar, "recipe 'manhattan' (network)")
    taxi_rel = _get(sidecar, "build", "taxi_file")
    if not taxi_rel:
        msg = "recipe 'manhattan': [build] taxi_file is empty; name the trip file under data_root"
        raise ValueError(msg)
    taxi_file = root / taxi_rel
    _need_folder(taxi_file.parent, "recipe 'manhattan' (taxi trips)")
    if not taxi_file.is_file():
        msg = f"recipe 'manhattan': taxi file {taxi_file} not found; {download_hint(taxi_file)}"
        raise FileNotFoundError(msg)
    req_rel = _get(sidecar, "requests", "file")
    if not req_rel:
        msg = "recipe 'manhattan': [requests] file is empty; name the request table to build"
        raise ValueError(msg)
    requests_file = _resolve(scenario_dir, req_rel)

    expected = f"{net_name(day, hour)}.net.xml"
    if sumocfg is not None:
        net_file = sumocfg_net_file(sumocfg)
        if net_file.name != expected:
            msg = (
                f"{sumocfg}: <net-file> is {net_file.name} but [build] day={day!r} hour={hour} "
                f"build {expected}; make them agree"
            )
            raise ValueError(msg)
    else:
        net_file = requests_file.parent / expected

    t0 = time.perf_counter()
    say(progress, f"[build] network {net_file}")
    built = build_manhattan_net(wallar, net_file.parent, day, hour, force=force, progress=progress)
    say(progress, f"[build] network ready ({time.perf_counter() - t0:.1f} s)")

    start = pd.Timestamp(_get(sidecar, "build", "window_start"))
    if pd.isna(start):
        msg = "recipe 'manhattan': [build] window_start is empty or not a time stamp"
        raise ValueError(msg)
    # the import window is a build setting of its own: a run that overrides
    # scenario.horizon_s must not rebuild (overwrite) the request table other runs share
    horizon = float(_get(sidecar, "build", "window_s") or _get(sidecar, "scenario", "horizon_s"))
    snap = float(_get(sidecar, "requests", "snap_max_m"))
    polygon = wallar / "nyc_poly.kml"
    params = {
        "import_version": IMPORT_VERSION,
        "window_start": str(start),
        "horizon_s": horizon,
        "snap_max_m": snap,
    }
    key = import_inputs_hash(taxi_file, built, polygon, params)
    counts_file = requests_file.with_suffix(".counts.json")
    stamp = current_stamp(counts_file, key, requests_file, force=force)
    if stamp:
        say(
            progress,
            f"[build] requests {requests_file} are up to date ({stamp.get('written')} requests)",
        )
        return
    t1 = time.perf_counter()
    say(progress, f"[build] requests {requests_file} from {taxi_file.name}")
    import_trips(
        taxi_file,
        built,
        requests_file,
        window=ImportWindow.of_length(start, horizon),
        options=TaxiImportOptions(
            polygon=polygon,
            snap_max_m=snap,
            allow_empty=bool(_get(sidecar, "build", "allow_empty_window")),
        ),
        progress=progress,
        extra_counts={"inputs_hash": key},
    )
    say(progress, f"[build] requests ready ({time.perf_counter() - t1:.1f} s)")


def _ensure_small_city(
    sidecar: dict[str, Any],
    scenario_dir: Path,
    sumocfg: Path | None,
    *,
    force: bool,
    progress: bool,
) -> None:
    req_rel = _get(sidecar, "requests", "file")
    if not req_rel:
        msg = "recipe 'small_city': [requests] file is empty; name the request table to build"
        raise ValueError(msg)
    requests_file = _resolve(scenario_dir, req_rel)
    net_file = (
        sumocfg_net_file(sumocfg)
        if sumocfg is not None
        else (requests_file.parent / "small-city.net.xml")
    )
    t0 = time.perf_counter()
    say(progress, f"[build] small city {net_file.name} + {requests_file.name}")
    build_small_city(
        net_file,
        requests_file,
        seed=CITY_SEED,
        n_requests=int(_get(sidecar, "build", "n_requests")),
        horizon_s=DEMAND_SPAN_S,
        force=force,
        progress=progress,
    )
    say(progress, f"[build] small city ready ({time.perf_counter() - t0:.1f} s)")


def _requests_file(sidecar: dict[str, Any], scenario_dir: Path, recipe: str) -> Path:
    req_rel = _get(sidecar, "requests", "file")
    if not req_rel:
        msg = f"recipe {recipe!r}: [requests] file is empty; name the request table to build"
        raise ValueError(msg)
    return _resolve(scenario_dir, req_rel)


def _ensure_shenzhen(
    sidecar: dict[str, Any],
    scenario_dir: Path,
    sumocfg: Path | None,
    *,
    force: bool,
    progress: bool,
) -> None:
    root = _data_root(sidecar, scenario_dir)
    rel = _get(sidecar, "build", "graphml_file") or SHENZHEN_GRAPHML
    graphml = root / rel
    _need_folder(graphml.parent, "recipe 'shenzhen' (OSMnx GraphML)")
    if not graphml.is_file():
        msg = f"recipe 'shenzhen': GraphML file {graphml} not found; {download_hint(graphml)}"
        raise FileNotFoundError(msg)
    requests_file = _requests_file(sidecar, scenario_dir, "shenzhen")
    net_file = (
        sumocfg_net_file(sumocfg)
        if sumocfg is not None
        else requests_file.parent / "shenzhen.net.xml"
    )
    t0 = time.perf_counter()
    say(progress, f"[build] shenzhen {net_file.name} + {requests_file.name}")
    build_shenzhen(
        graphml,
        net_file,
        requests_file,
        seed=int(_get(sidecar, "build", "seed")),
        n_requests=int(_get(sidecar, "build", "n_requests")),
        horizon_s=DEMAND_SPAN_S,
        force=force,
        progress=progress,
    )
    say(progress, f"[build] shenzhen ready ({time.perf_counter() - t0:.1f} s)")


def _ensure_sumo_scenario(
    sidecar: dict[str, Any],
    scenario_dir: Path,
    sumocfg: Path | None,
    *,
    force: bool,
    progress: bool,
) -> None:
    folder = _get(sidecar, "build", "data_folder")
    if not folder:
        msg = "recipe 'sumo_scenario': [build] data_folder is empty; name the folder under data_root"
        raise ValueError(msg)
    if sumocfg is None:
        msg = "recipe 'sumo_scenario' needs the scenario's .sumocfg (it names the files to link)"
        raise ValueError(msg)
    source = _data_root(sidecar, scenario_dir) / folder
    _need_folder(source, f"recipe 'sumo_scenario' ({folder})")
    fleet_file = None
    if _get(sidecar, "fleet", "placement") == "file":
        rel = _get(sidecar, "fleet", "placement_file")
        if not rel:
            msg = "recipe 'sumo_scenario': [fleet] placement = 'file' needs placement_file"
            raise ValueError(msg)
        fleet_file = _resolve(scenario_dir, rel)
    t0 = time.perf_counter()
    say(progress, f"[build] SUMO scenario {folder} for {sumocfg.name}")
    demand = UniformDemand(
        seed=int(_get(sidecar, "build", "seed")),
        n_requests=int(_get(sidecar, "build", "n_requests")),
        # the demand window is a build setting: a run overriding horizon_s must not rebuild it
        horizon_s=float(
            _get(sidecar, "build", "window_s") or _get(sidecar, "scenario", "horizon_s")
        ),
        vclass=str(_get(sidecar, "network", "vclass")),
        fleet_file=fleet_file,
        fleet_size=int(_get(sidecar, "fleet", "size")),
        turn_aware=bool(_get(sidecar, "network", "turn_aware")),
    )
    build_sumo_scenario(
        source,
        sumocfg,
        _requests_file(sidecar, scenario_dir, "sumo_scenario"),
        demand=demand,
        force=force,
        progress=progress,
    )
    say(progress, f"[build] SUMO scenario ready ({time.perf_counter() - t0:.1f} s)")


def ensure_built(
    sidecar: dict,
    scenario_dir: Path,
    *,
    progress: bool = True,
    sumocfg: Path | None = None,
    force: bool = False,
) -> None:
    """Build (once, cached) the net and request table a scenario's sidecar names.

    Parameters
    ----------
    sidecar
        The parsed ``.toml`` (raw or validated; a missing key takes its default in
        :data:`~sumo_ridepool.config.SCHEMA`, as in a run).
    scenario_dir
        Folder of the sidecar: relative paths are resolved against it.
    progress
        Print what is built and how long it took.
    sumocfg
        The scenario's ``.sumocfg`` (its ``<net-file>`` is the net to build). Default:
        ``scenario_dir/<[scenario] name>.sumocfg`` if it exists, else the recipe's standard
        name in the request table's folder.
    force
        Rebuild even if the cached files are up to date.

    Raises
    ------
    FileNotFoundError
        If the shared data (folder named in the message) is missing.
    ValueError
        For an unknown recipe or inconsistent settings.
    RuntimeError
        If a SUMO tool fails.
    """
    scenario_dir = Path(scenario_dir).resolve()
    recipe = _get(sidecar, "build", "recipe")
    if not recipe:
        return
    if recipe not in RECIPES:
        msg = (
            f"{scenario_dir}: unknown [build] recipe {recipe!r} (cities know {', '.join(RECIPES)})"
        )
        raise ValueError(msg)
    if sumocfg is None:
        sumocfg = _find_sumocfg(sidecar, scenario_dir)
    if recipe == "manhattan_weekday":  # synthetic weekday hour fitted to real trips (.weekday)
        from .weekday import ensure_weekday

        ensure_weekday(sidecar, scenario_dir, sumocfg, force=force, progress=progress)
        return
    ensure = {
        "manhattan": _ensure_manhattan,
        "small_city": _ensure_small_city,
        "shenzhen": _ensure_shenzhen,
        "sumo_scenario": _ensure_sumo_scenario,
    }[recipe]
    ensure(sidecar, scenario_dir, sumocfg, force=force, progress=progress)

