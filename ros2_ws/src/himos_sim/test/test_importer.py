"""``himos maps import`` (issue 27): real GeoTIFFs and vector files built here with rasterio and
pyogrio, labels checked cell by cell against hand computations, target snapping, and every bad
input ending with one line that names the file, with nothing written."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

rasterio = pytest.importorskip("rasterio", reason="rasterio is not installed (run `make setup`)")
pyogrio = pytest.importorskip("pyogrio", reason="pyogrio is not installed (run `make setup`)")
pytest.importorskip("pyproj", reason="pyproj is not installed (run `make setup`)")

from rasterio.transform import from_origin  # noqa: E402

from himos_core.world.grid import GridSpec  # noqa: E402
from himos_core.world.map_io import instantiate_targets, load_map  # noqa: E402
from himos_sim.cli import main as himos  # noqa: E402
from himos_sim.world import example_site as ex  # noqa: E402
from himos_sim.world.importer.options import CLASS_IDS, ImportInputError, ImportOptions, parse_classes  # noqa: E402
from himos_sim.world.importer.points import snap_targets  # noqa: E402
from himos_sim.world.importer.raster import majority_filter, nearest_indices  # noqa: E402
from himos_sim.world.importer.site import import_site, tile_bounds  # noqa: E402

# six class codes, as a benthic classification has them
SIX = "{10: coral, 20: hard, 30: hard, 40: sand, 50: sand, 60: hard}"


def geotiff(path, codes_north_first, left, top, pixel, crs="EPSG:32755", nodata=None, dtype="uint8", count=1):
    """A GeoTIFF of ``codes`` (row 0 = north), pixel ``pixel`` (a number, or (x, y))."""
    px, py = (pixel, pixel) if np.isscalar(pixel) else pixel
    codes = np.asarray(codes_north_first)
    kw = {"crs": crs} if crs else {}
    with rasterio.open(path, "w", driver="GTiff", width=codes.shape[1], height=codes.shape[0], count=count,
                       dtype=dtype, transform=from_origin(left, top, px, py), nodata=nodata, **kw) as dst:
        for b in range(1, count + 1):
            dst.write(codes.astype(dtype), b)
    return path


def point_file(path, xy, crs, driver, geometry_type="Point", wkb=None):
    geoms = np.array(wkb if wkb is not None else [ex.point_wkb(x, y) for x, y in xy], dtype=object)
    pyogrio.raw.write(path, geoms, [np.arange(len(geoms), dtype=np.int32)], ["id"], driver=driver,
                      geometry_type=geometry_type, crs=crs)
    return path


def polygon_wkb(ring):
    import struct

    return struct.pack("<BII", 1, 3, 1) + struct.pack("<I", len(ring)) + b"".join(struct.pack("<dd", *p) for p in ring)


def run_import(capsys, *args):
    """``himos maps import ARGS``; a tiny map without --targets draws a target on every coral cell."""
    if "--targets" not in args and "--target-probability" not in args:
        args = (*args, "--target-probability", "1")
    rc = himos(["maps", "import", *map(str, args)])
    out, err = capsys.readouterr()
    return rc, out, err


# --- resampling: labels cell by cell against a hand computation -----------------------------------------

# 4 x 3 pixels of 0.5 m, codes north row first; classes: 10 coral (2), 20/30/60 hard (1), 40/50 sand (0)
R1 = [[10, 20, 30, 40],
      [50, 60, 10, 20],
      [30, 40, 50, 60]]
R1_LEFT, R1_TOP = 500000.0, 8000001.5


def test_labels_cell_by_cell_half_metre_pixels(tmp_path, capsys):
    tif = geotiff(tmp_path / "r1.tif", R1, R1_LEFT, R1_TOP, 0.5)
    rc, out, err = run_import(capsys, "--raster", tif, "--classes", SIX, "--out", tmp_path / "m")
    assert rc == 0, err
    w = load_map(tmp_path / "m" / "r1.yaml")
    # each 0.5 m pixel is 2 x 2 cells of 0.25 m; grid row 0 is the south edge (the raster's last row)
    hand = [[1, 1, 0, 0, 0, 0, 1, 1],     # raster row 2: 30 40 50 60 -> hard sand sand hard
            [1, 1, 0, 0, 0, 0, 1, 1],
            [0, 0, 1, 1, 2, 2, 1, 1],     # raster row 1: 50 60 10 20 -> sand hard coral hard
            [0, 0, 1, 1, 2, 2, 1, 1],
            [2, 2, 1, 1, 1, 1, 0, 0],     # raster row 0: 10 20 30 40 -> coral hard hard sand
            [2, 2, 1, 1, 1, 1, 0, 0]]
    labels = w.substrate.astype(int) + w.coral_region.astype(int)
    assert labels.tolist() == hand
    assert w.grid.shape == (6, 8) and (w.grid.origin_x, w.grid.origin_y) == (0.0, 0.0)
    e = w.meta["earth"]
    assert (e.epsg, e.easting, e.northing) == (32755, 500000.0, 8000000.0)
    assert w.meta["targets_synthetic"] and w.meta["source"]["targets"] == "synthetic"
    assert "nearest" in w.meta["source"]["resampling"]
    assert "8 x 6 cells" in out and "synthetic" in out


def test_labels_cell_by_cell_non_integer_pixel_ratio(tmp_path, capsys):
    # 0.3 m pixels: cell centres x = 0.125 .. 1.375 fall in pixels 0, 1, 2, 2, 3, 4; the 1.5 m x 0.6 m
    # raster gives 6 x 2 whole cells (the top 0.1 m is narrower than a cell and left out); centre
    # y = 0.125 lies in raster row 1 ((0.6 - 0.125) / 0.3 = 1.58), y = 0.375 in row 0 (0.75)
    codes = [[10, 20, 30, 40, 50],
             [60, 10, 20, 30, 40]]
    tif = geotiff(tmp_path / "r2.tif", codes, 600000.0, 7000000.6, 0.3)
    rc, out, err = run_import(capsys, "--raster", tif, "--classes", SIX, "--out", tmp_path / "m")
    assert rc == 0, err
    w = load_map(tmp_path / "m" / "r2.yaml")
    hand = [[1, 2, 1, 1, 1, 0],           # row 1: 60 10 20 20 30 40
            [2, 1, 1, 1, 0, 0]]           # row 0: 10 20 30 30 40 50
    assert (w.substrate.astype(int) + w.coral_region.astype(int)).tolist() == hand


def test_area_window_labels_and_origin(tmp_path, capsys):
    tif = geotiff(tmp_path / "r1.tif", R1, R1_LEFT, R1_TOP, 0.5)
    rc, out, err = run_import(capsys, "--raster", tif, "--classes", SIX, "--area",
                              "500000.5,8000000.25,500001.75,8000001.5", "--out", tmp_path / "m", "--name", "win")
    assert rc == 0, err
    w = load_map(tmp_path / "m" / "win.yaml")
    # centres x = .625 .875 1.125 1.375 1.625 -> pixel columns 1 1 2 2 3; y = .375 -> row 2,
    # .625 and .875 -> row 1, 1.125 and 1.375 -> row 0
    hand = [[0, 0, 0, 0, 1],
            [1, 1, 2, 2, 1],
            [1, 1, 2, 2, 1],
            [1, 1, 1, 1, 0],
            [1, 1, 1, 1, 0]]
    assert (w.substrate.astype(int) + w.coral_region.astype(int)).tolist() == hand
    e = w.meta["earth"]
    assert (e.easting, e.northing) == (500000.5, 8000000.25)
    assert w.meta["source"]["area"] == [500000.5, 8000000.25, 500001.75, 8000001.5]


def test_nearest_indices_half_open_pixels():
    # pixels [0, 0.5), [0.5, 1.0): a centre on the edge 0.5 belongs to the pixel after it
    assert nearest_indices([0.25, 0.5, 0.75, 0.99], 0.0, 0.5).tolist() == [0, 1, 1, 1]
    # a raster's y axis runs down: pixels (1.5, 1.0], (1.0, 0.5], ...; 1.0 goes to the pixel south of it
    assert nearest_indices([1.4, 1.0, 0.6, 0.1], 1.5, -0.5).tolist() == [0, 1, 1, 2]


def test_majority_filter_by_hand():
    labels = np.array([[0, 0, 0, 0],
                       [0, 2, 0, 0],
                       [0, 0, 1, 1],
                       [0, 1, 1, 1]], dtype=np.uint8)
    # the coral speck (1, 1) has 7 sand of 9 around it; (3, 1) sees 3 sand and 3 hard inside the map
    # and keeps its own hard; (2, 2) sees 5 hard
    assert majority_filter(labels, 3).tolist() == [[0, 0, 0, 0],
                                                    [0, 0, 0, 0],
                                                    [0, 0, 1, 1],
                                                    [0, 1, 1, 1]]
    # a tie of sand and coral that leaves the cell's own hard out goes to coral
    tie = np.array([[0, 0, 2], [0, 1, 2], [0, 2, 2]], dtype=np.uint8)
    assert majority_filter(tie, 3)[1, 1] == 2
    with pytest.raises(ValueError):
        majority_filter(labels, 4)


def test_majority_option_on_a_coarse_raster(tmp_path, capsys):
    # 2.5 m pixels (coarse: needs --allow-coarse) are 10 x 10 cells; a 5 x 5 majority rounds the
    # corner where three blocks of hard meet one of coral: the coral block's corner cell sees 16
    # hard cells of 25 and 9 coral, so it turns hard; its inner cells keep coral
    tif = geotiff(tmp_path / "c.tif", [[20, 20], [20, 10]], 500000.0, 8000005.0, 2.5)
    rc, _, err = run_import(capsys, "--raster", tif, "--classes", SIX, "--out", tmp_path / "m")
    assert rc == 1 and "coarser than 2 m" in err and "--allow-coarse" in err
    rc, _, err = run_import(capsys, "--raster", tif, "--classes", SIX, "--out", tmp_path / "m", "--allow-coarse",
                            "--majority", "5")
    assert rc == 0, err
    w = load_map(tmp_path / "m" / "c.yaml")
    coral = w.coral_region
    plain = np.zeros((20, 20), dtype=bool)
    plain[:10, 10:] = True                  # the south-east block before the filter
    # cell (9, 10) is the coral block's north-west corner: 5 x 5 window = 9 coral, 16 hard
    # by hand: a coral cell keeps coral if its window holds >= 13 coral cells (rows <= 9, columns >= 10
    # inside the window); (9, 10) has 3 x 3, (8, 10) 4 x 3 and (9, 11) 3 x 4, the rest >= 15 or no hard
    assert np.argwhere(plain & ~coral).tolist() == [[8, 10], [9, 10], [9, 11]]
    assert (coral & ~plain).sum() == 0
    assert "5 x 5 majority" in w.meta["source"]["resampling"]


# --- targets ----------------------------------------------------------------------------------------------

def test_snap_targets_by_hand():
    g = GridSpec(width=4, height=2, resolution=0.25)
    labels = np.array([[2, 2, 1, 0],
                       [0, 1, 2, 0]], dtype=np.uint8)          # row 0 south
    pts = np.array([[0.1, 0.1], [0.2, 0.05],                    # both in coral cell (0, 0): one target
                    [0.5, 0.1],                                 # on the edge x = 0.5: cell (0, 2), hard
                    [0.9, 0.1],                                 # sand (0, 3)
                    [0.6, 0.3],                                 # coral (1, 2)
                    [1.2, 0.1], [-0.01, 0.2]])                  # outside
    t, lab, c = snap_targets(pts, g, labels, "coral")
    assert np.argwhere(t).tolist() == [[0, 0], [1, 2]]
    assert c == {"points": 7, "outside": 2, "on_coral": 3, "on_hard": 1, "on_sand": 1, "kept": 3, "cells": 2,
                 "relabelled": 0}
    assert np.array_equal(lab, labels)
    t, lab, c = snap_targets(pts, g, labels, "hard")
    assert np.argwhere(t).tolist() == [[0, 0], [0, 2], [1, 2]] and c["kept"] == 4
    t, lab, c = snap_targets(pts, g, labels, "any")
    assert np.argwhere(t).tolist() == [[0, 0], [0, 2], [0, 3], [1, 2]] and c["relabelled"] == 1
    assert lab[0, 3] == CLASS_IDS["coral"] and (lab != labels).sum() == 1


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    return ex.write_example_site(tmp_path_factory.mktemp("site"))


def _class_ids(codes):
    lut = {10: 2, 20: 1, 30: 1, 40: 0, 50: 0, 60: 1}
    return np.vectorize(lut.get)(codes)


def test_example_site_with_geojson_and_csv_points(site, tmp_path, capsys):
    codes = ex.site_codes()
    pts = ex.colony_points(codes)
    n_coral_pts = len(pts) - 6 - 3 - 2
    rc, out, err = run_import(capsys, "--raster", site["raster"], "--classes", site["classes"], "--targets",
                              site["geojson"], "--out", tmp_path / "a")
    assert rc == 0, err
    assert "reprojected from EPSG:4326 to EPSG:32755 with pyproj" in out
    assert (f"{len(pts)} points" in out and "2 outside the map" in out and f"{n_coral_pts} on coral" in out
            and "6 on hard" in out and "3 on sand" in out and f"kept {n_coral_pts} (--targets-on coral)" in out)
    a = load_map(tmp_path / "a" / "site.yaml")
    # whole raster, 0.5 m pixels: every pixel is a 2 x 2 block of cells
    assert np.array_equal(a.substrate.astype(int) + a.coral_region.astype(int),
                          np.kron(_class_ids(codes), np.ones((2, 2), dtype=int)))
    assert a.grid.shape == (120, 160) and a.total_targets == n_coral_pts
    assert (a.meta["earth"].easting, a.meta["earth"].northing) == (ex.EASTING, ex.NORTHING)
    src = a.meta["source"]
    assert src["targets"] == "points" and src["points"]["outside"] == 2 and not a.meta["targets_synthetic"]
    # each coral point's cell: its 0.25 m cell from the easting / northing it was made at
    want = np.zeros(a.grid.shape, dtype=bool)
    for x, y in pts:
        r, c = int((y - ex.NORTHING) // 0.25), int((x - ex.EASTING) // 0.25)
        if 0 <= r < 120 and 0 <= c < 160 and a.coral_region[r, c]:
            want[r, c] = True
    assert np.array_equal(a.targets, want)

    rc, out, err = run_import(capsys, "--raster", site["raster"], "--classes", site["classes"], "--targets",
                              site["csv"], "--out", tmp_path / "b")
    assert rc == 0, err
    assert "taken in the raster's CRS (EPSG:32755, no reprojection)" in out
    b = load_map(tmp_path / "b" / "site.yaml")
    assert np.array_equal(a.targets, b.targets)

    rc, out, err = run_import(capsys, "--raster", site["raster"], "--classes", site["classes"], "--targets",
                              site["csv"], "--targets-on", "hard", "--out", tmp_path / "c")
    assert rc == 0 and f"kept {n_coral_pts + 6} (--targets-on hard)" in out
    rc, out, err = run_import(capsys, "--raster", site["raster"], "--classes", site["classes"], "--targets",
                              site["csv"], "--targets-on", "any", "--out", tmp_path / "d")
    d = load_map(tmp_path / "d" / "site.yaml")
    assert rc == 0 and d.total_targets == n_coral_pts + 9 and "3 sand cells under a point relabelled coral" in out
    assert d.coral_region.sum() == a.coral_region.sum() + 3


def test_geopackage_points_in_the_map_crs_and_a_polygon_area(site, tmp_path, capsys):
    pts = ex.colony_points(ex.site_codes())
    gpkg = point_file(tmp_path / "col.gpkg", pts, "EPSG:32755", "GPKG")
    # a triangle in lon/lat: cells whose centre lies outside it become sand
    from pyproj import Transformer

    tri_utm = [(ex.EASTING + 2, ex.NORTHING + 2), (ex.EASTING + 38, ex.NORTHING + 2), (ex.EASTING + 2, ex.NORTHING + 28),
               (ex.EASTING + 2, ex.NORTHING + 2)]
    to_ll = Transformer.from_crs("EPSG:32755", "EPSG:4326", always_xy=True)
    tri = [to_ll.transform(x, y) for x, y in tri_utm]
    area = point_file(tmp_path / "area.geojson", None, "EPSG:4326", "GeoJSON", "Polygon", wkb=[polygon_wkb(tri)])
    rc, out, err = run_import(capsys, "--raster", site["raster"], "--classes", site["classes"], "--targets", gpkg,
                              "--area", area, "--out", tmp_path / "m")
    assert rc == 0, err
    assert "CRS from the file (EPSG:32755, no reprojection)" in out and "outside the polygon(s) set to sand" in out
    w = load_map(tmp_path / "m" / "site.yaml")
    # the map is the polygon's bounding box (2 m inside the raster on three sides)
    assert w.grid.shape == (104, 144)
    assert abs(w.meta["earth"].easting - (ex.EASTING + 2)) < 1e-6 and abs(w.meta["earth"].northing - (ex.NORTHING + 2)) < 1e-6
    # above the hypotenuse (x / 36 + y / 26 > 1 in the box's metres) there is no habitat and no target
    r, c = np.nonzero(w.substrate | w.targets)
    xs, ys = (c + 0.5) * 0.25, (r + 0.5) * 0.25
    assert np.all(xs / 36 + ys / 26 <= 1 + 1e-6)


def test_synthetic_targets_and_tiles(site, tmp_path, capsys):
    rc, out, err = run_import(capsys, "--raster", site["raster"], "--classes", site["classes"], "--out", tmp_path / "s",
                              "--target-probability", "0.3", "--seed", "5")
    assert rc == 0, err
    doc = yaml.safe_load((tmp_path / "s" / "site.yaml").read_text())
    assert doc["target_probability"] == 0.3 and doc["seed"] == 5 and doc["source"]["targets"] == "synthetic"
    assert "targets" not in doc and not (tmp_path / "s" / "site_targets.csv").exists()
    w = load_map(tmp_path / "s" / "site.yaml")
    assert np.array_equal(w.targets, instantiate_targets(w.coral_region, 0.3, 5))

    rc, out, err = run_import(capsys, "--raster", site["raster"], "--classes", site["classes"], "--out", tmp_path / "t",
                              "--tile", "20")
    assert rc == 0, err
    assert tile_bounds(160, 80) == [(0, 80), (80, 160)] and tile_bounds(120, 80) == [(0, 60), (60, 120)]
    whole = load_map(tmp_path / "s" / "site.yaml")
    # the site's north-west quarter has no coral (example_site's layout), so that tile is named and not written
    assert not whole.coral_region[60:, :80].any()
    assert "tile site_r1c0 (20 m x 15 m): no targets, not written" in out
    assert not (tmp_path / "t" / "site_r1c0.yaml").exists()
    for i, j in [(0, 0), (0, 1), (1, 1)]:
        t = load_map(tmp_path / "t" / f"site_r{i}c{j}.yaml")
        assert t.grid.shape == (60, 80)
        assert (t.meta["earth"].easting, t.meta["earth"].northing) == (ex.EASTING + 20 * j, ex.NORTHING + 15 * i)
        assert np.array_equal(t.coral_region, whole.coral_region[60 * i:60 * (i + 1), 80 * j:80 * (j + 1)])
        assert f"site_r{i}c{j}.yaml" in out


def test_geographic_raster_needs_utm_and_lands_in_its_zone(tmp_path, capsys):
    # four blocks of 20 x 20 pixels of 5e-6 deg (~0.54 m) near 14.67 S, 145.45 E (UTM zone 55 south)
    block = np.kron(np.array([[10, 20], [40, 30]]), np.ones((20, 20), dtype=int))
    tif = geotiff(tmp_path / "ll.tif", block, 145.45, -14.67, 5e-6, crs="EPSG:4326")
    rc, _, err = run_import(capsys, "--raster", tif, "--classes", SIX, "--out", tmp_path / "m")
    assert rc == 1 and "is geographic" in err and "--utm" in err and not (tmp_path / "m").exists()
    rc, out, err = run_import(capsys, "--raster", tif, "--classes", SIX, "--out", tmp_path / "m", "--utm")
    assert rc == 0, err
    w = load_map(tmp_path / "m" / "ll.yaml")
    assert w.meta["earth"].epsg == 32755 and "laid in EPSG:32755" in out
    # the block each cell centre falls in, found independently with pyproj: away from block edges
    # (1 m) the labels must be the block's class
    from pyproj import Transformer

    back = Transformer.from_crs("EPSG:32755", "EPSG:4326", always_xy=True)
    r, c = np.mgrid[0:w.grid.height, 0:w.grid.width]
    lon, lat = back.transform(w.meta["earth"].easting + (c + 0.5) * 0.25, w.meta["earth"].northing + (r + 0.5) * 0.25)
    col, row = (lon - 145.45) / 5e-6, (-14.67 - lat) / 5e-6
    far = (np.abs(col - 20) > 2) & (np.abs(row - 20) > 2) & (col > 2) & (col < 38) & (row > 2) & (row < 38)
    want = np.where(row < 20, np.where(col < 20, 2, 1), np.where(col < 20, 0, 1))
    labels = w.substrate.astype(int) + w.coral_region.astype(int)
    assert far.sum() > 0.5 * far.size and np.array_equal(labels[far], want[far])


# --- bad input: one line naming the file, nothing written ------------------------------------------------

def _bad_inputs(tmp_path, site):
    tif = geotiff(tmp_path / "r1.tif", R1, R1_LEFT, R1_TOP, 0.5)
    nocrs = geotiff(tmp_path / "nocrs.tif", R1, R1_LEFT, R1_TOP, 0.5, crs=None)
    ll = geotiff(tmp_path / "ll.tif", R1, 145.45, -14.67, 5e-6, crs="EPSG:4326")
    coarse = geotiff(tmp_path / "coarse.tif", R1, R1_LEFT, R1_TOP, 3.0)
    odd = geotiff(tmp_path / "odd.tif", [[10, 20, 70, 40]], R1_LEFT, R1_TOP, 0.5)
    nocoral = geotiff(tmp_path / "nocoral.tif", [[20, 30], [40, 50]], R1_LEFT, R1_TOP, 0.5)
    holes = geotiff(tmp_path / "holes.tif", [[10, 0], [20, 30]], R1_LEFT, R1_TOP, 0.5, nodata=0)
    bands = geotiff(tmp_path / "bands.tif", R1, R1_LEFT, R1_TOP, 0.5, count=3)
    floats = geotiff(tmp_path / "floats.tif", [[10.0, 20.5]], R1_LEFT, R1_TOP, 0.5, dtype="float32")
    (tmp_path / "notraster.tif").write_text("hello")
    lines = point_file(tmp_path / "line.geojson", None, "EPSG:32755", "GeoJSON", "LineString",
                       wkb=[__import__("struct").pack("<BII4d", 1, 2, 2, 0, 0, 1, 1)])
    far_pts = tmp_path / "far.csv"
    far_pts.write_text("x,y\n100.0,100.0\n")
    bad_csv = tmp_path / "bad.csv"
    bad_csv.write_text("easting,northing\n500000.2,eight\n")
    nocol = tmp_path / "nocol.csv"
    nocol.write_text("a,b\n1,2\n")
    (tmp_path / "classes_bad.yaml").write_text("{10: reef}\n")
    out = tmp_path / "out"
    return out, [
        # item 3 of the issue
        (["--raster", nocrs, "--classes", SIX], nocrs, "has no CRS"),
        (["--raster", ll, "--classes", SIX], ll, "is geographic (degrees); pass --utm"),
        (["--raster", coarse, "--classes", SIX], coarse, "resolution 3 m is coarser than 2 m"),
        (["--raster", odd, "--classes", SIX], odd, "code(s) 70 (4 cells) have no class in --classes"),
        (["--raster", tif, "--classes", SIX, "--area", "600000,8000000,600010,8000010"], tif, "lies outside the raster"),
        (["--raster", tif, "--classes", SIX, "--area", "500001,8000000,500003,8000001"], tif, "extends beyond the raster"),
        (["--raster", nocoral, "--classes", SIX], nocoral, "no cell of the raster is coral"),
        (["--raster", tif, "--classes", "{20: hard, 40: sand}"], "--classes", "no code is mapped to coral"),
        # the rest
        (["--raster", holes, "--classes", SIX], holes, "cells of the area have no data"),
        (["--raster", bands, "--classes", SIX], bands, "has 3 bands"),
        (["--raster", floats, "--classes", SIX], floats, "is not an integer class code"),
        (["--raster", tmp_path / "notraster.tif", "--classes", SIX], tmp_path / "notraster.tif", "not a raster"),
        (["--raster", tmp_path / "none.tif", "--classes", SIX], tmp_path / "none.tif", "does not exist"),
        (["--raster", tif, "--classes", tmp_path / "classes_bad.yaml"], tmp_path / "classes_bad.yaml",
         "maps to 'reef'; classes are sand, hard, coral"),
        (["--raster", tif, "--classes", "{coral: [10], hard: [10, 20]}"], "--classes", "mapped both"),
        (["--raster", tif, "--classes", SIX, "--targets", lines], lines, "is a LineString; targets must be points"),
        (["--raster", tif, "--classes", SIX, "--targets", far_pts], far_pts, "none of its 1 points lies on coral"),
        (["--raster", tif, "--classes", SIX, "--targets", bad_csv], bad_csv, "line 2: expected numbers"),
        (["--raster", tif, "--classes", SIX, "--targets", nocol], nocol, "no coordinate columns"),
        (["--raster", tif, "--classes", SIX, "--targets", tmp_path / "gone.geojson"], tmp_path / "gone.geojson",
         "does not exist"),
        (["--raster", tif, "--classes", SIX, "--area", "1,2,3"], "1,2,3", "the area file does not exist"),
        (["--raster", tif, "--classes", SIX, "--area", "5,5,1,1"], "--area", "empty window"),
        (["--raster", tif, "--classes", SIX, "--utm", "4326"], "--utm 4326", "not a projected CRS"),
        (["--raster", tif, "--classes", SIX, "--majority", "4"], "--majority", "odd number"),
    ]


def test_every_bad_input_is_one_line_naming_the_file_and_nothing_is_written(site, tmp_path, capsys):
    out, cases = _bad_inputs(tmp_path, site)
    for args, named, fragment in cases:
        rc, stdout, err = run_import(capsys, *args, "--out", out)
        assert rc == 1, (args, stdout, err)
        assert err.count("\n") == 1 and err.startswith("himos maps import: error: "), err
        assert str(named) in err and fragment in err, (fragment, err)
        assert not out.exists(), (args, list(out.iterdir()))
        assert not list(tmp_path.glob(".himos-import-*")), "a temporary folder was left behind"


def test_unmapped_codes_as_sand_are_reported(tmp_path, capsys):
    odd = geotiff(tmp_path / "odd.tif", [[10, 70], [0, 20]], R1_LEFT, R1_TOP, 0.5, nodata=0)
    rc, out, err = run_import(capsys, "--raster", odd, "--classes", SIX, "--out", tmp_path / "m", "--unmapped", "sand")
    assert rc == 0, err
    assert "4 cells of code(s) [70] and 4 cells without data imported as sand" in out
    w = load_map(tmp_path / "m" / "odd.yaml")
    assert (w.substrate.astype(int) + w.coral_region.astype(int)).tolist() == [[0, 0, 1, 1], [0, 0, 1, 1],
                                                                                [2, 2, 0, 0], [2, 2, 0, 0]]


def test_existing_output_needs_force(site, tmp_path, capsys):
    args = ["--raster", site["raster"], "--classes", site["classes"], "--out", tmp_path / "m"]
    assert run_import(capsys, *args)[0] == 0
    before = (tmp_path / "m" / "site.yaml").read_bytes()
    rc, _, err = run_import(capsys, *args, "--seed", "3")
    assert rc == 1 and "site.yaml exists; pass --force" in err
    assert (tmp_path / "m" / "site.yaml").read_bytes() == before
    assert run_import(capsys, *args, "--seed", "3", "--force")[0] == 0
    assert yaml.safe_load((tmp_path / "m" / "site.yaml").read_text())["seed"] == 3


def test_classes_forms_agree(tmp_path):
    a, _ = parse_classes("{10: coral, 20: hard, 40: sand}")
    b, _ = parse_classes("{coral: 10, hard: [20], sand: [40]}")
    f = tmp_path / "c.yaml"
    f.write_text("10: coral\n'20': hard\n40: sand\n")
    c, where = parse_classes(str(f))
    assert a == b == c == {10: "coral", 20: "hard", 40: "sand"} and where == str(f)


def test_import_site_writes_nothing_itself(site, tmp_path):
    before = sorted(p.name for p in tmp_path.iterdir())
    got = import_site(ImportOptions(raster=site["raster"], classes=str(site["classes"])))
    assert len(got.maps) == 1 and sorted(p.name for p in tmp_path.iterdir()) == before
    with pytest.raises(ImportInputError):
        import_site(ImportOptions(raster=site["raster"], classes=str(site["classes"]), targets_on="all"))


# --- list and preview -------------------------------------------------------------------------------------

def test_list_and_preview_show_imported_maps_with_statistics_and_georeference(site, tmp_path, capsys):
    assert run_import(capsys, "--raster", site["raster"], "--classes", site["classes"], "--targets", site["csv"],
                      "--out", tmp_path / "m")[0] == 0
    (tmp_path / "m" / "notes.yaml").write_text("owner: survey team\n")   # not a map: skipped
    assert himos(["maps", "list", str(tmp_path / "m")]) == 0
    out = capsys.readouterr().out
    w = load_map(tmp_path / "m" / "site.yaml")
    from himos_sim.world.reef_stats import far_share

    row = next(line for line in out.splitlines() if line.startswith("site "))
    assert "40 x 30" in row and f"{w.total_targets}" in row and "points" in row
    assert f"{w.coral_region.sum() * 0.0625:.1f}" in row and f"{100 * far_share(w.substrate):.1f}" in row
    assert "EPSG:32755 E 334000.00 N 8376000.00" in row
    assert himos(["maps", "list", str(tmp_path / "nothing")]) == 1
    assert "does not exist" in capsys.readouterr().err
    png = tmp_path / "p.png"
    assert himos(["maps", "preview", str(tmp_path / "m" / "site.yaml"), "--out", str(png)]) == 0
    assert png.stat().st_size > 10_000
    from himos_sim.world.suite_cli import site_line

    assert site_line(w) == "targets points; EPSG:32755 E 334000.00 N 8376000.00"


def test_example_site_files_are_deterministic(tmp_path):
    a = ex.write_example_site(tmp_path / "a")
    b = ex.write_example_site(tmp_path / "b")
    with rasterio.open(a["raster"]) as ra, rasterio.open(b["raster"]) as rb:
        assert np.array_equal(ra.read(1), rb.read(1)) and ra.crs.to_epsg() == 32755
        assert sorted(np.unique(ra.read(1)).tolist()) == [10, 20, 30, 40, 50, 60]
    assert a["csv"].read_text() == b["csv"].read_text()
    ga, gb = json.loads(a["geojson"].read_text()), json.loads(b["geojson"].read_text())
    assert ga["features"] == gb["features"] and len(ga["features"]) == len(ex.colony_points(ex.site_codes()))
    assert math.isclose(ga["features"][0]["geometry"]["coordinates"][0], 145.45, abs_tol=0.05)


def test_points_without_a_crs_and_multi_layer_files(tmp_path, capsys):
    tif = geotiff(tmp_path / "r1.tif", R1, R1_LEFT, R1_TOP, 0.5)
    xy = [(R1_LEFT + 0.1, R1_TOP - 0.1), (R1_LEFT + 1.1, R1_TOP - 0.6)]     # on the two coral pixels
    shp = point_file(tmp_path / "nocrs.shp", xy, None, "ESRI Shapefile")
    rc, _, err = run_import(capsys, "--raster", tif, "--classes", SIX, "--targets", shp, "--out", tmp_path / "m")
    assert rc == 1 and f"{shp}: the points file has no CRS" in err and not (tmp_path / "m").exists()
    rc, out, err = run_import(capsys, "--raster", tif, "--classes", SIX, "--targets", shp, "--targets-crs",
                              "EPSG:32755", "--out", tmp_path / "m")
    assert rc == 0 and "CRS from --targets-crs" in out and load_map(tmp_path / "m" / "r1.yaml").total_targets == 2
    gpkg = tmp_path / "two.gpkg"
    geoms = np.array([ex.point_wkb(x, y) for x, y in xy], dtype=object)
    for layer in ("colonies", "transect"):
        pyogrio.raw.write(gpkg, geoms, [np.arange(2, dtype=np.int32)], ["id"], driver="GPKG", layer=layer,
                          geometry_type="Point", crs="EPSG:32755", append=layer == "transect")
    rc, _, err = run_import(capsys, "--raster", tif, "--classes", SIX, "--targets", gpkg, "--out", tmp_path / "n")
    assert rc == 1 and "has 2 layers (colonies, transect); choose one with --targets-layer" in err
    rc, _, err = run_import(capsys, "--raster", tif, "--classes", SIX, "--targets", gpkg, "--targets-layer",
                            "transect", "--out", tmp_path / "n")
    assert rc == 0, err


def test_a_raster_in_feet_needs_utm(tmp_path, capsys):
    # NAD83 / New York Long Island (EPSG:2263, US survey feet): 10 x 10 pixels of 2 ft (0.61 m)
    codes = np.kron(np.array([[10, 20], [40, 30]]), np.ones((5, 5), dtype=int))
    tif = geotiff(tmp_path / "ft.tif", codes, 1000000.0, 200020.0, 2.0, crs="EPSG:2263")
    rc, _, err = run_import(capsys, "--raster", tif, "--classes", SIX, "--out", tmp_path / "m")
    assert rc == 1 and "has units of US survey foot, not metres" in err
    rc, out, err = run_import(capsys, "--raster", tif, "--classes", SIX, "--out", tmp_path / "m", "--utm")
    assert rc == 0, err
    w = load_map(tmp_path / "m" / "ft.yaml")
    assert w.meta["earth"].epsg == 32618 and "0.61 m" in out           # UTM 18N; 2 ft = 0.6096 m
    assert 20 <= w.grid.width <= 24 and 20 <= w.grid.height <= 24      # 20 ft = 6.1 m, less what the rotation cuts
