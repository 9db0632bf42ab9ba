"""A small survey site as a benthic team would hand it over: the worked example of
docs/survey-site.md and the tests' input for ``himos maps import``.

    python -m himos_sim.world.example_site DIR

writes into DIR:

* ``site.tif``: a classified GeoTIFF, 80 x 60 pixels of 0.5 m (40 m x 30 m) in WGS 84 / UTM zone
  55S (EPSG:32755, the northern Great Barrier Reef), uint8, nodata 0, with six class codes:
  10 live coral, 20 rubble, 30 rock, 40 sand, 50 seagrass, 60 turf algae.  The layout is a
  generated reef (:func:`himos_sim.world.reef_generator.generate_reef`, seed 7) at 0.5 m, its
  hard substrate split into rubble / rock / algae and its sand into sand / seagrass by smooth
  noise fields;
* ``classes.yaml``: those codes mapped to the map contract's classes (coral; rubble, rock and
  algae as hard substrate; sand and seagrass as sand);
* ``colonies.geojson`` (WGS 84 lon/lat, as GeoJSON is) and ``colonies.csv`` (easting, northing in
  EPSG:32755): the same coral colony points.  A colony lies on about a third of the coral pixels,
  and a few annotations lie elsewhere, as real ones do: 6 on hard substrate that is not coral, 3
  on sand and 2 outside the raster.  Every point is at least 0.05 m from a 0.25 m cell edge of
  the map grid, so its cell does not depend on rounding in the reprojection.

Deterministic: the same files (bytes of the raster's pixels, coordinates of the points) on every
run.
"""
from __future__ import annotations

import struct
import sys
from pathlib import Path

import numpy as np
from scipy import ndimage

__all__ = ["EPSG", "EASTING", "NORTHING", "PIXEL", "CODES", "CLASSES_YAML", "site_codes", "colony_points",
           "write_example_site"]

EPSG = 32755
#: South-west corner of the raster (the map origin when the whole raster is imported) [m].
EASTING, NORTHING = 334000.0, 8376000.0
PIXEL = 0.5
WIDTH, HEIGHT = 80, 60
CODES = {"coral": 10, "rubble": 20, "rock": 30, "sand": 40, "seagrass": 50, "algae": 60}
CLASSES_YAML = """\
# raster code: class of the map contract (sand / hard / coral)
10: coral     # live coral
20: hard      # rubble
30: hard      # rock
40: sand      # sand
50: sand      # seagrass (soft bottom: no coral settles there)
60: hard      # turf algae on rock
"""


def site_codes() -> np.ndarray:
    """The raster's class codes, ``[row, col]`` with row 0 at the south edge (HEIGHT x WIDTH)."""
    from himos_sim.world.reef_generator import generate_reef

    world = generate_reef(7, "easy", WIDTH * PIXEL, resolution=PIXEL)
    hard, coral = world.substrate[:HEIGHT, :WIDTH], world.coral_region[:HEIGHT, :WIDTH]
    rng = np.random.default_rng(2027)
    field = ndimage.gaussian_filter(rng.standard_normal((HEIGHT, WIDTH)), 4.0)
    grass = ndimage.gaussian_filter(rng.standard_normal((HEIGHT, WIDTH)), 6.0)
    codes = np.where(grass > np.quantile(grass, 0.7), CODES["seagrass"], CODES["sand"]).astype(np.uint8)
    lo, hi = np.quantile(field[hard], [0.35, 0.75]) if hard.any() else (0.0, 0.0)
    codes[hard] = np.where(field[hard] < lo, CODES["rubble"], np.where(field[hard] < hi, CODES["rock"], CODES["algae"]))
    codes[coral] = CODES["coral"]
    return codes


def _cell_point(rng: np.random.Generator, row: int, col: int) -> tuple[float, float]:
    """A point in 0.5 m pixel (row, col), at a 0.25 m cell's centre within +-0.07 m."""
    sub = rng.integers(0, 2, size=2)
    x = EASTING + col * PIXEL + (sub[0] + 0.5) * 0.25 + rng.uniform(-0.07, 0.07)
    y = NORTHING + row * PIXEL + (sub[1] + 0.5) * 0.25 + rng.uniform(-0.07, 0.07)
    return float(x), float(y)


def colony_points(codes: np.ndarray) -> np.ndarray:
    """Colony points (easting, northing) [m] for the codes of :func:`site_codes` (module docstring)."""
    rng = np.random.default_rng(27)
    pts = []
    coral = np.argwhere(codes == CODES["coral"])
    for r, c in coral[rng.random(len(coral)) < 0.33]:
        pts.append(_cell_point(rng, int(r), int(c)))
    hard = np.argwhere(np.isin(codes, [CODES["rubble"], CODES["rock"], CODES["algae"]]))
    for r, c in hard[rng.choice(len(hard), 6, replace=False)]:
        pts.append(_cell_point(rng, int(r), int(c)))
    sand = np.argwhere(np.isin(codes, [CODES["sand"], CODES["seagrass"]]))
    for r, c in sand[rng.choice(len(sand), 3, replace=False)]:
        pts.append(_cell_point(rng, int(r), int(c)))
    pts += [(EASTING - 3.1, NORTHING + 10.05), (EASTING + WIDTH * PIXEL + 5.3, NORTHING + 2.2)]
    return np.array(pts)


def point_wkb(x: float, y: float) -> bytes:
    """A 2-D WKB point (little endian), as vector files store geometries."""
    return struct.pack("<BIdd", 1, 1, x, y)


def write_example_site(out: str | Path) -> dict[str, Path]:
    """Write the example site's files into ``out`` (created); returns them by role
    (``raster``, ``classes``, ``geojson``, ``csv``)."""
    import pyogrio
    import rasterio
    from pyproj import Transformer
    from rasterio.transform import from_origin

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    codes = site_codes()
    files = {"raster": out / "site.tif", "classes": out / "classes.yaml", "geojson": out / "colonies.geojson",
             "csv": out / "colonies.csv"}
    transform = from_origin(EASTING, NORTHING + HEIGHT * PIXEL, PIXEL, PIXEL)
    with rasterio.open(files["raster"], "w", driver="GTiff", width=WIDTH, height=HEIGHT, count=1, dtype="uint8",
                       crs=f"EPSG:{EPSG}", transform=transform, nodata=0) as dst:
        dst.write(codes[::-1], 1)           # raster row 0 is the north edge
    files["classes"].write_text(CLASSES_YAML)
    pts = colony_points(codes)
    with open(files["csv"], "w") as fh:
        fh.write("id,easting,northing,annotator\n")
        for k, (x, y) in enumerate(pts):
            fh.write(f"{k},{x:.3f},{y:.3f},diver\n")
    lon, lat = Transformer.from_crs(f"EPSG:{EPSG}", "EPSG:4326", always_xy=True).transform(pts[:, 0], pts[:, 1])
    geoms = np.array([point_wkb(a, b) for a, b in zip(lon, lat)], dtype=object)
    if files["geojson"].exists():
        files["geojson"].unlink()            # GDAL's GeoJSON driver does not overwrite
    pyogrio.raw.write(files["geojson"], geoms, [np.arange(len(pts), dtype=np.int32)], ["id"], driver="GeoJSON",
                      geometry_type="Point", crs="EPSG:4326")
    return files


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print("usage: python -m himos_sim.world.example_site DIR", file=sys.stderr)
        sys.exit(2)
    for role, path in write_example_site(sys.argv[1]).items():
        print(f"{role:8s} {path}")
