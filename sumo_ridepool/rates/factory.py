"""Factory of the seven rate variants by name."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import fields
from types import MappingProxyType
from typing import Any

import numpy as np

from ..network import RoadNetwork
from ..settings import RatesSettings
from .base import RATE_NAMES, RateModel, merge_params, positive_float, positive_int
from .basic import BasicRate
from .historical import HistoricalRate
from .particle import ParticleFilterRate
from .smooth import SmoothRate
from .zones import Zones, compute_zones, read_zones_csv

DEFAULT_PARAMS: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {rate: MappingProxyType(RatesSettings().for_rate(rate)) for rate in RATE_NAMES}
)
"""Parameters accepted by each rate and their defaults (paper glossary values), generated
from :class:`~sumo_ridepool.settings.RatesSettings` (each field lists the rates that take it).

``t_max`` / ``time_limit`` configure the zones ILP when ``zones`` is not passed to
:func:`make_rate` and ``zones_file`` is empty.
"""

PARAM_DOCS: Mapping[str, str] = MappingProxyType(
    {f.name: f.metadata["help"] for f in fields(RatesSettings)}
)
"""Meaning of every ``[rates]`` key (the help texts of the settings section)."""


def _zones_for(
    name: str, net: RoadNetwork, p: dict[str, Any], zones: Zones | None
) -> Zones:
    if zones is not None:
        if len(zones.node_zone) != net.n_nodes:
            msg = (
                f"rate {name!r}: zones cover {len(zones.node_zone)} nodes but the network "
                f"has {net.n_nodes}"
            )
            raise ValueError(msg)
        return zones
    if p.get("zones_file"):
        return read_zones_csv(net, p["zones_file"])
    return compute_zones(
        net,
        t_max=positive_float(name, "t_max", p["t_max"]),
        time_limit=positive_float(name, "time_limit", p["time_limit"]),
        node_limit=_node_limit(name, p["node_limit"]),
    )


def _node_limit(rate: str, value: Any) -> int:
    """``rates.node_limit``: an int >= 0."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        msg = f"rate {rate}: node_limit must be an integer >= 0, got {value!r}"
        raise ValueError(msg)
    return int(value)


def make_rate(
    name: str,
    net: RoadNetwork,
    *,
    seed: int,
    params: Mapping[str, Any] | None = None,
    history: Sequence[Any] | None = None,
    zones: Zones | None = None,
) -> RateModel:
    """Build a rate model by name.

    Parameters
    ----------
    name
        One of ``gen_b, rej_b, gen_s, rej_s, gen_pf, rej_pf, gen_h`` (case-insensitive).
    net
        The road network (``times`` for the smooth rates and the zones).
    seed
        Seed of every random choice (only the particle filters draw random numbers).
    params
        Overrides of :data:`DEFAULT_PARAMS` for that rate; unknown keys are an error.
    history
        Past days for ``gen_h`` (see :mod:`sumo_ridepool.rates.historical`); required there.
    zones
        Precomputed zones for ``gen_pf``/``rej_pf``/``gen_h`` (default: the CSV
        ``params["zones_file"]`` if set, else :func:`compute_zones` with ``params["t_max"]``
        and ``params["time_limit"]``, built once per network and ``t_max`` and cached on disk).

    Returns
    -------
    RateModel

    Raises
    ------
    ValueError
        For an unknown name, unknown or invalid parameters, a bad seed, or missing history.
    """
    key = str(name).lower()
    if key not in DEFAULT_PARAMS:
        msg = f"unknown rate {name!r}; choose one of {', '.join(RATE_NAMES)}"
        raise ValueError(msg)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        msg = f"rate {key!r}: seed must be a non-negative integer, got {seed!r}"
        raise ValueError(msg)
    p = merge_params(key, DEFAULT_PARAMS[key], params)
    kind, variant = key.split("_")
    if variant == "b":
        return BasicRate(net.n_nodes, kind)
    if variant == "s":
        return SmoothRate(
            net.times,
            kind,
            psi=positive_float(key, "psi", p["psi"]),
            time_unit_s=positive_float(key, "time_unit_s", p["time_unit_s"]),
        )
    if variant == "pf":
        return ParticleFilterRate(
            _zones_for(key, net, p, zones),
            kind,
            seed=int(seed),
            eta=positive_int(key, "eta", p["eta"]),
            sigma2=positive_float(key, "sigma2", p["sigma2"], allow_zero=True),
            floor=positive_float(key, "floor", p["floor"]),
            init_high=positive_float(key, "init_high", p["init_high"]),
        )
    # gen_h
    days = positive_int(key, "days", p["days"])
    if history is None:
        msg = "rate 'gen_h' needs history: a list of past days of (time_s, origin_node)"
        raise ValueError(msg)
    start = p["start_time"]
    if start is not None:
        start = positive_float(key, "start_time", start, allow_zero=True)
    return HistoricalRate(_zones_for(key, net, p, zones), history, days=days, start_time=start)
