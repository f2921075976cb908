"""Named presets: shipped, documented bundles of settings (``--preset NAME``).

A preset is a TOML file ``sumo_ridepool/presets/NAME.toml`` shipped with the package: the
sections and keys of a sidecar, plus a ``[preset]`` table whose ``description`` is what
``python -m sumo_ridepool presets`` prints. It is validated by the same typed
:class:`~sumo_ridepool.settings.Settings` as a sidecar (an error names the preset file and
the key), then applied over the scenario's sidecar and under the ``--set`` overrides:
sidecar < preset < ``--set`` (later wins).

``run --preset NAME`` and ``sweep --preset NAME`` (the API's ``preset=``) pass it on as the
override ``preset=NAME``, which :func:`~sumo_ridepool.config.load_scenario` takes out of the
overrides and applies first, wherever it stands among them; a sweep can therefore also
compare presets (``--variant "a:preset=anticipation" --variant "b:preset=paper-ln"``).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["PRESET_KEY", "Preset", "apply_preset", "available", "describe", "load_preset",
           "preset_dir", "split_preset"]

#: The name of the override that selects a preset (``--set preset=NAME``).
PRESET_KEY = "preset"


@dataclass(frozen=True)
class Preset:
    """A loaded, validated preset.

    Attributes
    ----------
    name
        Its name (the file's stem).
    path
        The TOML file it was read from.
    description
        One line from its ``[preset]`` table.
    settings
        ``{section: {key: value}}``, as written in the file (without ``[preset]``).
    """

    name: str
    path: Path
    description: str
    settings: Mapping[str, Mapping[str, Any]]

    def items(self) -> list[tuple[str, Any]]:
        """``("section.key", value)`` of every setting, in file order."""
        return [(f"{s}.{k}", v) for s, sec in self.settings.items() for k, v in sec.items()]


def preset_dir() -> Path:
    """The folder of the shipped presets."""
    return Path(__file__).resolve().parent / "presets"


def available() -> list[str]:
    """Names of the shipped presets, sorted."""
    return sorted(p.stem for p in preset_dir().glob("*.toml"))


def load_preset(name: str, folder: Path | None = None) -> Preset:
    """Read and validate the preset ``name`` (from ``folder``, default :func:`preset_dir`).

    Raises
    ------
    ConfigError
        If there is no such preset, or its file is not valid TOML or holds an unknown key, a
        wrong type or an impossible value (the error names the file and the key).
    """
    from .settings import Settings

    folder = folder or preset_dir()
    names = sorted(p.stem for p in folder.glob("*.toml"))
    if not isinstance(name, str) or name not in names:
        msg = f"unknown preset {name!r}; shipped presets: {', '.join(names) or '(none)'}"
        raise ConfigError(msg)
    path = folder / f"{name}.toml"
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        msg = f"{path}: invalid TOML ({exc})"
        raise ConfigError(msg) from exc
    meta = data.pop("preset", {})
    if not isinstance(meta, dict) or set(meta) - {"description"}:
        msg = f"{path}: [preset] must be a table with only the key description"
        raise ConfigError(msg)
    description = meta.get("description", "")
    if not isinstance(description, str):
        msg = f"{path}: preset.description must be a string, got {description!r}"
        raise ConfigError(msg)
    Settings.from_mapping(data, f"preset {name} ({path})")
    return Preset(name, path, description, data)


def split_preset(overrides: list[str]) -> tuple[str, list[str]]:
    """``(preset name or "", the other overrides)`` of a list of ``--set`` strings.

    Raises
    ------
    ConfigError
        If two different presets are given.
    """
    names: list[str] = []
    rest: list[str] = []
    for item in overrides:
        key, sep, value = item.partition("=")
        if sep and key.strip() == PRESET_KEY:
            names.append(value.strip().strip("\"'"))
        else:
            rest.append(item)
    if len(set(names)) > 1:
        msg = f"more than one preset given ({', '.join(names)}): choose one"
        raise ConfigError(msg)
    return (names[0] if names else ""), rest


def apply_preset(data: dict[str, Any], preset: Preset, sources: dict[str, str]) -> None:
    """Write ``preset``'s settings over the sidecar ``data`` (in place), labelling each in
    ``sources`` so that an error about it names the preset file.

    Raises
    ------
    ConfigError
        If the sidecar holds a section the preset sets as something other than a table.
    """
    for section, values in preset.settings.items():
        sec = data.setdefault(section, {})
        if not isinstance(sec, dict):
            msg = f"preset {preset.name}: [{section}] is not a table in the sidecar"
            raise ConfigError(msg)
        for key, value in values.items():
            sec[key] = value
            sources[f"{section}.{key}"] = f"preset {preset.name} ({preset.path})"


def describe() -> str:
    """The text of ``python -m sumo_ridepool presets``: every preset with its settings."""
    lines: list[str] = []
    for name in available():
        p = load_preset(name)
        lines.append(f"{name}: {p.description}")
        lines.extend(f"    {k} = {json.dumps(v)}" for k, v in p.items())
    return "\n".join(lines)
