"""fusion_nav's messages built on the rosbags type store (no rclpy): the same fields as
``nodes/convert`` fills for the ROS stack, for recordings of the ROS-free simulator and for the
TF that a recording derives from ``/odom`` where tf2 is not installed."""
from __future__ import annotations

import math

import numpy as np

from fusion_nav.bag.writer import build
from fusion_nav.core.sim.frames import Frames, Transform2D, dynamic_transforms, path_yaws


def stamp(t_ns: int) -> dict:
    return {'sec': int(t_ns // 1_000_000_000), 'nanosec': int(t_ns % 1_000_000_000)}


def header(t_ns: int, frame: str) -> dict:
    return {'stamp': stamp(t_ns), 'frame_id': frame}


def pose(x: float, y: float, yaw: float) -> dict:
    return {'position': {'x': float(x), 'y': float(y)},
            'orientation': {'z': math.sin(0.5 * yaw), 'w': math.cos(0.5 * yaw)}}


def yaw_of(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def tf_message(transforms: list[Transform2D], t_ns: int):
    """tf2_msgs/TFMessage of ``transforms`` at ``t_ns``."""
    return build('tf2_msgs/msg/TFMessage', transforms=[
        {'header': header(t_ns, t.parent), 'child_frame_id': t.child,
         'transform': {'translation': {'x': t.x, 'y': t.y},
                       'rotation': pose(0.0, 0.0, t.yaw)['orientation']}}
        for t in transforms])


def odometry(t_ns: int, xyyaw, velocity, frames: Frames):
    return build('nav_msgs/msg/Odometry', header=header(t_ns, frames.odom),
                 child_frame_id=frames.base, pose={'pose': pose(*xyyaw[:3])},
                 twist={'twist': {'linear': {'x': float(velocity[0])},
                                  'angular': {'z': float(velocity[1])}}})


def laserscan(t_ns: int, ranges, angle_min: float, increment: float, range_min: float,
              range_max: float, scan_time: float, frame: str):
    r = np.asarray(ranges, dtype=np.float32)
    return build('sensor_msgs/msg/LaserScan', header=header(t_ns, frame),
                 angle_min=angle_min, angle_increment=increment,
                 angle_max=angle_min + increment * (len(r) - 1), range_min=range_min,
                 range_max=range_max, scan_time=scan_time, ranges=r)


def path(t_ns: int, points, frame: str):
    """nav_msgs/Path of (N, 2) points, each pose facing the next."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    yaws = path_yaws(pts)
    h = header(t_ns, frame)
    return build('nav_msgs/msg/Path', header=h,
                 poses=[{'header': h, 'pose': pose(x, y, a)} for (x, y), a in zip(pts, yaws)])


def occupancy_grid(t_ns: int, grid, frame: str):
    return build('nav_msgs/msg/OccupancyGrid', header=header(t_ns, frame), info={
        'map_load_time': stamp(t_ns), 'resolution': float(grid.resolution),
        'width': int(grid.width), 'height': int(grid.height), 'origin': pose(*grid.origin)},
        data=np.asarray(grid.data, dtype=np.int8).reshape(-1))


def transforms_of_odometry(odom, map_frame: str, scan_frame: str) -> list[Transform2D]:
    """``map -> odom -> base_link`` at an odometry message (its frames, its pose)."""
    frames = Frames(map_frame, odom.header.frame_id, odom.child_frame_id, scan_frame)
    p = odom.pose.pose
    return dynamic_transforms(frames, (p.position.x, p.position.y, yaw_of(p.orientation)))
