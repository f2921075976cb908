"""Build what a scenario's sidecar names: ``ensure_built`` (run loader and ``python -m
sumo_ridepool build``).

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
    seeded uniform demand of ``[build] n_requests`` over ``window_s`` (default 1 h) is
    drawn on the edges a car can reach and leave, and, with ``[fleet] placement = "file"``,
    the fleet's start edges (``[build] seed``; :func:`~.sumo_scenario.build_sumo_scenario`).
``""`` (absent)
    Nothing to build.

All recipes are cached (input hashes in ``*.build.json`` / ``*.counts.json``): a second
call only checks. Relative paths in the sidecar are relative to the scenario folder;
``data_root = ""`` means ``$SUMO_RIDEPOOL_DATA`` or ``../shared/data`` relative to the repo.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from ..settings import RECIPES as ALL_RECIPES
from ..settings import Settings
from .common import (
    build_target,
    build_window_s,
    current_stamp,
    data_root_of,
    download_hint,
    need_folder,
    say,
    sumocfg_net_file,
)
from .manhattan import DATA_FOLDER as MANHATTAN_FOLDER
from .manhattan import build_manhattan_net, net_name
from .nyc_taxi import ImportWindow, TaxiImportOptions, import_inputs_hash, import_trips
from .shenzhen import GRAPHML as SHENZHEN_GRAPHML
from .shenzhen import build_shenzhen
from .small_city import CITY_SEED, DEMAND_SPAN_S, build_small_city
from .sumo_scenario import UniformDemand, build_sumo_scenario

#: the recipes of this package (``builtin`` is sumo_ridepool.builtin); the settings know them all
RECIPES = tuple(r for r in ALL_RECIPES if r != "builtin")

#: Demand span (s) of a generated demand (sumo_scenario, manhattan_weekday) without
#: ``build.window_s``: fixed, so that ``scenario.horizon_s`` only ends the request window.
DEFAULT_WINDOW_S = 3600.0

#: Bump when the request import changes so cached tables are rebuilt.
IMPORT_VERSION = 1

def _find_sumocfg(st: Settings, scenario_dir: Path) -> Path | None:
    name = st.scenario.name
    if name and (scenario_dir / f"{name}.sumocfg").is_file():
        return scenario_dir / f"{name}.sumocfg"
    return None


def _ensure_manhattan(
    st: Settings,
    scenario_dir: Path,
    sumocfg: Path | None,
    *,
    force: bool,
    progress: bool,
) -> None:
    day = str(st.build.day)
    hour = int(st.build.hour)
    root = data_root_of(st, scenario_dir)
    wallar = root / MANHATTAN_FOLDER
    need_folder(wallar, "recipe 'manhattan' (network)")
    taxi_rel = st.build.taxi_file
    if not taxi_rel:
        msg = "recipe 'manhattan': [build] taxi_file is empty; name the trip file under data_root"
        raise ValueError(msg)
    taxi_file = root / taxi_rel
    need_folder(taxi_file.parent, "recipe 'manhattan' (taxi trips)")
    if not taxi_file.is_file():
        msg = f"recipe 'manhattan': taxi file {taxi_file} not found; {download_hint(taxi_file)}"
        raise FileNotFoundError(msg)
    req_rel = st.requests.file
    if not req_rel:
        msg = "recipe 'manhattan': [requests] file is empty; name the request table to build"
        raise ValueError(msg)
    requests_file = build_target(scenario_dir, req_rel)

    expected = f"{net_name(day, hour)}.net.xml"
    if sumocfg is not None:
        net_file = sumocfg_net_file(sumocfg, built=True)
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

    start = pd.Timestamp(st.build.window_start)
    if pd.isna(start):
        msg = "recipe 'manhattan': [build] window_start is empty or not a time stamp"
        raise ValueError(msg)
    # the import window is a build setting of its own: a run that overrides
    # scenario.horizon_s must not rebuild (overwrite) the request table other runs share
    horizon = build_window_s(st)
    snap = float(st.requests.snap_max_m)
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
            allow_empty=bool(st.build.allow_empty_window),
        ),
        progress=progress,
        extra_counts={"inputs_hash": key},
    )
    say(progress, f"[build] requests ready ({time.perf_counter() - t1:.1f} s)")


def _ensure_small_city(
    st: Settings,
    scenario_dir: Path,
    sumocfg: Path | None,
    *,
    force: bool,
    progress: bool,
) -> None:
    req_rel = st.requests.file
    if not req_rel:
        msg = "recipe 'small_city': [requests] file is empty; name the request table to build"
        raise ValueError(msg)
    requests_file = build_target(scenario_dir, req_rel)
    net_file = (
        sumocfg_net_file(sumocfg, built=True)
        if sumocfg is not None
        else (requests_file.parent / "small-city.net.xml")
    )
    t0 = time.perf_counter()
    say(progress, f"[build] small city {net_file.name} + {requests_file.name}")
    build_small_city(
        net_file,
        requests_file,
        seed=CITY_SEED,
        n_requests=int(st.build.n_requests),
        horizon_s=DEMAND_SPAN_S,
        force=force,
        progress=progress,
    )
    say(progress, f"[build] small city ready ({time.perf_counter() - t0:.1f} s)")


def _requests_file(st: Settings, scenario_dir: Path, recipe: str) -> Path:
    req_rel = st.requests.file
    if not req_rel:
        msg = f"recipe {recipe!r}: [requests] file is empty; name the request table to build"
        raise ValueError(msg)
    return build_target(scenario_dir, req_rel)


def _ensure_shenzhen(
    st: Settings,
    scenario_dir: Path,
    sumocfg: Path | None,
    *,
    force: bool,
    progress: bool,
) -> None:
    root = data_root_of(st, scenario_dir)
    rel = st.build.graphml_file or SHENZHEN_GRAPHML
    graphml = root / rel
    need_folder(graphml.parent, "recipe 'shenzhen' (OSMnx GraphML)")
    if not graphml.is_file():
        msg = f"recipe 'shenzhen': GraphML file {graphml} not found; {download_hint(graphml)}"
        raise FileNotFoundError(msg)
    requests_file = _requests_file(st, scenario_dir, "shenzhen")
    net_file = (
        sumocfg_net_file(sumocfg, built=True)
        if sumocfg is not None
        else requests_file.parent / "shenzhen.net.xml"
    )
    t0 = time.perf_counter()
    say(progress, f"[build] shenzhen {net_file.name} + {requests_file.name}")
    build_shenzhen(
        graphml,
        net_file,
        requests_file,
        seed=int(st.build.seed),
        n_requests=int(st.build.n_requests),
        horizon_s=DEMAND_SPAN_S,
        peaks=(float(st.build.peak_share), float(st.build.peak_sd_s)),
        speed_factor=float(st.build.speed_factor),
        force=force,
        progress=progress,
    )
    say(progress, f"[build] shenzhen ready ({time.perf_counter() - t0:.1f} s)")


def _ensure_sumo_scenario(
    st: Settings,
    scenario_dir: Path,
    sumocfg: Path | None,
    *,
    force: bool,
    progress: bool,
) -> None:
    folder = st.build.data_folder
    if not folder:
        msg = (
            "recipe 'sumo_scenario': [build] data_folder is empty; name the folder under data_root"
        )
        raise ValueError(msg)
    if sumocfg is None:
        msg = "recipe 'sumo_scenario' needs the scenario's .sumocfg (it names the files to link)"
        raise ValueError(msg)
    source = data_root_of(st, scenario_dir) / folder
    need_folder(source, f"recipe 'sumo_scenario' ({folder})")
    if st.requests.from_routes:  # a DRT scenario: its demand is in its routes
        from .sumo_scenario import link_scenario_files

        link_scenario_files(source, sumocfg)
        return
    fleet_file = None
    if st.fleet.placement == "file":
        rel = st.fleet.placement_file
        if not rel:
            msg = "recipe 'sumo_scenario': [fleet] placement = 'file' needs placement_file"
            raise ValueError(msg)
        fleet_file = build_target(scenario_dir, rel)
    t0 = time.perf_counter()
    say(progress, f"[build] SUMO scenario {folder} for {sumocfg.name}")
    demand = UniformDemand(
        seed=int(st.build.seed),
        n_requests=int(st.build.n_requests),
        # the demand window is a build setting: a run overriding horizon_s must not rebuild it
        horizon_s=build_window_s(st, DEFAULT_WINDOW_S),
        vclass=str(st.network.vclass),
        fleet_file=fleet_file,
        fleet_size=int(st.fleet.size),
        turn_aware=bool(st.network.turn_aware),
    )
    build_sumo_scenario(
        source,
        sumocfg,
        _requests_file(st, scenario_dir, "sumo_scenario"),
        demand=demand,
        force=force,
        progress=progress,
    )
    say(progress, f"[build] SUMO scenario ready ({time.perf_counter() - t0:.1f} s)")


def ensure_built(
    settings: Settings | Mapping[str, Any],
    scenario_dir: Path,
    *,
    progress: bool = True,
    sumocfg: Path | None = None,
    force: bool = False,
) -> None:
    """Build (once, cached) the net and request table a scenario's sidecar names.

    Parameters
    ----------
    settings
        The scenario's typed settings (a plain ``{section: {key: value}}`` table is validated
        first; a missing key takes its default, as in a run).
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
    st = (settings if isinstance(settings, Settings)
          else Settings.from_mapping(settings, str(scenario_dir)))
    recipe = st.build.recipe
    if not recipe:
        return
    if recipe not in RECIPES:
        msg = (
            f"{scenario_dir}: unknown [build] recipe {recipe!r} (cities know {', '.join(RECIPES)})"
        )
        raise ValueError(msg)
    if sumocfg is None:
        sumocfg = _find_sumocfg(st, scenario_dir)
    if recipe == "manhattan_weekday":  # synthetic weekday hour fitted to real trips (.weekday)
        from .weekday import ensure_weekday

        ensure_weekday(st, scenario_dir, sumocfg, force=force, progress=progress)
        return
    ensure = {
        "manhattan": _ensure_manhattan,
        "small_city": _ensure_small_city,
        "shenzhen": _ensure_shenzhen,
        "sumo_scenario": _ensure_sumo_scenario,
    }[recipe]
    ensure(st, scenario_dir, sumocfg, force=force, progress=progress)
