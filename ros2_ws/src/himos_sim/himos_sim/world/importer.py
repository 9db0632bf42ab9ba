"""``himos maps import``: a map file from a real survey site (issue 27).

Input: a classified raster (GeoTIFF or any raster GDAL reads: one band of integer class codes in a
projected CRS in metres, e.g. a UTM zone, or in a geographic CRS with ``--utm``), a mapping of its
codes to the map contract's classes sand / hard / coral, optionally coral colony points (CSV,
GeoJSON, GeoPackage, Shapefile or any vector file GDAL reads) and an area (a window in the raster's
CRS, or a polygon file).  Output: map files (:mod:`himos_core.world.map_io`) with an ``earth`` block
(EPSG code, easting and northing of the map origin) and a ``source`` block saying what was read.

**The grid.**  The map covers the area (default: the whole raster) from its south-west corner in
whole 0.25 m cells (the planners' resolution); a remainder narrower than one cell at the east and
north edges is left out.  The map frame's origin (0, 0) is that corner; ``earth`` holds its
easting and northing.  With ``--utm`` the grid is laid in a UTM zone (the area's own, or the one
given) over the largest rectangle inside the raster's window.

**Resampling** (:func:`nearest_indices`): each 0.25 m cell takes the code of the raster pixel that
contains the cell's centre (nearest neighbour; pixels are half-open, so a centre on a pixel edge
belongs to the pixel east or south of the edge).  Codes are never averaged: a class label has no
mean.  ``majority=K`` (odd K >= 3) then replaces every cell's class by the most frequent class in
the K x K cells around it, counting only cells inside the map (:func:`majority_filter`); ties keep
the cell's own class, else prefer coral, then hard.  It is meant for coarse rasters (a 1 m pixel
is a 4 x 4 block of cells): it rounds the blocks' corners, and it erases specks narrower than
about K / 2 cells.

**Targets** (:func:`snap_targets`): every point goes to the cell that contains it.  Points outside
the map are dropped; of the others, ``targets_on`` decides which count: ``coral`` (default) keeps
points on coral cells, ``hard`` those on hard substrate (coral or hard), ``any`` all of them, and a
sand cell under a point becomes coral (a colony is habitat).  Every class of point is counted and
reported.  Points in another CRS than the map's are reprojected with pyproj, and the report says
so.  Without points, targets are drawn per coral cell with ``target_probability`` and ``seed`` when
the map is loaded (:func:`himos_core.world.map_io.instantiate_targets`), and the map says they are
synthetic.

**Tiles.**  The planners accept any rectangle (the global planner's regions at the edges are
partial), so a site is one map by default.  ``tile=S`` cuts it into an even grid of sub-maps at most
S m on a side, each with its own ``earth`` origin, like the paper's 12 sub-maps of 50 m x 50 m.
A tile without a target is left out and named.  Synthetic targets are drawn per map (each tile
from the same seed when it is loaded).

**Bad input** ends with :class:`ImportInputError`: one line naming the file and the problem, and
nothing is written (:func:`import_site` reads and checks everything; only :func:`write_site`
writes).
"""
from __future__ import annotations

import csv
import hashlib
import math
import re
import shutil
import struct
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy import ndimage

from himos_core.world.grid import GridSpec, SeabedWorld
from himos_core.world.map_io import PLANNER_RESOLUTION, EarthAnchor, MapError, instantiate_targets, load_map, save_map

__all__ = [
    "ImportInputError", "ImportOptions", "SiteMap", "ImportedSite", "CLASS_IDS", "COARSE_LIMIT_M",
    "parse_classes", "parse_area", "read_points", "read_polygons", "nearest_indices", "majority_filter",
    "snap_targets", "tile_bounds", "import_site", "write_site",
]

#: The map contract's classes as the label values :func:`himos_core.world.map_io.save_map` writes.
CLASS_IDS = {"sand": 0, "hard": 1, "coral": 2}
#: Coarser rasters than this [m per pixel] need ``allow_coarse``: a 0.25 m map of them is mostly
#: invented detail (one pixel becomes 64 or more cells).
COARSE_LIMIT_M = 2.0
_NO_CLASS = 255
_TARGETS_ON = ("coral", "hard", "any")
_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
# A raster window larger than this [pixels] is read one needed row at a time (a fine orthomosaic
# classification may hold far more pixels than the 0.25 m grid samples).
_ROWWISE_PIXELS = 20_000_000


class ImportInputError(ValueError):
    """Bad input to the importer: one line naming the file (or option) and the problem."""


@dataclass(frozen=True)
class ImportOptions:
    """What ``himos maps import`` was asked (the command's options, one field each)."""

    raster: Path
    classes: str                        # a YAML file, or an inline YAML mapping
    targets: Path | None = None         # colony points; None = synthetic targets
    area: str | None = None             # "X0,Y0,X1,Y1" in the raster's CRS, or a polygon file
    unmapped: str | None = None         # None: an unmapped code is an error; "sand": import as sand
    targets_on: str = "coral"           # coral | hard | any
    targets_crs: str | None = None      # CRS of a CSV's coordinates (default: lon/lat -> EPSG:4326, else the raster's)
    targets_layer: str | None = None    # layer of a multi-layer points file
    utm: str | None = None              # None, "auto" or an EPSG code: lay the grid in that UTM zone
    allow_coarse: bool = False
    majority: int = 0                   # 0 = off, else odd window size in cells
    target_probability: float = 0.15    # synthetic targets (the paper generator's classes use 0.12-0.18)
    seed: int = 0
    tile: float = 0.0                   # 0 = one map; else sub-maps at most this many m on a side
    name: str | None = None             # default: the raster's file stem


@dataclass
class SiteMap:
    """One map to write: its world, earth anchor and the YAML keys beyond the contract's."""

    world: SeabedWorld
    earth: EarthAnchor
    synthetic: bool
    extra: dict = field(default_factory=dict)


@dataclass
class ImportedSite:
    """What :func:`import_site` found: the maps to write and the report lines to print."""

    maps: list[SiteMap]
    report: list[str]
    skipped_tiles: list[str] = field(default_factory=list)


# --- the class mapping -----------------------------------------------------------------------------

def parse_classes(text: str) -> tuple[dict[int, str], str]:
    """``(code -> class, where)`` from a YAML file or an inline YAML mapping (``where`` names it).

    Either form maps codes to classes (``{10: coral, 20: hard}``) or classes to codes
    (``{coral: [10], hard: [20, 30], sand: 40}``); classes are sand, hard and coral."""
    path = Path(text)
    if path.suffix.lower() in (".yaml", ".yml", ".json") or path.is_file():
        where = str(path)
        if not path.is_file():
            raise ImportInputError(f"{where}: the classes file does not exist")
        try:
            raw = yaml.safe_load(path.read_text())
        except (OSError, UnicodeDecodeError) as exc:
            raise ImportInputError(f"{where}: cannot read the classes file ({exc.__class__.__name__})") from None
        except yaml.YAMLError:
            raise ImportInputError(f"{where}: the classes file is not valid YAML") from None
    else:
        where = f"--classes '{text}'"
        try:
            raw = yaml.safe_load(text)
        except yaml.YAMLError:
            raise ImportInputError(f"{where}: not a YAML mapping such as '{{10: coral, 20: hard, 30: sand}}'") from None
    if not isinstance(raw, dict) or not raw:
        raise ImportInputError(f"{where}: expected a mapping of raster codes to sand/hard/coral, got {raw!r}")

    def code_of(v: Any) -> int:
        if isinstance(v, str) and re.fullmatch(r"-?\d+", v.strip()):
            v = int(v)
        if isinstance(v, bool) or not isinstance(v, int):
            raise ImportInputError(f"{where}: raster codes must be integers, got {v!r}")
        return int(v)

    out: dict[int, str] = {}
    if all(k in CLASS_IDS for k in raw):           # class -> code(s)
        pairs = [(code_of(c), cls) for cls, codes in raw.items()
                 for c in (codes if isinstance(codes, list) else [codes])]
    else:                                            # code -> class
        pairs = []
        for k, cls in raw.items():
            if cls not in CLASS_IDS:
                raise ImportInputError(f"{where}: code {k!r} maps to {cls!r}; classes are sand, hard, coral")
            pairs.append((code_of(k), cls))
    for code, cls in pairs:
        if code in out and out[code] != cls:
            raise ImportInputError(f"{where}: code {code} is mapped both to '{out[code]}' and to '{cls}'")
        out[code] = cls
    if "coral" not in out.values():
        raise ImportInputError(f"{where}: no code is mapped to coral; a search map needs coral")
    return dict(sorted(out.items())), where


# --- vector files: points and polygons ---------------------------------------------------------------

def _wkb(buf: bytes, off: int = 0) -> tuple[dict, int]:
    """One WKB / EWKB / ISO-WKB geometry at ``off`` as a GeoJSON-like mapping (x, y only), and the
    offset after it.  pyogrio returns geometries as WKB; reading them here keeps shapely out."""
    e = "<" if buf[off] == 1 else ">"
    (t,) = struct.unpack_from(e + "I", buf, off + 1)
    off += 5
    has_z, has_m = bool(t & 0x80000000), bool(t & 0x40000000)
    if t & 0x20000000:                  # EWKB SRID
        off += 4
    t &= 0x0FFFFFFF
    base, dims = t % 1000, t // 1000    # ISO: 1000 Z, 2000 M, 3000 ZM
    has_z |= dims in (1, 3)
    has_m |= dims in (2, 3)
    n = 2 + has_z + has_m

    def coords(count: int) -> list[tuple[float, float]]:
        nonlocal off
        vals = struct.unpack_from(e + "d" * (n * count), buf, off)
        off += 8 * n * count
        return [(vals[i * n], vals[i * n + 1]) for i in range(count)]

    def count() -> int:
        nonlocal off
        (k,) = struct.unpack_from(e + "I", buf, off)
        off += 4
        return k

    if base == 1:
        return {"type": "Point", "coordinates": coords(1)[0]}, off
    if base == 2:
        return {"type": "LineString", "coordinates": coords(count())}, off
    if base == 3:
        return {"type": "Polygon", "coordinates": [coords(count()) for _ in range(count())]}, off
    if base in (4, 5, 6, 7):
        parts = []
        for _ in range(count()):
            g, off = _wkb(buf, off)
            parts.append(g)
        kind = {4: "MultiPoint", 5: "MultiLineString", 6: "MultiPolygon", 7: "GeometryCollection"}[base]
        if base == 7:
            return {"type": kind, "geometries": parts}, off
        return {"type": kind, "coordinates": [g["coordinates"] for g in parts]}, off
    return {"type": f"WKB type {t}", "coordinates": []}, off


def _crs_of(spec: Any, where: str):
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    try:
        return CRS.from_user_input(spec)
    except (CRSError, TypeError):
        raise ImportInputError(f"{where}: unknown CRS {spec!r}") from None


def _read_vector(path: Path, layer: str | None, what: str, crs: str | None = None) -> tuple[list[dict | None], Any]:
    """Geometries (None for a feature without one) and the pyproj CRS of a vector file's layer
    (``crs`` if given, else the file's; a file without one is an error)."""
    import pyogrio
    from pyogrio.errors import DataLayerError, DataSourceError

    if not path.is_file():
        raise ImportInputError(f"{path}: the {what} file does not exist")
    try:
        layers = pyogrio.list_layers(path)
        if layer is None and len(layers) > 1:
            names = ", ".join(str(n) for n, _ in layers[:5])
            raise ImportInputError(f"{path}: has {len(layers)} layers ({names}); choose one with --targets-layer")
        meta, _, geometry, _ = pyogrio.raw.read(path, layer=layer, read_geometry=True, columns=[])
    except (DataSourceError, DataLayerError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__
        raise ImportInputError(f"{path}: cannot read the {what} file as a vector file ({first})") from None
    if meta.get("geometry_type") in (None, "None") or geometry is None:
        raise ImportInputError(f"{path}: the {what} file has no geometry column")
    if crs is not None:
        file_crs = _crs_of(crs, "--targets-crs")
    elif meta.get("crs") is None:
        raise ImportInputError(f"{path}: the {what} file has no CRS; give it one"
                               + (", or pass --targets-crs" if what == "points" else ""))
    else:
        file_crs = _crs_of(meta["crs"], str(path))
    return [None if g is None else _wkb(bytes(g))[0] for g in geometry], file_crs


_CSV_COLUMNS = (("x", "y"), ("easting", "northing"), ("e", "n"), ("lon", "lat"), ("longitude", "latitude"),
                ("long", "lat"))


def _read_csv_points(path: Path) -> tuple[np.ndarray, str]:
    """``(points (n, 2), columns)`` from a CSV with a header naming x/y, easting/northing or lon/lat."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ImportInputError(f"{path}: cannot read the points file ({exc.__class__.__name__})") from None
    lines = text.splitlines()
    if not lines:
        raise ImportInputError(f"{path}: the points file is empty")
    try:
        dialect = csv.Sniffer().sniff(lines[0], delimiters=",;\t")
    except csv.Error:
        dialect = csv.excel
    rows = list(csv.reader(lines, dialect))
    header = [h.strip().lower() for h in rows[0]]
    for cx, cy in _CSV_COLUMNS:
        if cx in header and cy in header:
            ix, iy = header.index(cx), header.index(cy)
            break
    else:
        raise ImportInputError(f"{path}: no coordinate columns in the header {rows[0]} "
                               f"(expected x,y or easting,northing or lon,lat)")
    pts = []
    for line_no, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        try:
            x, y = float(row[ix]), float(row[iy])
        except (ValueError, IndexError):
            raise ImportInputError(f"{path}: line {line_no}: expected numbers in columns {cx},{cy}, got {row}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ImportInputError(f"{path}: line {line_no}: non-finite coordinate")
        pts.append((x, y))
    if not pts:
        raise ImportInputError(f"{path}: the points file has no points")
    return np.array(pts, dtype=float), f"{cx},{cy}"


def read_points(path: Path, raster_crs, crs: str | None = None, layer: str | None = None):
    """``(points (n, 2), pyproj CRS, how, skipped)``: coral colony points of ``path`` in their CRS.

    A CSV's CRS is ``crs`` if given, else EPSG:4326 for lon/lat columns and ``raster_crs`` for x/y
    or easting/northing ones; a vector file carries its own (``crs`` overrides it).  ``how`` says
    where the CRS came from; ``skipped`` counts features without a position."""
    path = Path(path)
    if path.suffix.lower() in (".csv", ".txt", ".tsv"):
        if not path.is_file():
            raise ImportInputError(f"{path}: the points file does not exist")
        pts, cols = _read_csv_points(path)
        if crs is not None:
            return pts, _crs_of(crs, "--targets-crs"), f"columns {cols}, CRS from --targets-crs", 0
        if cols.split(",")[0] in ("lon", "longitude", "long"):
            return pts, _crs_of("EPSG:4326", str(path)), f"columns {cols}, taken as WGS 84 lon/lat (EPSG:4326)", 0
        return pts, raster_crs, f"columns {cols}, taken in the raster's CRS", 0
    geoms, file_crs = _read_vector(path, layer, "points", crs)
    pts, skipped = [], 0
    for k, g in enumerate(geoms):
        if g is None:
            skipped += 1
            continue
        if g["type"] == "Point":
            coords = [g["coordinates"]]
        elif g["type"] == "MultiPoint":
            coords = list(g["coordinates"])
        else:
            raise ImportInputError(f"{path}: feature {k} is a {g['type']}; targets must be points")
        for x, y in coords:
            if math.isfinite(x) and math.isfinite(y):
                pts.append((x, y))
            else:                        # POINT EMPTY is written as NaN coordinates
                skipped += 1
    if not pts:
        raise ImportInputError(f"{path}: the points file has no points")
    return np.array(pts), file_crs, "CRS from --targets-crs" if crs is not None else "CRS from the file", skipped


def read_polygons(path: Path) -> tuple[list[dict], Any]:
    """``(polygons, CRS)``: the Polygon / MultiPolygon features of an area file (all layers' first)."""
    geoms, crs = _read_vector(Path(path), None, "area")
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


# --- resampling, filtering, snapping: pure functions -----------------------------------------------------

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


def snap_targets(points: np.ndarray, grid: GridSpec, labels: np.ndarray, targets_on: str) -> tuple[np.ndarray, np.ndarray, dict]:
    """Snap map-frame points to cells: ``(targets, labels, counts)``.

    ``targets`` marks the cells with a kept point, ``labels`` is ``labels`` with the sand cells
    under kept points turned coral (only for ``targets_on='any'``), ``counts`` holds ``points``,
    ``outside`` (the map), ``on_coral``, ``on_hard``, ``on_sand``, ``kept``, ``cells`` (kept
    cells; fewer than kept points when several share a cell) and ``relabelled``."""
    if targets_on not in _TARGETS_ON:
        raise ValueError(f"targets_on must be one of {', '.join(_TARGETS_ON)}, got {targets_on!r}")
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    row, col = grid.cell_of(pts[:, 0], pts[:, 1])
    inside = grid.contains(row, col)
    row, col = row[inside], col[inside]
    cls = labels[row, col]
    keep = {"coral": cls == CLASS_IDS["coral"], "hard": cls != CLASS_IDS["sand"], "any": np.ones(cls.shape, bool)}[targets_on]
    labels = labels.copy()
    on_sand = cls == CLASS_IDS["sand"]
    relabel = keep & on_sand
    labels[row[relabel], col[relabel]] = CLASS_IDS["coral"]
    targets = np.zeros(grid.shape, dtype=bool)
    targets[row[keep], col[keep]] = True
    relabelled = np.zeros(grid.shape, dtype=bool)
    relabelled[row[relabel], col[relabel]] = True
    relabelled = int(np.count_nonzero(relabelled))
    counts = {"points": int(len(pts)), "outside": int(np.count_nonzero(~inside)),
              "on_coral": int(np.count_nonzero(cls == CLASS_IDS["coral"])),
              "on_hard": int(np.count_nonzero(cls == CLASS_IDS["hard"])), "on_sand": int(np.count_nonzero(on_sand)),
              "kept": int(np.count_nonzero(keep)), "cells": int(np.count_nonzero(targets)), "relabelled": relabelled}
    return targets, labels, counts


def tile_bounds(n: int, cells_per_tile: int) -> list[tuple[int, int]]:
    """Split ``n`` cells into ``ceil(n / cells_per_tile)`` runs as even as whole cells allow."""
    k = max(1, -(-n // cells_per_tile))
    edges = [round(i * n / k) for i in range(k + 1)]
    return [(edges[i], edges[i + 1]) for i in range(k)]


# --- the raster ---------------------------------------------------------------------------------------

@dataclass
class _Grid:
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


def _fmt_box(b) -> str:
    return "[" + ", ".join(f"{v:.6g}" if abs(v) < 1e3 else f"{v:.2f}" for v in b) + "]"


def _raster_crs(src, path: Path, utm: str | None):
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


def _map_crs(path: Path, crs, utm: str | None, window) -> tuple[Any, int]:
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


def _inscribed(transformer, window, samples: int = 41) -> tuple[float, float, float, float]:
    """The largest axis-aligned rectangle in the target CRS inside ``window`` (source CRS), from the
    window's edges sampled at ``samples`` points (its edges curve slightly in the target CRS)."""
    x0, y0, x1, y1 = window
    s = np.linspace(0.0, 1.0, samples)
    west = transformer.transform(np.full(samples, x0), y0 + s * (y1 - y0))
    east = transformer.transform(np.full(samples, x1), y0 + s * (y1 - y0))
    south = transformer.transform(x0 + s * (x1 - x0), np.full(samples, y0))
    north = transformer.transform(x0 + s * (x1 - x0), np.full(samples, y1))
    return (float(np.max(west[0])), float(np.max(south[1])), float(np.min(east[0])), float(np.min(north[1])))


def _read_codes(src, rows: np.ndarray, cols: np.ndarray, separable: bool) -> tuple[np.ndarray, np.ndarray]:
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


def _classify(codes: np.ndarray, missing: np.ndarray, classes: dict[int, str], path: Path, where: str,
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


def _polygon_mask(polys: list[dict], transformer, grid: _Grid) -> np.ndarray:
    """Cells (row 0 = south) whose centre lies inside any of the polygons (reprojected to the map CRS)."""
    from rasterio.features import geometry_mask
    from rasterio.transform import Affine

    def reproject(ring):
        xs, ys = transformer.transform(np.array([p[0] for p in ring]), np.array([p[1] for p in ring]))
        return list(zip(np.asarray(xs).tolist(), np.asarray(ys).tolist()))

    shapes = []
    for g in polys:
        parts = [g["coordinates"]] if g["type"] == "Polygon" else g["coordinates"]
        for rings in parts:
            shapes.append({"type": "Polygon", "coordinates": [reproject(r) for r in rings]})
    r = PLANNER_RESOLUTION
    north_up = Affine(r, 0.0, grid.x0, 0.0, -r, grid.y0 + grid.ny * r)
    inside = geometry_mask(shapes, out_shape=(grid.ny, grid.nx), transform=north_up, invert=True, all_touched=False)
    return inside[::-1]


def _rings(g: dict):
    """The rings of a Polygon or MultiPolygon mapping."""
    for rings in ([g["coordinates"]] if g["type"] == "Polygon" else g["coordinates"]):
        yield from rings


def _area_window(area, rcrs, raster_box, path: Path):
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


def _point_targets(opts: ImportOptions, rcrs, mcrs, epsg: int, origin: tuple[float, float], grid: GridSpec,
                   labels: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[str], dict]:
    """Targets from ``opts.targets`` snapped to ``grid`` (map CRS ``mcrs``, origin at ``origin``):
    ``(targets, labels, report lines, source fields)``."""
    from pyproj import Transformer

    pts, pcrs, how, skipped = read_points(Path(opts.targets), rcrs, opts.targets_crs, opts.targets_layer)
    if not pcrs.equals(mcrs, ignore_axis_order=True):
        src_name = f"EPSG:{pcrs.to_epsg()}" if pcrs.to_epsg() else pcrs.name
        tx, ty = Transformer.from_crs(pcrs, mcrs, always_xy=True).transform(pts[:, 0], pts[:, 1])
        pts = np.column_stack([tx, ty])
        how += f"; reprojected from {src_name} to EPSG:{epsg} with pyproj"
    else:
        how += f" (EPSG:{epsg}, no reprojection)"
    if not np.isfinite(pts).all():
        raise ImportInputError(f"{opts.targets}: some points cannot be reprojected to EPSG:{epsg}")
    targets, labels, c = snap_targets(pts - np.asarray(origin), grid, labels, opts.targets_on)
    if c["kept"] == 0:
        on = {"coral": "coral", "hard": "hard substrate", "any": "the map"}[opts.targets_on]
        raise ImportInputError(f"{opts.targets}: none of its {c['points']} points lies on {on} inside the map "
                               f"({c['outside']} outside, {c['on_hard']} on hard, {c['on_sand']} on sand); "
                               f"check its CRS, or --targets-on")
    report = [f"targets: {c['points']} points from {opts.targets} ({how})"
              + (f", {skipped} features without a position skipped" if skipped else ""),
              f"targets: {c['outside']} outside the map, {c['on_coral']} on coral, {c['on_hard']} on hard, "
              f"{c['on_sand']} on sand; kept {c['kept']} (--targets-on {opts.targets_on}) in {c['cells']} cells"
              + (f", {c['relabelled']} sand cells under a point relabelled coral" if c["relabelled"] else "")]
    fields = {"targets": "points", "targets_file": str(opts.targets), "targets_how": how,
              "targets_on": opts.targets_on, "points": {**c, "without_position": skipped}}
    return targets, labels, report, fields


def _site_maps(name: str, labels: np.ndarray, targets: np.ndarray | None, opts: ImportOptions, epsg: int,
               origin: tuple[float, float], source: dict) -> tuple[list[SiteMap], list[str]]:
    """The maps to write: the whole site, or its tiles (``opts.tile``); tiles without a target are
    left out and named in the second list.  Synthetic targets are drawn per map from the seed."""
    r = PLANNER_RESOLUTION
    ny, nx = labels.shape
    if opts.tile:
        per = int(math.floor(opts.tile / r + 1e-9))
        parts = [(f"{name}_r{i}c{j}", rs, cs) for i, rs in enumerate(tile_bounds(ny, per))
                 for j, cs in enumerate(tile_bounds(nx, per))]
    else:
        parts = [(name, (0, ny), (0, nx))]
    maps, skipped = [], []
    for part_name, (r0, r1), (c0, c1) in parts:
        lab = labels[r0:r1, c0:c1]
        coral = lab == CLASS_IDS["coral"]
        sub = GridSpec(width=c1 - c0, height=r1 - r0, resolution=r)
        tg = targets[r0:r1, c0:c1] if targets is not None else instantiate_targets(coral, opts.target_probability,
                                                                                    opts.seed)
        if not tg.any():
            skipped.append(f"{part_name} ({sub.width * r:g} m x {sub.height * r:g} m): no targets, not written")
            continue
        earth = EarthAnchor(epsg, origin[0] + c0 * r, origin[1] + r0 * r)
        extra: dict[str, Any] = {"name": part_name}
        if targets is None:
            extra.update({"target_probability": float(opts.target_probability), "seed": int(opts.seed)})
        block = dict(source)
        if opts.tile:
            block["tile_of"] = {"site": name, "cells": [int(c0), int(r0), int(c1), int(r1)]}
        extra.update({"earth": earth.as_dict(), "source": block})
        world = SeabedWorld(sub, lab != CLASS_IDS["sand"], tg, coral_region=coral, name=part_name)
        maps.append(SiteMap(world, earth, targets is None, extra))
    return maps, skipped


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def import_site(opts: ImportOptions) -> ImportedSite:
    """Read and check every input of ``opts`` and build the map(s); writes nothing (module docstring)."""
    import rasterio
    from pyproj import Transformer
    from rasterio.errors import RasterioIOError

    path = Path(opts.raster)
    if opts.targets_on not in _TARGETS_ON:
        raise ImportInputError(f"--targets-on {opts.targets_on}: expected one of {', '.join(_TARGETS_ON)}")
    if opts.unmapped not in (None, "sand"):
        raise ImportInputError(f"--unmapped {opts.unmapped}: the only class for unmapped codes is 'sand'")
    if opts.majority and (opts.majority < 3 or opts.majority % 2 == 0):
        raise ImportInputError(f"--majority {opts.majority}: the window must be an odd number of cells >= 3")
    if not 0.0 <= opts.target_probability <= 1.0:
        raise ImportInputError(f"--target-probability {opts.target_probability}: must be in [0, 1]")
    if opts.seed < 0:
        raise ImportInputError(f"--seed {opts.seed}: must be a non-negative integer")
    if opts.tile and not (math.isfinite(opts.tile) and opts.tile >= 10.0):
        raise ImportInputError(f"--tile {opts.tile:g}: tiles must be at least 10 m (start poses lie 3 m inside each edge)")
    name = opts.name or path.stem
    if not _NAME.match(name):
        raise ImportInputError(f"--name {name}: use letters, digits, '_', '-' and '.' only")
    classes, where = parse_classes(opts.classes)
    area = parse_area(opts.area) if opts.area else None
    if not path.is_file():
        raise ImportInputError(f"{path}: the raster file does not exist")
    try:
        src = rasterio.open(path)
    except RasterioIOError:
        raise ImportInputError(f"{path}: not a raster GDAL can read") from None
    report: list[str] = []
    with src:
        if src.count != 1:
            raise ImportInputError(f"{path}: has {src.count} bands; a classified raster has one band of class codes")
        t = src.transform
        if t.b != 0.0 or t.d != 0.0:
            raise ImportInputError(f"{path}: the raster is rotated or sheared; warp it north-up first (gdalwarp)")
        rcrs, pixel_m, geographic = _raster_crs(src, path, opts.utm)
        if pixel_m > COARSE_LIMIT_M and not opts.allow_coarse:
            raise ImportInputError(f"{path}: resolution {pixel_m:.3g} m is coarser than {COARSE_LIMIT_M:g} m; a "
                                   f"{PLANNER_RESOLUTION} m map of it is mostly invented detail: pass --allow-coarse "
                                   f"to import it anyway")
        b = src.bounds
        window, what, polys, pcrs = _area_window(area, rcrs, (b.left, b.bottom, b.right, b.top), path)
        mcrs, epsg = _map_crs(path, rcrs, opts.utm, window)
        same = mcrs.equals(rcrs, ignore_axis_order=True)
        if same:
            box = window
        else:
            box = _inscribed(Transformer.from_crs(rcrs, mcrs, always_xy=True), window)
        r = PLANNER_RESOLUTION
        # whole cells; the slack of 1e-6 cells keeps a reprojected edge 1e-9 m short from losing a cell
        nx = int(math.floor((box[2] - box[0]) / r + 1e-6))
        ny = int(math.floor((box[3] - box[1]) / r + 1e-6))
        if nx < 1 or ny < 1:
            raise ImportInputError(f"{path}: {what or 'the raster'} is smaller than one {r} m cell")
        grid = _Grid(mcrs, epsg, float(box[0]), float(box[1]), nx, ny)
        xs_c, ys_c = grid.centres()
        if same:
            rows, cols = nearest_indices(ys_c, t.f, t.e), nearest_indices(xs_c, t.c, t.a)
            codes, missing = _read_codes(src, rows, cols, separable=True)
        else:
            gx, gy = np.meshgrid(xs_c, ys_c)
            sx, sy = Transformer.from_crs(mcrs, rcrs, always_xy=True).transform(gx, gy)
            rows, cols = nearest_indices(sy, t.f, t.e), nearest_indices(sx, t.c, t.a)
            codes, missing = _read_codes(src, rows, cols, separable=False)
            report.append(f"grid: laid in EPSG:{epsg} ({mcrs.name}); each cell centre located in the raster's "
                          f"{rcrs.name} with pyproj")
        raster_info = {"raster": str(path), "raster_sha256": _sha256(path),
                       "raster_crs": f"EPSG:{rcrs.to_epsg()}" if rcrs.to_epsg() else rcrs.name,
                       "raster_pixel": [float(abs(t.a)), float(abs(t.e))], "raster_size": [src.width, src.height]}
    labels, unmapped = _classify(codes, missing, classes, path, where, opts.unmapped)
    if unmapped["unmapped_cells"] or unmapped["nodata_cells"]:
        report.append(f"unmapped: {unmapped['unmapped_cells']} cells of code(s) {unmapped['unmapped_codes']} and "
                      f"{unmapped['nodata_cells']} cells without data imported as sand (--unmapped sand)")
    resampling = "nearest neighbour (the source pixel containing each cell centre)"
    if opts.majority:
        labels = majority_filter(labels, opts.majority)
        resampling += f"; then a {opts.majority} x {opts.majority} majority filter"
    if polys is not None:
        inside = _polygon_mask(polys, Transformer.from_crs(pcrs, mcrs, always_xy=True), grid)
        n_out = int(np.count_nonzero(~inside & (labels != CLASS_IDS["sand"])))
        labels = np.where(inside, labels, CLASS_IDS["sand"]).astype(np.uint8)
        report.append(f"area: {int(np.count_nonzero(~inside))} cells outside the polygon(s) set to sand "
                      f"({n_out} of them habitat)")
    if not (labels == CLASS_IDS["coral"]).any():
        coral_codes = [c for c, k in classes.items() if k == "coral"]
        raise ImportInputError(f"{path}: no cell of {what or 'the raster'} is coral (codes mapped to coral: "
                               f"{coral_codes}); a search map needs coral")

    gspec = GridSpec(width=nx, height=ny, resolution=r)
    source: dict[str, Any] = {"tool": "himos maps import", **raster_info,
                              "classes": {int(c): k for c, k in classes.items()}, "resampling": resampling,
                              "map_crs": f"EPSG:{epsg}", "unmapped_as_sand": opts.unmapped == "sand"}
    if isinstance(area, Path):
        source["area"] = str(area)
    elif area is not None:
        source["area"] = [float(v) for v in area]
    targets = None
    origin = (grid.x0, grid.y0)
    if opts.targets is not None:
        targets, labels, lines, fields = _point_targets(opts, rcrs, mcrs, epsg, origin, gspec, labels)
        report += lines
        source.update(fields)
    else:
        source.update({"targets": "synthetic", "target_probability": float(opts.target_probability),
                       "seed": int(opts.seed)})
    maps, skipped_tiles = _site_maps(name, labels, targets, opts, epsg, origin, source)
    if not maps:
        if opts.tile:
            raise ImportInputError(f"{path}: no tile has a target; import without --tile, or with larger tiles")
        raise ImportInputError(f"{path}: none of the {int((labels == CLASS_IDS['coral']).sum())} coral cells drew a "
                               f"target (--target-probability {opts.target_probability:g}, --seed {opts.seed}); "
                               f"raise the probability, or give --targets")
    report.insert(0, f"raster: {path} ({raster_info['raster_size'][0]} x {raster_info['raster_size'][1]} pixels of "
                     f"{pixel_m:.3g} m{' (approx.)' if geographic else ''}, {raster_info['raster_crs']}); "
                     f"resampled onto {nx} x {ny} cells of {r} m ({nx * r:g} m x {ny * r:g} m) by {resampling}; "
                     f"origin E {grid.x0:.3f} N {grid.y0:.3f} in EPSG:{epsg}")
    return ImportedSite(maps, report, skipped_tiles)


def write_site(site: ImportedSite, out: Path, force: bool = False) -> list[Path]:
    """Write every map of ``site`` into ``out`` (created); return the YAML paths.

    The files are written to a temporary folder beside ``out``, loaded back and compared with what
    was imported, and only then moved into place, so a failure leaves ``out`` as it was.  Existing
    files are an error unless ``force``."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ImportInputError(f"{out}: --out exists and is not a folder")
    names = []
    for m in site.maps:
        stem = m.world.name
        names += [f"{stem}.yaml", f"{stem}.png"] + ([] if m.synthetic else [f"{stem}_targets.csv"])
    clash = [n for n in names if (out / n).exists()]
    if clash and not force:
        raise ImportInputError(f"{out}: {clash[0]} exists; pass --force to overwrite")
    parent = out.parent if out.parent.exists() else Path(tempfile.gettempdir())
    written = []
    with tempfile.TemporaryDirectory(prefix=".himos-import-", dir=parent) as tmp:
        for m in site.maps:
            yaml_path = save_map(m.world, Path(tmp) / f"{m.world.name}.yaml", write_targets=not m.synthetic,
                                 labels=dict(CLASS_IDS), extra=m.extra)
            try:
                back = load_map(yaml_path)
            except MapError as exc:          # a bug here, not bad input: say it loudly
                raise RuntimeError(f"the imported map does not load back: {exc}") from None
            same = (np.array_equal(back.substrate, m.world.substrate) and np.array_equal(back.coral_region,
                    m.world.coral_region) and np.array_equal(back.targets, m.world.targets))
            if not same:
                raise RuntimeError(f"the imported map {m.world.name} does not load back as imported")
        out.mkdir(parents=True, exist_ok=True)
        for n in names:
            shutil.move(str(Path(tmp) / n), str(out / n))
    for m in site.maps:
        written.append(out / f"{m.world.name}.yaml")
    return written
