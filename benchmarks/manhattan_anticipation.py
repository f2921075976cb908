"""The anticipation comparison of issue 6 on ``scenarios/manhattan.sumocfg`` (one table).

Runs (each its own process, ``--workers`` at a time): baseline; rewards Gen_B LN with
Θ ∈ {2, 4, 6}; rewards Rej_PF LN with Θ ∈ {1, 2}; artificial Gen_B with Γ ∈ {1/80, 1/60,
1/40}; both together (Gen_B, Θ = 4, Γ = 1/60); and Γ ∈ {0.25, 0.5} beyond the paper's range. Prints a Markdown table of rejection rate,
mean wait, mean detour, VHT, users' cost and wall time and writes it to ``OUT/table.md``.

Usage::

    python benchmarks/manhattan_anticipation.py --out runs/manhattan-anticipation [--workers 2]
        [--set scenario.mover=python]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

RUNS = {
    "baseline": [],
    "rewards gen_b LN Θ=2": ["anticipation.technique=rewards", "anticipation.rate=gen_b", "anticipation.theta=2.0"],
    "rewards gen_b LN Θ=4": ["anticipation.technique=rewards", "anticipation.rate=gen_b", "anticipation.theta=4.0"],
    "rewards gen_b LN Θ=6": ["anticipation.technique=rewards", "anticipation.rate=gen_b", "anticipation.theta=6.0"],
    "rewards rej_pf LN Θ=1": ["anticipation.technique=rewards", "anticipation.rate=rej_pf", "anticipation.theta=1.0"],
    "rewards rej_pf LN Θ=2": ["anticipation.technique=rewards", "anticipation.rate=rej_pf", "anticipation.theta=2.0"],
    "artificial gen_b Γ=1/80": ["anticipation.technique=artificial", "anticipation.gamma=0.0125"],
    "artificial gen_b Γ=1/60": ["anticipation.technique=artificial", "anticipation.gamma=0.016666667"],
    "artificial gen_b Γ=1/40": ["anticipation.technique=artificial", "anticipation.gamma=0.025"],
    "both gen_b Θ=4 Γ=1/60": ["anticipation.technique=both", "anticipation.theta=4.0", "anticipation.gamma=0.016666667"],
    # beyond the paper's Γ: with Eq. 6 costs an artificial request is only worth serving when
    # Γ·p_KO exceeds p_O × (drive + its direct time), i.e. Γ of a few tenths here
    "artificial gen_b Γ=0.25": ["anticipation.technique=artificial", "anticipation.gamma=0.25"],
    "artificial gen_b Γ=0.5": ["anticipation.technique=artificial", "anticipation.gamma=0.5"],
    "both gen_b Θ=4 Γ=0.5": ["anticipation.technique=both", "anticipation.theta=4.0", "anticipation.gamma=0.5"],
}


def run_one(name: str, sets: list[str], out: Path, extra: list[str]) -> dict:
    d = out / name.replace(" ", "_").replace("/", "-").replace("=", "")
    if not (d / "summary.json").is_file() or not json.loads((d / "summary.json").read_text())["complete"]:
        cmd = [sys.executable, "-m", "sumo_ridepool", str(ROOT / "scenarios" / "manhattan.sumocfg"),
               "--out", str(d), "--quiet", "--overwrite"]
        for s in ["dispatcher.name=rtv", *sets, *extra]:
            cmd += ["--set", s]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            return {"run": name, "error": proc.stderr.strip().splitlines()[-1:]}
    s = json.loads((d / "summary.json").read_text())
    return {"run": name, **{k: s[k] for k in ("requests", "served", "rejected", "rejection_rate",
                                              "mean_wait_s", "mean_detour_s", "vht_h", "users_cost",
                                              "wall_s", "dispatch_s")},
            "artificial_assigned": _artificial_assigned(d)}


def _artificial_assigned(d: Path) -> int:
    import pandas as pd

    ep = pd.read_parquet(d / "epochs.parquet")
    col = "d_n_artificial_assigned"
    return int(ep[col].astype(float).sum()) if col in ep.columns else 0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("runs/manhattan-anticipation"))
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--set", dest="extra", action="append", default=[])
    args = p.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(args.workers) as pool:
        rows = list(pool.map(lambda kv: run_one(kv[0], kv[1], args.out, args.extra), RUNS.items()))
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
    table = "\n".join(lines)
    (args.out / "table.md").write_text(table + "\n")
    (args.out / "table.json").write_text(json.dumps(rows, indent=2))
    print(table)


if __name__ == "__main__":
    main()
