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
