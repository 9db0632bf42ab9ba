"""``--area``: the part of the raster that becomes the map, a window or polygons.

A window ``X0,Y0,X1,Y1`` is in the raster's CRS (:func:`parse_area`); a polygon file (any CRS,
:func:`read_polygons`) gives its bounding box as the window (:func:`area_window`), and the cells
whose centre lies outside every polygon become sand (:func:`polygon_mask`).  An area outside or
partly outside the raster is an error naming both.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from himos_core.world.map_io import PLANNER_RESOLUTION
from himos_sim.world.importer.options import ImportInputError
from himos_sim.world.importer.raster import Grid
from himos_sim.world.importer.vector import read_vector


def parse_area(text: str) -> tuple[float, float, float, float] | Path:
    """``--area``: four numbers X0,Y0,X1,Y1 (a window in the raster's CRS), or a polygon file."""
    parts = text.split(",")
    if len(parts) == 4:
        try:
            vals = tuple(float(p) for p in parts)
        except ValueError:
            vals = None
        if vals is not None:
            x0, y0, x1, y1 = vals
            if not all(math.isfinite(v) for v in vals):
                raise ImportInputError(f"--area {text}: coordinates must be finite")
            if not (x0 < x1 and y0 < y1):
                raise ImportInputError(f"--area {text}: empty window; X0 < X1 and Y0 < Y1 are needed")
            return vals  # type: ignore[return-value]
    return Path(text)


def read_polygons(path: Path) -> tuple[list[dict], Any]:
    """``(polygons, CRS)``: the Polygon / MultiPolygon features of an area file (all layers' first)."""
    geoms, crs = read_vector(Path(path), None, "area")
    polys = []
    for k, g in enumerate(geoms):
        if g is None:
            continue
        if g["type"] not in ("Polygon", "MultiPolygon"):
            raise ImportInputError(f"{path}: feature {k} is a {g['type']}; the area must be polygons")
        polys.append(g)
    if not polys:
        raise ImportInputError(f"{path}: the area file has no polygon")
    return polys, crs


def _fmt_box(b) -> str:
    return "[" + ", ".join(f"{v:.6g}" if abs(v) < 1e3 else f"{v:.2f}" for v in b) + "]"


def _polygons(g: dict) -> list:
    """The polygons of a Polygon or MultiPolygon mapping, each a list of rings (outer ring first)."""
    return [g["coordinates"]] if g["type"] == "Polygon" else g["coordinates"]


def _rings(g: dict):
    """The rings of a Polygon or MultiPolygon mapping."""
    for rings in _polygons(g):
        yield from rings


def area_window(area, rcrs, raster_box, path: Path):
    """``(window, what, polygons, polygon CRS)`` of ``--area`` in the raster's CRS: the window given,
    the polygons' bounding box, or the whole raster (``what`` = '').  An area outside or partly
    outside the raster is an error naming both."""
    from pyproj import Transformer

    polys = pcrs = None
    if isinstance(area, Path):
        polys, pcrs = read_polygons(area)
        to_raster = Transformer.from_crs(pcrs, rcrs, always_xy=True)
        xs, ys = [], []
        for g in polys:
            for ring in _rings(g):
                px, py = to_raster.transform(np.array([p[0] for p in ring]), np.array([p[1] for p in ring]))
                xs.extend(np.asarray(px).tolist())
                ys.extend(np.asarray(py).tolist())
        window = (min(xs), min(ys), max(xs), max(ys))
        what = f"the area polygon(s) of {area} (bounding box {_fmt_box(window)})"
    elif area is not None:
        window, what = area, f"area {_fmt_box(area)}"
    else:
        return raster_box, "", None, None
    x0, y0, x1, y1 = window
    left, bottom, right, top = raster_box
    if x1 <= left or x0 >= right or y1 <= bottom or y0 >= top:
        raise ImportInputError(f"{path}: {what} lies outside the raster (bounds {_fmt_box(raster_box)})")
    eps = 1e-9 * max(1.0, abs(left), abs(top))
    if x0 < left - eps or y0 < bottom - eps or x1 > right + eps or y1 > top + eps:
        raise ImportInputError(f"{path}: {what} extends beyond the raster (bounds {_fmt_box(raster_box)})")
    return window, what, polys, pcrs


def polygon_mask(polys: list[dict], transformer, grid: Grid) -> np.ndarray:
    """Cells (row 0 = south) whose centre lies inside any of the polygons (reprojected to the map CRS)."""
    from rasterio.features import geometry_mask
    from rasterio.transform import Affine

    def reproject(ring):
        xs, ys = transformer.transform(np.array([p[0] for p in ring]), np.array([p[1] for p in ring]))
        return list(zip(np.asarray(xs).tolist(), np.asarray(ys).tolist()))

    shapes = []
    for g in polys:
        for rings in _polygons(g):
            shapes.append({"type": "Polygon", "coordinates": [reproject(r) for r in rings]})
    r = PLANNER_RESOLUTION
    north_up = Affine(r, 0.0, grid.x0, 0.0, -r, grid.y0 + grid.ny * r)
    inside = geometry_mask(shapes, out_shape=(grid.ny, grid.nx), transform=north_up, invert=True, all_touched=False)
    return inside[::-1]
