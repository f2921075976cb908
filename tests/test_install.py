"""A non-editable install is self-contained (issue 22, item 1).

The wheel is built from a copy of the checkout and installed into a fresh virtual environment
(the test environment's packages are visible through a ``.pth`` line, so nothing is
downloaded); from another folder the installed copy lists its scenarios, copies one, runs a
shipped scenario by name and by its copy, and a data download without network fails with the
URL. The data-set download itself is checked against a local HTTP mirror of ../shared/data.
"""

from __future__ import annotations

import http.server
import os
import shutil
import site
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from sumo_ridepool.catalog import copy_scenario, resolve_scenario, shipped_scenarios
from sumo_ridepool.datasets import DATASETS, dataset, fetch

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("SUMO_RIDEPOOL_DATA", ROOT / ".." / "shared" / "data"))
TINY = ["--set", "build.grid=4", "--set", "build.n_requests=20", "--set", "fleet.size=3",
        "--set", "scenario.horizon_s=300", "--set", "build.window_s=300",
        "--set", "scenario.drain_s=300",
        "--set", "dispatcher.name=greedy", "--set", "scenario.mover=python", "--quiet"]


def _bin(venv: Path, name: str) -> Path:
    return venv / ("Scripts" if os.name == "nt" else "bin") / name


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A fresh venv with the built wheel installed: ``(python, env, workdir)``."""
    tmp = tmp_path_factory.mktemp("install")
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    for name in ("sumo_ridepool", "scenarios", "docs"):
        shutil.copytree(ROOT / name, src / name,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "generated"))
    dist = tmp / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
                    "--no-build-isolation", "-w", str(dist), str(src)],
                   check=True, capture_output=True, text=True, cwd=tmp)
    wheel = next(dist.glob("sumo_ridepool-*.whl"))
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = _bin(venv, "python")
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                              "['purelib'])"], check=True, capture_output=True,
                             text=True).stdout.strip()
    # the test environment's packages (the dependencies), after the venv's own; the
    # checkout's editable finder is a .pth in there and is not run for a .pth line
    (Path(purelib) / "deps.pth").write_text(
        "\n".join(p for p in site.getsitepackages() if "site-packages" in p) + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q",
                    "--no-deps", "--no-index", str(wheel)], check=True, capture_output=True,
                   text=True)
    work = tmp / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "SUMO_RIDEPOOL_DATA")}
    env.update(XDG_DATA_HOME=str(tmp / "xdg"), SUMO_RIDEPOOL_CACHE=str(tmp / "cache"))
    return py, env, work, Path(purelib)


def _run(installed, *args, check=True):
    py, env, work, _ = installed
    proc = subprocess.run([str(py), "-m", "sumo_ridepool", *args], cwd=work, env=env,
                          capture_output=True, text=True, timeout=300, check=False)
    if check:
        assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def test_wheel_runs_its_own_copy(installed):
    py, env, work, purelib = installed
    where = subprocess.run([str(py), "-c", "import sumo_ridepool; print(sumo_ridepool.__file__)"],
                           cwd=work, env=env, capture_output=True, text=True, check=True)
    assert Path(where.stdout.strip()).is_relative_to(purelib)  # not the checkout
    assert (purelib / "sumo_ridepool" / "docs" / "scenario.md").is_file()
    listed = _run(installed, "scenarios").stdout
    for name in shipped_scenarios():  # every scenario of the checkout is in the wheel
        assert f"  {name} " in listed
    assert str(purelib / "sumo_ridepool" / "scenarios") in listed
    presets = _run(installed, "presets").stdout  # the presets are package data of the wheel
    assert "anticipation: " in presets and "paper-ln: " in presets


def test_wheel_runs_shipped_scenario_by_name_and_copy(installed):
    _py, env, work, _ = installed
    by_name = _run(installed, "default", "--out", str(work / "run-name"), *TINY)
    assert '"requests": 20' in by_name.stdout
    kept = Path(env["XDG_DATA_HOME"]) / "sumo_ridepool" / "scenarios"
    assert (kept / "default.sumocfg").is_file()
    assert (kept / "generated" / "default.net.xml").is_file()  # derived files beside the copy
    _run(installed, "scenarios", "copy", "default", "mine")
    assert 'file = "generated/default.requests.csv"' in (work / "mine" / "default.toml").read_text()
    copied = _run(installed, "mine/default.sumocfg", "--out", "run-copy", *TINY)
    assert '"requests": 20' in copied.stdout
    assert (work / "mine" / "generated" / "default.requests.csv").is_file()
    assert not list(work.parent.glob("networks"))  # nothing outside the copy's folder


def test_wheel_missing_data_names_fetch(installed):
    env = installed[1]
    _run(installed, "scenarios", "copy", "shenzhen", "sz")
    proc = _run(installed, "build", "sz/shenzhen.sumocfg", check=False)
    assert proc.returncode == 2
    assert "python -m sumo_ridepool data fetch" in proc.stderr
    assert str(Path(env["XDG_DATA_HOME"]) / "sumo_ridepool" / "data") in proc.stderr
    assert "Traceback" not in proc.stderr


def test_wheel_fetch_without_network_names_url(installed):
    py, env, work, _ = installed
    offline = {**env, "HTTPS_PROXY": "http://127.0.0.1:9", "https_proxy": "http://127.0.0.1:9"}
    proc = subprocess.run([str(py), "-m", "sumo_ridepool", "data", "fetch",
                           "shenzhen-futian-osmnx", "--dest", "d"], cwd=work, env=offline,
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 2, proc.stderr
    url = dataset("shenzhen-futian-osmnx").files[0].url
    assert f"cannot download {url}" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (work / "d" / "shenzhen-futian-osmnx" / "G.graphml").exists()


# ---------------------------------------------------------------------- in this checkout
def test_copy_refuses_to_overwrite_edits(tmp_path):
    cfg = copy_scenario("default", tmp_path)
    sidecar = cfg.with_suffix(".toml")
    sidecar.write_text(sidecar.read_text() + "\n# my edit\n")
    with pytest.raises(FileExistsError, match="--force"):
        copy_scenario("default", tmp_path)
    copy_scenario("default", tmp_path, force=True)
    assert "my edit" not in sidecar.read_text()
    with pytest.raises(ValueError, match="no shipped scenario 'nope'"):
        copy_scenario("nope", tmp_path)
    assert resolve_scenario("scenarios/manhattan.sumocfg") == Path("scenarios/manhattan.sumocfg")


def test_data_root_order(tmp_path, monkeypatch):
    from sumo_ridepool.datadirs import default_data_root

    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    monkeypatch.delenv("SUMO_RIDEPOOL_DATA", raising=False)
    user = tmp_path / "xdg" / "sumo_ridepool" / "data"
    checkout = (ROOT / ".." / "shared" / "data").resolve()
    assert default_data_root() == (checkout if checkout.is_dir() else user)
    (user / "x").mkdir(parents=True)  # an empty data set folder (a failed fetch) does not count
    assert default_data_root() == (checkout if checkout.is_dir() else user)
    (user / "x" / "f.csv").write_text("1\n")  # a per-user folder with data comes first
    assert default_data_root() == user
    monkeypatch.setenv("SUMO_RIDEPOOL_DATA", str(tmp_path / "env"))
    assert default_data_root() == tmp_path / "env"


@pytest.mark.data
@pytest.mark.skipif(not SHARED_DATA.is_dir(), reason="needs ../shared/data")
def test_fetch_from_mirror_checks_sha256(tmp_path):
    mirror = tmp_path / "mirror"
    shutil.copytree(SHARED_DATA / "shenzhen-futian-osmnx", mirror / "shenzhen-futian-osmnx")

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *a, **k):
            super().__init__(*a, directory=str(mirror), **k)

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    url = f"http://127.0.0.1:{server.server_address[1]}"
    try:
        folder = fetch("shenzhen-futian-osmnx", tmp_path / "root", mirror=url)
        assert (folder / "G.graphml").read_bytes() == (
            SHARED_DATA / "shenzhen-futian-osmnx" / "G.graphml").read_bytes()
        bad = mirror / "shenzhen-futian-osmnx" / "G.graphml"
        bad.write_bytes(bad.read_bytes() + b"\n")
        from sumo_ridepool.errors import ToolError

        with pytest.raises(ToolError, match="wrong checksum"):
            fetch("shenzhen-futian-osmnx", tmp_path / "other", mirror=url)
        assert not (tmp_path / "other" / "shenzhen-futian-osmnx" / "G.graphml").exists()
    finally:
        server.shutdown()


@pytest.mark.data
@pytest.mark.skipif(not SHARED_DATA.is_dir(), reason="needs ../shared/data")
def test_pinned_checksums_match_shared_data():
    import hashlib

    for ds in DATASETS:
        for f in ds.files:
            path = SHARED_DATA / ds.name / f.name
            assert hashlib.sha256(path.read_bytes()).hexdigest() == f.sha256, path
