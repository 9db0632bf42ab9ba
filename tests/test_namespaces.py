"""Two vehicles in one ROS domain (issue 17): every name is relative, so ``himos mission
--namespace auv1`` moves a whole graph - topics, service, /clock and /tf - under /auv1; two
missions run at once in one domain, and each equals its batch run."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.lockstep]   # lockstep graphs: no wall-clock bound

rclpy = pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")

from himos_core.params import load_params  # noqa: E402
from himos_core.ros import topics as T  # noqa: E402
from himos_core.ros.env import claim_domain  # noqa: E402
from himos_core.world.catalogue import resolve_map_path  # noqa: E402
from himos_core.world.map_io import load_map  # noqa: E402
from himos_planning.planners import make_planner  # noqa: E402
from himos_sim.mission_graph import graph_namespace, mission_graph  # noqa: E402
from himos_sim.runner.mission import run_mission  # noqa: E402

HIMOS = Path(sys.executable).parent / "himos"
# (namespace, planner, map, start): two different missions, so a crossed wire would show
VEHICLES = (("auv1", "boustrophedon", "easy_01", (3.0, 3.0, 0.7853981633974483)),
            ("auv2", "mcts_cheap", "medium_01", (47.0, 3.0, 2.356194490192345)))
BUDGET = 40.0


def test_the_graph_description_puts_every_node_under_the_namespace():
    graph = mission_graph(planner="himos", map_path="easy_01", start=[3, 3, 0], budget=10.0, seed=0,
                          bag="/tmp/b", namespace="auv1")
    assert {spec.namespace for spec in graph} == {"/auv1"}
    assert all(spec.ros_args == ["-r", "__ns:=/auv1", "-r", "/clock:=clock"] for spec in graph)
    root = mission_graph(planner="himos", map_path="easy_01", start=[3, 3, 0], budget=10.0, seed=0)
    assert {spec.namespace for spec in root} == {""} and all(spec.ros_args == [] for spec in root)
    assert T.ODOM.under("/auv1") == "/auv1/himos/odom" and T.CLOCK.under("auv1") == "/auv1/clock"
    assert T.TF.under("/") == "/tf" and T.strip_namespace("/auv1/himos/dlc", "/auv1") == "/himos/dlc"
    with pytest.raises(ValueError, match="not a valid ROS namespace"):
        graph_namespace("auv 1")


def test_no_node_creates_an_absolute_name():
    # the table's names are root-namespace names; nodes must create endpoints with .rel
    import re

    src = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"
    for path in list(src.rglob("nodes/*.py")) + [src / "himos_core/himos_core/ros/lockstep.py",
                                                  src / "himos_core/himos_core/ros/diagnostics.py",
                                                  src / "himos_sim/himos_sim/launcher.py",
                                                  src / "himos_sim/himos_sim/mission_control.py"]:
        text = path.read_text()
        assert not re.search(r"create_(publisher|subscription|service|client)\([^)]*T\.[A-Z_]+\.name", text), path
        assert not re.search(r"create_(publisher|subscription|service|client)\([^,]+,\s*[\"']/", text), path


def _batch(planner: str, map_name: str, start) -> object:
    world = load_map(resolve_map_path(map_name))
    return run_mission(world, make_planner(planner), np.array(start), BUDGET, 0, load_params(None))


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_two_missions_share_a_domain_under_two_namespaces(tmp_path):
    from himos_sim.experiments.evaluate import evaluate_bag
    from himos_planning.recording.bag import read_metadata

    env = dict(os.environ, ROS_DOMAIN_ID=str(claim_domain()))     # one domain for both, held by this test
    procs = {}
    try:
        for ns, planner, map_name, start in VEHICLES:
            cmd = [str(HIMOS), "mission", "--namespace", ns, "--planner", planner, "--map", map_name,
                   "--start", ",".join(map(str, start)), "--budget", str(BUDGET), "--seed", "0",
                   "--bag", str(tmp_path / ns), "--timeout", "500"]
            procs[ns] = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        outputs = {ns: p.communicate(timeout=560) for ns, p in procs.items()}
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                p.wait(timeout=60)
    for ns, planner, map_name, start in VEHICLES:
        out, err = outputs[ns]
        assert procs[ns].returncode == 0, err[-2000:]
        batch = _batch(planner, map_name, start)
        assert f"sampled {batch.sampled} / {batch.total_targets}" in out
        topics = {t["topic_metadata"]["name"] for t in read_metadata(tmp_path / ns)["topics_with_message_count"]}
        assert {f"/{ns}/himos/dlc", f"/{ns}/clock", f"/{ns}/tf", f"/{ns}/tf_static"} <= topics
        assert all(name.startswith(f"/{ns}/") for name in topics), topics
        summary = evaluate_bag(tmp_path / ns, json_out=tmp_path / f"{ns}.json")
        assert summary["matches_live_run"] and summary["sampled"] == batch.sampled
        import json

        assert json.loads((tmp_path / f"{ns}.json").read_text())["timeline"] == batch.timeline
