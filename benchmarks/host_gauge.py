"""A gauge of the host's speed: a fixed single-threaded workload timed beside a benchmark.

This VM's speed drifts by up to 1.8x within minutes (issue 21): the same run of the same
commands takes 196 s, then 251 s ten minutes later. A performance figure alone cannot tell a
slow code from a slow host; the gauge, run just before and just after the figure, measures the
host at that time, so a reader can put the figure per gauge second.

The workload resembles what the project spends its time on, each part fixed and seeded
(``numpy.random.default_rng(seed)``), its inputs built before the clock starts:

``dijkstra``  ``scipy.sparse.csgraph.dijkstra`` from 10 sources on a fixed random directed
              graph of 30,000 nodes and 150,000 edges (the route search's kind of work)
``argsort``   a stable ``numpy.argsort`` of 1,000,000 random 64-bit integers and a radix
              ``argsort`` of 1,000,000 16-bit keys (the RTV sorts)
``highs``     a fixed set-packing MIP solved to optimality by HiGHS (``highspy``, one
              thread, presolve on): the assignment ILP's kind of model
``python``    a pure-Python loop over small objects (``__slots__`` instances, dict and list
              operations): the per-vehicle Python of the epoch's set-up

None uses BLAS (so no thread pool to pin); HiGHS runs with ``threads = 1``. Each part is
timed with ``time.process_time()`` and ``time.perf_counter()``; the gauge is the **minimum
of ``repeats`` repetitions** per part (the parts interleaved, so a drift during the gauge
reaches all of them), summed. Each part returns a checksum of its answer, the same at every
call: the proof that the same work was timed.

Usage::

    python benchmarks/host_gauge.py                     # one gauge, printed
    python benchmarks/host_gauge.py --times 30 --json /tmp/g.json   # its own noise
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class GaugePart:
    """One part of the gauge: the minimum over the repetitions of its CPU and wall seconds.

    Attributes
    ----------
    name : str
        ``dijkstra``, ``argsort``, ``highs`` or ``python``.
    cpu_s, wall_s : float
        Minimum ``process_time`` and ``perf_counter`` seconds over the repetitions.
    checksum : str
        The answer of the work (the same at every call and repetition).
    """

    name: str
    cpu_s: float
    wall_s: float
    checksum: str


@dataclass(frozen=True)
class Gauge:
    """A gauge of the host's speed (see the module's docstring).

    Attributes
    ----------
    cpu_s, wall_s : float
        Sums of the parts' minimum CPU and wall seconds: the gauge.
    parts : tuple of GaugePart
        The parts.
    repeats : int
        Repetitions per part.
    checksum : str
        16 hex digits over every part's answer: equal calls did equal work.
    measured_at : float
        ``time.time()`` at the start.
    """

    cpu_s: float
    wall_s: float
    parts: tuple[GaugePart, ...]
    repeats: int
    checksum: str
    measured_at: float

    def to_dict(self) -> dict:
        """The gauge as a JSON-ready dict (``parts`` keyed by name)."""
        d = asdict(self)
        d["parts"] = {p.name: {"cpu_s": p.cpu_s, "wall_s": p.wall_s, "checksum": p.checksum}
                      for p in self.parts}
        return d


def _dijkstra(rng: np.random.Generator) -> Callable[[], str]:
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    n, m = 30_000, 150_000
    graph = csr_matrix((rng.integers(1, 100, m).astype(np.float64),
                        (rng.integers(0, n, m), rng.integers(0, n, m))), shape=(n, n))
    sources = rng.integers(0, n, 10)

    def run() -> str:
        dist = dijkstra(graph, directed=True, indices=sources)
        finite = dist[np.isfinite(dist)]
        return f"{int(finite.sum())}/{finite.size}"

    return run


def _argsort(rng: np.random.Generator) -> Callable[[], str]:
    wide = rng.integers(0, 2**62, 1_000_000, dtype=np.int64)
    keys = rng.integers(0, 2**16, 1_000_000, dtype=np.int64).astype(np.uint16)

    def run() -> str:
        a = np.argsort(wide, kind="stable")
        b = np.argsort(keys, kind="stable")
        return f"{int(a[::997].sum())}/{int(b[::997].sum())}"

    return run


def _highs(rng: np.random.Generator) -> Callable[[], str]:
    import highspy

    from sumo_ridepool.highs import silence_banner

    # the assignment ILP's form: one row per vehicle (one column at most), one per request;
    # each column a vehicle and 1-2 requests near it, cost = a reward of its requests
    n_veh, per_veh, n_req = 80, 5, 160
    n_rows, n_cols = n_veh + n_req, n_veh * per_veh
    cols = []
    for v in range(n_veh):
        for _ in range(per_veh):
            near = (2 * v + rng.integers(-6, 7, rng.integers(1, 3))) % n_req
            cols.append(np.concatenate([[v], n_veh + np.unique(near)]))
    start = np.concatenate([[0], np.cumsum([len(c) for c in cols])]).astype(np.int32)
    index = np.concatenate(cols).astype(np.int32)
    cost = np.array([-(100.0 * (len(c) - 1)) + rng.integers(0, 60) for c in cols])
    silence_banner()

    def run() -> str:
        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("threads", 1)
        h.setOptionValue("random_seed", 21)
        h.setOptionValue("mip_rel_gap", 0.0)
        h.setOptionValue("mip_max_nodes", 2000)  # a bound in work, never in time
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = n_cols, n_rows
        lp.col_cost_ = cost
        lp.col_lower_, lp.col_upper_ = np.zeros(n_cols), np.ones(n_cols)
        lp.row_lower_ = np.full(n_rows, -highspy.kHighsInf)
        lp.row_upper_ = np.ones(n_rows)
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_, lp.a_matrix_.index_ = start, index
        lp.a_matrix_.value_ = np.ones(len(index))
        lp.integrality_ = [highspy.HighsVarType.kInteger] * n_cols
        h.passModel(lp)
        highspy.Highs.resetGlobalScheduler(True)  # one thread, whatever ran before
        h.run()
        return f"{h.getInfo().objective_function_value:.0f}"

    return run


class _Item:
    __slots__ = ("cost", "key", "load")

    def __init__(self, key: int, cost: float, load: int) -> None:
        self.key, self.cost, self.load = key, cost, load


def _python(rng: np.random.Generator) -> Callable[[], str]:
    seeds = rng.integers(0, 1000, 40_000).tolist()

    def run() -> str:
        items = [_Item(k, s * 0.5, s % 7) for k, s in enumerate(seeds)]
        by_load: dict[int, list[_Item]] = {}
        for it in items:
            by_load.setdefault(it.load, []).append(it)
        total = 0.0
        for group in by_load.values():
            best = min(group, key=lambda it: (it.cost, it.key))
            total += best.cost + sum(it.cost for it in group if it.cost > best.cost + 100)
        pairs = sorted((it.cost, it.key) for it in items[::3])
        return f"{total:.1f}/{pairs[len(pairs) // 2][1]}"

    return run


def measure(*, repeats: int = 3, seed: int = 21) -> Gauge:
    """Run the gauge once: every part ``repeats`` times, the minimum of each kept.

    Parameters
    ----------
    repeats : int
        Repetitions per part (>= 1).
    seed : int
        Seed of the parts' fixed inputs (the gauge of record uses 21).

    Returns
    -------
    Gauge
        The parts' minimum CPU and wall seconds, their sum and the answers' checksum.

    Raises
    ------
    ValueError
        If ``repeats`` < 1.
    """
    if repeats < 1:
        msg = f"repeats must be >= 1, got {repeats}"
        raise ValueError(msg)
    t_start = time.time()
    makers = (("dijkstra", _dijkstra), ("argsort", _argsort), ("highs", _highs),
              ("python", _python))
    runs = [(name, make(np.random.default_rng([seed, k])))
            for k, (name, make) in enumerate(makers)]
    for _name, run in runs:  # warm up: imports, first-call caches, untimed
        run()
    best: dict[str, tuple[float, float, str]] = {name: (math.inf, math.inf, "")
                                                  for name, _ in runs}
    for _ in range(repeats):
        for name, run in runs:
            c0, w0 = time.process_time(), time.perf_counter()
            answer = run()
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            b_cpu, b_wall, b_answer = best[name]
            if b_answer and b_answer != answer:
                msg = f"host gauge part {name}: answers differ ({b_answer} != {answer})"
                raise RuntimeError(msg)
            best[name] = (min(b_cpu, cpu), min(b_wall, wall), answer)
    parts = tuple(GaugePart(name, c, w, a) for name, (c, w, a) in best.items())
    digest = hashlib.sha256("|".join(p.checksum for p in parts).encode()).hexdigest()[:16]
    return Gauge(cpu_s=sum(p.cpu_s for p in parts), wall_s=sum(p.wall_s for p in parts),
                 parts=parts, repeats=repeats, checksum=digest, measured_at=t_start)


def gauge_dict(*, repeats: int = 3) -> dict:
    """:func:`measure` as a JSON-ready dict (what the benchmarks store)."""
    return measure(repeats=repeats).to_dict()


def per_gauge(cpu_s: float | None, gauge: dict | None) -> float | None:
    """``cpu_s`` per gauge CPU second (the mean of ``gauge``'s ``before`` and ``after``).

    Parameters
    ----------
    cpu_s : float or None
        A figure's CPU seconds.
    gauge : dict or None
        ``{"before": gauge_dict(), "after": gauge_dict()}`` (either may be missing).

    Returns
    -------
    float or None
        ``None`` if there is no figure or no gauge.
    """
    g = gauge_mean(gauge)
    return None if cpu_s is None or g is None else float(cpu_s) / g


def gauge_mean(gauge: dict | None) -> float | None:
    """Mean CPU seconds of the gauges stored in ``{"before": ..., "after": ...}``, or
    ``None`` if there is none (an older result)."""
    if not isinstance(gauge, dict):
        return None
    vals = [g["cpu_s"] for g in (gauge.get("before"), gauge.get("after"))
            if isinstance(g, dict) and isinstance(g.get("cpu_s"), (int, float))
            and g["cpu_s"] > 0]
    return statistics.fmean(vals) if vals else None


def summarise(values: list[float]) -> dict:
    """Mean, standard deviation, coefficient of variation, min and max of ``values``."""
    mean = statistics.fmean(values)
    sd = statistics.stdev(values) if len(values) > 1 else 0.0
    return {"n": len(values), "mean": mean, "sd": sd, "cv": sd / mean if mean else math.nan,
            "min": min(values), "max": max(values)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--times", type=int, default=1, help="gauges in a row (its own noise)")
    ap.add_argument("--repeats", type=int, default=3, help="repetitions per part")
    ap.add_argument("--json", type=Path, default=None, help="write every gauge here")
    args = ap.parse_args(argv)
    if args.times < 1 or args.repeats < 1:
        print("--times and --repeats must be >= 1", file=sys.stderr)
        return 2
    gauges = []
    for k in range(args.times):
        g = measure(repeats=args.repeats)
        gauges.append(g.to_dict())
        print(f"gauge {k + 1}: CPU {g.cpu_s:.3f} s, wall {g.wall_s:.3f} s ("
              + ", ".join(f"{p.name} {p.cpu_s:.3f}" for p in g.parts)
              + f"), checksum {g.checksum}", flush=True)
    if args.times > 1:
        s = summarise([g["cpu_s"] for g in gauges])
        print(f"CPU over {s['n']} gauges: mean {s['mean']:.3f} s, sd {s['sd']:.3f} s, "
              f"CV {s['cv']:.1%}, min {s['min']:.3f}, max {s['max']:.3f}")
    if args.json is not None:
        args.json.write_text(json.dumps({"gauges": gauges}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
