"""Settings of the anticipatory techniques (the scenario's ``[anticipation]`` table)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from ..rates.base import RATE_NAMES

TECHNIQUES = ("none", "rewards", "artificial", "both")
NODES = ("ln", "in")
REWARD_FORMS = ("absolute", "relative", "smoothed")
IDLE_OBJECTIVES = ("node", "coverage")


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
    reward_form
        Rewards (beyond the paper; ``absolute`` is the paper's and the default):
        ``absolute``: ``c_A = c − Θ·R(node(π))``; ``relative``: ``c_A = c − Θ·(R(node(π)) −
        R(node(π_v)))`` with ``π_v`` the vehicle's current plan (steers instead of subsidising:
        keeping the plan's end node earns nothing); ``smoothed``: ``R`` replaced by the rate
        summed over the nodes reachable within ``smooth_t`` seconds of the node
        (``Σ_{w: t_V(u, w) ≤ smooth_t} R(w)``), so that nearby alternatives differ.
    smooth_t
        Reach (s) of the ``smoothed`` reward.
    adaptive
        Θ and Γ tuned online from the recent rejections (see
        :class:`~sumo_ridepool.anticipation.adaptive.RejectionController`): each epoch they are
        the configured value times the ratio of the rejection rate of the last
        ``adapt_window_epochs`` epochs to the run's rejection rate so far, clipped to
        ``[0, adapt_max]``. The multiplier is about 1 on average over a run, so the weight
        moves to the periods with more rejections. No per-scenario target.
    adapt_window_epochs
        Epochs of the recent rejection rate.
    adapt_max
        Largest multiplier of Θ / Γ.
    counterfactual
        Diagnostics: each epoch also solve the same snapshot without the anticipation and
        record in ``epochs.parquet`` (``d_cf_*``) and ``summary.json`` (``cf_*``) how many
        plans, stop orders, vehicle choices and rejections differ and the reward's share of
        the objective (see :mod:`sumo_ridepool.anticipation.counterfactual`). The run's own
        decisions are unchanged; dispatch time roughly doubles.
    idle_reposition
        Beyond the paper (rewards only): the vehicles still idle after the assignment and the
        rebalancing are moved towards the nodes where a route ending there would earn the
        most reward, ``Θ·R(w) − p_O·t(v, w)`` (one vehicle per node, within
        ``reposition_max_s``), instead of waiting where they are. The paper rewards only
        vehicles that take a trip, so an idle vehicle is never steered.
    reposition_max_s
        Largest travel time (s) of such a move.
    idle_objective
        ``"node"`` (default): each idle vehicle is worth ``Θ·R(w)`` at the node it waits at
        (one vehicle per node). ``"coverage"``: covering a node's demand is worth
        ``Θ·R(u)`` once (``R`` per node: a zone rate is divided by the zone's node count); the
        idle vehicles are placed greedily where they cover the most uncovered demand within
        ``cover_s`` seconds, so they spread over the demand instead of gathering at its peak.
        Measured worse than ``"node"`` wherever tried (docs/fidelity.md §10, §13): covering
        a dense cluster once leaves its demand to one vehicle.
    cover_s
        Reach (s) of a waiting vehicle for ``idle_objective = "coverage"``.
    route_rewards
        Whether the rewards enter the routes and the ILP (the paper's technique; default).
        ``false`` with ``idle_reposition = true`` steers only the idle vehicles.
    alternatives
        Diagnostics: each epoch also enumerate, with a plain RTV, every feasible stop order of
        every (vehicle, trip) candidate and write each pool request's alternatives (feasible
        vehicles, trips, stop orders, distinct last nodes) to ``alternatives.parquet``, with
        epoch means in ``epochs.parquet`` (``d_alt_*``) and run shares in ``summary.json``
        (``alt_*``); see :mod:`sumo_ridepool.anticipation.alternatives`. The run's own
        decisions are unchanged; the enumeration runs in Python (slow on big fleets). For the
        baseline use ``technique = "rewards"`` with ``theta = 0`` (bit for bit the baseline).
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
    reward_form: str = "absolute"
    smooth_t: float = 300.0
    adaptive: bool = False
    adapt_window_epochs: int = 10
    adapt_max: float = 4.0
    counterfactual: bool = False
    alternatives: bool = False
    idle_reposition: bool = False
    reposition_max_s: float = 600.0
    route_rewards: bool = True
    idle_objective: str = "node"
    cover_s: float = 300.0

    @property
    def rewards(self) -> bool:
        """Whether rewards are on."""
        return self.technique in ("rewards", "both")

    @property
    def artificial(self) -> bool:
        """Whether artificial requests are on."""
        return self.technique in ("artificial", "both")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any],
                     source: str = "[anticipation]") -> AnticipationSettings:
        """Validate a settings table.

        Raises
        ------
        ValueError
            Naming the key for unknown keys, wrong types or impossible values.
        """
        known = {f.name: f for f in fields(cls)}
        unknown = sorted(set(data) - set(known))
        if unknown:
            msg = (f"{source}: unknown key(s) {', '.join('anticipation.' + k for k in unknown)}; "
                   f"known: {', '.join(known)}")
            raise ValueError(msg)
        values: dict[str, Any] = {}
        for name, f in known.items():
            if name not in data:
                continue
            v = data[name]
            want = type(f.default)
            if want is float and isinstance(v, int) and not isinstance(v, bool):
                v = float(v)
            if want is bool:
                bad = not isinstance(v, bool)
            else:
                bad = not isinstance(v, want) or isinstance(v, bool)
            if bad:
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
            (s.reward_form in REWARD_FORMS, "reward_form", f"one of {', '.join(REWARD_FORMS)}"),
            (s.smooth_t >= 0, "smooth_t", ">= 0"),
            (s.adapt_window_epochs >= 1, "adapt_window_epochs", ">= 1"),
            (s.adapt_max >= 1, "adapt_max", ">= 1"),
            (0 < s.reposition_max_s <= 1e7, "reposition_max_s", "in (0, 1e7] s"),
            (s.idle_objective in IDLE_OBJECTIVES, "idle_objective",
             f"one of {', '.join(IDLE_OBJECTIVES)}"),
            (0 < s.cover_s <= 1e7, "cover_s", "in (0, 1e7] s"),
        ]
        for ok, key, what in checks:
            if not ok:
                msg = f"{source}: anticipation.{key} = {getattr(s, key)!r} must be {what}"
                raise ValueError(msg)
        if s.artificial and not s.rate.lower().startswith("gen"):
            msg = (f"{source}: anticipation.rate = {s.rate!r}: artificial requests need a "
                   "generation rate (gen_*)")
            raise ValueError(msg)
        return s
