"""The topics of a fusion_nav recording: names (relative to the stack's namespace), ROS 2
types and the QoS their publishers offer (as ``nodes/qos`` declares them), without rclpy."""
from __future__ import annotations

from typing import Mapping, NamedTuple


class TopicQos(NamedTuple):
    """The offered QoS of a topic: reliability, durability and history depth."""

    reliable: bool
    transient_local: bool
    depth: int


LATCHED = TopicQos(True, True, 1)          # nodes/qos STATUS_QOS, MAP_QOS
DEFAULT = TopicQos(True, False, 10)        # nodes/qos DEFAULT_QOS
ODOM = TopicQos(True, False, 100)          # nodes/qos ODOM_QOS
SENSOR = TopicQos(False, False, 5)         # the sensor-data profile
TF = TopicQos(True, False, 100)            # tf2_ros TransformBroadcaster
TF_STATIC = TopicQos(True, True, 1)        # tf2_ros StaticTransformBroadcaster


class Topic(NamedTuple):
    name: str                              # relative: 'odom' is /odom or /robot1/odom
    msgtype: str
    qos: TopicQos


TOPICS = (
    Topic('map', 'nav_msgs/msg/OccupancyGrid', LATCHED),
    Topic('plan', 'nav_msgs/msg/Path', LATCHED),
    Topic('plan_raw', 'nav_msgs/msg/Path', LATCHED),
    Topic('plan_key_points', 'nav_msgs/msg/Path', LATCHED),
    Topic('local_plan', 'nav_msgs/msg/Path', DEFAULT),
    Topic('scan', 'sensor_msgs/msg/LaserScan', SENSOR),
    Topic('odom', 'nav_msgs/msg/Odometry', ODOM),
    Topic('cmd_vel', 'geometry_msgs/msg/Twist', DEFAULT),
    Topic('goal_pose', 'geometry_msgs/msg/PoseStamped', DEFAULT),
    Topic('navigation_status', 'std_msgs/msg/String', LATCHED),
    Topic('plan_info', 'std_msgs/msg/String', LATCHED),
    Topic('tf', 'tf2_msgs/msg/TFMessage', TF),
    Topic('tf_static', 'tf2_msgs/msg/TFMessage', TF_STATIC),
    Topic('sim/obstacles', 'visualization_msgs/msg/MarkerArray', DEFAULT),
    Topic('sim/collisions', 'std_msgs/msg/UInt32', LATCHED),
    Topic('sim/world', 'std_msgs/msg/String', LATCHED),
    Topic('sim/status', 'std_msgs/msg/String', LATCHED),
)
BY_NAME = {t.name: t for t in TOPICS}
# published at a fixed rate from the simulator's start, before any goal
STREAMS = ('odom', 'scan')
# the recorder's latched JSON report: {topic: {"publishers": matched, "received": bool}}
RECORDER_STATUS = 'recorder/status'


def recording_gaps(status: Mapping[str, Mapping], publishers: Mapping[str, int]) -> list[str]:
    """The recorded topics a recorder does not hear yet, in the order of ``status``.

    ``status``: the recorder's report (``RECORDER_STATUS``); ``publishers``: how many
    publishers of each topic the graph shows. A topic is heard once the recorder has matched
    every publisher the graph shows, and, for a ``STREAMS`` topic that has a publisher, has
    received a message (a match seen from the subscriber alone does not prove the publisher
    sends to it yet).
    """
    gaps = []
    for name, heard in status.items():
        shown = int(publishers.get(name, 0))
        if int(heard.get('publishers', 0)) < shown \
                or (name in STREAMS and shown > 0 and not heard.get('received')):
            gaps.append(name)
    return gaps


def absolute(name: str, namespace: str = '') -> str:
    """``name`` as it appears on the graph in ``namespace`` ('' or '/robot1')."""
    ns = namespace.strip('/')
    return f'/{ns}/{name}' if ns else f'/{name}'


def rosbags_qos(qos: TopicQos):
    """A ``TopicQos`` as the rosbags ``Qos`` written to the bag's offered_qos_profiles."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )
    zero = QosTime(0, 0)
    return Qos(history=QosHistory.KEEP_LAST, depth=qos.depth,
               reliability=QosReliability.RELIABLE if qos.reliable else QosReliability.BEST_EFFORT,
               durability=(QosDurability.TRANSIENT_LOCAL if qos.transient_local
                           else QosDurability.VOLATILE),
               deadline=zero, lifespan=zero, liveliness=QosLiveliness.AUTOMATIC,
               liveliness_lease_duration=zero, avoid_ros_namespace_conventions=False)
