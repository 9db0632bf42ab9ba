"""The classified raster of an import: its CRS, the grid laid over it and the classes of the cells.

**The grid.**  The map covers the area (default: the whole raster) from its south-west corner in
whole 0.25 m cells (the planners' resolution; HIMoS Sec. VI-A rasterises the survey's labels onto
0.25 m x 0.25 m cells); a remainder narrower than one cell at the east and north edges is left
out.  The map frame's origin (0, 0) is that corner; ``earth`` holds its easting and northing.
With ``--utm`` the grid is laid in a UTM zone (the area's own, or the one given; :func:`map_crs`)
over the largest rectangle inside the raster's window (:func:`inscribed`).

**Resampling** (:func:`nearest_indices`): each 0.25 m cell takes the code of the raster pixel that
contains the cell's centre (nearest neighbour; pixels are half-open, so a centre on a pixel edge
belongs to the pixel east or south of the edge).  Codes are never averaged: a class label has no
mean.  ``majority=K`` (odd K >= 3) then replaces every cell's class by the most frequent class in
the K x K cells around it, counting only cells inside the map (:func:`majority_filter`); ties keep
the cell's own class, else prefer coral, then hard.  It is meant for coarse rasters (a 1 m pixel
is a 4 x 4 block of cells): it rounds the blocks' corners, and it erases specks narrower than
about K / 2 cells.  :func:`classify` turns the codes into classes with the ``--classes`` mapping.
"""
from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from himos_core.world.map_io import PLANNER_RESOLUTION
from himos_sim.world.importer.options import CLASS_IDS, ImportInputError

#: Coarser rasters than this [m per pixel] need ``allow_coarse``: a 0.25 m map of them is mostly
#: invented detail (one pixel becomes 64 or more cells).
COARSE_LIMIT_M = 2.0
_NO_CLASS = 255
# A raster window larger than this [pixels] is read one needed row at a time (a fine orthomosaic
# classification may hold far more pixels than the 0.25 m grid samples).
_ROWWISE_PIXELS = 20_000_000


@dataclass
class Grid:
    """The output grid in the map CRS: south-west corner (x0, y0), nx x ny cells of 0.25 m."""

    crs: Any
    epsg: int
    x0: float
    y0: float
    nx: int
    ny: int

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        r = PLANNER_RESOLUTION
        return self.x0 + (np.arange(self.nx) + 0.5) * r, self.y0 + (np.arange(self.ny) + 0.5) * r


def raster_crs(src, path: Path, utm: str | None):
    """(pyproj CRS of the raster, pixel size in m (approximate for degrees), is geographic)."""
    from pyproj import CRS

    if src.crs is None:
        raise ImportInputError(f"{path}: the raster has no CRS; georeference it first "
                               f"(e.g. gdal_edit.py -a_srs EPSG:32755 {path.name})")
    crs = CRS.from_wkt(src.crs.to_wkt())
    t = src.transform
    if crs.is_geographic:
        if utm is None:
            raise ImportInputError(f"{path}: CRS {crs.name} is geographic (degrees); pass --utm to lay the map "
                                   f"in a UTM zone (or --utm EPSG to choose it)")
        lat = math.radians((src.bounds.bottom + src.bounds.top) / 2)
        size = max(abs(t.a) * 111_320.0 * math.cos(lat), abs(t.e) * 110_574.0)
        return crs, size, True
    if not crs.is_projected:
        raise ImportInputError(f"{path}: CRS {crs.name} is neither projected nor geographic")
    axis = crs.axis_info[0] if crs.axis_info else None
    if axis is None or (axis.unit_name not in ("metre", "meter") and utm is None):
        unit = axis.unit_name if axis is not None else "unknown units"
        raise ImportInputError(f"{path}: CRS {crs.name} has units of {unit}, not metres; reproject the raster "
                               f"or pass --utm to lay the map in a UTM zone")
    return crs, max(abs(t.a), abs(t.e)) * float(axis.unit_conversion_factor or 1.0), False


def map_crs(path: Path, crs, utm: str | None, window) -> tuple[Any, int]:
    """The map's CRS and EPSG code: the raster's own, or with ``utm`` a UTM zone ('auto': the zone of
    the window's centre)."""
    from pyproj import CRS, Transformer

    from himos_sim.world.georef import GeorefError, projected_crs, utm_epsg

    if utm is None:
        epsg = crs.to_epsg()
        if epsg is None:
            raise ImportInputError(f"{path}: CRS {crs.name} has no EPSG code, which the map's earth block needs; "
                                   f"pass --utm to lay the map in a UTM zone")
        return crs, int(epsg)
    if utm == "auto":
        x0, y0, x1, y1 = window
        lon, lat = Transformer.from_crs(crs, CRS.from_epsg(4326), always_xy=True).transform((x0 + x1) / 2, (y0 + y1) / 2)
        try:
            epsg = utm_epsg(lon, lat)
        except GeorefError as exc:
            raise ImportInputError(f"{path}: {exc}") from None
    else:
        m = re.fullmatch(r"(?:EPSG:)?(\d+)", str(utm).strip(), flags=re.IGNORECASE)
        if m is None:
            raise ImportInputError(f"--utm {utm}: expected 'auto' or an EPSG code such as 32755")
        epsg = int(m.group(1))
    try:
        return projected_crs(epsg), epsg
    except GeorefError as exc:
        raise ImportInputError(f"--utm {utm}: {exc}") from None


def inscribed(transformer, window, samples: int = 41) -> tuple[float, float, float, float]:
    """The largest axis-aligned rectangle in the target CRS inside ``window`` (source CRS), from the
    window's edges sampled at ``samples`` points (its edges curve slightly in the target CRS)."""
    x0, y0, x1, y1 = window
    s = np.linspace(0.0, 1.0, samples)
    west = transformer.transform(np.full(samples, x0), y0 + s * (y1 - y0))
    east = transformer.transform(np.full(samples, x1), y0 + s * (y1 - y0))
    south = transformer.transform(x0 + s * (x1 - x0), np.full(samples, y0))
    north = transformer.transform(x0 + s * (x1 - x0), np.full(samples, y1))
    return (float(np.max(west[0])), float(np.max(south[1])), float(np.min(east[0])), float(np.min(north[1])))


def read_codes(src, rows: np.ndarray, cols: np.ndarray, separable: bool) -> tuple[np.ndarray, np.ndarray]:
    """``(codes, missing)`` of the pixels (rows, cols): 1-D row / column indices when ``separable``
    (the grid's axes are the raster's), else 2-D arrays of the same shape.  ``missing`` marks nodata
    and pixels outside the raster."""
    from rasterio.windows import Window

    if separable:
        rr, cc = np.meshgrid(rows, cols, indexing="ij")
    else:
        rr, cc = rows, cols
    outside = (rr < 0) | (rr >= src.height) | (cc < 0) | (cc >= src.width)
    codes = np.zeros(rr.shape, dtype=src.dtypes[0])
    missing = outside.copy()
    if outside.all():
        return codes, missing
    r0, r1 = int(rr[~outside].min()), int(rr[~outside].max()) + 1
    c0, c1 = int(cc[~outside].min()), int(cc[~outside].max()) + 1
    ok = ~outside
    if separable and (r1 - r0) * (c1 - c0) > _ROWWISE_PIXELS:
        col_ok = (cols >= 0) & (cols < src.width)
        for i, r in enumerate(rows):
            if not 0 <= r < src.height:
                continue
            line = src.read(1, window=Window(c0, int(r), c1 - c0, 1), masked=True)
            vals = line[0, cols[col_ok] - c0]
            codes[i, col_ok] = np.ma.getdata(vals)
            missing[i, col_ok] = np.ma.getmaskarray(vals)
        return codes, missing
    block = src.read(1, window=Window(c0, r0, c1 - c0, r1 - r0), masked=True)
    data, mask = np.ma.getdata(block), np.ma.getmaskarray(block)
    codes[ok] = data[rr[ok] - r0, cc[ok] - c0]
    missing[ok] = mask[rr[ok] - r0, cc[ok] - c0]
    return codes, missing


def classify(codes: np.ndarray, missing: np.ndarray, classes: dict[int, str], path: Path, where: str,
              unmapped: str | None) -> tuple[np.ndarray, dict]:
    """Class ids (0/1/2) of the codes; the counts of cells imported as sand for want of a class."""
    if np.issubdtype(codes.dtype, np.floating):
        frac = ~missing & (codes != np.floor(codes))
        if frac.any():
            raise ImportInputError(f"{path}: pixel value {float(codes[frac][0]):g} is not an integer class code")
    labels = np.full(codes.shape, _NO_CLASS, dtype=np.uint8)
    values = codes[~missing].astype(np.int64)
    uniq, inverse = np.unique(values, return_inverse=True)
    ids = np.array([CLASS_IDS[classes[int(u)]] if int(u) in classes else _NO_CLASS for u in uniq], dtype=np.uint8)
    if len(uniq):
        labels[~missing] = ids[inverse]
    unknown = [int(u) for u, i in zip(uniq, ids) if i == _NO_CLASS]
    n_unknown = int(np.count_nonzero((labels == _NO_CLASS) & ~missing))
    n_missing = int(np.count_nonzero(missing))
    if unmapped != "sand":
        if unknown:
            shown = ", ".join(str(u) for u in unknown[:6]) + (", ..." if len(unknown) > 6 else "")
            raise ImportInputError(f"{path}: code(s) {shown} ({n_unknown} cells) have no class in {where}; "
                                   f"map them, or pass --unmapped sand")
        if n_missing:
            raise ImportInputError(f"{path}: {n_missing} cells of the area have no data (nodata or outside the "
                                   f"raster); pass --unmapped sand to import them as sand")
    labels[labels == _NO_CLASS] = CLASS_IDS["sand"]
    return labels, {"unmapped_codes": unknown, "unmapped_cells": n_unknown, "nodata_cells": n_missing}


def nearest_indices(centres: np.ndarray, origin: float, step: float) -> np.ndarray:
    """Index of the raster pixel containing each coordinate in ``centres`` along one axis, for pixels
    ``[origin + k step, origin + (k + 1) step)`` (``step`` may be negative, as a raster's y step is):
    ``floor((centre - origin) / step)``.  Half-open pixels: a centre on an edge goes to the pixel
    after it along the axis."""
    return np.floor((np.asarray(centres, dtype=float) - origin) / step).astype(np.int64)


def majority_filter(labels: np.ndarray, k: int) -> np.ndarray:
    """Each cell's class becomes the most frequent class (0 sand, 1 hard, 2 coral) among the k x k
    cells centred on it that lie inside the map; ties keep the cell's own class if it is among the
    most frequent, else prefer coral, then hard (a tie never turns habitat into sand)."""
    if k < 3 or k % 2 == 0:
        raise ValueError(f"majority window must be an odd number >= 3, got {k}")
    kernel = np.ones((k, k), dtype=np.int32)
    # score = 8 count + 4 (own class) + class id: counts decide, then own class, then coral > hard > sand
    scores = np.stack([ndimage.correlate((labels == c).astype(np.int32), kernel, mode="constant", cval=0) * 8
                       + 4 * (labels == c) + c for c in (0, 1, 2)])
    return np.argmax(scores, axis=0).astype(np.uint8)


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
