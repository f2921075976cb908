"""Scenario settings: an ordinary SUMO ``.sumocfg`` plus one sidecar ``.toml`` next to it.

The sidecar holds every ridepooling setting (see ``docs/scenario.md`` for the full table).
Unknown keys, wrong types and impossible values raise :class:`ConfigError` naming the key
and the file. ``--set section.key=value`` overrides any key (the value is parsed as TOML, so
``--set fleet.size=20`` is an integer and ``--set dispatcher.name=rtv`` a string).
"""

from __future__ import annotations

import copy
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


# section -> key -> (type(s), default, check or None, description)
SCHEMA: dict[str, dict[str, tuple]] = {
    "scenario": {
        "name": (str, "", None, "name used for the run directory"),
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
        "grid": (int, 12, lambda n: n >= 2, "builtin: grid size (nodes per side)"),
        "grid_length_m": ((int, float), 200, _pos, "builtin: grid edge length"),
        "n_requests": (int, 600, _pos, "builtin/small_city: number of requests"),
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
        "p_ko": ((int, float), 3.09, _nonneg, "$ per rejection"),
    },
    "dispatcher": {"name": (str, "greedy", None, "greedy | rtv")},  # + free parameters
    "anticipation": {"technique": (str, "none", None, "none | rewards | artificial | both")},
    "rates": {},
    "sumo": {
        "gui": (bool, False, None, "run in sumo-gui through traci"),
        "extra_args": (list, [], None, "extra SUMO command-line options"),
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
    """

    sumocfg: Path
    sidecar: Path
    settings: dict[str, dict[str, Any]]
    net_file: Path
    additional_files: list[Path]
    route_files: list[Path]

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
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return section, key.strip(), value


def validate(data: dict[str, Any], source: str) -> dict[str, dict[str, Any]]:
    """Check ``data`` against :data:`SCHEMA` and fill in defaults.

    Raises
    ------
    ConfigError
        Naming the section, key and ``source`` file.
    """
    out: dict[str, dict[str, Any]] = {}
    for section in data:
        if section not in SCHEMA:
            msg = f"{source}: unknown section [{section}]; known: {', '.join(SCHEMA)}"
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
            if not ok:
                tname = " or ".join(t.__name__ for t in (types if isinstance(types, tuple) else (types,)))
                msg = f"{source}: {section}.{key} must be {tname}, got {value!r}"
                raise ConfigError(msg)
            if check is not None and not check(value):
                msg = f"{source}: {section}.{key} = {value!r} is not allowed ({_doc})"
                raise ConfigError(msg)
            sec[key] = value
        if given and section not in OPEN_SECTIONS:
            msg = (f"{source}: unknown key(s) {', '.join(f'{section}.{k}' for k in sorted(given))}; "
                   f"known: {', '.join(keys)}")
            raise ConfigError(msg)
        sec.update(given)
        out[section] = sec
    c = out["constraints"]
    if c["omega_d_s"] < c["omega_w_s"]:
        msg = f"{source}: constraints.omega_d_s ({c['omega_d_s']}) must be >= omega_w_s ({c['omega_w_s']})"
        raise ConfigError(msg)
    return out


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
        step = float(el.get("value", "1"))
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
    try:
        data = tomllib.loads(sidecar.read_text())
    except tomllib.TOMLDecodeError as exc:
        msg = f"{sidecar}: invalid TOML ({exc})"
        raise ConfigError(msg) from exc
    for text in overrides or []:
        section, key, value = parse_override(text)
        data.setdefault(section, {})[key] = value
    settings = validate(data, str(sidecar))
    net, adds, routes, step = read_sumocfg(sumocfg)
    if step != 1.0:
        msg = f"{sumocfg}: step-length must be 1 s (got {step}); SPEC §8 measured 2 s as too coarse"
        raise ConfigError(msg)
    return Scenario(sumocfg, sidecar, settings, net, adds, routes)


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
    """The settings reference (``docs/scenario.md``) generated from :data:`SCHEMA`."""
    lines = ["# Scenario settings (sidecar `.toml`)", "",
             "Generated from `sumo_ridepool.config.SCHEMA` "
             "(`python -c 'from sumo_ridepool.config import schema_markdown as m; print(m())'`).",
             "Sections `[dispatcher]`, `[anticipation]` and `[rates]` take further keys that the "
             "chosen component validates.", ""]
    for section, keys in SCHEMA.items():
        lines += [f"## [{section}]", "", "| key | type | default | meaning |", "|---|---|---|---|"]
        for key, (types, default, _check, doc) in keys.items():
            tn = "/".join(t.__name__ for t in (types if isinstance(types, tuple) else (types,)))
            lines.append(f"| `{key}` | {tn} | `{default!r}` | {doc} |")
        lines.append("")
    return "\n".join(lines)
