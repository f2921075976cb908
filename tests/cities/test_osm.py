"""OSM -> SUMO net on a tiny OSM XML file written by the test."""

from __future__ import annotations

import subprocess
import sys

import pytest

from sumo_ridepool.cities.osm import build_osm_net
from sumo_ridepool.cities.scc import sumo_edge_scc

from .conftest import REPO

# 3 x 3 street grid (~420 m x 670 m) in midtown Manhattan, a signal at the centre, a footway
# (not for cars) and a one-way dead end (no way back: outside the strongly connected part).
NODES = {
    1: (40.7500, -73.9900),
    2: (40.7500, -73.9850),
    3: (40.7500, -73.9800),
    4: (40.7530, -73.9900),
    5: (40.7530, -73.9850),
    6: (40.7530, -73.9800),
    7: (40.7560, -73.9900),
    8: (40.7560, -73.9850),
    9: (40.7560, -73.9800),
    10: (40.7545, -73.9825),
    11: (40.7580, -73.9800),
}
WAYS = [
    (100, [1, 2, 3], {"highway": "primary", "name": "South St"}),
    (101, [4, 5, 6], {"highway": "residential", "name": "Mid St"}),
    (102, [7, 8, 9], {"highway": "secondary"}),
    (103, [1, 4, 7], {"highway": "tertiary"}),
    (104, [2, 5, 8], {"highway": "residential", "oneway": "yes"}),
    (105, [3, 6, 9], {"highway": "residential"}),
    (106, [6, 10, 8], {"highway": "footway"}),
    (107, [9, 11], {"highway": "residential", "oneway": "yes"}),
]


def write_osm(path):
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<osm version="0.6" generator="test">',
        '  <bounds minlat="40.7490" minlon="-73.9910" maxlat="40.7590" maxlon="-73.9790"/>',
    ]
    for nid, (lat, lon) in NODES.items():
        tag = '<tag k="highway" v="traffic_signals"/>' if nid == 5 else ""
        lines.append(f'  <node id="{nid}" lat="{lat}" lon="{lon}" version="1">{tag}</node>')
    for wid, refs, tags in WAYS:
        body = "".join(f'<nd ref="{r}"/>' for r in refs)
        body += "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags.items())
        lines.append(f'  <way id="{wid}" version="1">{body}</way>')
    lines.append("</osm>")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_builds_passenger_net(tmp_path):
    import sumolib

    osm = write_osm(tmp_path / "tiny.osm")
    net_file = build_osm_net(osm, tmp_path / "out" / "tiny.net.xml", progress=False)
    net = sumolib.net.readNet(str(net_file))
    ids = {e.getID() for e in net.getEdges()}
    assert not any(i.split("#")[0].lstrip("-") == "106" for i in ids)  # footway dropped
    assert not any(i.split("#")[0].lstrip("-") == "107" for i in ids)  # dead end dropped (SCC)
    assert any(i.startswith("104") for i in ids) and not any(i.startswith("-104") for i in ids)
    assert len(net.getNodes()) == 9
    assert all(e.allows("passenger") for e in net.getEdges())
    inside, outside = sumo_edge_scc(net_file)
    assert not outside and inside == ids
    assert net.hasGeoProj() or net.getLocationOffset() is not None
    assert [t.getID() for t in net.getTrafficLights()] == ["5"]
    assert (tmp_path / "out" / "tiny.netconvert.log").is_file()


def test_options_and_errors(tmp_path):
    import sumolib

    osm = write_osm(tmp_path / "tiny.osm")
    net_file = build_osm_net(
        osm,
        tmp_path / "all.net.xml",
        tls=False,
        keep_scc=False,
        internal_links=True,
        progress=False,
    )
    net = sumolib.net.readNet(str(net_file), withInternal=True)
    assert not net.getTrafficLights()
    assert any(e.getID().startswith("107") for e in net.getEdges())  # kept without the SCC pass
    assert any(e.getFunction() == "internal" for e in net.getEdges(withInternal=True))
    with pytest.raises(FileNotFoundError):
        build_osm_net(tmp_path / "missing.osm", tmp_path / "x.net.xml")
    bad = tmp_path / "bad.osm"
    bad.write_text("<osm><node id='1' lat='x'/></osm>")
    with pytest.raises(RuntimeError, match="netconvert"):
        build_osm_net(bad, tmp_path / "bad.net.xml", progress=False)


def test_cli(tmp_path):
    osm = write_osm(tmp_path / "tiny.osm")
    out = tmp_path / "cli.net.xml"
    proc = subprocess.run(
        [sys.executable, str(REPO / "tools" / "osm_net.py"), str(osm), str(out)],
        capture_output=True,
        check=False,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert out.is_file()
    proc = subprocess.run(
        [sys.executable, str(REPO / "tools" / "osm_net.py"), str(tmp_path / "nope.osm"), str(out)],
        capture_output=True,
        check=False,
        text=True,
    )
    assert proc.returncode == 1 and "not found" in proc.stderr
