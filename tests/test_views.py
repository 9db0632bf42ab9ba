"""The views a ROS user opens a bag with (issue 39): the RViz2 config and the Foxglove layout that ship
with himos_sim name only topics, TF frames and marker namespaces that a real mission's bag has, on
displays of the bag's message types and with a QoS the bag's offered QoS serves; both files install
with the package; ``himos mission --rviz`` starts rviz2 in the mission's ROS domain and ends it at
shutdown, or says in one line how to use Foxglove instead."""
from __future__ import annotations

import json
import os
import runpy
import subprocess
import sys
from pathlib import Path

import psutil
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
CONFIG_DIR = ROOT / "ros2_ws" / "src" / "himos_sim" / "config"
RVIZ = CONFIG_DIR / "himos.rviz"
LAYOUT = CONFIG_DIR / "himos.foxglove.json"
HIMOS = Path(sys.executable).parent / "himos"

# The display classes of rviz_common and rviz_default_plugins (rviz_default_plugins/plugins_description.xml,
# rviz_common's panels), and the message type each topic display subscribes to.
RVIZ_CLASSES = {f"rviz_common/{n}" for n in ("Displays", "Selection", "Tool Properties", "Views", "Time", "Group")} | {
    f"rviz_default_plugins/{n}" for n in (
        "AccelStamped", "Axes", "Camera", "DepthCloud", "CameraInfo", "Effort", "Grid", "GridCells", "FluidPressure",
        "Illuminance", "Image", "InteractiveMarkers", "LaserScan", "Map", "PointCloud", "PointCloud2", "Polygon",
        "Pose", "PoseWithCovariance", "Range", "RelativeHumidity", "RobotModel", "Temperature", "TF", "TwistStamped",
        "Marker", "MarkerArray", "Odometry", "PoseArray", "Path", "PointStamped", "Wrench", "MoveCamera",
        "PublishPoint", "Select", "SetGoal", "Measure", "FocusCamera", "SetInitialPose", "Interact", "FPS", "Orbit",
        "TopDownOrtho", "XYOrbit", "ThirdPersonFollower")}
RVIZ_TYPES = {"rviz_default_plugins/Map": "nav_msgs/msg/OccupancyGrid", "rviz_default_plugins/Path": "nav_msgs/msg/Path",
              "rviz_default_plugins/MarkerArray": "visualization_msgs/msg/MarkerArray",
              "rviz_default_plugins/Marker": "visualization_msgs/msg/Marker",
              "rviz_default_plugins/Odometry": "nav_msgs/msg/Odometry"}
# Foxglove / Lichtblick panel types (packages/suite-base/src/panels/index.ts) and what the 3D panel draws.
FOXGLOVE_PANELS = {"3D", "DiagnosticStatusPanel", "DiagnosticSummary", "Image", "Indicator", "Gauge", "Teleop", "map",
                   "Parameters", "Plot", "PieChart", "Publish", "CallService", "RawMessages", "RosOut",
                   "StateTransitions", "Table", "TopicGraph", "SourceInfo", "GlobalVariableSliderPanel", "Tab"}
THREE_D_TYPES = {"nav_msgs/msg/OccupancyGrid", "nav_msgs/msg/Path", "visualization_msgs/msg/MarkerArray",
                 "visualization_msgs/msg/Marker", "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PoseArray"}

# A stand-in for rviz2 on PATH: what a real rviz2 would get (its arguments, the ROS domain of its
# environment) and whether the launcher ended it.
STUB_RVIZ = """#!/bin/sh
out="$HIMOS_TEST_RVIZ_OUT"
trap 'echo TERM > "$out/signal"; exit 0' TERM
printf '%s\\n' "$@" > "$out/args"
echo "${ROS_DOMAIN_ID:-}" > "$out/domain"
echo $$ > "$out/pid"
while :; do sleep 0.2 & wait $!; done
"""


# -- what the views name ------------------------------------------------------------------------
def rviz_config() -> dict:
    doc = yaml.safe_load(RVIZ.read_text())
    assert isinstance(doc, dict) and {"Panels", "Visualization Manager"} <= set(doc)
    return doc


def layout() -> dict:
    doc = json.loads(LAYOUT.read_text())
    assert {"configById", "layout"} <= set(doc)
    return doc


def rviz_displays(doc: dict):
    """Every display, those inside groups included."""
    def walk(displays):
        for d in displays or []:
            yield d
            if d.get("Class") == "rviz_common/Group":
                yield from walk(d.get("Displays"))
    yield from walk(doc["Visualization Manager"]["Displays"])


def rviz_topic(value) -> str:
    return value["Value"] if isinstance(value, dict) else value


def rviz_names(doc: dict) -> dict[str, set]:
    """Topics (any ``Topic`` / ``... Topic`` property, tools' included), frames and marker namespaces."""
    topics, frames, namespaces, classes = set(), set(), set(), set()

    def walk(node, key=None):
        if isinstance(node, dict):
            if node.get("Class"):            # the root's is "" (RViz writes it so)
                classes.add(node["Class"])
            for k, v in node.items():
                if k == "Topic" or k.endswith(" Topic"):
                    topics.add(rviz_topic(v))
                elif k in ("Fixed Frame", "Target Frame", "Reference Frame") and v != "<Fixed Frame>":
                    frames.add(v)
                elif k == "Frames" and isinstance(v, dict):
                    frames.update(f for f in v if f != "All Enabled")
                elif k == "Tree" and isinstance(v, dict):
                    stack = [v]
                    while stack:
                        level = stack.pop()
                        for f, below in (level or {}).items():
                            frames.add(f)
                            stack.append(below if isinstance(below, dict) else {})
                elif k == "Namespaces" and isinstance(v, dict):
                    namespaces.update(v)
                walk(v, k)
        elif isinstance(node, list):
            for item in node:
                walk(item, key)

    walk(doc)
    return {"topics": topics, "frames": frames, "namespaces": namespaces, "classes": classes}


def split_path(path: str) -> tuple[str, list[str]]:
    """``/topic.field.sub`` (Foxglove's message path; ROS names have no dots) -> topic, [field, sub]."""
    topic, *fields = path.split(".")
    return topic, fields


def layout_names(doc: dict) -> dict[str, set]:
    topics, frames, namespaces, fields = set(), set(), set(), set()
    for key, cfg in doc["configById"].items():
        kind = key.split("!")[0]
        if kind == "3D":
            topics.update(cfg.get("topics", {}))
            for topic, settings in cfg.get("topics", {}).items():
                namespaces.update(settings.get("namespaces", {}))
            if cfg.get("followTf"):
                frames.add(cfg["followTf"])
            for frame_key in cfg.get("transforms", {}):
                assert frame_key.startswith("frame:"), frame_key
                frames.add(frame_key[len("frame:"):])
            frames.update(layer["frameId"] for layer in cfg.get("layers", {}).values() if layer.get("frameId"))
        elif kind == "Plot":
            for p in cfg["paths"]:
                topic, path = split_path(p["value"])
                topics.add(topic)
                fields.add((topic, tuple(path)))
        elif kind in ("DiagnosticSummary", "DiagnosticStatusPanel"):
            topics.add(cfg["topicToRender"])
        elif kind == "RawMessages":
            topic, path = split_path(cfg["topicPath"])
            topics.add(topic)
            if path:
                fields.add((topic, tuple(path)))
    return {"topics": topics, "frames": frames, "namespaces": namespaces, "fields": fields}


def layout_leaves(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    return layout_leaves(node["first"]) + layout_leaves(node["second"])


# -- a real mission's bag ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    """A 20 s HIMoS mission through ``himos mission --rviz --bag`` with the stand-in rviz2 on PATH."""
    pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")
    tmp = tmp_path_factory.mktemp("views")
    stub_dir, out = tmp / "stub", tmp / "rviz_out"
    stub_dir.mkdir()
    out.mkdir()
    stub = stub_dir / "rviz2"
    stub.write_text(STUB_RVIZ)
    stub.chmod(0o755)
    env = dict(os.environ, HIMOS_TEST_RVIZ_OUT=str(out), PATH=f"{stub_dir}:{os.environ.get('PATH', '')}")
    bag = tmp / "bag"
    proc = subprocess.run([str(HIMOS), "mission", "--planner", "himos", "--map", "easy_01", "--budget", "20",
                           "--seed", "0", "--bag", str(bag), "--rviz"],
                          capture_output=True, text=True, timeout=400, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return {"bag": bag, "proc": proc, "rviz_out": out}


@pytest.fixture(scope="module")
def bag_index(mission) -> dict:
    """The bag's topics and types (MCAP channels), offered QoS (metadata), TF frames (/tf, /tf_static)
    and marker namespaces, and one message of each topic."""
    from mcap.reader import make_reader

    from himos_planning.recording.bag import read_messages, typestore

    bag = mission["bag"]
    with open(next(bag.glob("*.mcap")), "rb") as fh:
        summary = make_reader(fh).get_summary()
        types = {ch.topic: summary.schemas[ch.schema_id].name for ch in summary.channels.values()}
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"][0]
           for t in meta["topics_with_message_count"]}
    store = typestore()
    frames, tf_edges, namespaces, first = set(), set(), set(), {}
    for topic, msgtype, _, raw in read_messages(bag):
        if topic in ("/tf", "/tf_static"):
            for tr in store.deserialize_cdr(raw, msgtype).transforms:
                frames.update((tr.header.frame_id, tr.child_frame_id))
                tf_edges.add((tr.header.frame_id, tr.child_frame_id))
        elif topic == "/himos/markers":
            namespaces.update(m.ns for m in store.deserialize_cdr(raw, msgtype).markers)
        if topic not in first:
            first[topic] = store.deserialize_cdr(raw, msgtype)
    return {"types": types, "qos": qos, "frames": frames, "tf_edges": tf_edges, "namespaces": namespaces,
            "first": first}


# -- the tests ---------------------------------------------------------------------------------
def test_the_rviz_config_is_rviz2_yaml_with_real_display_classes():
    doc = rviz_config()
    names = rviz_names(doc)
    assert names["classes"] - RVIZ_CLASSES == set(), "not an rviz_common / rviz_default_plugins class"
    assert doc["Visualization Manager"]["Global Options"]["Fixed Frame"] == "map"   # REP-105, as the nodes stamp
    kinds = {d["Class"] for d in rviz_displays(doc)}
    assert {"rviz_default_plugins/Map", "rviz_default_plugins/Path", "rviz_default_plugins/MarkerArray",
            "rviz_default_plugins/TF"} <= kinds


def test_the_foxglove_layout_is_a_layout_of_real_panels():
    doc = layout()
    leaves = layout_leaves(doc["layout"])
    assert sorted(leaves) == sorted(doc["configById"])             # every panel placed, once
    kinds = {k.split("!")[0] for k in leaves}
    assert kinds <= FOXGLOVE_PANELS and {"3D", "Plot", "DiagnosticSummary"} <= kinds
    assert all(len(k.split("!")) == 2 and k.split("!")[1] for k in leaves)


def test_rviz_names_only_what_the_bag_has(bag_index):
    doc = rviz_config()
    names = rviz_names(doc)
    assert names["topics"] - set(bag_index["types"]) == set(), "topics the bag does not have"
    assert names["frames"] - bag_index["frames"] == set(), "frames not in the bag's /tf, /tf_static"
    assert names["namespaces"] - bag_index["namespaces"] == set(), "marker namespaces not in the bag"
    # the TF tree the config lays out is the bag's
    def edges(tree, parent=None):
        for frame, below in (tree or {}).items():
            if parent is not None:
                yield parent, frame
            yield from edges(below if isinstance(below, dict) else {}, frame)
    tf = next(d for d in rviz_displays(doc) if d["Class"] == "rviz_default_plugins/TF")
    assert set(edges(tf["Tree"])) == bag_index["tf_edges"]
    for d in rviz_displays(doc):
        if "Topic" not in d or d["Class"] not in RVIZ_TYPES:
            continue
        topic = rviz_topic(d["Topic"])
        assert bag_index["types"][topic] == RVIZ_TYPES[d["Class"]], f"{d['Name']}: {topic} is not of its type"
        # the subscription's QoS must be one the (played back) publisher's offered QoS serves
        want, offered = d["Topic"], bag_index["qos"][topic]
        if want["Reliability Policy"] == "Reliable":
            assert offered["reliability"] == "reliable", topic
        if want["Durability Policy"] == "Transient Local":
            assert offered["durability"] == "transient_local", topic
    # the grids the issue asks for: every belief layer of the mapper and the truth
    grids = {rviz_topic(d["Topic"]) for d in rviz_displays(doc) if d["Class"] == "rviz_default_plugins/Map"}
    assert {t for t, ty in bag_index["types"].items() if ty == "nav_msgs/msg/OccupancyGrid"} == grids


def test_the_layout_names_only_what_the_bag_has(bag_index):
    names = layout_names(layout())
    assert names["topics"] - set(bag_index["types"]) == set(), "topics the bag does not have"
    assert names["frames"] - bag_index["frames"] == set(), "frames not in the bag's /tf, /tf_static"
    assert names["namespaces"] - bag_index["namespaces"] == set(), "marker namespaces not in the bag"
    for topic, path in names["fields"]:                 # a plotted field is a field of the message
        value = bag_index["first"][topic]
        for field in path:
            assert hasattr(value, field), f"{topic} has no field {'.'.join(path)}"
            value = getattr(value, field)
    three_d = [c for k, c in layout()["configById"].items() if k.startswith("3D!")]
    for cfg in three_d:
        for topic, settings in cfg["topics"].items():
            ty = bag_index["types"][topic]
            assert ty in THREE_D_TYPES, f"the 3D panel does not draw {topic} ({ty})"
            assert "colorMode" not in settings or ty == "nav_msgs/msg/OccupancyGrid", topic
            assert "namespaces" not in settings or ty == "visualization_msgs/msg/MarkerArray", topic
    grids = {t for c in three_d for t in c["topics"] if bag_index["types"][t] == "nav_msgs/msg/OccupancyGrid"}
    assert grids == {t for t, ty in bag_index["types"].items() if ty == "nav_msgs/msg/OccupancyGrid"}
    plot = next(c for k, c in layout()["configById"].items() if k.startswith("Plot!"))
    assert any(p["value"] == "/himos/mission/status.sampled" for p in plot["paths"])   # sampled over time


def test_mission_rviz_starts_rviz2_in_the_missions_domain_and_ends_it(mission):
    from himos_sim.views import config_path

    out = mission["rviz_out"]
    args = (out / "args").read_text().splitlines()
    assert args[:2] == ["-d", str(config_path("rviz"))] and "use_sim_time:=true" in args
    assert (out / "domain").read_text().strip() == os.environ["ROS_DOMAIN_ID"]
    assert (out / "signal").read_text().strip() == "TERM"        # ended by the launcher, by its pid
    pid = int((out / "pid").read_text())
    assert f"RViz2 started (pid {pid})" in mission["proc"].stderr
    assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE


def test_without_rviz2_one_line_says_how_to_open_the_bag_in_foxglove(tmp_path, capsys):
    from himos_sim import views

    assert views.start_rviz({"PATH": str(tmp_path)}) is None
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "rviz2 is not installed" in err[0] and "Foxglove" in err[0]
    assert str(views.config_path("foxglove")) in err[0]


def test_a_namespaced_graph_gets_every_topic_remapped():
    from himos_core.ros import topics as T
    from himos_sim.views import rviz_command

    cmd = rviz_command("rviz2", RVIZ, "auv1")
    rules = {cmd[i + 1] for i, a in enumerate(cmd) if a == "-r"}
    assert {f"{t.name}:=/auv1{t.name}" for t in T.TOPICS} == rules
    assert "-r" not in rviz_command("rviz2", RVIZ, "")


def test_the_views_install_with_himos_sim_and_are_found(monkeypatch):
    import setuptools

    from himos_sim import views

    seen = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kw: seen.update(kw))
    monkeypatch.chdir(ROOT / "ros2_ws" / "src" / "himos_sim")
    runpy.run_path("setup.py")
    installed = {f for dest, files in seen["data_files"] if dest == "share/himos_sim/config" for f in files}
    assert installed == {"config/himos.rviz", "config/himos.foxglove.json"}
    assert all((CONFIG_DIR / Path(f).name).is_file() for f in installed)
    for kind, path in (("rviz", RVIZ), ("foxglove", LAYOUT)):
        assert views.config_path(kind).read_bytes() == path.read_bytes()
    out = subprocess.run([str(HIMOS), "views", "rviz"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and Path(out.stdout.strip()).read_bytes() == RVIZ.read_bytes()


def test_docs_views_names_every_topic_the_views_show():
    text = (ROOT / "docs" / "views.md").read_text()
    for topic in rviz_names(rviz_config())["topics"] | layout_names(layout())["topics"]:
        assert f"`{topic}`" in text, topic
