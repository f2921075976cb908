"""``python -m benchmarks``: run every benchmark and write one JSON of their figures.

Each benchmark runs in its own subprocess (its wall time and peak memory are its own) and
writes its figures as JSON; this runner collects them, with the environment they were taken
in (Python, numba, HiGHS and SUMO versions, cores, load average before and after, git
commit and whether the tree was clean), into ``--out`` (default
``runs/benchmarks-<timestamp>.json``).

Benchmarks (``--only`` takes a comma list of these names):

``compile``     first-run numba compile time (``bench_compile.py``)
``builtin``     the README's first command, ``python -m sumo_ridepool``, on a fresh scenario
                cache and an empty numba cache (a fresh clone), then again with the cache
``dispatch``    RTV dispatch scaling on the real Manhattan graph (``bench_dispatch.py``):
                fleet x demand -> dispatch p50/p95 wall, ILP size, memory, rejection rate
``meso``        SUMO meso vs micro on Manhattan (``bench_meso.py``)
``end_to_end``  one Manhattan hour end to end, both movers (``bench_end_to_end.py``)
``hour8x``      the hour of 8x demand: 4,000 x 6, meso, requests.scale = 8, 3,600 s
                (``bench_end_to_end.py --hour8x``): wall, CPU, dispatch p50/p95/max over all
                epochs, time-limit hits, fallbacks, peak RSS, per-stage CPU
``drt_online``  SUMO's drtOnline.py against our RTV, both in this invocation
                (``bench_drt_online.py``), with the ratio of their wall times
``zones``       the zones ILP on Manhattan (``zones_manhattan.py``)

``--threads 1,2`` runs every dispatch case once per worker-thread count, ``--cases 0,3``
only those cases of the scaling table.

``--quick`` runs shorter versions (fewer epochs, smaller cases, the meso comparison on
300 s of requests) and leaves out ``end_to_end``, ``hour8x``, ``drt_online`` and ``zones``
(each takes many minutes). ``--tiny`` runs every benchmark at the test suite's size (each
script's own tiny mode: the built-in scenario or a small grid, seconds each; its figures
measure nothing but show that the benchmark's code runs). Heavy runs on a shared machine:
use ``nice`` and read the load average in the JSON.

Usage::

    python -m benchmarks --quick
    python -m benchmarks --tiny                # every benchmark at the test suite's size
    python -m benchmarks --only dispatch,meso --out runs/bench.json
    python -m benchmarks                      # everything (about 1.5 h on 2 cores)
    python -m benchmarks --report runs/bench.json   # its figures as Markdown tables
    python -m benchmarks --only dispatch --compare runs/old.json   # run, then new / old
    python -m benchmarks --report runs/new.json --compare runs/old.json   # two results
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
import types
from datetime import datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"

#: (name, vehicles, capacity, requests per epoch, extra dispatcher params) of the scaling
#: table. 1x = 162 requests/min (1,300 = 8x, the issue's target); "scale" = the settings
#: that keep the ILP tractable at 8x (column budget, 0.2 % MIP gap, LP start), "exact" = defaults.
#: (The hour of 8x uses 8 columns, 1 % and 8 stops since issue 21's fourth session,
#: bench_end_to_end.HOUR8X_SET; this case keeps the earlier settings so --compare stays valid.)
SCALE = ["ilp_max_columns_per_vehicle=15", "mip_rel_gap=0.002", "ilp_lp_start=true"]
DISPATCH_CASES = [
    ("1000x3 real (130/min)", 1000, 3, 130, []),
    ("2000x4 1x exact ILP", 2000, 4, 162, []),
    ("2000x4 1x column budget", 2000, 4, 162, SCALE),
    ("4000x6 8x column budget", 4000, 6, 1300, SCALE),
]


def environment() -> dict:
    """Versions, cores, load and commit of this measurement."""
    def version(mod: str) -> str:
        try:
            from importlib.metadata import version as v

            return v(mod)
        except Exception:  # noqa: BLE001 - a missing package is reported as such
            return "not installed"

    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True,
                                  check=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return ""

    return {
        "python": platform.python_version(), "platform": platform.platform(),
        "numba": version("numba"), "highspy": version("highspy"),
        "eclipse-sumo": version("eclipse-sumo"), "libsumo": version("libsumo"),
        "numpy": version("numpy"), "cores": os.cpu_count(),
        "load_average": list(os.getloadavg()), "git_commit": git("rev-parse", "HEAD"),
        "git_dirty": bool(git("status", "--porcelain", "--untracked-files=no")),
        "nice": os.nice(0), "started": datetime.now().isoformat(timespec="seconds"),
    }


def _py(script: str, *args: str, env: dict | None = None, timeout: float | None = None
        ) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(BENCH / script), *args]
    print("$", " ".join(cmd[1:]), flush=True)
    return subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True,
                          env=env, timeout=timeout)


def _time_v(cmd: list[str], env: dict) -> tuple[float, float, str]:
    """Wall seconds, peak RSS (MiB) and stdout of ``cmd`` (RSS of the process tree's
    largest member, from ``resource`` of the children)."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return wall, max(after, before) / 1024, p.stdout


#: ``--tiny`` (the test suite's size) for benchmarks that run the built-in scenario
TINY_SETS = ["build.grid=5", "build.n_requests=20", "build.window_s=120",
             "scenario.horizon_s=120", "scenario.drain_s=300", "fleet.size=3"]


def bench_compile(tmp: Path, size: str) -> dict:
    _py("bench_compile.py", "--json", str(tmp / "compile.json"),
        *(["--tiny"] if size == "tiny" else []))
    return json.loads((tmp / "compile.json").read_text())


def bench_builtin(tmp: Path, size: str) -> dict:
    """The README's first command on a fresh clone's state: empty caches (``tiny``: a 5 x 5
    grid and the installed numba cache, no compile)."""
    sets = [a for kv in TINY_SETS for a in ("--set", kv)] if size == "tiny" else []
    out: dict[str, object] = {"command": " ".join(["python -m sumo_ridepool", *sets])}
    cache = tmp / "scenario-cache"
    numba: dict[str, str] = {} if size == "tiny" else {"NUMBA_CACHE_DIR": str(tmp / "numba-cache")}
    for label in ("fresh_caches", "warm_caches"):
        env = dict(os.environ, SUMO_RIDEPOOL_CACHE=str(cache), **numba)
        cmd = [sys.executable, "-m", "sumo_ridepool", "--quiet", "--out", str(tmp / label),
               *sets]
        print("$", " ".join(cmd[1:]), f"({label})", flush=True)
        wall, rss, _stdout = _time_v(cmd, env)
        s = json.loads((tmp / label / "summary.json").read_text())
        keys = ("requests", "served", "rejected", "rejection_rate", "mean_wait_s",
                "mean_detour_s", "dispatcher", "dispatch_s", "sumo_s", "setup_s",
                "trip_budget_hits", "trip_candidates_dropped", "ilp_time_limit_hits",
                "ilp_fallbacks", "ilp_node_limit_hits")
        out[label] = {"wall_s": wall, "run_wall_s": s.get("wall_s"),
                      "peak_rss_mib_upper_bound": rss, **{k: s.get(k) for k in keys}}
    return out


def bench_dispatch(tmp: Path, size: str, *, threads: tuple[int, ...] = (1,),
                   cases: tuple[int, ...] | None = None) -> dict:
    """The scaling table: every case of :data:`DISPATCH_CASES` (``cases``: their indices;
    default the first three with ``quick``, else all) once per worker-thread count
    (``tiny``: one 6 x 6 grid case, ``bench_dispatch.py --tiny``)."""
    rows = []
    tiny: list[tuple[str, int, int, int, list[str]]] = [("tiny (6 x 6 grid)", 6, 3, 4, [])]
    quick = size == "quick"
    chosen = cases if cases is not None else tuple(range(3 if quick else len(DISPATCH_CASES)))
    table = tiny if size == "tiny" else [DISPATCH_CASES[i] for i in chosen]
    runs = [(case, n) for case in table for n in threads]
    for (name, nv, cap, nreq, params), n_threads in runs:
        epochs, warmup = (8, 4) if quick else (16, 6)
        f = tmp / f"dispatch-{nv}x{cap}-{nreq}-{len(params)}-t{n_threads}.json"
        args = ["--tiny"] if size == "tiny" else [
            "--vehicles", str(nv), "--capacity", str(cap), "--requests", str(nreq),
            "--epochs", str(epochs), "--warmup", str(warmup)]
        for kv in params:
            args += ["--param", kv]
        if n_threads != 1:
            args += ["--param", f"worker_threads={n_threads}"]
        _py("bench_dispatch.py", *args, "--summary-json", str(f))
        row = json.loads(f.read_text())
        row["case"] = name if threads == (1,) else f"{name}, {n_threads} thread(s)"
        row["worker_threads"] = n_threads
        row["command"] = "python benchmarks/bench_dispatch.py " + " ".join(args)
        rows.append(row)
        print(f"  {name}: p50 {row['dispatch_p50_s']:.2f} s, p95 {row['dispatch_p95_s']:.2f} s, "
              f"ILP {row['ilp_vars_mean']:.0f} x {row['ilp_rows_mean']:.0f}, "
              f"{row['peak_rss_mib']:.0f} MiB, rejected {row['rejection_rate']:.3f}", flush=True)
    return {"cases": rows}


def bench_meso(tmp: Path, size: str) -> dict:
    opts = ["--tiny"] if size == "tiny" else ["--horizon", "300" if size == "quick" else "1800"]
    _py("bench_meso.py", *opts, "--out", str(tmp / "meso"), "--json", str(tmp / "meso.json"))
    out = json.loads((tmp / "meso.json").read_text())
    out["command"] = "python benchmarks/bench_meso.py " + " ".join(opts)
    return out


def bench_end_to_end(tmp: Path, size: str) -> dict:
    _py("bench_end_to_end.py", "--out", str(tmp / "e2e"), *(["--tiny"] if size == "tiny" else []))
    return _collect_json(tmp / "e2e")


def bench_hour8x(tmp: Path, size: str) -> dict:
    """The hour of 8x demand end to end (issue 21, goal 1): ``bench_end_to_end.py --hour8x``
    (its printed figures are in the JSON's ``stdout_tail``; ``tiny``: with ``--tiny``)."""
    opts = ["--hour8x", *(["--tiny"] if size == "tiny" else [])]
    p = _py("bench_end_to_end.py", *opts, "--out", str(tmp / "hour8x"))
    out = _collect_json(tmp / "hour8x")
    out["stdout_tail"] = p.stdout.strip().splitlines()[-8:]
    out["command"] = " ".join(["python benchmarks/bench_end_to_end.py", *opts])
    return out


#: ``bench_drt_online.py`` at the test suite's size (``tests/test_bench_drt_online.py``)
DRT_TINY = ["--grid", "4", "--vehicles", "2", "--requests", "6", "--horizon", "300",
            "--drain", "300"]


def bench_drt_online(tmp: Path, size: str) -> dict:
    opts = DRT_TINY if size == "tiny" else []
    _py("bench_drt_online.py", "--out", str(tmp / "drt"), *opts)
    out = _collect_json(tmp / "drt")
    out["command"] = " ".join(["python benchmarks/bench_drt_online.py", *opts])
    return out


def bench_zones(tmp: Path, size: str) -> dict:
    opts: list[str] = []
    if size == "tiny":  # the built-in 12 x 12 grid
        from sumo_ridepool.builtin import write_builtin
        from sumo_ridepool.compose import prepare
        from sumo_ridepool.config import load_scenario

        scn = load_scenario(write_builtin(tmp / "zones-scenario"))
        prepare(scn, progress=False)
        opts = ["--net", str(scn.net_file), "--time-limit", "20", "--no-cache"]
    t0 = time.perf_counter()
    p = _py("zones_manhattan.py", *opts)
    return {"wall_s": time.perf_counter() - t0, "stdout_tail": p.stdout.strip().splitlines()[-5:],
            "command": " ".join(["python benchmarks/zones_manhattan.py", *opts])}


def _collect_json(folder: Path) -> dict:
    out = {}
    for f in sorted(folder.glob("*.json")):
        try:
            out[f.name] = json.loads(f.read_text())
        except ValueError:
            out[f.name] = "unreadable"
    return out


BENCHMARKS = {"compile": bench_compile, "builtin": bench_builtin, "dispatch": bench_dispatch,
              "meso": bench_meso, "end_to_end": bench_end_to_end, "hour8x": bench_hour8x,
              "drt_online": bench_drt_online, "zones": bench_zones}
LONG = ("end_to_end", "hour8x", "drt_online", "zones")


def report(result: dict) -> str:
    """Markdown tables of a result JSON (scaling table, meso vs micro, built-in, compile)."""
    env = result["environment"]
    lines = [f"Commit {env['git_commit'][:7]}{' (dirty)' if env['git_dirty'] else ''}, "
             f"numba {env['numba']}, HiGHS {env['highspy']}, SUMO {env['eclipse-sumo']}, "
             f"{env['cores']} cores, load average {env['load_average'][0]:.1f} at the start and "
             f"{env.get('load_average_end', [float('nan')])[0]:.1f} at the end; "
             f"`{result['command']}`.", ""]
    g = gauges(result)
    if g:
        lines += ["Host gauge (`benchmarks/host_gauge.py`, CPU seconds, mean of before and after "
                  "each benchmark): " + ", ".join(f"{k} {v:.3f}" for k, v in g.items()) + ".",
                  ""]
    b = result["benchmarks"]
    if "dispatch" in b and "cases" in b["dispatch"]:
        lines += ["| case | fleet × cap | requests/min | dispatch wall p50 / p95 (s) | CPU p50 / "
                  "p95 (s) | ILP vars × rows (mean) | trips (mean) | peak RSS (MiB) | "
                  "rejected / new | time-limit hits | ILP CPU share | first epoch CPU (s) |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in b["dispatch"]["cases"]:
            lines.append(
                f"| {r['case']} | {r['vehicles']} × {r['capacity']} | {r['requests_per_epoch']} "
                f"| {r['dispatch_p50_s']:.2f} / {r['dispatch_p95_s']:.2f} "
                f"| {r.get('dispatch_cpu_p50_s', float('nan')):.2f} / "
                f"{r.get('dispatch_cpu_p95_s', float('nan')):.2f} "
                f"| {r['ilp_vars_mean']:.0f} × {r['ilp_rows_mean']:.0f} | {r['trips_mean']:.0f} "
                f"| {r['peak_rss_mib']:.0f} | {r['rejection_rate']:.3f} "
                f"| {r['ilp_time_limit_hits']} | {r.get('ilp_cpu_share', float('nan')):.2f} "
                f"| {r.get('first_epoch_cpu_s', float('nan')):.2f} |")
        cmds = [re.sub(r" --summary-json \S+", "", r["command"]) for r in b["dispatch"]["cases"]]
        for r in b["dispatch"]["cases"]:  # the parameters of each case, from the bench itself
            if r["params"] and not all(p in r["command"] for p in r["params"]):
                cmds[b["dispatch"]["cases"].index(r)] += " " + " ".join(
                    f"--param {p}" for p in r["params"] if p not in r["command"])
        lines += ["", "Commands: " + "; ".join(f"`{c}`" for c in cmds), ""]
    if "meso" in b and "micro" in b["meso"]:
        m = b["meso"]
        keys = ("process_wall_s", "sumo_s", "dispatch_s", "served", "rejection_rate",
                "mean_wait_s", "mean_detour_s", "mean_delay_s", "p95_wait_s",
                "wait_violations", "delay_violations", "vht_h", "distance_km", "teleports")
        lines += ["| Manhattan, RTV | micro | meso |", "|---|---|---|"]
        for k in keys:
            a, c = m["micro"][k], m["meso"][k]
            fmt = (lambda x: f"{x:.3f}") if k == "rejection_rate" else (
                lambda x: f"{x:.1f}" if isinstance(x, float) else str(x))
            lines.append(f"| {k} | {fmt(a)} | {fmt(c)} |")
        p = m["paired"]
        lines += ["", f"Speed-up: SUMO seconds {m['speedup_sumo_s']:.2f}×, process wall "
                  f"{m['speedup_wall']:.2f}×. Requests served by both ({p['served_by_both']}): "
                  f"meso − micro wait {p['wait_diff_mean_s']:+.1f} s (mean |Δ| "
                  f"{p['wait_diff_abs_mean_s']:.1f} s), delay {p['delay_diff_mean_s']:+.1f} s "
                  f"(mean |Δ| {p['delay_diff_abs_mean_s']:.1f} s). `{m['command']}`", ""]
    if "builtin" in b and "fresh_caches" in b["builtin"]:
        f, w = b["builtin"]["fresh_caches"], b["builtin"]["warm_caches"]
        lines += [f"`python -m sumo_ridepool`: {f['wall_s']:.1f} s wall with empty caches, "
                  f"{w['wall_s']:.1f} s cached; {f['served']} served, {f['rejected']} rejected of "
                  f"{f['requests']}; trip budget cut {f['trip_budget_hits']} vehicle-levels "
                  f"({f['trip_candidates_dropped']} candidates); ILP time-limit hits "
                  f"{f['ilp_time_limit_hits']}, fallbacks {f['ilp_fallbacks']}.", ""]
    if "compile" in b and isinstance(b["compile"].get("compile_s"), (int, float)):
        c = b["compile"]
        lines += [f"numba first-run compile: {c['compile_s']:.1f} s (first dispatch "
                  f"{c['cold_cache']['first_dispatch_s']:.1f} s with an empty cache, "
                  f"{c['warm_cache']['first_dispatch_s']:.2f} s from the cache).", ""]
    return "\n".join(lines)


#: timing figures of each benchmark: (label, path into its JSON, kind); ``*`` = every element
#: of a list (named by its ``case``/``mover``), kind ``cpu`` (load-independent) or ``wall``
FIGURES: dict[str, tuple[tuple[str, tuple[str, ...], str], ...]] = {
    "compile": (("compile", ("compile_s",), "wall"),),
    "builtin": (("fresh caches", ("fresh_caches", "wall_s"), "wall"),
                ("cached", ("warm_caches", "wall_s"), "wall"),
                ("cached dispatch", ("warm_caches", "dispatch_s"), "wall")),
    "dispatch": (("CPU p50", ("cases", "*", "dispatch_cpu_p50_s"), "cpu"),
                 ("CPU p95", ("cases", "*", "dispatch_cpu_p95_s"), "cpu"),
                 ("wall p95", ("cases", "*", "dispatch_p95_s"), "wall")),
    "meso": (("micro SUMO", ("micro", "sumo_s"), "wall"),
             ("micro dispatch", ("micro", "dispatch_s"), "wall"),
             ("meso SUMO", ("meso", "sumo_s"), "wall"),
             ("meso dispatch", ("meso", "dispatch_s"), "wall")),
    "end_to_end": (("CPU", ("bench_end_to_end.json", "runs", "*", "cpu_s"), "cpu"),
                   ("wall", ("bench_end_to_end.json", "runs", "*", "wall_s"), "wall")),
    "hour8x": (("dispatch CPU p95", ("bench_end_to_end.json", "runs", "*",
                                     "dispatch_cpu_p95_s"), "cpu"),
               ("dispatch CPU total", ("bench_end_to_end.json", "runs", "*",
                                       "dispatch_cpu_total_s"), "cpu"),
               ("process CPU", ("bench_end_to_end.json", "runs", "*", "cpu_s"), "cpu"),
               ("wall", ("bench_end_to_end.json", "runs", "*", "wall_s"), "wall")),
}


def _walk(node: object, path: tuple[str, ...], name: str) -> list[tuple[str, float]]:
    """The numbers at ``path`` below ``node`` (``*`` expands a list)."""
    if not path:
        ok = isinstance(node, (int, float)) and not isinstance(node, bool)
        return [(name, float(node))] if ok else []  # type: ignore[arg-type]
    head, rest = path[0], path[1:]
    if head == "*":
        if not isinstance(node, list):
            return []
        out = []
        for k, item in enumerate(node):
            label = str(item.get("case") or item.get("mover") or k) if isinstance(item, dict) \
                else str(k)
            out += _walk(item, rest, f"{name} [{label}]")
        return out
    if not isinstance(node, dict) or head not in node:
        return []
    return _walk(node[head], rest, name)


def figures(result: dict) -> dict[str, tuple[float, str]]:
    """``"benchmark: figure" -> (seconds, kind)`` of a result JSON (see :data:`FIGURES`)."""
    out: dict[str, tuple[float, str]] = {}
    for bench, fig in result.get("benchmarks", {}).items():
        if not isinstance(fig, dict):
            continue
        for label, path, kind in FIGURES.get(bench, ()):
            for name, val in _walk(fig, path, f"{bench}: {label}"):
                out[name] = (val, kind)
    return out


def compare(old: dict, new: dict, *, slower: float = 1.2) -> str:
    """Markdown table of every figure in both results: old, new and new / old seconds
    (``cpu`` figures first: they do not depend on the machine's load); ratios above
    ``slower`` are marked, and results of different sizes (``--quick``, ``--tiny``, full)
    get a warning first."""
    a, b = figures(old), figures(new)
    both = sorted(set(a) & set(b), key=lambda k: (a[k][1] != "cpu", k))
    ga, gb = gauges(old), gauges(new)

    def size(r: dict) -> str:
        return "tiny" if r.get("tiny") else "quick" if r.get("quick") else "full"

    def load(r: dict) -> str:
        la = r.get("environment", {}).get("load_average", [float("nan")])
        return f"{la[0]:.1f}" if la else "?"

    lines = [f"Old: commit {old.get('environment', {}).get('git_commit', '?')[:7]}, load "
             f"{load(old)}, {size(old)}; new: commit "
             f"{new.get('environment', {}).get('git_commit', '?')[:7]}, load {load(new)}, "
             f"{size(new)}.", ""]
    if size(old) != size(new):
        lines += [f"**Warning: a {size(old)} run against a {size(new)} run**: the cases of the "
                  "two sizes run different epochs and horizons, so a ratio compares different "
                  "work, not a slow-down.", ""]
    lines += _gauge_note(ga, gb)
    lines += ["| figure | kind | old (s) | new (s) | new / old | gauge new / old | "
              "new / old per gauge |", "|---|---|---|---|---|---|---|"]
    for k in both:
        (va, kind), (vb, _) = a[k], b[k]
        ratio = vb / va if va > 0 else float("nan")
        mark = " **slower**" if ratio > slower else ""
        bench = k.split(":", 1)[0]
        g_old, g_new = ga.get(bench), gb.get(bench)
        if kind == "cpu" and g_old and g_new:
            gr = g_new / g_old
            extra = f"{gr:.2f} | {ratio / gr:.2f}"
        else:
            extra = "- | -"
        lines.append(f"| {k} | {kind} | {va:.3f} | {vb:.3f} | {ratio:.2f}{mark} | {extra} |")
    only = sorted(set(a) ^ set(b))
    if only:
        lines += ["", "In one result only: " + ", ".join(only)]
    return "\n".join(lines)


def _host_gauge() -> types.ModuleType:
    """``benchmarks/host_gauge.py`` (imported as the scripts import each other)."""
    if str(BENCH) not in sys.path:
        sys.path.insert(0, str(BENCH))
    import host_gauge

    return host_gauge


def gauges(result: dict) -> dict[str, float]:
    """``benchmark -> mean host-gauge CPU seconds`` (before and after it) of a result JSON;
    a benchmark without its own gauge takes the result's ``host_gauge`` if any; empty for
    results made before the gauge (``benchmarks/host_gauge.py``)."""
    gauge_mean = _host_gauge().gauge_mean
    top = gauge_mean(result.get("host_gauge"))
    out: dict[str, float] = {}
    for bench, fig in result.get("benchmarks", {}).items():
        g = gauge_mean(fig.get("host_gauge")) if isinstance(fig, dict) else None
        if g is None:
            g = top
        if g is not None:
            out[bench] = g
    return out


def _gauge_note(ga: dict[str, float], gb: dict[str, float]) -> list[str]:
    """The line that explains the gauge columns of :func:`compare`."""
    if ga and gb:
        return ["Gauge: the host's speed when each benchmark ran (`benchmarks/host_gauge.py`, "
                "CPU seconds of a fixed workload, mean of before and after); *gauge new / old* "
                "above 1 means a slower host, and *new / old per gauge* is the CPU ratio divided "
                "by it: the code's change if the host's drift hit the figure as it hit the "
                "gauge (its own noise: benchmarks/README.md).", ""]
    which = "neither result has a" if not ga and not gb else (
        "the old result has no" if not ga else "the new result has no")
    return [f"Gauge: {which} host gauge (made before it), so the ratios are not "
            "corrected for the host's speed.", ""]


def _read_result(path: Path) -> dict:
    """A result JSON.

    Raises
    ------
    ValueError
        If the file is unreadable or not a result of this runner.
    """
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        msg = f"{path}: not a readable result JSON ({exc})"
        raise ValueError(msg) from exc
    if not isinstance(data, dict) or not isinstance(data.get("benchmarks"), dict):
        msg = f"{path}: not a result of python -m benchmarks (no 'benchmarks' table)"
        raise ValueError(msg)
    return data


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    ap.add_argument("--report", type=Path, default=None,
                    help="print the Markdown tables of this result JSON and exit")
    size = ap.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="short versions, long ones left out")
    size.add_argument("--tiny", action="store_true",
                      help="every benchmark at the test suite's size (seconds each)")
    ap.add_argument("--only", default="", help=f"comma list of: {', '.join(BENCHMARKS)}")
    ap.add_argument("--out", type=Path, default=None, help="the JSON of every figure")
    ap.add_argument("--threads", default="1", metavar="N,M",
                    help="dispatch: run each case with these worker_threads (e.g. 1,2)")
    ap.add_argument("--cases", default="", metavar="I,J",
                    help="dispatch: indices of the cases to run (0-3; default: 0-2 with "
                         "--quick, else all)")
    ap.add_argument("--compare", type=Path, default=None, metavar="OLD.json",
                    help="print each figure's seconds against this earlier result (new / old); "
                         "with --report the result compared is that file, else this run's")
    args = ap.parse_args(argv)
    try:
        if args.report is not None:
            res = _read_result(args.report)
            print(compare(_read_result(args.compare), res) if args.compare else report(res))
            return 0
        old_result = _read_result(args.compare) if args.compare is not None else None
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    names = [n.strip() for n in args.only.split(",") if n.strip()] or [
        n for n in BENCHMARKS if not (args.quick and n in LONG)]
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        print(f"unknown benchmark(s) {', '.join(unknown)}; known: {', '.join(BENCHMARKS)}",
              file=sys.stderr)
        return 2
    try:
        threads = tuple(int(x) for x in args.threads.split(",") if x.strip()) or (1,)
        cases = tuple(int(x) for x in args.cases.split(",") if x.strip()) or None
        if cases is not None and not all(0 <= i < len(DISPATCH_CASES) for i in cases):
            raise ValueError(args.cases)
    except ValueError:
        print(f"--threads/--cases take comma lists of integers (cases 0-"
              f"{len(DISPATCH_CASES) - 1})", file=sys.stderr)
        return 2
    out_file = args.out or ROOT / "runs" / f"benchmarks-{datetime.now():%Y%m%d-%H%M%S}.json"
    out_file.parent.mkdir(parents=True, exist_ok=True)
    result = {"environment": environment(), "quick": args.quick, "tiny": args.tiny,
              "command": "python -m benchmarks " + " ".join(argv if argv is not None
                                                            else sys.argv[1:]),
              "benchmarks": {}}
    with tempfile.TemporaryDirectory(prefix="sumo-ridepool-bench-") as tmp_s:
        tmp = Path(tmp_s)
        gauge_dict = _host_gauge().gauge_dict
        repeats = 1 if args.tiny else 3
        for name in names:
            gauge = {"before": gauge_dict(repeats=repeats)}
            t0 = time.perf_counter()
            try:
                kw = {"threads": threads, "cases": cases} if name == "dispatch" else {}
                fig = BENCHMARKS[name](tmp, "tiny" if args.tiny else
                                       "quick" if args.quick else "full", **kw)
                status = "ok"
            except subprocess.CalledProcessError as exc:
                fig = {"error": f"exit {exc.returncode}", "stderr_tail": (exc.stderr or "")[-2000:]}
                status = "failed"
            except (OSError, ValueError) as exc:  # its output unreadable, its set-up failed
                fig = {"error": f"{type(exc).__name__}: {exc}"}
                status = "failed"
            fig["bench_wall_s"] = time.perf_counter() - t0
            gauge["after"] = gauge_dict(repeats=repeats)
            fig["host_gauge"] = gauge
            fig["status"] = status
            result["benchmarks"][name] = fig
            result["environment"]["load_average_end"] = list(os.getloadavg())
            out_file.write_text(json.dumps(result, indent=1, default=str))  # after each one
            print(f"[{name}] {status} in {fig['bench_wall_s']:.0f} s -> {out_file}; host gauge "
                  f"{gauge['before']['cpu_s']:.2f} s before / {gauge['after']['cpu_s']:.2f} s "
                  "after (CPU)", flush=True)
    if old_result is not None:
        print(compare(old_result, result))
    return 0 if all(b["status"] == "ok" for b in result["benchmarks"].values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
