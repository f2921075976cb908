"""Zones ILP (Wallar et al. 2018) on the paper's Manhattan graph.

Builds a :class:`~sumo_ridepool.network.RoadNetwork` straight from the CSVs of
``data/manhattan-network-wallar`` (4,091 nodes / 9,452 edges) with the **weekday hour-13**
travel times (``week.csv`` column of hour 13, seconds) and solves the zones ILP with
``t_M`` = 150 s. The paper reports M = 167 zones.

Usage::

    python benchmarks/zones_manhattan.py [--data DIR] [--t-max 150] [--time-limit 300]
        [--out zones.csv] [--no-cache] [--plot zones.png]
    python benchmarks/zones_manhattan.py --net BUILTIN/default.net.xml --time-limit 20  # tiny

``--net`` solves the same ILP on any SUMO network instead (the test suite's size: the
built-in 12 x 12 grid).

This is a small benchmark loader only; the Manhattan -> SUMO converter lives elsewhere.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from sumo_ridepool.cities.manhattan import wallar_network
from sumo_ridepool.datadirs import default_data_root
from sumo_ridepool.network import RoadNetwork
from sumo_ridepool.rates.zones import compute_zones, write_zones_csv

#: $SUMO_RIDEPOOL_DATA, else ../shared/data beside the repository
DEFAULT_DATA = default_data_root() / "manhattan-network-wallar"


def load_manhattan(data_dir: str | Path = DEFAULT_DATA, *, hour: int = 13) -> RoadNetwork:
    """Manhattan graph with weekday ``hour`` travel times (``cities.manhattan.wallar_network``)."""
    return wallar_network(data_dir, "week", hour)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the zone count, ILP status, gap and seconds."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--data", type=Path, default=DEFAULT_DATA)
    p.add_argument("--net", type=Path, default=None,
                   help="a SUMO .net.xml instead of the Manhattan graph (tiny runs)")
    p.add_argument("--hour", type=int, default=13)
    p.add_argument("--t-max", type=float, default=150.0)
    p.add_argument("--time-limit", type=float, default=300.0)
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--out", type=Path, default=None, help="write node,zone,center CSV")
    p.add_argument("--plot", type=Path, default=None, help="write a PNG of the zones")
    p.add_argument("--no-cache", action="store_true")
    p.add_argument("--msg", action="store_true", help="show the HiGHS log")
    p.add_argument(
        "--rates-timing",
        type=int,
        default=0,
        metavar="EPOCHS",
        help="also time every rate's update over EPOCHS epochs of synthetic demand",
    )
    args = p.parse_args(argv)

    t0 = time.perf_counter()
    if args.net is not None:
        from sumo_ridepool.network import load_network

        net = load_network(args.net)
    else:
        net = load_manhattan(args.data, hour=args.hour)
    t_load = time.perf_counter() - t0
    finite = np.isfinite(net.times)
    print(
        f"network: {net.n_nodes} nodes, {net.n_edges} edges, all-pairs {t_load:.1f} s, "
        f"reachable pairs {finite.mean():.4f}"
    )
    cover = (net.times <= args.t_max).sum(axis=0)
    print(
        f"coverage within t_M={args.t_max:g} s: nonzeros {int(cover.sum())}, "
        f"per node min {cover.min()} median {np.median(cover):.0f} max {cover.max()}"
    )
    z = compute_zones(
        net,
        t_max=args.t_max,
        time_limit=args.time_limit,
        threads=args.threads,
        use_cache=not args.no_cache,
        msg=args.msg,
    )
    print(
        f"zones: {z.n_zones} (paper: 167) status={z.status} objective={z.objective:g} "
        f"bound={z.bound:g} gap={z.gap:.4%} greedy={z.greedy_zones} "
        f"seconds={z.seconds:.1f} cached={z.cached}"
    )
    sizes = np.bincount(z.node_zone, minlength=z.n_zones)
    d = net.times[z.centers[z.node_zone], np.arange(net.n_nodes)]
    print(
        f"zone sizes: min {sizes.min()} median {np.median(sizes):.0f} max {sizes.max()}; "
        f"centre->node time max {d.max():.1f} s mean {d.mean():.1f} s"
    )
    if args.out is not None:
        write_zones_csv(net, z, args.out)
        print(f"wrote {args.out}")
    if args.plot is not None:
        from sumo_ridepool.rates.record import plot_rate_map

        rng = np.random.default_rng(0)
        colour = rng.permutation(z.n_zones)[z.node_zone].astype(float)
        plot_rate_map(net, colour, args.plot, title=f"{z.n_zones} zones, t_M={args.t_max:g} s",
                      cmap="tab20")
        print(f"wrote {args.plot}")
    if args.rates_timing:
        time_rates(net, z, args.rates_timing)
    return 0


def time_rates(net: RoadNetwork, zones, epochs: int, *, per_epoch: float = 130.0) -> None:
    """Time ``update`` of the seven rates on synthetic demand (Poisson, 130 requests/min).

    Origins are drawn with node weights from a seeded gamma field (a rough hot-spot pattern);
    30 % of them are "rejected". History for Gen_H: nine synthetic days of the same process.
    """
    from sumo_ridepool.rates import RATE_NAMES, make_rate

    rng = np.random.default_rng(0)
    weight = rng.gamma(0.5, size=net.n_nodes)
    weight /= weight.sum()
    history = []
    for _ in range(9):
        k = rng.poisson(per_epoch * epochs)
        t = rng.uniform(0, 60.0 * epochs, k)
        history.append(np.column_stack([t, rng.choice(net.n_nodes, k, p=weight)]))
    gens = [rng.choice(net.n_nodes, rng.poisson(per_epoch), p=weight) for _ in range(epochs)]
    rejs = [g[rng.random(len(g)) < 0.3] for g in gens]
    for name in RATE_NAMES:
        t0 = time.perf_counter()
        model = make_rate(name, net, seed=0, history=history, zones=zones)
        t_make = time.perf_counter() - t0
        t0 = time.perf_counter()
        prev = np.zeros(0, dtype=np.int64)
        for i in range(epochs):
            out = model.update(60.0 * (i + 1), gens[i], prev)
            prev = rejs[i]
        per = (time.perf_counter() - t0) / epochs
        print(
            f"rate {name:7s}: build {t_make * 1e3:7.1f} ms, update {per * 1e3:7.2f} ms/epoch, "
            f"last epoch mean {out.mean():.4f} max {out.max():.3f}"
        )


if __name__ == "__main__":
    raise SystemExit(main())
