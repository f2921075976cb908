"""Scenario settings: an ordinary SUMO ``.sumocfg`` plus one sidecar ``.toml`` next to it.

The sidecar holds every ridepooling setting (see ``docs/scenario.md`` for the full table).
Unknown keys, wrong types and impossible values raise :class:`ConfigError` naming the key
and the file. ``--set section.key=value`` overrides any key (the value is parsed as TOML, so
``--set fleet.size=20`` is an integer and ``--set dispatcher.name=rtv`` a string).
"""

from __future__ import annotations

import copy
import math
import os
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


class ConfigError(ValueError):
    """A setting is missing, unknown, of the wrong type or impossible."""


def _pos(x: float) -> bool:
    return x > 0


def _nonneg(x: float) -> bool:
    return x >= 0


def plain_name(name: str) -> bool:
    """Whether ``name`` is a name, never a path: no folder separator, not ``.``/``..``, no
    control character, at most 100 characters (it names ``runs/<name>-<time>``)."""
    return (0 < len(name) <= 100 and name.strip(".") != "" and "/" not in name
            and "\\" not in name and all(ord(c) >= 32 for c in name))


def _sumo_args(args: list[Any]) -> bool:
    """``sumo.extra_args``: options that write no file (raises ValueError naming the option)."""
    from .sumo_options import check_args

    check_args(args, source="sumo.extra_args")
    return True


# section -> key -> (type(s), default, check or None, description)
SCHEMA: dict[str, dict[str, tuple]] = {
    "scenario": {
        "name": (str, "", lambda s: s == "" or plain_name(s), "name used for the run directory (a name: no '/', no '..')"),
        "seed": (int, 1, _nonneg, "seed of every random choice"),
        "horizon_s": ((int, float), 3600, _pos, "requests with 0 <= time_s < horizon_s"),
        "drain_s": ((int, float), 3600, _nonneg, "max seconds simulated after the horizon (the run stops once every request is finished)"),
        "mover": (str, "sumo", lambda s: s in ("sumo", "python"), "sumo | python"),
    },
    "build": {
        "recipe": (str, "", None, "how derived files are built: builtin | manhattan | small_city | shenzhen | sumo_scenario"),
        "data_root": (str, "", None, "shared data folder ('' = $SUMO_RIDEPOOL_DATA or ../shared/data)"),
        "day": (str, "week", lambda s: s in ("week", "sat", "sun"), "day type of travel times"),
        "hour": (int, 13, lambda h: 0 <= h <= 23, "hour of travel times"),
        "taxi_file": (str, "", None, "taxi trip file under data_root"),
        "window_start": (str, "", None, "start of the request window (local time)"),
        "window_s": ((int, float), 0, _nonneg, "length of the imported request window (0 = scenario.horizon_s)"),
        "allow_empty_window": (bool, False, None, "build an empty request table when no trip falls in the window (default: refuse with an error)"),
        "grid": (int, 12, lambda n: n >= 2, "builtin: grid size (nodes per side)"),
        "grid_length_m": ((int, float), 200, _pos, "builtin: grid edge length"),
        "n_requests": (int, 600, _pos, "builtin/small_city/shenzhen/sumo_scenario/manhattan_weekday: number of generated requests"),
        "hotspot_share": ((int, float), 0.5, lambda x: 0 <= x <= 1, "builtin: share from hot spot"),
        "seed": (int, 1, _nonneg, "builtin/small_city/shenzhen/sumo_scenario: seed of the generated demand"),
        "graphml_file": (str, "", None, "shenzhen: OSMnx GraphML under data_root ('' = shenzhen-futian-osmnx/G.graphml)"),
        "data_folder": (str, "", None, "sumo_scenario: folder under data_root holding the SUMO scenario's files"),
    },
    "network": {
        "vclass": (str, "passenger", None, "vehicle class an edge must allow"),
        "time_factor": ((int, float), 1.0, _pos, "multiplies edge free-flow times"),
        "edge_penalty_s": ((int, float), 0.0, _nonneg, "seconds added to each edge time"),
        "update_every_epochs": (int, 0, _nonneg, "traffic-aware times: every N epochs re-weight edges with the mover's measured times and recompute the matrix (0 = static)"),
        "traffic_memory": ((int, float), 1.0, _pos, "traffic-aware times: each new estimate of an edge's time is (seconds spent on it in the interval + M x previous estimate) / (traversals + M), M pseudo-traversals of memory (small = the last interval's mean, larger = smoother but slower to follow a change)"),
        "turn_aware": (bool, False, None, "plan on SUMO's connections: split junctions where SUMO does not connect two edges for vclass (turn bans, missing U-turns), so the matrix is the exact turn-aware time SUMO's router finds; false = every movement at a junction is assumed allowed and the SUMO adapter routes around missing ones with SUMO's router"),
    },
    "fleet": {
        "size": (int, 50, _pos, "number of vehicles"),
        "capacity": (int, 3, _pos, "seats per vehicle"),
        "placement": (str, "random", lambda s: s in ("random", "file"), "random | file"),
        "placement_file": (str, "", None, "CSV with columns vehicle, edge"),
    },
    "requests": {
        "file": (str, "", None, "request table (CSV/Parquet); see sumo_ridepool.requests"),
        "snap_max_m": ((int, float), 200, _pos, "max distance to snap coordinates"),
    },
    "constraints": {
        "delta_s": ((int, float), 60, _pos, "epoch length δ"),
        "omega_w_s": ((int, float), 300, _pos, "maximum waiting time Ω_w"),
        "omega_d_s": ((int, float), 600, _pos, "maximum total delay Ω_d"),
        "pickup_slack_s": ((int, float), 0, _nonneg, "margin kept on every time window"),
        "dwell_s": ((int, float), 0, _nonneg, "stop duration at pickups/drop-offs"),
    },
    "costs": {
        "p_w": ((int, float), 4.64, _nonneg, "$/h of waiting"),
        "p_v": ((int, float), 2.32, _nonneg, "$/h of detour"),
        "p_o": ((int, float), 3.48, _nonneg, "$/h of vehicle operation"),
        "p_ko": ((int, float), 3.09, _nonneg, "$ per rejection (a-posteriori costs; also the ILP's penalty unless ilp_p_ko is set)"),
        "ilp_p_ko": ((int, float), 0, _nonneg, "$ per unassigned request in the assignment ILP only, e.g. a serve-first penalty (0 = p_ko, the paper); artificial requests get Γ·ilp_p_ko"),
    },
    "dispatcher": {"name": (str, "greedy", None, "greedy | rtv")},  # + free parameters
    "anticipation": {"technique": (str, "none", None, "none | rewards | artificial | both")},
    "rates": {},
    "sumo": {
        "gui": (bool, False, None, "run in sumo-gui through traci"),
        "mesosim": (bool, False, None, "SUMO's mesoscopic model (--mesosim): queues per edge segment, faster than the microscopic default"),
        "extra_args": (list, [], lambda a: _sumo_args(a), "extra SUMO command-line options; only options that write no file (sumo_ridepool.sumo_options.ALLOWED)"),
        "draw_requests": (bool, False, None, "draw waiting requests as POIs"),
    },
}

# sections whose keys are validated by the component that reads them
OPEN_SECTIONS = ("dispatcher", "anticipation", "rates")


@dataclass
class Scenario:
    """A loaded scenario.

    Attributes
    ----------
    sumocfg
        The SUMO configuration file.
    sidecar
        The ``.toml`` settings file.
    settings
        Validated settings (every section of :data:`SCHEMA`, defaults filled in).
    net_file
        The network named by the ``.sumocfg``.
    additional_files, route_files
        Background traffic / additionals named by the ``.sumocfg`` (may be empty).
    overridden
        ``section.key`` of every setting given with ``--set`` (not from the sidecar).
    """

    sumocfg: Path
    sidecar: Path
    settings: dict[str, dict[str, Any]]
    net_file: Path
    additional_files: list[Path]
    route_files: list[Path]
    overridden: frozenset[str] = frozenset()

    @property
    def name(self) -> str:
        """Scenario name."""
        return self.settings["scenario"]["name"] or self.sumocfg.stem

    def path(self, value: str) -> Path:
        """Resolve a path setting relative to the sidecar's folder."""
        p = Path(os.path.expandvars(value)).expanduser()
        return p if p.is_absolute() else (self.sidecar.parent / p).resolve()


def parse_override(text: str) -> tuple[str, str, Any]:
    """Parse ``section.key=value`` (value as TOML, bare words as strings)."""
    if "=" not in text or "." not in text.split("=", 1)[0]:
        msg = f"--set {text!r}: expected section.key=value, e.g. fleet.size=20"
        raise ConfigError(msg)
    dotted, raw = text.split("=", 1)
    section, key = dotted.strip().split(".", 1)
    if len(raw) > MAX_SIDECAR_BYTES:
        msg = f"--set {dotted}=...: the value is {len(raw)} characters long (a setting, not data)"
        raise ConfigError(msg)
    try:
        parsed = tomllib.loads(f"v = {raw}")
    except tomllib.TOMLDecodeError:
        parsed = {"v": raw}
    except RecursionError as exc:
        msg = f"--set {dotted}=...: the value is nested too deeply"
        raise ConfigError(msg) from exc
    value = parsed["v"]
    if set(parsed) != {"v"} or (isinstance(value, str) and value is raw
                                and any(ord(c) < 32 and c != "\t" for c in raw)):
        msg = (f"--set {text!r}: the value is not one TOML value (a line break or a second "
               "key after it); give one value per --set")
        raise ConfigError(msg)
    return section, key.strip(), value


#: Largest sidecar (and ``--set`` value) accepted: settings, not data.
MAX_SIDECAR_BYTES = 1_000_000
#: Upper bound of every time setting (s): about 115 days; beyond is a typo, not a scenario.
MAX_TIME_S = 1.0e7
#: Upper bounds of integer settings (beyond them a run cannot fit in memory or SUMO's int).
INT_BOUNDS = {"seed": 2**31 - 1, "size": 100_000, "capacity": 1_000, "n_requests": 10_000_000,
              "grid": 1_000}


def validate(
    data: dict[str, Any], source: str, sources: dict[str, str] | None = None
) -> dict[str, dict[str, Any]]:
    """Check ``data`` against :data:`SCHEMA` and fill in defaults.

    Parameters
    ----------
    data
        ``{section: {key: value}}``.
    source
        Where the settings come from (the sidecar file), named in every error.
    sources
        ``{"section.key": label}`` for settings from elsewhere (``--set``): their errors
        name that label instead of ``source``.

    Raises
    ------
    ConfigError
        Naming the section, key and ``source`` file (or ``--set`` value).
    """
    sources = sources or {}

    def src(section: str, key: str | None = None) -> str:
        if key is not None and f"{section}.{key}" in sources:
            return sources[f"{section}.{key}"]
        hits = [v for k, v in sources.items() if k.startswith(f"{section}.")]
        return hits[0] if key is None and hits and section not in SCHEMA else source

    out: dict[str, dict[str, Any]] = {}
    for section in data:
        if section not in SCHEMA:
            msg = f"{src(section)}: unknown section [{section}]; known: {', '.join(SCHEMA)}"
            raise ConfigError(msg)
        if not isinstance(data[section], dict):
            msg = f"{source}: [{section}] must be a table"
            raise ConfigError(msg)
    for section, keys in SCHEMA.items():
        given = dict(data.get(section, {}))
        sec: dict[str, Any] = {}
        for key, (types, default, check, _doc) in keys.items():
            value = given.pop(key, copy.deepcopy(default))
            if isinstance(value, bool) and bool not in (types if isinstance(types, tuple) else (types,)):
                ok = False
            else:
                ok = isinstance(value, types)
            where = src(section, key)
            if not ok:
                tname = " or ".join(t.__name__ for t in (types if isinstance(types, tuple) else (types,)))
                msg = f"{where}: {section}.{key} must be {tname}, got {value!r}"
                raise ConfigError(msg)
            if isinstance(value, float) and not math.isfinite(value):
                msg = f"{where}: {section}.{key} must be a finite number, got {value!r}"
                raise ConfigError(msg)
            try:
                allowed = check is None or check(value)
            except ValueError as exc:  # a check that says why (sumo.extra_args)
                msg = f"{where}: {exc}"
                raise ConfigError(msg) from exc
            if not allowed:
                msg = f"{where}: {section}.{key} = {value!r} is not allowed ({_doc})"
                raise ConfigError(msg)
            if key.endswith("_s") and isinstance(value, (int, float)) and value > MAX_TIME_S:
                msg = f"{where}: {section}.{key} = {value!r} is more than {MAX_TIME_S:g} s"
                raise ConfigError(msg)
            bound = INT_BOUNDS.get(key)
            if bound is not None and isinstance(value, int) and value > bound:
                msg = f"{where}: {section}.{key} = {value!r} is more than {bound}"
                raise ConfigError(msg)
            sec[key] = value
        if given and section not in OPEN_SECTIONS:
            where = src(section, sorted(given)[0])
            msg = (f"{where}: unknown key(s) {', '.join(f'{section}.{k}' for k in sorted(given))}; "
                   f"known: {', '.join(keys)}")
            raise ConfigError(msg)
        sec.update(given)
        out[section] = sec
    _check_times(out, src)
    return out


def _check_times(out: dict[str, dict[str, Any]], src: Any) -> None:
    """Times validated against each other (δ against the horizon, windows against δ, ...).

    An error names where either of the two settings was given (a ``--set`` value first).
    """
    c, sc = out["constraints"], out["scenario"]

    def fail(key: str, other: str, text: str) -> None:
        where = src(*key.split("."))
        alt = src(*other.split("."))
        if alt.startswith("--set") and not where.startswith("--set"):
            where = alt
        msg = f"{where}: {key} {text}"
        raise ConfigError(msg)

    if c["omega_d_s"] < c["omega_w_s"]:
        fail("constraints.omega_d_s", "constraints.omega_w_s",
             f"({c['omega_d_s']}) must be >= omega_w_s ({c['omega_w_s']})")
    if sc["horizon_s"] < 1:
        fail("scenario.horizon_s", "scenario.horizon_s",
             f"= {sc['horizon_s']!r} must be at least 1 s")
    if c["delta_s"] < 1:
        fail("constraints.delta_s", "constraints.delta_s",
             f"= {c['delta_s']!r} must be at least SUMO's step length (1 s)")
    if c["delta_s"] > sc["horizon_s"]:
        fail("constraints.delta_s", "scenario.horizon_s",
             f"= {c['delta_s']!r} is longer than scenario.horizon_s ({sc['horizon_s']}): "
             "no epoch would dispatch the requests")
    if c["pickup_slack_s"] >= c["omega_w_s"]:
        fail("constraints.pickup_slack_s", "constraints.omega_w_s",
             f"= {c['pickup_slack_s']!r} must be less than omega_w_s ({c['omega_w_s']}): "
             "no pickup would be feasible")
    if c["dwell_s"] > c["omega_d_s"]:
        fail("constraints.dwell_s", "constraints.omega_d_s",
             f"= {c['dwell_s']!r} must not exceed omega_d_s ({c['omega_d_s']})")


def read_sumocfg(path: Path) -> tuple[Path, list[Path], list[Path], float]:
    """Net file, additional files, route files and step length named by a ``.sumocfg``."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        msg = f"{path}: not a readable SUMO configuration ({exc})"
        raise ConfigError(msg) from exc

    def values(tag: str) -> list[Path]:
        out: list[Path] = []
        for el in root.iter(tag):
            for v in el.get("value", "").split(","):
                if v.strip():
                    p = Path(v.strip())
                    out.append(p if p.is_absolute() else (path.parent / p).resolve())
        return out

    nets = values("net-file")
    if not nets:
        msg = f"{path}: no <net-file> in the configuration"
        raise ConfigError(msg)
    step = 1.0
    for el in root.iter("step-length"):
        text = el.get("value", "1")
        try:
            step = float(text)
        except ValueError:
            step = math.nan
        if not math.isfinite(step):
            msg = f"{path}: <step-length value={text!r}> is not a number of seconds"
            raise ConfigError(msg)
    return nets[0], values("additional-files"), values("route-files"), step


def sidecar_for(sumocfg: Path) -> Path:
    """The sidecar of ``X.sumocfg`` is ``X.toml`` in the same folder."""
    return sumocfg.with_suffix(".toml")


def load_scenario(sumocfg: str | Path, overrides: list[str] | None = None) -> Scenario:
    """Load and validate a scenario (files are checked, not built).

    Parameters
    ----------
    sumocfg
        Path of the ``.sumocfg``.
    overrides
        ``section.key=value`` strings applied over the sidecar.

    Raises
    ------
    ConfigError
        For any invalid setting or missing file.
    """
    sumocfg = Path(sumocfg).resolve()
    if not sumocfg.is_file():
        msg = f"scenario not found: {sumocfg}"
        raise ConfigError(msg)
    sidecar = sidecar_for(sumocfg)
    if not sidecar.is_file():
        msg = f"{sumocfg}: its ridepooling settings file {sidecar.name} is missing next to it"
        raise ConfigError(msg)
    if sidecar.stat().st_size > MAX_SIDECAR_BYTES:
        msg = (f"{sidecar}: {sidecar.stat().st_size} bytes; a settings file is at most "
               f"{MAX_SIDECAR_BYTES} bytes")
        raise ConfigError(msg)
    raw = sidecar.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        msg = f"{sidecar}:{line}: not UTF-8 text ({exc.reason} at byte {exc.start})"
        raise ConfigError(msg) from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = f"{sidecar}: invalid TOML ({exc})"
        raise ConfigError(msg) from exc
    except RecursionError as exc:
        msg = f"{sidecar}: TOML nested too deeply to be settings"
        raise ConfigError(msg) from exc
    sources: dict[str, str] = {}
    for item in overrides or []:
        section, key, value = parse_override(item)
        sec = data.setdefault(section, {})
        if not isinstance(sec, dict):
            msg = f"--set {item!r}: [{section}] is not a table in {sidecar}"
            raise ConfigError(msg)
        sec[key] = value
        sources[f"{section}.{key}"] = f"--set {item}"
    settings = validate(data, str(sidecar), sources)
    net, adds, routes, step = read_sumocfg(sumocfg)
    if step != 1.0:
        msg = f"{sumocfg}: step-length must be 1 s (got {step}); SPEC §8 measured 2 s as too coarse"
        raise ConfigError(msg)
    return Scenario(sumocfg, sidecar, settings, net, adds, routes, frozenset(sources))


def check_files(scn: Scenario) -> None:
    """Raise :class:`ConfigError` if a file the scenario needs does not exist."""
    if not scn.net_file.is_file():
        msg = f"{scn.sumocfg}: net-file {scn.net_file} does not exist"
        raise ConfigError(msg)
    for p in scn.additional_files + scn.route_files:
        if not p.is_file():
            msg = f"{scn.sumocfg}: file {p} does not exist"
            raise ConfigError(msg)
    req = scn.settings["requests"]["file"]
    if not req:
        msg = f"{scn.sidecar}: requests.file is not set"
        raise ConfigError(msg)
    if not scn.path(req).is_file():
        msg = f"{scn.sidecar}: requests.file {scn.path(req)} does not exist"
        raise ConfigError(msg)
    fleet = scn.settings["fleet"]
    if fleet["placement"] == "file":
        if not fleet["placement_file"] or not scn.path(fleet["placement_file"]).is_file():
            msg = f"{scn.sidecar}: fleet.placement_file {fleet['placement_file']!r} does not exist"
            raise ConfigError(msg)


def schema_markdown() -> str:
    """The settings reference (``docs/scenario.md``): :func:`sumo_ridepool.docs.scenario_markdown`."""
    from .docs import scenario_markdown

    return scenario_markdown()
