"""Settings of the anticipatory techniques (the scenario's ``[anticipation]`` table)."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Mapping

from ..rates.base import RATE_NAMES

TECHNIQUES = ("none", "rewards", "artificial", "both")
NODES = ("ln", "in")


@dataclass(frozen=True)
class AnticipationSettings:
    """Validated ``[anticipation]`` settings.

    Attributes
    ----------
    technique
        ``none | rewards | artificial | both``.
    rate
        Rate driving the technique (``gen_b, rej_b, gen_s, rej_s, gen_pf, rej_pf, gen_h``);
        artificial requests need a generation rate (``gen_*``).
    node
        Rewards: rate taken at the last node (``ln``) or the idle node (``in``) of a route.
    theta
        Rewards: Θ ($ per unit of rate); Θ = 0 reproduces the baseline exactly.
    gamma
        Artificial requests: Γ, their rejection penalty is Γ·p_KO.
    m
        Artificial requests per epoch.
    phi
        Seconds between the artificial request times τ_i + k·φ (k = 1..m).
    prune_k
        With artificial requests, the RTV keeps only this many cheapest vehicles per request
        (the paper's tightened heuristic, §6.3.3); ``0`` keeps the dispatcher's own setting.
    dest_window_epochs
        Artificial destinations match the mean direct time of the real requests of this many
        recent epochs.
    dest_tolerance
        Relative tolerance of that match when drawing a destination.
    """

    technique: str = "none"
    rate: str = "gen_b"
    node: str = "ln"
    theta: float = 0.0
    gamma: float = 1.0 / 60.0
    m: int = 50
    phi: float = 60.0
    prune_k: int = 10
    dest_window_epochs: int = 10
    dest_tolerance: float = 0.1

    @property
    def rewards(self) -> bool:
        """Whether rewards are on."""
        return self.technique in ("rewards", "both")

    @property
    def artificial(self) -> bool:
        """Whether artificial requests are on."""
        return self.technique in ("artificial", "both")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "[anticipation]") -> "AnticipationSettings":
        """Validate a settings table.

        Raises
        ------
        ValueError
            Naming the key for unknown keys, wrong types or impossible values.
        """
        known = {f.name: f for f in fields(cls)}
        unknown = sorted(set(data) - set(known))
        if unknown:
            msg = f"{source}: unknown key(s) {', '.join('anticipation.' + k for k in unknown)}; known: {', '.join(known)}"
            raise ValueError(msg)
        values: dict[str, Any] = {}
        for name, f in known.items():
            if name not in data:
                continue
            v = data[name]
            want = type(f.default)
            if want is float and isinstance(v, int) and not isinstance(v, bool):
                v = float(v)
            if not isinstance(v, want) or isinstance(v, bool):
                msg = f"{source}: anticipation.{name} must be {want.__name__}, got {v!r}"
                raise ValueError(msg)
            values[name] = v
        s = cls(**values)
        checks = [
            (s.technique in TECHNIQUES, "technique", f"one of {', '.join(TECHNIQUES)}"),
            (s.rate.lower() in RATE_NAMES, "rate", f"one of {', '.join(RATE_NAMES)}"),
            (s.node in NODES, "node", "ln or in"),
            (s.theta >= 0, "theta", ">= 0"),
            (0 <= s.gamma <= 1, "gamma", "in [0, 1]"),
            (s.m >= 0, "m", ">= 0"),
            (s.phi > 0, "phi", "> 0"),
            (s.prune_k >= 0, "prune_k", ">= 0"),
            (s.dest_window_epochs >= 1, "dest_window_epochs", ">= 1"),
            (s.dest_tolerance > 0, "dest_tolerance", "> 0"),
        ]
        for ok, key, what in checks:
            if not ok:
                msg = f"{source}: anticipation.{key} = {getattr(s, key)!r} must be {what}"
                raise ValueError(msg)
        if s.artificial and not s.rate.lower().startswith("gen"):
            msg = f"{source}: anticipation.rate = {s.rate!r}: artificial requests need a generation rate (gen_*)"
            raise ValueError(msg)
        return s
