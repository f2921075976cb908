"""Particle-filter rates: tracking, step change, zero counts, empty zones, weights."""

from __future__ import annotations

import re

import numpy as np
import pytest

from sumo_ridepool.rates import ParticleFilterRate, Zones, make_rate


def run(pf: ParticleFilterRate, lam_of_epoch, epochs: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(epochs):
        out.append(pf.step(rng.poisson(lam_of_epoch(i))).copy())
        np.testing.assert_allclose(pf.weights.sum(axis=1), 1.0, rtol=0, atol=1e-12)
        assert np.all(pf.weights >= 0) and np.all(pf.particles >= pf.floor)
    return np.array(out)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tracks_constant_rate(seed):
    """Mean estimate over epochs 100-300 within 10 % of a constant Poisson rate of 3."""
    zones = Zones.from_node_zone(np.array([0, 0, 1]))
    pf = ParticleFilterRate(zones, "gen", seed=seed)
    est = run(pf, lambda i: np.array([3.0, 0.5]), 300, seed + 100)
    assert abs(est[100:, 0].mean() - 3.0) < 0.3
    assert abs(est[100:, 1].mean() - 0.5) < 0.15
    assert np.abs(est[100:, 0] - 3.0).max() < 2.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_recovers_after_step_change(seed):
    """Rate 2 -> 8 at epoch 150: above 6.5 within 40 epochs, mean of epochs 200-350 within 10 %."""
    zones = Zones.from_node_zone(np.array([0]))
    pf = ParticleFilterRate(zones, "gen", seed=seed)
    est = run(pf, lambda i: np.array([2.0 if i < 150 else 8.0]), 350, seed + 200)[:, 0]
    assert abs(est[100:150].mean() - 2.0) < 0.4
    assert (est[150:190] > 6.5).any()
    assert abs(est[200:].mean() - 8.0) < 0.8


def test_zero_counts_and_empty_zone():
    # zone 2 has no nodes; zone 1 never sees a request
    zones = Zones.from_node_zone(np.array([0, 0, 1, 1]), n_zones=3)
    pf = ParticleFilterRate(zones, "rej", seed=3)
    rates = None
    for i in range(80):
        rates = pf.update(60.0 * i, np.array([0, 0, 1]), np.array([], dtype=int))
    assert rates.shape == (4,) and np.all(np.isfinite(rates))
    assert np.all(rates > 0) and rates.max() < 0.3  # rej ignores `generated`
    assert pf.zone_rate[2] < 0.3
    np.testing.assert_allclose(pf.weights.sum(axis=1), 1.0)


def test_huge_count_does_not_underflow():
    zones = Zones.from_node_zone(np.array([0]))
    pf = ParticleFilterRate(zones, "gen", seed=0, init_high=1.0)
    r = pf.step(np.array([5000.0]))  # every pmf underflows without log space
    assert np.isfinite(r).all()
    np.testing.assert_allclose(pf.weights.sum(), 1.0)
    assert pf.weights.max() < 1.0 + 1e-12


def test_nodes_share_zone_rate_and_seed_reproducible(grid):
    zones = Zones.from_node_zone(np.arange(16) // 8)
    a = make_rate("gen_pf", grid, seed=5, zones=zones)
    b = make_rate("gen_pf", grid, seed=5, zones=zones)
    c = make_rate("gen_pf", grid, seed=6, zones=zones)
    gen = np.array([0, 1, 2, 9])
    ra, rb, rc = (m.update(60.0, gen, np.array([])) for m in (a, b, c))
    np.testing.assert_array_equal(ra, rb)
    assert not np.array_equal(ra, rc)
    assert np.all(ra[:8] == ra[0]) and np.all(ra[8:] == ra[8])
    assert ra.dtype == np.float64 and a.name == "gen_pf" and a.kind == "gen"


def test_initial_particles_uniform_weights(grid):
    zones = Zones.from_node_zone(np.zeros(16, dtype=int))
    pf = make_rate("rej_pf", grid, seed=0, zones=zones, params={"eta": 50, "init_high": 4.0})
    assert pf.particles.shape == (1, 50)
    assert pf.particles.min() > 0 and pf.particles.max() <= 4.0
    np.testing.assert_allclose(pf.weights, 1 / 50)


def test_bad_params(grid):
    zones = Zones.from_node_zone(np.zeros(16, dtype=int))
    for params in ({"eta": 0}, {"eta": 2.5}, {"sigma2": -1}, {"floor": 0}, {"bogus": 1}):
        with pytest.raises(ValueError):
            make_rate("gen_pf", grid, seed=0, zones=zones, params=params)
    with pytest.raises(ValueError, match="zones cover"):
        make_rate("gen_pf", grid, seed=0, zones=Zones.from_node_zone(np.zeros(3, dtype=int)))


def test_pf_computes_zones_when_not_given(grid):
    m = make_rate("gen_pf", grid, seed=0, params={"t_max": 45.0, "time_limit": 10.0})
    d = grid.times[m.zones.centers[m.zones.node_zone], np.arange(16)]
    assert np.all(d <= 45.0)


def test_update_follows_the_observed_nodes_and_names_the_kind():
    """mutmut (issue 23): ``update`` ignoring its nodes (``node_array(None, ...)``) survived;
    so did the kind in its error message."""
    zones = Zones.from_node_zone(np.array([0, 0, 1]))
    busy, quiet = ParticleFilterRate(zones, "gen", seed=3), ParticleFilterRate(zones, "gen", seed=3)
    for k in range(10):
        a = busy.update(60.0 * k, np.array([0, 1, 0, 1, 0, 1, 0, 1]), np.array([], dtype=int))
        b = quiet.update(60.0 * k, np.array([], dtype=int), np.array([0, 1, 2] * 3))
    assert a[0] > b[0] + 1.0 and a[0] == a[1]  # zone 0 saw 8 a minute, the quiet one none
    with pytest.raises(ValueError, match="rate 'gen_pf': generated"):
        ParticleFilterRate(zones, "gen", seed=0).update(0.0, np.array([7]), np.array([]))
    with pytest.raises(ValueError, match="rate 'rej_pf': rejected"):
        ParticleFilterRate(zones, "rej", seed=0).update(0.0, np.array([]), np.array([7]))


@pytest.mark.parametrize(("kw", "words"), [
    ({"floor": -1.0}, "floor must be finite and > 0, got -1.0"),
    ({"floor": 0.0}, "floor must be finite and > 0, got 0.0"),
    ({"eta": 0}, "eta must be >= 1, got 0"),
    ({"init_high": 1e-7}, "init_high must be finite and > floor=1e-06, got 1e-07"),
])
def test_bad_parameters_name_themselves(kw, words):
    """mutmut (issue 23): a negative floor accepted (``or``) and the messages survived."""
    with pytest.raises(ValueError, match=re.escape(words)):
        ParticleFilterRate(Zones.from_node_zone(np.array([0])), "gen", seed=0, **kw)
