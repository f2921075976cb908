"""Gen_H against a hand-computed mean over three synthetic days."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from sumo_ridepool.rates import Zones, make_rate


@pytest.fixture
def zones():
    # 16 nodes, zone = node // 4 (zones 0..3)
    return Zones.from_node_zone(np.arange(16) // 4)


def days():
    day1 = np.array([[10.0, 0], [30.0, 1], [59.9, 5], [60.0, 5], [90.0, 12]])
    day2 = (np.array([5.0, 61.0, 119.0, 20.0]), np.array([2, 4, 4, 13]))
    day3 = pd.DataFrame({"time_s": [0.0, 150.0, 100.0], "origin_node": [3, 15, 6]})
    return [day1, day2, day3]


def test_hand_computed_mean(grid, zones):
    m = make_rate("gen_h", grid, seed=0, history=days(), zones=zones, params={"days": 3})
    # first epoch: all zones start at 0
    np.testing.assert_array_equal(m.update(0.0, np.array([1, 2]), np.array([])), np.zeros(16))
    # window [0, 60): day1 -> z0:2 (t=10, 30), z1:1 (59.9); day2 -> z0:1 (5), z3:1 (20);
    # day3 -> z0:1 (0). Sum z0=4, z1=1, z3=1 -> /3
    r1 = m.update(60.0, np.array([]), np.array([]))
    np.testing.assert_allclose(r1, zones.spread(np.array([4, 1, 0, 1]) / 3))
    # window [60, 120): day1 -> z1 (60), z3 (90); day2 -> z1 (61, 119); day3 -> z1 (100)
    r2 = m.update(120.0, np.array([]), np.array([]))
    np.testing.assert_allclose(r2, zones.spread(np.array([0, 4, 0, 1]) / 3))
    # window [120, 180): day3 -> z3 (150)
    r3 = m.update(180.0, np.array([]), np.array([]))
    np.testing.assert_allclose(r3, zones.spread(np.array([0, 0, 0, 1]) / 3))


def test_uses_last_days_and_start_time(grid, zones):
    extra = np.array([[1.0, 0]] * 50)  # an old day that must be ignored
    m = make_rate(
        "gen_h", grid, seed=0, history=[extra, *days()], zones=zones,
        params={"days": 3, "start_time": 0.0},
    )
    np.testing.assert_allclose(m.update(60.0, None, None), zones.spread(np.array([4, 1, 0, 1]) / 3))


def test_errors(grid, zones):
    with pytest.raises(ValueError, match="at least days=9"):
        make_rate("gen_h", grid, seed=0, history=days(), zones=zones)
    with pytest.raises(ValueError, match="needs history"):
        make_rate("gen_h", grid, seed=0, zones=zones)
    with pytest.raises(ValueError, match="outside"):
        make_rate("gen_h", grid, seed=0, history=[np.array([[1.0, 99]])], zones=zones,
                  params={"days": 1})
    with pytest.raises(ValueError, match="missing column"):
        make_rate("gen_h", grid, seed=0, history=[pd.DataFrame({"t": [1.0]})], zones=zones,
                  params={"days": 1})
    empty = make_rate("gen_h", grid, seed=0, history=[np.zeros((0, 2))], zones=zones,
                      params={"days": 1, "start_time": 0})
    np.testing.assert_array_equal(empty.update(60.0, None, None), np.zeros(16))


def test_too_little_history_names_the_days_it_got(grid, zones):
    """mutmut (issue 23): ``got`` in the message was not checked."""
    with pytest.raises(ValueError, match=r"days=9 past days, got 3$"):
        make_rate("gen_h", grid, seed=0, history=days(), zones=zones)
    from sumo_ridepool.rates.historical import HistoricalRate

    with pytest.raises(ValueError, match=r"days=2 past days, got 0$"):
        HistoricalRate(zones, None, days=2)


def test_an_empty_history_day_has_no_request():
    """mutmut: an empty day gave a one-element times array for zero nodes."""
    from sumo_ridepool.rates.historical import _day_arrays

    t, nodes = _day_arrays([], 0, 16)
    assert t.shape == (0,) and nodes.shape == (0,) and nodes.dtype == np.int64
