"""Measure SUMO's driven times against the dispatcher's matrix times and fit a calibration.

Each of N vehicles starts parked at the end of a random edge, drives the matrix shortest path
to a random edge and stops at its end (as a pickup would). We compare SUMO's arrival time
with ``loc_time`` and fit ``sumo ≈ slope · matrix + intercept`` (intercept = start/stop losses
per leg).

With ``--mesosim`` the same pairs are driven by SUMO's mesoscopic model the way the meso
mover drives its legs (``sumo_ridepool/movers/meso.py``: no stops; a vehicle inserted at the
end of its start edge, with departure speed 0, whose arrival at the end of its route is the
stop), with the meso options of ``--sumo-arg`` (e.g. ``--sumo-arg=--meso-tauff=1.13``).
``--record`` writes the result (the fit and the options) into the network's build report
``<net stem>.build.json`` as ``calibration["micro"|"meso"]``.

Usage::

    python benchmarks/calibrate_sumo.py NET.net.xml [--pairs 200] [--seed 1]
    python benchmarks/calibrate_sumo.py NET.net.xml --mesosim --record
    python benchmarks/calibrate_sumo.py BUILTIN/default.net.xml --pairs 6   # tiny (tests)

Fewer than two legs driven to the end is a failed measurement: ``FAILED: ...``, exit code 1,
no fit printed or recorded.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from sumo_ridepool.network import load_network


def _pairs(net: object, pairs: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``pairs`` random (origin, destination) edges of the largest SCC, origin != destination."""
    rng = np.random.default_rng(seed)
    edges = net.largest_scc_edges()  # type: ignore[attr-defined]
    a = rng.choice(edges, pairs)
    b = rng.choice(edges, pairs)
    keep = a != b
    return a[keep], b[keep]


def _add_leg(tc: object, k: int, ids: list[str], *, mesosim: bool) -> None:
    """Vehicle ``c<k>`` on the edges ``ids`` (the leg's start edge first)."""
    if mesosim:
        # as the meso mover: meso inserts a vehicle at the start of its first edge whatever
        # the position asked for, so a leg starts on the edge after the stop's, no stops
        tc.route.add(f"c{k}", ids[1:])  # type: ignore[attr-defined]
        tc.vehicle.add(f"c{k}", f"c{k}", "cal", "0", "best", "0", "0")  # type: ignore[attr-defined]
        return
    # micro: parked at the end of the start edge, then a stop at the end of the last one
    tc.route.add(f"c{k}", ids)  # type: ignore[attr-defined]
    tc.vehicle.add(f"c{k}", f"c{k}", "cal", "0", "best", "stop", "0")  # type: ignore[attr-defined]
    for edge, duration in ((ids[0], 0.0), (ids[-1], 5.0)):
        tc.vehicle.setStop(f"c{k}", edge, tc.lane.getLength(edge + "_0"), 0,  # type: ignore[attr-defined]
                           duration, 0)


def _drive(tc: object, n: int, *, mesosim: bool) -> tuple[dict[str, float], dict[str, float]]:
    """Step until the ``n`` legs arrived (at most 7,200 s): their start and arrival times.

    Micro: the start is the end of the first stop, the arrival that of the stop at the end.
    Meso (no stop events): departure and arrival of the vehicle."""
    start: dict[str, float] = {}
    arrive: dict[str, float] = {}
    sim, veh = tc.simulation, tc.vehicle  # type: ignore[attr-defined]
    while len(arrive) < n and sim.getTime() < 7200:
        tc.simulationStep()  # type: ignore[attr-defined]
        now = sim.getTime()
        if mesosim:
            for v in sim.getDepartedIDList():
                start.setdefault(v, now - 1.0)  # departed during the step that ended at now
            for v in sim.getArrivedIDList():
                arrive.setdefault(v, now)
            continue
        for v in sim.getStopEndingVehiclesIDList():
            start.setdefault(v, now)
        for v in sim.getStopStartingVehiclesIDList():
            if v in start and v not in arrive:
                arrive[v] = veh.getStops(v, 1)[0].arrival
    return start, arrive


def measure(net_file: Path, pairs: int, seed: int, *, time_factor: float = 1.0,
            edge_penalty_s: float = 0.0, mesosim: bool = False,
            sumo_args: tuple[str, ...] = ()) -> dict:
    """SUMO's driven times of random legs against the matrix, with the fits of :func:`_fit`.

    Parameters
    ----------
    net_file
        The SUMO network.
    pairs, seed
        Number of random legs and the seed that draws them.
    time_factor, edge_penalty_s
        The matrix's calibration (``load_network``).
    mesosim
        ``False``: the microscopic model, each vehicle between two stops; ``True``: the
        mesoscopic model, legs driven as the meso mover drives them.
    sumo_args
        Extra SUMO options (the meso ones, e.g. ``--meso-junction-control``).
    """
    import libsumo as tc

    net = load_network(net_file, time_factor=time_factor, edge_penalty_s=edge_penalty_s)
    a, b = _pairs(net, pairs, seed)
    with tempfile.TemporaryDirectory() as tmp:
        tc.start(["sumo", "-n", str(net_file), "--step-length", "1", "--no-step-log", "true",
                  "--no-warnings", "true", *(["--mesosim", "true"] if mesosim else []),
                  *sumo_args, "--log", str(Path(tmp) / "log")])
        tc.vehicletype.copy("DEFAULT_VEHTYPE", "cal")
        tc.vehicletype.setSpeedDeviation("cal", 0.0)
        tc.vehicletype.setImperfection("cal", 0.0)
        n_edges = []
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            route = [int(x), *net.path_edges(int(x), int(y))]
            n_edges.append(len(route) - 1)
            _add_leg(tc, k, [net.edge_ids[e] for e in route], mesosim=mesosim)
        start, arrive = _drive(tc, len(a), mesosim=mesosim)
        tc.close()
    idx = [k for k in range(len(a)) if f"c{k}" in arrive and f"c{k}" in start]
    if len(idx) < 2:  # a failed measurement: no fit
        msg = f"{len(idx)} leg(s) driven to the end: too few for a fit"
        raise ValueError(msg)
    sumo_t = np.array([arrive[f"c{k}"] - start[f"c{k}"] for k in idx])
    mat = np.array([net.loc_time(int(a[k]), int(b[k])) for k in idx])
    ne = np.array([n_edges[k] for k in idx], dtype=float)
    return _fit(sumo_t, mat, ne)


def _fit(sumo_t: np.ndarray, mat: np.ndarray, ne: np.ndarray) -> dict:
    """Ratio, linear fit ``sumo ≈ slope · matrix + intercept`` and the per-edge fit
    ``sumo ≈ matrix · factor + edges · penalty`` (the network's ``time_factor`` and
    ``edge_penalty_s``)."""
    coef, *_ = np.linalg.lstsq(np.c_[mat, np.ones_like(mat)], sumo_t, rcond=None)
    per_edge, *_ = np.linalg.lstsq(np.c_[mat, ne], sumo_t, rcond=None)
    rel = (sumo_t - mat) / mat
    return {"pairs": len(mat), "mean_matrix_s": float(mat.mean()),
            "mean_sumo_s": float(sumo_t.mean()), "mean_rel_error": float(rel.mean()),
            "p90_abs_error_s": float(np.percentile(np.abs(sumo_t - mat), 90)),
            "mean_edges": float(ne.mean()),
            "ratio_sumo_over_matrix": float(sumo_t.sum() / mat.sum()),
            "fit_slope": float(coef[0]), "fit_intercept_s": float(coef[1]),
            "fit_time_factor": float(per_edge[0]), "fit_edge_penalty_s": float(per_edge[1])}


def record(net_file: Path, model: str, result: dict) -> Path:
    """Write ``result`` into the build report of ``net_file`` (``calibration[model]``)."""
    import json

    from sumo_ridepool.cities.common import read_stamp

    stem = net_file.name[: -len(".net.xml")] if net_file.name.endswith(".net.xml") else \
        net_file.stem
    report_file = net_file.with_name(f"{stem}.build.json")
    report = read_stamp(report_file) or {}
    report.setdefault("calibration", {})[model] = result
    tmp = report_file.with_name(report_file.name + ".tmp")
    tmp.write_text(json.dumps(report, indent=1))
    tmp.replace(report_file)
    return report_file


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("net", type=Path)
    p.add_argument("--pairs", type=int, default=200)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--time-factor", type=float, default=1.0)
    p.add_argument("--edge-penalty", type=float, default=0.0)
    p.add_argument("--mesosim", action="store_true", help="SUMO's mesoscopic model")
    p.add_argument("--sumo-arg", action="append", default=[], metavar="OPTION",
                   help="extra SUMO option (meso: --sumo-arg=--meso-tauff=1.13)")
    p.add_argument("--record", action="store_true",
                   help="write the result into the network's build report")
    args = p.parse_args(argv)
    try:
        res = measure(args.net, args.pairs, args.seed, time_factor=args.time_factor,
                      edge_penalty_s=args.edge_penalty, mesosim=args.mesosim,
                      sumo_args=tuple(args.sumo_arg))
    except ValueError as exc:
        print(f"FAILED: {exc}: no figure", file=sys.stderr)
        return 1
    res.update(command="python benchmarks/calibrate_sumo.py " + " ".join(sys.argv[1:]),
               sumo_args=list(args.sumo_arg), matrix_time_factor=args.time_factor,
               matrix_edge_penalty_s=args.edge_penalty)
    print(res)
    if args.record:
        model = "meso" if args.mesosim else "micro"
        print(f"recorded as calibration[{model!r}] in {record(args.net, model, res)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
