"""Every setting of a scenario, in one place: one frozen dataclass per sidecar section.

A scenario's settings come from its sidecar ``.toml``, then ``--set section.key=value`` (the
API's ``section__key=value``) over it. :func:`~sumo_ridepool.config.load_scenario` reads the
files and calls :meth:`Settings.from_mapping` once, before any network is built or any file
or directory is created; the result is ``Scenario.st``, which every consumer reads (the loop,
the composition root, the dispatchers, the anticipation plug-in, the city recipes, the
sweep). An unknown key, a wrong type or an impossible value is a :class:`ConfigError`
naming the file (or the ``--set`` value) and the key.

Adding a setting
----------------
Add one field to its section class below::

    my_key_s: float = setting(60.0, "what it means, with its unit", check=_pos, rule="> 0")

The annotation is the accepted type (``float`` also takes an integer; ``int | None`` and
``tuple[str, ...]`` read a TOML integer / list), the first argument the default and the
second the help text of ``docs/scenario.md`` (``python -m sumo_ridepool.docs`` regenerates
it; a test checks it is current). ``check`` (worded by ``rule`` in the error) constrains the
value; a rule that ties two settings goes into the section's ``check`` method (or
:meth:`Settings._check` across sections). Times end in ``_s`` (bounded by
:data:`MAX_TIME_S`). Nothing else is needed: the key is known to the sidecar, ``--set``,
the API, sweeps (``--grid``/``--variant``) and the docs. A new section is a new class, a
field of :class:`Settings` and an entry of :data:`SECTIONS`.
"""

from __future__ import annotations

import copy
import math
import typing
from collections.abc import Callable, Mapping
from dataclasses import MISSING, dataclass, field, fields
from types import MappingProxyType, UnionType
from typing import Any

from .costs import CostParams
from .errors import ConfigError

__all__ = [
    "ALIASES", "DISPATCHERS", "RATE_NAMES", "RECIPES", "SECTIONS", "AnticipationSettings",
    "BuildSettings", "ConfigError", "ConstraintSettings", "DispatcherSettings", "FleetSettings",
    "NetworkSettings", "RTVParams", "RatesSettings", "RequestSettings", "ScenarioSettings",
    "Settings", "SumoSettings", "setting",
]

#: Upper bound of every time setting (s): about 115 days; beyond is a typo, not a scenario.
MAX_TIME_S = 1.0e7

#: The seven rate variants of the paper, in its order.
RATE_NAMES = ("gen_b", "rej_b", "gen_s", "rej_s", "gen_pf", "rej_pf", "gen_h")
#: ``build.recipe`` values ("" = nothing to build); the cities recipes are in sumo_ridepool.cities.
RECIPES = ("builtin", "manhattan", "small_city", "shenzhen", "sumo_scenario",
           "manhattan_weekday")
#: Dispatchers known without a plug-in (``dispatch.register`` may add more).
DISPATCHERS = ("greedy", "rtv")
TECHNIQUES = ("none", "rewards", "artificial", "both")
NODES = ("ln", "in")
REWARD_FORMS = ("absolute", "relative", "smoothed")
IDLE_OBJECTIVES = ("node", "coverage")
VALUES = ("rate", "deficit")
MIN_IDLE_SCOPES = ("all", "anticipatory")
SOLVERS = ("highs", "pulp-highs", "cbc")


#: Short names of ``run --set`` and ``sweep --set/--grid/--variant`` (``technique=rewards``).
ALIASES: Mapping[str, str] = MappingProxyType({
    "theta": "anticipation.theta",
    "gamma": "anticipation.gamma",
    "rate": "anticipation.rate",
    "node": "anticipation.node",
    "technique": "anticipation.technique",
    "m": "anticipation.m",
    "phi": "anticipation.phi",
    "fleet": "fleet.size",
    "capacity": "fleet.capacity",
    "seed": "scenario.seed",
    "dispatcher": "dispatcher.name",
    "mover": "scenario.mover",
    "scale": "requests.scale",
})


#: ``sumo.outputs`` names (their SUMO options and files: ``movers.sumo_mover.SUMO_OUTPUTS``).
SUMO_OUTPUT_NAMES = ("fcd", "emission", "summary", "edgedata", "lanedata", "vehroute", "queue",
                     "netstate", "lanechange", "collision", "statistic")


def setting(default: Any, help: str, *, check: Callable[[Any], bool] | None = None,
            rule: str = "", **meta: Any) -> Any:
    """A settings field: its default, help text and optional check (see the module docstring).

    ``rule`` words the check in the error message (default: the help text); further keyword
    arguments are kept in the field's metadata (``rates=`` for the ``[rates]`` table).
    """
    md = {"help": help, "check": check, "rule": rule, **meta}
    if isinstance(default, (list, dict, set)):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=md)
    return field(default=default, metadata=md)


def _pos(x: float) -> bool:
    return x > 0


def plain_name(name: str) -> bool:
    """Whether ``name`` is a name, never a path: no folder separator, not ``.``/``..``, no
    control character, at most 100 characters (it names ``runs/<name>-<time>``)."""
    return (0 < len(name) <= 100 and name.strip(".") != "" and "/" not in name
            and "\\" not in name and all(ord(c) >= 32 for c in name))


def _sumo_args(args: Any) -> bool:
    """``sumo.extra_args``: options that write no file (raises ValueError naming the option)."""
    from .sumo_options import check_args

    check_args(list(args), source="sumo.extra_args")
    return True


def _nonneg(x: float) -> bool:
    return x >= 0


def _at_least_one(n: float) -> bool:
    return n >= 1


def _time_s(x: float) -> bool:
    """A duration in (0, MAX_TIME_S] seconds."""
    return 0 < x <= MAX_TIME_S


def _time_s_or_zero(x: float) -> bool:
    """A duration in [0, MAX_TIME_S] seconds (0: off)."""
    return 0 <= x <= MAX_TIME_S


def _one_of(*choices: str) -> Callable[[Any], bool]:
    return lambda s: s in choices


def _int_at_most(bound: int, low: int = 0) -> Callable[[Any], bool]:
    return lambda n: low <= n <= bound


def _optional_nonneg(x: int | None) -> bool:
    return x is None or x >= 0


# ------------------------------------------------------------------------------ sections
@dataclass(frozen=True, slots=True)
class ScenarioSettings:
    """``[scenario]``: name, seed, request window, drain and mover."""

    name: str = setting("", "name used for the run directory (a name: no '/', no '..')",
                        check=lambda s: s == "" or plain_name(s),
                        rule="a name: no '/', '\\', control character, not '.' or '..'")
    seed: int = setting(1, "seed of every random choice", check=_int_at_most(2**31 - 1),
                        rule="in [0, 2^31 - 1]")
    horizon_s: float = setting(
        3600, "end of the request window (s): requests with 0 <= time_s < horizon_s are "
        "simulated, later ones are left out and counted (never compressed into the window)",
        check=_pos, rule="> 0")
    drain_s: float = setting(3600, "max seconds simulated after the horizon (the run stops "
                             "once every request is finished)", check=_nonneg, rule=">= 0")
    mover: str = setting("sumo", "sumo | python | taxi (SUMO's taxi device: passengers are "
                         "SUMO persons, the fleet SUMO taxis; needs requests.from_routes, "
                         "docs/drt.md)", check=_one_of("sumo", "python", "taxi"))


@dataclass(frozen=True, slots=True)
class BuildSettings:
    """``[build]``: how the scenario's derived files (network, requests) are built."""

    recipe: str = setting("", "how derived files are built: builtin | manhattan | small_city "
                          "| shenzhen | sumo_scenario | manhattan_weekday ('' = nothing)",
                          check=_one_of("", *RECIPES))
    data_root: str = setting("", "shared data folder ('' = $SUMO_RIDEPOOL_DATA or "
                             "../shared/data)")
    day: str = setting("week", "day type of travel times", check=_one_of("week", "sat", "sun"))
    hour: int = setting(13, "hour of travel times", check=_int_at_most(23), rule="in 0..23")
    taxi_file: str = setting("", "taxi trip file under data_root")
    window_start: str = setting("", "start of the request window (local time)")
    window_s: float = setting(
        0, "length (s) of the request window a recipe imports or generates; 0 = the recipe's "
        "default (an import: scenario.horizon_s; builtin: 1800; sumo_scenario and "
        "manhattan_weekday: 3600). Set it so that a shorter scenario.horizon_s cuts the same "
        "demand instead of rebuilding it", check=_nonneg, rule=">= 0")
    allow_empty_window: bool = setting(False, "build an empty request table when no trip "
                                       "falls in the window (default: refuse with an error)")
    grid: int = setting(12, "builtin: grid size (nodes per side)", check=_int_at_most(1000, 2),
                        rule="in 2..1000")
    grid_length_m: float = setting(200, "builtin: grid edge length", check=_pos, rule="> 0")
    n_requests: int = setting(600, "builtin/small_city/shenzhen/sumo_scenario/"
                              "manhattan_weekday: number of generated requests",
                              check=_int_at_most(10_000_000, 1), rule="in 1..10^7")
    hotspot_share: float = setting(0.5, "builtin: share from hot spot",
                                   check=lambda x: 0 <= x <= 1, rule="in [0, 1]")
    seed: int = setting(1, "builtin/small_city/shenzhen/sumo_scenario: seed of the "
                        "generated demand", check=_int_at_most(2**31 - 1),
                        rule="in [0, 2^31 - 1]")
    graphml_file: str = setting("", "shenzhen: OSMnx GraphML under data_root ('' = "
                                "shenzhen-futian-osmnx/G.graphml)")
    peak_share: float = setting(
        0.0, "shenzhen: share of the generated requests drawn in two commuter peaks (2 h and "
        "10 h into the 12 h span) instead of uniformly; 0 = uniform", check=lambda x: 0 <= x <= 1,
        rule="in [0, 1]")
    peak_sd_s: float = setting(1800, "shenzhen: standard deviation (s) of each commuter peak",
                               check=_pos, rule="> 0")
    speed_factor: float = setting(
        1.0, "shenzhen: multiplies every road's speed when the net is built (SUMO and the "
        "travel-time matrix alike); < 1 = congested roads, or a city that many times larger in "
        "time; give the scenario its own net file", check=lambda x: 0 < x <= 10,
        rule="in (0, 10]")
    data_folder: str = setting("", "sumo_scenario: folder under data_root holding the SUMO "
                               "scenario's files")


@dataclass(frozen=True, slots=True)
class NetworkSettings:
    """``[network]``: vehicle class, time factor/penalty, traffic-aware re-weighting, turns."""

    vclass: str = setting("passenger", "vehicle class an edge must allow")
    time_factor: float = setting(1.0, "multiplies edge free-flow times", check=_pos, rule="> 0")
    edge_penalty_s: float = setting(0.0, "seconds added to each edge time", check=_nonneg,
                                    rule=">= 0")
    update_every_epochs: int = setting(
        0, "traffic-aware times: every N epochs re-weight edges with the mover's measured "
        "times and recompute the matrix (0 = static)", check=_nonneg, rule=">= 0")
    traffic_memory: float = setting(
        1.0, "traffic-aware times: each new estimate of an edge's time is (seconds spent on it "
        "in the interval + M x previous estimate) / (traversals + M), M pseudo-traversals of "
        "memory (small = the last interval's mean, larger = smoother but slower to follow a "
        "change)", check=_pos, rule="> 0")
    turn_aware: bool = setting(
        False, "plan on SUMO's connections: split junctions where SUMO does not connect two "
        "edges for vclass (turn bans, missing U-turns), so the matrix is the exact turn-aware "
        "time SUMO's router finds; false = every movement at a junction is assumed allowed "
        "and the SUMO adapter routes around missing ones with SUMO's router")


@dataclass(frozen=True, slots=True)
class FleetSettings:
    """``[fleet]``: size, seats and placement."""

    size: int = setting(50, "number of vehicles", check=_int_at_most(100_000, 1),
                        rule="in 1..100000")
    capacity: int = setting(3, "seats per vehicle", check=_int_at_most(1000, 1),
                            rule="in 1..1000")
    placement: str = setting("random", "random | file | routes (the route files' taxis: "
                             "fleet.size and fleet.capacity from them, docs/drt.md)",
                             check=_one_of("random", "file", "routes"))
    placement_file: str = setting("", "CSV with columns vehicle, edge")


@dataclass(frozen=True, slots=True)
class RequestSettings:
    """``[requests]``: the request table (or the route files' taxi persons), the snapping
    distance and the demand scale."""

    file: str = setting("", "request table (CSV/Parquet); see sumo_ridepool.requests")
    from_routes: bool = setting(
        False, "the requests are the persons with a taxi ride in the .sumocfg's route files (a "
        "plain SUMO DRT scenario, docs/drt.md); default true when requests.file is not set "
        "and the route files hold such persons")
    snap_max_m: float = setting(200, "max distance to snap coordinates", check=_pos,
                                rule="> 0")
    scale: float = setting(
        1.0, "demand intensity: resample the request table by this factor before the run "
        "(seeded by scenario.seed; 0.5 keeps about half, 2 or 8 replicate each request that "
        "many times on average with jittered times, see sumo_ridepool.requests.scale_demand); "
        "1 = the table as it is", check=lambda x: 0 < x <= 1000, rule="in (0, 1000]")


@dataclass(frozen=True, slots=True)
class ConstraintSettings:
    """``[constraints]``: δ, Ω_w, Ω_d, pickup slack and dwell time (s)."""

    delta_s: float = setting(60, "epoch length δ", check=_pos, rule="> 0")
    omega_w_s: float = setting(300, "maximum waiting time Ω_w", check=_pos, rule="> 0")
    omega_d_s: float = setting(600, "maximum total delay Ω_d", check=_pos, rule="> 0")
    pickup_slack_s: float = setting(0, "margin kept on every time window", check=_nonneg,
                                    rule=">= 0")
    dwell_s: float = setting(0, "stop duration at pickups/drop-offs", check=_nonneg,
                             rule=">= 0")


@dataclass(frozen=True, slots=True)
class SumoSettings:
    """``[sumo]``: GUI, mesoscopic model, extra arguments, request markers, SUMO's outputs."""

    gui: bool = setting(False, "run in sumo-gui through traci")
    mesosim: bool = setting(False, "SUMO's mesoscopic model (--mesosim): queues per edge "
                            "segment, faster than the microscopic default")
    extra_args: tuple[str, ...] = setting(
        (), "extra SUMO command-line options; only options that write no file "
        "(sumo_ridepool.sumo_options.ALLOWED)", check=_sumo_args)
    meso_options: tuple[str, ...] = setting(
        ("--meso-junction-control", "true", "--meso-junction-control.limited", "true",
         "--meso-minor-penalty", "0.5", "--meso-interpolate-pos", "true",
         "--meso-jam-threshold", "-3"),
        "SUMO options of the mesoscopic model, used with mesosim (an option also in "
        "extra_args is taken from there): the calibration against the microscopic model on "
        "Manhattan (docs/results.md, issue 21); [] = SUMO's meso defaults", check=_sumo_args)
    draw_requests: bool = setting(False, "draw waiting requests as POIs")
    outputs: tuple[str, ...] = setting(
        (), "SUMO's own outputs written into the run directory under fixed names (sumo "
        "mover; docs/outputs.md): any of " + ", ".join(SUMO_OUTPUT_NAMES),
        check=lambda v: all(x in SUMO_OUTPUT_NAMES for x in v),
        rule="a list of " + ", ".join(SUMO_OUTPUT_NAMES))


@dataclass(frozen=True)
class RTVParams:
    """``[dispatcher]`` keys of the RTV (:class:`~sumo_ridepool.dispatch.rtv.RTVDispatcher`)."""

    max_vehicles_per_request: int | None = setting(
        30, "RV pruning: keep for every request only the k feasible vehicles with the cheapest "
        "single-request trip (its current vehicle is always kept). 0: exact.",
        check=_optional_nonneg, rule=">= 0")
    max_trip_size: int = setting(3, "Largest trip; trips are also limited by each vehicle's "
                                 "capacity.", check=_at_least_one, rule=">= 1")
    exhaustive_max_stops: int = setting(
        10, "Tasks with at most this many free stops (base drop-offs + 2 per trip request) "
        "are routed by exhaustive search, larger ones by cheapest insertion.", check=_nonneg,
        rule=">= 0")
    max_trips_per_vehicle: int | None = setting(
        1000, "Optional cap (0: none) on a vehicle's trips: once reached, no larger trips are "
        "built for it and the level that crossed it keeps its cheapest trips.",
        check=_optional_nonneg, rule=">= 0")
    max_candidates_per_vehicle: int | None = setting(
        200, "Deterministic trip budget (0: none), the count analogue of Alonso-Mora's "
        "time-bounded trip search: at most this many candidate trips of each size are routed "
        "per vehicle, those whose two parent trips are the cheapest (see "
        "sumo_ridepool.dispatch.rtv.trips). Every vehicle and size it cuts is counted "
        "(trip_budget_hits).", check=_optional_nonneg, rule="an integer >= 0")
    solver: str = setting("highs", "\"highs\" (highspy's API directly, default), "
                          "\"pulp-highs\" (pulp.HiGHS) or \"cbc\" (pulp.COIN_CMD with "
                          "CBC on the PATH or PuLP's bundled binary).",
                          check=_one_of(*SOLVERS), rule="one of " + ", ".join(SOLVERS))
    time_limit_s: float = setting(
        60.0, "Wall-clock safety net of the ILP solver per epoch. It should never shape a "
        "decision (the run would then depend on the machine's load): the ILP is bounded by "
        "ilp_max_nodes instead, and every epoch that still hits the wall-clock limit is "
        "counted (ilp_time_limit_hits in the epoch stats and summary.json).", check=_nonneg,
        rule=">= 0")
    ilp_max_columns_per_vehicle: int | None = setting(
        0, "Deterministic column budget (0: none): only each vehicle's this many columns of "
        "lowest reduced cost (plus the warm start's) enter the ILP; the greedy warm start "
        "still sees every column. Cuts are counted (ilp_column_budget_hits vehicles, "
        "ilp_columns_cut columns).", check=_optional_nonneg, rule="an integer >= 0")
    ilp_max_nodes: int | None = setting(
        500, "Deterministic work limit of the ILP: branch-and-bound nodes of HiGHS (0: none); "
        "the incumbent at the limit is used (it is never worse than the warm start).",
        check=_optional_nonneg, rule="an integer >= 0")
    mip_rel_gap: float = setting(1e-4, "Relative MIP gap at which the solver stops.",
                                 check=lambda x: 0 <= x < 1, rule="in [0, 1)")
    ilp_presolve: bool = setting(
        False, "HiGHS presolve (\"highs\" solver only). Off by default: on these set-packing "
        "models (many columns, few rows) it costs more than it saves (measured 1.76 s vs "
        "0.39 s for 10k columns, same optimum) and HiGHS does not interrupt it at the time "
        "limit.")
    ilp_decompose: bool = setting(
        True, "Solve the ILP by independent components of the request-trip-vehicle graph, "
        "largest first, each warm-started from the better of the current trips and the greedy "
        "packing on it (sumo_ridepool.dispatch.rtv.decompose; the same optimum as the single "
        "ILP, ilp_components in the epoch stats).")
    ilp_lp_start: bool = setting(
        False, "With ilp_decompose: also start each component from its LP relaxation (the "
        "columns at 1 fixed, the residual solved as an ILP) and skip branch-and-bound where "
        "that start is within mip_rel_gap of the LP bound (sumo_ridepool.dispatch.rtv."
        "decompose: the same guarantee, possibly another solution within the gap; "
        "ilp_lp_closed counts them).")
    ilp_tie_break: bool = setting(
        True, "Perturb each ILP column's cost by less than 1e-4 USD over any assignment, "
        "by a key of its vehicle and requests (sumo_ridepool.dispatch.rtv.ilp.tie_break), so "
        "that exact ties (integer-second travel times) have one optimum, the same for the "
        "single ILP and its components. On by default (issue 21, eighth session): the "
        "decisions must not depend on which of several tied optima HiGHS returns; on 5 paired "
        "Manhattan seeds it moved no KPI outside the seed noise (docs/results.md). The two "
        "agree where HiGHS proves optimality: mip_rel_gap = 0 or a gap that does not bind, "
        "and no node or time limit reached. false restores the model without it: the figures "
        "stored before this default (docs/results.md, docs/fidelity.md, docs/sweeps/) were "
        "made with it off, and --set dispatcher.ilp_tie_break=false reproduces them.")
    worker_threads: int = setting(
        1, "Threads of the RV graph, the route search and, with ilp_decompose and the HiGHS "
        "solver, the ILP components (0: one per core). The route tasks are split into fixed "
        "chunks routed at the same time (the compiled kernels release the GIL); the "
        "components are solved at the same time, each exactly as serially (its own warm "
        "start, one HiGHS thread, the fixed seed), and merged in their order "
        "(sumo_ridepool.dispatch.rtv.decompose). The answer is the same for any value; the "
        "wall-clock time_limit_s is not divided, each solve gets what is left of it.",
        check=_nonneg, rule="an integer >= 0")
    rebalance: bool = setting(True, "Send vehicles idle before and after the assignment to "
                              "the rejected origins.")
    use_numba: bool = setting(True, "Use the compiled route-search kernels when numba is "
                              "importable (results are identical without; only slower).")

    @classmethod
    def from_mapping(cls, params: Mapping[str, Any]) -> RTVParams:
        """Validate the RTV keys of a ``[dispatcher]`` table (``name`` ignored).

        Raises
        ------
        ValueError
            On an unknown key, a wrong type or an invalid value.
        """
        return _parse(cls, {k: v for k, v in params.items() if k != "name"}, "dispatcher",
                      lambda _k: "dispatcher 'rtv'")

    def validate(self) -> None:
        """Check the values (as :meth:`from_mapping` does).

        Raises
        ------
        ValueError
            If a value is out of range.
        """
        _check_fields(self, "dispatcher", lambda _k: "dispatcher 'rtv'")

    @property
    def k_vehicles(self) -> int:
        """RV pruning size, 0 = exact."""
        return int(self.max_vehicles_per_request or 0)

    @property
    def trip_budget(self) -> int:
        """Candidates routed per vehicle and size, 0 = all."""
        return int(self.max_candidates_per_vehicle or 0)

    @property
    def threads(self) -> int:
        """Worker threads (``worker_threads``, 0 = one per core)."""
        import os

        return int(self.worker_threads) or (os.cpu_count() or 1)

    @property
    def trip_cap(self) -> int:
        """Trips-per-vehicle cap, 0 = none."""
        return int(self.max_trips_per_vehicle or 0)


@dataclass(frozen=True, slots=True)
class DispatcherSettings:
    """``[dispatcher]``: the dispatcher's name and its parameters.

    ``rtv`` holds the RTV's typed parameters (defaults unless ``name = "rtv"``); ``params``
    the keys given in the table besides ``name`` (read-only; a dispatcher added with
    ``dispatch.register`` reads its own from there).
    """

    name: str = setting("greedy", "greedy | rtv (or a dispatcher added with "
                        "sumo_ridepool.dispatch.register)")
    rtv: RTVParams = field(default_factory=RTVParams)
    params: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))


@dataclass(frozen=True)
class AnticipationSettings:
    """``[anticipation]``: the anticipatory techniques of the paper (§3); they need
    ``dispatcher.name = "rtv"``."""

    technique: str = setting("none", "none | rewards | artificial | both.",
                             check=_one_of(*TECHNIQUES), rule="one of " + ", ".join(TECHNIQUES))
    rate: str = setting(
        "gen_b", "Rate driving the technique (gen_b, rej_b, gen_s, rej_s, gen_pf, rej_pf, "
        "gen_h); artificial requests need a generation rate (gen_*).",
        check=lambda r: r.lower() in RATE_NAMES, rule="one of " + ", ".join(RATE_NAMES))
    node: str = setting("ln", "Rewards: rate taken at the last node (ln) or the idle node "
                        "(in) of a route.", check=_one_of(*NODES), rule="ln or in")
    theta: float = setting(0.0, "Rewards: Θ ($ per unit of rate); Θ = 0 reproduces the "
                           "baseline exactly.", check=_nonneg, rule=">= 0")
    gamma: float = setting(1.0 / 60.0, "Artificial requests: Γ, their rejection penalty is "
                           "Γ·p_KO.", check=lambda g: 0 <= g <= 1, rule="in [0, 1]")
    m: int = setting(50, "Artificial requests per epoch.", check=_nonneg, rule=">= 0")
    phi: float = setting(60.0, "Seconds between the artificial request times τ_i + k·φ "
                         "(k = 1..m).", check=_pos, rule="> 0")
    prune_k: int = setting(
        10, "With artificial requests, the RTV keeps only this many cheapest vehicles per "
        "request (the paper's tightened heuristic, §6.3.3); 0 keeps the dispatcher's own "
        "setting.", check=_nonneg, rule=">= 0")
    dest_window_epochs: int = setting(
        10, "Artificial destinations match the mean direct time of the real requests of this "
        "many recent epochs.", check=_at_least_one, rule=">= 1")
    dest_tolerance: float = setting(0.1, "Relative tolerance of that match when drawing a "
                                    "destination.", check=_pos, rule="> 0")
    reward_form: str = setting(
        "absolute", "Rewards (beyond the paper; absolute is the paper's and the default): "
        "absolute: c_A = c − Θ·R(node(π)); relative: c_A = c − Θ·(R(node(π)) − R(node(π_v))) "
        "with π_v the vehicle's current plan (steers instead of subsidising: keeping the "
        "plan's end node earns nothing); smoothed: R replaced by the rate summed over the "
        "nodes reachable within smooth_t seconds of the node (Σ_{w: t_V(u, w) ≤ smooth_t} "
        "R(w)), so that nearby alternatives differ.", check=_one_of(*REWARD_FORMS),
        rule="one of " + ", ".join(REWARD_FORMS))
    smooth_t: float = setting(300.0, "Reach (s) of the smoothed reward.", check=_nonneg,
                              rule=">= 0")
    adaptive: bool = setting(
        False, "Θ and Γ tuned online from the recent rejections (see "
        "sumo_ridepool.anticipation.adaptive.RejectionController): each epoch they are the "
        "configured value times the ratio of the rejection rate of the last "
        "adapt_window_epochs epochs to the run's rejection rate so far, clipped to [0, "
        "adapt_max]. The multiplier is about 1 on average over a run, so the weight moves to "
        "the periods with more rejections. No per-scenario target.")
    adapt_window_epochs: int = setting(10, "Epochs of the recent rejection rate.",
                                       check=_at_least_one, rule=">= 1")
    adapt_max: float = setting(4.0, "Largest multiplier of Θ / Γ.", check=lambda x: x >= 1,
                               rule=">= 1")
    counterfactual: bool = setting(
        False, "Diagnostics: each epoch also solve the same snapshot without the anticipation "
        "and record in epochs.parquet (d_cf_*) and summary.json (cf_*) how many plans, stop "
        "orders, vehicle choices and rejections differ and the reward's share of the "
        "objective (see sumo_ridepool.anticipation.counterfactual). The run's own decisions "
        "are unchanged; dispatch time roughly doubles.")
    alternatives: bool = setting(
        False, "Diagnostics: each epoch also enumerate, with a plain RTV, every feasible stop "
        "order of every (vehicle, trip) candidate and write each pool request's alternatives "
        "(feasible vehicles, trips, stop orders, distinct last nodes) to "
        "alternatives.parquet, with epoch means in epochs.parquet (d_alt_*) and run shares "
        "in summary.json (alt_*); see sumo_ridepool.anticipation.alternatives. The run's own "
        "decisions are unchanged; the enumeration runs in Python (slow on big fleets). For "
        "the baseline use technique = \"rewards\" with theta = 0 (bit for bit the baseline).")
    idle_reposition: bool = setting(
        False, "Beyond the paper (rewards only): the vehicles still idle after the assignment "
        "and the rebalancing are moved towards the nodes where a route ending there would "
        "earn the most reward, Θ·R(w) − p_O·t(v, w) (one vehicle per node, within "
        "reposition_max_s), instead of waiting where they are. The paper rewards only "
        "vehicles that take a trip, so an idle vehicle is never steered.")
    reposition_max_s: float = setting(600.0, "Largest travel time (s) of such a move.",
                                      check=_time_s,
                                      rule="in (0, 1e7] s")
    route_rewards: bool = setting(
        True, "Whether the rewards enter the routes and the ILP (the paper's technique; "
        "default). false with idle_reposition = true steers only the idle vehicles.")
    idle_objective: str = setting(
        "node", "\"node\" (default): each idle vehicle is worth Θ·R(w) at the node it waits "
        "at (one vehicle per node). \"coverage\": covering a node's demand is worth Θ·R(u) "
        "once (R per node: a zone rate is divided by the zone's node count); the idle "
        "vehicles are placed greedily where they cover the most uncovered demand within "
        "cover_s seconds, so they spread over the demand instead of gathering at its peak. "
        "Measured worse than \"node\" wherever tried (docs/fidelity.md §10, §13): covering a "
        "dense cluster once leaves its demand to one vehicle.",
        check=_one_of(*IDLE_OBJECTIVES), rule="one of " + ", ".join(IDLE_OBJECTIVES))
    cover_s: float = setting(300.0, "Reach (s) of a waiting vehicle for idle_objective = "
                             "\"coverage\".", check=_time_s,
                             rule="in (0, 1e7] s")
    value: str = setting(
        "rate", "What a node is worth to the rewards (routes at LN/IN and idle repositioning). "
        "\"rate\" (default, the paper): the rate R(node). \"deficit\" (beyond the paper, "
        "after Wallar et al. 2018): the supply-aware shortage. The nodes are grouped into regions "
        "(greedy cover, every node within deficit_zone_s of its region's centre); a region's "
        "demand over the next deficit_horizon_s seconds is Poisson with mean = its rate per "
        "second (the configured rate's per-node counts, averaged over about deficit_ema_epochs "
        "epochs) times the horizon; its supply = the idle vehicles there, the vehicles "
        "repositioning there and the vehicles whose plans end there before the horizon "
        "(weighted by the share of the horizon left). A vehicle added to a region with "
        "supply S is worth Θ times the requests it can expect to take, "
        "Σ_{j=1..κ} P(N ≥ κ·S + j) with κ = deficit_per_vehicle; at LN/IN the route reward "
        "is that worth at the route's node. Idle repositioning then solves one assignment of "
        "the idle vehicles to region slots (the k-th vehicle sent to a region is worth its "
        "k-th marginal), net of p_O·t, each vehicle may stay (worth its own marginal).",
        check=_one_of(*VALUES), rule="one of " + ", ".join(VALUES))
    deficit_horizon_s: float = setting(600.0, "value = \"deficit\": horizon (s) of the "
                                       "expected demand and supply.",
                                       check=_time_s, rule="in (0, 1e7] s")
    deficit_zone_s: float = setting(150.0, "value = \"deficit\": t_M (s) of the regions "
                                    "(every node within it of its centre).",
                                    check=_time_s, rule="in (0, 1e7] s")
    deficit_per_vehicle: int = setting(1, "value = \"deficit\": κ, the requests one vehicle "
                                       "is expected to take over the horizon.",
                                       check=_at_least_one, rule=">= 1")
    deficit_reach_s: float = setting(
        0.0, "value = \"deficit\" (issue 24): reach (s) of a vehicle's coverage. 0 "
        "(default): a vehicle counts only in its own region. > 0: a vehicle in region a "
        "also covers region b with weight w = 1 − t(a, b) / deficit_reach_s (centre to "
        "centre, pairs with w > 0), a region's supply is the weighted vehicles covering it, "
        "and a vehicle at a is worth Σ_b w(a, b) times b's marginal, so a move into a "
        "region that nearby vehicles already cover gains little.",
        check=_time_s_or_zero, rule="in [0, 1e7] s")
    deficit_min_worth: float = setting(
        0.01, "value = \"deficit\" (issue 24): region slots worth fewer requests than this "
        "are not offered to the idle vehicles (0.01, the default, was the fixed cut before).",
        check=lambda x: 0 < x <= 1, rule="in (0, 1]")
    deficit_ema_epochs: int = setting(10, "value = \"deficit\": memory (epochs) of the "
                                      "exponential average of the rate per second "
                                      "(weight 1/n to the newest epoch).",
                                      check=_at_least_one, rule=">= 1")
    commit_moves: bool = setting(
        False, "Idle repositioning: a vehicle still driving a move is valued at its target "
        "(its worth there minus p_O times the time left to reach it) and keeps it unless a "
        "new target gains more than hysteresis_usd; a vehicle that gets a trip drops it. "
        "false (default): a moving vehicle is idle at its position, as any other.")
    hysteresis_usd: float = setting(0.0, "With commit_moves: $ a new target must gain over "
                                    "keeping the current one.", check=_nonneg, rule=">= 0")
    move_budget_per_h: float = setting(
        0.0, "Idle repositioning: at most this many orders (moves and re-targets) per vehicle "
        "in any hour of simulated time; a vehicle at its budget stays (or keeps its move). "
        "0 (default): no budget.", check=_nonneg, rule=">= 0")
    reposition_min_idle_s: float = setting(
        0.0, "Idle repositioning with the supply-aware assignment (issue 24): a vehicle is "
        "given an order (a move, a re-target, a rejected origin) only once it has been idle "
        "(without stops) for this many seconds; before, it stays (or keeps its move) and "
        "counts as supply. 0 (default): any idle vehicle.", check=_time_s_or_zero,
        rule="in [0, 1e7] s")
    reposition_min_idle_scope: str = setting(
        "all", "Which orders reposition_min_idle_s holds back (issue 24, docs/fidelity.md "
        "§19.7). \"all\" (default): every order (moves, re-targets, rejected origins). "
        "\"anticipatory\": only the anticipatory targets; with joint_rebalance a vehicle idle "
        "for less than reposition_min_idle_s may still be sent to a rejected origin, as the "
        "plain rebalancer sends any idle vehicle.",
        check=_one_of(*MIN_IDLE_SCOPES), rule="one of " + ", ".join(MIN_IDLE_SCOPES))
    joint_rebalance: bool = setting(
        False, "Idle repositioning: the rebalancing to the origins rejected in this epoch "
        "(dispatcher.rebalance) and the anticipatory moves become one assignment of the idle "
        "vehicles (scipy's linear_sum_assignment) over both kinds of targets, in $: a rejected "
        "origin is worth Θ·rebalance_worth (at most one vehicle each, within "
        "rebalance_max_s), a repositioning target its value (within reposition_max_s), each "
        "net of p_O·t. false "
        "(default): the rebalancer first, then the anticipatory moves of the vehicles left.")
    rebalance_worth: float = setting(1.0, "With joint_rebalance: a rejected origin's worth in "
                                     "requests (times Θ gives $).", check=_nonneg,
                                     rule=">= 0")
    rebalance_max_s: float = setting(
        0.0, "With joint_rebalance (issue 24): largest travel time (s) of a move to a rejected "
        "origin; a rejected origin farther than this from an idle vehicle is not a target for "
        "it. 0 (default): any distance.", check=_time_s_or_zero,
        rule="in [0, 1e7] s")

    def check(self, where: Callable[[str], str]) -> None:
        """Rules tying two keys of the section."""
        if self.idle_objective == "coverage" and self.assigns_idle:
            msg = (f"{where('idle_objective')}: idle_objective = \"coverage\" cannot be "
                   "combined with value = \"deficit\", commit_moves, move_budget_per_h, "
                   "reposition_min_idle_s or joint_rebalance (they use the assignment of "
                   "idle_objective = \"node\")")
            raise ConfigError(msg)
        if self.rebalance_max_s > 0 and not self.joint_rebalance:
            msg = (f"{where('rebalance_max_s')}: rebalance_max_s = {self.rebalance_max_s:g} "
                   "needs joint_rebalance = true (it limits the moves to rejected origins of "
                   "the joint assignment; the plain rebalancer keeps any distance)")
            raise ConfigError(msg)
        if self.reposition_min_idle_scope != "all" and not self.joint_rebalance:
            msg = (f"{where('reposition_min_idle_scope')}: reposition_min_idle_scope = "
                   f"{self.reposition_min_idle_scope!r} needs joint_rebalance = true (without "
                   "it the plain rebalancer already sends any idle vehicle to the rejected "
                   "origins, and the scope would change nothing)")
            raise ConfigError(msg)
        if self.artificial and not self.rate.lower().startswith("gen"):
            msg = (f"{where('rate')}: anticipation.rate = {self.rate!r}: artificial requests "
                   "need a generation rate (gen_*)")
            raise ConfigError(msg)

    @property
    def assigns_idle(self) -> bool:
        """Whether idle repositioning uses the supply-aware assignment
        (:mod:`sumo_ridepool.anticipation.supply`) rather than today's per-node one."""
        return (self.value == "deficit" or self.commit_moves or self.move_budget_per_h > 0
                or self.joint_rebalance or self.reposition_min_idle_s > 0)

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
        """Validate an ``[anticipation]`` table (errors name ``source``).

        Raises
        ------
        ValueError
            Naming the key for unknown keys, wrong types or impossible values.
        """
        return _parse(cls, data, "anticipation", lambda _k: source)


_PF = ("gen_pf", "rej_pf")
_SMOOTH = ("gen_s", "rej_s")
_ZONED = ("gen_pf", "rej_pf", "gen_h")


@dataclass(frozen=True, slots=True)
class RatesSettings:
    """``[rates]``: parameters of the rate named by ``anticipation.rate``. A table may hold
    those of several rates (a sweep over the rate shares it); each field's ``rates``
    metadata lists the rates that take it."""

    psi: float = setting(1.0, "smooth rates: ψ of Gen_S/Rej_S = Σ_w R_B(w) / (ψ + t_V(u, w)), "
                         "in time_unit_s", rates=_SMOOTH, check=_pos, rule="> 0")
    time_unit_s: float = setting(1.0, "smooth rates: unit of t_V and ψ in seconds (1 = "
                                 "seconds, 60 = minutes)", rates=_SMOOTH, check=_pos,
                                 rule="> 0")
    eta: int = setting(100, "particle filter: particles per zone η", rates=_PF,
                       check=_at_least_one, rule=">= 1")
    sigma2: float = setting(0.05, "particle filter: perturbation variance σ²", rates=_PF,
                            check=_pos, rule="> 0")
    floor: float = setting(1e-6, "particle filter: lower bound ε > 0 of the particles",
                           rates=_PF, check=_pos, rule="> 0")
    init_high: float = setting(10.0, "particle filter: upper end of the uniform initial "
                               "particles", rates=_PF, check=_pos, rule="> 0")
    t_max: float = setting(150.0, "zones: t_M (s), every node reachable from its zone centre "
                           "within it", rates=_ZONED, check=_pos, rule="> 0")
    time_limit: float = setting(
        3600.0, "zones: HiGHS wall-clock safety net (s) of the zones ILP; hitting it makes the "
        "zones machine-dependent (warned); not part of the zones cache key", rates=_ZONED,
        check=_pos, rule="> 0")
    node_limit: int = setting(
        1000, "zones: HiGHS branch-and-bound node limit of the zones ILP, the deterministic "
        "budget (same zones on every machine); part of the cache key with the network and "
        "t_M", rates=_ZONED, check=_nonneg, rule=">= 0")
    zones_file: str = setting(
        "", "zones: node -> zone CSV of `python -m sumo_ridepool zones NET.net.xml` (columns "
        "node_id, zone[, center_node_id]), relative to the sidecar; '' = computed once per "
        "network and t_max and cached", rates=_ZONED)
    days: int = setting(9, "historical rate: |D|, the number of most recent past days "
                        "averaged", rates=("gen_h",), check=_at_least_one, rule=">= 1")
    start_time: float | None = setting(None, "historical rate: start of the first window (s); "
                                       "unset = first epoch's rate is 0", rates=("gen_h",))
    history_files: tuple[str, ...] = setting(
        (), "past days in the request-table format (required by gen_h), relative to the "
        "sidecar", rates=("gen_h",), rate_param=False)
    history_snap_max_m: float = setting(200.0, "max snapping distance of the past days' "
                                        "coordinates", rates=("gen_h",), check=_pos,
                                        rule="> 0", rate_param=False)

    def for_rate(self, rate: str) -> dict[str, Any]:
        """The parameters ``rate`` takes (those of the rate model, without the file keys)."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if rate.lower() in f.metadata["rates"] and f.metadata.get("rate_param", True)}


#: section name -> its class (``costs`` is :class:`~sumo_ridepool.costs.CostParams`)
SECTIONS: dict[str, type] = {
    "scenario": ScenarioSettings, "build": BuildSettings, "network": NetworkSettings,
    "fleet": FleetSettings, "requests": RequestSettings, "constraints": ConstraintSettings,
    "costs": CostParams, "dispatcher": DispatcherSettings,
    "anticipation": AnticipationSettings, "rates": RatesSettings, "sumo": SumoSettings,
}


# ---------------------------------------------------------------------------- validation
_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def _type_name(tp: Any) -> str:
    if tp is float:
        return "int or float"
    if isinstance(tp, UnionType) or typing.get_origin(tp) is typing.Union:
        return " or ".join(_type_name(a) for a in typing.get_args(tp) if a is not type(None))
    if typing.get_origin(tp) is tuple:
        return "list"
    return getattr(tp, "__name__", str(tp))


def _coerce(value: Any, tp: Any) -> tuple[bool, Any]:
    """``(ok, typed value)`` of a TOML value for the annotation ``tp``."""
    if isinstance(tp, UnionType) or typing.get_origin(tp) is typing.Union:
        if value is None:
            return True, None
        for arg in typing.get_args(tp):
            if arg is not type(None):
                ok, v = _coerce(value, arg)
                if ok:
                    return True, v
        return False, value
    if tp is bool:
        return isinstance(value, bool), value
    if isinstance(value, bool):
        return False, value
    if tp is float:
        return isinstance(value, (int, float)), float(value) if isinstance(
            value, (int, float)) else value
    if tp is int or tp is str:
        return isinstance(value, tp), value
    if typing.get_origin(tp) is tuple:
        ok = isinstance(value, (list, tuple))
        return ok, tuple(str(a) for a in value) if ok else value
    return True, value


def _check_value(name: str, f: Any, value: Any, where: str, given: Any = MISSING) -> None:
    """Finiteness, the field's check and the time bound of one setting ``name`` (errors show
    the value as ``given``)."""
    shown = value if given is MISSING else given
    if isinstance(value, float) and not math.isfinite(value):
        msg = f"{where}: {name} must be a finite number, got {shown!r}"
        raise ConfigError(msg)
    check = f.metadata.get("check")
    try:
        refused = check is not None and value is not None and not check(value)
    except ValueError as exc:  # a check that says why (sumo.extra_args)
        msg = f"{where}: {exc}"
        raise ConfigError(msg) from exc
    if refused:
        rule = f.metadata["rule"] or f.metadata["help"]
        msg = f"{where}: {name} = {shown!r} is not allowed ({rule})"
        raise ConfigError(msg)
    if name.endswith("_s") and isinstance(value, (int, float)) and value > MAX_TIME_S:
        msg = f"{where}: {name} = {shown!r} is more than {MAX_TIME_S:g} s"
        raise ConfigError(msg)


def _parse(cls: type, values: Mapping[str, Any], section: str,
           where: Callable[[str], str]) -> Any:
    """One section: unknown keys refused, every value typed and checked, defaults filled."""
    own = [f for f in fields(cls) if "help" in f.metadata]
    names = [f.name for f in own]
    unknown = sorted(set(values) - set(names))
    if unknown:
        msg = (f"{where(unknown[0])}: unknown key(s) "
               f"{', '.join(f'{section}.{k}' for k in unknown)}; known: {', '.join(names)}")
        raise ConfigError(msg)
    hints = _hints(cls)
    kwargs: dict[str, Any] = {}
    for f in own:
        value = values[f.name] if f.name in values else _default(f)
        ok, typed = _coerce(value, hints[f.name])
        if not ok:
            msg = (f"{where(f.name)}: {section}.{f.name} must be "
                   f"{_type_name(hints[f.name])}, got {value!r}")
            raise ConfigError(msg)
        _check_value(f"{section}.{f.name}", f, typed, where(f.name), value)
        kwargs[f.name] = typed
    obj = cls(**kwargs)
    if hasattr(obj, "check"):
        obj.check(where)
    return obj


def _check_fields(obj: Any, section: str, where: Callable[[str], str]) -> None:
    for f in fields(obj):
        if "help" in f.metadata:
            _check_value(f"{section}.{f.name}", f, getattr(obj, f.name), where(f.name))


def _default(f: Any) -> Any:
    if f.default is not MISSING:
        return copy.deepcopy(f.default)
    return f.default_factory()


def section_defaults(cls: type) -> dict[str, Any]:
    """``key -> default`` of a section (as the sidecar would write it)."""
    return {f.name: _default(f) for f in fields(cls) if "help" in f.metadata}


# ------------------------------------------------------------------------------ Settings
@dataclass(frozen=True, slots=True)
class Settings:
    """Every section of a scenario's validated settings (see the module docstring).

    Attributes
    ----------
    scenario, build, network, fleet, requests, constraints, costs, dispatcher, anticipation,
    rates, sumo
        One typed, frozen object per sidecar section (``costs`` is
        :class:`~sumo_ridepool.costs.CostParams`, ``dispatcher.rtv`` the RTV's
        :class:`RTVParams`).
    """

    scenario: ScenarioSettings = field(default_factory=ScenarioSettings)
    build: BuildSettings = field(default_factory=BuildSettings)
    network: NetworkSettings = field(default_factory=NetworkSettings)
    fleet: FleetSettings = field(default_factory=FleetSettings)
    requests: RequestSettings = field(default_factory=RequestSettings)
    constraints: ConstraintSettings = field(default_factory=ConstraintSettings)
    costs: CostParams = field(default_factory=CostParams)
    dispatcher: DispatcherSettings = field(default_factory=DispatcherSettings)
    anticipation: AnticipationSettings = field(default_factory=AnticipationSettings)
    rates: RatesSettings = field(default_factory=RatesSettings)
    sumo: SumoSettings = field(default_factory=SumoSettings)

    @property
    def technique(self) -> str:
        """``anticipation.technique`` (``"none"`` when off)."""
        return self.anticipation.technique

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "settings",
                     sources: Mapping[str, str] | None = None) -> Settings:
        """Validate ``{section: {key: value}}`` (a sidecar with its overrides) once.

        Parameters
        ----------
        data
            The parsed sidecar, ``--set`` values applied; missing keys take their defaults.
        source
            Where the settings come from (the sidecar file), named in every error.
        sources
            ``{"section.key": label}`` for settings given elsewhere (``--set ...``): their
            errors name that label instead of ``source``.

        Raises
        ------
        ConfigError
            Naming the file (or override) and the key.
        """
        labels = dict(sources or {})

        def where_in(section: str) -> Callable[[str], str]:
            return lambda key: labels.get(f"{section}.{key}", source)

        for section, values in data.items():
            if section not in SECTIONS:
                hits = [v for k, v in labels.items() if k.startswith(f"{section}.")]
                msg = (f"{hits[0] if hits else source}: unknown section [{section}]; known: "
                       f"{', '.join(SECTIONS)}")
                raise ConfigError(msg)
            if not isinstance(values, Mapping):
                msg = f"{source}: [{section}] must be a table"
                raise ConfigError(msg)
        parts: dict[str, Any] = {}
        for section, sec_cls in SECTIONS.items():
            values = data.get(section, {})
            if sec_cls is DispatcherSettings:
                parts[section] = _dispatcher(values, where_in(section))
            elif sec_cls is CostParams:
                parts[section] = _costs(values, where_in(section))
            else:
                parts[section] = _parse(sec_cls, values, section, where_in(section))
        st = cls(**parts)
        st._check(lambda name: labels.get(name, source))
        return st

    def _check(self, where: Callable[[str], str]) -> None:
        """Rules across sections (an error names where either setting was given)."""
        c, sc = self.constraints, self.scenario

        def fail(key: str, other: str, text: str) -> None:
            at, alt = where(key), where(other)
            if alt.startswith("--set") and not at.startswith("--set"):
                at = alt
            msg = f"{at}: {key} {text}"
            raise ConfigError(msg)

        if c.omega_d_s < c.omega_w_s:
            fail("constraints.omega_d_s", "constraints.omega_w_s",
                 f"({_num(c.omega_d_s)}) must be >= omega_w_s ({_num(c.omega_w_s)})")
        if sc.horizon_s < 1:
            fail("scenario.horizon_s", "scenario.horizon_s",
                 f"= {_num(sc.horizon_s)!r} must be at least 1 s")
        if c.delta_s < 1:
            fail("constraints.delta_s", "constraints.delta_s",
                 f"= {_num(c.delta_s)!r} must be at least SUMO's step length (1 s)")
        if c.delta_s > sc.horizon_s:
            fail("constraints.delta_s", "scenario.horizon_s",
                 f"= {_num(c.delta_s)!r} is longer than scenario.horizon_s "
                 f"({_num(sc.horizon_s)}): no epoch would dispatch the requests")
        if c.pickup_slack_s >= c.omega_w_s:
            fail("constraints.pickup_slack_s", "constraints.omega_w_s",
                 f"= {_num(c.pickup_slack_s)!r} must be less than omega_w_s "
                 f"({_num(c.omega_w_s)}): no pickup would be feasible")
        if c.dwell_s > c.omega_d_s:
            fail("constraints.dwell_s", "constraints.omega_d_s",
                 f"= {_num(c.dwell_s)!r} must not exceed omega_d_s ({_num(c.omega_d_s)})")
        technique, name = self.anticipation.technique, self.dispatcher.name
        if technique != "none" and name != "rtv":
            fail("anticipation.technique", "dispatcher.name",
                 f"= {technique!r} needs dispatcher.name = 'rtv' (got {name!r})")
        if (technique != "none" and self.anticipation.rate.lower() == "gen_h"
                and not self.rates.history_files):
            fail("rates.history_files", "anticipation.rate",
                 "is empty: rate gen_h needs rates.history_files (past days)")


def _num(x: float) -> float | int:
    """``x`` as the user wrote it: an integral float prints as an int (in messages)."""
    return int(x) if isinstance(x, float) and x.is_integer() else x


def _dispatcher(values: Mapping[str, Any], where: Callable[[str], str]) -> DispatcherSettings:
    name = values.get("name", "greedy")
    if not isinstance(name, str) or isinstance(name, bool):
        msg = f"{where('name')}: dispatcher.name must be str, got {name!r}"
        raise ConfigError(msg)
    params = {k: v for k, v in values.items() if k != "name"}
    from .dispatch.base import available  # the registry (plug-ins may add dispatchers)

    known = available()
    if name not in known:
        msg = (f"{where('name')}: dispatcher.name = {name!r}: unknown dispatcher {name!r}; "
               f"choose one of {', '.join(known)}")
        raise ConfigError(msg)
    rtv = RTVParams()
    if name == "rtv":
        rtv = _parse(RTVParams, params, "dispatcher", where)
    elif name == "greedy" and params:
        key = sorted(params)[0]
        msg = (f"{where(key)}: dispatcher 'greedy' takes no parameters, got "
               f"{', '.join(f'dispatcher.{k}' for k in sorted(params))}")
        raise ConfigError(msg)
    return DispatcherSettings(name=name, rtv=rtv, params=MappingProxyType(dict(params)))


def _costs(values: Mapping[str, Any], where: Callable[[str], str]) -> CostParams:
    return _parse(CostParams, values, "costs", where)
