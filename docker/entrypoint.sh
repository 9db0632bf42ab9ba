#!/usr/bin/env bash
# Source ROS 2 Jazzy and the HIMoS workspace, then run the given command.
set -e
source /opt/ros/jazzy/setup.bash
source /opt/himos/ros2_ws/install/setup.bash
# ament_python puts console scripts under lib/<package>, for `ros2 run`; expose them directly too.
export PATH="/opt/himos/ros2_ws/install/himos_planning/lib/himos_planning:/opt/himos/ros2_ws/install/himos_sim/lib/himos_sim:$PATH"
exec "$@"
