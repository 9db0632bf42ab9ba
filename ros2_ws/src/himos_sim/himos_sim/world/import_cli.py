"""``himos maps import``: map files from a classified raster and colony points (issue 27).

    himos maps import --raster site.tif --classes classes.yaml [--targets colonies.geojson]
                      [--area X0,Y0,X1,Y1 | --area polygon.gpkg] --out DIR [options]

What it does and every option's rule: :mod:`himos_sim.world.importer` (one module per input).  Bad input ends with one
``himos maps import: error: <file>: <problem>`` line, exit code 1, and nothing written.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from himos_sim.cli_errors import os_reason

_PROG = "himos maps import"


def _run(args: argparse.Namespace) -> int:
    from himos_sim.world.importer.options import ImportInputError, ImportOptions
    from himos_sim.world.importer.site import import_site, write_site

    opts = ImportOptions(
        raster=Path(args.raster), classes=args.classes, targets=Path(args.targets) if args.targets else None,
        area=args.area, unmapped=args.unmapped, targets_on=args.targets_on, targets_crs=args.targets_crs,
        targets_layer=args.targets_layer, utm=args.utm, allow_coarse=args.allow_coarse, majority=args.majority,
        target_probability=args.target_probability, seed=args.seed, tile=args.tile, name=args.name)
    try:
        site = import_site(opts)
        written = write_site(site, Path(args.out), force=args.force)
    except ImportInputError as exc:
        print(f"{_PROG}: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"{_PROG}: error: cannot write to {args.out}: {os_reason(exc)}", file=sys.stderr)
        return 1
    for line in site.report:
        print(line)
    for line in site.skipped_tiles:
        print(f"tile {line}")
    for m, path in zip(site.maps, written):
        w, r = m.world, m.world.grid.resolution
        kind = "synthetic" if m.synthetic else "from points"
        print(f"wrote {path}: {w.grid.width * r:g} m x {w.grid.height * r:g} m, {w.total_targets} targets ({kind}), "
              f"coral {int(w.coral_region.sum()) * r * r:.1f} m2, origin E {m.earth.easting:.3f} "
              f"N {m.earth.northing:.3f} (EPSG:{m.earth.epsg})")
    print(f"{len(written)} map(s) in {args.out}; fly one with: himos run --planner himos --map {written[0]}")
    return 0


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``import`` on the ``himos maps`` sub-parsers."""
    q = sub.add_parser(
        "import", help="map files from a classified GeoTIFF (or any GDAL raster) and colony points, georeferenced",
        description="Resample a classified raster onto the planners' 0.25 m grid (nearest neighbour: each cell "
                    "takes the pixel containing its centre), map its codes to sand / hard / coral, snap colony "
                    "points to cells (or draw synthetic targets), and write map files with an earth block "
                    "(EPSG, easting and northing of the origin). Bad input: one line, nothing written.")
    q.add_argument("--raster", required=True, metavar="TIF", help="classified raster: one band of integer codes")
    q.add_argument("--classes", required=True, metavar="YAML",
                   help="codes to classes: a YAML file or inline, e.g. '{10: coral, 20: hard, 30: hard, 40: sand}' "
                        "or '{coral: [10], hard: [20, 30], sand: [40]}'")
    q.add_argument("--targets", default=None, metavar="POINTS",
                   help="coral colony points: CSV (x,y / easting,northing / lon,lat columns), GeoJSON, GeoPackage, "
                        "Shapefile (default: synthetic targets per coral cell)")
    q.add_argument("--area", default=None, metavar="X0,Y0,X1,Y1|POLYGONS",
                   help="a window in the raster's CRS, or a polygon file (cells outside its polygons become sand); "
                        "default: the whole raster")
    q.add_argument("--out", required=True, metavar="DIR", help="folder for the map files")
    q.add_argument("--name", default=None, help="map name (default: the raster's file stem)")
    q.add_argument("--unmapped", choices=("sand",), default=None,
                   help="import codes missing from --classes, and nodata, as sand (default: an error)")
    q.add_argument("--targets-on", choices=("coral", "hard", "any"), default="coral",
                   help="which points become targets: on coral cells (default), on hard substrate, or any "
                        "(a sand cell under a point becomes coral)")
    q.add_argument("--targets-crs", default=None, metavar="CRS",
                   help="CRS of the points, e.g. EPSG:4326 (default: the file's; a CSV's lon/lat is EPSG:4326, "
                        "its x/y the raster's)")
    q.add_argument("--targets-layer", default=None, metavar="LAYER", help="layer of a multi-layer points file")
    q.add_argument("--utm", nargs="?", const="auto", default=None, metavar="EPSG",
                   help="lay the map in a UTM zone: the area's own (no value) or the EPSG code given; "
                        "needed for a raster in a geographic CRS")
    q.add_argument("--allow-coarse", action="store_true", help="accept pixels coarser than 2 m")
    q.add_argument("--majority", type=int, default=0, metavar="K",
                   help="after resampling, a K x K majority filter (odd K >= 3; for coarse rasters)")
    q.add_argument("--target-probability", type=float, default=0.15, metavar="P",
                   help="synthetic targets: each coral cell is a target with this probability (default 0.15)")
    q.add_argument("--seed", type=int, default=0, help="seed of the synthetic targets (default 0)")
    q.add_argument("--tile", type=float, default=0.0, metavar="M",
                   help="cut the site into an even grid of sub-maps at most M m on a side (e.g. 50, as the "
                        "paper's); default: one map (the planners take any rectangle)")
    q.add_argument("--force", action="store_true", help="overwrite existing map files in --out")
    q.set_defaults(func=_run)
    return q
