"""A survey site's map files: read and check every input, build the maps, write them.

:func:`import_site` reads the raster (:mod:`.raster`), the area (:mod:`.area`) and the colony
points (:mod:`.points`), checks everything, and returns the maps with the report lines that
``himos maps import`` prints (what was read, resampled, reprojected, dropped and kept); it writes
nothing.  :func:`write_site` writes the maps, loads them back and compares before moving them into
place.

**Tiles.**  The planners accept any rectangle (the global planner's regions at the edges are
partial), so a site is one map by default.  ``tile=S`` cuts it into an even grid of sub-maps at most
S m on a side (:func:`tile_bounds`), each with its own ``earth`` origin, like the 12 sub-maps of
50 m x 50 m of HIMoS Sec. VI-A.  A tile without a target is left out and named.  Synthetic targets
are drawn per map (each tile from the same seed when it is loaded).
"""
from __future__ import annotations

import math
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from himos_core.world.grid import GridSpec, SeabedWorld
from himos_core.world.map_io import PLANNER_RESOLUTION, EarthAnchor, MapError, instantiate_targets, load_map, save_map
from himos_sim.world.importer.area import area_window, parse_area, polygon_mask
from himos_sim.world.importer.options import CLASS_IDS, TARGETS_ON, ImportInputError, ImportOptions, parse_classes
from himos_sim.world.importer.points import point_targets
from himos_sim.world.importer.raster import (COARSE_LIMIT_M, Grid, classify, file_sha256, inscribed, majority_filter,
                                             map_crs, nearest_indices, raster_crs, read_codes)

_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")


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


def tile_bounds(n: int, cells_per_tile: int) -> list[tuple[int, int]]:
    """Split ``n`` cells into ``ceil(n / cells_per_tile)`` runs as even as whole cells allow."""
    k = max(1, -(-n // cells_per_tile))
    edges = [round(i * n / k) for i in range(k + 1)]
    return [(edges[i], edges[i + 1]) for i in range(k)]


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


def import_site(opts: ImportOptions) -> ImportedSite:
    """Read and check every input of ``opts`` and build the map(s); writes nothing (module docstring)."""
    import rasterio
    from pyproj import Transformer
    from rasterio.errors import RasterioIOError

    path = Path(opts.raster)
    if opts.targets_on not in TARGETS_ON:
        raise ImportInputError(f"--targets-on {opts.targets_on}: expected one of {', '.join(TARGETS_ON)}")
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
        rcrs, pixel_m, geographic = raster_crs(src, path, opts.utm)
        if pixel_m > COARSE_LIMIT_M and not opts.allow_coarse:
            raise ImportInputError(f"{path}: resolution {pixel_m:.3g} m is coarser than {COARSE_LIMIT_M:g} m; a "
                                   f"{PLANNER_RESOLUTION} m map of it is mostly invented detail: pass --allow-coarse "
                                   f"to import it anyway")
        b = src.bounds
        window, what, polys, pcrs = area_window(area, rcrs, (b.left, b.bottom, b.right, b.top), path)
        mcrs, epsg = map_crs(path, rcrs, opts.utm, window)
        same = mcrs.equals(rcrs, ignore_axis_order=True)
        if same:
            box = window
        else:
            box = inscribed(Transformer.from_crs(rcrs, mcrs, always_xy=True), window)
        r = PLANNER_RESOLUTION
        # whole cells; the slack of 1e-6 cells keeps a reprojected edge 1e-9 m short from losing a cell
        nx = int(math.floor((box[2] - box[0]) / r + 1e-6))
        ny = int(math.floor((box[3] - box[1]) / r + 1e-6))
        if nx < 1 or ny < 1:
            raise ImportInputError(f"{path}: {what or 'the raster'} is smaller than one {r} m cell")
        grid = Grid(mcrs, epsg, float(box[0]), float(box[1]), nx, ny)
        xs_c, ys_c = grid.centres()
        if same:
            rows, cols = nearest_indices(ys_c, t.f, t.e), nearest_indices(xs_c, t.c, t.a)
            codes, missing = read_codes(src, rows, cols, separable=True)
        else:
            gx, gy = np.meshgrid(xs_c, ys_c)
            sx, sy = Transformer.from_crs(mcrs, rcrs, always_xy=True).transform(gx, gy)
            rows, cols = nearest_indices(sy, t.f, t.e), nearest_indices(sx, t.c, t.a)
            codes, missing = read_codes(src, rows, cols, separable=False)
            report.append(f"grid: laid in EPSG:{epsg} ({mcrs.name}); each cell centre located in the raster's "
                          f"{rcrs.name} with pyproj")
        raster_info = {"raster": str(path), "raster_sha256": file_sha256(path),
                       "raster_crs": f"EPSG:{rcrs.to_epsg()}" if rcrs.to_epsg() else rcrs.name,
                       "raster_pixel": [float(abs(t.a)), float(abs(t.e))], "raster_size": [src.width, src.height]}
    labels, unmapped = classify(codes, missing, classes, path, where, opts.unmapped)
    if unmapped["unmapped_cells"] or unmapped["nodata_cells"]:
        report.append(f"unmapped: {unmapped['unmapped_cells']} cells of code(s) {unmapped['unmapped_codes']} and "
                      f"{unmapped['nodata_cells']} cells without data imported as sand (--unmapped sand)")
    resampling = "nearest neighbour (the source pixel containing each cell centre)"
    if opts.majority:
        labels = majority_filter(labels, opts.majority)
        resampling += f"; then a {opts.majority} x {opts.majority} majority filter"
    if polys is not None:
        inside = polygon_mask(polys, Transformer.from_crs(pcrs, mcrs, always_xy=True), grid)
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
        targets, labels, lines, fields = point_targets(opts, rcrs, mcrs, epsg, origin, gspec, labels)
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
