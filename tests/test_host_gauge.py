"""The host gauge of the benchmarks (``benchmarks/host_gauge.py``, issue 21): positive finite
parts and the same work (checksums) at every call."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT / "benchmarks") not in sys.path:  # the scripts import each other so
    sys.path.insert(0, str(ROOT / "benchmarks"))

from host_gauge import gauge_mean, measure, per_gauge  # noqa: E402


def test_the_gauge_times_the_same_work_at_every_call():
    a, b = measure(repeats=1), measure(repeats=2)
    assert [p.name for p in a.parts] == ["dijkstra", "argsort", "highs", "python"]
    for g in (a, b):
        assert all(math.isfinite(p.cpu_s) and p.cpu_s > 0 for p in g.parts)
        assert all(math.isfinite(p.wall_s) and p.wall_s > 0 for p in g.parts)
        assert g.cpu_s == pytest.approx(sum(p.cpu_s for p in g.parts))
    # the same answers: the same work was timed (the HiGHS part solved to optimality)
    assert a.checksum == b.checksum and len(a.checksum) == 16
    assert [p.checksum for p in a.parts] == [p.checksum for p in b.parts]
    assert measure(repeats=1, seed=22).checksum != a.checksum  # the checksum sees the work
    d = a.to_dict()
    assert set(d["parts"]) == {"dijkstra", "argsort", "highs", "python"}
    assert d["repeats"] == 1 and d["cpu_s"] == a.cpu_s
    with pytest.raises(ValueError, match="repeats must be >= 1"):
        measure(repeats=0)


def test_per_gauge_uses_the_mean_of_before_and_after_and_tolerates_none():
    g = {"before": {"cpu_s": 0.5}, "after": {"cpu_s": 0.7}}
    assert gauge_mean(g) == pytest.approx(0.6)
    assert per_gauge(60.0, g) == pytest.approx(100.0)
    assert gauge_mean({"before": {"cpu_s": 0.5}}) == 0.5  # the run failed before "after"
    assert gauge_mean(None) is None and gauge_mean({}) is None
    assert per_gauge(None, g) is None and per_gauge(60.0, None) is None
