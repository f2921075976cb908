"""Great-circle distances through pyproj.Geod (sphere of the haversine radius)."""

from __future__ import annotations

import math

import numpy as np

from sumo_ridepool.cities.common import EARTH_RADIUS_M, haversine_m


def test_known_distances():
    one_degree = math.pi * EARTH_RADIUS_M / 180.0
    got = haversine_m(np.array([0.0, 10.0, -74.0]), np.array([0.0, 45.0, 40.7]),
                      np.array([0.0, 10.0, -74.0]), np.array([1.0, 46.0, 40.7]))
    np.testing.assert_allclose(got[:2], one_degree, rtol=1e-12)
    assert got[2] == 0.0
    # along the 60th parallel the great circle is shorter than the parallel's arc (half of it)
    d = haversine_m(0.0, 60.0, 1.0, 60.0)
    assert d.shape == () and 0.499 * one_degree < d < 0.5 * one_degree
    # symmetric and broadcast
    a = haversine_m(np.zeros((2, 3)), 40.7, -73.99, 40.75)
    assert a.shape == (2, 3) and np.allclose(a, haversine_m(-73.99, 40.75, 0.0, 40.7))
