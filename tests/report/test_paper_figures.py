"""Dashboard figures fixed and paper-ready copies (issue 22, item 8)."""

from __future__ import annotations

import pandas as pd

from sumo_ridepool.compose import run_scenario
from sumo_ridepool.config import load_scenario
from sumo_ridepool.rates.zones import compute_zones
from sumo_ridepool.report.cli import make_report
from sumo_ridepool.report.dashboard import requests_per_bin, time_bin
from sumo_ridepool.report.data import ReportData
from sumo_ridepool.report.figures import MIN_ZONES


def test_bins_tile_the_horizon():
    assert time_bin(1800) == 600
    assert time_bin(9000) == 1800  # not an hour: the last hour bin would be half empty
    assert time_bin(7200) == 3600
    assert time_bin(1000) == 600  # nothing divides it: the last bin is drawn cut
    req = pd.DataFrame({"time_s": [0.0, 1799.0, 3600.0, 8999.0],
                        "status": ["served", "rejected", "served", "open"]})
    counts = requests_per_bin(req, time_bin(9000))
    assert list(counts.index) == [0.0, 3600.0, 7200.0]  # the last bin ends at the horizon


def test_dashboard_is_paper_ready(tiny_dir, tmp_path):
    sets = ["build.grid=5", "build.n_requests=60", "scenario.horizon_s=900",
            "scenario.drain_s=600", "fleet.size=3", "scenario.mover=python"]
    run = tmp_path / "run"
    run_scenario(load_scenario(tiny_dir / "default.sumocfg", sets), run, progress=False)
    data = ReportData.load(run)
    net = data.network(str(run))
    assert compute_zones(net, t_max=150.0).n_zones < MIN_ZONES  # one colour at the default
    assert data.zones(str(run)).n_zones >= MIN_ZONES  # the maps get a smaller t_M
    rep = make_report(run, tmp_path / "rep")
    pngs = sorted((tmp_path / "rep").glob("*.png"))
    assert len(pngs) >= 8
    for png in pngs:
        if png.name == "dashboard.png":
            continue
        for suffix in (".pdf", ".svg", ".caption.txt"):
            assert png.with_suffix(suffix).is_file(), (png, suffix)
        caption = png.with_suffix(".caption.txt").read_text()
        assert caption.startswith("Figure: ")
        assert f"Command: python -m sumo_ridepool report {run}" in caption
        assert f"Run: {run.name} (scenario default" in caption
        svg = png.with_suffix(".svg").read_text()
        assert "Img:" not in svg and "Img_" not in svg and str(tmp_path) not in svg, png
    assert rep.dashboard is not None
    svg = (tmp_path / "rep" / "dash_rate_gen_b.svg").read_text()
    assert "Generation rate" not in svg  # the panel title is the caption's, not on the figure
    assert "Generation rate Gen_B" in (tmp_path / "rep" / "dash_rate_gen_b.caption.txt").read_text()
