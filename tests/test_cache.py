"""The cache you can manage (issue 22, item 4): list, clean, LRU size bound.

Every test uses its own temporary SUMO_RIDEPOOL_CACHE (never the user's ~/.cache)."""

from __future__ import annotations

import os
import time

import pytest

from sumo_ridepool.builtin import generate_grid
from sumo_ridepool.cache import entries, parse_age
from sumo_ridepool.cli import main
from sumo_ridepool.network import load_network


@pytest.fixture
def cache(tmp_path, monkeypatch):
    root = tmp_path / "cache"
    monkeypatch.setenv("SUMO_RIDEPOOL_CACHE", str(root))
    monkeypatch.delenv("SUMO_RIDEPOOL_CACHE_MAX_MB", raising=False)
    return root


@pytest.fixture(scope="module")
def net_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("net") / "grid.net.xml"
    generate_grid(path, 8, 100.0)
    return path


def _age(path, seconds):
    t = time.time() - seconds
    os.utime(path, (t, t))


def test_cache_list_names_network_settings_size(cache, net_file, capsys):
    load_network(net_file, time_factor=1.0)
    load_network(net_file, time_factor=1.5)
    assert main(["cache", "list"]) == 0
    out = capsys.readouterr().out
    assert f"cache {cache}: 2 entries" in out
    assert out.count("network matrix") == 2
    assert str(net_file) in out and "time_factor=1.5" in out and "time_factor=1.0" in out
    assert " MB " in out


def test_lru_eviction_keeps_recently_used(cache, net_file, monkeypatch):
    a = load_network(net_file, time_factor=1.0)
    load_network(net_file, time_factor=1.1)
    first, second = entries(cache)
    size = first.size
    _age(first.path, 100)
    _age(second.path, 50)
    monkeypatch.setenv("SUMO_RIDEPOOL_CACHE_MAX_MB", str(2.5 * size / 1e6))  # room for two
    again = load_network(net_file, time_factor=1.0)  # a hit: now the most recently used
    assert (again.times == a.times).all()
    load_network(net_file, time_factor=1.2)  # a third entry: the least recently used goes
    left = {e.path.name for e in entries(cache)}
    assert first.path.name in left and second.path.name not in left
    assert len(left) == 2


def test_clean_older_than_and_all(cache, net_file, capsys):
    load_network(net_file, time_factor=1.0)
    load_network(net_file, time_factor=1.3)
    old, new = entries(cache)
    _age(old.path, 10 * 86400)
    assert main(["cache", "clean", "--older-than", "7d"]) == 0
    assert [e.path for e in entries(cache)] == [new.path]
    assert "removed 1 entries" in capsys.readouterr().out
    assert main(["cache", "clean", "--all"]) == 0
    assert entries(cache) == []


def test_clean_applies_the_bound_and_bad_bound_is_a_user_error(cache, net_file, monkeypatch,
                                                               capsys):
    load_network(net_file, time_factor=1.0)
    load_network(net_file, time_factor=1.4)
    monkeypatch.setenv("SUMO_RIDEPOOL_CACHE_MAX_MB", "0.001")
    assert main(["cache", "clean"]) == 0
    assert entries(cache) == []
    monkeypatch.setenv("SUMO_RIDEPOOL_CACHE_MAX_MB", "lots")
    assert main(["cache", "list"]) == 2
    assert "SUMO_RIDEPOOL_CACHE_MAX_MB='lots'" in capsys.readouterr().err


def test_parse_age():
    assert parse_age("7d") == 7 * 86400
    assert parse_age("12h") == 12 * 3600
    assert parse_age("2") == 2 * 86400
    with pytest.raises(ValueError, match="--older-than"):
        parse_age("soon")
