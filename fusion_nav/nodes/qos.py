"""QoS profiles of the fusion_nav topics, as Nav2 uses them.

- ``/map``: reliable, transient-local, depth 1 (latched: a late subscriber gets the map).
- ``/scan``: the sensor-data profile (best effort, volatile, depth 5).
- latched status topics (``/navigation_status``, ``/plan_info``, ``/plan``, collision count):
  reliable, transient-local, depth 1, so a tool started later sees the current state.
- everything else: reliable, volatile, depth 10 (the rclpy default).
"""
from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)


def latched_qos(depth: int = 1) -> QoSProfile:
    """Reliable + transient-local + keep-last ``depth`` (ROS 1 'latched')."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


MAP_QOS = latched_qos(1)
STATUS_QOS = latched_qos(1)
SENSOR_QOS = qos_profile_sensor_data
DEFAULT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
# the global planner's pose input: deep enough to keep the odometry through a long plan,
# since every scan is placed with the pose of its stamp
POSE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
# the simulator's odometry, POSE_QOS's profile: a reliable writer keeps 100 samples for a reader
# that falls behind for a while (a recorder at a high real-time factor: 250 ms at 8x)
ODOM_QOS = POSE_QOS
# /clock: rclpy's time source subscribes best effort, depth 1; a reliable publisher matches it.
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
