"""Gen_B / Rej_B on hand-made events."""

from __future__ import annotations

import numpy as np
import pytest

from sumo_ridepool.rates import BasicRate, make_rate


def test_gen_b_counts_repeats(grid):
    m = make_rate("gen_b", grid, seed=0)
    out = m.update(60.0, np.array([3, 3, 5, 0, 3]), np.array([1, 1]))
    expected = np.zeros(grid.n_nodes)
    expected[[0, 3, 5]] = [1, 3, 1]
    assert out.dtype == np.float64
    np.testing.assert_array_equal(out, expected)
    # the next epoch only sees its own requests (no memory)
    np.testing.assert_array_equal(m.update(120.0, np.array([7]), np.array([])), np.eye(16)[7])


def test_rej_b_uses_previous_rejections_and_zero_first(grid):
    m = make_rate("rej_b", grid, seed=0)
    first = m.update(60.0, np.array([2, 4]), np.array([], dtype=int))
    np.testing.assert_array_equal(first, np.zeros(16))
    second = m.update(120.0, np.array([9]), np.array([4, 4, 15]))
    expected = np.zeros(16)
    expected[4], expected[15] = 2, 1
    np.testing.assert_array_equal(second, expected)
    assert m.name == "rej_b" and m.kind == "rej"


def test_basic_validates_nodes_and_time(grid):
    m = BasicRate(grid.n_nodes, "gen")
    with pytest.raises(ValueError, match="outside"):
        m.update(0.0, np.array([16]), np.array([]))
    with pytest.raises(ValueError, match="integers"):
        m.update(0.0, np.array([1.5]), np.array([]))
    m.update(10.0, np.array([1]), np.array([]))
    with pytest.raises(ValueError, match="earlier"):
        m.update(5.0, np.array([1]), np.array([]))
    with pytest.raises(ValueError, match="kind"):
        BasicRate(4, "foo")
    np.testing.assert_array_equal(m.update(20.0, None, None), np.zeros(16))


def test_errors_name_the_rate_the_parameter_and_the_value(grid):
    from sumo_ridepool.rates.base import check_time, merge_params, positive_float

    rej = BasicRate(grid.n_nodes, "rej")
    with pytest.raises(ValueError, match=r"^rate 'rej_b': rejected: node number 16 outside"):
        rej.update(0.0, None, np.array([16]))
    with pytest.raises(ValueError, match=r"^rate 'gen_b': epoch time must be finite, got nan"):
        BasicRate(grid.n_nodes, "gen").update(float("nan"), None, None)
    with pytest.raises(ValueError, match=r"^rate 'x': epoch time must be finite, got inf"):
        check_time("x", None, float("inf"))
    with pytest.raises(ValueError,
                       match=r"^rate 'x': unknown parameter 'b' \(allowed: a, c\)$"):
        merge_params("x", {"c": 1, "a": 2}, {"b": 3})
    with pytest.raises(ValueError, match=r"unknown parameter 'b' \(allowed: none\)$"):
        merge_params("x", {}, {"b": 3})
    with pytest.raises(ValueError, match=r"^rate 'x': parameter 'eta' must be a number, got 'a'"):
        positive_float("x", "eta", "a")
