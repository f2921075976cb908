"""Shared fixtures: tiny real scenarios built with SUMO's netgenerate."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from sumo_ridepool.builtin import write_builtin
from sumo_ridepool.config import load_scenario

SHARED_DATA = Path(
    os.environ.get(
        "SUMO_RIDEPOOL_DATA", Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
    )
)


@pytest.fixture(autouse=True, scope="session")
def _cache(tmp_path_factory):
    """Keep the matrix cache of the test session out of the user's home."""
    old = os.environ.get("SUMO_RIDEPOOL_CACHE")
    os.environ["SUMO_RIDEPOOL_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    yield
    if old is None:
        os.environ.pop("SUMO_RIDEPOOL_CACHE", None)
    else:
        os.environ["SUMO_RIDEPOOL_CACHE"] = old


TINY = [
    "build.grid=5", "build.n_requests=60", "build.hotspot_share=0.5",
    "scenario.horizon_s=900", "build.window_s=900", "scenario.drain_s=600",
    "fleet.size=4",
]


def sets(overrides: list[str]) -> list[str]:
    """The command-line form of ``overrides``: ``["--set", o1, "--set", o2, ...]``."""
    return [arg for o in overrides for arg in ("--set", o)]


@pytest.fixture(scope="session")
def tiny_dir(tmp_path_factory) -> Path:
    """A folder holding the tiny scenario (5 x 5 grid, 4 vehicles, 60 requests)."""
    folder = tmp_path_factory.mktemp("tiny")
    write_builtin(folder, dispatcher="greedy")
    return folder


def _listing(root: Path) -> dict[str, tuple[int, int]]:
    """Every path under ``root`` with its size and mtime."""
    return {str(f): (f.stat().st_size, f.stat().st_mtime_ns) for f in root.rglob("*")}


@pytest.fixture(scope="session")
def tiny_sweep(tiny_dir, tmp_path_factory) -> Path:
    """A real tiny sweep, read by several test files (the report's figures, the stored doc
    tables): fleet.size 1, 2 x seeds 1, 2 of the tiny scenario (Python mover), one worker
    process. Read-only: the session fails at its teardown if a test changed a file in it."""
    from sumo_ridepool.batch.grid import Grid
    from sumo_ridepool.batch.sweep import SweepConfig, run_sweep

    out = tmp_path_factory.mktemp("tiny_sweep")
    g = Grid(base=[*TINY, "scenario.mover=python"])
    g.add_grid_text("fleet=1,2")
    g.add_seeds(2, 1)
    res = run_sweep(SweepConfig(tiny_dir / "default.sumocfg", out, g, workers=1,
                                isolate="worker", progress=False))
    assert not res.failed
    before = _listing(out)
    yield out
    assert _listing(out) == before, "a test changed the shared tiny_sweep"


@pytest.fixture
def tiny(tiny_dir):
    """Factory: ``tiny(*overrides)`` loads the tiny scenario with extra ``--set`` overrides."""

    def load(*overrides: str):
        return load_scenario(tiny_dir / "default.sumocfg", TINY + list(overrides))

    return load


def pytest_terminal_summary(terminalreporter):
    """Report how many generated inputs the fuzz suite (tests/fuzz) ran."""
    import sys

    helpers = sys.modules.get("fuzz_helpers")
    if helpers is not None and helpers.COUNT["inputs"]:
        terminalreporter.write_line(
            f"fuzz: {helpers.COUNT['inputs']} generated inputs "
            f"(SUMO_RIDEPOOL_FUZZ_EXAMPLES={helpers.EXAMPLES} per test)")
