"""A small random-time grid graph for dispatcher tests."""

from __future__ import annotations

import itertools

import numpy as np

from sumo_ridepool.network import from_arrays


def grid(n=4, seed=0):
    """``n x n`` grid, edge times 20..59 s (seeded)."""
    rng = np.random.default_rng(seed)
    ids, ef, et, tt = [], [], [], []
    for i, j in itertools.product(range(n), repeat=2):
        u = i * n + j
        for a, b in ((i, j + 1), (i + 1, j), (i, j - 1), (i - 1, j)):
            if 0 <= a < n and 0 <= b < n:
                ids.append(f"{u}-{a * n + b}")
                ef.append(u)
                et.append(a * n + b)
                tt.append(float(rng.integers(20, 60)))
    xy = np.array([(j * 150.0, i * 150.0) for i in range(n) for j in range(n)], float)
    return from_arrays([str(k) for k in range(n * n)], xy, ids, ef, et, tt)
