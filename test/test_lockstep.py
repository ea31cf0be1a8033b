"""sim_base in lockstep: the physics waits for the controller and for a searching planner.

sim_base runs alone as a child process; this test plays the controller (``cmd_vel``) and the
planner (``planning``) and reads ``/clock``. The ROS-free simulation plans in no simulated
time, so while a planner says it is searching the simulated clock must not move.
"""
from __future__ import annotations

import time

import pytest
from ros_fixtures import REPO

pytest.importorskip('rclpy')
pytestmark = [pytest.mark.ros]

from fusion_nav.launcher import node_command  # noqa: E402

ROOM = str(REPO / 'maps' / 'room_10x10.yaml')
HORIZON = 0.35                     # lockstep_horizon [s]


def test_physics_holds_while_the_planner_searches_and_follows_the_commands(children,
                                                                            rclpy_context):
    from geometry_msgs.msg import Twist
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Bool

    from fusion_nav.nodes.qos import DEFAULT_QOS, STATUS_QOS

    sim = children.start('sim_base', node_command('sim_base', None, {
        'map_yaml': ROOM, 'initial_pose': [5.0, 5.0, 0.0], 'publish_clock': True,
        'lockstep': True, 'lockstep_horizon': HORIZON, 'real_time_factor': 4.0}))
    node = rclpy.create_node('lockstep_probe', context=rclpy_context)
    clock = []
    node.create_subscription(Clock, '/clock',
                             lambda m: clock.append(m.clock.sec + 1e-9 * m.clock.nanosec), 10)
    cmd = node.create_publisher(Twist, 'cmd_vel', DEFAULT_QOS)
    planning = node.create_publisher(Bool, 'planning', STATUS_QOS)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)

    def spin(seconds, until=lambda: False):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and sim.proc.poll() is None and not until():
            executor.spin_once(timeout_sec=0.02)

    def sim_time():
        return clock[-1] if clock else 0.0
    try:
        spin(60.0, lambda: bool(clock) and cmd.get_subscription_count() > 0
             and planning.get_subscription_count() > 0)
        assert clock, children.log_tail(sim, 10)
        # a controller that commands once: the physics stops HORIZON past its command
        # (within lockstep_timeout, 5 s wall, after which it takes the controller for gone)
        t_cmd = sim_time()
        cmd.publish(Twist())
        spin(0.7)          # 2.8 s simulated at RTF 4 if it ran free
        assert t_cmd + HORIZON - 0.1 <= sim_time() <= t_cmd + HORIZON + 0.2, (t_cmd, sim_time())
        # a planner searching holds the physics although commands keep coming
        planning.publish(Bool(data=True))
        spin(0.3)
        held = sim_time()
        for _ in range(8):
            cmd.publish(Twist())
            spin(0.1)
        assert sim_time() <= held + HORIZON + 0.1, (held, sim_time())
        # done searching: the commands move the clock on again
        planning.publish(Bool(data=False))
        for _ in range(10):
            cmd.publish(Twist())
            spin(0.1)
        assert sim_time() > held + 1.0, (held, sim_time())
    finally:
        executor.shutdown()
        node.destroy_node()
    assert sim.proc.poll() is None
