"""docker/ stays consistent with the project venv (no engine runs here, so the files are checked)."""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Releases that must differ in the container, and why: ROS 2 Jazzy's message extensions are
# built against numpy 1.26, so numpy stays the distribution's and these are the last releases
# supporting it (documented in docker/constraints-jazzy.txt).
NUMPY1_EXCEPTIONS = {"numpy", "scipy", "contourpy"}


def _pins(path: Path) -> dict[str, str]:
    pins = {}
    for line in path.read_text().splitlines():
        m = re.match(r"^([A-Za-z0-9_.\-]+)==(\S+)", line)
        if m:
            pins[m.group(1).lower().replace("_", "-")] = m.group(2)
    return pins


def test_container_pins_match_the_venv_pins():
    venv = _pins(ROOT / "requirements" / "constraints.txt")
    docker = _pins(ROOT / "docker" / "constraints-jazzy.txt")
    for name in ["casadi", "mcap", "rosbags", "matplotlib", "pillow", "pyyaml", "pytest"]:
        assert name in docker, f"{name} is not pinned for the container"
    differing = {n for n in docker if n in venv and docker[n] != venv[n]}
    assert differing <= NUMPY1_EXCEPTIONS, differing
    assert not (set(docker) - set(venv) - NUMPY1_EXCEPTIONS), set(docker) - set(venv)


def test_dockerfile_installs_the_core_requirements_with_those_pins():
    text = (ROOT / "docker" / "Dockerfile").read_text()
    assert text.startswith("#") and "FROM ros:jazzy" in text
    assert "-r requirements/core.txt -c docker/constraints-jazzy.txt" in text
    assert "colcon build" in text


def test_launch_file_starts_existing_entry_points_with_declared_parameters():
    """No launch runtime is installable here (not on PyPI), so check the file against the code:
    it builds its nodes from the one graph description, whose entry points exist and whose
    node parameters are what the nodes declare."""
    import ast

    from himos_sim.mission_graph import mission_graph

    path = ROOT / "ros2_ws/src/himos_sim/launch/himos_mission.launch.py"
    tree = ast.parse(path.read_text())
    calls = {node.func.id for node in ast.walk(tree) if isinstance(node, ast.Call) and isinstance(node.func, ast.Name)}
    assert {"mission_graph", "OpaqueFunction", "Node"} <= calls
    args = {node.value for node in ast.walk(tree) if isinstance(node, ast.Constant) and isinstance(node.value, str)}
    assert {"planner", "map", "start", "budget", "seed", "params_file", "mode", "bag"} <= args
    graph = mission_graph(planner="himos", map_path="easy_01", start=[3.0, 3.0, 0.0], budget=10.0, seed=0,
                          bag="/tmp/b")
    executables = {spec.executable for spec in graph}
    scripts = set()
    for pkg in ("himos_sim", "himos_planning"):
        setup = (ROOT / f"ros2_ws/src/{pkg}/setup.py").read_text()
        scripts |= set(re.findall(r'"(\w+) = ', setup))
    assert executables == {"himos_recorder", "himos_sim_node", "belief_mapper", "global_planner", "local_planner"}
    assert executables <= scripts
    # every parameter the description passes is one the node declares
    for spec in graph:
        source = {"himos_sim_node": "himos_sim/himos_sim/nodes/sim_node.py",
                  "himos_recorder": "himos_planning/himos_planning/nodes/recorder_node.py"}.get(
            spec.executable, f"himos_planning/himos_planning/nodes/{spec.executable}_node.py")
        text = (ROOT / "ros2_ws/src" / source).read_text()
        assert spec.params["use_sim_time"] is True, spec.name       # lockstep: sim time everywhere
        for key in spec.params:
            if key != "use_sim_time" and "." not in key:   # rclpy declares use_sim_time; dotted: params.py
                assert f'declare_parameter("{key}"' in text, (spec.executable, key)
    realtime = mission_graph(planner="himos", map_path="easy_01", start=[3.0, 3.0, 0.0], budget=10.0, seed=0,
                             bag="/tmp/b", mode="realtime")
    assert all(spec.params["use_sim_time"] is False for spec in realtime)   # real time: wall clock
    assert "launch/himos_mission.launch.py" in (ROOT / "ros2_ws/src/himos_sim/setup.py").read_text()
