"""HIMoS planning core: belief, global planner, local planner, baselines and the batch runner.

Everything outside :mod:`himos_planning.nodes` is ROS-free, so batch experiments run without DDS.
"""

# Single-threaded BLAS before numpy loads, and a warning when it is too late: one home, himos_sim.
import himos_sim  # noqa: E402,F401
