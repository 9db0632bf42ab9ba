"""Shared fixtures: every DDS participant of the test run stays on this host, in its own domain."""
from __future__ import annotations

import os

import pytest

from himos_core.ros.env import apply_discovery_defaults

apply_discovery_defaults()
# A domain of its own, claimed for the test run's lifetime, so two test runs on one machine (or a
# running mission) never cross-talk.  Missions the tests launch inherit it and run one at a time.
# Under pytest-xdist each worker claims its own (the `lockstep` graphs run on two workers at once),
# unless the domain was set from outside the test run.
if "ROS_DOMAIN_ID" not in os.environ or os.environ.get("HIMOS_TEST_DOMAIN_CLAIMED") == "1":
    from himos_core.ros.env import claim_domain

    os.environ["ROS_DOMAIN_ID"] = str(claim_domain())
    os.environ["HIMOS_TEST_DOMAIN_CLAIMED"] = "1"


@pytest.fixture
def ros_context():
    """An initialised rclpy context, shut down after the test."""
    rclpy = pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")
    context = rclpy.context.Context()
    rclpy.init(context=context)
    yield context
    rclpy.try_shutdown(context=context)


# -- the `slow` marker kept honest ---------------------------------------------------------------
#: A test whose call takes longer than this and is not marked `slow` is named at the end of the run
#: (`make test-quick` leaves out the slow ones; pytest.ini).  Wall seconds, so a loaded machine
#: names more: the list is a hint for the marker, not a failure.  HIMOS_UNMARKED_SLOW_S sets it.
UNMARKED_SLOW_S = float(os.environ.get("HIMOS_UNMARKED_SLOW_S", "10"))
_unmarked_slow: list[tuple[float, str]] = []


def pytest_runtest_logreport(report):
    if report.when == "call" and report.duration > UNMARKED_SLOW_S and "slow" not in report.keywords:
        _unmarked_slow.append((report.duration, report.nodeid))


def pytest_terminal_summary(terminalreporter):
    if _unmarked_slow:
        terminalreporter.section(f"slower than {UNMARKED_SLOW_S:g} s but not marked slow")
        for took, nodeid in sorted(_unmarked_slow, reverse=True):
            terminalreporter.write_line(f"{took:7.2f}s {nodeid}")


def pytest_collection_modifyitems(config, items):
    """`lockstep` narrows `ros` (it lets a DDS test share the cores), so it means nothing alone: a
    test marked `lockstep` and not `ros` would run in `make test-quick`, which builds no graph."""
    stray = [item.nodeid for item in items if item.get_closest_marker("lockstep") and not item.get_closest_marker("ros")]
    if stray:
        raise pytest.UsageError("marked lockstep but not ros (pytest.ini): " + ", ".join(stray))
