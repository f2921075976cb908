"""The factory and the protocol."""

from __future__ import annotations

import numpy as np
import pytest

from sumo_ridepool.rates import RATE_NAMES, RateModel, Zones, make_rate


def test_all_seven_rates_follow_the_protocol(grid):
    zones = Zones.from_node_zone(np.arange(16) // 4)
    history = [np.array([[10.0, 1], [70.0, 6]])] * 9
    gen, rej = np.array([1, 2, 2]), np.array([3])
    for name in RATE_NAMES:
        m = make_rate(name, grid, seed=0, history=history, zones=zones)
        assert isinstance(m, RateModel)
        assert m.name == name and m.kind == name.split("_")[0]
        for i in range(3):
            out = m.update(60.0 * i, gen, rej if i else np.array([], dtype=int))
            assert out.shape == (16,) and out.dtype == np.float64 and np.all(out >= 0)


def test_unknown_name_and_bad_seed(grid):
    with pytest.raises(ValueError, match="unknown rate 'gen_x'"):
        make_rate("gen_x", grid, seed=0)
    with pytest.raises(ValueError, match="seed"):
        make_rate("gen_b", grid, seed=-1)
    with pytest.raises(ValueError, match="unknown parameter"):
        make_rate("gen_b", grid, seed=0, params={"psi": 1})
    assert make_rate("GEN_B", grid, seed=0).name == "gen_b"


def test_node_limit_zero_means_none_and_negative_is_refused(grid):
    """mutmut (issue 23): ``node_limit = 0`` (no limit, documented) refused by ``< 1``."""
    m = make_rate("gen_pf", grid, seed=0, params={"node_limit": 0, "t_max": 45.0})
    assert m.zones.n_zones >= 1
    with pytest.raises(ValueError, match="node_limit must be an integer >= 0, got -1"):
        make_rate("gen_pf", grid, seed=0, params={"node_limit": -1})
