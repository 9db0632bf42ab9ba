"""A mission on an imported survey site (issue 27): docs/survey-site.md's worked example, raster to mission.

The example site (himos_sim.world.example_site: a 40 m x 30 m classified GeoTIFF in UTM 55S and its
colony points as GeoJSON) is imported with `himos maps import`, flown by HIMoS with `himos run`, and
through the node graph with `himos mission`, whose bag must hold earth -> map in /tf_static: the
map origin in ECEF, as the earth block and pyproj put it."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.lockstep]   # lockstep graphs: no wall-clock bound

pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")
pytest.importorskip("rasterio", reason="rasterio is not installed (run `make setup`)")

from himos_core.ros import topics as T  # noqa: E402
from himos_core.world.map_io import load_map  # noqa: E402
from himos_sim.world.example_site import EASTING, EPSG, NORTHING, write_example_site  # noqa: E402
from himos_sim.world.georef import earth_transform  # noqa: E402

HIMOS = Path(sys.executable).parent / "himos"
BUDGET = "30"


@pytest.fixture(scope="module")
def site_map(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("survey")
    files = write_example_site(root / "site")
    proc = subprocess.run([str(HIMOS), "maps", "import", "--raster", str(files["raster"]), "--classes",
                           str(files["classes"]), "--targets", str(files["geojson"]), "--out", str(root / "maps")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "reprojected from EPSG:4326 to EPSG:32755" in proc.stdout
    return root / "maps" / "site.yaml"


@pytest.fixture(scope="module")
def params(tmp_path_factory) -> str:
    """Wall-clock caps that never bind, so the node graph flies the batch run's mission exactly."""
    path = tmp_path_factory.mktemp("params") / "deterministic.yaml"
    path.write_text(yaml.safe_dump({"local_planner": {"max_wall_time": 60.0}, "global_planner": {"ils_time_cap": 60.0}}))
    return str(path)


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_himos_run_and_the_node_graph_fly_the_imported_site_with_earth_in_tf_static(site_map, params, tmp_path):
    world = load_map(site_map)
    assert world.grid.shape == (120, 160) and world.total_targets > 50

    run = subprocess.run([str(HIMOS), "run", "--planner", "himos", "--map", str(site_map), "--budget", BUDGET,
                          "--params", params, "--out", str(tmp_path / "r.json"), "--quiet"],
                         capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stderr
    result = json.loads((tmp_path / "r.json").read_text())
    assert result["total_targets"] == world.total_targets and result["budget_s"] == float(BUDGET)
    xs = [p[1] for p in result["trajectory"]]
    ys = [p[2] for p in result["trajectory"]]
    assert min(xs) >= 0 and max(xs) <= 40 and min(ys) >= 0 and max(ys) <= 30
    assert math.hypot(xs[-1] - xs[0], ys[-1] - ys[0]) > 2.0          # it flew

    bag = tmp_path / "bag"
    mission = subprocess.run([str(HIMOS), "mission", "--planner", "himos", "--map", str(site_map), "--budget", BUDGET,
                              "--params", params, "--bag", str(bag)], capture_output=True, text=True, timeout=240)
    assert mission.returncode == 0, mission.stderr[-2000:]
    assert f"sampled {result['sampled']} / {result['total_targets']}" in mission.stdout   # the batch run's mission

    from himos_planning.recording.bag import read_messages, typestore

    store = typestore()
    static = [t for _, mt, _, raw in read_messages(bag, {T.TF_STATIC.name})
              for t in store.deserialize_cdr(raw, mt).transforms]
    pairs = {(t.header.frame_id, t.child_frame_id): t.transform for t in static}
    assert {("earth", "map"), ("map", "odom"), ("base_link", "dlc")} <= set(pairs)
    want = earth_transform(EPSG, EASTING, NORTHING)
    got = pairs[("earth", "map")]
    assert np.allclose([got.translation.x, got.translation.y, got.translation.z], want.translation, atol=1e-6)
    assert np.allclose([got.rotation.x, got.rotation.y, got.rotation.z, got.rotation.w], want.quaternion, atol=1e-12)
    # and it is where the site lies: the map origin is the raster's south-west corner in UTM 55S
    from pyproj import Transformer

    e, n, _ = Transformer.from_crs("EPSG:4978", f"EPSG:{EPSG}", always_xy=True).transform(
        got.translation.x, got.translation.y, got.translation.z)
    assert abs(e - EASTING) < 1e-6 and abs(n - NORTHING) < 1e-6


def test_a_mission_area_keeps_the_earth_block(site_map, tmp_path):
    """`himos mission --area` flies the map cut to the area, written to the log folder: the cut keeps
    the map frame, so it keeps the earth block (and the simulator its earth -> map)."""
    from himos_sim.mission_control import MissionSpec, prepare

    spec = MissionSpec(planner="boustrophedon", map=str(site_map), budget=10.0, area=[10.0, 5.0, 30.0, 25.0],
                       log_dir=str(tmp_path / "logs"))
    world, start, graph = prepare(spec)
    sim = next(n for n in graph if n.executable == "himos_sim_node")
    cut = load_map(sim.params["map"])
    assert cut.meta["earth"] == load_map(site_map).meta["earth"]
    assert (cut.grid.origin_x, cut.grid.origin_y, cut.grid.width, cut.grid.height) == (10.0, 5.0, 80, 80)


def test_a_map_whose_earth_block_names_no_projected_crs_stops_before_any_node(site_map, tmp_path):
    from himos_sim.mission_control import MissionSpec, prepare

    bad = tmp_path / "bad"
    bad.mkdir()
    for f in site_map.parent.iterdir():
        (bad / f.name).write_bytes(f.read_bytes())
    doc = yaml.safe_load((bad / "site.yaml").read_text())
    doc["earth"]["epsg"] = 4326
    (bad / "site.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    with pytest.raises(ValueError) as err:
        prepare(MissionSpec(planner="boustrophedon", map=str(bad / "site.yaml"), budget=10.0))
    assert str(err.value) == (f"{bad / 'site.yaml'}: earth: EPSG:4326 (WGS 84) is not a projected CRS; "
                              f"the map frame needs metres")
