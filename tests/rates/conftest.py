"""Fixtures for the rate tests: tiny networks built with ``from_arrays``."""

from __future__ import annotations

import numpy as np
import pytest

from sumo_ridepool.network import RoadNetwork, from_arrays


def grid_network(
    rows: int = 4, cols: int = 4, *, seed: int = 0, one_way: bool = False
) -> RoadNetwork:
    """A ``rows x cols`` grid, 100 m apart, edges of random 10-40 s (seeded).

    ``one_way=True`` drops every edge into the last node, so no other node can reach it.
    """
    rng = np.random.default_rng(seed)
    ids = [f"n{r}_{c}" for r in range(rows) for c in range(cols)]
    xy = np.array([(100.0 * c, 100.0 * r) for r in range(rows) for c in range(cols)])
    ef, et = [], []
    for r in range(rows):
        for c in range(cols):
            u = r * cols + c
            if c + 1 < cols:
                ef += [u, u + 1]
                et += [u + 1, u]
            if r + 1 < rows:
                ef += [u, u + cols]
                et += [u + cols, u]
    ef, et = np.array(ef), np.array(et)
    if one_way:
        last = rows * cols - 1
        keep = et != last  # no edge enters the last node: nobody else reaches it
        ef, et = ef[keep], et[keep]
    tt = rng.uniform(10.0, 40.0, size=len(ef)).round(1)
    return from_arrays(ids, xy, [f"e{i}" for i in range(len(ef))], ef, et, tt)


@pytest.fixture
def grid() -> RoadNetwork:
    """4 x 4 grid, all pairs reachable."""
    return grid_network()


@pytest.fixture
def grid_unreachable() -> RoadNetwork:
    """4 x 4 grid where the last node cannot be reached from any other node."""
    return grid_network(one_way=True)


@pytest.fixture(autouse=True)
def _private_cache(tmp_path_factory, monkeypatch) -> None:
    """Keep the zones/network cache of the tests out of the user's cache."""
    monkeypatch.setenv("SUMO_RIDEPOOL_CACHE", str(tmp_path_factory.mktemp("cache")))
