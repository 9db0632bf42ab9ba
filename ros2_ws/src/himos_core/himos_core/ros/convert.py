"""Conversions between the simulation core's plain data and ROS messages (lossless where it matters).

Times: sim time t [s] <-> builtin_interfaces/Time; mission times are multiples of 0.5 s, which
both representations hold exactly.  Poses: yaw is carried as a quaternion about +z with
:func:`himos_core.vehicle.yaw_to_quaternion_zw`, and read back with the inverse that the batch
runner also applies (:func:`himos_core.vehicle.wire_pose`).  Observation arrays keep their
dtypes (uint32 cells, uint8 outcomes, float32 distances), so a belief fused from messages equals
one fused in-process.
"""
from __future__ import annotations

import array
import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, TransformStamped, Twist
from nav_msgs.msg import MapMetaData, OccupancyGrid

from himos_core.observations import DlcObservation, ScoutingObservation as CoreObservation
from himos_core.vehicle import quaternion_zw_to_yaw, yaw_to_quaternion_zw
from himos_core.world.grid import GridSpec
from himos_msgs.msg import DlcSample, ScoutingObservation

# REP-105 frames.  In simulation the vehicle's odometry is exact, so odom coincides with map (a
# static identity transform); a vehicle with a drifting odometry publishes map -> odom from its
# localisation instead.
MAP_FRAME = "map"
# REP-105's frame above map: ECEF.  Published (earth -> map) only for a map with an earth block.
EARTH_FRAME = "earth"
ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
FRAME = MAP_FRAME
SENSOR_FRAMES = ("fls", "flc", "dlc")
SENSOR_IDS = {"fls": ScoutingObservation.SENSOR_FLS, "flc": ScoutingObservation.SENSOR_FLC}
SENSOR_NAMES = {v: k for k, v in SENSOR_IDS.items()}


class MessageError(ValueError):
    """A message is malformed or out of range; the text names the problem in one line."""


_TYPECODES = {np.uint32: "I", np.uint8: "B", np.int8: "b", np.float32: "f", np.float64: "d", np.int32: "i"}


def as_array(values: np.ndarray, dtype) -> array.array:
    """A numpy array as the array.array that rosidl message fields hold (a copy at C speed;
    assigning a numpy array directly is ~300x slower for a 40 000-cell layer)."""
    return array.array(_TYPECODES[dtype], np.ascontiguousarray(values, dtype=dtype).tobytes())


def from_array(values, dtype) -> np.ndarray:
    """A message array field (array.array, bytes or sequence) as a read-only numpy view/array."""
    if isinstance(values, (array.array, bytes, bytearray, memoryview)):
        return np.frombuffer(values, dtype=dtype)
    return np.asarray(values, dtype=dtype)


def to_time(t: float) -> Time:
    sec = math.floor(t)
    return Time(sec=int(sec), nanosec=int(round((t - sec) * 1e9)))


def from_time(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def to_pose(pose: np.ndarray) -> Pose:
    msg = Pose()
    msg.position.x, msg.position.y = float(pose[0]), float(pose[1])
    msg.orientation.z, msg.orientation.w = yaw_to_quaternion_zw(float(pose[2]))
    return msg


def quaternion_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the rotation R_z(yaw) R_y(pitch) R_x(roll), as tf2 builds it."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def transform(parent: str, child: str, stamp: Time, x: float = 0.0, y: float = 0.0, z: float = 0.0,
              roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0) -> TransformStamped:
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id, msg.child_frame_id = parent, child
    msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = \
        float(x), float(y), float(z)
    q = msg.transform.rotation
    q.x, q.y, q.z, q.w = quaternion_rpy(roll, pitch, yaw)
    return msg


def vehicle_frame(name: str, prefix: str = "") -> str:
    """A vehicle's own frame: ``base_link``, or in a fleet ``auv0/base_link`` (REP-105 per vehicle)."""
    return f"{prefix}/{name}" if prefix else name


def static_transforms(frames, stamp: Time, earth=None, prefix: str = "", with_map: bool = True) -> list[TransformStamped]:
    """map -> odom (identity, see MAP_FRAME) and base_link -> each sensor from ``frames``
    (:class:`himos_core.params.problem.FramesParams`); with ``earth`` = (translation xyz, quaternion xyzw)
    of the map frame in ECEF, earth -> map first.  ``prefix``: a fleet vehicle's frame prefix
    (``auv0``: map -> auv0/odom, auv0/base_link -> auv0/fls, ...); ``with_map``: False leaves out
    earth -> map (a fleet publishes it once, not per vehicle)."""
    out = []
    odom, base = vehicle_frame(ODOM_FRAME, prefix), vehicle_frame(BASE_FRAME, prefix)
    if earth is not None and with_map:
        (x, y, z), (qx, qy, qz, qw) = earth
        tr = transform(EARTH_FRAME, MAP_FRAME, stamp, x, y, z)
        tr.transform.rotation.x, tr.transform.rotation.y = float(qx), float(qy)
        tr.transform.rotation.z, tr.transform.rotation.w = float(qz), float(qw)
        out.append(tr)
    out.append(transform(MAP_FRAME, odom, stamp))
    for name in SENSOR_FRAMES:
        m = getattr(frames, name)
        out.append(transform(base, vehicle_frame(name, prefix), stamp, m.x, m.y, m.z, m.roll, m.pitch, m.yaw))
    return out


def base_transform(pose: np.ndarray, stamp: Time, prefix: str = "") -> TransformStamped:
    """odom -> base_link at ``pose`` [x, y, yaw] (``prefix``: a fleet vehicle's, auv0/odom -> auv0/base_link)."""
    return transform(vehicle_frame(ODOM_FRAME, prefix), vehicle_frame(BASE_FRAME, prefix), stamp,
                     pose[0], pose[1], 0.0, 0.0, 0.0, pose[2])


def body_twist(prev: np.ndarray, pose: np.ndarray, dt: float) -> Twist:
    """The body-frame velocity that moved the vehicle from ``prev`` to ``pose`` in ``dt`` (the
    clipped, boundary-stopped command the simulator applied), as Odometry's twist in base_link."""
    msg = Twist()
    if dt > 0:
        dx, dy = (pose[0] - prev[0]) / dt, (pose[1] - prev[1]) / dt
        c, s = math.cos(prev[2]), math.sin(prev[2])
        msg.linear.x, msg.linear.y = c * dx + s * dy, -s * dx + c * dy
        msg.angular.z = math.atan2(math.sin(pose[2] - prev[2]), math.cos(pose[2] - prev[2])) / dt
    return msg


def from_pose(msg: Pose) -> np.ndarray:
    """[x, y, yaw] of a Pose; raises MessageError on non-finite values."""
    values = (msg.position.x, msg.position.y, msg.orientation.z, msg.orientation.w)
    if not all(math.isfinite(v) for v in values):
        raise MessageError(f"pose has non-finite values {values}")
    if abs(msg.orientation.z) + abs(msg.orientation.w) == 0.0:
        raise MessageError("pose orientation is the zero quaternion")
    return np.array([msg.position.x, msg.position.y, quaternion_zw_to_yaw(msg.orientation.z, msg.orientation.w)])


def observation_to_msg(obs: CoreObservation) -> ScoutingObservation:
    msg = ScoutingObservation()
    msg.header.stamp = to_time(obs.t)
    msg.header.frame_id = FRAME
    msg.sensor = SENSOR_IDS[obs.sensor]
    msg.sensor_pose = to_pose(obs.pose)
    msg.cells = as_array(obs.cells, np.uint32)
    msg.outcomes = as_array(obs.outcomes, np.uint8)
    msg.distances = as_array(obs.distances, np.float32)
    return msg


def observation_from_msg(msg: ScoutingObservation, grid: GridSpec) -> CoreObservation:
    """Validate and convert; rejects unknown sensors, length mismatches, bad cells and distances."""
    if msg.sensor not in SENSOR_NAMES:
        raise MessageError(f"unknown sensor id {msg.sensor}")
    cells = from_array(msg.cells, np.uint32).astype(np.int64)
    outcomes = from_array(msg.outcomes, np.uint8)
    distances = from_array(msg.distances, np.float32)
    if not (len(cells) == len(outcomes) == len(distances)):
        raise MessageError(f"cells/outcomes/distances lengths differ: {len(cells)}/{len(outcomes)}/{len(distances)}")
    if len(cells) and (cells.min() < 0 or cells.max() >= grid.size):
        raise MessageError(f"cell index outside the map (0..{grid.size - 1})")
    if len(np.unique(cells)) != len(cells):
        raise MessageError("duplicate cells in one observation")
    if np.any(outcomes > 1):
        raise MessageError("outcomes must be 0 or 1")
    if not np.all(np.isfinite(distances)) or np.any(distances <= 0):
        raise MessageError("distances must be finite and positive")
    return CoreObservation(SENSOR_NAMES[msg.sensor], from_time(msg.header.stamp), from_pose(msg.sensor_pose),
                           cells, outcomes.copy(), distances.copy())


def dlc_to_msg(obs: DlcObservation) -> DlcSample:
    msg = DlcSample()
    msg.header.stamp = to_time(obs.t)
    msg.header.frame_id = FRAME
    msg.sensor_pose = to_pose(obs.pose)
    msg.cells = as_array(obs.cells, np.uint32)
    msg.targets = as_array(obs.targets, np.uint8)
    msg.newly_sampled = int(obs.newly_sampled)
    msg.sampled_total = int(obs.sampled_total)
    return msg


def dlc_from_msg(msg: DlcSample, grid: GridSpec) -> DlcObservation:
    cells = from_array(msg.cells, np.uint32).astype(np.int64)
    targets = from_array(msg.targets, np.uint8)
    if len(cells) != len(targets):
        raise MessageError(f"cells/targets lengths differ: {len(cells)}/{len(targets)}")
    if len(cells) and (cells.min() < 0 or cells.max() >= grid.size):
        raise MessageError(f"cell index outside the map (0..{grid.size - 1})")
    if np.any(targets > 1):
        raise MessageError("targets must be 0 or 1")
    return DlcObservation(from_time(msg.header.stamp), from_pose(msg.sensor_pose), cells, targets.copy(),
                          int(msg.newly_sampled), int(msg.sampled_total))


def map_info(grid: GridSpec, stamp: Time | None = None) -> MapMetaData:
    info = MapMetaData()
    if stamp is not None:
        info.map_load_time = stamp
    info.resolution = float(grid.resolution)
    info.width, info.height = grid.width, grid.height
    info.origin.position.x, info.origin.position.y = grid.origin_x, grid.origin_y
    info.origin.orientation.w = 1.0
    return info


def grid_from_info(info: MapMetaData) -> GridSpec:
    return GridSpec(width=int(info.width), height=int(info.height), resolution=float(info.resolution),
                    origin_x=float(info.origin.position.x), origin_y=float(info.origin.position.y))


def occupancy_grid(grid: GridSpec, values: np.ndarray, stamp: Time) -> OccupancyGrid:
    """An OccupancyGrid (row-major from the origin cell) from int8 values 0..100 (-1 unknown)."""
    msg = OccupancyGrid()
    msg.header.stamp = stamp
    msg.header.frame_id = FRAME
    msg.info = map_info(grid, stamp)
    msg.data = as_array(np.asarray(values).ravel(), np.int8)
    return msg
