"""Why a request was rejected, decided where it happens in the RTV procedure.

Every rejected (real) request of an epoch gets exactly one reason, the first of this list
that applies:

``no_vehicle_in_reach``
    No vehicle (after its fixed next stops) can reach the origin by the latest pickup time
    (``Ω_w``) and still drop off in time, or none has enough seats (the RV prefilter).
``no_feasible_vehicle``
    Vehicles were in reach, but none has a feasible route serving the request together with
    its current passengers and fixed stops (capacity or ``Ω_w``/``Ω_d`` of someone on board).
``serving_costs_more_than_penalty``
    Feasible vehicles existed, but every trip holding the request costs more than rejecting
    it (reduced cost ≥ 0: the Eq. 6 cost exceeds the ILP's rejection penalty, ``costs.ilp_p_ko``
    or ``p_KO``).
    ``gap_usd`` = the cheapest single trip's cost minus the penalty.
``column_budget``
    Its trips existed but were cut by the deterministic per-vehicle column budget
    (``ilp_max_columns_per_vehicle``) before the ILP.
``solver_fallback`` / ``solver_time_limit`` / ``solver_node_limit``
    The ILP did not prove optimality this epoch (no incumbent: the greedy warm start was
    used; or it stopped at the wall-clock safety net or the node limit) and its best
    solution leaves the request out.
``pruned_k_cheapest``
    The ILP was optimal, but the request's kept vehicles (the ``k`` cheapest,
    ``max_vehicles_per_request``) all serve other trips while a feasible vehicle removed by
    that pruning stays without a new trip.
``ilp_preferred_others``
    The ILP was optimal and serving the request would cost more than what it chose.
    ``gap_usd`` = min over the request's ILP columns of (that column's reduced cost − the
    reduced cost of what its vehicle does in the solution); ≥ 0 up to the MIP gap when the
    swap displaces nobody else.

The dispatcher returns them in :attr:`~sumo_ridepool.model.DispatchResult.reasons` and
``reason_gap_usd``; the simulation writes them to ``requests.parquet`` (``reason``,
``reason_gap_usd``) and counts them in ``summary.json`` (``rejected_by_reason``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .epoch import Epoch
from .ilp import Columns
from .routing import Routed

REASONS = (
    "no_vehicle_in_reach",
    "no_feasible_vehicle",
    "serving_costs_more_than_penalty",
    "column_budget",
    "solver_fallback",
    "solver_time_limit",
    "solver_node_limit",
    "pruned_k_cheapest",
    "ilp_preferred_others",
)


@dataclass(frozen=True)
class RVCounts:
    """Per pool request: what the RV stage found.

    Attributes
    ----------
    reachable
        Vehicles passing the prefilter (reach, seats, windows), ``(n_pool,)``.
    feasible
        Vehicles with a feasible single-request route, ``(n_pool,)``.
    pruned_veh, pruned_q
        Feasible ``(vehicle, request)`` pairs removed by the k-cheapest pruning.
    single_cost
        Cheapest feasible single-request trip cost (Eq. 6, before the penalty), ``inf``
        where there is none, ``(n_pool,)``.
    """

    reachable: np.ndarray
    feasible: np.ndarray
    pruned_veh: np.ndarray
    pruned_q: np.ndarray
    single_cost: np.ndarray


@dataclass(frozen=True)
class SolveOutcome:
    """How the epoch's ILP ended (from the solver's stats) and which columns it saw."""

    fallback: bool
    time_limit: bool
    node_limit: bool
    in_ilp: np.ndarray  # indices of ``cols`` given to the ILP

    @classmethod
    def from_stats(cls, stats: dict, in_ilp: np.ndarray) -> SolveOutcome:
        """Read the ``ilp_*`` counters of :func:`~sumo_ridepool.dispatch.rtv.ilp.solve`."""
        return cls(fallback=bool(stats.get("ilp_fallback", 0)),
                   time_limit=bool(stats.get("ilp_time_limit_hits", 0)),
                   node_limit=bool(stats.get("ilp_node_limit_hits", 0)),
                   in_ilp=np.asarray(in_ilp, dtype=np.int64))


def rv_counts(ep: Epoch, routed_q: np.ndarray, routed: Routed, feas: np.ndarray,
              kept_idx: np.ndarray, base_tot: np.ndarray, *,
              unrouted: tuple[np.ndarray, np.ndarray] | None = None,
              cand_q: np.ndarray | None = None) -> RVCounts:
    """Per-request counts of the RV stage (see :func:`~.rv.rv_edges`).

    Parameters
    ----------
    ep
        The epoch.
    routed_q
        Request of every routed prefilter pair.
    routed
        The routed prefilter pairs.
    feas
        Indices into ``routed`` with a feasible route.
    kept_idx
        Indices into ``routed`` kept after pruning.
    base_tot
        Each vehicle's cost of its base plan.
    unrouted
        ``(veh, q)`` of the pairs the reach bound left unrouted (feasible, and pruned).
    cand_q
        Request of every prefilter pair (default: ``routed_q``, nothing unrouted).
    """
    nq = ep.n_pool
    z = np.zeros(0, dtype=np.int64)
    u_veh, u_q = unrouted if unrouted is not None else (z, z)
    reachable = np.bincount(routed_q if cand_q is None else cand_q, minlength=nq)[:nq]
    fq = routed.req[feas]
    feasible = np.bincount(np.r_[fq, u_q].astype(np.int64), minlength=nq)[:nq]
    single = np.full(nq, np.inf)
    if len(feas):
        np.minimum.at(single, fq, routed.tot[feas] - base_tot[routed.veh[feas]])
    pruned = np.setdiff1d(feas, kept_idx, assume_unique=True)
    return RVCounts(reachable=reachable, feasible=feasible,
                    pruned_veh=np.r_[routed.veh[pruned], u_veh].astype(np.int64),
                    pruned_q=np.r_[routed.req[pruned], u_q].astype(np.int64), single_cost=single)


def explain(ep: Epoch, counts: RVCounts, cols: Columns, chosen: np.ndarray,
            outcome: SolveOutcome, rejected_q: list[int]) -> tuple[dict[int, str],
                                                                   dict[int, float]]:
    """Reason (and cost gap in $) of every rejected pool request.

    Parameters
    ----------
    ep
        The epoch.
    counts
        The RV stage's per-request counts.
    cols
        Every ILP column (before the column budget).
    chosen
        Chosen columns (bool over ``cols``).
    outcome
        How the ILP ended and which columns it was given.
    rejected_q
        Pool indices of the rejected real requests.

    Returns
    -------
    reasons, gaps
        ``request id -> reason`` (one of :data:`REASONS`) and ``request id -> gap_usd``
        (only for the reasons that define one).
    """
    reasons: dict[int, str] = {}
    gaps: dict[int, float] = {}
    if not rejected_q:
        return reasons, gaps
    nq = ep.n_pool
    ncol = len(cols)
    sizes = np.diff(cols.ptr)
    col_of = np.repeat(np.arange(ncol, dtype=np.int64), sizes)  # column of each cols.req entry
    in_ilp = np.zeros(ncol, dtype=bool)
    in_ilp[outcome.in_ilp] = True
    # reduced cost of what each vehicle does in the solution (0: its base plan)
    veh_red = np.zeros(ep.n_vehicles)
    busy = np.zeros(ep.n_vehicles, dtype=bool)
    ch = np.flatnonzero(chosen)
    veh_red[cols.veh[ch]] = cols.cost[ch]
    busy[cols.veh[ch]] = True
    has_col = np.zeros(nq, dtype=bool)
    has_col[cols.req] = True
    has_ilp_col = np.zeros(nq, dtype=bool)
    has_ilp_col[cols.req[in_ilp[col_of]]] = True
    # best local swap per request over its ILP columns
    swap = np.full(nq, np.inf)
    if ncol:
        m = in_ilp[col_of]
        np.minimum.at(swap, cols.req[m], (cols.cost - veh_red[cols.veh])[col_of[m]])
    free_pruned = np.zeros(nq, dtype=bool)
    if len(counts.pruned_q):
        idle = ~busy[counts.pruned_veh]
        free_pruned[counts.pruned_q[idle]] = True
    for q in rejected_q:
        rid = ep.pool[q]
        if counts.reachable[q] == 0:
            reasons[rid] = "no_vehicle_in_reach"
        elif counts.feasible[q] == 0:
            reasons[rid] = "no_feasible_vehicle"
        elif not has_col[q]:
            reasons[rid] = "serving_costs_more_than_penalty"
            gaps[rid] = float(counts.single_cost[q] - ep.arrays.pool.penalty[q])
        elif not has_ilp_col[q]:
            reasons[rid] = "column_budget"
        elif outcome.fallback:
            reasons[rid] = "solver_fallback"
        elif outcome.time_limit:
            reasons[rid] = "solver_time_limit"
        elif outcome.node_limit:
            reasons[rid] = "solver_node_limit"
        elif free_pruned[q]:
            reasons[rid] = "pruned_k_cheapest"
        else:
            reasons[rid] = "ilp_preferred_others"
            gaps[rid] = float(swap[q])
    return reasons, gaps
