"""Sweep grids: aliases, value parsing, product order, variants, seeds, the day axis."""

from __future__ import annotations

import pytest

from sumo_ridepool.batch.grid import (
    DayTemplate,
    Grid,
    Variant,
    parse_value,
    resolve_key,
    run_name,
    seed_major,
    split_values,
    toml_value,
)
from sumo_ridepool.config import parse_override


def test_aliases_and_keys():
    assert resolve_key("theta") == "anticipation.theta"
    assert resolve_key("fleet") == "fleet.size"
    assert resolve_key("seed") == "scenario.seed"
    assert resolve_key("dispatcher.name") == "dispatcher.name"
    with pytest.raises(ValueError, match=r"section\.key"):
        resolve_key("nonsense")


def test_values_round_trip_through_overrides():
    for raw, want in (
        ("2", 2),
        ("0.5", 0.5),
        ("true", True),
        ("gen_b", "gen_b"),
        ('"a b"', "a b"),
        ("2013-01-15", "2013-01-15"),
    ):
        v = parse_value(raw)
        assert v == want and type(v) is type(want)
        _, _, back = parse_override(f"x.y={toml_value(v)}")
        assert back == want
    assert split_values("0, 2,[1,2],'a,b'") == ["0", "2", "[1,2]", "'a,b'"]
    with pytest.raises(ValueError):
        toml_value(float("nan"))


def test_product_order_names_and_overrides():
    g = Grid(base=["fleet.capacity=3"])
    g.add_grid_text("theta=0,2")
    g.add_grid_text("rate=gen_b,rej_pf")
    g.add_seeds(2, base_seed=5)
    runs = g.runs()
    assert len(runs) == 8
    assert runs[0].values == {
        "anticipation.theta": 0,
        "anticipation.rate": "gen_b",
        "scenario.seed": 5,
    }
    assert runs[1].values["scenario.seed"] == 6  # last axis fastest
    assert runs[0].run_id == "theta-0_rate-gen_b_seed-5"
    assert runs[0].overrides == [
        "fleet.capacity=3",
        "anticipation.theta=0",
        'anticipation.rate="gen_b"',
        "scenario.seed=5",
    ]
    assert len({r.run_id for r in runs}) == 8


def test_bad_grids():
    g = Grid()
    g.add_grid_text("fleet=1,2")
    with pytest.raises(ValueError, match="twice"):
        g.add_grid_text("fleet.size=3")
    with pytest.raises(ValueError, match="repeats"):
        g.add_grid_text("theta=1,1")
    g.add_grid_text("seed=1,2")
    with pytest.raises(ValueError, match="seed axis"):
        g.add_seeds(2, 1)


def test_variants_and_conflicts():
    v = Variant.parse("rewards:technique=rewards,theta=6,rate=gen_b")
    assert v.name == "rewards"
    assert dict(v.settings) == {
        "anticipation.technique": "rewards",
        "anticipation.theta": 6,
        "anticipation.rate": "gen_b",
    }
    g = Grid()
    g.add_variant(Variant.make("baseline", {"technique": "none"}))
    g.add_variant(v)
    g.add_seeds(2, 1)
    runs = g.runs()
    assert [r.values["variant"] for r in runs] == ["baseline", "baseline", "rewards", "rewards"]
    assert 'anticipation.technique="rewards"' in runs[2].overrides
    g.add_grid_text("theta=1,2")
    with pytest.raises(ValueError, match="also a grid axis"):
        g.runs()


def test_day_axis_templates():
    base = {
        "build": {"window_start": "2013-01-01 13:00:00"},
        "requests": {"file": "../gen/manhattan-2013-01-01.requests.parquet"},
    }
    t = DayTemplate.default(base)
    assert t.settings("2013-01-15") == {
        "build.window_start": "2013-01-15 13:00:00",
        "requests.file": "../gen/manhattan-2013-01-15.requests.parquet",
    }
    t2 = DayTemplate.default({"build": {}, "requests": {"file": "r.csv"}})
    assert t2.settings(3)["requests.file"] == "r-3.csv"
    g = Grid()
    g.add_grid_text("day=2013-01-15,2013-01-16")
    g.day = t
    runs = g.runs()
    assert runs[1].values == {"day": "2013-01-16"}
    assert 'build.window_start="2013-01-16 13:00:00"' in runs[1].overrides
    with pytest.raises(ValueError, match="day"):
        DayTemplate.default(base, start="no placeholder")


def test_run_name_is_safe_and_bounded():
    assert run_name({"requests.file": "data/a b.csv"}) == "file-a-b.csv"
    long = run_name({f"s.k{i}": "x" * 20 for i in range(10)})
    assert len(long) <= 120


def test_seed_major_runs_every_point_of_a_seed_before_the_next():
    g = Grid()
    g.add_grid_text("theta=0,2")
    g.add_seeds(3, 7)
    specs = g.runs()
    assert [s.values["scenario.seed"] for s in specs] == [7, 8, 9, 7, 8, 9]  # the grid's order
    order = seed_major(specs)
    assert [(s.values["anticipation.theta"], s.values["scenario.seed"]) for s in order] == [
        (0, 7), (2, 7), (0, 8), (2, 8), (0, 9), (2, 9)]
    assert sorted(s.run_id for s in order) == sorted(s.run_id for s in specs)
    # a prefix of the execution order holds complete pairs
    done = order[:4]
    by_seed = {}
    for s in done:
        by_seed.setdefault(s.values["scenario.seed"], set()).add(s.values["anticipation.theta"])
    assert by_seed == {7: {0, 2}, 8: {0, 2}}


def test_seed_major_keeps_a_grid_without_seeds_as_it_is():
    g = Grid()
    g.add_grid_text("theta=0,2")
    g.add_grid_text("fleet=1,3")
    specs = g.runs()
    assert seed_major(specs) == specs
