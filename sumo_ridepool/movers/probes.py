"""Probe vehicles in SUMO: driven travel times on a converted network (``cities.drive_check``).

One probe vehicle per random origin/destination edge pair drives the route
``simulation.findRoute`` gives (libsumo, step length 1 s, departures spaced so that the probes
hardly meet). Lives in ``movers/`` because only this package talks to SUMO's control API.
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd


def measure_driven_times(
    net_file: str | Path,
    ref_edge_time: Mapping[str, float],
    *,
    n_pairs: int = 50,
    seed: int = 1,
    sigma: float = 0.5,
    speed_dev: float = 0.0,
    depart_gap_s: float = 10.0,
    max_sim_s: float = 20_000.0,
) -> pd.DataFrame:
    """Drive one probe vehicle per random edge pair and compare with reference times.

    Parameters
    ----------
    net_file
        SUMO network.
    ref_edge_time
        Reference travel time (s) per SUMO edge id (e.g. the data's hourly times).
    n_pairs
        Number of origin/destination pairs.
    seed
        Seed of the pair sampling.
    sigma
        Krauss driver imperfection of the probes (SUMO's default is 0.5).
    speed_dev
        Speed-factor deviation of the probes (SUMO's default is 0.1; 0 = drive at the limit).
    depart_gap_s
        Seconds between two probes' departures.
    max_sim_s
        Stop the simulation after this many simulated seconds.

    Returns
    -------
    pandas.DataFrame
        One row per pair: ``vehicle, from_edge, to_edge, n_edges, route_length_m, ref_s,
        router_s, sumo_s, diff_s, rel_err`` (``rel_err = (sumo_s - ref_s) / ref_s``); probes
        that did not arrive have ``sumo_s = nan``.

    Raises
    ------
    ValueError
        If the net has fewer than two edges with reference times.
    """
    import libsumo
    import sumolib

    net_file = Path(net_file)
    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory(prefix="drive_check_") as tmp:
        tripinfo = Path(tmp) / "tripinfo.xml"
        libsumo.start(
            [
                sumolib.checkBinary("sumo"),
                "-n",
                str(net_file),
                "--step-length",
                "1",
                "--tripinfo-output",
                str(tripinfo),
                "--no-step-log",
                "true",
                "--duration-log.disable",
                "true",
                "--no-warnings",
                "true",
                "--seed",
                str(seed),
            ]
        )
        try:
            edges = [
                e for e in libsumo.edge.getIDList() if not e.startswith(":") and e in ref_edge_time
            ]
            if len(edges) < 2:
                msg = f"{net_file}: fewer than two edges have reference times"
                raise ValueError(msg)
            libsumo.vehicletype.copy("DEFAULT_VEHTYPE", "probe")
            libsumo.vehicletype.setImperfection("probe", float(sigma))
            libsumo.vehicletype.setSpeedDeviation("probe", float(speed_dev))
            rows: list[dict[str, Any]] = []
            k = 0
            while len(rows) < n_pairs and k < 20 * n_pairs:
                k += 1
                a, b = rng.choice(len(edges), size=2, replace=False)
                route = libsumo.simulation.findRoute(edges[a], edges[b], vType="probe")
                if not route.edges:
                    continue
                vid = f"probe{len(rows)}"
                libsumo.route.add(f"r_{vid}", list(route.edges))
                libsumo.vehicle.add(
                    vid,
                    f"r_{vid}",
                    typeID="probe",
                    depart=str(len(rows) * depart_gap_s),
                    departPos="0",
                    departSpeed="0",
                    arrivalPos="max",
                )
                rows.append(
                    {
                        "vehicle": vid,
                        "from_edge": edges[a],
                        "to_edge": edges[b],
                        "n_edges": len(route.edges),
                        "route_length_m": float(route.length),
                        "ref_s": float(sum(ref_edge_time[e] for e in route.edges)),
                        "router_s": float(route.travelTime),
                    }
                )
            while libsumo.simulation.getMinExpectedNumber() > 0:
                if libsumo.simulation.getTime() > max_sim_s:
                    break
                libsumo.simulationStep()
        finally:
            libsumo.close()
        durations = {
            t.get("id"): float(t.get("duration", "nan"))
            for t in ET.parse(tripinfo).getroot().iter("tripinfo")
        }
    df = pd.DataFrame(rows)
    df["sumo_s"] = df["vehicle"].map(durations).astype(float)
    df["diff_s"] = df["sumo_s"] - df["ref_s"]
    df["rel_err"] = df["diff_s"] / df["ref_s"]
    return df
