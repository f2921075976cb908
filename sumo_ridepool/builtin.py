"""The built-in default scenario: a small grid city with a demand hot spot.

``python -m sumo_ridepool`` with no argument writes this scenario once into the cache
(``$SUMO_RIDEPOOL_CACHE`` or ``~/.cache/sumo_ridepool``), builds its network with SUMO's
netgenerate and its requests with a seeded generator, then runs it with the RTV dispatcher
(the paper's procedure). ``scenarios/default``
in the repository is the same scenario with ``build.recipe = "builtin"``.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd

from .cities.common import build_target, sumocfg_net_file
from .config import Scenario, load_scenario
from .errors import ToolError
from .network import cache_dir, load_network
from .requests import write_request_table

log = logging.getLogger(__name__)

BUILTIN_VERSION = 3  # 3: the RTV dispatcher (was greedy)
#: Span (s) of the built-in demand (500 requests in 30 min) unless ``build.window_s`` is set.
WINDOW_S = 1800.0

SUMOCFG = """<?xml version="1.0" encoding="UTF-8"?>
<configuration>
    <input>
        <net-file value="{net}"/>
    </input>
    <time>
        <step-length value="1"/>
    </time>
</configuration>
"""

SIDECAR = """# Built-in default scenario: a 12 x 12 grid city (200 m blocks) with a demand hot spot.
[scenario]
name = "default"
seed = 1
horizon_s = 1800
drain_s = 600
mover = "sumo"

[build]
recipe = "builtin"
grid = 12
grid_length_m = 200
n_requests = 500
hotspot_share = 0.5

[network]
# calibrated with benchmarks/calibrate_sumo.py on this net: SUMO ≈ 1.074 x matrix + 7.6 s per leg
time_factor = 1.075

[fleet]
size = 25
capacity = 3

[requests]
file = "{requests}"

[constraints]
delta_s = 60
omega_w_s = 300
omega_d_s = 600
pickup_slack_s = 8

[dispatcher]
# the paper's procedure (Alonso-Mora RTV + ILP); its deterministic trip budget
# (max_candidates_per_vehicle, default 200) keeps this dense city's trip enumeration bounded
name = "{dispatcher}"
"""


def write_builtin(folder: Path, dispatcher: str = "rtv") -> Path:
    """Write the default scenario's ``.sumocfg`` and ``.toml`` into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    cfg = folder / "default.sumocfg"
    cfg.write_text(SUMOCFG.format(net="default.net.xml"))
    (folder / "default.toml").write_text(
        SIDECAR.format(requests="default.requests.csv", dispatcher=dispatcher))
    return cfg


def is_builtin(scn: Scenario) -> bool:
    """Whether ``scn`` is the built-in scenario (its files in the cache, not the user's)."""
    folder = scn.sidecar.parent
    return folder.name.startswith("builtin-v") and folder.parent == cache_dir()


def builtin_scenario(overrides: list[str] | None = None, *, preset: str = "") -> Scenario:
    """Load (writing it first if needed) the built-in scenario from the cache (``preset``: a
    shipped preset applied over its sidecar, see :func:`~sumo_ridepool.config.load_scenario`)."""
    folder = cache_dir() / f"builtin-v{BUILTIN_VERSION}"
    cfg = folder / "default.sumocfg"
    if not cfg.is_file():
        write_builtin(folder)
    try:
        return load_scenario(cfg, overrides, preset=preset)
    except ValueError as exc:  # name the built-in scenario, not its copy in the cache
        text = str(exc).replace(str(folder / "default.toml"), "the built-in scenario")
        raise type(exc)(text) from exc


def generate_grid(net_file: Path, n: int, length: float) -> None:
    """Build an ``n x n`` grid with netgenerate (no internal links, turnarounds kept).

    netgenerate writes a temporary file that is renamed when it succeeded, so a netgenerate
    that fails or is killed (a file size limit: ``SIGXFSZ``) leaves no partial network.
    """
    import sumolib

    net_file.parent.mkdir(parents=True, exist_ok=True)
    tmp = net_file.with_name(f".{net_file.name}.{os.getpid()}.partial.net.xml")
    cmd = [sumolib.checkBinary("netgenerate"), "--grid", "--grid.number", str(n),
           "--grid.length", str(length), "--no-internal-links", "true",
           "--default.speed", "13.89", "--no-turnarounds.geometry", "false", "--tls.guess", "false",
           "-o", str(tmp)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0 or not complete_net(tmp):
            how = (f"was killed by {signal.Signals(-proc.returncode).name}"
                   if proc.returncode < 0 else f"exited with {proc.returncode}"
                   if proc.returncode else "wrote an incomplete network")
            if proc.returncode == -signal.SIGXFSZ:
                how += " (the file size limit, ulimit -f)"
            err = proc.stderr.strip()
            msg = f"netgenerate failed for {net_file}: it {how}" + (f": {err}" if err else "")
            raise ToolError(msg)
        os.replace(tmp, net_file)
    finally:
        tmp.unlink(missing_ok=True)


def complete_net(path: Path) -> bool:
    """Whether the network file ``path`` ends with its closing ``</net>`` (a netgenerate or
    copy cut short does not); reads only the file's last bytes."""
    try:
        with open(path, "rb") as fh:
            size = fh.seek(0, os.SEEK_END)
            fh.seek(max(0, size - 512))
            return fh.read().rstrip().endswith(b"</net>")
    except OSError:
        return False


def generate_requests(scn: Scenario, out: Path) -> None:
    """Requests seeded by ``build.seed``: ``hotspot_share`` of origins near one corner, the rest
    uniform."""
    b = scn.st.build
    net = load_network(scn.net_file)
    rng = np.random.default_rng([b.seed, 7])
    edges = net.largest_scc_edges()
    mid = (net.node_xy[net.edge_from[edges]] + net.node_xy[net.edge_to[edges]]) / 2
    span = net.node_xy.max(axis=0)
    hot_center = span * np.array([0.75, 0.7])
    near = edges[np.linalg.norm(mid - hot_center, axis=1) < 0.2 * span.max()]
    n = b.n_requests
    horizon = demand_window_s(scn)
    hot = rng.random(n) < b.hotspot_share
    orig = np.where(hot, rng.choice(near, n), rng.choice(edges, n))
    dest = rng.choice(edges, n)
    same = orig == dest
    dest[same] = rng.choice(edges, int(same.sum()))
    times = np.sort(rng.uniform(0, horizon, n)).round(1)
    write_request_table(pd.DataFrame({
        "id": [f"r{k}" for k in range(n)], "time_s": times,
        "origin_edge": [net.edge_ids[e] for e in orig],
        "destination_edge": [net.edge_ids[e] for e in dest],
        "passengers": 1,
    }), out)  # atomic: parallel runs never read half a file


def demand_window_s(scn: Scenario) -> float:
    """Span (s) of the generated demand: ``build.window_s``, else :data:`WINDOW_S`; never
    ``scenario.horizon_s``, which only ends the request window of a run."""
    return float(scn.st.build.window_s or WINDOW_S)


def _reusable(path: Path, params: dict, *, force: bool = False) -> bool:
    """Whether ``path`` can be used as it is.

    A file without a build report (and without the report of earlier versions,
    ``.stamp.json``) is the user's own (e.g. ``--set requests.file=...``): never rebuilt. A
    file with one was generated here and is rebuilt when its settings changed, or with
    ``force`` (:func:`~sumo_ridepool.cities.common.current_stamp`, the scheme of every recipe).
    """
    from .cities.common import current_stamp, hash_inputs, stamp_file

    legacy = path.with_name(path.name + ".stamp.json")
    if path.is_file() and not stamp_file(path).is_file() and not legacy.is_file():
        return True
    return current_stamp(stamp_file(path), hash_inputs([], params), path, force=force) is not None


def _write_report(path: Path, params: dict) -> None:
    from .cities.common import hash_inputs, stamp_file, write_json

    write_json(stamp_file(path), {"recipe": "builtin", "params": params,
                                  "inputs_hash": hash_inputs([], params)})
    legacy = path.with_name(path.name + ".stamp.json")
    legacy.unlink(missing_ok=True)


def ensure_builtin(scn: Scenario, *, force: bool = False) -> None:
    """Build the network and requests of a ``recipe = "builtin"`` scenario.

    Each derived file is rebuilt when the settings it was built from change (a
    ``<file>.build.json`` next to it records them).
    """
    raw = scn.settings["build"]  # as written (the stamps of earlier builds hold these)
    b = scn.st.build
    net_stamp = {"v": BUILTIN_VERSION, "grid": raw["grid"], "grid_length_m": raw["grid_length_m"]}
    broken = (scn.net_file.suffix != ".gz" and scn.net_file.is_file()
              and not complete_net(scn.net_file))
    if broken:  # a build cut short (e.g. by a file size limit before builds were atomic)
        log.warning("%s is truncated (no closing </net>): it is built again", scn.net_file)
    if broken or not _reusable(scn.net_file, net_stamp, force=force):
        # never through a symbolic link out of the scenario folder (docs/reliability.md)
        sumocfg_net_file(scn.sumocfg, built=True)
        generate_grid(scn.net_file, b.grid, b.grid_length_m)
        _write_report(scn.net_file, net_stamp)
    if scn.st.requests.from_routes:
        return  # a DRT scenario: the requests are the persons of its route files
    req = scn.path(scn.st.requests.file)
    req_stamp = {**net_stamp, "n_requests": raw["n_requests"],
                 "hotspot_share": raw["hotspot_share"], "seed": raw["seed"],
                 "window_s": demand_window_s(scn)}
    if not _reusable(req, req_stamp, force=force):
        if "requests.file" not in scn.caller_builds:  # a sweep's own table: built there
            build_target(scn.sidecar.parent, scn.st.requests.file)
        generate_requests(scn, req)
        _write_report(req, req_stamp)
