"""Sweep grids: axes of ``section.key`` values, short aliases, variants and the day axis.

A sweep is the Cartesian product of its axes. An axis is either

- a settings key with a list of values: ``--grid theta=0,2,4,6`` or
  ``--grid anticipation.theta=0,2,4,6`` (values parsed as TOML, bare words as strings), or
- ``variant``: named bundles of settings, ``--variant "rewards:technique=rewards,theta=6"``,
  for comparisons that are not a product (the paper's baseline vs best rewards vs best
  artificial requests over ten days), or
- ``day``: one request window per value (see :class:`DayTemplate`).

``--seeds N`` adds the axis ``scenario.seed`` = base seed + 0 .. N-1.

Aliases
-------
``theta, gamma, rate, node, technique, m, phi`` → ``anticipation.*``; ``fleet`` →
``fleet.size``; ``capacity`` → ``fleet.capacity``; ``seed`` → ``scenario.seed``;
``dispatcher`` → ``dispatcher.name``; ``mover`` → ``scenario.mover``; ``day`` → the day axis.

The day axis
------------
A day needs its own request table. ``--grid requests.file=a.csv,b.csv`` names existing tables.
``--grid day=2013-01-15,2013-01-16`` builds them with the scenario's recipe (Manhattan): each
value sets ``build.window_start`` from the template ``--day-start`` (default: the value plus the
time of day of the sidecar's ``window_start``, e.g. ``"{day} 13:00:00"``) and ``requests.file``
from ``--day-file`` (default: the sidecar's ``requests.file`` with the date of its
``window_start`` replaced by the value, or ``-{day}`` inserted before the suffixes), so runs of
different days never share (or race for) one request file.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import itertools
import json
import math
import re
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import PurePosixPath
from typing import Any

from ..preset import PRESET_KEY
from ..settings import ALIASES  # the one alias table of run --set and sweep (settings.py)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DAY = "day"
VARIANT = "variant"
SEED_KEY = "scenario.seed"


def resolve_key(name: str) -> str:
    """The settings key of an axis name (``theta`` → ``anticipation.theta``).

    Raises
    ------
    ValueError
        If ``name`` is neither an alias, ``day``/``variant``, nor ``section.key``.
    """
    name = name.strip()
    if name in ALIASES:
        return ALIASES[name]
    if name in (DAY, VARIANT, PRESET_KEY):
        return name
    if "." not in name or not all(name.split(".", 1)):
        msg = (
            f"axis {name!r}: expected section.key (e.g. fleet.size) or an alias "
            f"({', '.join(sorted(ALIASES))}, day, variant)"
        )
        raise ValueError(msg)
    return name


def parse_value(raw: str) -> Any:
    """Parse one grid value as TOML (``2`` int, ``0.5`` float, ``true`` bool, else string).

    Dates and times come back as strings (no setting is a TOML date).
    """
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw
    return _plain(value)


def _plain(value: Any) -> Any:
    if isinstance(value, (_dt.date, _dt.time)):  # datetime is a date
        return value.isoformat(sep=" ") if isinstance(value, _dt.datetime) else value.isoformat()
    return value


def toml_value(value: Any) -> str:
    """Format a value for a ``section.key=value`` override (the inverse of :func:`parse_value`).

    Raises
    ------
    ValueError
        For values TOML cannot hold here (NaN/inf, nested tables).
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            msg = f"grid value {value!r} is not a finite number"
            raise ValueError(msg)
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    msg = f"grid value {value!r} of type {type(value).__name__} cannot be a setting"
    raise ValueError(msg)


def split_values(text: str) -> list[str]:
    """Split ``a,b,c`` on commas outside brackets and quotes."""
    out, depth, quote, cur = [], 0, "", []
    for ch in text:
        if quote:
            cur.append(ch)
            if ch == quote:
                quote = ""
            continue
        if ch in "\"'":
            quote = ch
        elif ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append("".join(cur))
            cur = []
            continue
        cur.append(ch)
    out.append("".join(cur))
    return [v.strip() for v in out if v.strip()]


@dataclass(frozen=True)
class Variant:
    """A named bundle of settings (one value of the ``variant`` axis).

    Attributes
    ----------
    name
        Label used in run names, the table and the figures.
    settings
        ``{section.key: value}``.
    """

    name: str
    settings: tuple[tuple[str, Any], ...]

    @classmethod
    def parse(cls, text: str) -> Variant:
        """Parse ``"name:key=value,key=value"`` (keys may be aliases).

        Raises
        ------
        ValueError
            On a missing name or a malformed ``key=value``.
        """
        if ":" not in text:
            msg = f"--variant {text!r}: expected NAME:key=value,key=value"
            raise ValueError(msg)
        name, body = text.split(":", 1)
        pairs = []
        for item in split_values(body):
            if "=" not in item:
                msg = f"--variant {text!r}: {item!r} is not key=value"
                raise ValueError(msg)
            k, v = item.split("=", 1)
            pairs.append((resolve_key(k), parse_value(v)))
        return cls.make(name, dict(pairs))

    @classmethod
    def make(cls, name: str, settings: Mapping[str, Any]) -> Variant:
        """Build from a mapping (keys may be aliases)."""
        name = str(name).strip()
        if not name:
            msg = "a variant needs a name"
            raise ValueError(msg)
        pairs = tuple((resolve_key(k), _plain(v)) for k, v in settings.items())
        for k, _ in pairs:
            if k in (DAY, VARIANT):
                msg = f"variant {name!r}: {k!r} cannot be set inside a variant"
                raise ValueError(msg)
        return cls(name, pairs)


@dataclass(frozen=True)
class DayTemplate:
    """How a ``day`` value becomes ``build.window_start`` and ``requests.file``.

    Attributes
    ----------
    start
        Template of ``build.window_start`` with ``{day}``.
    file
        Template of ``requests.file`` with ``{day}``.
    """

    start: str
    file: str

    @classmethod
    def default(
        cls, base: Mapping[str, Mapping[str, Any]], start: str = "", file: str = ""
    ) -> DayTemplate:
        """Templates from the scenario's settings where not given (see the module docstring)."""
        window = str(base.get("build", {}).get("window_start", "") or "")
        req = str(base.get("requests", {}).get("file", "") or "")
        if not start:
            tod = (
                window.split(" ", 1)[1]
                if " " in window
                else (window.split("T", 1)[1] if "T" in window else "00:00:00")
            )
            start = "{day} " + tod
        if not file:
            if not req:
                msg = "a day axis needs requests.file in the scenario (or --day-file)"
                raise ValueError(msg)
            date = window.split(" ", 1)[0].split("T", 1)[0]
            p = PurePosixPath(req)
            if date and date in p.name:
                file = str(p.with_name(p.name.replace(date, "{day}")))
            else:
                stem, _, suffixes = p.name.partition(".")
                file = str(p.with_name(f"{stem}-{{day}}" + (f".{suffixes}" if suffixes else "")))
        for name, t in (("--day-start", start), ("--day-file", file)):
            if "{day}" not in t:
                msg = f"{name} {t!r} must contain {{day}}"
                raise ValueError(msg)
        return cls(start, file)

    def settings(self, day: Any) -> dict[str, Any]:
        """The settings of one day."""
        return {
            "build.window_start": self.start.format(day=day),
            "requests.file": self.file.format(day=day),
        }


@dataclass(frozen=True)
class RunSpec:
    """One point of the grid.

    Attributes
    ----------
    run_id
        Folder name of the run (unique in the sweep).
    values
        ``{axis: value}`` (axis = settings key, ``day`` or ``variant``), in axis order.
    overrides
        The ``section.key=value`` strings of this run (base overrides first).
    """

    run_id: str
    values: dict[str, Any]
    overrides: list[str]


@dataclass
class Grid:
    """Axes of a sweep.

    Attributes
    ----------
    axes
        ``{axis: [values]}`` in the order given (settings keys, ``day``, ``variant``).
    variants
        The variants, when there is a ``variant`` axis.
    day
        The day templates, when there is a ``day`` axis.
    base
        Overrides applied to every run (``--set``).
    """

    axes: dict[str, list[Any]] = field(default_factory=dict)
    variants: list[Variant] = field(default_factory=list)
    day: DayTemplate | None = None
    base: list[str] = field(default_factory=list)

    def add_axis(self, name: str, values: Sequence[Any]) -> None:
        """Add an axis (values already parsed).

        Raises
        ------
        ValueError
            On a repeated axis, no values or repeated values.
        """
        key = resolve_key(name)
        if key == VARIANT:
            msg = "use --variant NAME:key=value,... (or [[variant]] in a sweep file) for variants"
            raise ValueError(msg)
        if key in self.axes:
            msg = f"axis {key!r} given twice"
            raise ValueError(msg)
        vals = [_plain(v) for v in values]
        if not vals:
            msg = f"axis {key!r} has no values"
            raise ValueError(msg)
        if len({json.dumps(v, sort_keys=True) for v in vals}) != len(vals):
            msg = f"axis {key!r} repeats a value: {vals}"
            raise ValueError(msg)
        self.axes[key] = vals

    def add_grid_text(self, text: str) -> None:
        """Add an axis from ``name=v1,v2,...``."""
        if "=" not in text:
            msg = f"--grid {text!r}: expected name=v1,v2,... (e.g. theta=0,2,4,6)"
            raise ValueError(msg)
        name, raw = text.split("=", 1)
        self.add_axis(name, [parse_value(v) for v in split_values(raw)])

    def add_variant(self, variant: Variant) -> None:
        """Add one value of the ``variant`` axis."""
        if any(v.name == variant.name for v in self.variants):
            msg = f"variant {variant.name!r} given twice"
            raise ValueError(msg)
        self.variants.append(variant)
        self.axes.setdefault(VARIANT, [])
        self.axes[VARIANT].append(variant.name)

    def add_seeds(self, n: int, base_seed: int) -> None:
        """Add ``scenario.seed`` = ``base_seed + 0 .. n-1``."""
        if n < 1:
            msg = f"--seeds must be >= 1, got {n}"
            raise ValueError(msg)
        if SEED_KEY in self.axes:
            msg = "--seeds and a seed axis given together"
            raise ValueError(msg)
        self.add_axis(SEED_KEY, [int(base_seed) + k for k in range(n)])

    def runs(self) -> list[RunSpec]:
        """Every point of the product, in axis order (the last axis varies fastest).

        Raises
        ------
        ValueError
            If a variant and an axis set the same key, or the day axis lacks templates.
        """
        if DAY in self.axes and self.day is None:
            msg = "a day axis needs its templates (DayTemplate)"
            raise ValueError(msg)
        by_name = {v.name: v for v in self.variants}
        names = list(self.axes)
        specs: list[RunSpec] = []
        used: dict[str, int] = {}
        for combo in itertools.product(*(self.axes[n] for n in names)) if names else [()]:
            values = dict(zip(names, combo, strict=True))
            settings: dict[str, Any] = {}
            for axis, value in values.items():
                if axis == VARIANT:
                    for k, v in by_name[value].settings:
                        if k in self.axes:
                            msg = f"variant {value!r} sets {k}, which is also a grid axis"
                            raise ValueError(msg)
                        settings[k] = v
                elif axis == DAY:
                    assert self.day is not None
                    settings.update(self.day.settings(value))
                else:
                    settings[axis] = value
            overrides = list(self.base) + [f"{k}={toml_value(v)}" for k, v in settings.items()]
            rid = run_name(values)
            if rid in used:
                used[rid] += 1
                rid = f"{rid}_{used[rid]}"
            else:
                used[rid] = 0
            specs.append(RunSpec(rid, values, overrides))
        return specs


def seed_major(specs: Sequence[RunSpec]) -> list[RunSpec]:
    """The runs in the order to execute them: every point of the first seed, then the next.

    The grid's order varies the seed fastest (``variant-a_seed-1``, ``variant-a_seed-2``, …),
    so a sweep cut short (Ctrl-C, a lost worker, a deadline) would leave the baseline's seeds
    done and the variants' not: no complete pair. Executed seed by seed, the runs it finished
    form complete pairs, and a resumed sweep continues the same way. Without a seed axis the
    order is unchanged; the sweep's table keeps the grid's order either way.
    """
    rank: dict[str, int] = {}
    for spec in specs:
        rank.setdefault(json.dumps(spec.values.get(SEED_KEY), default=str), len(rank))
    return sorted(specs, key=lambda s: rank[json.dumps(s.values.get(SEED_KEY), default=str)])


_SHORT = {v: k for k, v in ALIASES.items()}


def run_name(values: Mapping[str, Any]) -> str:
    """Folder name of a run: ``theta2_rate-gen_b_seed1`` style, safe for any file system.

    Names longer than 120 characters are shortened with a hash.
    """
    if not values:
        return "run"
    parts = []
    for axis, value in values.items():
        short = _SHORT.get(axis, axis.rsplit(".", 1)[-1] if axis not in (DAY, VARIANT) else axis)
        text = value if isinstance(value, str) else json.dumps(value)
        text = PurePosixPath(text).name if isinstance(value, str) and "/" in value else text
        parts.append(f"{short}-{text}")
    name = re.sub(r"[^A-Za-z0-9._=-]+", "-", "_".join(parts)).strip("-")
    if len(name) > 120:
        digest = hashlib.sha1(json.dumps(values, sort_keys=True, default=str).encode()).hexdigest()[
            :10
        ]
        name = f"{name[:100]}-{digest}"
    return name
