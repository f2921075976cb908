"""Small-city stand-in: ~2,200 nodes, ~311 requests in two separated clusters, seeded."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from sumo_ridepool.cities.small_city import build_small_city


@pytest.fixture(scope="module")
def city(tmp_path_factory):
    d = tmp_path_factory.mktemp("small_city")
    return build_small_city(d / "small-city.net.xml", d / "small-city.requests.csv", progress=False)


def test_network_size(city):
    import sumolib

    net_file, _ = city
    net = sumolib.net.readNet(str(net_file))
    assert 2000 <= len(net.getNodes()) <= 2400
    assert 5000 <= len(net.getEdges()) <= 6200  # the paper: 5,502 arcs


def test_requests_in_two_clusters(city):
    import sumolib

    net_file, req_file = city
    df = pd.read_csv(req_file, dtype={"origin_edge": str, "destination_edge": str})
    assert len(df) == 311
    assert df["time_s"].between(0, 43_200, inclusive="left").all()
    assert df["time_s"].is_monotonic_increasing
    share = df["origin_cluster"].value_counts(normalize=True)
    assert set(share.index) == {0, 1} and share.min() > 0.3
    net = sumolib.net.readNet(str(net_file))

    def mid(e):
        return np.mean(np.asarray(net.getEdge(e).getShape()), axis=0)

    xy = np.array([mid(e) for e in df["origin_edge"]])
    c = [xy[df["origin_cluster"].to_numpy() == k] for k in (0, 1)]
    centres = [p.mean(axis=0) for p in c]
    spread = max(np.sqrt(((p - m) ** 2).sum(axis=1)).mean()
                 for p, m in zip(c, centres, strict=True))
    assert np.linalg.norm(centres[0] - centres[1]) > 3 * spread  # well separated
    assert (df["origin_edge"] != df["destination_edge"]).all()


def test_loads_and_is_cached(city):
    from sumo_ridepool.network import load_network
    from sumo_ridepool.requests import load_requests

    net_file, req_file = city
    tab = load_requests(req_file, load_network(net_file), horizon_s=43_200, max_passengers=5)
    assert len(tab.accepted) == 311 and len(tab.refused) == 0
    report = json.loads(net_file.with_name("small-city.build.json").read_text())
    assert report["requests"] == 311
    mtime = req_file.stat().st_mtime_ns
    build_small_city(net_file, req_file, progress=False)
    assert req_file.stat().st_mtime_ns == mtime


def test_seeded(tmp_path, city):
    from sumo_ridepool.cities.small_city import generate_small_city_requests

    net_file, req_file = city
    a = pd.read_csv(req_file)
    b = generate_small_city_requests(net_file, tmp_path / "r1.csv", seed=1)
    assert a.equals(pd.read_csv(tmp_path / "r1.csv")) and len(b) == 311
    c = generate_small_city_requests(net_file, tmp_path / "r2.csv", seed=2)
    assert not c["time_s"].equals(a["time_s"])


def test_peaked_times_keep_the_places(tmp_path, city):
    """peak_share moves request times into the two commuter peaks; places stay the same."""
    from sumo_ridepool.cities.small_city import PEAK_TIMES_S, generate_small_city_requests

    net_file, req_file = city
    uniform = pd.read_csv(req_file, dtype={"origin_edge": str, "destination_edge": str})
    same = generate_small_city_requests(net_file, tmp_path / "p0.csv", seed=1, peak_share=0.0)
    assert same.equals(pd.read_csv(req_file, dtype=same.dtypes.to_dict()))  # 0: bit for bit
    peaked = generate_small_city_requests(net_file, tmp_path / "p.csv", seed=1,
                                          peak_share=0.8, peak_sd_s=900.0)
    assert peaked["time_s"].is_monotonic_increasing
    assert peaked["time_s"].between(0, 43_200, inclusive="left").all()
    od = ["origin_edge", "destination_edge"]
    assert sorted(map(tuple, peaked[od].to_numpy())) == sorted(map(tuple, uniform[od].to_numpy()))
    near = np.min([np.abs(peaked["time_s"] - c) for c in PEAK_TIMES_S], axis=0) <= 2 * 900
    # 80 % moved, ~95 % of those within 2 sd, plus the uniform ones that fall there by chance
    assert 0.7 < near.mean() < 0.9
    assert (np.min([np.abs(uniform["time_s"] - c) for c in PEAK_TIMES_S], axis=0)
            <= 2 * 900).mean() < 0.25
    with pytest.raises(ValueError, match="peak_share"):
        generate_small_city_requests(net_file, tmp_path / "bad.csv", peak_share=1.5)
