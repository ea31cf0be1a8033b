"""Goals in other frames: through tf2 when it is installed, rejected with a reason otherwise.

A full ROS install has ``tf2_ros``; the PyPI wheels do not. Without it a goal whose frame is
not the planner's ``global_frame`` cannot be transformed, and it is refused with that reason
rather than re-labelled (one log line at start-up says so).
"""
from __future__ import annotations

import math

from rclpy.node import Node


class GoalTransformer:
    """``to_global(frame, xy, yaw)`` -> (xy, yaw, '') in ``global_frame``, or (None, None,
    reason)."""

    def __init__(self, node: Node, global_frame: str) -> None:
        self.node, self.global_frame = node, global_frame
        try:
            import tf2_ros
        except ImportError:
            self.buffer = None
            node.get_logger().info(f'tf2_ros is not installed: goals must be in '
                                   f"'{global_frame}'; goals in other frames are refused")
        else:
            self.buffer = tf2_ros.Buffer()
            self._listener = tf2_ros.TransformListener(self.buffer, node)

    def to_global(self, frame: str, xy, yaw):
        if frame in ('', self.global_frame):
            return (float(xy[0]), float(xy[1])), yaw, ''
        if self.buffer is None:
            return None, None, (f"goal frame '{frame}' cannot be transformed to "
                                f"'{self.global_frame}': tf2 is not installed")
        from rclpy.duration import Duration
        from rclpy.time import Time
        try:
            tf = self.buffer.lookup_transform(self.global_frame, frame, Time(),
                                              timeout=Duration(seconds=0.2))
        except Exception as exc:  # noqa: BLE001 - tf2 raises several exception types
            return None, None, (f"goal frame '{frame}' cannot be transformed to "
                                f"'{self.global_frame}': {exc}")
        t, q = tf.transform.translation, tf.transform.rotation
        a = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        c, s = math.cos(a), math.sin(a)
        x = t.x + c * xy[0] - s * xy[1]
        y = t.y + s * xy[0] + c * xy[1]
        return (x, y), (None if yaw is None else yaw + a), ''
