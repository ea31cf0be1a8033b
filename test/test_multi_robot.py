"""Several robots in one ROS world: one sim_base serving every robot under its namespace, one
planner pair per namespace (fusion_nav.fleet_launch), the params file in a namespace, and bad
fleet input refused before any node starts.

Each test has its own ROS_DOMAIN_ID (ros_fixtures) and ends every process it started; the
stack runs in lockstep, budgets are in simulated seconds.
"""
from __future__ import annotations

import math
import subprocess
import sys
import time

import numpy as np
import pytest
from ros_fixtures import REPO
import yaml

pytest.importorskip('rclpy')
pytestmark = [pytest.mark.ros]

from fusion_nav.launcher import LaunchOptions, node_command  # noqa: E402

ROOM = str(REPO / 'maps' / 'room_10x10.yaml')
PARAMS = REPO / 'config' / 'fusion_nav.yaml'
RADIUS = 0.25                       # the XQ-5 preset's disc


def test_params_file_reaches_nodes_in_a_namespace(ros_domain):
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    doc = yaml.safe_load(PARAMS.read_text())
    for ns in ('', '/robot1'):
        context = rclpy.Context()
        args = ['--ros-args', '--params-file', str(PARAMS)] + (['-r', f'__ns:={ns}'] if ns else [])
        rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)
        try:
            for name in ('map_loader', 'sim_base', 'global_planner', 'local_planner'):
                want = doc[f'/**/{name}']['ros__parameters']
                node = Node(name, context=context,
                            automatically_declare_parameters_from_overrides=True)
                got = {k: node.get_parameter(k).value for k in want}
                node.destroy_node()
                assert got == want, (ns, name)
        finally:
            rclpy.try_shutdown(context=context)


def _ray_disc(o, a, c, r):
    """Reference range from o along angle a to the disc (c, r), inf if missed."""
    u = np.array([math.cos(a), math.sin(a)])
    f = np.asarray(o, float) - np.asarray(c, float)
    b, cc = u @ f, f @ f - r * r
    disc = b * b - cc
    return -b - math.sqrt(disc) if disc >= 0 and -b - math.sqrt(disc) >= 0 else math.inf


def test_sim_base_serves_each_robot_only_its_own_topics(children, rclpy_context):
    import json

    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import LaserScan
    from std_msgs.msg import String

    from fusion_nav.nodes.qos import DEFAULT_QOS, SENSOR_QOS, STATUS_QOS

    starts = [(3.0, 5.0, 0.0), (6.0, 5.0, 3.0)]
    sim = children.start('sim_base', node_command('sim_base', None, {
        'map_yaml': ROOM, 'robots': ['robot1', 'robot2'],
        'initial_poses': [v for s in starts for v in s], 'publish_clock': True}))
    node = rclpy.create_node('fleet_probe', context=rclpy_context)
    odom = {1: [], 2: []}
    scans = {1: [], 2: []}
    worlds = {}
    for k in (1, 2):
        node.create_subscription(Odometry, f'/robot{k}/odom', odom[k].append, DEFAULT_QOS)
        node.create_subscription(LaserScan, f'/robot{k}/scan', scans[k].append, SENSOR_QOS)
        node.create_subscription(String, f'/robot{k}/sim/world',
                                 lambda m, k=k: worlds.__setitem__(k, json.loads(m.data)),
                                 STATUS_QOS)
    node.create_subscription(String, '/sim/world',
                             lambda m: worlds.__setitem__(0, json.loads(m.data)), STATUS_QOS)
    cmd = node.create_publisher(Twist, '/robot1/cmd_vel', DEFAULT_QOS)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)

    def spin(seconds, until):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and sim.proc.poll() is None and not until():
            executor.spin_once(timeout_sec=0.05)
        return until()
    try:
        assert spin(60.0, lambda: odom[1] and odom[2] and scans[2] and len(worlds) == 3), \
            children.log_tail(sim, 10)
        assert [worlds[k]['initial_pose'] for k in (1, 2)] == [list(s) for s in starts]
        assert worlds[0]['robots'] == ['robot1', 'robot2']
        assert odom[1][-1].header.frame_id == 'robot1/odom'
        assert odom[2][-1].child_frame_id == 'robot2/base_link'
        assert not node.get_publishers_info_by_topic('/odom')    # no un-namespaced robot
        # robot 2's lidar sees robot 1's disc where robot 1 is (analytic ray-disc range)
        s = scans[2][-1]
        angles = s.angle_min + s.angle_increment * np.arange(len(s.ranges)) + starts[1][2]
        want = np.array([_ray_disc(starts[1][:2], a, starts[0][:2], RADIUS) for a in angles])
        hit = np.isfinite(want)
        assert hit.sum() >= 3
        assert np.allclose(np.asarray(s.ranges)[hit], want[hit], atol=1e-3)
        # robot 1's cmd_vel moves robot 1 only
        twist = Twist()
        twist.linear.x, twist.angular.z = 0.0, 0.8
        node.create_timer(0.1, lambda: cmd.publish(twist))
        n2 = len(odom[2])

        def turned():
            p = odom[1][-1].pose.pose.orientation
            return abs(2 * math.atan2(p.z, p.w)) > 0.5
        assert spin(60.0, turned), children.log_tail(sim, 10)
        assert len(odom[2]) > n2
        for msg in odom[2][n2:]:
            p = msg.pose.pose
            assert (p.position.x, p.position.y) == starts[1][:2]
            assert abs(msg.twist.twist.angular.z) == 0.0
    finally:
        executor.shutdown()
        node.destroy_node()
    assert sim.proc.poll() is None                        # still running


@pytest.mark.slow
def test_two_robots_swap_places_in_a_room(ros_env, tmp_path):
    from fusion_nav.core.maps.map_io import load_map
    from fusion_nav.core.sim.fleet_scenario import exchange_positions
    from fusion_nav.fleet_launch import FleetOptions, FleetStack
    starts, goals = exchange_positions(load_map(ROOM), 2, 'circle', seed=1)
    base = LaunchOptions(map=ROOM, rtf=6.0, seed=1, log_dir=str(tmp_path / 'logs'),
                         extra={'sim_base': {'lockstep': True}})
    opts = FleetOptions(base, starts=starts.tolist(), goals=goals.tolist())
    with FleetStack(opts, env=ros_env) as stack:
        stack.start()
        stack.send_goals()
        outcomes = stack.wait_outcomes(120.0)
        m = stack.metrics(outcomes)
        logs = '\n'.join(f'--- {c.name}\n{stack.children.log_tail(c, 8)}'
                         for c in stack.children.children)
    assert outcomes == ['reached', 'reached'], logs
    assert m['total']['success'] and m['total']['collisions'] == 0
    for k, name in enumerate(('robot1', 'robot2')):
        r = m['per_robot'][name]
        track = np.array(r['track'])
        # its own odometry, from its own start
        assert np.linalg.norm(track[:, :2] - starts[k][:2], axis=1).min() < 0.05
        assert np.hypot(*(track[-1] - goals[k])) < 0.5          # at its own goal
        assert np.hypot(*(np.array(r['plan_first'])[0] - starts[k][:2])) < 0.3
        assert np.allclose(r['world']['initial_pose'][:2], starts[k][:2])
    a, b = (np.array(m['per_robot'][n]['track']) for n in ('robot1', 'robot2'))
    assert np.hypot(*(a[:, None] - b[None]).transpose(2, 0, 1)).min() < 8.0   # they met...
    assert m['total']['min_clearance_m'] > 0.0                                  # ...untouched


@pytest.mark.parametrize('args, words', [
    (['--robots', '0', '--exchange', 'circle'], '--robots: 0 must be >= 1'),
    (['--robots', '2', '--start', '2', '2', '0', '--start', '2.2', '2', '0', '--goal', '8', '8',
      '--goal', '8', '2'], 'start overlapping'),
    (['--robots', '2', '--start', '0.1', '2', '0', '--start', '4', '4', '0', '--goal', '8', '8',
      '--goal', '8', '2'], 'inside or touching'),
    (['--robots', '3', '--start', '2', '2', '0', '--start', '4', '4', '0', '--goal', '8', '8',
      '--goal', '8', '2'], 'robots = 3 needs 3 --start'),
    (['--robots', '2', '--exchange', 'circle', '--world', 'no/such.yaml'], 'map file not found'),
    (['--robots', '2', '--exchange', 'circle', '--namespace', 'r1'], 'exclude each other'),
])
def test_launcher_refuses_bad_fleet_input_before_starting_nodes(ros_env, args, words):
    p = subprocess.run([sys.executable, str(REPO / 'scripts' / 'launch.py'), '--map', ROOM, *args],
                       env=ros_env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stdout + p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('launch: ') and words in lines[0], p.stderr
    assert 'starting' not in p.stdout
