"""The ``zones`` command on a tiny SUMO grid built with netgenerate."""

from __future__ import annotations

import argparse
import csv
import subprocess

import numpy as np
import pytest

from sumo_ridepool.rates.cli import add_zones_arguments, run_zones


@pytest.fixture(scope="module")
def grid_net(tmp_path_factory):
    sumolib = pytest.importorskip("sumolib")
    binary = sumolib.checkBinary("netgenerate")
    path = tmp_path_factory.mktemp("net") / "grid.net.xml"
    subprocess.run(
        [binary, "--grid", "--grid.number", "4", "--grid.length", "100",
         "--no-internal-links", "-o", str(path)],
        check=True, capture_output=True,
    )
    return path


def parse(argv):
    p = argparse.ArgumentParser()
    add_zones_arguments(p)
    return p.parse_args(argv)


def test_run_zones_writes_table(grid_net, tmp_path, capsys):
    out = tmp_path / "zones.csv"
    rc = run_zones(parse([str(grid_net), "--t-max", "20", "--time-limit", "10", "--out", str(out)]))
    assert rc == 0
    text = capsys.readouterr().out
    assert "zones:" in text and "status=Optimal" in text
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 16 and set(rows[0]) == {"node_id", "zone", "center_node_id"}
    from sumo_ridepool.network import load_network

    net = load_network(grid_net)
    index = {nid: i for i, nid in enumerate(net.node_ids)}
    t = np.array([net.times[index[r["center_node_id"]], index[r["node_id"]]] for r in rows])
    assert np.all(t <= 20.0)
    n_zones = len({r["zone"] for r in rows})
    assert f"zones: {n_zones} " in text


def test_run_zones_default_out_and_missing(grid_net, capsys, tmp_path):
    rc = run_zones(parse([str(grid_net), "--t-max", "1000"]))
    assert rc == 0
    default = grid_net.with_name("grid.zones.csv")
    assert default.is_file()
    assert "zones: 1 " in capsys.readouterr().out
    assert run_zones(parse([str(tmp_path / "missing.net.xml")])) == 2
    assert "not found" in capsys.readouterr().err
    assert run_zones(parse([str(grid_net), "--t-max", "-5"])) == 2


def test_run_zones_prints_bound_cache_mark_and_errors(grid_net, tmp_path, capsys):
    args = [str(grid_net), "--t-max", "20", "--out", str(tmp_path / "z.csv")]
    assert run_zones(parse(args)) == 0
    first = capsys.readouterr().out
    n = int(first.split()[1])
    # an optimal solve: its bound is the number of zones, and it is no cached result
    assert f" bound={n} gap=0.00% " in first and "(cached)" not in first
    assert run_zones(parse(args)) == 0
    assert capsys.readouterr().out.splitlines()[0].endswith(" (cached)")
    assert run_zones(parse([str(grid_net), "--t-max", "-5"])) == 2
    err = capsys.readouterr().err
    assert err == "zones: t_max must be a finite number > 0, got -5.0\n"


def test_every_zones_option_has_a_help_text():
    p = argparse.ArgumentParser()
    add_zones_arguments(p)
    for action in p._actions:
        if not isinstance(action, argparse._HelpAction):
            assert action.help, action.dest
    args = parse(["n.net.xml"])
    assert args.net.name == "n.net.xml"  # a Path


def test_zones_help_names_t_m_the_real_defaults_and_its_options():
    """mutmut (issue 23): the help texts of ``--t-max`` and ``--node-limit`` state the
    parser's defaults and the settings' notation (``t_M (s)``, ``0: none``)."""
    p = argparse.ArgumentParser()
    add_zones_arguments(p)
    by = {a.dest: a for a in p._actions}
    t_max, nodes = by["t_max"], by["node_limit"]
    assert t_max.help.startswith("t_M (s): ") and t_max.help.endswith(f"({t_max.default:g})")
    assert nodes.help.startswith(f"branch-and-bound node limit of the ILP ({nodes.default}; "
                                 "0: none)")
    # --refresh names the option to use with it, and that option exists
    assert by["refresh"].help.endswith("(e.g. with a longer --time-limit)")
    assert "--time-limit" in by["time_limit"].option_strings
