"""A HIMoS mission on a full ROS 2 Jazzy install: ``ros2 launch himos_sim himos_mission.launch.py``.

The same graph ``himos mission`` starts, from the same description (himos_sim/mission_graph.py):
simulator, belief mapper, global planner service (HIMoS only), local planner, and the recorder
when ``bag`` is given, with the same parameters:

    ros2 launch himos_sim himos_mission.launch.py planner:=himos map:=hard_01 \\
        start:='[3.0, 3.0, 0.785]' budget:=2000.0 seed:=0 bag:=/tmp/mission_bag

``himos mission`` additionally waits for the end of the mission and stops every node; here, the
launch ends when the simulator is stopped (Ctrl-C), as launch files usually do.  Each node is
told the launch process's pid (HIMOS_PARENT_PID), so a launch that dies, SIGKILL included,
leaves no node running (himos_core/ros/common.py ``watch_parent``).
"""
import os

import yaml
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from himos_core.ros.common import PARENT_ENV
from himos_planning.planners import PLANNERS
from himos_sim.mission_graph import mission_graph

ARGS = {
    "planner": ("himos", "planner: " + ", ".join(PLANNERS)),
    "map": ("easy_01", "map file (YAML) or suite map name"),
    "start": ("[3.0, 3.0, 0.7853981633974483]", "start pose [x, y, yaw] (m, m, rad)"),
    "budget": ("2000.0", "mission time budget (s)"),
    "seed": ("0", "seed of the sensor noise and planners"),
    "params_file": ("", "parameter file ('' = the shipped Tab. I file)"),
    "mode": ("lockstep", "lockstep or realtime"),
    "bag": ("", "record a rosbag2 MCAP bag into this folder ('' = no recording)"),
    "namespace": ("", "ROS namespace of the whole graph, e.g. auv1 ('' = the root)"),
}


def _nodes(context):
    v = {name: LaunchConfiguration(name).perform(context) for name in ARGS}
    graph = mission_graph(planner=v["planner"], map_path=v["map"], start=yaml.safe_load(v["start"]),
                          budget=float(v["budget"]), seed=int(v["seed"]), mode=v["mode"],
                          params_file=v["params_file"], bag=v["bag"] or None, namespace=v["namespace"])
    return [Node(package=spec.package, executable=spec.executable, name=spec.name, parameters=[spec.params],
                 namespace=spec.namespace, remappings=list(spec.remaps), additional_env={PARENT_ENV: str(os.getpid())})
            for spec in graph]


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=doc) for name, (default, doc) in ARGS.items()]
        + [OpaqueFunction(function=_nodes)])
