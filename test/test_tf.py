"""TF of sim_base (nodes/tf_publish) and goals in another frame (nodes/transforms).

tf2 is not in the PyPI wheels: the tests put a stand-in ``tf2_ros`` in sys.modules that keeps
what is sent (broadcasters) or answers one transform (buffer), and check the geometry by
hand-computed points.
"""
from __future__ import annotations

import math
import sys
import types

import pytest

pytest.importorskip('rclpy')
pytestmark = pytest.mark.ros

from fusion_nav.core.sim.frames import Frames  # noqa: E402


def _yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _apply(tf, px: float, py: float) -> tuple[float, float]:
    """A point of ``tf``'s child frame in its parent frame."""
    a = _yaw(tf.transform.rotation)
    t = tf.transform.translation
    return (t.x + math.cos(a) * px - math.sin(a) * py, t.y + math.sin(a) * px + math.cos(a) * py)


@pytest.fixture
def node(rclpy_context):
    import rclpy
    n = rclpy.create_node('tf_test', context=rclpy_context)
    try:
        yield n
    finally:
        n.destroy_node()


@pytest.fixture
def fake_tf2(monkeypatch):
    sent = {'dynamic': [], 'static': []}
    mod = types.ModuleType('tf2_ros')

    class TransformBroadcaster:
        def __init__(self, node):
            self.node = node

        def sendTransform(self, transforms):  # noqa: N802 - tf2_ros's name
            sent['dynamic'].append(list(transforms))

    class StaticTransformBroadcaster(TransformBroadcaster):
        def sendTransform(self, transforms):  # noqa: N802
            sent['static'].append(list(transforms))

    mod.TransformBroadcaster = TransformBroadcaster
    mod.StaticTransformBroadcaster = StaticTransformBroadcaster
    monkeypatch.setitem(sys.modules, 'tf2_ros', mod)
    return mod, sent


def test_sim_base_transforms_place_the_robot_and_the_lidar(node, fake_tf2):
    from fusion_nav.nodes.convert import sec_to_time
    from fusion_nav.nodes.tf_publish import TfPublisher
    _, sent = fake_tf2
    frames = Frames('world', 'odom_x', 'robot', 'lidar')
    tf = TfPublisher(node, frames, sec_to_time(0.0))
    assert tf.active
    [static] = sent['static']
    assert [(t.header.frame_id, t.child_frame_id) for t in static] == [('robot', 'lidar')]
    pose = (4.0, 2.0, math.pi / 2)
    tf.publish(sec_to_time(1.5), pose)
    [dynamic] = sent['dynamic']
    chain = {t.child_frame_id: t for t in dynamic}
    assert chain['odom_x'].header.frame_id == 'world' and chain['robot'].header.frame_id == 'odom_x'
    assert all(t.header.stamp.sec == 1 and t.header.stamp.nanosec == 500_000_000 for t in dynamic)
    # a point 1 m ahead of the lidar lies 1 m along +y from (4, 2) in the world frame
    p = _apply(static[0], 1.0, 0.0)
    p = _apply(chain['robot'], *p)
    p = _apply(chain['odom_x'], *p)
    assert p == pytest.approx((4.0, 3.0), abs=1e-9)


def test_without_tf2_one_line_says_where_tf_goes(node, monkeypatch):
    from fusion_nav.nodes.convert import sec_to_time
    from fusion_nav.nodes.tf_publish import TfPublisher
    monkeypatch.setitem(sys.modules, 'tf2_ros', None)          # import fails
    lines = []
    monkeypatch.setattr(node, 'get_logger', lambda: types.SimpleNamespace(info=lines.append))
    tf = TfPublisher(node, Frames(), sec_to_time(0.0))
    tf.publish(sec_to_time(1.0), (1.0, 2.0, 0.0))
    tf.publish(sec_to_time(2.0), (1.0, 2.0, 0.0))
    assert not tf.active
    assert len(lines) == 1 and 'recordings' in lines[0] and 'Foxglove' in lines[0]


def test_goal_in_odom_goes_through_the_transform(node, monkeypatch):
    from geometry_msgs.msg import TransformStamped

    from fusion_nav.nodes.convert import yaw_to_quaternion
    mod = types.ModuleType('tf2_ros')
    asked = []

    class Buffer:
        def lookup_transform(self, target, source, time, timeout=None):
            asked.append((target, source))
            tf = TransformStamped()
            tf.header.frame_id, tf.child_frame_id = target, source
            tf.transform.translation.x, tf.transform.translation.y = 1.0, 2.0
            tf.transform.rotation = yaw_to_quaternion(math.pi / 2)
            return tf

    mod.Buffer = Buffer
    mod.TransformListener = lambda buffer, node: None
    monkeypatch.setitem(sys.modules, 'tf2_ros', mod)
    from fusion_nav.nodes.transforms import GoalTransformer
    gt = GoalTransformer(node, 'map')
    xy, yaw, reason = gt.to_global('odom', (1.0, 0.0), 0.25)
    assert reason == '' and asked == [('map', 'odom')]
    assert xy == pytest.approx((1.0, 3.0)) and yaw == pytest.approx(0.25 + math.pi / 2)
    xy, yaw, reason = gt.to_global('map', (1.0, 0.0), 0.25)   # no transform needed
    assert xy == (1.0, 0.0) and len(asked) == 1
