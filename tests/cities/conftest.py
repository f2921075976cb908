"""Fixtures of the city tests: the shared data folder and a converted Manhattan net."""

from __future__ import annotations

import importlib.util
import os
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def data_root() -> Path:
    """``$SUMO_RIDEPOOL_DATA`` or ``../shared/data`` relative to the repository."""
    env = os.environ.get("SUMO_RIDEPOOL_DATA")
    return Path(env) if env else (REPO / ".." / "shared" / "data").resolve()


def need_geo() -> None:
    """Skip unless lon/lat snapping can work (sumolib needs pyproj, and rtree to be fast)."""
    missing = [m for m in ("pyproj", "rtree") if importlib.util.find_spec(m) is None]
    if missing:
        pytest.skip(
            f"lon/lat snapping needs {' and '.join(missing)} (sumolib geo projection / "
            "spatial index); not installed"
        )


@pytest.fixture(scope="session")
def data() -> Path:
    """The shared data folder (skips when absent)."""
    root = data_root()
    if not (root / "manhattan-network-wallar").is_dir():
        pytest.skip(
            f"shared data not found at {root} (set SUMO_RIDEPOOL_DATA or see "
            "tools/download_data.py)"
        )
    return root


@pytest.fixture(scope="session")
def manhattan_net(data, tmp_path_factory) -> Path:
    """The wallar graph converted for weekday hour 13 (built once per session)."""
    from sumo_ridepool.cities.manhattan import build_manhattan_net

    out = tmp_path_factory.mktemp("manhattan")
    return build_manhattan_net(data / "manhattan-network-wallar", out, "week", 13, progress=False)


def copy_converted_net(net: Path, dest: Path) -> Path:
    """Copy the converted net ``net`` with its build report (and the netconvert inputs beside
    it) into ``dest``, where the recipe finds it up to date; returns the copy's net file."""
    for f in net.parent.glob(net.name.removesuffix(".net.xml") + ".*"):
        shutil.copy2(f, dest / f.name)
    return dest / net.name


@pytest.fixture(scope="session")
def manhattan_road(manhattan_net):
    """``load_network`` of the converted net."""
    from sumo_ridepool.network import load_network

    return load_network(manhattan_net)
