"""Shenzhen (paper §6.5) on a real road network, with a seeded synthetic demand.

Network
    West Futian, Shenzhen: the OSMnx GraphML of ``<data_root>/shenzhen-futian-osmnx``
    (see its SOURCE.md; ODbL, © OpenStreetMap contributors), converted by
    :func:`~.graphml.build_graphml_net` (drivable classes, OSM lengths and speeds, largest
    SCC): 1,095 nodes / 2,130 edges, 206 km of road, ≈ 4.2 × 3.8 km.
Demand (synthetic)
    The paper's DiDi Udian requests are private and no public Shenzhen ridepooling demand
    exists, so the demand is drawn like the small city's (:func:`~.small_city.
    generate_small_city_requests`): ``n_requests`` (311) times uniform over 12 h, origins in
    two Gaussian clusters (35 % / 65 % of the bounding box; 55 % / 45 % of the requests),
    80 % of destinations in the origin's cluster, ≥ 500 m straight-line trips, one passenger,
    given by edge id (columns as the small city's, with ``origin_cluster`` /
    ``destination_cluster``).
    ``[build] peak_share`` > 0 draws that share of the request times in two commuter peaks
    (2 h and 10 h into the span, standard deviation ``[build] peak_sd_s``) instead of
    uniformly. ``[build] speed_factor`` scales every road's speed in the net
    (``scenarios/shenzhen-paper.sumocfg``, the paper's rejection regime: its own net file).

The demand seed is fixed by the scenario (``[build] seed``); ``[scenario] seed`` varies the
runs (vehicle placement, tie-breaks), so seed sweeps share one request table.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from .common import current_stamp, hash_inputs, read_stamp, say, stamp_file, write_json
from .graphml import build_graphml_net
from .small_city import (
    CLUSTER_SHARE,
    CLUSTER_SIGMA_FRAC,
    CLUSTERS,
    INTRA_CLUSTER_SHARE,
    PEAK_TIMES_S,
    generate_small_city_requests,
)

DATA_FOLDER = "shenzhen-futian-osmnx"
GRAPHML = f"{DATA_FOLDER}/G.graphml"

#: Bump when the demand generator changes so cached tables are rebuilt.
DEMAND_VERSION = 1


def build_shenzhen(
    graphml_file: str | Path,
    net_file: str | Path,
    requests_file: str | Path,
    *,
    seed: int = 1,
    n_requests: int = 311,
    horizon_s: float = 43_200.0,
    peaks: tuple[float, float] = (0.0, 1_800.0),
    speed_factor: float = 1.0,
    force: bool = False,
    progress: bool = True,
) -> tuple[Path, Path]:
    """Build (cached) the Shenzhen net and its synthetic two-cluster request table.

    Parameters
    ----------
    graphml_file
        The OSMnx GraphML.
    net_file, requests_file
        Files to write (the request table's ``.build.json`` stamp goes next to it).
    seed, n_requests, horizon_s
        Demand seed, size and time span (s).
    peaks
        ``(peak_share, peak_sd_s)``: share of the requests drawn in two commuter peaks and the
        peaks' standard deviation (s); share 0 = uniform over the span
        (:func:`~.small_city.generate_small_city_requests`).
    speed_factor
        Multiplies every road's speed in the net (:func:`~.graphml.build_graphml_net`).
    force
        Rebuild even when up to date.
    progress
        Print what is done.

    Returns
    -------
    net_file, requests_file
    """
    net_file, requests_file = Path(net_file), Path(requests_file)
    peak_share, peak_sd_s = (float(x) for x in peaks)
    t0 = time.perf_counter()
    build_graphml_net(graphml_file, net_file, speed_factor=speed_factor, force=force,
                      progress=progress)
    net_stamp = read_stamp(net_file.with_name(net_file.name.replace(".net.xml", ".build.json")))
    params: dict[str, Any] = {
        "demand_version": DEMAND_VERSION,
        "net_inputs_hash": (net_stamp or {}).get("inputs_hash", ""),
        "seed": int(seed),
        "n_requests": int(n_requests),
        "horizon_s": float(horizon_s),
        "clusters": CLUSTERS,
        "cluster_share": CLUSTER_SHARE,
        "sigma_frac": CLUSTER_SIGMA_FRAC,
        "intra_share": INTRA_CLUSTER_SHARE,
    }
    if peak_share > 0:  # (absent for the uniform demand: its cached tables stay valid)
        params.update(peak_share=float(peak_share), peak_sd_s=float(peak_sd_s),
                      peak_times_s=PEAK_TIMES_S)
    key = hash_inputs([], params)
    report = stamp_file(requests_file)
    stamp = current_stamp(report, key, requests_file, force=force)
    if stamp:
        say(
            progress,
            f"[shenzhen] {requests_file.name} is up to date ({stamp['requests']} requests)",
        )
        return net_file, requests_file
    df = generate_small_city_requests(
        net_file, requests_file, seed=seed, n_requests=n_requests, horizon_s=horizon_s,
        peak_share=peak_share, peak_sd_s=peak_sd_s,
    )
    write_json(
        report,
        {
            "inputs_hash": key,
            "params": params,
            "requests": len(df),
            "requests_per_cluster": {
                str(k): int(v) for k, v in df["origin_cluster"].value_counts().sort_index().items()
            },
            "synthetic": True,
            "build_s": round(time.perf_counter() - t0, 3),
        },
    )
    say(progress, f"[shenzhen] wrote {requests_file} ({len(df)} synthetic requests)")
    return net_file, requests_file
