"""The anticipation comparison of issue 6 on ``scenarios/manhattan.sumocfg`` (one table).

The runs are one variant axis of the project's Dask sweep (:mod:`sumo_ridepool.batch`; a
fresh process per run, ``--workers`` at a time, restartable: finished runs are kept):
baseline; rewards Gen_B LN with Θ ∈ {2, 4, 6}; rewards Rej_PF LN with Θ ∈ {1, 2}; artificial
Gen_B with Γ ∈ {1/80, 1/60, 1/40}; both together (Gen_B, Θ = 4, Γ = 1/60); and Γ ∈ {0.25, 0.5}
beyond the paper's range. Writes the sweep (``OUT/sweep.parquet``, ``OUT/runs/...``), prints a
Markdown table of rejection rate, mean wait, mean detour, VHT, users' cost and wall time and
writes it to ``OUT/table.md`` and ``OUT/table.json``.

A run that fails fails the benchmark: ``FAILED: <variant>: <error>`` for each, exit code 1,
no table. ``--scenario`` and ``--variants`` (a comma list of :data:`RUNS` names) run the same
code on another scenario or a subset; ``--tiny`` is the test suite's size: the built-in
scenario (written into ``OUT/scenario``) on a 5 x 5 grid, 3 vehicles, 20 requests in 120 s,
the matrix mover, three variants (baseline, rewards Θ = 2, artificial Γ = 0.5), one worker.

Usage::

    python benchmarks/manhattan_anticipation.py --out runs/manhattan-anticipation [--workers 2]
        [--set scenario.mover=python]
    python benchmarks/manhattan_anticipation.py --tiny --out /tmp/anticipation-tiny
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import pandas as pd

from sumo_ridepool.batch.grid import Grid, Variant
from sumo_ridepool.batch.sweep import SweepConfig, run_sweep
from sumo_ridepool.parquet import read_frame

ROOT = Path(__file__).resolve().parents[1]

RUNS = {
    "baseline": [],
    "rewards_gen_b_LN_theta=2": [
        "anticipation.technique=rewards",
        "anticipation.rate=gen_b",
        "anticipation.theta=2.0",
    ],
    "rewards_gen_b_LN_theta=4": [
        "anticipation.technique=rewards",
        "anticipation.rate=gen_b",
        "anticipation.theta=4.0",
    ],
    "rewards_gen_b_LN_theta=6": [
        "anticipation.technique=rewards",
        "anticipation.rate=gen_b",
        "anticipation.theta=6.0",
    ],
    "rewards_rej_pf_LN_theta=1": [
        "anticipation.technique=rewards",
        "anticipation.rate=rej_pf",
        "anticipation.theta=1.0",
    ],
    "rewards_rej_pf_LN_theta=2": [
        "anticipation.technique=rewards",
        "anticipation.rate=rej_pf",
        "anticipation.theta=2.0",
    ],
    "artificial_gen_b_gamma=1-80": [
        "anticipation.technique=artificial",
        "anticipation.gamma=0.0125",
    ],
    "artificial_gen_b_gamma=1-60": [
        "anticipation.technique=artificial",
        "anticipation.gamma=0.016666667",
    ],
    "artificial_gen_b_gamma=1-40": [
        "anticipation.technique=artificial",
        "anticipation.gamma=0.025",
    ],
    "both_gen_b_theta=4_gamma=1-60": [
        "anticipation.technique=both",
        "anticipation.theta=4.0",
        "anticipation.gamma=0.016666667",
    ],
    # beyond the paper's Γ: with Eq. 6 costs an artificial request is only worth serving when
    # Γ·p_KO exceeds p_O × (drive + its direct time), i.e. Γ of a few tenths here
    "artificial_gen_b_gamma=0.25": ["anticipation.technique=artificial", "anticipation.gamma=0.25"],
    "artificial_gen_b_gamma=0.5": ["anticipation.technique=artificial", "anticipation.gamma=0.5"],
    "both_gen_b_theta=4_gamma=0.5": [
        "anticipation.technique=both",
        "anticipation.theta=4.0",
        "anticipation.gamma=0.5",
    ],
}
#: the built-in scenario at the test suite's size (``--tiny``)
TINY_SETS = ["build.grid=5", "build.n_requests=20", "build.window_s=120",
             "scenario.horizon_s=120", "scenario.drain_s=300", "fleet.size=3",
             "scenario.mover=python"]
TINY_VARIANTS = "baseline,rewards_gen_b_LN_theta=2,artificial_gen_b_gamma=0.5"
KPIS = ("rejection_rate", "mean_wait_s", "mean_detour_s", "vht_h", "users_cost", "wall_s",
        "dispatch_s")


def grid(extra: list[str], names: list[str] | None = None) -> Grid:
    """The variant axis of :data:`RUNS` (or of its ``names``) over the RTV dispatcher (plus
    ``--set`` overrides)."""
    g = Grid(base=["dispatcher.name=rtv", *extra])
    for name, sets in RUNS.items():
        if names is not None and name not in names:
            continue
        g.add_variant(Variant.parse(f"{name}:{','.join(sets)}") if sets else Variant(name, ()))
    return g


def _artificial_assigned(d: Path) -> int:
    ep = read_frame(d / "epochs.parquet")
    col = "d_n_artificial_assigned"
    return int(ep[col].astype(float).sum()) if col in ep.columns else 0


def table(out: Path, df: pd.DataFrame, names: list[str] | None = None) -> list[dict]:
    """One row per variant (in :data:`RUNS` order, ``names`` only if given) from the sweep
    table."""
    rows = []
    by = {str(r["variant"]): r for r in df.to_dict("records")}
    for name in names or RUNS:
        r = by.get(name)
        if r is None or r["status"] != "done":
            rows.append({"run": name, "error": (r or {}).get("error", "not run")})
            continue
        row = {"run": name, **{k: r.get(k, math.nan) for k in KPIS}}
        row["artificial_assigned"] = _artificial_assigned(out / r["run_dir"])
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("runs/manhattan-anticipation"),
                   help="sweep directory (finished runs in it are kept)")
    p.add_argument("--workers", type=int, default=2, help="local Dask worker processes")
    p.add_argument("--set", dest="extra", action="append", default=[], metavar="KEY=VALUE",
                   help="override for every run, e.g. --set scenario.mover=python")
    p.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "manhattan.sumocfg")
    p.add_argument("--variants", default="", help="comma list of run names (default: all)")
    p.add_argument("--tiny", action="store_true", help="the built-in scenario, tiny (tests)")
    args = p.parse_args(argv)
    if args.tiny:
        from sumo_ridepool.builtin import write_builtin

        args.scenario = write_builtin(args.out / "scenario")
        args.extra = [*TINY_SETS, *args.extra]
        args.variants = args.variants or TINY_VARIANTS
        args.workers = 1
    names = [n.strip() for n in args.variants.split(",") if n.strip()] or None
    unknown = sorted(set(names or ()) - set(RUNS))
    if unknown:
        print(f"unknown variant(s) {', '.join(unknown)}; known: {', '.join(RUNS)}",
              file=sys.stderr)
        return 2
    res = run_sweep(SweepConfig(args.scenario, args.out, grid(args.extra, names),
                                workers=args.workers, progress=not args.tiny))
    rows = table(args.out, res.table, names)
    failed = [r for r in rows if "error" in r]
    for r in failed:  # a failed run fails the benchmark: no table
        print(f"FAILED: {r['run']}: {r['error']}", file=sys.stderr)
    if failed:
        return 1
    head = ("| run | rejection % | mean wait s | mean detour s | VHT h | users' cost $ | wall s |"
            " dispatch s | artificial assigned |")
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['run']} | {100 * r['rejection_rate']:.2f} | {r['mean_wait_s']:.1f} | "
                     f"{r['mean_detour_s']:.1f} | {r['vht_h']:.1f} | {r['users_cost']:.3f} | "
                     f"{r['wall_s']:.0f} | {r['dispatch_s']:.0f} | {r['artificial_assigned']} |")
    text = "\n".join(lines)
    (args.out / "table.md").write_text(text + "\n")
    (args.out / "table.json").write_text(json.dumps(rows, indent=2, default=float))
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
