"""HIMoS planning core: belief, global planner, local planner, baselines and the batch runner.

Everything outside :mod:`himos_planning.nodes` is ROS-free, so batch experiments run without DDS.
"""
