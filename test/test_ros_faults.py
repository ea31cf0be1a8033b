"""Faults in the ROS stack: malformed messages reach the planner nodes. Each gets a warning,
the node keeps running, the robot stops or the message is ignored, and the next good message
works."""
from __future__ import annotations

import json
import math
from pathlib import Path
import time

import numpy as np
import pytest

pytest.importorskip('rclpy')

from fusion_nav.launcher import node_command  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / 'maps' / 'paper_30x30.yaml')


def spin(executor, seconds, until=None, child=None) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if child is not None and child.proc.poll() is not None:
            return False
        executor.spin_once(timeout_sec=0.05)
        if until is not None and until():
            return True
    return until is None


def test_local_planner_survives_malformed_scans_and_odometry(children, rclpy_context):
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from nav_msgs.msg import Path as PathMsg
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import LaserScan
    from std_msgs.msg import String

    from fusion_nav.nodes.convert import (
        array_to_path,
        arrays_to_laserscan,
        sec_to_time,
        state_to_odometry,
    )
    from fusion_nav.nodes.qos import DEFAULT_QOS, SENSOR_QOS, STATUS_QOS

    lp = children.start('local_planner', node_command('local_planner', None, {'preset': 'xq5'}))
    node = rclpy.create_node('fault_driver', context=rclpy_context)
    cmds = []
    node.create_subscription(Twist, '/cmd_vel', cmds.append, DEFAULT_QOS)
    pub_odom = node.create_publisher(Odometry, '/odom', DEFAULT_QOS)
    pub_scan = node.create_publisher(LaserScan, '/scan', SENSOR_QOS)
    pub_plan = node.create_publisher(PathMsg, '/plan', STATUS_QOS)
    pub_keys = node.create_publisher(PathMsg, '/plan_key_points', STATUS_QOS)
    pub_info = node.create_publisher(String, '/plan_info', STATUS_QOS)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    feed = {'scan': 'good', 'odom': 'good'}

    def tick():
        now = node.get_clock().now().to_msg()
        odom = state_to_odometry((0.0, 0.0, 0.0), (0.0, 0.0), now)
        if feed['odom'] == 'nan':
            odom.pose.pose.position.x = math.nan
        pub_odom.publish(odom)
        ranges = np.full(360, np.inf)
        if feed['scan'] == 'nan':
            ranges[:] = np.nan
        scan = arrays_to_laserscan(ranges, -math.pi, 2 * math.pi / 360, 0.15, 12.0, now)
        if feed['scan'] == 'short':
            scan.ranges = [1.0] * 17                  # 17 ranges for a 360-beam geometry
        pub_scan.publish(scan)
    node.create_timer(0.05, tick)

    def moving():
        return bool(cmds) and cmds[-1].linear.x > 0.01

    def stopped():
        return bool(cmds) and cmds[-1].linear.x == 0.0 and cmds[-1].angular.z == 0.0

    try:
        assert spin(executor, 60.0, lambda: pub_plan.get_subscription_count() > 0 and cmds, lp), \
            children.log_tail(lp, 20)
        stamp = sec_to_time(1.0)
        path = np.stack([np.linspace(0.0, 5.0, 51), np.zeros(51)], axis=1)
        pub_plan.publish(array_to_path(path, stamp))
        pub_keys.publish(array_to_path(path[[0, -1]], stamp))
        pub_info.publish(String(data=json.dumps({
            'status': 'planned', 'stamp': 1.0, 'goal': [5.0, 0.0], 'goal_yaw': None,
            'plan_id': 1, 'trigger': 'goal'})))
        assert spin(executor, 30.0, moving, lp), children.log_tail(lp, 20)
        # each fault: the message is dropped, so the last good one goes stale; the robot is
        # commanded to rest within the staleness timeout (1 s) + a period + the XQ-5's 0.8 s
        # of braking from 0.4 m/s, with slack for a loaded machine, and drives on at once
        # when good messages come back (well before the 10 s no-progress monitor could act)
        for key, fault in (('scan', 'short'), ('scan', 'nan'), ('odom', 'nan')):
            feed[key] = fault
            assert spin(executor, 4.0, stopped, lp), (fault, children.log_tail(lp, 20))
            assert lp.proc.poll() is None, children.log_tail(lp, 20)
            feed[key] = 'good'
            assert spin(executor, 4.0, moving, lp), (fault, children.log_tail(lp, 20))
        log = children.log_tail(lp, 200)
        assert 'Traceback' not in log, log
        assert log.lower().count('warn') >= 3, log
    finally:
        executor.shutdown()
        node.destroy_node()


def test_global_planner_survives_malformed_maps_and_goals(children, rclpy_context):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import OccupancyGrid, Odometry
    from nav_msgs.msg import Path as PathMsg
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    from fusion_nav.core import load_map
    from fusion_nav.nodes.convert import grid_to_occupancy_grid, state_to_odometry
    from fusion_nav.nodes.qos import DEFAULT_QOS, MAP_QOS, POSE_QOS, STATUS_QOS

    gp = children.start('global_planner', node_command('global_planner', None, {}))
    node = rclpy.create_node('fault_driver', context=rclpy_context)
    plans, infos = [], []
    node.create_subscription(PathMsg, '/plan', plans.append, STATUS_QOS)
    node.create_subscription(String, '/plan_info', lambda m: infos.append(json.loads(m.data)),
                             STATUS_QOS)
    pub_map = node.create_publisher(OccupancyGrid, '/map', MAP_QOS)
    pub_goal = node.create_publisher(PoseStamped, '/goal_pose', DEFAULT_QOS)
    pub_odom = node.create_publisher(Odometry, '/odom', POSE_QOS)
    node.create_timer(0.1, lambda: pub_odom.publish(state_to_odometry(
        (5.0, 2.0, 1.57), (0.0, 0.0), node.get_clock().now().to_msg())))
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    good = grid_to_occupancy_grid(load_map(PAPER))

    def goal(x, y, q=(0.0, 0.0, 0.0, 1.0)):
        msg = PoseStamped()
        msg.header.frame_id = 'map'
        msg.pose.position.x, msg.pose.position.y = x, y
        (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
         msg.pose.orientation.w) = q
        return msg

    try:
        assert spin(executor, 60.0, lambda: pub_map.get_subscription_count() > 0, gp), \
            children.log_tail(gp, 20)
        bad_length = grid_to_occupancy_grid(load_map(PAPER))
        bad_length.data = list(bad_length.data)[:-7]
        bad_res = grid_to_occupancy_grid(load_map(PAPER))
        bad_res.info.resolution = math.nan
        neg_res = grid_to_occupancy_grid(load_map(PAPER))
        neg_res.info.resolution = -0.05
        for bad in (bad_length, bad_res, neg_res):
            pub_map.publish(bad)
            spin(executor, 1.0, child=gp)
            assert gp.proc.poll() is None, children.log_tail(gp, 20)
        pub_goal.publish(goal(23.0, 25.0))           # no usable map yet: no plan
        spin(executor, 2.0, child=gp)
        assert not plans
        pub_map.publish(good)                        # the waiting goal is planned on it

        def planned(n):
            return [i for i in infos if i.get('status') == 'planned' and i['plan_id'] >= n]
        assert spin(executor, 60.0, lambda: bool(planned(1)), gp), children.log_tail(gp, 30)
        # not normalised: a warning, and the yaw of its rotation (90 deg), not of its numbers
        pub_goal.publish(goal(23.0, 25.0, (0.0, 0.0, 0.5, 0.5)))
        assert spin(executor, 60.0, lambda: bool(planned(2)), gp), children.log_tail(gp, 30)
        assert math.degrees(planned(2)[-1]['goal_yaw']) == pytest.approx(90.0, abs=1e-6)
        log = children.log_tail(gp, 200)
        assert 'Traceback' not in log, log
        assert log.count('map ignored') == 3 and log.count('unit quaternion') == 1, log
    finally:
        executor.shutdown()
        node.destroy_node()
