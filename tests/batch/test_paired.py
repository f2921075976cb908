"""Paired differences with t intervals (sumo_ridepool.batch.paired) on constructed tables."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from sumo_ridepool.batch.paired import (
    compare,
    paired_stat,
    parse_filters,
    to_markdown,
    write_paired,
)


def test_interval_matches_the_t_formula_and_a_paired_t_test():
    base = [40.0, 38.5, 41.0, 39.0, 40.5]
    meth = [38.0, 37.5, 39.5, 38.5, 38.0]
    st = paired_stat(base, meth)
    d = np.subtract(meth, base)
    half = stats.t.ppf(0.975, 4) * d.std(ddof=1) / math.sqrt(5)
    assert st.n == 5 and st.mean == pytest.approx(d.mean())
    assert (st.low, st.high) == pytest.approx((d.mean() - half, d.mean() + half))
    assert st.verdict == "lower"
    # the interval excludes 0 exactly when the paired t test rejects at 5 %
    assert stats.ttest_rel(meth, base).pvalue < 0.05
    # the same means without pairing structure: differences of mixed sign -> inside noise
    noisy = paired_stat(base, [41.0, 36.0, 42.0, 37.0, 39.0])
    assert noisy.low < 0 < noisy.high and noisy.verdict == "inside noise"
    assert paired_stat([1.0], [2.0]).verdict == "n < 2"
    nan = paired_stat([1.0, float("nan"), 3.0], [2.0, 5.0, 3.5])
    assert nan.n == 2 and nan.mean == pytest.approx(0.75)
    with pytest.raises(ValueError, match="equal lengths"):
        paired_stat([1.0, 2.0], [1.0])


def _table():
    rows = []
    rng = np.random.default_rng(0)
    for fleet in (10, 20):
        for seed in range(1, 7):
            noise = rng.normal(0, 0.05)  # shared by every method of this seed: removed by pairing
            for tech, theta, effect in (
                ("none", 0.0, 0.0),
                ("rewards", 2.0, -0.01),
                ("rewards", 4.0, 0.0),
            ):
                rows.append({"run_id": f"{fleet}-{seed}-{theta}", "status": "done",
                             "fleet.size": fleet, "scenario.seed": seed,
                             "anticipation.technique": tech, "anticipation.theta": theta,
                             "rejection_rate": 0.4 + noise + effect
                             + (rng.normal(0, 0.001) if theta == 4.0 else 0.0),
                             "vht_h": 100.0 + 10 * noise + (5.0 if theta else 0.0),
                             "mean_wait_s": 200.0})
    df = pd.DataFrame(rows)
    return df.sample(frac=1.0, random_state=1)  # row order must not matter


def test_compare_pairs_by_seed_within_the_context():
    df = _table()
    axes = ["fleet.size", "anticipation.technique", "anticipation.theta", "scenario.seed"]
    out = compare(df, axes)
    assert set(out["comparison"]) == {
        "technique=rewards, theta=2; fleet.size=10", "technique=rewards, theta=2; fleet.size=20",
        "technique=rewards, theta=4; fleet.size=10", "technique=rewards, theta=4; fleet.size=20"}
    rej = out[(out["metric"] == "rejection rate")].set_index("comparison")
    r2 = rej.loc["technique=rewards, theta=2; fleet.size=10"]
    assert r2["n_pairs"] == 6 and r2["mean_diff"] == pytest.approx(-1.0)  # pp
    assert r2["verdict"] == "lower" and r2["ci_high"] < 0 and r2["note"] == ""
    assert rej.loc["technique=rewards, theta=4; fleet.size=20", "verdict"] == "inside noise"
    vht = out[(out["metric"] == "VHT")].set_index("comparison")
    assert vht.loc["technique=rewards, theta=4; fleet.size=10", "mean_diff"] == pytest.approx(5.0)
    assert vht.loc["technique=rewards, theta=4; fleet.size=10", "rel_diff_pct"] == pytest.approx(
        500.0 / vht.loc["technique=rewards, theta=4; fleet.size=10", "baseline_mean"])
    # a constant metric: zero difference, zero-width interval containing 0
    w = out[out["metric"] == "mean wait"].iloc[0]
    assert w["mean_diff"] == 0 and w["verdict"] == "inside noise"


def test_missing_seeds_failed_runs_and_explicit_baseline(tmp_path):
    df = _table()
    df = df[~((df["anticipation.theta"] == 2.0) & (df["scenario.seed"] == 3))]
    df.loc[(df["anticipation.theta"] == 4.0) & (df["scenario.seed"] == 1), "status"] = "failed"
    axes = ["fleet.size", "anticipation.technique", "anticipation.theta", "scenario.seed"]
    out = compare(df, axes)
    n = out[out["metric"] == "rejection rate"].set_index("comparison")["n_pairs"]
    assert n["technique=rewards, theta=2; fleet.size=10"] == 5
    assert n["technique=rewards, theta=4; fleet.size=10"] == 5
    # Θ = 2 as the baseline of Θ = 4 (and of technique none)
    f = parse_filters(["anticipation.theta=2"])
    out2 = compare(df, axes, baseline=f)
    assert set(out2["baseline"]) == {"technique=rewards, theta=2"}
    md = write_paired(df, axes, tmp_path)
    assert md is not None and (tmp_path / "paired.csv").is_file()
    text = md.read_text()
    assert "inside noise" in text and "| technique=rewards, theta=2; fleet.size=10 |" in text
    rows = [ln for ln in text.splitlines() if ln.startswith("|")]
    assert len({ln.count("|") for ln in rows}) == 1  # a context label adds no column
    assert len(pd.read_csv(tmp_path / "paired.csv")) == len(out)
    with pytest.raises(ValueError, match="COLUMN=VALUE"):
        parse_filters(["theta"])
    with pytest.raises(ValueError, match="not a column"):
        compare(df, axes, baseline={"nope": 1})


def test_no_baseline_or_few_pairs_are_said():
    df = _table()
    axes = ["fleet.size", "anticipation.technique", "anticipation.theta", "scenario.seed"]
    assert compare(df[df["anticipation.technique"] != "none"], axes).empty
    few = compare(df[df["scenario.seed"] <= 3], axes)
    assert (few["note"] == "only 3 pairs (< 5)").all()
    assert "only 3 pairs" in to_markdown(few)


def test_variants_are_methods_or_a_context():
    rows = []
    for seed in range(1, 6):
        for w, shift in (("w120", 0.2), ("w300", 0.0)):
            for theta, eff in ((0.0, 0.0), (2.0, -0.01)):
                rows.append({"status": "done", "variant": w, "scenario.seed": seed,
                             "anticipation.technique": "rewards", "anticipation.theta": theta,
                             "rejection_rate": 0.3 + shift + eff + 0.01 * seed})
    df = pd.DataFrame(rows)
    out = compare(df, ["variant", "anticipation.theta", "scenario.seed"])
    rej = out[out["metric"] == "rejection rate"].set_index("comparison")
    # each Ω bundle against its own Θ = 0 runs: -1 pp in both (not +-20 pp across bundles)
    assert list(rej.index) == ["theta=2; variant=w120", "theta=2; variant=w300"]
    assert rej["mean_diff"].tolist() == pytest.approx([-1.0, -1.0])
    m = pd.DataFrame([{"status": "done", "variant": v, "scenario.seed": s, "rejection_rate": r + s}
                      for s in range(3) for v, r in (("baseline", 1.0), ("rel", 0.5))])
    out = compare(m, ["variant", "scenario.seed"])
    assert out.loc[out["metric"] == "rejection rate", "mean_diff"].tolist() == pytest.approx(
        [-50.0]
    )
    assert out["comparison"].iloc[0] == "variant=rel"


def test_anticipation_sweeps_default_to_five_seeds(tiny_dir, capsys):
    import argparse

    from sumo_ridepool.batch import sweep as sweep_mod

    p = argparse.ArgumentParser()
    sweep_mod.add_arguments(p)
    cfg = sweep_mod.config_from_args(p.parse_args([str(tiny_dir / "default.sumocfg"),
                                                   "--grid", "theta=0,2", "--dry-run"]))
    assert cfg.grid.axes["scenario.seed"] == [1, 2, 3, 4, 5]
    assert "5 seeds" in capsys.readouterr().err
    cfg = sweep_mod.config_from_args(p.parse_args([str(tiny_dir / "default.sumocfg"),
                                                   "--grid", "theta=0,2", "--seeds", "2"]))
    assert cfg.grid.axes["scenario.seed"] == [1, 2]
    cfg = sweep_mod.config_from_args(p.parse_args([str(tiny_dir / "default.sumocfg"),
                                                   "--grid", "fleet=1,2"]))
    assert "scenario.seed" not in cfg.grid.axes



def _marginal_table(d_served, d_vht):
    """Baseline and one variant over 5 seeds; the variant adds d_served / d_vht per seed."""
    base_served = [600, 610, 590, 605, 595]
    base_vht = [100.0, 102.0, 99.0, 101.0, 98.0]
    rows = []
    for k, seed in enumerate(range(1, 6)):
        rows.append({"status": "done", "variant": "baseline", "scenario.seed": seed,
                     "served": base_served[k], "vht_h": base_vht[k], "rejection_rate": 0.4})
        rows.append({"status": "done", "variant": "idle", "scenario.seed": seed,
                     "served": base_served[k] + d_served[k], "vht_h": base_vht[k] + d_vht[k],
                     "rejection_rate": 0.38})
    return pd.DataFrame(rows), base_served, base_vht


def _fieller_by_inversion(dv, ds):
    """The r whose paired t test of dv - r*ds does not reject at 5 %, found on a fine grid
    (the t statistic of every r at once; checked against scipy's test at the ends)."""
    grid = np.linspace(-5.0, 5.0, 200_001)
    x = np.asarray(dv, float)[None, :] - grid[:, None] * np.asarray(ds, float)[None, :]
    tstat = x.mean(axis=1) / (x.std(axis=1, ddof=1) / math.sqrt(x.shape[1]))
    keep = grid[np.abs(tstat) <= stats.t.ppf(0.975, x.shape[1] - 1)]
    lo, hi = float(keep.min()), float(keep.max())
    for r in (lo, hi):
        assert stats.ttest_1samp(np.subtract(dv, np.multiply(r, ds)), 0.0).pvalue >= 0.05 - 1e-3
    return lo, hi


def test_marginal_vht_per_extra_served_request_with_its_interval(tmp_path):
    d_served = [30, 28, 33, 31, 29]
    d_vht = [15.0, 16.0, 14.0, 17.0, 15.0]
    df, base_served, base_vht = _marginal_table(d_served, d_vht)
    out = compare(df, ["variant", "scenario.seed"])
    row = out[out["metric"] == "ΔVHT/Δserved"].iloc[0]
    assert row["comparison"] == "variant=idle" and row["n_pairs"] == 5
    assert row["mean_diff"] == pytest.approx(np.mean(d_vht) / np.mean(d_served))  # 77/151
    assert row["baseline_mean"] == pytest.approx(sum(base_vht) / sum(base_served))  # 500/3000
    assert row["method_mean"] == pytest.approx((500 + 77) / (3000 + 151))
    low, high = _fieller_by_inversion(d_vht, d_served)
    assert (row["ci_low"], row["ci_high"]) == pytest.approx((low, high), abs=1e-4)
    assert row["ci_low"] < row["mean_diff"] < row["ci_high"]
    assert row["verdict"] == "above average"  # 0.51 h against 0.167 h per served request
    assert row["rel_diff_pct"] == pytest.approx(100 * (77 / 151) / (500 / 3000))
    served = out[out["metric"] == "served requests"].iloc[0]
    assert served["mean_diff"] == pytest.approx(30.2)
    md = write_paired(df, ["variant", "scenario.seed"], tmp_path).read_text()
    assert "ΔVHT/Δserved" in md and "Fieller" in md
    line = next(ln for ln in md.splitlines()
                if ln.startswith("| variant=idle | variant=baseline | 5 | +30.20 [+"))
    assert f"{77 / 151:.3f} [{row['ci_low']:.3f}, {row['ci_high']:.3f}]" in line
    assert f"| {500 / 3000:.3f} |" in line
    assert "| 306 % |" in line and "above average" in line


def test_marginal_interval_is_unbounded_when_served_is_inside_noise():
    df, _, _ = _marginal_table([5, -4, 3, -6, 4], [3.0, 2.0, 4.0, 3.0, 2.0])
    row = compare(df, ["variant", "scenario.seed"]).query("metric == 'ΔVHT/Δserved'").iloc[0]
    assert row["mean_diff"] == pytest.approx(2.8 / 0.4)
    assert math.isnan(row["ci_low"]) and math.isnan(row["ci_high"])
    assert row["verdict"] == "inside noise" and "unbounded" in row["note"]
    cheap, _, _ = _marginal_table([30, 28, 33, 31, 29], [3.0, 3.5, 3.2, 3.1, 2.9])
    row = compare(cheap, ["variant", "scenario.seed"]).query("metric == 'ΔVHT/Δserved'").iloc[0]
    assert row["ci_high"] < row["baseline_mean"] and row["verdict"] == "below average"
