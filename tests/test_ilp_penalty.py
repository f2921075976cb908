"""costs.ilp_p_ko: the assignment ILP's penalty, kept separate from the a-posteriori p_KO."""

from __future__ import annotations

import math

import pytest

from sumo_ridepool.compose import run_scenario
from sumo_ridepool.costs import CostParams

RTV = ["dispatcher.name=rtv", "scenario.mover=python"]


def test_zero_means_p_ko_and_bad_values_are_refused():
    assert CostParams(p_ko=3.09).ilp_penalty == 3.09
    assert CostParams(p_ko=3.09, ilp_p_ko=30.0).ilp_penalty == 30.0
    with pytest.raises(ValueError, match=r"costs\.ilp_p_ko"):
        CostParams(ilp_p_ko=-1.0)
    with pytest.raises(ValueError, match=r"costs\.p_ko"):
        CostParams(p_ko=math.inf)


def test_a_serve_first_penalty_serves_what_a_tiny_p_ko_rejects(tiny, tmp_path):
    """With p_KO = $0.0001 serving any request costs more than rejecting it, so the ILP
    rejects (almost) everything; a serve-first ILP penalty of $30 serves them, while the
    a-posteriori users' cost still charges p_KO per rejection."""
    cheap = run_scenario(tiny(*RTV, "costs.p_ko=0.0001"), tmp_path / "cheap", progress=False)
    first = run_scenario(tiny(*RTV, "costs.p_ko=0.0001", "costs.ilp_p_ko=30"),
                         tmp_path / "first", progress=False)
    assert cheap["rejected_by_reason"].get("serving_costs_more_than_penalty", 0) > 0
    assert first["served"] > cheap["served"] + 10
    assert first["rejected_by_reason"].get("serving_costs_more_than_penalty", 0) == 0
    # users_cost * requests = Σ served (p_w wait + p_v detour) + p_KO * rejected, with p_KO
    for s in (cheap, first):
        served_part = s["users_cost"] * s["requests"] - 0.0001 * s["rejected"]
        assert served_part >= -1e-9
        assert s["aposteriori_cost"] == pytest.approx(
            served_part + 0.0001 * s["rejected"] + 3.48 * s["vht_h"], rel=1e-9, abs=1e-9)
