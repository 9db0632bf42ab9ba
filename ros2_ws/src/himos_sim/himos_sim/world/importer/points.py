"""``--targets``: coral colony points, read, reprojected and snapped to the map's cells.

**Targets** (:func:`snap_targets`): every point goes to the cell that contains it.  Points outside
the map are dropped; of the others, ``targets_on`` decides which count: ``coral`` (default) keeps
points on coral cells, ``hard`` those on hard substrate (coral or hard), ``any`` all of them, and a
sand cell under a point becomes coral (a colony is habitat).  Every class of point is counted and
reported.  Points in another CRS than the map's are reprojected with pyproj, and the report says
so (:func:`point_targets`).  Without points, targets are drawn per coral cell with
``target_probability`` and ``seed`` when the map is loaded
(:func:`himos_core.world.map_io.instantiate_targets`), and the map says they are synthetic; HIMoS
Sec. VI-A instantiates its targets that way, by sampling cells of the coral regions.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from himos_core.world.grid import GridSpec
from himos_sim.world.importer.options import CLASS_IDS, TARGETS_ON, ImportInputError, ImportOptions
from himos_sim.world.importer.vector import crs_of, read_vector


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
            return pts, crs_of(crs, "--targets-crs"), f"columns {cols}, CRS from --targets-crs", 0
        if cols.split(",")[0] in ("lon", "longitude", "long"):
            return pts, crs_of("EPSG:4326", str(path)), f"columns {cols}, taken as WGS 84 lon/lat (EPSG:4326)", 0
        return pts, raster_crs, f"columns {cols}, taken in the raster's CRS", 0
    geoms, file_crs = read_vector(path, layer, "points", crs)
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


def snap_targets(points: np.ndarray, grid: GridSpec, labels: np.ndarray, targets_on: str) -> tuple[np.ndarray, np.ndarray, dict]:
    """Snap map-frame points to cells: ``(targets, labels, counts)``.

    ``targets`` marks the cells with a kept point, ``labels`` is ``labels`` with the sand cells
    under kept points turned coral (only for ``targets_on='any'``), ``counts`` holds ``points``,
    ``outside`` (the map), ``on_coral``, ``on_hard``, ``on_sand``, ``kept``, ``cells`` (kept
    cells; fewer than kept points when several share a cell) and ``relabelled``."""
    if targets_on not in TARGETS_ON:
        raise ValueError(f"targets_on must be one of {', '.join(TARGETS_ON)}, got {targets_on!r}")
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


def point_targets(opts: ImportOptions, rcrs, mcrs, epsg: int, origin: tuple[float, float], grid: GridSpec,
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
