"""Conversions between ROS messages and the core's numpy types.

Angles in [rad], lengths in [m], times in [s]. Frames: everything is expressed in ``map``;
in simulation the odometry frame coincides with ``map`` (see the README).
"""
from __future__ import annotations

import array
import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from nav_msgs.msg import OccupancyGrid, Odometry, Path
import numpy as np
from sensor_msgs.msg import LaserScan

from fusion_nav.core.control.scan import check_scan
from fusion_nav.core.errors import MapError
from fusion_nav.core.maps.grid import FREE, OCCUPIED, UNKNOWN, GridMap
from fusion_nav.core.sim.frames import path_yaws  # noqa: F401 - part of this module's API


# ----------------------------------------------------------------------------- time, angles
def time_to_sec(stamp: Time) -> float:
    """builtin_interfaces/Time to seconds [s]."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def sec_to_time(t: float) -> Time:
    """Seconds [s] (>= 0) to builtin_interfaces/Time."""
    ns = int(round(max(0.0, float(t)) * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def yaw_to_quaternion(yaw: float) -> Quaternion:
    """A rotation of ``yaw`` [rad] about z as a unit quaternion."""
    half = 0.5 * float(yaw)
    return Quaternion(x=0.0, y=0.0, z=math.sin(half), w=math.cos(half))


def quaternion_to_yaw(q: Quaternion) -> float:
    """The yaw [rad] in (-pi, pi] of a quaternion (roll and pitch are ignored); the same for
    any multiple of it, so a quaternion that is not normalised still gives its rotation's yaw."""
    siny = 2.0 * (q.w * q.z + q.x * q.y)
    cosy = q.w * q.w + q.x * q.x - q.y * q.y - q.z * q.z
    return math.atan2(siny, cosy)


def quaternion_norm(q: Quaternion) -> float:
    return math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)


def quaternion_is_zero(q: Quaternion) -> bool:
    """True for the all-zero quaternion, which fusion_nav reads as 'no orientation given'."""
    return q.x == 0.0 and q.y == 0.0 and q.z == 0.0 and q.w == 0.0


def pose_to_xyyaw(pose: Pose) -> np.ndarray:
    """geometry_msgs/Pose to (x [m], y [m], yaw [rad])."""
    return np.array([pose.position.x, pose.position.y, quaternion_to_yaw(pose.orientation)])


def xyyaw_to_pose(x: float, y: float, yaw: float) -> Pose:
    """(x [m], y [m], yaw [rad]) to geometry_msgs/Pose."""
    return Pose(position=Point(x=float(x), y=float(y), z=0.0), orientation=yaw_to_quaternion(yaw))


# ----------------------------------------------------------------------------- maps
def grid_to_occupancy_grid(grid: GridMap, stamp: Time | None = None,
                           frame_id: str = 'map') -> OccupancyGrid:
    """GridMap to nav_msgs/OccupancyGrid (same row order: row 0 at the origin)."""
    msg = OccupancyGrid()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
        msg.info.map_load_time = stamp
    msg.info.resolution = float(grid.resolution)
    msg.info.width = grid.width
    msg.info.height = grid.height
    msg.info.origin = xyyaw_to_pose(*grid.origin)
    msg.data = array.array('b', grid.data.tobytes())
    return msg


def occupancy_grid_to_grid(msg: OccupancyGrid, occupied_threshold: int = 65,
                           source: str | None = '/map') -> GridMap:
    """nav_msgs/OccupancyGrid to GridMap.

    Values < 0 are unknown, values >= ``occupied_threshold`` occupied, the rest free (a costmap
    or a ``scale``-mode map has values in 1..99). Raises MapError on an inconsistent message.
    """
    w, h = int(msg.info.width), int(msg.info.height)
    raw = np.asarray(msg.data, dtype=np.int8)
    if w <= 0 or h <= 0 or raw.size != w * h:
        raise MapError(f'OccupancyGrid on {source}: {len(msg.data)} cells for {w} x {h}')
    raw = raw.reshape(h, w)
    data = np.where(raw < 0, UNKNOWN, np.where(raw >= occupied_threshold, OCCUPIED, FREE))
    origin = (msg.info.origin.position.x, msg.info.origin.position.y,
              quaternion_to_yaw(msg.info.origin.orientation))
    try:
        return GridMap(data.astype(np.int8), msg.info.resolution, origin, source)
    except ValueError as exc:  # ConfigError is a ValueError
        raise MapError(f'OccupancyGrid on {source}: {exc}') from None


# ----------------------------------------------------------------------------- paths
def _path_poses(points, final_yaw: float | None) -> tuple[np.ndarray, np.ndarray]:
    """(N, 2) positions and (N,) yaws of a path given as (N, 2) or (N, 3) points."""
    pts = np.asarray(points, dtype=float)
    if pts.size == 0:
        pts = pts.reshape(0, 2)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f'path points must be (N, 2) or (N, 3), got {pts.shape}')
    yaw = pts[:, 2].copy() if pts.shape[1] == 3 else path_yaws(pts[:, :2])
    if final_yaw is not None and len(pts):
        yaw[-1] = final_yaw
    return pts[:, :2], yaw


def array_to_path(points: np.ndarray, stamp: Time | None = None, frame_id: str = 'map',
                  final_yaw: float | None = None) -> Path:
    """(N, 2) or (N, 3) world points to nav_msgs/Path.

    With (N, 2) each pose faces the next point; ``final_yaw`` overrides the last pose's yaw.
    :func:`path_cdr` builds the same message already serialized, without a loop per pose.
    """
    xy, yaw = _path_poses(points, final_yaw)
    msg = Path()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    half = 0.5 * yaw
    sz, cz = np.sin(half), np.cos(half)
    poses = []
    for k in range(len(xy)):  # one message object per pose: rclpy has no bulk constructor
        ps = PoseStamped()
        ps.header = msg.header
        ps.pose.position.x = float(xy[k, 0])
        ps.pose.position.y = float(xy[k, 1])
        ps.pose.orientation.z = float(sz[k])
        ps.pose.orientation.w = float(cz[k])
        poses.append(ps)
    msg.poses = poses
    return msg


def _align(offset: int, to: int) -> int:
    return (offset + to - 1) // to * to


def path_cdr(points: np.ndarray, stamp: Time | None = None, frame_id: str = 'map',
             final_yaw: float | None = None) -> bytes:
    """The nav_msgs/Path of :func:`array_to_path`, serialized (little-endian CDR with its
    4-byte encapsulation header), for ``Publisher.publish``; built with numpy, no loop per
    pose.

    Layout: header (stamp sec int32, nanosec uint32, frame_id as uint32 length with the NUL
    and the bytes), the pose count uint32, then per pose its header as above, padding to 8
    bytes and seven float64 (position x y z, orientation x y z w). Offsets count from the end
    of the encapsulation header; a pose after the first one starts 8-aligned, so all but the
    first have the same size.
    """
    xy, yaw = _path_poses(points, final_yaw)
    n = len(xy)
    fid = frame_id.encode() + b'\0'
    sec, nanosec = (int(stamp.sec), int(stamp.nanosec)) if stamp is not None else (0, 0)
    head = np.concatenate([np.array([sec], '<i4').view(np.uint8),
                           np.array([nanosec, len(fid)], '<u4').view(np.uint8),
                           np.frombuffer(fid, np.uint8)])
    count_at = _align(len(head), 4)
    first = count_at + 4                                   # the first pose
    starts = np.empty(n, dtype=np.int64)
    doubles = np.empty(n, dtype=np.int64)
    if n:
        d0 = _align(first + len(head), 8)
        second = d0 + 56
        d1 = _align(second + len(head), 8)
        size = d1 + 56 - second
        starts[0], doubles[0] = first, d0
        starts[1:] = second + size * np.arange(n - 1)
        doubles[1:] = d1 + size * np.arange(n - 1)
    end = int(doubles[-1]) + 56 if n else first
    buf = np.zeros(4 + end, dtype=np.uint8)
    buf[1] = 1                                             # CDR little-endian
    buf[4:4 + len(head)] = head
    buf[4 + count_at:4 + count_at + 4] = np.array([n], '<u4').view(np.uint8)
    if n:
        values = np.zeros((n, 7), dtype='<f8')
        values[:, 0:2] = xy
        values[:, 5] = np.sin(0.5 * yaw)
        values[:, 6] = np.cos(0.5 * yaw)
        buf[(4 + starts)[:, None] + np.arange(len(head))] = head
        buf[(4 + doubles)[:, None] + np.arange(56)] = values.view(np.uint8).reshape(n, 56)
    return buf.tobytes()


def path_to_array(msg: Path) -> np.ndarray:
    """nav_msgs/Path to (N, 3) of (x [m], y [m], yaw [rad])."""
    out = np.empty((len(msg.poses), 3))
    for k, ps in enumerate(msg.poses):
        out[k] = pose_to_xyyaw(ps.pose)
    return out


# ----------------------------------------------------------------------------- odometry, scans
def odometry_to_state(msg: Odometry) -> tuple[np.ndarray, np.ndarray]:
    """nav_msgs/Odometry to pose (x, y, yaw) and velocity (v [m/s], w [rad/s])."""
    pose = pose_to_xyyaw(msg.pose.pose)
    vel = np.array([msg.twist.twist.linear.x, msg.twist.twist.angular.z])
    return pose, vel


def state_to_odometry(pose, velocity, stamp: Time, frame_id: str = 'odom',
                      child_frame_id: str = 'base_link') -> Odometry:
    """Pose (x, y, yaw) and velocity (v, w) to nav_msgs/Odometry (twist in the child frame)."""
    msg = Odometry()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    msg.pose.pose = xyyaw_to_pose(*pose[:3])
    msg.twist.twist.linear.x = float(velocity[0])
    msg.twist.twist.angular.z = float(velocity[1])
    return msg


def laserscan_to_arrays(msg: LaserScan) -> dict:
    """sensor_msgs/LaserScan to the keyword arguments of ``core.scan.scan_to_points``:
    ``ranges`` (B,) [m] (inf/NaN kept), ``angle_min`` and ``angle_increment`` [rad],
    ``range_min`` and ``range_max`` [m]. The pose is the caller's. ConfigError (from
    ``core.control.scan.check_scan``) for ranges that do not fit the beam geometry or hold no
    valid measurement."""
    check_scan(msg.ranges, msg.angle_min, msg.angle_max, msg.angle_increment)
    return dict(ranges=np.asarray(msg.ranges, dtype=float), angle_min=float(msg.angle_min),
                angle_increment=float(msg.angle_increment), range_min=float(msg.range_min),
                range_max=float(msg.range_max))


def arrays_to_laserscan(ranges, angle_min: float, angle_increment: float, range_min: float,
                        range_max: float, stamp: Time, frame_id: str = 'base_scan',
                        scan_time: float = 0.1) -> LaserScan:
    """Ranges (B,) [m] (inf = no return) and the beam geometry to sensor_msgs/LaserScan."""
    r = np.asarray(ranges, dtype=np.float32)
    msg = LaserScan()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.angle_min = float(angle_min)
    msg.angle_increment = float(angle_increment)
    msg.angle_max = float(angle_min + angle_increment * (len(r) - 1))
    msg.range_min = float(range_min)
    msg.range_max = float(range_max)
    msg.scan_time = float(scan_time)
    msg.ranges = array.array('f', r.tobytes())
    return msg
