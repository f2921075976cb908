"""KML / GeoJSON service areas."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sumo_ridepool.cities.polygon import contains, read_polygons

KML = """<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2"><Document><Placemark><Polygon>
<outerBoundaryIs><LinearRing><coordinates>
 0,0,0 10,0,0 10,10,0 0,10,0 0,0,0
</coordinates></LinearRing></outerBoundaryIs>
<innerBoundaryIs><LinearRing><coordinates>4,4 6,4 6,6 4,6 4,4</coordinates>
</LinearRing></innerBoundaryIs>
</Polygon></Placemark></Document></kml>
"""


def test_kml_with_hole(tmp_path):
    f = tmp_path / "a.kml"
    f.write_text(KML)
    polys = read_polygons(f)
    assert len(polys) == 1 and len(polys[0].interiors) == 1
    got = contains(polys, np.array([1, 5, 11, np.nan]), np.array([1, 5, 5, 1]))
    assert got.tolist() == [True, False, False, False]


def test_geojson(tmp_path):
    f = tmp_path / "a.geojson"
    f.write_text(
        json.dumps(
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "type": "Feature",
                        "geometry": {
                            "type": "MultiPolygon",
                            "coordinates": [
                                [[[0, 0], [1, 0], [1, 1], [0, 0]]],
                                [[[5, 5], [6, 5], [6, 6], [5, 5]]],
                            ],
                        },
                    }
                ],
            }
        )
    )
    polys = read_polygons(f)
    assert len(polys) == 2
    assert contains(polys, np.array([0.8, 5.8, 3]), np.array([0.2, 5.2, 3])).tolist() == [
        True,
        True,
        False,
    ]


def test_bad_files(tmp_path):
    f = tmp_path / "b.kml"
    f.write_text("<kml><Document/></kml>")
    with pytest.raises(ValueError, match="no <Polygon>"):
        read_polygons(f)
    g = tmp_path / "c.kml"
    g.write_text(
        "<kml><Polygon><outerBoundaryIs><coordinates>1,2 x,y 3,4</coordinates>"
        "</outerBoundaryIs></Polygon></kml>"
    )
    with pytest.raises(ValueError, match="x,y"):
        read_polygons(g)
    with pytest.raises(ValueError, match="unsupported"):
        read_polygons(tmp_path / "x.shp")


def test_manhattan_polygon(data):
    polys = read_polygons(data / "manhattan-network-wallar" / "nyc_poly.kml")
    # Times Square inside, JFK airport and Brooklyn Heights outside
    got = contains(
        polys, np.array([-73.9855, -73.7781, -73.9936]), np.array([40.7580, 40.6413, 40.6960])
    )
    assert got.tolist() == [True, False, False]


def test_invalid_polygons_are_refused(tmp_path):
    bow = tmp_path / "bow.kml"  # a self-intersecting "bow tie" ring
    bow.write_text(KML.replace(" 0,0,0 10,0,0 10,10,0 0,10,0 0,0,0", "0,0 10,10 10,0 0,10 0,0"))
    with pytest.raises(ValueError, match=r"invalid polygon.*Self-intersection"):
        read_polygons(bow)
    bad = tmp_path / "bad.kml"
    bad.write_text(KML.replace("4,4 6,4", "4;4 6,4"))
    with pytest.raises(ValueError, match="bad KML coordinate '4;4'"):
        read_polygons(bad)
    broken = tmp_path / "broken.geojson"
    broken.write_text("{not json")
    with pytest.raises(ValueError, match="not a GeoJSON"):
        read_polygons(broken)
