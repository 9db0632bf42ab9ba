"""Shared fixtures: every DDS participant of the test run stays on this host, in its own domain."""
from __future__ import annotations

import os

import pytest

from himos_core.ros.env import apply_discovery_defaults

apply_discovery_defaults()
# A domain of its own, claimed for the test run's lifetime, so two test runs on one machine (or a
# running mission) never cross-talk.  Missions the tests launch inherit it and run one at a time.
if "ROS_DOMAIN_ID" not in os.environ:
    from himos_core.ros.env import claim_domain

    os.environ["ROS_DOMAIN_ID"] = str(claim_domain())


@pytest.fixture
def ros_context():
    """An initialised rclpy context, shut down after the test."""
    rclpy = pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")
    context = rclpy.context.Context()
    rclpy.init(context=context)
    yield context
    rclpy.try_shutdown(context=context)
