"""HIMoS simulation core: seabed world, vehicle, sensors and scoring (ROS-free).

The ROS 2 wrappers live in :mod:`himos_sim.nodes` and are the only modules that import rclpy.
"""
