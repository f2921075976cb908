"""Command ``zones``: ``python -m sumo_ridepool zones NET.net.xml --t-max 150 [...]``.

The CSV it writes can be given to runs as ``rates.zones_file``; without it, runs use the
same zones through the cache (one solve per network and ``t_M``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_zones_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``zones`` command's arguments to ``parser``."""
    parser.add_argument("net", type=Path, help="SUMO network (.net.xml)")
    parser.add_argument(
        "--t-max",
        type=float,
        default=150.0,
        help="t_M (s): every node must be reachable from its zone centre within it (150)",
    )
    parser.add_argument(
        "--time-limit",
        type=float,
        default=3600.0,
        help="wall-clock safety net of the ILP in seconds (3600); hitting it makes the zones "
        "depend on the machine (a warning says so); not part of the cache key",
    )
    parser.add_argument(
        "--node-limit",
        type=int,
        default=1000,
        help="branch-and-bound node limit of the ILP (1000; 0: none): the deterministic "
        "budget, part of the cache key with the network and t_M",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="node -> zone CSV (node_id, zone, center_node_id); default NET stem + .zones.csv "
        "next to the network",
    )
    parser.add_argument(
        "--refresh",
        action="store_true",
        help="solve again and replace the cached zones that every run on this network and "
        "t_M uses (e.g. with a longer --time-limit)",
    )
    parser.add_argument("--threads", type=int, default=None, help="HiGHS threads")
    parser.add_argument(
        "--no-cache",
        action="store_true",
        help="solve again, neither reading nor writing the zones cache",
    )
    parser.add_argument("--verbose-solver", action="store_true", help="show the HiGHS log")


def _default_out(net: Path) -> Path:
    name = net.name
    for suffix in (".net.xml.gz", ".net.xml", ".xml.gz", ".xml"):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
            break
    return net.with_name(name + ".zones.csv")


def run_zones(args: argparse.Namespace) -> int:
    """Compute the zones of ``args.net``, print a summary and write the CSV.

    Returns
    -------
    int
        0 on success, 2 on a bad input (message on stderr).
    """
    from ..network import load_network
    from .zones import compute_zones, write_zones_csv

    net_path = Path(args.net)
    if not net_path.is_file():
        print(f"zones: network file not found: {net_path}", file=sys.stderr)
        return 2
    try:
        net = load_network(net_path, use_cache=not args.no_cache)
        zones = compute_zones(
            net,
            t_max=args.t_max,
            time_limit=args.time_limit,
            node_limit=args.node_limit,
            threads=args.threads,
            use_cache=not args.no_cache,
            msg=args.verbose_solver,
            refresh=args.refresh,
        )
    except ValueError as exc:
        print(f"zones: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out is not None else _default_out(net_path)
    write_zones_csv(net, zones, out)
    bound = "n/a" if zones.bound != zones.bound else f"{zones.bound:g}"
    gap = "n/a" if zones.gap != zones.gap else f"{zones.gap:.2%}"
    print(
        f"zones: {zones.n_zones} (t_M = {zones.t_max:g} s, {net.n_nodes} nodes) "
        f"status={zones.status} bound={bound} gap={gap} greedy={zones.greedy_zones} "
        f"seconds={zones.seconds:.2f}{' (cached)' if zones.cached else ''}"
    )
    print(f"wrote {out}")
    return 0
