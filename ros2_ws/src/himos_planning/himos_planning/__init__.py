"""HIMoS planning: belief, global planner, local planner, baselines, their nodes and the mission recorder.

Everything outside :mod:`himos_planning.nodes` is ROS-free, so batch experiments run without DDS.
"""

# Single-threaded BLAS before numpy loads, and a warning when it is too late: one home, himos_core.
import himos_core  # noqa: E402,F401
