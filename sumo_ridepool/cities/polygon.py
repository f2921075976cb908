"""Service-area polygons: KML (parsed here) or GeoJSON, point-in-polygon with matplotlib.

A polygon is an outer ring plus optional holes, all as ``(k, 2)`` arrays of ``(lon, lat)``.
A point is inside a multi-polygon if it is inside some outer ring and in none of that
polygon's holes.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib.path import Path as MplPath


@dataclass(frozen=True)
class Polygon:
    """One polygon: ``outer`` ring and ``holes`` (lon, lat degrees)."""

    outer: np.ndarray
    holes: tuple[np.ndarray, ...] = field(default_factory=tuple)


def _parse_coords(text: str, where: str) -> np.ndarray:
    pts = []
    for tok in text.split():
        parts = tok.split(",")
        if len(parts) < 2:
            msg = f"{where}: bad KML coordinate {tok!r} (expected lon,lat[,alt])"
            raise ValueError(msg)
        try:
            pts.append((float(parts[0]), float(parts[1])))
        except ValueError:
            msg = f"{where}: bad KML coordinate {tok!r} (not numbers)"
            raise ValueError(msg) from None
    if len(pts) < 3:
        msg = f"{where}: a polygon ring needs at least 3 points, found {len(pts)}"
        raise ValueError(msg)
    return np.array(pts, dtype=float)


def read_kml(path: str | Path) -> list[Polygon]:
    """Read every ``<Polygon>`` of a KML file (``outerBoundaryIs`` / ``innerBoundaryIs``).

    Raises
    ------
    FileNotFoundError
        If the file is missing.
    ValueError
        If it is not XML or has no polygon.
    """
    path = Path(path)
    if not path.is_file():
        msg = f"polygon file not found: {path}"
        raise FileNotFoundError(msg)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        msg = f"{path}: not a KML/XML file ({exc})"
        raise ValueError(msg) from exc

    def local(tag: str) -> str:
        return tag.rsplit("}", 1)[-1]

    polys = []
    for k, poly in enumerate(el for el in root.iter() if local(el.tag) == "Polygon"):
        outer, holes = None, []
        for child in poly:
            name = local(child.tag)
            if name not in ("outerBoundaryIs", "innerBoundaryIs"):
                continue
            coords = [el for el in child.iter() if local(el.tag) == "coordinates"]
            if not coords or not (coords[0].text or "").strip():
                msg = f"{path}: polygon {k} {name} has no <coordinates>"
                raise ValueError(msg)
            ring = _parse_coords(coords[0].text, f"{path} polygon {k} {name}")
            if name == "outerBoundaryIs":
                outer = ring
            else:
                holes.append(ring)
        if outer is None:
            msg = f"{path}: polygon {k} has no outerBoundaryIs"
            raise ValueError(msg)
        polys.append(Polygon(outer, tuple(holes)))
    if not polys:
        msg = f"{path}: no <Polygon> found"
        raise ValueError(msg)
    return polys


def read_geojson(path: str | Path) -> list[Polygon]:
    """Read the Polygon/MultiPolygon geometries of a GeoJSON file."""
    path = Path(path)
    if not path.is_file():
        msg = f"polygon file not found: {path}"
        raise FileNotFoundError(msg)
    with open(path, encoding="utf-8") as fh:
        data = json.load(fh)
    geoms = []
    if data.get("type") == "FeatureCollection":
        geoms = [f.get("geometry") or {} for f in data.get("features", [])]
    elif data.get("type") == "Feature":
        geoms = [data.get("geometry") or {}]
    else:
        geoms = [data]
    polys = []
    for g in geoms:
        rings_list = []
        if g.get("type") == "Polygon":
            rings_list = [g["coordinates"]]
        elif g.get("type") == "MultiPolygon":
            rings_list = g["coordinates"]
        for rings in rings_list:
            arrs = [np.asarray(r, dtype=float)[:, :2] for r in rings]
            polys.append(Polygon(arrs[0], tuple(arrs[1:])))
    if not polys:
        msg = f"{path}: no Polygon/MultiPolygon geometry found"
        raise ValueError(msg)
    return polys


def read_polygons(path: str | Path) -> list[Polygon]:
    """Read a ``.kml`` or ``.geojson``/``.json`` service area."""
    suffix = Path(path).suffix.lower()
    if suffix == ".kml":
        return read_kml(path)
    if suffix in (".geojson", ".json"):
        return read_geojson(path)
    msg = f"{path}: unsupported polygon format {suffix!r} (use .kml or .geojson)"
    raise ValueError(msg)


def contains(polys: list[Polygon], lon: np.ndarray, lat: np.ndarray) -> np.ndarray:
    """Boolean mask: which points lie inside the multi-polygon (NaN points are outside)."""
    pts = np.column_stack([np.asarray(lon, dtype=float), np.asarray(lat, dtype=float)])
    finite = np.all(np.isfinite(pts), axis=1)
    inside = np.zeros(len(pts), dtype=bool)
    if not finite.any():
        return inside
    q = pts[finite]
    acc = np.zeros(len(q), dtype=bool)
    for poly in polys:
        m = MplPath(poly.outer).contains_points(q)
        for hole in poly.holes:
            m &= ~MplPath(hole).contains_points(q)
        acc |= m
    inside[finite] = acc
    return inside
