"""Map files: round trip, conventions, and one clear line for every broken file."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from himos_core.world.grid import GridSpec, SeabedWorld
from himos_core.world.map_io import EarthAnchor, MapError, load_map, save_map


def _world() -> SeabedWorld:
    g = GridSpec(width=8, height=6, resolution=0.25, origin_x=10.0, origin_y=-2.0)
    s = np.zeros(g.shape, dtype=bool)
    s[0, :4] = True   # south-west strip is hard
    coral = np.zeros(g.shape, dtype=bool)
    coral[0, :2] = True
    t = np.zeros(g.shape, dtype=bool)
    t[0, 1] = True
    return SeabedWorld(g, s, t, coral_region=coral, name="tiny")


def test_round_trip_and_orientation(tmp_path):
    w = _world()
    path = save_map(w, tmp_path / "tiny.yaml")
    back = load_map(path)
    assert back.grid == w.grid
    assert np.array_equal(back.substrate, w.substrate) and np.array_equal(back.targets, w.targets)
    assert np.array_equal(back.coral_region, w.coral_region)
    # The image's row 0 is the north edge: grid row 0 (south) is the image's last row.
    pixels = np.asarray(Image.open(tmp_path / "tiny.png"))
    assert pixels[-1, 0] == 2 and pixels[0, 0] == 0 and pixels[-1, 3] == 1


def test_merged_labels_and_probabilistic_targets(tmp_path):
    img = np.array([[0, 3, 4], [1, 2, 2]], dtype=np.uint8)
    Image.fromarray(img).save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text(
        "image: m.png\nresolution: 0.25\norigin: [0.0, 0.0, 0.0]\n"
        "labels: {sand: 0, hard: [1, 3, 4], coral: 2}\ntarget_probability: 1.0\nseed: 3\n"
        "mode: trinary\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n"
    )
    w = load_map(tmp_path / "m.yaml")
    # grid row 0 = image row 1
    assert w.substrate.tolist() == [[True, True, True], [False, True, True]]
    assert w.targets.tolist() == [[False, True, True], [False, False, False]]
    assert w.total_targets == 2


def _write(tmp_path, yaml_text: str, image=None, targets: str | None = None):
    if image is None:
        image = np.array([[0, 1], [1, 2]], dtype=np.uint8)
    if isinstance(image, np.ndarray):
        Image.fromarray(image).save(tmp_path / "r.png")
    if targets is not None:
        (tmp_path / "t.csv").write_text(targets)
    path = tmp_path / "r.yaml"
    path.write_text(yaml_text)
    return path


GOOD = "image: r.png\nresolution: 0.25\norigin: [0.0, 0.0, 0.0]\nlabels: {sand: 0, hard: 1, coral: 2}\n"


@pytest.mark.parametrize(
    "yaml_text, image, targets, fragment",
    [
        (GOOD.replace("r.png", "absent.png") + "target_probability: 0.4\n", None, None, "does not exist"),
        (GOOD + "target_probability: 0.4\n", "garbage", None, "cannot read image"),
        (GOOD + "target_probability: 0.4\n", np.array([[0, 7], [1, 2]], dtype=np.uint8), None,
         "pixel value(s) [7] that no label names"),
        (GOOD + "targets: t.csv\n", None, "x_m,y_m\n5.0,5.0\n", "lies outside the map"),
        (GOOD + "targets: t.csv\n", None, "x_m,y_m\n0.1,0.4\n", "lies on sand"),
        (GOOD + "targets: t.csv\n", None, "x,y\n0.1,0.1\n", "header 'x_m,y_m'"),
        (GOOD + "targets: t.csv\n", None, "x_m,y_m\nabc,0.1\n", "expected two numbers"),
        (GOOD.replace("0.25", "0.5") + "target_probability: 0.4\n", None, None, "resolution 0.5 m/cell is not supported"),
        (GOOD.replace("0.25", "-1") + "target_probability: 0.4\n", None, None, "'resolution' must be positive"),
        (GOOD.replace("0.25", "fine") + "target_probability: 0.4\n", None, None, "'resolution' must be a finite number"),
        (GOOD.replace("[0.0, 0.0, 0.0]", "[0.0, zero, 0.0]") + "target_probability: 0.4\n", None, None,
         "'origin' must be a finite number"),
        (GOOD.replace("[0.0, 0.0, 0.0]", "[0.0, 0.0]") + "target_probability: 0.4\n", None, None, "must be [x, y, yaw]"),
        (GOOD.replace("[0.0, 0.0, 0.0]", "[0.0, 0.0, 0.5]") + "target_probability: 0.4\n", None, None, "rotated maps"),
        (GOOD + "target_probability: high\n", None, None, "'target_probability' must be a finite number"),
        (GOOD + "target_probability: 1.5\n", None, None, "must be in [0, 1]"),
        (GOOD + "target_probability: 0.4\nseed: -2\n", None, None, "'seed' must be a non-negative integer"),
        (GOOD, None, None, "give either 'targets' or 'target_probability'"),
        (GOOD + "target_probability: 0.4\ncolour: red\n", None, None, "unknown key 'colour'"),
        (GOOD.replace("labels: {sand: 0, hard: 1, coral: 2}", "labels: {sand: 0, hard: 1}") + "target_probability: 0.4\n",
         None, None, "lacks the class 'coral'"),
        (GOOD.replace("hard: 1,", "hard: 0,") + "target_probability: 0.4\n", None, None, "labelled both"),
        (GOOD.replace("resolution: 0.25\n", "") + "target_probability: 0.4\n", None, None, "missing key 'resolution'"),
        (GOOD + "target_probability: 0.4\nearth: 32755\n", None, None, "'earth' must be a mapping"),
        (GOOD + "target_probability: 0.4\nearth: {epsg: 32755, easting: 1.0}\n", None, None, "'earth' lacks 'northing'"),
        (GOOD + "target_probability: 0.4\nearth: {epsg: 32755, easting: 1.0, northing: 2.0, zone: 55}\n", None, None,
         "unknown key 'earth.zone'"),
        (GOOD + "target_probability: 0.4\nearth: {epsg: UTM55S, easting: 1.0, northing: 2.0}\n", None, None,
         "'earth.epsg' must be a positive integer"),
        (GOOD + "target_probability: 0.4\nearth: {epsg: 32755, easting: east, northing: 2.0}\n", None, None,
         "'earth.easting' must be a finite number"),
        (GOOD + "target_probability: 0.4\nsource: site.tif\n", None, None, "'source' must be a mapping"),
        ("image: [r.png\n", None, None, "not valid YAML"),
        ("- 1\n- 2\n", None, None, "must be a YAML mapping"),
    ],
)
def test_bad_map_files_fail_with_one_clear_line(tmp_path, yaml_text, image, targets, fragment):
    if isinstance(image, str):
        (tmp_path / "r.png").write_text("not a png")
        image = False
    path = _write(tmp_path, yaml_text, image=image, targets=targets)
    with pytest.raises(MapError) as err:
        load_map(path)
    msg = str(err.value)
    assert fragment in msg, msg
    assert str(path) in msg and "\n" not in msg


def test_missing_map_file(tmp_path):
    with pytest.raises(MapError, match="cannot read map file"):
        load_map(tmp_path / "none.yaml")


def test_rgb_image_rejected(tmp_path):
    Image.fromarray(np.zeros((2, 2, 3), dtype=np.uint8)).save(tmp_path / "r.png")
    path = _write(tmp_path, GOOD + "target_probability: 0.4\n", image=False)
    with pytest.raises(MapError, match="must be 8-bit grayscale"):
        load_map(path)


# Nav2 map_server's map YAML (nav2_map_server map_io, LoadParameters): these keys are required,
# ``mode`` is optional and one of three.
MAP_SERVER_REQUIRED = {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"}
MAP_SERVER_MODES = {"trinary", "scale", "raw"}


def map_server_raw_grid(yaml_path):
    """What map_server publishes for a ``mode: raw`` map: the pixel values, image row 0 at the top
    (largest y), i.e. OccupancyGrid row 0 is the image's last row."""
    import yaml

    doc = yaml.safe_load(yaml_path.read_text())
    pixels = np.asarray(Image.open(yaml_path.parent / doc["image"]))
    return doc, pixels[::-1].astype(np.int16)


def test_every_shipped_map_loads_in_nav2_map_server():
    from himos_core.world.catalogue import ALL_MAPS, suite_map_path

    for entry in ALL_MAPS:
        path = suite_map_path(entry.name)
        doc, occupancy = map_server_raw_grid(path)
        assert MAP_SERVER_REQUIRED <= set(doc), (entry.name, MAP_SERVER_REQUIRED - set(doc))
        assert doc.get("mode", "trinary") in MAP_SERVER_MODES and doc["mode"] == "raw"
        assert doc["negate"] in (0, 1) and 0.0 <= doc["free_thresh"] < doc["occupied_thresh"] <= 1.0
        assert len(doc["origin"]) == 3 and doc["resolution"] > 0
        assert Image.open(path.parent / doc["image"]).mode == "L"         # 8-bit grayscale
        assert occupancy.min() >= 0 and occupancy.max() <= 100            # valid OccupancyGrid values
        world = load_map(path)
        labels = np.where(world.coral_region, 2, np.where(world.substrate, 1, 0))
        assert np.array_equal(occupancy, labels), entry.name               # same cells, same orientation


def test_saved_maps_carry_the_map_server_keys(tmp_path):
    grid = GridSpec(width=4, height=3, resolution=0.25)
    hard = np.zeros(grid.shape, dtype=bool)
    hard[0, 1] = True                                    # south row: the image's bottom row
    world = SeabedWorld(grid, hard, np.zeros_like(hard), name="t")
    doc, occupancy = map_server_raw_grid(save_map(world, tmp_path / "t.yaml"))
    assert MAP_SERVER_REQUIRED <= set(doc) and doc["mode"] == "raw"
    assert occupancy[0, 1] == 1 and occupancy.sum() == 1


def test_earth_and_source_blocks_load_and_round_trip(tmp_path):
    w = _world()
    extra = {"earth": {"epsg": 32755, "easting": 334000.5, "northing": 8376000.25},
             "source": {"raster": "site.tif", "targets": "points"}}
    back = load_map(save_map(w, tmp_path / "tiny.yaml", extra=extra))
    assert back.meta["earth"] == EarthAnchor(32755, 334000.5, 8376000.25)
    assert back.meta["source"] == extra["source"] and back.meta["targets_synthetic"] is False
    plain = load_map(save_map(w, tmp_path / "plain.yaml", write_targets=False,
                              extra={"target_probability": 0.5, "seed": 1}))
    assert "earth" not in plain.meta and plain.meta["targets_synthetic"] is True
