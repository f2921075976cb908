"""Service-area polygons: KML or GeoJSON read into shapely geometries, point-in-polygon with
shapely's vectorised ``contains_xy``.

A service area is a list of :class:`shapely.Polygon` in ``(lon, lat)`` degrees (an outer ring
plus optional holes each). A point is inside the area if it is inside one of the polygons (not
in its holes, not on its boundary). GeoJSON geometries go through :func:`shapely.geometry.shape`;
KML has no reader in shapely, so the ``<coordinates>`` of its ``<Polygon>`` elements are read with
ElementTree.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon, shape


def _need_file(path: Path) -> None:
    if not path.is_file():
        msg = f"polygon file not found: {path}"
        raise FileNotFoundError(msg)


def _ring(text: str, where: str) -> list[tuple[float, float]]:
    pts = []
    for tok in text.split():
        parts = tok.split(",")
        try:
            pts.append((float(parts[0]), float(parts[1])))
        except (ValueError, IndexError):
            msg = f"{where}: bad KML coordinate {tok!r} (expected lon,lat[,alt])"
            raise ValueError(msg) from None
    if len(pts) < 3:
        msg = f"{where}: a polygon ring needs at least 3 points, found {len(pts)}"
        raise ValueError(msg)
    return pts


def _checked(poly: Polygon, where: str) -> Polygon:
    if not poly.is_valid:
        msg = f"{where}: invalid polygon ({shapely.is_valid_reason(poly)})"
        raise ValueError(msg)
    return poly


def read_kml(path: str | Path) -> list[Polygon]:
    """Read every ``<Polygon>`` of a KML file (``outerBoundaryIs`` / ``innerBoundaryIs``).

    Raises
    ------
    FileNotFoundError
        If the file is missing.
    ValueError
        If it is not XML, has no polygon, or a ring is malformed or invalid.
    """
    path = Path(path)
    _need_file(path)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        msg = f"{path}: not a KML/XML file ({exc})"
        raise ValueError(msg) from exc

    def local(tag: str) -> str:
        return tag.rsplit("}", 1)[-1]

    polys = []
    for k, poly in enumerate(el for el in root.iter() if local(el.tag) == "Polygon"):
        rings: dict[str, list] = {"outerBoundaryIs": [], "innerBoundaryIs": []}
        for child in poly:
            name = local(child.tag)
            if name not in rings:
                continue
            coords = next((el for el in child.iter() if local(el.tag) == "coordinates"), None)
            if coords is None or not (coords.text or "").strip():
                msg = f"{path}: polygon {k} {name} has no <coordinates>"
                raise ValueError(msg)
            rings[name].append(_ring(coords.text or "", f"{path} polygon {k} {name}"))
        if not rings["outerBoundaryIs"]:
            msg = f"{path}: polygon {k} has no outerBoundaryIs"
            raise ValueError(msg)
        polys.append(_checked(Polygon(rings["outerBoundaryIs"][0], rings["innerBoundaryIs"]),
                              f"{path} polygon {k}"))
    if not polys:
        msg = f"{path}: no <Polygon> found"
        raise ValueError(msg)
    return polys


def read_geojson(path: str | Path) -> list[Polygon]:
    """Read the Polygon/MultiPolygon geometries of a GeoJSON file (other types are ignored).

    Raises
    ------
    FileNotFoundError, ValueError
        A missing file; not JSON, no polygon, or an invalid geometry.
    """
    path = Path(path)
    _need_file(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except ValueError as exc:
        msg = f"{path}: not a GeoJSON file ({exc})"
        raise ValueError(msg) from exc
    if data.get("type") == "FeatureCollection":
        geoms = [f.get("geometry") or {} for f in data.get("features", [])]
    elif data.get("type") == "Feature":
        geoms = [data.get("geometry") or {}]
    else:
        geoms = [data]
    polys: list[Polygon] = []
    for k, g in enumerate(geoms):
        if g.get("type") not in ("Polygon", "MultiPolygon"):
            continue
        try:
            geom = shape(g)
        except (ValueError, TypeError, shapely.errors.GEOSException) as exc:
            msg = f"{path}: geometry {k} is not a valid {g.get('type')} ({exc})"
            raise ValueError(msg) from exc
        parts = list(geom.geoms) if isinstance(geom, MultiPolygon) else [geom]
        polys += [_checked(Polygon(p.exterior.coords, [h.coords for h in p.interiors]),
                           f"{path} geometry {k}") for p in parts]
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
    """Boolean mask: which points lie inside the area (NaN points are outside)."""
    lon = np.asarray(lon, dtype=float)
    lat = np.asarray(lat, dtype=float)
    area = shapely.union_all(polys)
    shapely.prepare(area)
    inside = shapely.contains_xy(area, np.nan_to_num(lon, nan=np.inf),
                                 np.nan_to_num(lat, nan=np.inf))
    return np.asarray(inside, dtype=bool) & np.isfinite(lon) & np.isfinite(lat)
