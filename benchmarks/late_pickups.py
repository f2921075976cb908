"""Why are pickups late? Planned vs realised time of every leg a SUMO run drives.

Runs one scenario (SUMO mover) and records, besides the run's own outputs:

- for every leg the adapter sends (``SumoMover._send``: from the vehicle's edge to its next
  stop): the time the dispatcher's matrix planned for it, whether the adapter had to ask
  SUMO's router around a turn the matrix does not know (``router fallback``), the planned
  time of the route actually sent (edge times summed along it), and the realised time (the
  stop's arrival in SUMO), or that it was superseded by a re-plan;
- for every request, the pickup time the last plan before the pickup promised.

It prints a breakdown of the late pickups (wait > Ω_w) of the run and writes ``legs.csv`` and
``late.csv`` into the run directory. A diagnostic, not part of the package; e.g.::

    python benchmarks/late_pickups.py scenarios/bologna-acosta.sumocfg --out runs/late-s1 \\
        --set build.seed=1 \\
        --set requests.file=../networks/generated/bologna-acosta-s1.requests.csv \\
        --set fleet.placement_file=../networks/generated/bologna-acosta-s1.fleet.csv \\
        --set network.update_every_epochs=1

At the test suite's size: the built-in scenario (``sumo_ridepool.builtin.write_builtin``) with
``--set build.grid=5 --set build.n_requests=20 --set scenario.horizon_s=120 ...``. A run that
fails or does not complete prints ``FAILED: ...`` and no figure (exit code 1).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from sumo_ridepool.compose import build_simulation
from sumo_ridepool.config import load_scenario
from sumo_ridepool.costs import first_leg
from sumo_ridepool.errors import USER_ERRORS
from sumo_ridepool.model import StopKind
from sumo_ridepool.parquet import read_frame


def planned_arrivals(net, veh, now: float) -> list[tuple[int, int, float]]:
    """``(request, kind, time)`` of every stop of ``veh``'s plan, on the current matrix."""
    out, t, prev = [], now, None
    for s in veh.stops:
        t = now + first_leg(net, veh, s.edge) if prev is None else t + net.loc_time(prev, s.edge)
        prev = s.edge
        out.append((s.request, int(s.kind), t))
    return out


def instrument(sim) -> tuple[list[dict], dict[int, float], dict[int, float]]:
    """Wrap the run's dispatcher and mover to record legs and promised pickups."""
    net, mover, disp = sim.net, sim.mover, sim.dispatcher
    legs: list[dict] = []
    open_leg: dict[int, dict] = {}
    promised: dict[int, float] = {}
    first_promise: dict[int, float] = {}
    state = {"snap": None}
    inner_dispatch, inner_send, inner_advance = disp.dispatch, mover._send, mover.advance
    inner_call = mover._call
    sent: dict[str, list[str]] = {}

    def call(domain, method, *args):
        if method == "setRoute":
            sent[args[0]] = list(args[1])
        return inner_call(domain, method, *args)

    def dispatch(snap):
        res = inner_dispatch(snap)
        state["snap"] = snap
        for veh in snap.vehicles:
            v = dataclasses.replace(veh, stops=tuple(res.routes.get(veh.id, veh.stops)))
            for req, kind, t in planned_arrivals(net, v, snap.time):
                if kind == StopKind.PICKUP:
                    promised[req] = t
                    first_promise.setdefault(req, t)
        return res

    def send(vehicle, cur, target, *, loop, last):
        before = mover.router_fallbacks
        snap = state["snap"]
        if snap is not None and snap.time == mover.time:  # first leg of a new plan
            veh = snap.vehicles[vehicle]
            planned = first_leg(net, veh, target) if not loop else (
                veh.offset_s + net.times[veh.next_node, net.edge_from[target]]
                + net.edge_time[target])
            offset = veh.offset_s
        else:  # next leg, sent on arrival at the previous stop
            planned = net.loc_time(cur, target) if cur != target else 0.0
            offset = 0.0
        first = snap is not None and snap.time == mover.time
        old = open_leg.pop(vehicle, None)
        if old is not None:
            if not first and old["to"] == net.edge_ids[cur]:  # sent on arrival at old's stop
                old["status"] = "arrived"
                old["realised_s"] = mover.time - old["t_send"]
            else:
                old["status"] = "superseded"
        inner_send(vehicle, cur, target, loop=loop, last=last)
        idx = [net.edge_index(e) for e in sent[mover._ids[vehicle]][1:]]
        on_route = offset + float(sum(net.edge_time[i] for i in idx))
        leg = {"t_send": mover.time, "vehicle": vehicle, "from": net.edge_ids[cur],
               "to": net.edge_ids[target], "planned_s": float(planned),
               "route_planned_s": on_route, "n_edges": len(idx),
               "fallback": mover.router_fallbacks > before, "status": "open",
               "realised_s": np.nan}
        legs.append(leg)
        open_leg[vehicle] = leg

    def advance(until):
        events = inner_advance(until)
        for ev in events:
            leg = open_leg.get(ev.vehicle)
            if leg is not None and net.edge_ids[ev.edge] == leg["to"]:
                leg["realised_s"] = ev.time - leg["t_send"]
                leg["status"] = "arrived"
                del open_leg[ev.vehicle]
        return events

    disp.dispatch = dispatch
    mover._send = send
    mover._call = call
    mover.advance = advance
    return legs, promised, first_promise


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--out", required=True)
    ap.add_argument("--set", action="append", default=[], dest="sets")
    a = ap.parse_args(argv)
    try:
        scn = load_scenario(a.scenario, a.sets)
        sim = build_simulation(scn, Path(a.out), progress=False, overwrite=True)
        legs, promised, first_promise = instrument(sim)
        summary = sim.run()
    except USER_ERRORS as exc:
        print(f"FAILED: the run of {a.scenario}: {exc}: no figure", file=sys.stderr)
        return 1
    if summary.get("status") != "complete" or not legs:
        print(f"FAILED: the run of {a.scenario} ended {summary.get('status')!r} with "
              f"{len(legs)} legs sent: no figure", file=sys.stderr)
        return 1
    out = Path(a.out)
    lg = pd.DataFrame(legs)
    lg["error_s"] = lg["realised_s"] - lg["planned_s"]
    lg["turn_gap_s"] = lg["route_planned_s"] - lg["planned_s"]
    lg.to_csv(out / "legs.csv", index=False)
    req = read_frame(out / "requests.parquet")
    omega_w = float(scn.settings["constraints"]["omega_w_s"])
    served = req[np.isfinite(req["t_pickup"])].copy()
    served["promised"] = served["request"].map(promised)
    served["first_promised"] = served["request"].map(first_promise)
    served["late_s"] = served["wait_s"] - omega_w
    served["promise_late_s"] = served["promised"] - (served["time_s"] + omega_w)
    served["miss_s"] = served["t_pickup"] - served["promised"]
    late = served[served["late_s"] > 0].copy()
    # fallback legs the serving vehicle drove between the request's time and its pickup
    fb_legs = lg[lg["fallback"]]
    late["fallbacks_before"] = [
        int(((fb_legs.vehicle == r.vehicle) & (fb_legs.t_send >= r.time_s)
             & (fb_legs.t_send < r.t_pickup)).sum()) for r in late.itertuples()]
    late.to_csv(out / "late.csv", index=False)
    # the leg that ended at each late pickup
    arrived = lg[lg["status"] == "arrived"].copy()
    arrived["t_arr"] = arrived["t_send"] + arrived["realised_s"]
    key = arrived.set_index(["vehicle", "t_arr"])
    rows = []
    for r in late.itertuples():
        k = (int(r.vehicle), float(r.t_pickup))
        if k in key.index:
            leg = key.loc[[k]].iloc[0]
            rows.append((leg["fallback"], leg["planned_s"], leg["route_planned_s"],
                         leg["realised_s"]))
    fb = pd.DataFrame(rows, columns=["fallback", "planned", "route_planned", "realised"])
    print(f"summary: served {summary['served']}, wait_violations {summary.get('wait_violations')}, "
          f"router_fallbacks {summary.get('router_fallbacks')}, rejected {summary['rejected']}")
    print(f"legs: {len(lg)} sent, {(lg.status == 'arrived').sum()} arrived, "
          f"{(lg.status == 'superseded').sum()} superseded, {lg.fallback.sum()} fallbacks")
    a_ = lg[lg.status == "arrived"]
    for name, part in (("all arrived", a_), ("no fallback", a_[~a_.fallback]),
                       ("fallback", a_[a_.fallback])):
        if len(part):
            print(f"  {name:12s} n={len(part):4d} planned {part.planned_s.sum():8.0f} s, "
                  f"route-planned {part.route_planned_s.sum():8.0f} s, realised "
                  f"{part.realised_s.sum():8.0f} s; error mean {part.error_s.mean():6.1f} s "
                  f"(turn gap {part.turn_gap_s.mean():6.1f} s, rest "
                  f"{(part.realised_s - part.route_planned_s).mean():6.1f} s)")
    print(f"late pickups: {len(late)} of {len(served)} served; median lateness "
          f"{late.late_s.median():.0f} s")
    print(f"  promise already late at the last plan: {(late.promise_late_s > 1).sum()} "
          f"(median {late.promise_late_s[late.promise_late_s > 1].median():.0f} s)")
    first_late = late.first_promised - (late.time_s + omega_w)
    print(f"  first promise already late: {(first_late > 1).sum()}; first promise missed by "
          f"median {(late.t_pickup - late.first_promised).median():.0f} s")
    print(f"  serving vehicle drove >= 1 router-fallback leg between request and pickup: "
          f"{(late.fallbacks_before > 0).sum()} of {len(late)} "
          f"(on-time pickups: {(served.shape[0] - len(late))} served on time)")
    print(f"  miss of the last promise: median {late.miss_s.median():.0f} s, "
          f"mean {late.miss_s.mean():.0f} s")
    if len(fb):
        print(f"  last leg to the pickup found for {len(fb)}: {int(fb.fallback.sum())} were router "
              f"fallbacks; mean planned {fb.planned.mean():.0f} s, planned on its route "
              f"{fb.route_planned.mean():.0f} s, realised {fb.realised.mean():.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
