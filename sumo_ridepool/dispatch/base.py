"""The dispatcher protocol and registry."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ..costs import CostParams
from ..model import DispatchResult, Snapshot
from ..network import RoadNetwork


@dataclass
class DispatchContext:
    """Everything static a dispatcher may use.

    Attributes
    ----------
    net
        Road network with the travel-time matrix.
    costs
        Cost parameters.
    omega_w, omega_d
        Maximum waiting time and maximum total delay (s).
    seed
        Seed for any random choice of the dispatcher.
    pickup_slack_s
        Margin kept on every time window (SUMO drives a little slower than the matrix).
    params
        Dispatcher-specific settings: the RTV's typed
        :class:`~sumo_ridepool.settings.RTVParams`, or for another dispatcher the keys of the
        scenario's ``[dispatcher]`` table besides ``name``.
    """

    net: RoadNetwork
    costs: CostParams
    omega_w: float
    omega_d: float
    seed: int = 0
    pickup_slack_s: float = 0.0
    params: Any = field(default_factory=dict)

    def rng(self, salt: int = 0) -> np.random.Generator:
        """A generator seeded from the run seed and ``salt``."""
        return np.random.default_rng([self.seed, salt])


class Dispatcher(Protocol):
    """Decides every epoch which vehicle serves which request, in which order."""

    name: str

    def dispatch(self, snapshot: Snapshot) -> DispatchResult:
        """Return the plans for ``snapshot``."""
        ...


# name -> "module:factory"; factories take a DispatchContext
_REGISTRY: dict[str, str | Callable[..., Dispatcher]] = {
    "greedy": "sumo_ridepool.dispatch.greedy:GreedyInsertion",
    "rtv": "sumo_ridepool.dispatch.rtv:RTVDispatcher",
}


def register(name: str, factory: str | Callable[[DispatchContext], Dispatcher]) -> None:
    """Register a dispatcher factory under ``name``."""
    _REGISTRY[name] = factory


def available() -> list[str]:
    """Registered dispatcher names."""
    return sorted(_REGISTRY)


def make_dispatcher(name: str, ctx: DispatchContext, *, hooks: Any = None) -> Dispatcher:
    """Instantiate the dispatcher ``name`` (with the anticipation ``hooks``, if given).

    ``hooks`` is passed as ``factory(ctx, hooks=...)``: only the RTV takes
    them, and the composition root refuses anticipation with another dispatcher first.

    Raises
    ------
    ValueError
        If ``name`` is unknown or its module cannot be imported.
    """
    if name not in _REGISTRY:
        msg = f"unknown dispatcher {name!r}; choose one of {', '.join(available())}"
        raise ValueError(msg)
    factory = _REGISTRY[name]
    if isinstance(factory, str):
        mod, _, attr = factory.partition(":")
        try:
            factory = getattr(importlib.import_module(mod), attr)
        except (ImportError, AttributeError) as exc:
            msg = f"dispatcher {name!r} is not available ({exc})"
            raise ValueError(msg) from exc
    if hooks is None:
        return factory(ctx)
    return factory(ctx, hooks=hooks)
