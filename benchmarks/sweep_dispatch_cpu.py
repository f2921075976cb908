"""Dispatch CPU per setting of a sweep, from its runs' epoch tables (not a test).

    python benchmarks/sweep_dispatch_cpu.py SWEEP_DIR [SWEEP_DIR ...] --by variant \\
        --baseline base [--pair scenario.seed] [--stages routes ilp] [--until-s 900] \\
        [--counts n_route_tasks]

The sweep table (``sweep.parquet``, as :mod:`benchmarks.paired_table` reads it) does not hold
the dispatcher's CPU seconds; every run directory (``SWEEP_DIR/runs/<run_id>``) does, per
epoch, in ``epochs.parquet`` (``d_t_dispatch_cpu_s`` and ``d_t_<stage>_cpu_s``). Printed per
setting of ``--by``: the dispatch CPU p50 / p95 / max over the epochs of all its runs pooled
(every epoch, the first included), the mean per run of the total and of the run's own p50 and
p95, the given stages' totals (``--until-s``: only the epochs up to that time, e.g. the
horizon, without the drain's) and the given counters' totals (``--counts``: the epoch columns
``d_<name>``, e.g. ``n_route_tasks``, summed per run; a counter a run lacks is NaN); then,
paired by ``--pair`` against ``--baseline``, the change of each run's total, p50, p95, stages
and counters in per cent (mean of the paired relative changes with its 95 % t interval,
:func:`sumo_ridepool.batch.paired.paired_stat`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from sumo_ridepool.batch.paired import paired_stat
from sumo_ridepool.parquet import read_frame


def run_figures(epochs: pd.DataFrame, stages: list[str],
                counts: tuple[str, ...] = ()) -> dict[str, float]:
    """One run's dispatch CPU figures over all its epochs (and its ``counts`` totals)."""
    v = epochs["d_t_dispatch_cpu_s"].astype(float)
    out = {"epochs": float(len(v)), "total": float(v.sum()), "p50": float(v.quantile(0.5)),
           "p95": float(v.quantile(0.95)), "max": float(v.max())}
    for st in stages:
        col = f"d_t_{st}_cpu_s"
        out[st] = float(epochs[col].sum()) if col in epochs.columns else float("nan")
    for c in counts:
        col = f"d_{c}"
        out[c] = float(epochs[col].sum()) if col in epochs.columns else float("nan")
    return out


def read_runs(sweeps: list[Path], by: str, pair: str, stages: list[str], *,
              until_s: float | None = None,
              counts: tuple[str, ...] = ()) -> tuple[pd.DataFrame, dict[str, np.ndarray]]:
    """Per run: the ``by`` and ``pair`` values and its figures; per setting: pooled epochs
    (only those at ``time_s <= until_s`` if given)."""
    rows: list[dict] = []
    pooled: dict[str, np.ndarray] = {}
    for d in sweeps:
        table = read_frame(d / "sweep.parquet")
        for _, r in table[table["status"] == "done"].iterrows():
            f = d / "runs" / str(r["run_id"]) / "epochs.parquet"
            if not f.is_file():
                print(f"warning: {f} missing, run left out", file=sys.stderr)
                continue
            ep = read_frame(f)
            if until_s is not None:
                ep = ep[ep["time_s"] <= until_s]
            key = str(r[by])
            rows.append({by: key, pair: r[pair], **run_figures(ep, stages, counts)})
            cpu = ep["d_t_dispatch_cpu_s"].to_numpy(float)
            pooled[key] = np.concatenate([pooled.get(key, np.empty(0)), cpu])
    return pd.DataFrame(rows), pooled


def _pct(base: pd.Series, other: pd.Series) -> str:
    st = paired_stat(np.zeros(len(base)).tolist(), (100.0 * (other / base - 1.0)).tolist())
    if st.n < 2:
        return f"{st.mean:+.1f} %"
    return f"{st.mean:+.1f} % [{st.low:+.1f}, {st.high:+.1f}]"


def render(runs: pd.DataFrame, pooled: dict[str, np.ndarray], by: str, pair: str,
           baseline: str, stages: list[str], counts: tuple[str, ...] = ()) -> str:
    """The two markdown tables."""
    head = [by, "runs", "epochs", "pooled p50 / p95 / max (s)", "per run: total (s)",
            "per run: p50 / p95 (s)", *(f"{s} (s)" for s in stages), *counts]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, g in runs.groupby(by, sort=False):
        v = pooled[str(key)]
        lines.append("| " + " | ".join([
            str(key), str(len(g)), f"{int(g['epochs'].sum())}",
            f"{np.quantile(v, 0.5):.2f} / {np.quantile(v, 0.95):.2f} / {v.max():.2f}",
            f"{g['total'].mean():.1f}", f"{g['p50'].mean():.2f} / {g['p95'].mean():.2f}",
            *(f"{g[s].mean():.1f}" for s in stages),
            *(f"{g[c].mean():,.0f}" for c in counts)]) + " |")
    base = runs[runs[by] == baseline].set_index(pair)
    head2 = [by, f"paired {pair}s", "Δ total CPU [95 % CI]", "Δ p50", "Δ p95",
             *(f"Δ {s}" for s in (*stages, *counts))]
    lines += ["", "| " + " | ".join(head2) + " |", "|" + "---|" * len(head2)]
    for key, g in runs.groupby(by, sort=False):
        if key == baseline:
            continue
        other = g.set_index(pair)
        common = other.index.intersection(base.index)
        b, m = base.loc[common], other.loc[common]
        lines.append("| " + " | ".join([
            str(key), str(len(common)), _pct(b["total"], m["total"]), _pct(b["p50"], m["p50"]),
            _pct(b["p95"], m["p95"]), *(_pct(b[s], m[s]) for s in (*stages, *counts))]) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command line."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sweep", nargs="+", type=Path)
    ap.add_argument("--by", default="variant")
    ap.add_argument("--baseline", required=True, help="the --by value of the baseline")
    ap.add_argument("--pair", default="scenario.seed")
    ap.add_argument("--stages", nargs="*", default=["routes", "ilp"])
    ap.add_argument("--until-s", type=float, default=None,
                    help="only the epochs at time_s <= this (e.g. the horizon: no drain)")
    ap.add_argument("--counts", nargs="*", default=[],
                    help="epoch counters d_<name> summed per run, e.g. n_route_tasks")
    args = ap.parse_args(argv)
    runs, pooled = read_runs(args.sweep, args.by, args.pair, args.stages, until_s=args.until_s,
                             counts=tuple(args.counts))
    if runs.empty or args.baseline not in set(runs[args.by]):
        print(f"no finished runs of {args.by} = {args.baseline}", file=sys.stderr)
        return 2
    print(render(runs, pooled, args.by, args.pair, args.baseline, args.stages,
                 tuple(args.counts)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
