"""The ILP by components of the request-trip-vehicle graph: the same optimum as the single ILP."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rtv_helpers import context, grid, simulate

from sumo_ridepool.dispatch.rtv import RTVDispatcher
from sumo_ridepool.dispatch.rtv.decompose import components, solve_components
from sumo_ridepool.dispatch.rtv.ilp import (
    Columns,
    column_keys,
    greedy,
    objective,
    solve,
    take,
    tie_break,
    total_cost,
)

RECORDED = Path(__file__).with_name("data") / "ilp_epochs.npz"
EXACT_ILP = {"mip_rel_gap": 0.0, "max_nodes": 0}


def _cols(trips: list[tuple[int, tuple[int, ...], float]]) -> Columns:
    veh = np.array([v for v, _, _ in trips], dtype=np.int64)
    sizes = [len(t) for _, t, _ in trips]
    req = np.array([r for _, t, _ in trips for r in t], dtype=np.int64)
    cost = np.array([c for _, _, c in trips], dtype=np.float64)
    return Columns(veh, np.concatenate(([0], np.cumsum(sizes))).astype(np.int64), req, cost)


def random_columns(seed: int, *, blocks: int = 4, n_veh: int = 6, n_req: int = 8,
                   per_block: int = 30, tied: bool = False) -> tuple[Columns, int, int]:
    """Set-packing columns in ``blocks`` disjoint groups of vehicles and requests; with
    ``tied`` every cost is a small integer number of 100 s of detour (2.32 USD/h) per
    request: many packings of exactly the same cost."""
    rng = np.random.default_rng(seed)
    trips = []
    for b in range(blocks):
        for _ in range(per_block):
            size = int(rng.integers(1, 4))
            reqs = tuple(sorted(int(x) + b * n_req for x in rng.choice(n_req, size, replace=False)))
            veh = int(rng.integers(n_veh)) + b * n_veh
            unit = (float(rng.integers(1, 4)) * 100 * 2.32 / 3600 if tied
                    else float(rng.uniform(0.5, 4.0)))
            trips.append((veh, reqs, -unit * size))
    order = rng.permutation(len(trips))  # interleave the blocks
    return _cols([trips[k] for k in order]), blocks * n_veh, blocks * n_req


def test_objectives_are_exact_sums_in_any_order():
    """The objectives that choose warm starts are correctly rounded sums (math.fsum), not BLAS
    dot products whose last bit depends on how many threads the machine gives OpenBLAS."""
    from fractions import Fraction

    rng = np.random.default_rng(3)
    cost = rng.normal(0.0, 50.0, 20_000) * 10.0 ** rng.integers(-6, 7, 20_000)
    x = rng.random(20_000) < 0.4
    exact = float(sum(Fraction(c) for c in cost[x]))
    assert total_cost(cost, x) == exact
    perm = rng.permutation(len(cost))
    assert total_cost(cost[perm], x[perm]) == exact
    cols = Columns(np.zeros(len(cost), dtype=np.int64), np.arange(len(cost) + 1), np.arange(
        len(cost)), cost)
    assert objective(cols, x) == exact and objective(cols, x.astype(np.float64)) == exact
    # where a plain float sum loses the small terms, the exact one keeps them
    assert total_cost(np.array([1e16, 1.0, -1e16, 1.0]), np.ones(4, dtype=bool)) == 2.0


def test_components_group_columns_largest_first():
    cols = _cols([(0, (0,), -1.0), (1, (1,), -1.0), (2, (1, 2), -2.0), (0, (3,), -1.0),
                  (3, (4,), -1.0), (2, (5,), -1.0)])
    comp = components(cols, 4, 6)
    assert len(comp) == 3
    assert comp.columns(0).tolist() == [1, 2, 5]  # vehicles 1, 2 share request 1
    assert comp.columns(1).tolist() == [0, 3]  # vehicle 0
    assert comp.columns(2).tolist() == [4]


@pytest.mark.parametrize("seed", range(6))
def test_same_optimum_as_single_ilp(seed):
    cols, nv, nq = random_columns(seed)
    x0 = greedy(cols, nv, nq)
    single = solve(cols, nv, nq, x0, **EXACT_ILP)
    split = solve_components(cols, nv, nq, (np.zeros(len(cols), bool), x0), **EXACT_ILP)
    assert single.stats["ilp_status"] == split.stats["ilp_status"] == "Optimal"
    assert split.objective == pytest.approx(single.objective, abs=1e-9)
    # continuous random costs: the optimum is unique, so is the assignment
    assert np.array_equal(split.chosen, single.chosen)
    assert split.stats["ilp_components"] == 4
    assert split.stats["ilp_gap"] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_lp_start_same_optimum(seed):
    cols, nv, nq = random_columns(seed, per_block=60)
    x0 = greedy(cols, nv, nq)
    single = solve(cols, nv, nq, x0, **EXACT_ILP)
    lp = solve_components(cols, nv, nq, (np.zeros(len(cols), bool), x0), lp_start=True,
                          **EXACT_ILP)
    assert lp.objective == pytest.approx(single.objective, abs=1e-9)
    assert np.array_equal(lp.chosen, single.chosen)
    # with a gap the answer may differ, but within it of the optimum
    loose = solve_components(cols, nv, nq, (np.zeros(len(cols), bool), x0), lp_start=True,
                             mip_rel_gap=0.05, max_nodes=0)
    assert loose.objective <= single.objective * (1 - 0.05) + 1e-9


def test_trivial_components_need_no_solver():
    # one vehicle with three trips; one request wanted by two vehicles
    cols = _cols([(0, (0,), -1.0), (0, (1,), -3.0), (0, (0, 1), -3.5),
                  (1, (2,), -2.0), (2, (2,), -2.5)])
    sol = solve_components(cols, 3, 3, (np.zeros(5, bool), np.zeros(5, bool)))
    assert sol.stats["ilp_components"] == 2 and sol.stats["ilp_components_solved"] == 0
    assert np.flatnonzero(sol.chosen).tolist() == [2, 4]
    assert sol.objective == pytest.approx(-6.0)


def test_no_time_left_keeps_the_warm_start():
    cols, nv, nq = random_columns(1)
    x0 = greedy(cols, nv, nq)
    sol = solve_components(cols, nv, nq, (x0, x0), time_limit_s=0.0)
    assert sol.stats["ilp_time_limit_hits"] == 1
    assert np.array_equal(sol.chosen, x0)
    assert sol.objective == pytest.approx(objective(cols, x0))


@pytest.mark.skipif(not RECORDED.is_file(), reason="recorded epochs missing")
def test_recorded_epochs_same_optimum():
    """ILPs recorded from the built-in scenario (``record_ilp_epochs.py`` in this folder)."""
    data = np.load(RECORDED)
    n = int(data["n_epochs"])
    split_any = False
    for k in range(n):
        cols = Columns(data[f"veh{k}"], data[f"ptr{k}"], data[f"req{k}"], data[f"cost{k}"])
        nv, nq = (int(x) for x in data[f"shape{k}"])
        x0 = greedy(cols, nv, nq)
        single = solve(cols, nv, nq, x0, **EXACT_ILP)
        split = solve_components(cols, nv, nq, (np.zeros(len(cols), bool), x0), **EXACT_ILP)
        assert split.objective == pytest.approx(single.objective, abs=1e-7), k
        lp = solve_components(cols, nv, nq, (np.zeros(len(cols), bool), x0), lp_start=True,
                              **EXACT_ILP)
        assert lp.objective == pytest.approx(single.objective, abs=1e-7), k
        split_any |= split.stats["ilp_components"] > 1
    assert split_any


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dispatcher_same_plans_with_and_without_decomposition(seed):
    params = {"max_vehicles_per_request": 0, "max_candidates_per_vehicle": 0,
              "ilp_max_nodes": 0, "mip_rel_gap": 0.0}
    net = grid(8, seed=seed, lo=40.0, hi=100.0)  # sparse enough to split
    runs = {}
    for dec, lp in ((False, False), (True, False), (True, True)):
        d = RTVDispatcher(context(net, **params, ilp_decompose=dec, ilp_lp_start=lp))
        runs[dec, lp] = list(simulate(net, d, n_veh=10, n_new=10, n_epochs=4, seed=seed))
    n_comp = n_solved = 0
    for (_, a), (_, b), (_, c) in zip(*runs.values(), strict=True):
        for other in (b, c):
            assert other.stats["ilp_objective"] == pytest.approx(a.stats["ilp_objective"],
                                                                 abs=1e-7)
        # decomposed: the same plans; the LP start may break a tie (equal cost) otherwise
        assert sorted(a.rejected) == sorted(b.rejected)
        assert a.routes == b.routes
        n_comp = max(n_comp, b.stats["ilp_components"])
        n_solved += b.stats["ilp_components_solved"]
    assert n_comp > 1 and n_solved > 0


# ---------------------------------------------------------------- exact ties and the tie-break
def tied_columns(seed: int, **kw) -> tuple[Columns, int, int]:
    """:func:`random_columns` with exact ties."""
    return random_columns(seed, tied=True, **kw)


def _single_and_split(cols, nv, nq, **kw):
    x0 = greedy(cols, nv, nq)
    z = np.zeros(len(cols), bool)
    return (solve(cols, nv, nq, x0, **EXACT_ILP, **kw),
            solve_components(cols, nv, nq, (z, x0), **EXACT_ILP, **kw),
            solve_components(cols, nv, nq, (z, x0), lp_start=True, **EXACT_ILP, **kw))


def test_exact_ties_give_other_optima_without_the_tie_break():
    """The defect the tie-break removes: at exact ties the single ILP and the components
    return different optimal assignments (same objective)."""
    differ = 0
    for seed in range(12):
        cols, nv, nq = tied_columns(seed)
        single, split, _ = _single_and_split(cols, nv, nq)
        assert split.objective == pytest.approx(single.objective, abs=1e-9)
        differ += not np.array_equal(single.chosen, split.chosen)
    assert differ >= 3  # 8 of these 12 with HiGHS 1.16.1


@pytest.mark.parametrize("seed", range(12))
def test_tie_break_same_assignment_single_and_split(seed):
    cols, nv, nq = tied_columns(seed)
    plain, _, _ = _single_and_split(cols, nv, nq)
    tb = tie_break(cols)
    single, split, lp = _single_and_split(tb, nv, nq)
    assert single.stats["ilp_status"] == split.stats["ilp_status"] == "Optimal"
    assert np.array_equal(single.chosen, split.chosen)
    assert np.array_equal(single.chosen, lp.chosen)
    # an optimum of the true costs (the perturbation is below the resolution, 1e-4 USD)
    assert objective(cols, single.chosen) == pytest.approx(plain.objective, abs=1e-4)


def test_tie_break_is_canonical_and_bounded():
    cols, _, _ = tied_columns(3)
    tb = tie_break(cols)
    scale = tb.scale
    pert = tb.cost - cols.cost
    k = min(len(np.unique(cols.veh)), len(np.unique(cols.req)))
    eps = 1e-4 / k
    # in [0, eps): no packing (at most k columns) moves by 1e-4 or more
    assert pert.min() >= 0 and pert.max() < eps
    assert np.sort(pert)[-k:].sum() < 1e-4
    # a power of two (exact), lifting eps above HiGHS's absolute tolerances (1e-6)
    assert scale == 2.0 ** round(np.log2(scale)) and eps * scale >= 1e-2
    # the key is the vehicle and the set of requests: not the column's position, not the
    # requests' order, not the component (another model with these columns among others)
    # (on distinct columns: a repeated one is told apart by its rank in column order)
    seen: dict[tuple, int] = {}
    for j in range(len(cols)):
        seen.setdefault((int(cols.veh[j]), *cols.req[cols.ptr[j]:cols.ptr[j + 1]].tolist()), j)
    cols = take(cols, np.array(sorted(seen.values())))
    perm = np.random.default_rng(0).permutation(len(cols))
    shuffled = take(cols, perm)
    rev = Columns(shuffled.veh, shuffled.ptr, np.concatenate(
        [shuffled.req[a:b][::-1] for a, b in zip(shuffled.ptr[:-1], shuffled.ptr[1:],
                                                  strict=True)]), shuffled.cost)
    assert np.array_equal(column_keys(rev), column_keys(cols)[perm])
    sub = take(cols, np.flatnonzero(cols.veh < 6))
    assert np.array_equal(column_keys(sub), column_keys(cols)[cols.veh < 6])
    # a repeated column (same vehicle and requests) gets a key of its own
    twice = take(cols, np.array([0, 0]))
    keys = column_keys(twice)
    assert keys[0] == column_keys(cols)[0] and keys[1] != keys[0]


@pytest.mark.skipif(not RECORDED.is_file(), reason="recorded epochs missing")
def test_tie_break_recorded_epochs_with_ties():
    """The recorded ILPs with their costs rounded to 0.1 USD (exact ties everywhere):
    with the tie-break, single and components choose the same columns."""
    data = np.load(RECORDED)
    differ = 0
    for k in range(int(data["n_epochs"])):
        cost = np.round(data[f"cost{k}"] / 0.1) * 0.1
        keep = cost < 0
        cols = take(Columns(data[f"veh{k}"], data[f"ptr{k}"], data[f"req{k}"], cost),
                    np.flatnonzero(keep))
        nv, nq = (int(x) for x in data[f"shape{k}"])
        plain, plain_split, plain_lp = _single_and_split(cols, nv, nq)
        differ += not np.array_equal(plain.chosen, plain_split.chosen)
        differ += not np.array_equal(plain.chosen, plain_lp.chosen)
        tb = tie_break(cols)
        single, split, lp = _single_and_split(tb, nv, nq)
        assert np.array_equal(single.chosen, split.chosen), k
        assert np.array_equal(single.chosen, lp.chosen), k
        assert objective(cols, single.chosen) == pytest.approx(plain.objective, abs=1e-4), k
    assert differ >= 1  # the rounding made ties the paths break differently (4 of 14)


@pytest.mark.parametrize("seed", [0, 1])
def test_dispatcher_tie_break_same_plans_on_a_tied_grid(seed):
    """A grid whose edges all take 60 s (many equal routes and trips): with
    ``ilp_tie_break`` the single ILP and the components give the same plans."""
    params = {"max_vehicles_per_request": 0, "max_candidates_per_vehicle": 0,
              "ilp_max_nodes": 0, "mip_rel_gap": 0.0, "ilp_tie_break": True}
    net = grid(8, seed=seed, lo=60.0, hi=60.0)
    runs = {}
    for dec in (False, True):
        d = RTVDispatcher(context(net, **params, ilp_decompose=dec))
        runs[dec] = list(simulate(net, d, n_veh=10, n_new=10, n_epochs=4, seed=seed))
    for (_, a), (_, b) in zip(runs[False], runs[True], strict=True):
        assert a.stats["ilp_objective"] == pytest.approx(b.stats["ilp_objective"], abs=1e-9)
        assert sorted(a.rejected) == sorted(b.rejected)
        assert a.routes == b.routes



def test_default_settings_same_plans_with_and_without_decomposition():
    """Issue 21's acceptance with the *default* settings (``ilp_tie_break`` on since the
    eighth session, the default ``mip_rel_gap``): on a grid whose edges all take 60 s the
    single ILP and the components give the same plans; the same instance with the
    tie-break off gives different plans in its first epochs (the defect it removes)."""
    from sumo_ridepool.settings import RTVParams

    assert RTVParams().ilp_tie_break is True
    net = grid(8, seed=1, lo=60.0, hi=60.0)

    def plans(**params):
        d = RTVDispatcher(context(net, **params))
        return [r for _, r in simulate(net, d, n_veh=8, n_new=12, n_epochs=4, seed=1)]

    single, split = plans(ilp_decompose=False), plans(ilp_decompose=True)
    assert max(r.stats["ilp_components"] for r in split) >= 3
    for a, b in zip(single, split, strict=True):
        assert a.stats["ilp_objective"] == pytest.approx(b.stats["ilp_objective"], abs=1e-9)
        assert sorted(a.rejected) == sorted(b.rejected)
        assert a.routes == b.routes
    off = [plans(ilp_decompose=dec, ilp_tie_break=False) for dec in (False, True)]
    assert any(a.routes != b.routes for a, b in zip(*off, strict=True))


# ---------------------------------------------------------------- components on threads
def _stats(sol) -> dict:
    """The recorded ``ilp_*`` counters (the ``t_*`` timings excluded)."""
    return {k: v for k, v in sol.stats.items() if not k.startswith("t_")}


def _threads_seen(monkeypatch) -> list[str]:
    """Record the thread that solves each component."""
    import threading

    from sumo_ridepool.dispatch.rtv import decompose

    names: list[str] = []
    orig = decompose._solve_one

    def spy(*args, **kw):
        names.append(threading.current_thread().name)
        return orig(*args, **kw)

    monkeypatch.setattr(decompose, "_solve_one", spy)
    return names


@pytest.mark.parametrize(("seed", "lp_start", "tied"),
                         [(0, False, False), (1, True, False), (2, False, True), (3, True, True)])
def test_threads_give_the_serial_answer(seed, lp_start, tied, monkeypatch):
    """Components solved on 2 and 3 threads: the same assignment, objective and ilp_* stats
    as serially, with and without the LP start, at exact ties under the tie-break and at a
    gap that binds (HiGHS may stop at any packing within it: the same one on any thread)."""
    names = _threads_seen(monkeypatch)
    cols, nv, nq = random_columns(seed, blocks=5, per_block=60, tied=tied)
    if tied:
        cols = tie_break(cols)
    x0 = greedy(cols, nv, nq)
    z = np.zeros(len(cols), bool)
    for kw in (EXACT_ILP, {"mip_rel_gap": 0.05, "max_nodes": 0}):
        runs = {t: solve_components(cols, nv, nq, (z, x0), lp_start=lp_start, threads=t,
                                    seed=7, **kw) for t in (1, 2, 3)}
        ref = runs[1]
        assert ref.stats["ilp_components_solved"] >= 3
        for t in (2, 3):
            assert np.array_equal(runs[t].chosen, ref.chosen), t
            assert runs[t].objective == ref.objective, t
            assert _stats(runs[t]) == _stats(ref), t
    # the serial solves ran on the calling thread, the others on the pool's
    main = [n for n in names if not n.startswith("ilp")]
    pooled = {n for n in names if n.startswith("ilp")}
    assert len(main) == len(names) // 3 and len(pooled) >= 2


def test_threads_keep_the_optimum_of_the_single_ilp():
    """At gap 0 the threaded components still reach the single ILP's optimum."""
    cols, nv, nq = random_columns(4, blocks=6)
    x0 = greedy(cols, nv, nq)
    single = solve(cols, nv, nq, x0, **EXACT_ILP)
    par = solve_components(cols, nv, nq, (np.zeros(len(cols), bool), x0), threads=2,
                           **EXACT_ILP)
    assert par.objective == pytest.approx(single.objective, abs=1e-9)
    assert np.array_equal(par.chosen, single.chosen)


def test_threads_only_for_highs(monkeypatch):
    """Another solver stays serial (its thread safety is not checked), as does one task."""
    from sumo_ridepool.dispatch.rtv.decompose import _pool_size

    assert _pool_size(4, 3, {"solver": "highs"}) == 3
    assert _pool_size(4, 1, {}) == 1
    assert _pool_size(4, 5, {"solver": "cbc"}) == 1
    assert _pool_size(4, 5, {"solver": "pulp_highs"}) == 1
    names = _threads_seen(monkeypatch)
    cols, nv, nq = random_columns(0, blocks=3)
    x0 = greedy(cols, nv, nq)
    solve_components(cols, nv, nq, (x0, x0), threads=2, solver="cbc", **EXACT_ILP)
    assert names and not any(n.startswith("ilp") for n in names)


@pytest.mark.parametrize("seed", [0, 1])
def test_dispatcher_same_plans_on_one_and_two_threads(seed, monkeypatch):
    """``worker_threads`` 1 vs 2 through the dispatcher (route search, RV graph and ILP
    components threaded): the same plans, rejections and ilp_* stats every epoch."""
    names = _threads_seen(monkeypatch)
    params = {"max_vehicles_per_request": 0, "max_candidates_per_vehicle": 0,
              "ilp_max_nodes": 0, "mip_rel_gap": 0.0, "ilp_lp_start": seed == 1}
    net = grid(8, seed=seed, lo=40.0, hi=100.0)  # sparse enough to split
    runs = {}
    for threads in (1, 2):
        d = RTVDispatcher(context(net, **params, worker_threads=threads))
        runs[threads] = list(simulate(net, d, n_veh=10, n_new=10, n_epochs=4, seed=seed))
    multi = 0
    for (_, a), (_, b) in zip(runs[1], runs[2], strict=True):
        assert sorted(a.rejected) == sorted(b.rejected)
        assert a.routes == b.routes
        assert {k: v for k, v in a.stats.items() if k.startswith("ilp_")} == {
            k: v for k, v in b.stats.items() if k.startswith("ilp_")}
        multi += a.stats["ilp_components_solved"] > 1
    # epochs with several components for the solver: these went to the pool
    assert multi > 0 and any(n.startswith("ilp") for n in names)
