"""Scenario files: an ordinary SUMO ``.sumocfg`` plus one sidecar ``.toml`` next to it.

This module only reads files: the ``.sumocfg``, the sidecar and the ``--set`` overrides. What
the settings are, their defaults, help texts and checks is :mod:`sumo_ridepool.settings`;
:func:`load_scenario` validates them there once (:meth:`Settings.from_mapping`), before
anything is built or written, and keeps the typed object as ``Scenario.st``. Unknown keys,
wrong types and impossible values raise :class:`ConfigError` naming the key and the file
(or the ``--set`` value). ``--set section.key=value`` overrides any key (the value is parsed
as TOML, so ``--set fleet.size=20`` is an integer and ``--set dispatcher.name=rtv`` a
string); the short names of :data:`~sumo_ridepool.settings.ALIASES` work too
(``--set technique=rewards``).
"""

from __future__ import annotations

import math
import os
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from .errors import ConfigError
from .preset import apply_preset, load_preset, split_preset
from .settings import ALIASES, SECTIONS, Settings, section_defaults

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


#: sections whose tables hold only the keys given (the typed object has every default)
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
        The validated settings as plain tables (the closed sections with every default;
        ``dispatcher``, ``anticipation``, ``rates`` with the keys given): what
        ``summary.json`` records.
    net_file
        The network named by the ``.sumocfg``.
    additional_files, route_files
        Background traffic / additionals named by the ``.sumocfg`` (may be empty).
    overridden
        ``section.key`` of every setting given with ``--set`` (not from the sidecar).
    typed
        The typed settings (``st``), built by :func:`load_scenario`.
    drt
        With ``requests.from_routes``: the taxi persons and taxis read from the route files
        (:class:`~sumo_ridepool.drt.DrtDemand`), else ``None``.
    preset
        The name of the preset applied over the sidecar (:mod:`sumo_ridepool.preset`), or "".
    caller_builds
        ``section.key`` of the files the caller (not a scenario file) named for the recipe to
        build: a sweep's own request table (:func:`sumo_ridepool.batch.sweep.prepare_builds`).
        Other derived files are never built through a symbolic link out of the scenario folder.
    """

    sumocfg: Path
    sidecar: Path
    settings: dict[str, dict[str, Any]]
    net_file: Path
    additional_files: list[Path]
    route_files: list[Path]
    overridden: frozenset[str] = frozenset()
    typed: Settings | None = field(default=None, repr=False)
    drt: Any = field(default=None, repr=False)  # the route files' taxi persons and taxis
    preset: str = ""
    caller_builds: frozenset[str] = frozenset()

    @property
    def st(self) -> Settings:
        """The typed, validated settings (:class:`~sumo_ridepool.settings.Settings`)."""
        if self.typed is None:
            self.typed = Settings.from_mapping(self.settings, str(self.sidecar))
        return self.typed

    @property
    def name(self) -> str:
        """Scenario name."""
        return self.st.scenario.name or self.sumocfg.stem

    def path(self, value: str) -> Path:
        """Resolve a path setting relative to the sidecar's folder."""
        p = Path(os.path.expandvars(value)).expanduser()
        return p if p.is_absolute() else (self.sidecar.parent / p).resolve()


def parse_override(text: str) -> tuple[str, str, Any]:
    """Parse ``section.key=value`` or ``alias=value`` (value as TOML, bare words as strings)."""
    name = text.split("=", 1)[0].strip()
    if "=" not in text or ("." not in name and name not in ALIASES):
        msg = (f"--set {text!r}: expected section.key=value, e.g. fleet.size=20, or one of "
               f"{', '.join(sorted(ALIASES))}=value")
        raise ConfigError(msg)
    dotted, raw = text.split("=", 1)
    section, key = ALIASES.get(dotted.strip(), dotted.strip()).split(".", 1)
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


def validate(
    data: dict[str, Any], source: str, sources: dict[str, str] | None = None
) -> dict[str, dict[str, Any]]:
    """Validate ``data`` (:meth:`Settings.from_mapping`) and return it as plain tables.

    Raises
    ------
    ConfigError
        Naming the section, key and ``source`` file (or ``--set`` value).
    """
    Settings.from_mapping(data, source, sources)
    return tables(data)


def tables(data: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The (validated) settings as ``Scenario.settings`` keeps them: closed sections with
    every default filled in, ``dispatcher``/``anticipation``/``rates`` with the keys given."""
    out: dict[str, dict[str, Any]] = {}
    for section, cls in SECTIONS.items():
        given = dict(data.get(section, {}))
        if section == "dispatcher":
            out[section] = {"name": "greedy", **given}
        elif section == "anticipation":
            out[section] = {"technique": "none", **given}
        elif section == "rates":
            out[section] = given
        else:
            filled = {k: list(v) if isinstance(v, tuple) else v
                      for k, v in section_defaults(cls).items()}
            out[section] = {**filled, **given}
    return out


def schema_table() -> dict[str, dict[str, tuple]]:
    """``section -> key -> (types, default, check, help)`` of the settings sections."""
    import typing

    out: dict[str, dict[str, tuple]] = {}
    for section, cls in SECTIONS.items():
        hints = typing.get_type_hints(cls)
        rows = {}
        for f in fields(cls):
            if "help" not in f.metadata or (section == "dispatcher" and f.name != "name"):
                continue
            tp = hints[f.name]
            types = (int, float) if tp is float else tp
            rows[f.name] = (types, section_defaults(cls)[f.name], f.metadata.get("check"),
                            f.metadata["help"])
        out[section] = rows if section not in ("anticipation", "rates") else (
            {"technique": rows["technique"]} if section == "anticipation" else {})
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


def load_scenario(sumocfg: str | Path, overrides: list[str] | None = None, *,
                  preset: str = "") -> Scenario:
    """Load and validate a scenario (files are checked, not built).

    Parameters
    ----------
    sumocfg
        Path of the ``.sumocfg``.
    overrides
        ``section.key=value`` strings applied over the sidecar (and over the preset); one of
        them may be ``preset=NAME`` (:func:`~sumo_ridepool.preset.split_preset`).
    preset
        A shipped preset (:mod:`sumo_ridepool.preset`) applied over the sidecar, under the
        overrides: sidecar < preset < overrides.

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
    given, rest = split_preset(list(overrides or []))
    if preset and given and preset != given:
        msg = f"more than one preset given ({preset}, {given}): choose one"
        raise ConfigError(msg)
    preset = preset or given
    preset_obj = load_preset(preset) if preset else None  # a bad name fails before any file
    if sidecar.is_file():
        data = _read_sidecar(sidecar)
    else:
        from .drt import has_taxi_persons

        _, _, routes0, _ = read_sumocfg(sumocfg)
        if not has_taxi_persons(routes0):
            msg = (f"{sumocfg}: its ridepooling settings file {sidecar.name} is missing next to "
                   "it (and its route files hold no person with a taxi ride, which would make "
                   "it a plain SUMO DRT scenario, docs/drt.md)")
            raise ConfigError(msg)
        data = {}
    labels: dict[str, str] = {}
    if preset_obj is not None:
        apply_preset(data, preset_obj, labels)
    sources: dict[str, str] = {}
    for item in rest:
        section, key, value = parse_override(item)
        sec = data.setdefault(section, {})
        if not isinstance(sec, dict):
            msg = f"--set {item!r}: [{section}] is not a table in {sidecar}"
            raise ConfigError(msg)
        sec[key] = value
        sources[f"{section}.{key}"] = f"--set {item}"
    net, adds, routes, step = read_sumocfg(sumocfg)
    drt = None
    if _wants_drt(data, routes) and all(p.is_file() for p in routes):
        # (route files a recipe still has to build: read in compose.prepare after the build)
        from .drt import DrtError, apply_drt_defaults, read_drt

        try:
            drt = read_drt(routes, [p for p in adds if p.is_file()])
            apply_drt_defaults(data, drt, source=str(sidecar))
        except DrtError as exc:
            raise ConfigError(str(exc)) from exc
    typed = Settings.from_mapping(data, str(sidecar), {**labels, **sources})
    if step != 1.0:
        msg = f"{sumocfg}: step-length must be 1 s (got {step}); SPEC §8 measured 2 s as too coarse"
        raise ConfigError(msg)
    return Scenario(sumocfg, sidecar, tables(data), net, adds, routes, frozenset(sources),
                    typed=typed, drt=drt, preset=preset)


def _read_sidecar(sidecar: Path) -> dict[str, Any]:
    """The sidecar's TOML (errors name the file and, for bad bytes, the line)."""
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
        data: dict[str, Any] = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = f"{sidecar}: invalid TOML ({exc})"
        raise ConfigError(msg) from exc
    except RecursionError as exc:
        msg = f"{sidecar}: TOML nested too deeply to be settings"
        raise ConfigError(msg) from exc
    return data


def _wants_drt(data: dict[str, Any], routes: list[Path]) -> bool:
    """Requests from the route files: ``requests.from_routes`` given true, or not given with no
    ``requests.file`` and route files holding a person with a taxi ride."""
    req = data.get("requests", {})
    if not isinstance(req, dict):
        return False
    given = req.get("from_routes")
    if given is not None:
        return given is True
    if req.get("file"):
        return False
    from .drt import has_taxi_persons

    return has_taxi_persons([p for p in routes if p.is_file()])


def check_files(scn: Scenario) -> None:
    """Raise :class:`ConfigError` if a file the scenario needs does not exist."""
    if not scn.net_file.is_file():
        msg = f"{scn.sumocfg}: net-file {scn.net_file} does not exist"
        raise ConfigError(msg)
    for p in scn.additional_files + scn.route_files:
        if not p.is_file():
            msg = f"{scn.sumocfg}: file {p} does not exist"
            raise ConfigError(msg)
    req = scn.st.requests.file
    if scn.st.requests.from_routes:
        return
    if not req:
        msg = f"{scn.sidecar}: requests.file is not set"
        raise ConfigError(msg)
    if not scn.path(req).is_file():
        msg = f"{scn.sidecar}: requests.file {scn.path(req)} does not exist"
        raise ConfigError(msg)
    fleet = scn.st.fleet
    if fleet.placement == "file" and (
            not fleet.placement_file or not scn.path(fleet.placement_file).is_file()):
        msg = f"{scn.sidecar}: fleet.placement_file {fleet.placement_file!r} does not exist"
        raise ConfigError(msg)


#: ``section -> key -> (type(s), default, check, help)`` generated from the sections of
#: :mod:`sumo_ridepool.settings` (kept for readers of the old table; the sections are the source).
SCHEMA: dict[str, dict[str, tuple]] = schema_table()
