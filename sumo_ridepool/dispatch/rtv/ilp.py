"""The assignment ILP: at most one trip per vehicle, every request in at most one chosen trip.

With ``x_j`` the binary of candidate ``j`` (vehicle ``v_j``, trip ``T_j``, cost ``c_j``) and
``p_r`` the rejection penalty of request ``r``, the paper's objective
``sum_j c_j x_j + sum_r p_r (1 - sum_{j: r in T_j} x_j)`` equals, up to the constant
``sum_r p_r``, ``sum_j (c_j - sum_{r in T_j} p_r) x_j``: the model needs no rejection variables.
Not choosing any trip of a vehicle is its empty trip (cost 0), so ``x = 0`` is feasible and
the model is never infeasible. Candidates with a reduced cost ``>= 0`` can never lower the
objective and are left out by the caller.

Solvers: ``"highs"`` builds the model directly with highspy's API (numpy arrays, no Python
loop per variable) and warm-starts it with ``setSolution``; ``"pulp-highs"`` uses
``pulp.HiGHS`` (no warm start in pulp); ``"cbc"`` uses ``pulp.COIN_CMD`` (:func:`cbc_binary`) with
``warmStart``. On a time-out the incumbent is used; with no incumbent (or any solver error) the
caller's fallback (the greedy assignment) is returned. Nothing here raises.

Deterministic budgets: ``max_nodes`` bounds HiGHS's branch-and-bound (single thread, fixed
seed: the same model gives the same answer on any machine load); the wall-clock
``time_limit_s`` is a safety net only, and every solve that hits it is counted
(``ilp_time_limit_hits``), as is every fallback (``ilp_fallbacks``). :func:`prune_dominated`
removes columns that can never be needed (exact).
"""

from __future__ import annotations

import logging
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from ...highs import silence_banner
from ._jit import njit, pure
from .sorting import lexsort

log = logging.getLogger(__name__)


@dataclass
class Columns:
    """ILP columns: candidate ``j`` = vehicle ``veh[j]``, requests ``req[ptr[j]:ptr[j+1]]``."""

    veh: np.ndarray
    ptr: np.ndarray
    req: np.ndarray
    cost: np.ndarray  # reduced cost: trip cost - penalties of its requests
    #: the solver is given ``cost * scale`` (a power of two, exact; :func:`tie_break`);
    #: objectives and bounds are reported in ``cost``
    scale: float = 1.0

    def __len__(self) -> int:
        return len(self.veh)


@dataclass
class Solution:
    """Chosen columns and what happened."""

    chosen: np.ndarray
    objective: float
    stats: dict[str, float | int | str] = field(default_factory=dict)
    #: the warm start the solve began from (``ilp_warm_objective`` is its objective), so a
    #: caller that solved perturbed costs (:func:`tie_break`) can report it in true costs
    warm: np.ndarray | None = None



def cbc_binary() -> str:
    """The CBC executable for ``pulp.COIN_CMD`` (PuLP's supported CBC interface; its
    ``PULP_CBC_CMD`` is deprecated for PuLP 4.0): ``cbc`` on the PATH (``pip install
    'pulp[cbc]'`` provides one), else the binary PuLP 3 bundles.

    Raises
    ------
    ToolError
        If there is neither.
    """
    import shutil

    found = shutil.which("cbc")
    if found:
        return found
    from pulp.apis import coin_api

    bundled = getattr(coin_api, "pulp_cbc_path", None)
    if bundled and os.path.isfile(bundled) and os.access(bundled, os.X_OK):
        return str(bundled)
    from ...errors import ToolError

    msg = "dispatcher solver 'cbc' needs the CBC binary: pip install 'pulp[cbc]' (or use highs)"
    raise ToolError(msg)


def objective(cols: Columns, x: np.ndarray) -> float:
    """Reduced objective of a 0/1 vector (:func:`total_cost` of the columns' costs)."""
    return total_cost(cols.cost, x)


def total_cost(cost: np.ndarray, x: np.ndarray) -> float:
    """The exactly rounded sum of ``cost`` where the 0/1 vector ``x`` is 1.

    Not ``np.dot``: OpenBLAS splits a long dot product over as many threads as it sees cores,
    so its last bit depended on the machine's core count (the same solution's objective
    differed by 1 ulp under ``taskset -c 0``), and these objectives choose warm starts at near
    ties. ``math.fsum`` is correctly rounded: the same on every machine, in any order."""
    return math.fsum(cost[np.asarray(x, dtype=bool)].tolist())


@njit
def _greedy_pack(order, cost, veh, ptr, req, n_veh, n_req, x):
    vfree = np.ones(n_veh, dtype=np.bool_)
    rfree = np.ones(n_req, dtype=np.bool_)
    for j in order:
        if cost[j] >= 0:
            break
        v = veh[j]
        if not vfree[v]:
            continue
        ok = True
        for i in range(ptr[j], ptr[j + 1]):
            if not rfree[req[i]]:
                ok = False
                break
        if not ok:
            continue
        x[j] = True
        vfree[v] = False
        for i in range(ptr[j], ptr[j + 1]):
            rfree[req[i]] = False


def greedy(cols: Columns, n_veh: int, n_req: int, *, compiled: bool = True) -> np.ndarray:
    """Greedy packing: cheapest reduced cost first (ties by column index)."""
    x = np.zeros(len(cols), dtype=np.bool_)
    if len(cols) == 0:
        return x
    fn = _greedy_pack if compiled else pure(_greedy_pack)
    order = np.lexsort((np.arange(len(cols)), cols.cost)).astype(np.int64)
    fn(order, np.ascontiguousarray(cols.cost, dtype=np.float64),
       np.ascontiguousarray(cols.veh, dtype=np.int64), np.ascontiguousarray(cols.ptr, np.int64),
       np.ascontiguousarray(cols.req, dtype=np.int64), int(n_veh), int(n_req), x)
    return x


@njit
def _dominated(veh, size, pad, cost, order, grp_lo, grp_hi, out):
    """``out[j]`` = some column of the same vehicle with a proper subset of ``j``'s requests
    costs at most ``cost[j]``. ``pad``: requests padded with -1, rows sorted by ``order``
    within groups ``(vehicle, size)`` whose row range (in ``order``) is ``grp_lo/hi[j, s]``."""
    n, w = pad.shape
    sub = np.empty(w, dtype=np.int64)
    for j in range(n):
        m = size[j]
        if m < 2:
            continue
        for mask in range(1, (1 << m) - 1):
            k = 0
            for i in range(m):
                if mask & (1 << i):
                    sub[k] = pad[j, i]
                    k += 1
            lo = grp_lo[j, k]
            hi = grp_hi[j, k]
            found = -1
            while lo < hi:
                mid = (lo + hi) // 2
                r = order[mid]
                c = 0
                for i in range(k):
                    if pad[r, i] < sub[i]:
                        c = -1
                        break
                    if pad[r, i] > sub[i]:
                        c = 1
                        break
                if c == 0:
                    found = r
                    break
                if c < 0:
                    lo = mid + 1
                else:
                    hi = mid
            if found >= 0 and cost[found] <= cost[j]:
                out[j] = True
                break


def prune_dominated(cols: Columns, *, compiled: bool = True) -> np.ndarray:
    """Indices of the columns to keep: those no cheaper-or-equal sub-trip of the same vehicle
    dominates (replacing a dominated column by its dominating one keeps any packing feasible
    and no costlier, so the ILP optimum is unchanged)."""
    n = len(cols)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    sizes = (cols.ptr[1:] - cols.ptr[:-1]).astype(np.int64)
    w = int(sizes.max())
    pad = np.full((n, w), -1, dtype=np.int64)
    col_idx = np.repeat(np.arange(n), sizes)
    pos = np.arange(len(cols.req)) - np.repeat(cols.ptr[:-1], sizes)
    pad[col_idx, pos] = cols.req
    order = lexsort((*tuple(pad[:, i] for i in range(w - 1, -1, -1)), sizes, cols.veh))
    # group (vehicle, size) ranges in `order`, looked up for every (column, subset size)
    key = cols.veh[order] * (w + 1) + sizes[order]
    want = cols.veh[:, None] * (w + 1) + np.arange(w + 1)[None, :]
    grp_lo = np.searchsorted(key, want, side="left").astype(np.int64)
    grp_hi = np.searchsorted(key, want, side="right").astype(np.int64)
    out = np.zeros(n, dtype=np.bool_)
    fn = _dominated if compiled else pure(_dominated)
    fn(np.ascontiguousarray(cols.veh, dtype=np.int64), sizes, pad,
       np.ascontiguousarray(cols.cost, dtype=np.float64), order.astype(np.int64), grp_lo,
       grp_hi, out)
    return np.flatnonzero(~out)


def column_budget(cols: Columns, x0: np.ndarray, k: int) -> np.ndarray:
    """Indices (sorted) of each vehicle's ``k`` columns of lowest reduced cost (ties: index),
    plus the columns chosen by ``x0`` (so the warm start stays feasible). ``k = 0``: all."""
    n = len(cols)
    if k <= 0 or n == 0:
        return np.arange(n)
    order = lexsort((cols.cost, cols.veh))
    g = cols.veh[order]
    starts = np.flatnonzero(np.r_[True, g[1:] != g[:-1]])
    rank = np.arange(n) - np.repeat(starts, np.diff(np.r_[starts, n]))
    keep = np.zeros(n, dtype=bool)
    keep[order[rank < k]] = True
    keep |= np.asarray(x0, dtype=bool)
    return np.flatnonzero(keep)


def _splitmix64(x: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser, elementwise on ``uint64`` (wraps modulo 2**64)."""
    z = x + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def column_keys(cols: Columns) -> np.ndarray:
    """A pseudo-random number in ``[0, 1)`` per column, a function of its vehicle and its
    set of requests only (not of the column's position or its requests' order); a column
    that repeats an earlier one (same vehicle and requests) also mixes in how many came
    before it in column order (an order the components keep)."""
    n = len(cols)
    if n == 0:
        return np.zeros(0)
    sizes = (cols.ptr[1:] - cols.ptr[:-1]).astype(np.int64)
    w = max(int(sizes.max()), 1)
    pad = np.zeros((n, w), dtype=np.uint64)  # 0: no request (requests are stored + 1)
    pos = np.arange(len(cols.req)) - np.repeat(cols.ptr[:-1], sizes)
    pad[np.repeat(np.arange(n), sizes), pos] = cols.req.astype(np.uint64) + np.uint64(1)
    pad = np.sort(pad, axis=1)
    h = _splitmix64(cols.veh.astype(np.uint64))
    for i in range(w):  # only the requests (not the padding: the widest trip is the model's)
        h = np.where(pad[:, i] > 0, _splitmix64(h ^ pad[:, i]), h)
    # duplicates (the same vehicle and requests twice): the k-th in column order mixes in k
    _, inv, count = np.unique(h, return_inverse=True, return_counts=True)
    if count.max() > 1:
        order = np.lexsort((np.arange(n), inv))
        first = np.concatenate(([0], np.cumsum(count)[:-1]))
        rank = np.empty(n, dtype=np.int64)
        rank[order] = np.arange(n) - np.repeat(first, count)
        dup = rank > 0
        h[dup] = _splitmix64(h[dup] ^ rank[dup].astype(np.uint64))
    return (h >> np.uint64(11)).astype(np.float64) * 2.0**-53


def tie_break(cols: Columns, *, resolution: float = 1e-4, step: float = 1e-2) -> Columns:
    """The columns with a canonical perturbation of their costs, and the objective scale
    to give the solver, so that exact ties (an integer-second matrix) have one optimum.

    Column ``j`` costs ``c_j + eps * u_j`` with ``u_j`` in ``[0, 1)`` from
    :func:`column_keys` (its vehicle and requests, the same whatever the enumeration order
    or the component it is solved in) and ``eps = resolution / K``, ``K`` the most
    columns a packing can hold (the fewer of the model's vehicles and requests). A
    packing's perturbation is below ``resolution``, so two packings whose costs differ by
    more than ``resolution`` keep their order; exact ties are decided by the ``u``. HiGHS
    ignores objective differences below its absolute tolerances (with a non-integral
    objective its cutoff is the incumbent minus ``mip_feasibility_tolerance``, 1e-6, and
    it stops at ``mip_abs_gap``, 1e-6), which ``eps`` would fall under: the costs are
    therefore given to the solver multiplied by ``scale`` (:attr:`Columns.scale`, kept by
    :func:`take`), the power of two (exact in floating point) with ``eps * scale >=
    step``. The perturbation must be applied to the whole model before it is decomposed
    (``K`` and hence ``eps`` are the whole model's).

    What it promises: the two paths see one perturbed model whose optimum is unique unless
    two packings' ``u`` sums agree to within HiGHS's tolerances (a chance of the order of
    ``1e-6 / step`` per tie), so they return the same assignment wherever HiGHS proves
    optimality, i.e. with ``mip_rel_gap = 0`` and no node or time limit reached. With a
    gap ``g > 0`` HiGHS may stop at any packing within ``g |objective|`` of the bound
    (far more than ``resolution``), and the single ILP and the components (each stopped
    within ``g`` of its own bound) can stop at different ones.

    Returns
    -------
    Columns
        The perturbed columns (same vehicles and requests), with their ``scale``.
    """
    n = len(cols)
    if n == 0:
        return cols
    k = max(1, min(len(np.unique(cols.veh)), len(np.unique(cols.req))))
    eps = float(resolution) / k
    cost = np.asarray(cols.cost, dtype=np.float64) + eps * column_keys(cols)
    scale = 2.0 ** max(0, math.ceil(math.log2(step / eps)))
    return Columns(cols.veh, cols.ptr, cols.req, cost, scale)


def take(cols: Columns, idx: np.ndarray) -> Columns:
    """The columns ``idx`` (in that order)."""
    from .routing import _gather

    sizes = cols.ptr[idx + 1] - cols.ptr[idx]
    return Columns(cols.veh[idx], np.concatenate(([0], np.cumsum(sizes))).astype(np.int64),
                   _gather(cols.req, cols.ptr[idx], sizes), cols.cost[idx], cols.scale)


def _matrix(cols: Columns, n_veh: int) -> tuple[np.ndarray, np.ndarray, int]:
    """CSC start/index over rows ``[vehicles..., requests...]`` (only rows that are used)."""
    used_v, vrow = np.unique(cols.veh, return_inverse=True)
    used_r, rrow = np.unique(cols.req, return_inverse=True)
    nv = len(used_v)
    sizes = cols.ptr[1:] - cols.ptr[:-1]
    start = np.concatenate(([0], np.cumsum(sizes + 1))).astype(np.int32)
    index = np.empty(int(start[-1]), dtype=np.int32)
    is_v = np.zeros(len(index), dtype=bool)
    is_v[start[:-1]] = True
    index[is_v] = vrow
    index[~is_v] = nv + rrow
    return start, index, nv + len(used_r)


def solve(
    cols: Columns,
    n_veh: int,
    n_req: int,
    x0: np.ndarray,
    *,
    solver: str = "highs",
    time_limit_s: float = 60.0,
    mip_rel_gap: float = 1e-4,
    seed: int = 0,
    presolve: bool = False,
    max_nodes: int = 0,
) -> Solution:
    """Solve the ILP; ``x0`` (feasible) is the warm start and the fallback. The solver is
    given the costs times ``cols.scale`` (:func:`tie_break`); objectives and bounds are
    reported unscaled.

    Returns
    -------
    Solution
        ``stats`` has ``ilp_solver``, ``ilp_status``, ``ilp_gap``, ``ilp_objective``,
        ``ilp_fallback`` (1 if ``x0`` was returned without an incumbent), ``ilp_vars``,
        ``ilp_rows``, ``ilp_nnz``, ``t_ilp_build_s``, ``t_ilp_solve_s`` and the budget
        counters ``ilp_time_limit_hits``, ``ilp_node_limit_hits``, ``ilp_fallbacks`` (0/1).
    """
    n = len(cols)
    obj0 = objective(cols, x0)
    stats: dict[str, float | int | str] = {
        "ilp_solver": solver, "ilp_vars": n, "ilp_rows": 0, "ilp_nnz": 0,
        "ilp_status": "empty", "ilp_gap": 0.0, "ilp_objective": obj0, "ilp_fallback": 0,
        "t_ilp_build_s": 0.0, "t_ilp_solve_s": 0.0, "ilp_warm_objective": obj0,
        "ilp_time_limit_hits": 0, "ilp_node_limit_hits": 0, "ilp_fallbacks": 0,
    }
    if n == 0:
        return Solution(x0.astype(bool), obj0, stats, warm=x0)
    try:
        if solver == "highs":
            x, obj = _solve_highs(cols, n_veh, x0, time_limit_s, mip_rel_gap, seed, presolve,
                                  max_nodes, stats)
        else:
            x, obj = _solve_pulp(cols, x0, solver, time_limit_s, mip_rel_gap, stats)
    except Exception as exc:  # noqa: BLE001 - never abort the run
        log.warning("ILP solver %s failed (%s); using the greedy assignment", solver, exc)
        stats["ilp_status"] = f"error: {type(exc).__name__}"
        x, obj = None, None
    status = str(stats["ilp_status"])
    stats["ilp_time_limit_hits"] = int(status.lower().startswith("time limit"))
    if x is None:
        stats["ilp_fallback"] = stats["ilp_fallbacks"] = 1
        stats["ilp_objective"] = obj0
        return Solution(x0.astype(bool), obj0, stats, warm=x0)
    # the solver's answer must be a valid packing no worse than the warm start
    if not _valid(cols, x, n_veh, n_req):
        log.warning("ILP solution is not a valid packing; using the fallback")
        stats["ilp_fallback"] = stats["ilp_fallbacks"] = 1
        x, obj = x0.astype(bool), obj0
    elif obj > obj0 + 1e-9:
        x, obj = x0.astype(bool), obj0
    stats["ilp_objective"] = obj
    return Solution(x, obj, stats, warm=x0)


def _valid(cols: Columns, x: np.ndarray, n_veh: int, n_req: int) -> bool:
    sel = np.flatnonzero(x)
    if np.bincount(cols.veh[sel], minlength=n_veh).max(initial=0) > 1:
        return False
    sizes = cols.ptr[sel + 1] - cols.ptr[sel]
    from .routing import _gather

    rs = _gather(cols.req, cols.ptr[sel], sizes)
    return np.bincount(rs, minlength=n_req).max(initial=0) <= 1


def _solve_highs(cols, n_veh, x0, time_limit_s, gap, seed, presolve, max_nodes, stats):
    import highspy

    scale = float(cols.scale)
    t0 = time.perf_counter()
    start, index, nrows = _matrix(cols, n_veh)
    n = len(cols)
    silence_banner()
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("time_limit", float(time_limit_s))
    if max_nodes:
        h.setOptionValue("mip_max_nodes", int(max_nodes))
    h.setOptionValue("mip_rel_gap", float(gap))
    h.setOptionValue("random_seed", int(seed) % (2**31 - 1))
    h.setOptionValue("threads", 1)
    h.setOptionValue("presolve", "on" if presolve else "off")
    lp = highspy.HighsLp()
    lp.num_col_ = n
    lp.num_row_ = nrows
    lp.col_cost_ = np.ascontiguousarray(cols.cost, dtype=np.float64) * scale
    lp.col_lower_ = np.zeros(n)
    lp.col_upper_ = np.ones(n)
    lp.row_lower_ = np.full(nrows, -highspy.kHighsInf)
    lp.row_upper_ = np.ones(nrows)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = start
    lp.a_matrix_.index_ = index
    lp.a_matrix_.value_ = np.ones(len(index))
    lp.integrality_ = [highspy.HighsVarType.kInteger] * n
    h.passModel(lp)
    sol = highspy.HighsSolution()
    sol.col_value = x0.astype(np.float64).tolist()
    sol.value_valid = True
    h.setSolution(sol)
    t1 = time.perf_counter()
    # HiGHS keeps one global task scheduler per process, sized by the first solve; a later
    # model with another ``threads`` value (e.g. after the zones ILP) then ends "Not Set".
    highspy.Highs.resetGlobalScheduler(True)
    h.run()
    t2 = time.perf_counter()
    status = h.modelStatusToString(h.getModelStatus())
    info = h.getInfo()
    stats.update(ilp_rows=nrows, ilp_nnz=len(index), ilp_status=status,
                 ilp_gap=float(info.mip_gap), ilp_bound=float(info.mip_dual_bound) / scale,
                 t_ilp_build_s=t1 - t0, t_ilp_solve_s=t2 - t1,
                 ilp_nodes=int(info.mip_node_count),
                 ilp_node_limit_hits=int(max_nodes > 0 and info.mip_node_count >= max_nodes))
    if info.primal_solution_status != 2:  # no feasible incumbent
        return None, None
    x = np.asarray(h.getSolution().col_value) > 0.5
    return x, objective(cols, x)


def _solve_pulp(cols, x0, solver, time_limit_s, gap, stats):
    import pulp

    t0 = time.perf_counter()
    n = len(cols)
    prob = pulp.LpProblem("rtv", pulp.LpMinimize)
    if hasattr(prob, "add_variable"):  # PuLP >= 3.3
        xs = [prob.add_variable(f"x{j}", 0, 1, cat=pulp.LpBinary) for j in range(n)]
    else:  # pragma: no cover
        xs = [pulp.LpVariable(f"x{j}", 0, 1, cat=pulp.LpBinary) for j in range(n)]
    prob += pulp.LpAffineExpression(zip(xs, (cols.cost * float(cols.scale)).tolist(), strict=False))
    by_v: dict[int, list] = {}
    by_r: dict[int, list] = {}
    ptr, req = cols.ptr.tolist(), cols.req.tolist()
    for j, v in enumerate(cols.veh.tolist()):
        by_v.setdefault(v, []).append(xs[j])
        for r in req[ptr[j] : ptr[j + 1]]:
            by_r.setdefault(r, []).append(xs[j])
    nnz = 0
    for key in sorted(by_v):
        terms = by_v[key]
        nnz += len(terms)
        prob += pulp.lpSum(terms) <= 1, f"v{key}"
    for key in sorted(by_r):
        terms = by_r[key]
        nnz += len(terms)
        prob += pulp.lpSum(terms) <= 1, f"r{key}"
    if solver == "cbc":
        for j, xv in enumerate(x0.tolist()):
            xs[j].setInitialValue(1 if xv else 0)
        cmd = pulp.COIN_CMD(path=cbc_binary(), msg=False,
                            timeLimit=max(float(time_limit_s), 0.01), gapRel=float(gap),
                            warmStart=True, threads=1)
    else:
        silence_banner()
        cmd = pulp.HiGHS(msg=False, timeLimit=float(time_limit_s), gapRel=float(gap))
    t1 = time.perf_counter()
    prob.solve(cmd)
    t2 = time.perf_counter()
    stats.update(ilp_rows=len(by_v) + len(by_r), ilp_nnz=nnz,
                 ilp_status=pulp.LpStatus.get(prob.status, str(prob.status)),
                 t_ilp_build_s=t1 - t0, t_ilp_solve_s=t2 - t1)
    vals = [xv.varValue for xv in xs]
    if any(val is None for val in vals):
        return None, None
    x = np.array(vals, dtype=np.float64) > 0.5
    # pulp reports no MIP bound: the gap is unknown unless the status says optimal
    stats["ilp_gap"] = 0.0 if prob.status == pulp.LpStatusOptimal else float("nan")
    return x, objective(cols, x)
