"""The ROS stack's recorder (``--record``): a paper-map run recorded and read back with rosbags.

Oracles: the simulator's rates (odometry every 1/odom_rate s of simulated time, a scan every
1/scan_rate s; so no missing stamp means nothing was dropped), the goal's time (the recording
starts before it), the plans the launcher's monitor received, the scans and commands a probe
node in the test received (same stamp, same ranges; the same commands in the same order).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from ros_fixtures import REPO
from test_bag import assert_topics_and_qos, read_bag, stamp_s

pytest.importorskip('rclpy')
pytestmark = [pytest.mark.ros, pytest.mark.slow]

from fusion_nav.bag.writer import read_stats  # noqa: E402
from fusion_nav.launcher import LaunchOptions, Stack, recording_summary  # noqa: E402

PAPER = str(REPO / 'maps' / 'paper_30x30.yaml')
START = (5.0, 2.0, 1.57)
GOAL = (12.0, 9.0)            # about 30 s of driving
V_MAX = 0.4                   # [m/s] the XQ-5
ODOM_DT, SCAN_DT = 1.0 / 50.0, 1.0 / 10.0   # sim_base's odom_rate and scan_rate defaults
CONTROL_DT = 0.3              # [s] the local planner's control period (the XQ-5's)


def test_recorded_run_has_every_message_the_stack_sent(ros_env, tmp_path):
    from geometry_msgs.msg import Twist
    import rclpy
    from sensor_msgs.msg import LaserScan

    from fusion_nav.nodes.qos import POSE_QOS, SENSOR_QOS
    bag = tmp_path / 'run'
    opts = LaunchOptions(map=PAPER, start=START, goal=GOAL, rtf=4.0,
                         log_dir=str(tmp_path / 'logs'),
                         record=str(bag), extra={'sim_base': {'lockstep': True}})
    stack = Stack(opts, env=ros_env)
    probe_scans, probe_cmds = [], []
    try:
        stack.start()
        probe = rclpy.create_node('scan_probe', context=stack.context)
        probe.create_subscription(LaserScan, 'scan', probe_scans.append, SENSOR_QOS)
        probe.create_subscription(Twist, 'cmd_vel', probe_cmds.append, POSE_QOS)
        stack.executor.add_node(probe)
        stack.send_goal(*GOAL)
        t_goal = stack.monitor.goal_sim_time
        outcome = stack.wait_outcome(120.0)
        plans = [p.copy() for p in stack.monitor.plans]
    finally:
        stack.close()
    assert outcome == 'reached'
    conns, msgs = read_bag(bag)
    assert_topics_and_qos(conns)
    stats = read_stats(bag)
    for name, s in stats['topics'].items():
        assert s['dropped'] == 0, (name, s)
        if not s['derived']:
            assert s['received'] == s['written'], (name, s)
    assert '0 dropped' in recording_summary(str(bag))
    # odometry and scans: every stamp from the first recorded to the last, none missing
    for topic, dt in (('/odom', ODOM_DT), ('/scan', SCAN_DT)):
        t = np.array([stamp_s(m) for _, m in msgs[topic]])
        steps = np.round(np.diff(t) / dt)
        assert (steps == 1).all(), (topic, np.unique(steps, return_counts=True))
        assert len(t) == round((t[-1] - t[0]) / dt) + 1
        # the whole drive is in the bag: the recorder heard the stream before the goal was
        # sent, and no drive is shorter than the straight line at v_max
        assert t[0] <= t_goal, (topic, t[0], t_goal)
        assert t[-1] - t_goal >= math.hypot(GOAL[0] - START[0], GOAL[1] - START[1]) / V_MAX
    assert len(msgs['/tf']) == len(msgs['/odom'])
    # commands at the control period of simulated time while driving (the median of the
    # receive times: on a loaded machine they scatter by 0.1 s and a starved controller may
    # miss a period; one at half or double the rate does not pass)
    t_cmd = np.array([t for t, _ in msgs['/cmd_vel']]) * 1e-9
    assert np.median(np.diff(t_cmd)) == pytest.approx(CONTROL_DT, abs=0.1)
    # every command the probe received is in the bag, in order, none between them missing
    bag_cmds = [(m.linear.x, m.angular.z) for _, m in msgs['/cmd_vel']]
    heard = [(m.linear.x, m.angular.z) for m in probe_cmds]
    assert len(heard) > 50
    starts = [i for i in range(len(bag_cmds) - len(heard) + 1)
              if bag_cmds[i:i + len(heard)] == heard]
    assert starts, 'the commands the probe received are not a run of the recorded ones'
    # what the monitor and the probe received is in the bag, equal
    recorded = [np.array([[p.pose.position.x, p.pose.position.y] for p in m.poses])
                for _, m in msgs['/plan'] if m.poses]
    assert len(recorded) == len(plans) >= 1
    for mine, ref in zip(recorded, plans):
        assert np.allclose(mine, ref)
    by_stamp = {round(stamp_s(m), 6): m for _, m in msgs['/scan']}
    assert len(probe_scans) > 100
    for scan in probe_scans[::50]:
        rec = by_stamp[round(scan.header.stamp.sec + 1e-9 * scan.header.stamp.nanosec, 6)]
        assert np.array_equal(rec.ranges, np.asarray(scan.ranges, np.float32))
        assert rec.header.frame_id == scan.header.frame_id == 'base_scan'
    order = []
    from rosbags.rosbag2 import Reader
    with Reader(bag) as reader:
        order = [t for _, t, _ in reader.messages()]
    assert order == sorted(order)
    # derived TF: map -> odom -> base_link at the odometry's pose
    _, last_tf = msgs['/tf'][-1]
    _, last_odom = msgs['/odom'][-1]
    base = next(t for t in last_tf.transforms if t.child_frame_id == 'base_link')
    assert base.header.frame_id == 'odom'
    assert base.transform.translation.x == pytest.approx(last_odom.pose.pose.position.x)
    [static] = [m for _, m in msgs['/tf_static']]
    assert [(t.header.frame_id, t.child_frame_id) for t in static.transforms] == \
        [('base_link', 'base_scan')]


def test_recorder_in_a_namespace_names_topics_as_on_the_graph(children, tmp_path):
    """sim_base and the recorder under /robot1: the bag has /robot1/odom etc., every odometry
    stamp from the first to the last, and SIGINT ends the recorder with a complete bag."""
    import os
    import signal
    import time

    from fusion_nav.launcher import node_command
    bag = tmp_path / 'ns_run'
    rec = children.start('recorder', node_command('recorder', None, {
        'output': str(bag), 'use_sim_time': True}, namespace='/robot1'))
    children.start('sim_base', node_command('sim_base', None, {
        'map_yaml': PAPER, 'initial_pose': [5.0, 2.0, 1.57], 'real_time_factor': 2.0},
        namespace='/robot1'))
    deadline = time.monotonic() + 60.0
    logs = [(tmp_path / 'logs' / f'{n}.log', said) for n, said in
            (('recorder', 'recording'), ('sim_base', 'simulating'))]
    while time.monotonic() < deadline and rec.proc.poll() is None:
        time.sleep(0.5)
        if all(log.exists() and said in log.read_text() for log, said in logs):
            break
    time.sleep(6.0)                                      # ~12 s of simulated time
    os.killpg(rec.proc.pid, signal.SIGINT)
    assert rec.proc.wait(timeout=30) == 0, children.log_tail(rec, 20)
    conns, msgs = read_bag(bag)
    assert_topics_and_qos(conns, namespace='/robot1')
    t = np.array([stamp_s(m) for _, m in msgs['/robot1/odom']])
    assert len(t) > 100
    assert (np.round(np.diff(t) / ODOM_DT) == 1).all()
    assert msgs['/robot1/sim/world'] and msgs['/robot1/tf_static']
    assert 'written' in children.log_tail(rec, 3)        # the closing summary line


def test_dropped_messages_are_reported_per_topic(tmp_path):
    from fusion_nav.bag.writer import BagWriter
    bag = BagWriter(tmp_path / 'b')
    bag.close({'topics': {'odom': {'received': 10, 'written': 7, 'dropped': 3},
                          'scan': {'received': 5, 'written': 5, 'dropped': 0}},
               'cpu_fraction': 0.05})
    line = recording_summary(str(tmp_path / 'b'))
    assert "DROPPED per topic: {'odom': 3}" in line and '5.0 % of one core' in line


def test_a_bag_that_cannot_be_written_counts_drops_and_says_why(rclpy_context, tmp_path):
    """The disk fills up mid-run: the recorder keeps draining, counts what it could not write
    as dropped, and the bag's counts and the summary line say so."""
    import time

    from nav_msgs.msg import Odometry
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from fusion_nav.nodes.convert import sec_to_time, state_to_odometry
    from fusion_nav.nodes.qos import DEFAULT_QOS
    from fusion_nav.nodes.recorder import Recorder
    rec = Recorder(context=rclpy_context, parameter_overrides=[
        Parameter('output', value=str(tmp_path / 'full')), Parameter('topics', value=['odom'])])
    writes = {'n': 0}
    real = rec.bag.write_raw

    def write_raw(*args):
        writes['n'] += 1
        if writes['n'] > 5:
            raise OSError(28, 'No space left on device')
        real(*args)
    rec.bag.write_raw = write_raw
    node = rclpy.create_node('odom_source', context=rclpy_context)
    pub = node.create_publisher(Odometry, 'odom', DEFAULT_QOS)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(rec)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + 30.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        for k in range(20):
            pub.publish(state_to_odometry((k * 0.1, 0.0, 0.0), (0.1, 0.0), sec_to_time(k * 0.02)))
            executor.spin_once(timeout_sec=0.05)
        deadline = time.monotonic() + 10.0
        while rec.received['odom'] < 20 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        rec.close()
    finally:
        executor.shutdown()
        rec.destroy_node()
        node.destroy_node()
    stats = read_stats(tmp_path / 'full')
    assert rec.received['odom'] == 20
    assert stats['topics']['odom'] == {'received': 20, 'written': 5, 'dropped': 15,
                                       'derived': False}
    assert 'No space left' in stats['write_error']
    assert "DROPPED per topic: {'odom': 15}" in recording_summary(str(tmp_path / 'full'))
