"""benchmarks/paired_table.py: paired differences and the relative change per unit."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd
import pytest

_SPEC = importlib.util.spec_from_file_location(
    "paired_table", Path(__file__).resolve().parents[1] / "benchmarks" / "paired_table.py")
pt = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(pt)


def _sweep():
    rows = []
    for unit, (base, new) in {"s1": (50, 20), "s2": (40, 30), "s3": (60, 30)}.items():
        for n, late in ((0, base), (1, new)):
            rows.append({"status": "done", "variant": unit, "n": n, "served": 100,
                         "wait_violations": late, "rejection_rate": 0.1, "mean_wait_s": 1.0,
                         "mean_delay_s": 1.0, "vht_h": 1.0})
    rows.append({**rows[-1], "status": "failed", "wait_violations": 0})  # left out
    return pd.DataFrame(rows)


def test_relative_change_is_paired_per_unit():
    out = pt.relative(_sweep(), ["n"], {"n": "0"}, "variant", "late_share")
    line = out.splitlines()[-1]
    # s1: 20/50 - 1 = -60 %, s2: -25 %, s3: -50 %; mean -45 %
    assert "s1: -60.0, s2: -25.0, s3: -50.0" in line
    assert line.split("|")[2].strip().startswith("-45.00 [")
    assert line.rstrip().endswith("| 3 |")


def test_table_differences_match_the_relative_units():
    out = pt.table(_sweep(), ["n"], {"n": "0"}, "variant", ["late_share"])
    base, new = out.splitlines()[2:4]
    assert "50.00" in base and "(baseline)" in base
    assert new.split("|")[3].strip().startswith("-23.33 [")  # mean of -30, -10, -30 pp
    with pytest.raises(KeyError):
        pt.relative(_sweep(), ["n"], {"n": "0"}, "variant", "no_such_kpi")


def test_marginal_is_the_ratio_of_the_mean_paired_differences():
    rows = []
    # (served, vht) baseline -> method per unit: +10/+2, +20/+3, +30/+7 -> 12/60 = 0.2 h each
    for unit, ((bs, bv), (ms, mv)) in {"s1": ((100, 20.0), (110, 22.0)),
                                       "s2": ((100, 20.0), (120, 23.0)),
                                       "s3": ((100, 20.0), (130, 27.0))}.items():
        for n, served, vht in ((0, bs, bv), (1, ms, mv)):
            rows.append({"status": "done", "variant": unit, "n": n, "served": served,
                         "wait_violations": 0, "vht_h": vht})
    out = pt.marginal(pd.DataFrame(rows), ["n"], {"n": "0"}, "variant")
    line = out.splitlines()[-1].split("|")
    assert line[2].strip().startswith("+20.00 [")  # Δ served
    assert line[3].strip().startswith("+4.00 [")  # Δ VHT
    assert line[4].strip().startswith("0.200 [")  # ΔVHT/Δserved = 4 / 20
    assert line[5].strip() == "0.200"  # baseline VHT per served: 60 / 300
    assert line[6].strip() == "100 %" and line[7].strip() == "3"


def _budget_sweep():
    """Baseline (n=0), a reference family (r1, r2) and a challenger family (c1, c2) on 3
    seeds: rejection rate and VHT per seed chosen so the relative changes are round."""
    rows = []
    spec = {  # variant: (rejection factor per seed, VHT factor per seed)
        "base": ((1.0, 1.0, 1.0), (1.0, 1.0, 1.0)),
        "r1": ((0.98, 0.98, 0.98), (1.04, 1.04, 1.04)),
        "r2": ((0.95, 0.94, 0.96), (1.08, 1.08, 1.08)),
        "c1": ((0.91, 0.92, 0.90), (1.06, 1.06, 1.06)),
        "c2": ((0.97, 0.97, 0.97), (1.01, 1.01, 1.01)),
    }
    for v, (rej, vht) in spec.items():
        for seed, (fr, fv) in enumerate(zip(rej, vht, strict=True), start=1):
            rows.append({"status": "done", "variant": v, "scenario.seed": seed,
                         "rejection_rate": 0.4 * fr, "vht_h": 500.0 * fv,
                         "served": 3000 + round(3000 * (1 - fr) * 0.6)})
    return pd.DataFrame(rows)


def test_budgets_pick_the_best_setting_within_each_budget():
    out = pt.budgets(_budget_sweep(), ["variant"], {"variant": "base"}, "scenario.seed",
                     limits=[0.5, 2, 5, 10], families=[("today", ["r1", "r2"]),
                                                        ("new", ["c1", "c2"])])
    rows = [line.split("|")[1:-1] for line in out.splitlines()[2:]]
    cells = [[c.strip() for c in r] for r in rows]
    assert [c[1] for c in cells] == ["baseline (none within)", "baseline (none within)",
                                     "r1", "r2"]
    assert [c[5] for c in cells] == ["baseline (none within)", "c2", "c2", "c1"]
    assert cells[3][2].startswith("-5.00 [") and cells[3][3].startswith("+8.00 [")
    assert cells[3][6].startswith("-9.00 [")
    # c1 against r2 paired per seed: 0.91/0.95, 0.92/0.94, 0.90/0.96 -> mean -4.22 %
    assert cells[3][9].startswith("-4.2")
    assert cells[3][10] == "yes" and cells[3][11] == "3"
    assert cells[0][9] == "–" and cells[0][10] == "–"
    # +2 %: c2 (-3 % every seed) against doing nothing (0); +5 %: c2 against r1 (-2 %)
    assert cells[1][9].startswith("-3.00") and cells[1][10] == "yes"
    assert cells[2][9].startswith("-1.02") and cells[2][10] == "yes"
    with pytest.raises(ValueError, match="two --family"):
        pt.budgets(_budget_sweep(), ["variant"], {"variant": "base"}, "scenario.seed",
                   limits=[5], families=[("today", ["r1"])])


def test_a_run_two_sweeps_hold_counts_once_and_a_clash_is_an_error():
    df = _budget_sweep()
    twice = pd.concat([df, df[df["variant"].isin(["base", "r1"])]], ignore_index=True)
    a = pt.relative(df, ["variant"], {"variant": "base"}, "scenario.seed", "rejection_rate")
    b = pt.relative(twice, ["variant"], {"variant": "base"}, "scenario.seed", "rejection_rate")
    assert a == b
    clash = twice.copy()
    clash.loc[clash.index[-1], "vht_h"] += 1.0
    with pytest.raises(ValueError, match="different results"):
        pt.table(clash, ["variant"], {"variant": "base"}, "scenario.seed", ["vht_h"])
