"""What the SUMO mover did in finished runs, micro or meso, side by side (not a test).

For every run directory given (the SUMO mover; ``sumo.mesosim`` true or false) it prints:

- the KPIs of ``summary.json`` (served, rejected, open, wait and delay violations, mean
  wait, detour, delay, SUMO and dispatch seconds) and the dispatch CPU summed over
  ``epochs.parquet``; the process CPU and peak RSS from ``RUN.time-v.txt`` beside the run
  directory when the run was started under ``/usr/bin/time -v -o RUN.time-v.txt``;
- the legs' realised time against the time the dispatcher's matrix planned for them
  (sum realised / sum planned, and the mean difference), over all legs driven to their stop
  without a new plan, and over the legs sent at a stop (not at an epoch: the next leg of a
  plan, from the end of the stop's edge, so planned = the matrix time ``loc_time``):

  * micro: ``legs.csv`` of ``benchmarks/late_pickups.py`` (the legs ``arrived``);
  * meso: every leg is one SUMO trip (``movers/meso.py``), so the legs are read from the run's
    ``commands.jsonl`` (``route.add`` and ``vehicle.add`` with their times; planned = the
    route's edge times of the run's network and settings) and ``tripinfo.xml`` (the trip's
    arrival); a trip that got a ``vehicle.setRoute`` (a new plan) before it arrived is left out;

- SUMO's time loss (``tripinfo.xml`` ``timeLoss`` over the driving time, duration less
  stop time);
- with ``sumo.outputs = ["summary"]`` (``sumo_summary.xml``), per ``--bin`` seconds: the
  vehicles driving (SUMO's ``running`` less ``stopped``: a micro vehicle parked idle is
  running and stopped, a meso one idle is out of the network), halting (speed < 0.1 m/s,
  not stopped), ``meanSpeed`` and ``meanSpeedRelative`` of the vehicles driving, ``waiting``
  (insertions SUMO delays), beside the legs' ratio, the passengers on board and the dispatch
  CPU per epoch in that bin.

Usage::

    python benchmarks/late_pickups.py scenarios/manhattan.sumocfg --out runs/x/micro-1 \\
        --set 'sumo.outputs=["summary"]' ...
    python -m sumo_ridepool scenarios/manhattan.sumocfg --out runs/x/meso-1 \\
        --set sumo.mesosim=true --set 'sumo.outputs=["summary"]' ...
    python benchmarks/mover_compare.py runs/x/micro-1 runs/x/meso-1 [--bin 300] [--json F]

A directory without ``summary.json`` or legs fails the comparison: ``FAILED: ...`` and no
figure (exit code 1).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections import defaultdict
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

KPIS = ("served", "rejected", "open", "rejection_rate", "mean_wait_s", "wait_violations",
        "delay_violations", "mean_detour_s", "mean_delay_s", "vht_h", "distance_km",
        "teleports", "sumo_s", "dispatch_s", "wall_s")
_ATTR = re.compile(r'(\w+)="([^"]*)"')


class CompareError(ValueError):
    """A run directory the comparison cannot read."""


def _xml_rows(path: Path, tag: str) -> list[dict[str, str]]:
    """The attributes of every ``<tag .../>`` line of one of SUMO's outputs."""
    start = f"<{tag} "
    with path.open(encoding="utf-8") as fh:
        return [dict(_ATTR.findall(line)) for line in fh if line.lstrip().startswith(start)]


def time_v(path: Path) -> dict:
    """Process CPU (user + system), wall and peak RSS of a ``/usr/bin/time -v`` report."""
    text = path.read_text(encoding="utf-8")
    out: dict = {}
    for key, pat in (("user_s", r"User time \(seconds\): ([\d.]+)"),
                     ("system_s", r"System time \(seconds\): ([\d.]+)"),
                     ("rss_kib", r"Maximum resident set size \(kbytes\): (\d+)")):
        m = re.search(pat, text)
        out[key] = float(m.group(1)) if m else None
    m = re.search(r"Elapsed \(wall clock\) time.*: (\S+)", text)
    out["wall"] = m.group(1) if m else None
    if out["user_s"] is not None and out["system_s"] is not None:
        out["cpu_s"] = out["user_s"] + out["system_s"]
    out["rss_gib"] = out["rss_kib"] / 2**20 if out["rss_kib"] else None
    return out


def meso_legs(run: Path, edge_time: dict[str, float]) -> pd.DataFrame:
    """The meso mover's legs: one SUMO trip each (``commands.jsonl`` + ``tripinfo.xml``)."""
    routes: dict[str, list[str]] = {}
    adds: dict[str, list[tuple[float, float, list[str]]]] = defaultdict(list)
    reroutes: dict[str, list[float]] = defaultdict(list)
    with (run / "commands.jsonl").open(encoding="utf-8") as fh:
        for line in fh:
            t, domain, method, args = json.loads(line)
            if domain == "route" and method == "add":
                routes[args[0]] = args[1]
            elif domain == "vehicle" and method == "add":
                depart = t if args[3] == "now" else float(args[3])
                adds[args[0]].append((t, depart, routes[args[1]]))
            elif domain == "vehicle" and method == "setRoute":
                reroutes[args[0]].append(t)
    trips: dict[str, list[dict[str, str]]] = defaultdict(list)
    for row in _xml_rows(run / "tripinfo.xml", "tripinfo"):
        trips[row["id"]].append(row)  # a vehicle's trips in the order they ended
    rows = []
    for vid, sent in adds.items():
        for (t_cmd, depart, edges), info in zip(sent, trips.get(vid, []), strict=False):
            arrival = float(info["arrival"])
            if arrival < 0:  # unfinished at the end
                continue
            rows.append({"vehicle": vid, "t_send": depart,
                         "planned_s": sum(edge_time[e] for e in edges),
                         "realised_s": arrival - depart,
                         "depart_delay_s": float(info["departDelay"]),
                         "rerouted": any(t_cmd <= x < arrival for x in reroutes.get(vid, []))})
    return pd.DataFrame(rows, columns=["vehicle", "t_send", "planned_s", "realised_s",
                                       "depart_delay_s", "rerouted"])


def _edge_times(run: Path, settings: dict) -> dict[str, float]:
    """Edge id -> the matrix's edge time, from the run's own copy of the network."""
    from sumo_ridepool.network import load_network

    nets = sorted((run / "sumo_inputs").glob("*.net.xml*"))
    if not nets:
        msg = f"{run / 'sumo_inputs'}: no network file (not a SUMO mover's run directory?)"
        raise CompareError(msg)
    nw = settings.get("network", {})
    net = load_network(nets[0], vclass=nw.get("vclass", "passenger"),
                       time_factor=float(nw.get("time_factor", 1.0)),
                       edge_penalty_s=float(nw.get("edge_penalty_s", 0.0)),
                       turn_aware=bool(nw.get("turn_aware", False)))
    return dict(zip(net.edge_ids, (float(x) for x in net.edge_time), strict=True))


def driven_legs(run: Path, settings: dict) -> pd.DataFrame:
    """Legs driven to their stop without a new plan: ``t_send``, ``planned_s``,
    ``realised_s`` (micro: ``legs.csv``; meso: from SUMO's trips)."""
    if (run / "legs.csv").is_file():
        lg = pd.read_csv(run / "legs.csv")
        return lg[lg["status"] == "arrived"][["t_send", "planned_s", "realised_s"]]
    if not settings.get("sumo", {}).get("mesosim"):
        msg = (f"{run}: no legs.csv (a micro run's legs come from "
               "benchmarks/late_pickups.py)")
        raise CompareError(msg)
    lg = meso_legs(run, _edge_times(run, settings))
    return lg[~lg["rerouted"]][["t_send", "planned_s", "realised_s"]]


def _ratio(legs: pd.DataFrame) -> tuple[float | None, float | None]:
    if legs.empty or legs["planned_s"].sum() <= 0:
        return None, None
    return (float(legs["realised_s"].sum() / legs["planned_s"].sum()),
            float((legs["realised_s"] - legs["planned_s"]).mean()))


def per_bin(run: Path, legs: pd.DataFrame, ep: pd.DataFrame, bin_s: float) -> pd.DataFrame:
    """SUMO's summary output, the legs and the epochs per ``bin_s`` seconds."""
    out = pd.DataFrame()
    summ = run / "sumo_summary.xml"
    if summ.is_file():
        sx = pd.DataFrame(_xml_rows(summ, "step")).apply(pd.to_numeric, errors="coerce")
        stopped = sx["stopped"] if "stopped" in sx.columns else 0.0
        sx = sx.assign(driving=sx["running"] - stopped, bin=(sx["time"] // bin_s) * bin_s)
        sx = sx[sx["driving"] > 0]  # no speed to average with nothing driving
        out = sx.groupby("bin").agg(driving=("driving", "mean"), halting=("halting", "mean"),
                                    speed=("meanSpeed", "mean"),
                                    speed_rel=("meanSpeedRelative", "mean"),
                                    waiting=("waiting", "mean"))
    lb = legs.assign(bin=(legs["t_send"] // bin_s) * bin_s).groupby("bin")
    out = out.join(pd.DataFrame({"legs": lb.size(),
                                 "leg_ratio": lb["realised_s"].sum() / lb["planned_s"].sum()}),
                   how="outer")
    eb = ep.assign(bin=(ep["time_s"] // bin_s) * bin_s).groupby("bin")
    extra = {"onboard": eb["onboard"].mean()}
    if "d_t_dispatch_cpu_s" in ep.columns:
        extra["dispatch_cpu_s"] = eb["d_t_dispatch_cpu_s"].mean()
    return out.join(pd.DataFrame(extra), how="outer")


def compare_run(run: Path, *, bin_s: float = 300.0) -> tuple[dict, pd.DataFrame]:
    """The figures of one run directory and its table per bin."""
    if not (run / "summary.json").is_file():
        msg = f"{run}: no summary.json (not a finished run directory)"
        raise CompareError(msg)
    s = json.loads((run / "summary.json").read_text(encoding="utf-8"))
    settings = s.get("settings", {})
    res: dict = {"run": run.name, "model": "meso" if settings.get("sumo", {}).get("mesosim")
                 else "micro"}
    res.update({k: s.get(k) for k in KPIS})
    tv = run.with_name(run.name + ".time-v.txt")
    if tv.is_file():
        res.update({f"process_{k}": v for k, v in time_v(tv).items()
                    if k in ("cpu_s", "wall", "rss_gib")})
    from sumo_ridepool.parquet import read_frame

    ep = read_frame(run / "epochs.parquet")
    if "d_t_dispatch_cpu_s" in ep.columns:
        res["dispatch_cpu_s"] = float(ep["d_t_dispatch_cpu_s"].sum())
    legs = driven_legs(run, settings)
    if legs.empty:
        msg = f"{run}: no leg driven to its stop"
        raise CompareError(msg)
    delta = float(settings.get("constraints", {}).get("delta_s", 60))
    at_stop = legs[(legs["t_send"] % delta) != 0]
    res["legs"], res["leg_ratio"], res["leg_error_s"] = len(legs), *_ratio(legs)
    res["legs_at_stop"] = len(at_stop)
    res["leg_ratio_at_stop"], res["leg_error_at_stop_s"] = _ratio(at_stop)
    loss = drive = 0.0
    for row in _xml_rows(run / "tripinfo.xml", "tripinfo"):
        loss += float(row["timeLoss"])
        drive += float(row["duration"]) - float(row["stopTime"])
    res["time_loss_share"] = loss / drive if drive > 0 else None
    return res, per_bin(run, legs, ep, bin_s)


def _fmt(v: object) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", type=Path, help="run directories (SUMO mover)")
    ap.add_argument("--bin", type=float, default=300.0, help="seconds per row of the tables")
    ap.add_argument("--json", type=Path, default=None, help="write the figures here")
    a = ap.parse_args(argv)
    try:
        done = [compare_run(r, bin_s=a.bin) for r in a.runs]
    except (CompareError, OSError, KeyError, ValueError) as exc:
        print(f"FAILED: {exc}: no figure", file=sys.stderr)
        return 1
    keys = list(dict.fromkeys(k for res, _ in done for k in res))
    print(f"{'':24s}" + "".join(f"{res['run']:>16s}" for res, _ in done))
    for k in keys[1:]:
        print(f"{k:24s}" + "".join(f"{_fmt(res.get(k)):>16s}" for res, _ in done))
    with pd.option_context("display.width", 160):
        for res, tab in done:
            print(f"\n{res['run']} ({res['model']}), per {a.bin:g} s:")
            print(tab.round(3).to_string())
    if a.json is not None:
        a.json.write_text(json.dumps(
            [{**res, "per_bin": tab.reset_index().to_dict("records")} for res, tab in done],
            indent=2, default=str), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
