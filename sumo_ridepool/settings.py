"""Typed, read-only view of a scenario's validated settings (``config.SCHEMA``).

:func:`~sumo_ridepool.config.load_scenario` validates the sidecar and ``--set`` values and fills
in the defaults of :data:`~sumo_ridepool.config.SCHEMA`; :meth:`Settings.from_mapping` turns that
nested dict into frozen dataclasses once, so the loop reads ``settings.constraints.delta_s``
instead of ``s["constraints"]["delta_s"]``. Every closed section of the schema has one class
whose fields are exactly the section's keys (``tests/test_settings.py`` checks it); the open
sections (``dispatcher`` parameters, ``anticipation``, ``rates``) and ``build`` are owned by the
components that read them and stay read-only mappings here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from types import MappingProxyType
from typing import Any

from .config import SCHEMA
from .costs import CostParams


@dataclass(frozen=True, slots=True)
class ScenarioSettings:
    """``[scenario]``: name, seed, horizon, drain and mover."""

    name: str
    seed: int
    horizon_s: float
    drain_s: float
    mover: str


@dataclass(frozen=True, slots=True)
class NetworkSettings:
    """``[network]``: vehicle class, time factor/penalty, traffic-aware re-weighting, turns."""

    vclass: str
    time_factor: float
    edge_penalty_s: float
    update_every_epochs: int
    traffic_memory: float
    turn_aware: bool


@dataclass(frozen=True, slots=True)
class FleetSettings:
    """``[fleet]``: size, seats and placement."""

    size: int
    capacity: int
    placement: str
    placement_file: str


@dataclass(frozen=True, slots=True)
class RequestSettings:
    """``[requests]``: the request table and the snapping distance."""

    file: str
    snap_max_m: float


@dataclass(frozen=True, slots=True)
class ConstraintSettings:
    """``[constraints]``: δ, Ω_w, Ω_d, pickup slack and dwell time (s)."""

    delta_s: float
    omega_w_s: float
    omega_d_s: float
    pickup_slack_s: float
    dwell_s: float


@dataclass(frozen=True, slots=True)
class SumoSettings:
    """``[sumo]``: GUI, mesoscopic model, extra arguments, request markers, SUMO's outputs."""

    gui: bool
    mesosim: bool
    extra_args: tuple[str, ...]
    draw_requests: bool
    outputs: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class DispatcherSettings:
    """``[dispatcher]``: the dispatcher's name and its free parameters (read-only)."""

    name: str
    params: Mapping[str, Any]


#: closed section -> its class (fields = the section's keys in ``config.SCHEMA``)
SECTIONS: dict[str, type] = {
    "scenario": ScenarioSettings, "network": NetworkSettings, "fleet": FleetSettings,
    "requests": RequestSettings, "constraints": ConstraintSettings, "costs": CostParams,
    "sumo": SumoSettings,
}


def _section(name: str, values: Mapping[str, Any]) -> Any:
    cls = SECTIONS[name]
    out = {}
    for f in fields(cls):
        v = values[f.name]
        typ = SCHEMA[name][f.name][0]
        if typ == (int, float):
            v = float(v)
        elif f.name in ("extra_args", "outputs"):
            v = tuple(str(a) for a in v)
        out[f.name] = v
    return cls(**out)


def _frozen(m: Mapping[str, Any]) -> Mapping[str, Any]:
    return MappingProxyType(dict(m))


@dataclass(frozen=True, slots=True)
class Settings:
    """Every section of a scenario's validated settings.

    Attributes
    ----------
    scenario, network, fleet, requests, constraints, costs, sumo
        The closed sections (typed; ``costs`` is :class:`~sumo_ridepool.costs.CostParams`).
    dispatcher
        Name and free parameters of the dispatcher.
    anticipation, rates, build
        Read-only mappings (validated by the anticipation plug-in, the rate estimators and the
        build recipes).
    """

    scenario: ScenarioSettings
    network: NetworkSettings
    fleet: FleetSettings
    requests: RequestSettings
    constraints: ConstraintSettings
    costs: CostParams
    sumo: SumoSettings
    dispatcher: DispatcherSettings
    anticipation: Mapping[str, Any]
    rates: Mapping[str, Any]
    build: Mapping[str, Any]

    @classmethod
    def from_mapping(cls, settings: Mapping[str, Mapping[str, Any]]) -> Settings:
        """Build from the nested dict of :func:`~sumo_ridepool.config.load_scenario`.

        ``settings`` must be validated already (every key of the closed sections present).
        """
        disp = settings["dispatcher"]
        return cls(
            **{name: _section(name, settings[name]) for name in SECTIONS},
            dispatcher=DispatcherSettings(
                str(disp["name"]), _frozen({k: v for k, v in disp.items() if k != "name"})),
            anticipation=_frozen(settings["anticipation"]), rates=_frozen(settings["rates"]),
            build=_frozen(settings["build"]),
        )

    @property
    def technique(self) -> str:
        """``anticipation.technique`` (``"none"`` when off)."""
        return str(self.anticipation.get("technique", "none"))
