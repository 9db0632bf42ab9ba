"""A HIMoS mission on a full ROS 2 Jazzy install: ``ros2 launch himos_planning himos_mission.launch.py``.

The same graph ``himos mission`` starts (simulator, belief mapper, global planner service, local
planner; optionally the recorder), with the same parameters:

    ros2 launch himos_planning himos_mission.launch.py planner:=himos map:=hard_01 \\
        start:='[3.0, 3.0, 0.785]' budget:=2000.0 seed:=0 bag:=/tmp/mission_bag

``himos mission`` additionally waits for the end of the mission and stops every node; here, the
launch ends when the simulator is stopped (Ctrl-C), as launch files usually do.
"""
from typing import List

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, LaunchConfigurationEquals
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description():
    args = {
        "planner": ("himos", "himos, boustrophedon, mcts, mcts_cheap or with_prior"),
        "map": ("easy_01", "map file (YAML) or suite map name"),
        "start": ("[3.0, 3.0, 0.7853981633974483]", "start pose [x, y, yaw] (m, m, rad)"),
        "budget": ("2000.0", "mission time budget (s)"),
        "seed": ("0", "seed of the sensor noise and planners"),
        "params_file": ("", "parameter file ('' = the shipped Tab. I file)"),
        "mode": ("lockstep", "lockstep or realtime"),
        "bag": ("", "record a rosbag2 MCAP bag into this folder ('' = no recording)"),
    }
    cfg = {name: LaunchConfiguration(name) for name in args}
    common = {"map": cfg["map"], "params_file": cfg["params_file"]}
    budget = ParameterValue(cfg["budget"], value_type=float)
    seed = ParameterValue(cfg["seed"], value_type=int)
    # The simulator starts t = 0 once these nodes have announced and matched (nodes/lockstep.py).
    wait_for_nodes = ParameterValue(PythonExpression([
        "['belief_mapper', 'local_planner'] + (['global_planner'] if '", cfg["planner"], "' == 'himos' else [])"
        " + (['himos_recorder'] if '", cfg["bag"], "' != '' else [])"]), value_type=List[str])
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=doc) for name, (default, doc) in args.items()]
        + [
            Node(package="himos_planning", executable="himos_recorder", name="himos_recorder",
                 parameters=[{"bag": cfg["bag"]}],
                 condition=IfCondition(PythonExpression(["'", cfg["bag"], "' != ''"]))),
            Node(package="himos_sim", executable="himos_sim_node", name="himos_sim",
                 parameters=[{**common, "start": ParameterValue(cfg["start"], value_type=None), "budget": budget,
                              "seed": seed, "mode": cfg["mode"], "wait_for_nodes": wait_for_nodes}]),
            Node(package="himos_planning", executable="belief_mapper", name="belief_mapper", parameters=[common]),
            Node(package="himos_planning", executable="global_planner", name="global_planner",
                 parameters=[{**common, "seed": seed}],
                 condition=LaunchConfigurationEquals("planner", "himos")),
            Node(package="himos_planning", executable="local_planner", name="local_planner",
                 parameters=[{**common, "planner": cfg["planner"], "budget": budget, "seed": seed,
                              "mode": cfg["mode"]}]),
        ]
    )
