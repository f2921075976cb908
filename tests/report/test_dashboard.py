"""The single-run dashboard: its quantities on hand-made tables, and the page of a real run."""

from __future__ import annotations

import re

import matplotlib.image as mpimg
import numpy as np
import pandas as pd
import pytest

from sumo_ridepool.cli import main as cli_main
from sumo_ridepool.compose import run_scenario
from sumo_ridepool.report.dashboard import (
    STATES,
    fleet_status,
    generation_rates,
    occupancy_distribution,
    requests_per_bin,
)


def _req(rows):
    cols = ["vehicle", "t_pickup", "t_dropoff", "passengers", "status", "time_s"]
    return pd.DataFrame(rows, columns=cols)


def test_occupancy_distribution_is_exact():
    # vehicle 0: 1 pax 10..30, 2 pax 20..40 -> load 0 [0,10), 1 [10,20), 3 [20,30), 2 [30,40),
    # 0 [40,100); vehicle 1 never used: load 0 for 100 s
    req = _req([(0, 10, 30, 1, "served", 0), (0, 20, 40, 2, "served", 5),
                (-1, np.nan, np.nan, 1, "rejected", 7)])
    share = occupancy_distribution(req, fleet=2, t_end=100.0)
    np.testing.assert_allclose(share, np.array([170, 10, 10, 10]) / 200.0)
    # a drop-off and a pickup at the same second do not create a phantom load
    req = _req([(0, 0, 50, 3, "served", 0), (0, 50, 100, 3, "served", 0)])
    np.testing.assert_allclose(occupancy_distribution(req, fleet=1, t_end=100.0), [0, 0, 0, 1])
    with pytest.raises(ValueError, match="fleet"):
        occupancy_distribution(req, fleet=0, t_end=100.0)


def test_fleet_status_and_bins():
    pos = pd.DataFrame({"time_s": [300, 300, 300, 600, 600, 600],
                        "vehicle": [0, 1, 2, 0, 1, 2], "state": [0, 2, 2, 3, 1, 2]})
    st = fleet_status(pos)
    assert list(st.columns) == list(STATES)
    assert st.loc[300].tolist() == [1, 0, 2, 0] and st.loc[600].tolist() == [0, 1, 1, 1]
    req = _req([(0, 1, 2, 1, "served", 10), (0, 1, 2, 1, "rejected", 590),
                (0, 1, 2, 1, "served", 650), (0, 1, 2, 1, "open", 1300)])
    b = requests_per_bin(req, 600.0)
    assert b.index.tolist() == [0.0, 600.0, 1200.0]
    assert b["served"].tolist() == [1, 1, 0] and b["rejected"].tolist() == [1, 0, 0]
    assert b["open"].tolist() == [0, 0, 1]


def test_generation_rates_count_the_last_epoch(tiny):
    from sumo_ridepool.compose import prepare
    from sumo_ridepool.network import load_network
    from sumo_ridepool.rates.zones import compute_zones

    scn = tiny()
    prepare(scn, progress=False)
    nc = scn.settings["network"]
    net = load_network(scn.net_file, vclass=nc["vclass"], time_factor=nc["time_factor"],
                       edge_penalty_s=nc["edge_penalty_s"])
    e = net.edge_ids
    req = pd.DataFrame(
        {"origin_edge": [e[0], e[0], e[5], e[7]], "time_s": [10.0, 70.0, 100.0, 119.0]}
    )
    rates = generation_rates(net, req, compute_zones(net, t_max=60.0), delta_s=60.0, at_s=120.0,
                             seed=1)
    gb = rates["gen_b"]  # the last epoch (60, 120] holds the last three requests
    assert gb.sum() == 3
    assert gb[net.edge_to[net.edge_index(e[0])]] >= 1
    assert rates["gen_s"].sum() > gb.sum()  # the smooth rate spreads to the neighbours
    assert rates["gen_pf"].min() > 0  # particles stay above the floor


RUN = [
    "dispatcher.name=rtv",
    "scenario.mover=python",
    "build.n_requests=80",
    "scenario.horizon_s=900",
    "build.window_s=900",
    "scenario.drain_s=600",
    "anticipation.technique=rewards",
    "anticipation.rate=gen_b",
    "anticipation.theta=2.0",
    "fleet.size=3",
]


# the page and its PNGs are checked here; the PDF/SVG copies in test_paper_figures.py
PNG_ONLY = ["--vector", "none"]


def test_report_of_a_run_writes_the_dashboard(tiny, tmp_path, capsys):
    run = tmp_path / "run"
    summary = run_scenario(tiny(*RUN), run, progress=False)
    assert summary["rejected"] > 0
    assert cli_main(["report", str(run), "--t-max", "30", "--quiet", "--dpi", "60", *PNG_ONLY]) == 0
    out = capsys.readouterr().out
    page = run / "report" / "dashboard.html"
    assert f"dashboard: {page}" in out
    text = page.read_text()
    images = re.findall(r"<img src='([^']+)'", text)
    expected = {"dash_fleet.png", "dash_occupancy.png", "dash_per_hour.png", "dash_wait.png",
                "dash_detour.png", "dash_rejections.png", "dash_reasons.png",
                "dash_reason_map.png", "dash_rate_gen_b.png",
                "dash_rate_gen_s.png", "dash_rate_gen_pf.png", "dash_rate_run.png"}
    assert set(images) == expected
    assert "not drawn" not in text
    for name in [*images, "dashboard.png"]:
        img = mpimg.imread(run / "report" / name)
        assert img.shape[0] > 100 and img.std() > 0.01, name
    assert f"<td>rejected</td><td>{summary['rejected']}</td>" in text
    assert not list((run / "report").glob("*.pdf"))  # --vector none
    # the dashboard names what is missing instead of failing
    (run / "positions.parquet").unlink()
    assert cli_main(["report", str(run), "--t-max", "30", "--quiet", "--dpi", "60", *PNG_ONLY]) == 0
    assert "not drawn: no positions" in page.read_text()
