"""Supply-aware idle repositioning in a whole run (issue 24): the moves by kind add up, the
supply statistics are written, and the rebalancer joins the assignment when asked."""

from __future__ import annotations

import pandas as pd

from sumo_ridepool.compose import run_scenario

BASE = ["dispatcher.name=rtv", "scenario.mover=python", "fleet.size=6",
        "constraints.omega_w_s=40", "anticipation.technique=rewards", "anticipation.rate=gen_b",
        "anticipation.theta=2.0", "anticipation.idle_reposition=true",
        "anticipation.route_rewards=false", "anticipation.value=deficit",
        "anticipation.deficit_zone_s=60", "anticipation.commit_moves=true"]


def _check_kinds(s, ep):
    for what in ("moves", "retargets"):
        total = s[f"reposition_{what}"]
        assert s[f"reposition_{what}_rebalance"] + s[f"reposition_{what}_anticipatory"] == total
        assert ep[f"reposition_{what}_anticipatory"].sum() == s[f"reposition_{what}_anticipatory"]
    assert abs(s["reposition_vh_h_rebalance"] + s["reposition_vh_h_anticipatory"]
               - s["reposition_vh_h"]) < 1e-9


def test_deficit_repositioning_in_a_run(tiny, tmp_path):
    s = run_scenario(tiny(*BASE), tmp_path / "def", progress=False)
    ep = pd.read_parquet(tmp_path / "def" / "epochs.parquet")
    assert s["requests"] == s["served"] + s["rejected"] + s["open"]
    assert s["rejected"] > 0  # the rebalancer has work
    assert s["reposition_moves_anticipatory"] > 0 and s["reposition_moves_rebalance"] > 0
    assert (ep["d_s_demand"] > 0).any() and (ep["d_s_supply"] >= 0).all()
    # the dispatcher's count of anticipatory orders matches the supply-aware assignment's
    assert ep["d_s_moves_anticipatory"].sum() == ep["d_n_reposition_anticipatory"].sum()
    _check_kinds(s, ep)


def test_joint_rebalancing_in_a_run(tiny, tmp_path):
    s = run_scenario(tiny(*BASE, "anticipation.joint_rebalance=true"), tmp_path / "joint",
                     progress=False)
    ep = pd.read_parquet(tmp_path / "joint" / "epochs.parquet")
    # the rejected origins are targets of the one assignment (the rebalancer's step is skipped)
    assert ep["d_s_moves_rebalance"].sum() > 0
    assert s["reposition_moves_rebalance"] > 0
    _check_kinds(s, ep)


def test_deficit_as_the_route_reward(tiny, tmp_path):
    """The paper's LN form with the shortage as R: routes earn rewards (the counterfactual
    sees them), no idle vehicle is steered."""
    args = [a for a in BASE if "idle_reposition" not in a and "route_rewards" not in a]
    s = run_scenario(tiny(*args, "anticipation.counterfactual=true"), tmp_path / "ln",
                     progress=False)
    assert s["cf_reward_usd_total"] > 0
    assert s["reposition_moves_anticipatory"] == 0
