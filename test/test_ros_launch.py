"""Headless launch tests: the four nodes started as a user would (fusion_nav.launcher).

Each test has its own ROS_DOMAIN_ID and LOCALHOST discovery (ros_fixtures) and ends every
process it started. The simulator runs in lockstep with the controller at a modest real-time
factor, so a loaded machine slows the run down instead of making it fail; the budgets are in
simulated seconds, with generous wall-clock guards.
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
from processes import alive as _alive
from processes import status as _status
import pytest
from ros_fixtures import REPO, call_service, spin_until

pytest.importorskip('rclpy')
pytestmark = [pytest.mark.ros, pytest.mark.slow]

from fusion_nav.launcher import LaunchOptions, Stack, node_command  # noqa: E402

PAPER = str(REPO / 'maps' / 'paper_30x30.yaml')
START = (5.0, 2.0, 1.57)
GOAL = (23.0, 25.0)
RTF = 8.0
SIM_BUDGET = 260.0          # [s] simulated; the XQ-5 (0.4 m/s) needs about 100 s for ~36 m


def _options(tmp_path, **kw) -> LaunchOptions:
    extra = kw.pop('extra', {})
    extra.setdefault('sim_base', {})['lockstep'] = True
    return LaunchOptions(map=PAPER, start=START, rtf=RTF, log_dir=str(tmp_path / 'logs'),
                         extra=extra, **kw)


@pytest.fixture
def stack_factory(ros_env, tmp_path):
    stacks = []

    def make(**kw) -> Stack:
        stack = Stack(_options(tmp_path, **kw), env=ros_env)
        stacks.append(stack)
        stack.start()
        return stack
    try:
        yield make
    finally:
        for stack in stacks:
            stack.close()


def _dist(a, b) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def _logs(stack) -> str:
    return '\n'.join(f'--- {c.name}\n{stack.children.log_tail(c, 15)}'
                     for c in stack.children.children)


# serial: whether the box is in the first plan or a replan depends on when the scans reach
# the global planner against the robot's motion; under a loaded machine the robot can pass
# the box before a deferred replan is due, and then no replan is needed
@pytest.mark.serial
def test_unknown_obstacle_on_the_path_is_avoided(stack_factory):
    goal = (12.0, 9.0)                      # a box on its path with seed 2 (30 s simulated)
    stack = stack_factory(goal=goal, obstacles=1, seed=2)
    # up means the local planner has matched the global planner's plan topics (a plan it
    # has not matched yet arrives late, and the physics runs on meanwhile)
    assert stack.monitor.status.get('plans_linked') is True
    world = stack.monitor.world
    assert world is not None and len(world['boxes']) == 1
    x0, y0, x1, y1 = world['boxes'][0]
    stack.send_goal(*goal)
    assert stack.spin(30.0, lambda: stack.monitor.plans)
    first = np.asarray(stack.monitor.plans[0])

    def box_gap(xy):
        dx = np.maximum(np.maximum(x0 - xy[:, 0], xy[:, 0] - x1), 0.0)
        dy = np.maximum(np.maximum(y0 - xy[:, 1], xy[:, 1] - y1), 0.0)
        return np.hypot(dx, dy)
    # the map does not know the box: a plan on the map alone runs through (or beside) it
    from fusion_nav.core import load_map, plan_path
    blind = plan_path(load_map(PAPER), START[:2], goal).path
    blind = np.concatenate([np.linspace(a, b, 50) for a, b in zip(blind[:-1], blind[1:])])
    assert box_gap(blind).min() < 0.5
    outcome = stack.wait_outcome(SIM_BUDGET)
    m = stack.metrics(outcome)
    assert outcome == 'reached', _logs(stack)
    assert m['collisions'] == 0
    assert box_gap(np.asarray(m['track'])).min() > 0.2   # the disc (0.25 m) never touched it
    # the obstacle layer put the box into the plans: the first one (when the lidar saw it
    # before the goal came) or a replan
    assert box_gap(first).min() > 0.5 or m['replans'] >= 1


def test_new_goal_while_driving_replaces_the_old_one(stack_factory):
    second = (20.0, 9.0)
    stack = stack_factory(goal=GOAL)
    stack.send_goal(*GOAL)
    mon = stack.monitor
    moved = stack.spin(120.0, lambda: mon.last_odom is not None
                       and _dist(mon.last_odom[1:3], START) > 1.5)
    assert moved, _logs(stack)
    assert mon.outcome() is None                           # still on the way to the first goal
    stack.send_goal(*second)
    outcome = stack.wait_outcome(SIM_BUDGET)
    m = stack.metrics(outcome)
    assert outcome == 'reached', _logs(stack)
    assert _dist(m['final_pose'], second) < 0.5
    assert _dist(m['final_pose'], GOAL) > 5.0
    assert m['collisions'] == 0


BAD_GOALS = [((25.0, 21.0), ('occupied', 'obstacle', 'blocked', 'free')),
             ((100.0, 100.0), ('outside', 'map', 'bounds'))]


def test_bad_goals_fail_with_a_reason_and_the_robot_stays(stack_factory):
    """One stack, one bad goal after the other: each fails with its reason on the metrics and
    on /navigation_status, and the robot does not move."""
    stack = stack_factory(goal=BAD_GOALS[0][0])
    mon = stack.monitor
    before = mon.last_odom
    for goal, words in BAD_GOALS:
        stack.send_goal(*goal)
        outcome = stack.wait_outcome(30.0, wall_timeout=60.0)
        assert outcome == 'failed', _logs(stack)
        reason = mon.metrics(outcome)['reason']
        assert any(w in reason.lower() for w in words), (goal, reason)
        status = stack.spin(20.0, lambda: mon.status and mon.status.get('status') == 'failed')
        assert status and mon.status['reason']             # /navigation_status says why
        stack.spin(3.0)                                    # a few more control periods
        assert _dist(mon.last_odom[1:3], before[1:3]) < 0.05
        assert abs(mon.last_odom[3] - before[3]) < 0.05


def test_latched_map_reaches_late_node_and_malformed_map_fails(children, rclpy_context, tmp_path):
    from nav_msgs.msg import OccupancyGrid
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from fusion_nav.nodes.qos import MAP_QOS

    loader = children.start('map_loader',
                            node_command('map_loader', None, {'yaml_filename': PAPER}))
    time.sleep(3.0)                                        # the map is published before we listen
    node = rclpy.create_node('late_listener', context=rclpy_context)
    got = []
    node.create_subscription(OccupancyGrid, '/map', got.append, MAP_QOS)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + 60.0
        while not got and time.monotonic() < deadline and loader.proc.poll() is None:
            executor.spin_once(timeout_sec=0.2)
    finally:
        executor.shutdown()
        node.destroy_node()
    assert got, children.log_tail(loader, 20)
    assert (got[0].info.width, got[0].info.height) == (30, 30)
    assert sum(1 for v in got[0].data if v == 100) > 100

    bad = tmp_path / 'bad.yaml'
    bad.write_text('image: paper.pgm\nresolution: -1\norigin: [0, 0, 0]\nnegate: 0\n'
                   'occupied_thresh: 0.65\nfree_thresh: 0.2\n')
    proc = subprocess.run(node_command('map_loader', None, {'yaml_filename': str(bad)}),
                          env=children.env, capture_output=True, text=True, timeout=60)
    text = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert 'Traceback' not in text
    errors = [line for line in text.splitlines() if 'ERROR' in line]
    assert len(errors) == 1 and 'bad.yaml' in errors[0] and 'resolution' in errors[0], text


def _descendants(pid: int) -> set[int]:
    out = set()
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                with open(f'/proc/{entry}/stat') as f:
                    fields = f.read().rsplit(')', 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.add(int(entry))
    return out


def _cmdline(pid: int) -> str:
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as f:
            return f.read().replace(b'\0', b' ').decode()
    except OSError:
        return ''


@pytest.mark.parametrize('how', ['sigterm', 'child_crash'])
def test_launcher_ends_every_node(ros_env, tmp_path, how):
    """SIGTERM to the launcher, or a node dying mid-run: every node is gone afterwards."""
    argv = [sys.executable, str(REPO / 'scripts' / 'launch.py'), '--map', PAPER,
            '--log-dir', str(tmp_path / 'logs')]
    if how == 'child_crash':
        argv += ['--goal', *map(str, GOAL)]
    proc = subprocess.Popen(argv, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)
    kids: set[int] = set()
    try:
        lines = []
        marker = 'stack up' if how == 'sigterm' else 'goal sent'
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            if marker in line:
                break
        assert any(marker in line for line in lines), ''.join(lines)
        kids = _descendants(proc.pid)
        assert len(kids) == 4
        if how == 'sigterm':
            proc.send_signal(signal.SIGTERM)
        else:
            sim = next(k for k in kids if 'nodes.sim_base' in _cmdline(k))
            os.kill(sim, signal.SIGKILL)
        out, _ = proc.communicate(timeout=60)
        time.sleep(0.5)
        alive = {k: _status(k) for k in kids if _alive(k)}
        assert not alive, (f'still running: {alive}; launcher status {proc.returncode}, '
                           f'output:\n{out}')
        if how == 'child_crash':
            assert proc.returncode == 3, out
            assert 'sim_base exited' in out
            assert 'sim_base died' in out.strip().splitlines()[-1], out   # the last line
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        for kid in _descendants(proc.pid) | kids:
            if _alive(kid):
                os.killpg(kid, signal.SIGKILL)


def test_map_loader_serves_get_map_and_reloads_at_run_time(children, rclpy_context, tmp_path):
    from nav_msgs.msg import OccupancyGrid
    from nav_msgs.srv import GetMap
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from fusion_nav.nodes.qos import MAP_QOS

    other = next(p for p in sorted((REPO / 'maps').glob('*.yaml'))
                 if p.name not in ('paper_30x30.yaml', 'warehouse.yaml'))
    loader = children.start('map_loader',
                            node_command('map_loader', None, {'yaml_filename': PAPER}))
    node = rclpy.create_node('map_client', context=rclpy_context)
    got = []
    node.create_subscription(OccupancyGrid, '/map', got.append, MAP_QOS)
    get_map = node.create_client(GetMap, '/map_server/map')
    set_params = node.create_client(SetParameters, '/map_loader/set_parameters')
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)

    def wait(cond, timeout=60.0):
        return spin_until(executor, cond, loader, timeout)

    def call(client, request):
        return call_service(executor, client, request, loader)

    def set_yaml(path):
        value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=str(path))
        req = SetParameters.Request(parameters=[ParameterMsg(name='yaml_filename', value=value)])
        return call(set_params, req).results[0]

    try:
        assert wait(lambda: got), children.log_tail(loader, 20)
        served = call(get_map, GetMap.Request()).map
        assert (served.info.width, served.info.height) == (30, 30)
        result = set_yaml(other)
        assert result.successful, result.reason
        assert wait(lambda: len(got) >= 2)
        assert (got[-1].info.width, got[-1].info.height) != (30, 30)
        reloaded = (got[-1].info.width, got[-1].info.height)
        result = set_yaml(tmp_path / 'missing.yaml')        # refused, the old map stays
        assert not result.successful and 'missing.yaml' in result.reason
        served = call(get_map, GetMap.Request()).map
        assert (served.info.width, served.info.height) == reloaded
        assert loader.proc.poll() is None
    finally:
        executor.shutdown()
        node.destroy_node()


def test_local_planner_stops_on_stale_scan_and_on_shutdown(children, rclpy_context):
    """Drives along a plan while odometry and scans are fresh; zero velocity as soon as the
    scan goes stale, and a zero command is the last thing it sends when it is stopped."""
    import json as _json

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
    node = rclpy.create_node('lp_driver', context=rclpy_context)
    cmds = []
    node.create_subscription(Twist, '/cmd_vel', cmds.append, DEFAULT_QOS)
    pub_odom = node.create_publisher(Odometry, '/odom', DEFAULT_QOS)
    pub_scan = node.create_publisher(LaserScan, '/scan', SENSOR_QOS)
    pub_plan = node.create_publisher(PathMsg, '/plan', STATUS_QOS)
    pub_keys = node.create_publisher(PathMsg, '/plan_key_points', STATUS_QOS)
    pub_info = node.create_publisher(String, '/plan_info', STATUS_QOS)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    feed = {'scan': True}

    def tick():
        now = node.get_clock().now().to_msg()
        pub_odom.publish(state_to_odometry((0.0, 0.0, 0.0), (0.0, 0.0), now))
        if feed['scan']:
            pub_scan.publish(arrays_to_laserscan(np.full(360, np.inf), -math.pi, 2 * math.pi / 360,
                                                 0.15, 12.0, now))
    node.create_timer(0.05, tick)

    def spin_for(seconds, until=None):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and lp.proc.poll() is None:
            executor.spin_once(timeout_sec=0.05)
            if until is not None and until():
                return True
        return False

    try:
        assert spin_for(60.0, lambda: pub_plan.get_subscription_count() > 0 and cmds), \
            children.log_tail(lp, 20)
        stamp = sec_to_time(1.0)
        path = np.stack([np.linspace(0.0, 5.0, 51), np.zeros(51)], axis=1)
        pub_plan.publish(array_to_path(path, stamp))
        pub_keys.publish(array_to_path(path[[0, -1]], stamp))
        pub_info.publish(String(data=_json.dumps({'status': 'planned', 'stamp': 1.0,
                                                  'goal': [5.0, 0.0], 'goal_yaw': None,
                                                  'plan_id': 1, 'trigger': 'goal'})))
        assert spin_for(30.0, lambda: cmds[-1].linear.x > 0.01), children.log_tail(lp, 20)
        feed['scan'] = False                          # the lidar goes quiet
        assert spin_for(10.0, lambda: cmds[-1].linear.x == 0.0 and cmds[-1].angular.z == 0.0)
        feed['scan'] = True
        assert spin_for(30.0, lambda: cmds[-1].linear.x > 0.01), children.log_tail(lp, 20)
        n = len(cmds)
        os.killpg(lp.proc.pid, signal.SIGINT)
        spin_for(10.0, lambda: lp.proc.poll() is not None)

        def last_is_zero():
            return len(cmds) > n and cmds[-1].linear.x == 0.0 and cmds[-1].angular.z == 0.0

        deadline = time.monotonic() + 5.0             # drain what it sent before exiting
        while not last_is_zero() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert lp.proc.returncode == 0, children.log_tail(lp, 20)
        assert last_is_zero()
    finally:
        executor.shutdown()
        node.destroy_node()


def test_sim_base_stops_without_commands_and_publishes_clock(children, rclpy_context):
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import LaserScan

    from fusion_nav.nodes.convert import time_to_sec
    from fusion_nav.nodes.qos import DEFAULT_QOS, SENSOR_QOS

    sim = children.start('sim_base', node_command('sim_base', None, {
        'map_yaml': PAPER, 'initial_pose': [5.0, 2.0, 1.57], 'real_time_factor': 2.0}))
    node = rclpy.create_node('sim_driver', context=rclpy_context)
    odom, scans = [], []
    node.create_subscription(Odometry, '/odom', odom.append, DEFAULT_QOS)
    node.create_subscription(LaserScan, '/scan', scans.append, SENSOR_QOS)
    pub = node.create_publisher(Twist, '/cmd_vel', DEFAULT_QOS)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    drive = {'on': True}

    def command():
        if drive['on']:
            cmd = Twist()
            cmd.linear.x = 0.3
            pub.publish(cmd)
    node.create_timer(0.05, command)

    def spin_until(cond, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and sim.proc.poll() is None:
            executor.spin_once(timeout_sec=0.05)
            if cond():
                return True
        return False

    try:
        assert spin_until(lambda: odom and odom[-1].twist.twist.linear.x > 0.25, 60.0), \
            children.log_tail(sim, 20)
        drive['on'] = False
        t_stop = time_to_sec(odom[-1].header.stamp)
        assert spin_until(lambda: odom[-1].twist.twist.linear.x == 0.0, 20.0)
        stopped = time_to_sec(odom[-1].header.stamp) - t_stop
        assert 0.4 < stopped < 2.5                    # 0.5 s timeout, then braking at acc_v_max
        y = odom[-1].pose.pose.position.y
        spin_until(lambda: False, 1.0)
        assert odom[-1].pose.pose.position.y == pytest.approx(y, abs=1e-6)
        rate = len(scans) / max(time_to_sec(odom[-1].header.stamp)
                                - time_to_sec(odom[0].header.stamp), 1e-9)
        assert 5.0 < rate < 15.0                      # 10 Hz lidar in simulated time
    finally:
        executor.shutdown()
        node.destroy_node()


def test_global_planner_rejects_bad_goals_and_keeps_answering(children, rclpy_context):
    import json as _json

    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import OccupancyGrid
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from std_msgs.msg import String

    from fusion_nav.nodes.qos import DEFAULT_QOS, MAP_QOS, STATUS_QOS

    children.start('sim_base', node_command('sim_base', None, {'map_yaml': PAPER,
                                                               'initial_pose': [5.0, 2.0, 1.57]}))
    planner = children.start('global_planner',
                             node_command('global_planner', None,
                                          {'use_sim_time': True, 'input_wait': 1.0}))
    node = rclpy.create_node('goal_sender', context=rclpy_context,
                             parameter_overrides=[Parameter('use_sim_time', value=True)])
    infos = []
    node.create_subscription(String, '/plan_info', lambda m: infos.append(_json.loads(m.data)),
                             STATUS_QOS)
    pub = node.create_publisher(PoseStamped, '/goal_pose', DEFAULT_QOS)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)

    def spin_until(cond, seconds=60.0):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and planner.proc.poll() is None:
            executor.spin_once(timeout_sec=0.05)
            if cond():
                return True
        return False

    def send(x, y, frame='map'):
        msg = PoseStamped()
        msg.header.frame_id = frame
        msg.pose.position.x, msg.pose.position.y = x, y
        n = len(infos)
        pub.publish(msg)
        assert spin_until(lambda: len(infos) > n, 30.0), children.log_tail(planner, 20)
        return infos[-1]

    try:
        assert spin_until(lambda: pub.get_subscription_count() > 0
                          and any(i['status'] == 'ready' for i in infos)), \
            children.log_tail(planner, 20)
        info = send(*GOAL)                                  # map_loader is not up yet
        assert info['status'] == 'failed' and 'no map' in info['reason'], info
        children.start('map_loader', node_command('map_loader', None, {'yaml_filename': PAPER}))
        maps = []
        node.create_subscription(OccupancyGrid, '/map', maps.append, MAP_QOS)
        assert spin_until(lambda: maps)
        # the planner says so when it has the map, and that it has sim_base's pose: the
        # launcher sends no goal before
        assert spin_until(lambda: any('map' in i and i.get('pose') for i in infos)), \
            children.log_tail(planner, 20)
        cases = [((math.nan, 3.0, 'map'), 'nan'), ((23.0, 25.0, 'base_link'), 'frame'),
                 ((40.0, 3.0, 'map'), 'outside'), ((25.0, 21.0, 'map'), 'blocked')]
        for (x, y, frame), word in cases:
            info = send(x, y, frame)
            assert info['status'] == 'failed' and word in info['reason'].lower(), info
        info = send(*GOAL)
        assert info['status'] == 'planned' and info['expanded'] > 0, info
        assert planner.proc.poll() is None
    finally:
        executor.shutdown()
        node.destroy_node()
    log = planner.log_path.read_text()
    assert log.count('rejected') == len(cases) + 1        # one warning per rejected goal
    assert 'Traceback' not in log
