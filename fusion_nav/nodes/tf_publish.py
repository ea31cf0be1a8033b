"""TF of the simulated base: ``map -> odom`` and ``odom -> base_link`` at the odometry rate, the
static ``base_link -> base_scan`` once (``core.sim.frames``).

Through ``tf2_ros`` when it is importable (every ROS install). The PyPI wheels have no tf2:
then one log line says that TF reaches only the recordings (``--record``) and the Foxglove
view (``--foxglove``), which derive the same transforms from ``/odom``.
"""
from __future__ import annotations

from geometry_msgs.msg import TransformStamped
from rclpy.node import Node

from fusion_nav.core.sim.frames import Frames, Transform2D, dynamic_transforms, static_transforms
from fusion_nav.nodes.convert import yaw_to_quaternion


def to_msg(t: Transform2D, stamp) -> TransformStamped:
    """A ``Transform2D`` as geometry_msgs/TransformStamped."""
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = t.parent
    msg.child_frame_id = t.child
    msg.transform.translation.x, msg.transform.translation.y = float(t.x), float(t.y)
    msg.transform.rotation = yaw_to_quaternion(t.yaw)
    return msg


class TfPublisher:
    """``publish(stamp, pose)`` sends the dynamic transforms; the static one is latched at
    construction. A no-op (after one log line) without tf2_ros."""

    def __init__(self, node: Node, frames: Frames, stamp) -> None:
        self.frames = frames
        try:
            import tf2_ros
        except ImportError:
            self.dynamic = None
            node.get_logger().info(
                f'tf2_ros is not installed: TF ({frames.map} -> {frames.odom} -> {frames.base} '
                f'-> {frames.scan}) goes only to recordings (--record) and the Foxglove view '
                f'(--foxglove)')
            return
        self.dynamic = tf2_ros.TransformBroadcaster(node)
        self.static = tf2_ros.StaticTransformBroadcaster(node)
        self.static.sendTransform([to_msg(t, stamp) for t in static_transforms(frames)])

    @property
    def active(self) -> bool:
        return self.dynamic is not None

    def publish(self, stamp, pose) -> None:
        if self.dynamic is not None:
            self.dynamic.sendTransform([to_msg(t, stamp) for t in dynamic_transforms(self.frames,
                                                                                      pose)])
