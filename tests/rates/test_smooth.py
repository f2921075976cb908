"""Gen_S / Rej_S against a brute-force double loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sumo_ridepool.rates import SmoothRate, make_rate


def brute(times: np.ndarray, counts: np.ndarray, psi: float, unit: float = 1.0) -> np.ndarray:
    n = len(counts)
    out = np.zeros(n)
    for u in range(n):
        for w in range(n):
            t = float(times[u, w])
            if math.isfinite(t):
                out[u] += counts[w] / (psi + t / unit)
    return out


@pytest.mark.parametrize("psi", [1.0, 0.25, 30.0])
def test_gen_s_equals_double_loop(grid, psi):
    rng = np.random.default_rng(1)
    m = make_rate("gen_s", grid, seed=0, params={"psi": psi})
    for epoch in range(3):
        gen = rng.integers(0, grid.n_nodes, size=7)
        out = m.update(60.0 * epoch, gen, np.array([0]))
        counts = np.bincount(gen, minlength=grid.n_nodes)
        np.testing.assert_allclose(out, brute(grid.times, counts, psi), rtol=1e-12)


def test_rej_s_unreachable_and_units(grid_unreachable):
    net = grid_unreachable
    assert not np.isfinite(net.times).all()
    m = make_rate("rej_s", net, seed=0, params={"psi": 2.0, "time_unit_s": 60.0})
    m.update(0.0, np.array([1]), np.array([]))  # first epoch: nothing rejected yet
    rej = np.array([15, 15, 3, 0])
    out = m.update(60.0, np.array([]), rej)
    counts = np.bincount(rej, minlength=net.n_nodes)
    np.testing.assert_allclose(out, brute(net.times, counts, 2.0, 60.0), rtol=1e-12)
    assert np.all(np.isfinite(out))
    # node 15 is reachable from nobody: only it sees its own rejections (2 / psi), plus
    # what it can reach of nodes 3 and 0
    assert out[15] >= 2 / 2.0


def test_smooth_own_node_weight_and_direction():
    # 0 -> 1 takes 10 s, 1 -> 0 takes 50 s: the rate of u uses t_V(u, w) (u to w)
    from sumo_ridepool.network import from_arrays

    net = from_arrays(["a", "b"], np.zeros((2, 2)), ["ab", "ba"], [0, 1], [1, 0], [10.0, 50.0])
    s = SmoothRate(net.times, "gen", psi=1.0)
    out = s.update(0.0, np.array([1]), np.array([]))
    np.testing.assert_allclose(out, [1 / 11, 1.0])


def test_smooth_bad_params(grid):
    with pytest.raises(ValueError, match="psi"):
        make_rate("gen_s", grid, seed=0, params={"psi": 0})
    with pytest.raises(ValueError, match="unknown parameter"):
        make_rate("gen_s", grid, seed=0, params={"phi": 1})


def test_smooth_refuses_a_non_square_matrix_and_psi_zero():
    """mutmut (issue 23): the shape check with ``and`` and ``psi >= 0`` survived."""
    from sumo_ridepool.rates.smooth import SmoothRate

    with pytest.raises(ValueError, match="square matrix, got shape"):
        SmoothRate(np.zeros((3, 4)), "gen")
    with pytest.raises(ValueError, match=r"psi must be finite and > 0, got 0\.0"):
        SmoothRate(np.zeros((3, 3)), "gen", psi=0.0)
