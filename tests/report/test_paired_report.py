"""``report`` writes the paired table (paired.md/csv) of a sweep; ``--baseline`` selects it."""

from __future__ import annotations

import argparse
import json

import pandas as pd
from conftest import TINY  # the top-level tests/conftest.py

from sumo_ridepool.batch.sweep import flatten_settings, kpis
from sumo_ridepool.compose import run_scenario
from sumo_ridepool.config import load_scenario
from sumo_ridepool.report import cli as report_cli


def test_report_writes_paired_differences(tiny_dir, tmp_path, capsys):
    runs = {}
    for seed in (1, 2):
        scn = load_scenario(tiny_dir / "default.sumocfg",
                            [*TINY, "scenario.mover=python", f"scenario.seed={seed}"])
        runs[seed] = tmp_path / f"run{seed}"
        run_scenario(scn, runs[seed], progress=False)
    rows = []
    for tech, theta, swap in (("none", 0.0, False), ("rewards", 2.0, True)):
        for seed in (1, 2):
            d = runs[3 - seed] if swap else runs[seed]
            s = json.loads((d / "summary.json").read_text())
            rows.append({**flatten_settings(s["settings"]), **kpis(s), "run_id": f"{tech}{seed}",
                         "status": "done", "run_dir": str(d), "scenario.seed": seed,
                         "anticipation.technique": tech, "anticipation.theta": theta})
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    pd.DataFrame(rows).to_parquet(sweep / "sweep.parquet")
    p = argparse.ArgumentParser()
    report_cli.add_arguments(p)
    assert report_cli.run(p.parse_args([str(sweep), "--only", "fig:RejInTime", "--quiet"])) == 0
    assert "paired differences" in capsys.readouterr().out
    t = pd.read_csv(sweep / "report" / "paired.csv")
    rej = t[t["metric"] == "rejection rate"].iloc[0]
    a, b = (json.loads((runs[k] / "summary.json").read_text())["rejection_rate"] for k in (1, 2))
    # swapped runs: the two paired differences are +-(b - a), their mean is 0
    assert rej["n_pairs"] == 2 and abs(rej["mean_diff"]) < 1e-9
    assert rej["comparison"] == "technique=rewards" and rej["note"] == "only 2 pairs (< 5)"
    assert (rej["ci_low"] <= 0 <= rej["ci_high"]) and (abs(b - a) > 0) == (rej["sd_diff"] > 0)
    out = tmp_path / "rep2"
    args = p.parse_args([str(sweep), "--only", "fig:RejInTime", "--quiet", "--out", str(out),
                         "--baseline", "anticipation.technique=rewards"])
    assert report_cli.run(args) == 0
    assert pd.read_csv(out / "paired.csv")["comparison"].iloc[0] == "technique=none"


def test_counterfactual_figure_is_drawn_or_skipped_with_the_reason(tiny_dir, tmp_path):
    from sumo_ridepool.report import ReportOptions, make_report

    runs = []
    for k, extra in enumerate((["anticipation.technique=rewards", "anticipation.theta=6.0",
                                "anticipation.counterfactual=true"], [])):
        scn = load_scenario(
            tiny_dir / "default.sumocfg",
            [*TINY, "scenario.mover=python", "dispatcher.name=rtv", *extra],
        )
        runs.append((tmp_path / f"r{k}", extra))
        run_scenario(scn, runs[-1][0], progress=False)
    # its paper-ready copy as SVG only (the PDFs of every figure: test_report.py and
    # test_paper_figures.py; a PDF of each of the 14 figures cost most of this test)
    rep = make_report(runs[0][0], tmp_path / "rep", ReportOptions(vector=("svg",)),
                      only=["fig:Counterfactual"])
    fig = rep.figures[0]
    assert fig.file is not None and fig.file.stat().st_size > 2000
    svg = fig.file.with_suffix(".svg").read_text()
    assert "plans differing" in svg and "fig:Counterfactual" not in svg  # heading left out
    assert not fig.file.with_suffix(".pdf").exists()
    # the skipped figure writes no file: its report needs no vector copy of the dashboard
    rep = make_report(runs[1][0], tmp_path / "rep2", ReportOptions(vector=()),
                      only=["fig:Counterfactual"])
    assert rep.figures[0].file is None and "counterfactual = true" in rep.figures[0].skipped
