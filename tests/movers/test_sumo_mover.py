"""The SUMO adapter on the cases SPEC §8 lists: stops behind / inside braking distance,
re-plans on a junction, several stops on one edge, and the leg-by-leg stop order."""

from __future__ import annotations

import subprocess

import numpy as np
import sumolib

from sumo_ridepool.model import Stop, StopKind
from sumo_ridepool.movers import group_stops
from sumo_ridepool.movers.sumo_mover import SumoMover
from sumo_ridepool.network import load_network


def _net(tmp_path, internal: bool):
    net_file = tmp_path / ("i.net.xml" if internal else "n.net.xml")
    subprocess.run([sumolib.checkBinary("netgenerate"), "--grid", "--grid.number", "4",
                    "--grid.length", "150", "--no-internal-links", str(not internal).lower(),
                    "--no-turnarounds.geometry", "false", "--tls.guess", "false",
                    "-o", str(net_file)], check=True, capture_output=True)
    cfg = tmp_path / "c.sumocfg"
    cfg.write_text(
        f'<configuration><input><net-file value="{net_file.name}"/></input></configuration>'
    )
    return load_network(net_file, use_cache=False), cfg


def _run_until(mover, t_max, n_events):
    events = []
    while mover.time < t_max and len(events) < n_events:
        events += mover.advance(mover.time + 1)
    return events


def test_stop_behind_vehicle_loops_round(tmp_path):
    net, cfg = _net(tmp_path, internal=False)
    m = SumoMover(net, cfg, tmp_path, log_commands=False)
    e = net.edge_index("A0A1")
    m.start([e])
    target = net.edge_index("A1A2")
    m.set_plan(0, [(net.edge_index("A2A3"), 1)], None)  # drive through A1A2 at speed
    # when it is close to the end of A1A2, ask for a stop there: inside the braking distance
    while net.edge_ids[m.positions()[0][0]] != "A1A2" or m.positions()[1][0] > 2:
        m.advance(m.time + 1)
    _edge, _off, ok = m.positions()
    assert not ok[0]
    m.set_plan(0, [(target, 1)], None)
    ev = _run_until(m, m.time + 300, 1)
    m.close()
    assert m.errors == 0 and len(ev) == 1 and ev[0].edge == target
    assert ev[0].time - (m.time - 300) > 30  # it looped round the block


def test_several_stops_on_one_edge_and_order(tmp_path):
    net, cfg = _net(tmp_path, internal=False)
    m = SumoMover(net, cfg, tmp_path, log_commands=False)
    m.start([net.edge_index("A0A1")])
    P, D = StopKind.PICKUP, StopKind.DROPOFF
    # visit C2C3, then A1A2, then C2C3 again: the route passes C2C3 before A1A2 only if SUMO
    # were given both stops at once; leg by leg, the order is kept
    c, a = net.edge_index("C2C3"), net.edge_index("A1A2")
    stops = [Stop(0, P, c), Stop(1, P, c), Stop(0, D, a), Stop(1, D, c)]
    groups = group_stops(stops)
    assert groups == [(c, 2), (a, 1), (c, 1)]
    m.set_plan(0, groups, None)
    ev = _run_until(m, 1500, 3)
    m.close()
    assert [x.edge for x in ev] == [c, a, c]
    assert np.all(np.diff([x.time for x in ev]) > 0)


def test_replans_every_step_with_internal_links(tmp_path):
    """Re-planning at every step, so some happen on junctions, never loses the vehicle."""
    net, cfg = _net(tmp_path, internal=True)
    m = SumoMover(net, cfg, tmp_path, log_commands=False)
    m.start([net.edge_index("A0A1")])
    target = net.edge_index("D3D2")
    on_junction = 0
    for _ in range(40):
        m.set_plan(0, [(target, 1)], None)
        m.advance(m.time + 1)
        on_junction += m.tc.vehicle.getRoadID("rp0").startswith(":")
    assert on_junction > 0
    ev = _run_until(m, 800, 1)
    m.close()
    assert m.errors == 0 and len(ev) == 1 and ev[0].edge == target


def test_vehicle_that_leaves_the_net_is_put_back(tmp_path):
    """A vehicle that loses its stop (e.g. a teleport skips it) leaves at its route end:
    the adapter re-inserts it and sends it to the stop again, so no vehicle is ever lost."""
    net, cfg = _net(tmp_path, internal=False)
    m = SumoMover(net, cfg, tmp_path, log_commands=False)
    m.start([net.edge_index("A0A1")])
    target = net.edge_index("C1C2")
    m.set_plan(0, [(target, 1)], None)
    m.advance(5)
    m.tc.vehicle.replaceStop("rp0", 0, "")  # the stop vanishes behind the adapter's back
    ev = _run_until(m, 900, 1)
    assert m.reinserted == 1
    assert len(ev) == 1 and ev[0].edge == target
    assert "rp0" in m.tc.vehicle.getIDList()
    m.close()
    st = m.stats()  # what summary.json reads: the protocol's counters, not attribute probing
    assert (st.reinserted, st.errors) == (1, m.errors) and st.sumo_seconds > 0


def test_command_line_is_the_run_command_without_a_mover(tmp_path):
    net, cfg = _net(tmp_path, internal=False)
    m = SumoMover(net, cfg, tmp_path, seed=7, extra_args=["--threads", "1"], log_commands=False)
    static = SumoMover.command_line(cfg, tmp_path, seed=7, extra_args=["--threads", "1"])
    assert static == m.command()
    assert static[static.index("--seed") + 1] == "7" and static[-2:] == ["--threads", "1"]
    assert "--quit-on-end" in SumoMover.command_line(cfg, tmp_path, gui=True)
