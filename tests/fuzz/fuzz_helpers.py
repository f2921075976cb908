"""Fuzz suite settings and the invariants every completed fuzzed run must satisfy (issue 11).

Budget: a small fixed one by default, a knob for long campaigns.
``SUMO_RIDEPOOL_FUZZ_EXAMPLES=N`` sets the number of generated inputs per fuzz test (default
40; e.g. 2000 for a long campaign), ``SUMO_RIDEPOOL_FUZZ_SEED=random`` draws new inputs each
session instead of the reproducible default. The number of inputs the suite ran is printed
at the end of the session ("fuzz: N generated inputs", see ``tests/conftest.py``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pandas as pd
from hypothesis import HealthCheck, settings

from sumo_ridepool.outputs import onboard_profile
from sumo_ridepool.requests import REFUSAL_REASONS

EXAMPLES = int(os.environ.get("SUMO_RIDEPOOL_FUZZ_EXAMPLES", "40"))
RANDOM = os.environ.get("SUMO_RIDEPOOL_FUZZ_SEED", "") == "random"

settings.register_profile(
    "sumo_ridepool",
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=not RANDOM,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                           HealthCheck.data_too_large, HealthCheck.filter_too_much],
)
settings.load_profile("sumo_ridepool")

COUNT = {"inputs": 0}


#: The tiny scenario's overrides (as tests/conftest.py.TINY).
TINY = [
    "build.grid=5", "build.n_requests=60", "build.hotspot_share=0.5",
    "scenario.horizon_s=900", "build.window_s=900", "scenario.drain_s=600",
    "fleet.size=4",
]


def check_run(out: Path, n_rows: int, capacity: int) -> dict:
    """Lifecycle identity, every row accounted for, capacity, one vehicle per request, JSON."""
    text = (out / "summary.json").read_text()

    def bad_constant(c: str) -> None:
        msg = f"{c} in summary.json (not strict JSON)"
        raise AssertionError(msg)

    s = json.loads(text, parse_constant=bad_constant)
    assert s["status"] == "complete"
    req = pd.read_parquet(out / "requests.parquet")
    ref = pd.read_parquet(out / "refused.parquet")
    assert s["requests"] == s["served"] + s["rejected"] + s["open"] == len(req)
    assert s["input_rows"] == n_rows == len(req) + len(ref)
    assert sorted(req["row"].tolist() + ref["row"].tolist()) == list(range(n_rows))
    assert set(ref["reason"]) <= set(REFUSAL_REASONS)
    assert (ref["reason"] != "").all()
    assert req["id"].is_unique
    assert set(req["status"]) <= {"served", "rejected", "open"}
    served = req[req["status"] == "served"]
    assert (served["vehicle"] >= 0).all() and served["t_dropoff"].notna().all()
    assert (req.loc[req["status"] == "rejected", "vehicle"] == -1).all()
    prof = onboard_profile(req)
    assert prof.empty or int(prof["load"].max()) <= capacity
    assert s["capacity_violations"] == 0
    assert ((req["passengers"] >= 1) & (req["passengers"] <= capacity)).all()
    return s
