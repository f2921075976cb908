"""The anticipation comparison of issue 6 on ``scenarios/manhattan.sumocfg`` (one table).

The runs are one variant axis of the project's Dask sweep (:mod:`sumo_ridepool.batch`; a
fresh process per run, ``--workers`` at a time, restartable: finished runs are kept):
baseline; rewards Gen_B LN with Θ ∈ {2, 4, 6}; rewards Rej_PF LN with Θ ∈ {1, 2}; artificial
Gen_B with Γ ∈ {1/80, 1/60, 1/40}; both together (Gen_B, Θ = 4, Γ = 1/60); and Γ ∈ {0.25, 0.5}
beyond the paper's range. Writes the sweep (``OUT/sweep.parquet``, ``OUT/runs/...``), prints a
Markdown table of rejection rate, mean wait, mean detour, VHT, users' cost and wall time and
writes it to ``OUT/table.md`` and ``OUT/table.json``.

Usage::

    python benchmarks/manhattan_anticipation.py --out runs/manhattan-anticipation [--workers 2]
        [--set scenario.mover=python]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import pandas as pd

from sumo_ridepool.batch.grid import Grid, Variant
from sumo_ridepool.batch.sweep import SweepConfig, run_sweep

ROOT = Path(__file__).resolve().parents[1]

RUNS = {
    "baseline": [],
    "rewards_gen_b_LN_theta=2": ["anticipation.technique=rewards", "anticipation.rate=gen_b", "anticipation.theta=2.0"],
    "rewards_gen_b_LN_theta=4": ["anticipation.technique=rewards", "anticipation.rate=gen_b", "anticipation.theta=4.0"],
    "rewards_gen_b_LN_theta=6": ["anticipation.technique=rewards", "anticipation.rate=gen_b", "anticipation.theta=6.0"],
    "rewards_rej_pf_LN_theta=1": ["anticipation.technique=rewards", "anticipation.rate=rej_pf", "anticipation.theta=1.0"],
    "rewards_rej_pf_LN_theta=2": ["anticipation.technique=rewards", "anticipation.rate=rej_pf", "anticipation.theta=2.0"],
    "artificial_gen_b_gamma=1-80": ["anticipation.technique=artificial", "anticipation.gamma=0.0125"],
    "artificial_gen_b_gamma=1-60": ["anticipation.technique=artificial", "anticipation.gamma=0.016666667"],
    "artificial_gen_b_gamma=1-40": ["anticipation.technique=artificial", "anticipation.gamma=0.025"],
    "both_gen_b_theta=4_gamma=1-60": ["anticipation.technique=both", "anticipation.theta=4.0", "anticipation.gamma=0.016666667"],
    # beyond the paper's Γ: with Eq. 6 costs an artificial request is only worth serving when
    # Γ·p_KO exceeds p_O × (drive + its direct time), i.e. Γ of a few tenths here
    "artificial_gen_b_gamma=0.25": ["anticipation.technique=artificial", "anticipation.gamma=0.25"],
    "artificial_gen_b_gamma=0.5": ["anticipation.technique=artificial", "anticipation.gamma=0.5"],
    "both_gen_b_theta=4_gamma=0.5": ["anticipation.technique=both", "anticipation.theta=4.0", "anticipation.gamma=0.5"],
}
KPIS = ("rejection_rate", "mean_wait_s", "mean_detour_s", "vht_h", "users_cost", "wall_s",
        "dispatch_s")


def grid(extra: list[str]) -> Grid:
    """The variant axis of :data:`RUNS` over the RTV dispatcher (plus ``--set`` overrides)."""
    g = Grid(base=["dispatcher.name=rtv", *extra])
    for name, sets in RUNS.items():
        g.add_variant(Variant.parse(f"{name}:{','.join(sets)}") if sets else Variant(name, ()))
    return g


def _artificial_assigned(d: Path) -> int:
    ep = pd.read_parquet(d / "epochs.parquet")
    col = "d_n_artificial_assigned"
    return int(ep[col].astype(float).sum()) if col in ep.columns else 0


def table(out: Path, df: pd.DataFrame) -> list[dict]:
    """One row per variant (in :data:`RUNS` order) from the sweep table."""
    rows = []
    by = {str(r["variant"]): r for r in df.to_dict("records")}
    for name in RUNS:
        r = by.get(name)
        if r is None or r["status"] != "done":
            rows.append({"run": name, "error": (r or {}).get("error", "not run")})
            continue
        row = {"run": name, **{k: r.get(k, math.nan) for k in KPIS}}
        row["artificial_assigned"] = _artificial_assigned(out / r["run_dir"])
        rows.append(row)
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("runs/manhattan-anticipation"),
                   help="sweep directory (finished runs in it are kept)")
    p.add_argument("--workers", type=int, default=2, help="local Dask worker processes")
    p.add_argument("--set", dest="extra", action="append", default=[], metavar="KEY=VALUE",
                   help="override for every run, e.g. --set scenario.mover=python")
    args = p.parse_args()
    res = run_sweep(SweepConfig(ROOT / "scenarios" / "manhattan.sumocfg", args.out,
                                grid(args.extra), workers=args.workers))
    rows = table(args.out, res.table)
    head = ("| run | rejection % | mean wait s | mean detour s | VHT h | users' cost $ | wall s |"
            " dispatch s | artificial assigned |")
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['run']} | failed: {r['error']} |||||||")
            continue
        lines.append(f"| {r['run']} | {100 * r['rejection_rate']:.2f} | {r['mean_wait_s']:.1f} | "
                     f"{r['mean_detour_s']:.1f} | {r['vht_h']:.1f} | {r['users_cost']:.3f} | "
                     f"{r['wall_s']:.0f} | {r['dispatch_s']:.0f} | {r['artificial_assigned']} |")
    text = "\n".join(lines)
    (args.out / "table.md").write_text(text + "\n")
    (args.out / "table.json").write_text(json.dumps(rows, indent=2, default=float))
    print(text)


if __name__ == "__main__":
    main()
