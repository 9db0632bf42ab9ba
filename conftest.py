"""Shared fixtures: every DDS participant of the test run stays on this host, in its own domain."""
from __future__ import annotations

import os
import random

import pytest

from himos_sim.ros_env import apply_discovery_defaults

apply_discovery_defaults()
# A domain of its own, so two test runs on one machine (or a running demo) never cross-talk.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(1, 100)))


@pytest.fixture
def ros_context():
    """An initialised rclpy context, shut down after the test."""
    rclpy = pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")
    context = rclpy.context.Context()
    rclpy.init(context=context)
    yield context
    rclpy.try_shutdown(context=context)
