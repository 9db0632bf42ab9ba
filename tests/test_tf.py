"""TF as ROS users expect it (issue 17): map -> odom -> base_link (REP-105) with the sensor frames
from the parameter file, Odometry with its twist, and a tf2_msgs whose type hash is real ROS's."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")

from himos_core.params import load_params  # noqa: E402
from himos_core.ros import topics as T  # noqa: E402
from himos_core.ros.common import qos  # noqa: E402
from himos_core.ros.convert import body_twist, quaternion_rpy  # noqa: E402
from himos_sim.nodes.composed import run_composed  # noqa: E402

START = [3.0, 3.0, 0.7853981633974483]


def rotate(q, v):
    """v rotated by the unit quaternion q = (x, y, z, w)."""
    x, y, z, w = q
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    return r @ np.asarray(v, dtype=float)


def test_quaternions_follow_tf2s_rpy_convention():
    assert np.allclose(rotate(quaternion_rpy(0, 0, math.pi / 2), [1, 0, 0]), [0, 1, 0])      # yaw: x -> y
    assert np.allclose(rotate(quaternion_rpy(0, math.pi / 2, 0), [1, 0, 0]), [0, 0, -1])     # pitch: x looks down
    assert np.allclose(rotate(quaternion_rpy(math.pi / 2, 0, 0), [0, 1, 0]), [0, 0, 1])      # roll: y -> z
    q = quaternion_rpy(0.3, -0.2, 1.1)
    assert math.isclose(sum(c * c for c in q), 1.0)


def test_body_twist_recovers_the_command_of_an_euler_step():
    from himos_core.vehicle import step

    x = np.array([3.0, 4.0, 0.7])
    u = np.array([0.5, -0.2, 0.3])
    tw = body_twist(x, step(x, u, 0.5), 0.5)
    assert np.allclose([tw.linear.x, tw.linear.y, tw.angular.z], u)


def test_tf2_msgs_has_the_type_hash_of_real_ros():
    from rosbags.typesys import Stores, get_typestore

    doc = json.loads((Path(sys.prefix) / "share" / "tf2_msgs" / "msg" / "TFMessage.json").read_text())
    built = {h["type_name"]: h["hash_string"] for h in doc["type_hashes"]}["tf2_msgs/msg/TFMessage"]
    assert built == get_typestore(Stores.ROS2_JAZZY).hash_rihs01("tf2_msgs/msg/TFMessage")


class _TfProbe:
    def __init__(self, context):
        from nav_msgs.msg import Odometry
        from rclpy.node import Node
        from tf2_msgs.msg import TFMessage

        self.node = Node("tf_probe", context=context)
        self.tf, self.static, self.odom = [], [], []
        self.node.create_subscription(TFMessage, T.TF.name, lambda m: self.tf.extend(m.transforms), qos(T.TF))
        self.node.create_subscription(TFMessage, T.TF_STATIC.name, lambda m: self.static.extend(m.transforms),
                                      qos(T.TF_STATIC))
        self.node.create_subscription(Odometry, T.ODOM.name, self.odom.append, qos(T.ODOM))


@pytest.mark.slow
@pytest.mark.ros
@pytest.mark.lockstep
@pytest.mark.timeout(300)
def test_a_mission_publishes_the_tf_tree_and_odometry_with_twist():
    probes = []

    def probe(context):
        probes.append(_TfProbe(context))
        return probes[-1].node

    out = run_composed("easy_01", START, 10.0, 0, planner="boustrophedon", timeout=200, extra_nodes=[probe])
    p = probes[0]
    frames = load_params(None).frames
    static = {(t.header.frame_id, t.child_frame_id): t.transform for t in p.static}
    assert set(static) == {("map", "odom"), ("base_link", "fls"), ("base_link", "flc"), ("base_link", "dlc")}
    ident = static[("map", "odom")]
    assert (ident.translation.x, ident.translation.y, ident.rotation.w) == (0.0, 0.0, 1.0)
    for name in ("fls", "flc", "dlc"):
        m, tr = getattr(frames, name), static[("base_link", name)]
        assert (tr.translation.x, tr.translation.y, tr.translation.z) == (m.x, m.y, m.z)
        q = (tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w)
        assert np.allclose(q, quaternion_rpy(m.roll, m.pitch, m.yaw))
    dlc = static[("base_link", "dlc")].rotation
    assert np.allclose(rotate((dlc.x, dlc.y, dlc.z, dlc.w), [1, 0, 0]), [0, 0, -1])   # the DLC looks down

    # odom -> base_link at every update, where the odometry and the trajectory put the vehicle
    base = {(t.header.stamp.sec, t.header.stamp.nanosec): t for t in p.tf}
    traj = {(int(t), int(round((t - int(t)) * 1e9))): (x, y, yaw) for t, x, y, yaw in out["trajectory"]}
    assert set(base) == set(traj) and len(base) == 21
    for key, (x, y, yaw) in traj.items():
        tr = base[key]
        assert (tr.header.frame_id, tr.child_frame_id) == ("odom", "base_link")
        assert math.isclose(tr.transform.translation.x, x, abs_tol=1e-9)
        assert math.isclose(tr.transform.translation.y, y, abs_tol=1e-9)
        assert math.isclose(2 * math.atan2(tr.transform.rotation.z, tr.transform.rotation.w), yaw, abs_tol=1e-9)

    # Odometry in odom, twist in base_link: the velocity that moved the vehicle to this pose
    odom = sorted(p.odom, key=lambda m: (m.header.stamp.sec, m.header.stamp.nanosec))
    assert {(m.header.frame_id, m.child_frame_id) for m in odom} == {("odom", "base_link")}
    speeds = [math.hypot(m.twist.twist.linear.x, m.twist.twist.linear.y) for m in odom]
    assert speeds[0] == 0.0 and max(speeds) == pytest.approx(0.5) and sum(s > 0.1 for s in speeds) >= 10
    poses = sorted(out["trajectory"])
    for k in range(1, len(poses)):
        want = body_twist(np.array(poses[k - 1][1:]), np.array(poses[k][1:]), 0.5)
        got = odom[k].twist.twist
        assert np.allclose([got.linear.x, got.linear.y, got.angular.z],
                           [want.linear.x, want.linear.y, want.angular.z], atol=1e-9)
