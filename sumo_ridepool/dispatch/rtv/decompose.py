"""The assignment ILP by independent components of the request-trip-vehicle graph.

Two columns interact only through a shared row: the same vehicle or a common request. The
graph whose nodes are the vehicles and requests and whose edges join every column's vehicle
to its requests (``scipy.sparse.csgraph.connected_components``) therefore splits the ILP of
:mod:`.ilp` into independent set-packing problems, one per connected component, whose optima
add up to the optimum of the whole: the objective is a sum over columns and every constraint
lies inside one component.

Each component is solved on its own, the largest (most columns) first:

* a component whose columns share one vehicle or one request can choose at most one of
  them, so its optimum is its cheapest column (ties: lowest index) - no solver call;
* any other component goes to :func:`.ilp.solve`, warm-started with the better of the two
  feasible packings restricted to it: the vehicles' current trips (the previous epoch's
  assignment, where it is still a column) and the greedy packing. The comparison is per
  component, so the warm start is never worse than the single ILP's.

With ``lp_start`` (``ilp_lp_start``) a component first gets its LP relaxation (HiGHS dual
simplex, one thread: deterministic). The columns at 1 in the LP optimum are fixed and the
small residual problem (the columns that touch none of their rows) is solved as an ILP: the
two together are a third warm start, and the LP optimum is a bound, so when the best warm
start is already within ``mip_rel_gap`` of it the component needs no branch-and-bound at
all (the guarantee HiGHS gives, another solution within the gap). Measured on the cold
4,000 x 6 epoch at 8x demand (31,929 columns in one component): LP 0.2 s CPU, 544 columns at
1, 176 fractional, a residual of 2,931 columns; the fixed-and-residual start is 0.28 % from
the LP bound, where the greedy start is 1.4 % away and HiGHS spent 10 s CPU at the root (cut
rounds and sub-MIP heuristics) to find an incumbent within the 0.2 % gap.

The deterministic budgets apply per component (``ilp_max_nodes`` nodes each, the same
relative gap each, hence at most that gap overall); the wall-clock ``time_limit_s`` is the
safety net of the whole epoch: each solve gets what is left of it when it starts, and a
component left with no time keeps its warm start (counted as a time-limit hit). With a gap
of 0 and no node or time limit reached the objective equals the single ILP's exactly
(``tests/dispatch/rtv/test_rtv_decompose.py``); where the optimum is unique so does the
assignment.

Exact ties (the integer-second matrix makes many) have several optima, and the single ILP
and the components may return different ones; ``ilp_tie_break`` (on by default,
:func:`.ilp.tie_break`, applied by the dispatcher to the whole model before it is split)
makes the optimum unique, so both return the same assignment wherever HiGHS proves
optimality (gap 0, no limit hit).

**Threads** (``threads``, the dispatcher's ``worker_threads``; 1, the default, is serial):
the components that need a solver call are solved on a thread pool of that many threads,
submitted largest first. Each is solved exactly as serially, from its own warm start, with
one HiGHS thread and the fixed seed, and the results are merged in the components' order,
so the assignment, the objective and every ``ilp_*`` counter are the same for any thread
count (the ``t_ilp_*`` timings are the sums of the components' and may differ). Why it is
safe: highspy (1.16) releases the GIL in ``Highs.run``; HiGHS's task scheduler is per
calling thread (``HighsTaskExecutor::initialize``/``shutdown`` act on the thread-local
``threadLocalExecutorHandle()``), so the ``resetGlobalScheduler`` before every solve
(:func:`.ilp.solve`, :func:`_lp`) resets only the calling thread's and never a solve running
on another; with ``threads = 1`` each solve runs on the thread that calls it. The banner
guard (:func:`sumo_ridepool.highs.silence_banner`, a process-wide ``dup2`` of stdout) is run
once in the calling thread before the pool starts. Time budget with threads: the wall clock
is not divided; every solve, whenever it starts, gets what is left of the one epoch
deadline, so the epoch still ends by about ``time_limit_s`` while the CPU spent may reach
``threads`` times that. Results depend on the wall clock only when the limit is hit
(``ilp_time_limit_hits``), serially or not. Other solvers (``solver = "cbc"`` or PuLP's
HiGHS) stay serial: their thread safety (temporary files, PuLP's global state) is not
checked.

Where it pays (docs/results.md, issue 21, seventh session): on balanced components, e.g.
several equal blocks (``benchmarks/bench_ilp_components.py``); on the recorded cold 8x
epochs the largest component holds 96-99 % of the columns and 99.9 % of the solve time, so
a second thread has next to nothing to overlap there.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .ilp import Columns, Solution, objective, solve, take, total_cost


@dataclass(frozen=True)
class Components:
    """The columns grouped by component: component ``c`` holds columns
    ``order[ptr[c]:ptr[c+1]]`` (ascending); components are sorted by size, largest first
    (ties: the smallest column index first)."""

    order: np.ndarray
    ptr: np.ndarray

    def __len__(self) -> int:
        return len(self.ptr) - 1

    def columns(self, c: int) -> np.ndarray:
        """Column indices of component ``c`` (ascending)."""
        return self.order[self.ptr[c] : self.ptr[c + 1]]


def components(cols: Columns, n_veh: int, n_req: int) -> Components:
    """Connected components of the request-trip-vehicle graph of ``cols``."""
    n = len(cols)
    if n == 0:
        return Components(np.zeros(0, dtype=np.int64), np.zeros(1, dtype=np.int64))
    sizes = (cols.ptr[1:] - cols.ptr[:-1]).astype(np.int64)
    rows = np.repeat(cols.veh.astype(np.int64), sizes)
    data = np.ones(len(rows), dtype=np.int8)
    nodes = n_veh + n_req
    graph = coo_matrix((data, (rows, n_veh + cols.req.astype(np.int64))), shape=(nodes, nodes))
    _, label = connected_components(graph, directed=False)
    col_label = label[cols.veh]
    # relabel: by size descending, then by first column
    uniq, first, count = np.unique(col_label, return_index=True, return_counts=True)
    rank = np.lexsort((first, -count))
    new = np.empty(len(uniq), dtype=np.int64)
    new[rank] = np.arange(len(uniq))
    comp = new[np.searchsorted(uniq, col_label)]
    order = np.lexsort((np.arange(n), comp)).astype(np.int64)
    ptr = np.concatenate(([0], np.cumsum(np.bincount(comp, minlength=len(uniq))))).astype(
        np.int64)
    return Components(order, ptr)


def _trivial(cols: Columns, idx: np.ndarray) -> bool:
    """One vehicle, or a request in every column: the columns are mutually exclusive."""
    if len(idx) == 1 or np.all(cols.veh[idx] == cols.veh[idx[0]]):
        return True
    from .routing import _gather

    reqs = _gather(cols.req, cols.ptr[idx], cols.ptr[idx + 1] - cols.ptr[idx])
    return bool(np.bincount(reqs).max() == len(idx))


@dataclass(frozen=True)
class _Task:
    """One component to solve."""

    index: int
    cols: np.ndarray
    warm: np.ndarray




def _lp(cols: Columns, n_veh: int) -> tuple[np.ndarray, float, int] | None:
    """The LP relaxation's solution, optimum and rows (``None`` unless solved to
    optimality); HiGHS is given the costs times ``cols.scale`` (the optimum is unscaled)."""
    import highspy

    from ...highs import silence_banner
    from .ilp import _matrix

    n = len(cols)
    scale = float(cols.scale)
    start, index, nrows = _matrix(cols, n_veh)
    silence_banner()
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("threads", 1)
    h.setOptionValue("presolve", "off")
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = n, nrows
    lp.col_cost_ = np.ascontiguousarray(cols.cost, dtype=np.float64) * scale
    lp.col_lower_, lp.col_upper_ = np.zeros(n), np.ones(n)
    lp.row_lower_, lp.row_upper_ = np.full(nrows, -highspy.kHighsInf), np.ones(nrows)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_, lp.a_matrix_.index_ = start, index
    lp.a_matrix_.value_ = np.ones(len(index))
    h.passModel(lp)
    highspy.Highs.resetGlobalScheduler(True)
    h.run()
    if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
        return None
    return (np.asarray(h.getSolution().col_value),
            float(h.getInfo().objective_function_value) / scale, nrows)


def lp_fix_start(cols: Columns, n_veh: int, n_req: int, solve_kw: dict[str, Any]
                 ) -> tuple[np.ndarray, float, int] | None:
    """A packing from the LP relaxation (its columns at 1, plus the residual ILP's answer),
    the LP bound and the model's rows; ``None`` if the LP failed."""
    from .ilp import greedy
    from .routing import _gather

    lp = _lp(cols, n_veh)
    if lp is None:
        return None
    x_lp, bound, nrows = lp
    ones = x_lp > 1.0 - 1e-6
    sizes = cols.ptr[1:] - cols.ptr[:-1]
    used_v = np.zeros(n_veh, dtype=bool)
    used_v[cols.veh[ones]] = True
    used_r = np.zeros(n_req, dtype=bool)
    used_r[_gather(cols.req, cols.ptr[:-1][ones], sizes[ones])] = True
    touch = used_v[cols.veh].copy()
    np.logical_or.at(touch, np.repeat(np.arange(len(cols)), sizes), used_r[cols.req])
    free = np.flatnonzero(~touch)
    x = ones.copy()
    if len(free):
        res = take(cols, free)
        sol = solve(res, n_veh, n_req, greedy(res, n_veh, n_req), **solve_kw)
        x[free[sol.chosen]] = True
    return x, bound, nrows


def _solve_one(sub: Columns, n_veh: int, n_req: int, warm: np.ndarray, *, lp_start: bool,
               time_limit_s: float, solve_kw: dict[str, Any]) -> Solution:
    """One component: the LP start (with ``lp_start``), then the solver unless the start is
    already within the gap of the LP bound."""
    if not lp_start:
        return solve(sub, n_veh, n_req, warm, time_limit_s=time_limit_s, **solve_kw)
    t0 = time.perf_counter()
    start = lp_fix_start(sub, n_veh, n_req, {**solve_kw, "time_limit_s": time_limit_s})
    t_lp = time.perf_counter() - t0
    if start is not None and objective(sub, start[0]) < objective(sub, warm):
        warm = start[0]
    obj = objective(sub, warm)
    gap = float(solve_kw.get("mip_rel_gap", 1e-4))
    # the absolute slack shrinks with the tie-break's scale (its steps are far smaller)
    slack = 1e-9 / float(sub.scale)
    if start is not None and obj - start[1] <= max(gap * abs(obj), slack):
        return Solution(warm.copy(), obj, {
            "ilp_status": "Optimal", "ilp_vars": len(sub), "ilp_bound": start[1],
            "ilp_rows": start[2],
            "ilp_warm_objective": obj, "t_ilp_solve_s": t_lp, "ilp_lp_closed": 1})
    sol = solve(sub, n_veh, n_req, warm, time_limit_s=max(time_limit_s - t_lp, 0.0),
                **solve_kw)
    sol.stats["t_ilp_solve_s"] = float(sol.stats.get("t_ilp_solve_s", 0.0)) + t_lp
    return sol


def solve_components(
    cols: Columns,
    n_veh: int,
    n_req: int,
    warm: tuple[np.ndarray, np.ndarray],
    *,
    lp_start: bool = False,
    time_limit_s: float = 60.0,
    threads: int = 1,
    **solve_kw: Any,
) -> Solution:
    """Solve the ILP component by component.

    Parameters
    ----------
    cols, n_veh, n_req
        As :func:`.ilp.solve`.
    warm
        Two feasible packings (0/1 over ``cols``): the current trips and the greedy one; each
        component starts from the better of the two on it.
    lp_start
        Also start every component from its LP relaxation (module docstring).
    time_limit_s
        Safety net of the whole call (wall clock; with threads, every solve gets what is
        left of it when it starts: module docstring).
    threads
        Solve the components that need the solver on this many threads (HiGHS only; 1:
        one after the other). The answer and the ``ilp_*`` stats do not depend on it.
    **solve_kw
        Passed on to :func:`.ilp.solve` (``solver``, ``mip_rel_gap``, ``seed``, ...).

    Returns
    -------
    Solution
        As :func:`.ilp.solve`, over all of ``cols``; ``stats`` also has ``ilp_components``,
        ``ilp_components_solved`` (the ones given to the solver), ``ilp_largest_component``
        (its columns) and ``ilp_bound`` (the sum of the components' dual bounds).
    """
    t0 = time.perf_counter()
    n = len(cols)
    comp = components(cols, n_veh, n_req)
    x_a, x_b = (np.asarray(w, dtype=bool) for w in warm)
    chosen = np.zeros(n, dtype=bool)
    x_warm = np.zeros(n, dtype=bool)
    tasks: list[_Task] = []
    for c in range(len(comp)):
        idx = comp.columns(c)
        wa, wb = x_a[idx], x_b[idx]
        cost = cols.cost[idx]
        w = wa if total_cost(cost, wa) < total_cost(cost, wb) else wb
        x_warm[idx] = w
        if _trivial(cols, idx):
            best = idx[np.lexsort((idx, cost))[0]]
            chosen[best] = cols.cost[best] < 0
        else:
            tasks.append(_Task(c, idx, w))
    t_split = time.perf_counter() - t0
    deadline = time.perf_counter() + float(time_limit_s)

    def run(task: _Task) -> Solution:
        left = deadline - time.perf_counter()
        sub = take(cols, task.cols)
        if left <= 0:
            return Solution(task.warm.copy(), objective(sub, task.warm),
                            {"ilp_status": "Time limit reached", "ilp_vars": len(sub)})
        return _solve_one(sub, n_veh, n_req, task.warm, lp_start=lp_start, time_limit_s=left,
                          solve_kw=solve_kw)

    sols = _run_all(run, tasks, threads=_pool_size(threads, len(tasks), solve_kw))
    for task, sol in zip(tasks, sols, strict=True):
        chosen[task.cols[sol.chosen]] = True
    stats = _merge_stats(cols, comp, chosen, sols, t_split, solve_kw)
    stats["ilp_warm_objective"] = objective(cols, x_warm)
    return Solution(chosen, objective(cols, chosen), stats, warm=x_warm)


def _pool_size(threads: int, n_tasks: int, solve_kw: dict[str, Any]) -> int:
    """Threads for ``n_tasks`` solves: 1 unless HiGHS (the only solver checked to be
    thread-safe here) has two or more components to solve."""
    if str(solve_kw.get("solver", "highs")) != "highs":
        return 1
    return max(1, min(int(threads), n_tasks))


def _run_all(run: Callable[[_Task], Solution], tasks: list[_Task], *, threads: int
             ) -> list[Solution]:
    """``run`` over ``tasks``, in order (serially with one thread); the results in the
    tasks' order whatever the thread count."""
    if threads <= 1:
        return [run(t) for t in tasks]
    from concurrent.futures import ThreadPoolExecutor

    from ...highs import silence_banner

    silence_banner()  # the process-wide stdout dup2, once, before any worker builds a model
    with ThreadPoolExecutor(max_workers=threads, thread_name_prefix="ilp") as pool:
        return list(pool.map(run, tasks))


def _merge_stats(cols: Columns, comp: Components, chosen: np.ndarray, sols: list[Solution],
                 t_split: float, solve_kw: dict[str, Any]) -> dict[str, float | int | str]:
    """The epoch's ``ilp_*`` counters from the components'."""
    obj = objective(cols, chosen)
    trivial_obj = obj - sum(s.objective for s in sols)
    bound = trivial_obj + sum(float(s.stats.get("ilp_bound", s.objective)) for s in sols)
    statuses = [str(s.stats.get("ilp_status", "")) for s in sols]
    bad = [st for st in statuses if st.lower() not in ("optimal", "empty")]

    def total(key: str) -> float:
        return sum(float(s.stats.get(key, 0) or 0) for s in sols)

    def anyof(key: str) -> int:
        return int(any(int(s.stats.get(key, 0) or 0) for s in sols))

    return {
        "ilp_solver": str(solve_kw.get("solver", "highs")), "ilp_vars": len(cols),
        "ilp_rows": int(total("ilp_rows")), "ilp_nnz": int(total("ilp_nnz")),
        "ilp_status": bad[0] if bad else ("Optimal" if len(cols) else "empty"),
        "ilp_gap": abs(obj - bound) / max(abs(obj), 1e-9) if len(cols) else 0.0,
        "ilp_objective": obj, "ilp_bound": bound,
        "ilp_fallback": anyof("ilp_fallback"), "ilp_fallbacks": anyof("ilp_fallbacks"),
        "ilp_time_limit_hits": int(any(st.lower().startswith("time limit") for st in statuses)),
        "ilp_node_limit_hits": anyof("ilp_node_limit_hits"),
        "ilp_nodes": int(total("ilp_nodes")),
        "t_ilp_build_s": t_split + total("t_ilp_build_s"),
        "t_ilp_solve_s": total("t_ilp_solve_s"),
        "ilp_components": len(comp), "ilp_components_solved": len(sols),
        "ilp_lp_closed": int(total("ilp_lp_closed")),
        "ilp_largest_component": int(comp.ptr[1] - comp.ptr[0]) if len(comp) else 0,
    }
