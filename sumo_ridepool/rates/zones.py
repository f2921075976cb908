"""Zones of Wallar et al. (2018): fewest centres covering every node within ``t_M``.

ILP (set cover)
---------------
.. math::

    \\min \\sum_{c \\in V} x_c \\quad \\text{s.t.} \\quad
    \\sum_{c \\,:\\, t_V(c, u) \\le t_M} x_c \\ge 1 \\;\\; \\forall u \\in V,
    \\qquad x_c \\in \\{0, 1\\}.

Direction: the paper asks that "each node in the network can be reached **from** at least one
center in a time lower than t_M", so a centre ``c`` covers ``u`` when
``t_V(c, u) = times[c, u] <= t_M`` (travel from the centre to the node; ``<=`` is used so that
``t_M`` itself counts). Each node then joins its **closest** centre in the same direction,
``argmin_c times[c, u]`` (ties: the centre with the lowest node number), so every node is within
``t_M`` of its own centre. Every node covers itself (``t_V(u, u) = 0``), so the ILP is always
feasible, also on graphs that are not strongly connected.

Solving
-------
pulp with HiGHS (``pulp.HiGHS``, the highspy API; ``pulp.HiGHS_CMD`` would need a ``highs``
executable) under a time limit. A greedy set cover (pick the centre covering most uncovered
nodes) is computed first: it is handed to HiGHS as a starting solution and is the fallback
when the solver ends without an incumbent. Zone numbers follow the centres' node numbers.

Zones are a derived file of (network, ``t_M``): they are cached in
:func:`sumo_ridepool.network.cache_dir` keyed by the SHA-256 of the travel-time matrix and
``t_M`` only, built once (with a log line before and after the solve) and reused by every later
run and sweep whatever its solver time limit, so that two runs on the same network and ``t_M``
always use the same zones. ``compute_zones(..., use_cache=False)`` (``zones --no-cache``)
solves again. :func:`read_zones_csv` reads the table written by :func:`write_zones_csv`
(``python -m sumo_ridepool zones``), the ``rates.zones_file`` setting.
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import math
import os
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.sparse import csc_matrix

from ..highs import silence_banner
from ..network import RoadNetwork, cache_dir

log = logging.getLogger(__name__)

ZONES_CACHE_VERSION = 1


@dataclass(frozen=True, eq=False)
class Zones:
    """A partition of the nodes into zones around centres.

    Attributes
    ----------
    centers
        ``(M,)`` node number of each zone's centre (sorted), index = zone.
    node_zone
        ``(n,)`` zone of every node.
    n_zones
        Number of zones ``M``.
    status
        HiGHS model status text (``"Optimal"``, ``"Time limit reached"``, ...),
        ``"greedy (<HiGHS status>)"`` when the solver returned no incumbent at least as good
        as the greedy cover (greedy used), or ``"given"`` (built by :meth:`from_node_zone`).
    gap
        Relative MIP gap ``(objective - bound) / objective`` (0 when optimal, ``nan`` unknown).
    seconds
        Wall-clock seconds of greedy + ILP (of the original solve when read from cache).
    t_max
        Coverage time ``t_M`` (s).
    objective
        Number of centres of the returned solution (ILP objective).
    bound
        Best lower bound on the number of centres (HiGHS dual bound; ``nan`` unknown).
    greedy_zones
        Number of centres of the greedy cover (an upper bound).
    time_limit
        Solver time limit (s) used.
    cached
        Whether the result was read from the disk cache.
    """

    centers: np.ndarray
    node_zone: np.ndarray
    n_zones: int
    status: str
    gap: float
    seconds: float
    t_max: float = 150.0
    objective: float = math.nan
    bound: float = math.nan
    greedy_zones: int = -1
    time_limit: float = math.nan
    cached: bool = False

    @property
    def optimal(self) -> bool:
        """Whether the ILP proved optimality."""
        return self.status == "Optimal"

    def spread(self, zone_values: np.ndarray) -> np.ndarray:
        """Give every node its zone's value (``float64``, length ``n``)."""
        return np.asarray(zone_values, dtype=np.float64)[self.node_zone]

    def zone_counts(self, nodes: np.ndarray) -> np.ndarray:
        """Number of the given node numbers (repeats allowed) falling in each zone."""
        nodes = np.asarray(nodes, dtype=np.int64)
        return np.bincount(self.node_zone[nodes], minlength=self.n_zones).astype(np.float64)

    @classmethod
    def from_node_zone(
        cls, node_zone: np.ndarray, centers: np.ndarray | None = None, n_zones: int | None = None
    ) -> Zones:
        """Zones from a given node -> zone map (e.g. read from a file, or for tests).

        Parameters
        ----------
        node_zone
            Zone number (``0..M-1``) of every node.
        centers
            Centre node of each zone (``-1`` where unknown); default all ``-1``.
        n_zones
            ``M``; default ``max(node_zone) + 1``. Zones without nodes are allowed.

        Raises
        ------
        ValueError
            If zone numbers are negative or ``>= n_zones``, or ``centers`` has the wrong length.
        """
        node_zone = np.asarray(node_zone, dtype=np.int64)
        if node_zone.ndim != 1 or node_zone.size == 0:
            msg = "node_zone must be a non-empty 1-D array"
            raise ValueError(msg)
        m = int(node_zone.max()) + 1 if n_zones is None else int(n_zones)
        if node_zone.min() < 0 or node_zone.max() >= m:
            msg = f"zone numbers must lie in [0, {m}), got {node_zone.min()}..{node_zone.max()}"
            raise ValueError(msg)
        if centers is None:
            centers = np.full(m, -1, dtype=np.int64)
        centers = np.asarray(centers, dtype=np.int64)
        if centers.shape != (m,):
            msg = f"centers must have length n_zones={m}, got shape {centers.shape}"
            raise ValueError(msg)
        return cls(centers, node_zone, m, "given", math.nan, 0.0, objective=float(m))


# ---------------------------------------------------------------------- building blocks
def coverage(times: np.ndarray, t_max: float) -> csc_matrix:
    """Boolean sparse matrix ``C[c, u] = times[c, u] <= t_max`` (diagonal always set).

    Column ``u`` lists the centres that cover node ``u``.
    """
    times = np.asarray(times)
    cover = times <= np.float32(t_max)
    np.fill_diagonal(cover, True)
    return csc_matrix(cover)


def greedy_cover(cover: csc_matrix) -> np.ndarray:
    """Greedy set cover: repeatedly pick the centre covering most still-uncovered nodes.

    Ties go to the lowest node number. Returns the sorted centre node numbers.
    """
    rows = cover.tocsr()  # row c: the nodes centre c covers
    n = cover.shape[0]
    uncovered = np.ones(n, dtype=bool)
    gain = np.asarray(rows.sum(axis=1)).ravel().astype(np.int64)
    chosen: list[int] = []
    cols = cover  # column u: centres covering u
    while uncovered.any():
        c = int(np.argmax(gain))
        chosen.append(c)
        newly = rows.indices[rows.indptr[c] : rows.indptr[c + 1]]
        newly = newly[uncovered[newly]]
        uncovered[newly] = False
        # every centre covering a newly covered node loses one unit of gain per such node
        for u in newly.tolist():
            gain[cols.indices[cols.indptr[u] : cols.indptr[u + 1]]] -= 1
    return np.sort(np.array(chosen, dtype=np.int64))


def assign_to_centers(times: np.ndarray, centers: np.ndarray) -> np.ndarray:
    """Zone of every node = index of its closest centre ``argmin_k times[centers[k], u]``.

    Ties go to the lowest zone index (centres are sorted, so the lowest centre node number).
    """
    centers = np.asarray(centers, dtype=np.int64)
    n = np.asarray(times).shape[0]
    node_zone = np.empty(n, dtype=np.int64)
    block = 4096
    for start in range(0, n, block):
        sub = np.asarray(times[centers, start : start + block], dtype=np.float64)
        node_zone[start : start + block] = np.argmin(sub, axis=0)
    node_zone[centers] = np.arange(len(centers))
    return node_zone


def _warm_highs_class():
    """A ``pulp.HiGHS`` subclass that passes a starting solution to highspy before solving."""
    import highspy
    import pulp

    class WarmHiGHS(pulp.HiGHS):
        def __init__(self, start: dict | None = None, node_limit: int = 0, **kwargs) -> None:
            super().__init__(**kwargs)
            self.start = start or {}
            self.node_limit = int(node_limit)
            self.info: dict[str, float] = {}

        def findSolutionValues(self, lp):
            try:
                return super().findSolutionValues(lp)
            except KeyError:
                # a status pulp does not map: the node limit (HiGHS kSolutionLimit). pulp has
                # assigned the incumbent's values by then; compute_zones checks the cover.
                from pulp import constants

                return constants.LpStatusOptimal, constants.LpSolutionIntegerFeasible

        def callSolver(self, lp) -> None:
            if self.start:
                sol = highspy.HighsSolution()
                values = [0.0] * lp.solverModel.getNumCol()
                for var, value in self.start.items():
                    values[var.index] = float(value)
                sol.col_value = values
                sol.value_valid = True
                try:
                    lp.solverModel.setSolution(sol)
                except Exception as exc:  # noqa: BLE001  # pragma: no cover - highspy API differences
                    log.warning("could not pass the greedy start to HiGHS: %s", exc)
            t0 = _time.perf_counter()
            # one global HiGHS scheduler per process: reset it so that this solve and later
            # ones (the RTV's, with threads=1) each get the thread count they ask for
            highspy.Highs.resetGlobalScheduler(True)
            if self.node_limit > 0:  # the deterministic budget (the time limit is a safety net)
                lp.solverModel.setOptionValue("mip_max_nodes", self.node_limit)
            lp.solverModel.run()
            info = lp.solverModel.getInfo()
            model = lp.solverModel
            self.info = {
                "status": model.modelStatusToString(model.getModelStatus()),
                "objective": float(info.objective_function_value),
                "bound": float(info.mip_dual_bound),
                "gap": float(info.mip_gap),
                "solve_seconds": _time.perf_counter() - t0,
            }

    return WarmHiGHS


def solve_cover_ilp(
    cover: csc_matrix,
    *,
    time_limit: float = 300.0,
    node_limit: int = 0,
    start: np.ndarray | None = None,
    threads: int | None = None,
    msg: bool = False,
) -> tuple[np.ndarray | None, dict[str, float | str]]:
    """Solve the set-cover ILP with pulp + HiGHS.

    Parameters
    ----------
    cover
        :func:`coverage` matrix.
    time_limit
        Solver time limit (s).
    node_limit
        HiGHS branch-and-bound node limit (``mip_max_nodes``; 0: none).
    start
        Centre node numbers of a feasible start (e.g. :func:`greedy_cover`).
    threads
        HiGHS threads (``None``: HiGHS default).
    msg
        Show the solver log.

    Returns
    -------
    centers, info
        Sorted centre node numbers (``None`` without an incumbent) and a dict with
        ``status``, ``objective``, ``bound``, ``gap``, ``solve_seconds``.
    """
    import pulp

    n = cover.shape[0]
    prob = pulp.LpProblem("zones", pulp.LpMinimize)
    if hasattr(prob, "add_variable"):  # pulp >= 3.3 (direct LpVariable is deprecated)
        x = [prob.add_variable(f"x{c:07d}", cat=pulp.LpBinary) for c in range(n)]
    else:  # pragma: no cover - older pulp
        x = [pulp.LpVariable(f"x{c:07d}", cat=pulp.LpBinary) for c in range(n)]
    prob += pulp.lpSum(x)
    for u in range(n):
        cs = cover.indices[cover.indptr[u] : cover.indptr[u + 1]]
        prob += pulp.LpAffineExpression([(x[c], 1.0) for c in cs.tolist()]) >= 1, f"u{u:07d}"
    start_map = None
    if start is not None:
        chosen = set(np.asarray(start, dtype=np.int64).tolist())
        start_map = {x[c]: (1.0 if c in chosen else 0.0) for c in range(n)}
    silence_banner()
    solver = _warm_highs_class()(
        start=start_map, node_limit=node_limit, msg=msg, timeLimit=float(time_limit),
        threads=threads,
    )
    prob.solve(solver)
    info: dict[str, float | str] = dict(solver.info)
    values = np.array([v.varValue if v.varValue is not None else np.nan for v in x])
    if not np.all(np.isfinite(values)):
        return None, info
    centers = np.flatnonzero(values > 0.5).astype(np.int64)
    covered = np.zeros(n, dtype=bool)
    rows = cover.tocsr()
    for c in centers.tolist():
        covered[rows.indices[rows.indptr[c] : rows.indptr[c + 1]]] = True
    if centers.size == 0 or not covered.all():
        return None, info
    return centers, info


# ---------------------------------------------------------------------- main entry
def _matrix_hash(times: np.ndarray) -> str:
    arr = np.ascontiguousarray(times, dtype=np.float32)
    h = hashlib.sha256()
    h.update(str(arr.shape).encode())
    h.update(arr.tobytes())
    return h.hexdigest()[:20]


def _cache_file(times: np.ndarray, t_max: float, node_limit: int = 0) -> Path:
    key = json.dumps([ZONES_CACHE_VERSION, _matrix_hash(times), float(t_max), int(node_limit)])
    return cache_dir() / f"zones-{hashlib.sha256(key.encode()).hexdigest()[:20]}.npz"


def _read_cache(path: Path, times: np.ndarray, t_max: float) -> Zones | None:
    try:
        z = np.load(path, allow_pickle=False)
        meta = json.loads(str(z["meta"]))
        centers = z["centers"].astype(np.int64)
    except (OSError, KeyError, ValueError) as exc:
        log.warning("ignoring unreadable zones cache %s (%s)", path, exc)
        return None
    if centers.ndim != 1 or centers.size == 0 or centers.min() < 0 or centers.max() >= len(times):
        log.warning("ignoring zones cache %s: centres do not fit the network", path)
        return None
    return Zones(
        centers=centers,
        node_zone=assign_to_centers(times, centers),
        n_zones=len(centers),
        status=meta["status"],
        gap=meta["gap"],
        seconds=meta["seconds"],
        t_max=t_max,
        objective=meta["objective"],
        bound=meta["bound"],
        greedy_zones=meta["greedy_zones"],
        time_limit=meta["time_limit"],
        cached=True,
    )


def compute_zones(
    net: RoadNetwork | np.ndarray,
    *,
    t_max: float = 150.0,
    time_limit: float = 3600.0,
    node_limit: int = 1000,
    threads: int | None = None,
    use_cache: bool = True,
    msg: bool = False,
    refresh: bool = False,
) -> Zones:
    """Zones of the network: min-centre cover within ``t_max``, nodes to closest centre.

    Parameters
    ----------
    net
        The network (its ``times`` matrix is used) or an ``(n, n)`` travel-time matrix (s).
    t_max
        ``t_M`` (s): every node must be reachable from its centre within this time.
    time_limit
        HiGHS time limit (s): only a safety net, since where it stops depends on the machine
        and its load (a warning says so when it is hit). On time-out the best incumbent is
        used (never worse than greedy). Not part of the cache key.
    node_limit
        Deterministic budget: HiGHS stops after this many branch-and-bound nodes (0: none),
        so the same network and ``t_max`` give the same zones on every machine. Part of the
        cache key.
    threads
        HiGHS threads (``None``: HiGHS default).
    use_cache
        Read/write the result in :func:`~sumo_ridepool.network.cache_dir`.
    msg
        Show the HiGHS log.
    refresh
        Solve again even if cached and replace the cached result (e.g. with a longer
        ``time_limit``: the first solve for a network and ``t_max`` is otherwise kept).

    Returns
    -------
    Zones

    Raises
    ------
    ValueError
        If ``t_max`` or ``time_limit`` is not a positive finite number or ``times`` is not a
        non-empty square matrix.
    """
    times = net.times if isinstance(net, RoadNetwork) else np.asarray(net)
    if times.ndim != 2 or times.shape[0] != times.shape[1] or times.shape[0] == 0:
        msg_ = f"times must be a non-empty square matrix, got shape {times.shape}"
        raise ValueError(msg_)
    for key, value in (("t_max", t_max), ("time_limit", time_limit)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            msg_ = f"{key} must be a finite number > 0, got {value!r}"
            raise ValueError(msg_)
    t_max = float(t_max)
    time_limit = float(time_limit)
    node_limit = int(node_limit)
    if node_limit < 0:
        msg_ = f"node_limit must be >= 0, got {node_limit}"
        raise ValueError(msg_)
    path = _cache_file(times, t_max, node_limit) if use_cache else None
    if path is not None and path.is_file() and not refresh:
        cached = _read_cache(path, times, t_max)
        if cached is not None:
            from ..cache import touch

            touch(path)  # last use: the cache evicts the least recently used first
            log.info("zones: %d zones (t_M = %g s) read from cache %s", cached.n_zones, t_max, path)
            return cached

    t0 = _time.perf_counter()
    log.info(
        "zones: solving the set cover of %d nodes within t_M = %g s (HiGHS node limit %d, "
        "time limit %g s as a safety net); built once, reused by later runs on this network "
        "and t_M", times.shape[0], t_max, node_limit, time_limit,
    )
    cover = coverage(times, t_max)
    greedy = greedy_cover(cover)
    centers, info = solve_cover_ilp(
        cover, time_limit=time_limit, node_limit=node_limit, start=greedy, threads=threads,
        msg=msg,
    )
    status = str(info.get("status", "unknown"))
    if status.lower().startswith("time limit"):
        log.warning("zones ILP stopped at its wall-clock safety net (%g s) before the node "
                    "limit: these zones depend on the machine's speed and load; raise "
                    "rates.time_limit for a reproducible result", time_limit)
    bound = float(info.get("bound", math.nan))
    if centers is None or len(centers) > len(greedy):
        log.warning("zones ILP ended with %s and no better incumbent: greedy cover used", status)
        centers = greedy
        status = f"greedy ({status})"
    objective = float(len(centers))
    if not math.isfinite(bound) or bound > objective + 1e-6:
        bound = objective if status == "Optimal" else math.nan
    gap = 0.0 if status == "Optimal" else (
        (objective - bound) / objective if math.isfinite(bound) else math.nan
    )
    seconds = _time.perf_counter() - t0
    zones = Zones(
        centers=centers,
        node_zone=assign_to_centers(times, centers),
        n_zones=len(centers),
        status=status,
        gap=float(max(gap, 0.0)) if math.isfinite(gap) else math.nan,
        seconds=seconds,
        t_max=t_max,
        objective=objective,
        bound=bound,
        greedy_zones=len(greedy),
        time_limit=time_limit,
    )
    if path is not None:
        meta = {
            "status": zones.status,
            "gap": zones.gap,
            "seconds": zones.seconds,
            "objective": zones.objective,
            "bound": zones.bound,
            "greedy_zones": zones.greedy_zones,
            "time_limit": zones.time_limit,
            # what `cache list` shows
            "t_max": t_max, "node_limit": node_limit, "n_nodes": int(times.shape[0]),
            "net_file": str(getattr(net, "net_file", "") or ""),
        }
        tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")  # parallel runs never share it
        np.savez(tmp, centers=zones.centers, meta=np.array(json.dumps(meta)))
        tmp.replace(path)
        from ..cache import enforce_limit

        enforce_limit(keep=path, root=path.parent)
        log.info("zones: %d zones (%s) in %.1f s, cached as %s", zones.n_zones, zones.status,
                 seconds, path)
    return zones


def write_zones_csv(net: RoadNetwork, zones: Zones, path: str | Path) -> Path:
    """Write the node -> zone table: ``node_id, zone, center_node_id`` (one row per node)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["node_id", "zone", "center_node_id"])
        for node, zone in enumerate(zones.node_zone.tolist()):
            c = int(zones.centers[zone])
            w.writerow([net.node_ids[node], zone, net.node_ids[c] if c >= 0 else ""])
    return path


def read_zones_csv(net: RoadNetwork, path: str | Path) -> Zones:
    """Read a node -> zone table (the CSV of :func:`write_zones_csv`) for ``net``.

    The file is untrusted input: it must have the columns ``node_id`` and ``zone`` (and may
    have ``center_node_id``), name every node of the network exactly once, and use zone numbers
    ``0..M-1``.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        Naming the file, row and field of the first problem.
    """
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        msg = f"zones file not found: {path}"
        raise FileNotFoundError(msg)
    try:
        df = pd.read_csv(path, dtype=str, keep_default_na=False)
    except (ValueError, OSError) as exc:
        msg = f"{path}: not a readable CSV ({exc})"
        raise ValueError(msg) from exc
    missing = [c for c in ("node_id", "zone") if c not in df.columns]
    if missing:
        msg = (f"{path}: missing column(s) {', '.join(missing)} (expected node_id, zone, "
               "center_node_id)")
        raise ValueError(msg)
    index = {nid: k for k, nid in enumerate(net.node_ids)}
    node_zone = np.full(net.n_nodes, -1, dtype=np.int64)
    centers: dict[int, int] = {}
    for row, (nid, zone, center) in enumerate(
        zip(df["node_id"], df["zone"], df.get("center_node_id", [""] * len(df)), strict=True),
        start=2
    ):
        if nid not in index:
            msg = (f"{path}: row {row}: node_id {nid!r} is not a node of "
                   f"{net.net_file or 'the network'}")
            raise ValueError(msg)
        try:
            z = int(zone)
        except ValueError:
            msg = f"{path}: row {row}: zone {zone!r} is not an integer"
            raise ValueError(msg) from None
        if z < 0:
            msg = f"{path}: row {row}: zone {z} is negative"
            raise ValueError(msg)
        k = index[nid]
        if node_zone[k] >= 0:
            msg = f"{path}: row {row}: node_id {nid!r} appears twice"
            raise ValueError(msg)
        node_zone[k] = z
        if center:
            if center not in index:
                msg = f"{path}: row {row}: center_node_id {center!r} is not a node of the network"
                raise ValueError(msg)
            if centers.setdefault(z, index[center]) != index[center]:
                msg = f"{path}: row {row}: zone {z} has two centres"
                raise ValueError(msg)
    absent = np.flatnonzero(node_zone < 0)
    if absent.size:
        msg = (f"{path}: {absent.size} node(s) of the network have no zone, e.g. "
               f"{net.node_ids[int(absent[0])]!r}; the file was made for another network?")
        raise ValueError(msg)
    m = int(node_zone.max()) + 1
    empty = sorted(set(range(m)) - set(node_zone.tolist()))
    if empty:
        msg = f"{path}: zone numbers must be 0..{m - 1} without gaps; no node in zone {empty[0]}"
        raise ValueError(msg)
    ctr = np.array([centers.get(z, -1) for z in range(m)], dtype=np.int64)
    zones = Zones.from_node_zone(node_zone, ctr, m)
    log.info("zones: %d zones read from %s", m, path)
    return Zones(zones.centers, zones.node_zone, m, "file", math.nan, 0.0,
                 objective=float(m), t_max=math.nan)
