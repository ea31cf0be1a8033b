"""Faults during a full navigation run (fusion_nav.launcher.Stack on the paper map), each judged
from the robot's outcome and the simulator's ground truth:

- the lidar goes quiet for 4 s while driving (sim_base ``scan_dropout``): the robot stops
  within the local planner's scan timeout plus one control period and the lockstep horizon
  (plus the braking time the base's acceleration limit needs), stays still, resumes and
  reaches the goal;
- the local planner, then the global planner, is SIGKILLed mid-run with ``respawn``: each is
  restarted (one launcher line naming it) and the run still ends 'reached';
- the map_loader reloads a map with a new wall across the planned path: the global planner
  replans (trigger 'map') around the wall and the robot reaches the goal.

Every run: no collision, no Traceback in any node's log, every child reaped. The simulator
runs in lockstep, so a loaded machine slows the runs down instead of changing them; the goal
(3, 12) is 10 m north of the start (5, 2), about 30 s simulated, at 8x real time.
"""
from __future__ import annotations

import io
import math
import os
from pathlib import Path
import signal

import numpy as np
from processes import alive as _alive
import pytest
from ros_fixtures import REPO, call_with_retry

pytest.importorskip('rclpy')
pytestmark = [pytest.mark.ros, pytest.mark.slow]

from fusion_nav.launcher import LaunchOptions, Stack  # noqa: E402

PAPER = str(REPO / 'maps' / 'paper_30x30.yaml')
START = (5.0, 2.0, 1.57)
GOAL = (3.0, 12.0)
RTF = 8.0
LOCKSTEP_HORIZON = 0.35     # [s] sim_base's lockstep_horizon default
SIM_BUDGET = 150.0          # [s] simulated: ~10 m at 0.4 m/s is ~30 s, the faults add a few


@pytest.fixture
def make_stack(ros_env, tmp_path):
    """Start a Stack (lockstep, RTF 4, launcher lines into ``stack.out``); every child it ever
    started is checked for being reaped after ``close``."""
    stacks = []

    def make(**kw) -> Stack:
        extra = kw.pop('extra', {})
        extra.setdefault('sim_base', {})['lockstep'] = True
        opts = LaunchOptions(map=PAPER, start=START, goal=GOAL, rtf=RTF,
                             log_dir=str(tmp_path / 'logs'), extra=extra, **kw)
        stack = Stack(opts, env=ros_env, out=io.StringIO())
        stack.procs = []                    # every child process, restarted ones included
        stacks.append(stack)
        stack.start()
        stack.procs += [c.proc for c in stack.children.children]
        return stack
    try:
        yield make
    finally:
        for stack in stacks:
            stack.procs += [c.proc for c in stack.children.children]
            stack.close()
            for proc in stack.procs:
                assert proc.returncode is not None, proc.args
                assert not _alive(proc.pid), proc.args


def _logs(stack) -> str:
    return '\n'.join(f'--- {p.name}\n{p.read_text(errors="replace")[-3000:]}'
                     for p in sorted(Path(stack.children.log_dir).glob('*.log')))


def _assert_no_traceback(stack) -> None:
    for path in Path(stack.children.log_dir).glob('*.log'):
        text = path.read_text(errors='replace')
        assert 'Traceback' not in text, f'{path.name}:\n{text[-3000:]}'


def _dist(a, b) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def _moved(stack, metres: float, wall: float = 120.0) -> None:
    """Spin until the robot is ``metres`` from where it is now."""
    mon = stack.monitor
    assert stack.spin(wall, lambda: mon.last_odom is not None), _logs(stack)
    here = mon.last_odom[1:3]
    assert stack.spin(wall, lambda: _dist(mon.last_odom[1:3], here) > metres), _logs(stack)


def _call(stack, srv_type, service: str, request):
    client = stack.monitor.create_client(srv_type, service)
    try:
        return call_with_retry(stack.spin, client, request)
    finally:
        stack.monitor.destroy_client(client)


def _get_params(stack, node: str, names: list[str]) -> dict:
    """The running node's values of ``names`` (its GetParameters service)."""
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python
    res = _call(stack, GetParameters, f'/{node}/get_parameters',
                GetParameters.Request(names=names))
    return {n: parameter_value_to_python(v) for n, v in zip(names, res.values)}


def _set_param(stack, node: str, name: str, value) -> None:
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    result = _call(stack, SetParameters, f'/{node}/set_parameters', req).results[0]
    assert result.successful, result.reason


def _finish(stack) -> dict:
    outcome = stack.wait_outcome(SIM_BUDGET)
    m = stack.metrics(outcome)
    assert outcome == 'reached', _logs(stack)
    assert m['collisions'] == 0
    assert _dist(m['final_pose'], GOAL) < 0.5
    _assert_no_traceback(stack)
    return m


# ============================================================================ sensor dropout
def test_scan_dropout_stops_the_robot_then_it_resumes_and_arrives(make_stack):
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import LaserScan

    from fusion_nav.core.control.presets import load_preset
    from fusion_nav.nodes import resolve_preset
    from fusion_nav.nodes.convert import time_to_sec

    stack = make_stack()
    mon = stack.monitor
    odom, scans = [], []                   # (t, v, w) ground truth; scan stamps
    # nothing lost while the test is busy: at RTF 8 odometry comes at 400 Hz of wall time, and
    # on a loaded machine this process takes it seconds late
    deep = {r: QoSProfile(depth=20000, reliability=r)
            for r in (ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT)}
    mon.create_subscription(Odometry, 'odom', lambda m: odom.append(
        (time_to_sec(m.header.stamp), m.twist.twist.linear.x, m.twist.twist.angular.z)),
        deep[ReliabilityPolicy.RELIABLE])
    mon.create_subscription(LaserScan, 'scan', lambda m: scans.append(
        time_to_sec(m.header.stamp)), deep[ReliabilityPolicy.BEST_EFFORT])
    lp = _get_params(stack, 'local_planner', ['scan_timeout', 'control_period', 'preset'])
    robot, _ = load_preset(resolve_preset(lp['preset']))
    period = lp['control_period'] if lp['control_period'] > 0.0 else robot.dt
    scan_timeout = lp['scan_timeout']
    # silent for longer than it takes to stop (scan_timeout + period + lockstep horizon +
    # braking ~2.5 s for the XQ-5), so the robot is at rest before the scans return
    dropout = 4.0

    stack.send_goal(*GOAL)
    _moved(stack, 2.0)                     # driving at speed
    assert stack.spin(30.0, lambda: odom and odom[-1][1] > 0.3), _logs(stack)
    t0 = mon.sim_time() + 2.0              # ahead of the service call's latency
    _set_param(stack, 'sim_base', 'scan_dropout', [t0, dropout])
    assert stack.spin(120.0, lambda: scans and scans[-1] > t0 + dropout + 1.0), _logs(stack)
    # this process may take the 400 Hz odometry well behind the scans: let it catch up
    assert stack.spin(120.0, lambda: odom and odom[-1][0] > t0 + dropout + 1.0), _logs(stack)
    _finish(stack)

    t_scan = np.asarray(scans)
    # the injected silence is the one gap around t0 (this best-effort subscription may lose a
    # scan elsewhere on a loaded machine)
    gap = np.flatnonzero((np.diff(t_scan) > 0.5) & (t_scan[1:] > t0 - 2.0)
                         & (t_scan[:-1] < t0 + dropout + 2.0))
    assert len(gap) == 1, [(t_scan[k], t_scan[k + 1]) for k in gap]
    last, back = t_scan[gap[0]], t_scan[gap[0] + 1]
    scan_period = float(np.median(np.diff(t_scan)))
    eps = 1e-6                                       # stamps are whole nanoseconds
    assert t0 - scan_period - eps <= last <= t0 + eps   # silent from t0 ...
    assert t0 + dropout - eps <= back <= t0 + dropout + scan_period + eps   # ... for 4 s
    track = np.asarray(odom)
    t, v, w = track.T
    window = t[(t > last - 1.0) & (t < back + 1.0)]
    assert len(window) > 1 and np.diff(window).max() < 0.1, 'odometry lost by the test'
    v_last = float(abs(v[t <= last][-1]))
    assert v_last > 0.3                              # it was driving when the lidar went quiet
    # it drives on with the last scan until that is older than scan_timeout ...
    early = (t > last) & (t < last + scan_timeout - 0.05)
    assert (np.abs(v[early]) > 0.1).all(), v[early]
    # ... then the command is zero within one control period: the base starts braking (at
    # most a few 20 ms physics steps of message latency later) ...
    stopped = (t > last) & (t <= back) & (np.abs(v) < 1e-6) & (np.abs(w) < 1e-6)
    assert stopped.any(), 'never at rest while the lidar was silent'
    k_stop = int(np.flatnonzero(stopped)[0])
    k = k_stop                               # back to where the speed last did not fall
    while k > 0 and v[k - 1] > v[k]:
        k -= 1
    t_brake, t_stop = t[k], t[k_stop]
    # (in lockstep the physics may run LOCKSTEP_HORIZON past the last command it had)
    assert t_brake - last <= scan_timeout + period + LOCKSTEP_HORIZON, t_brake - last
    # ... at its acceleration limit, at rest (ground truth) within v / acc_v_max
    brake = v_last / robot.acc_v_max
    print(f'after the last scan: braking at {t_brake - last:.2f} s, at rest at '
          f'{t_stop - last:.2f} s (scan_timeout {scan_timeout:g} s, control period {period:g} '
          f's, braking {brake:.2f} s)')
    assert t_stop - t_brake <= brake + 0.1
    still = (t >= t_stop) & (t <= back)
    assert np.abs(v[still]).max() < 1e-6 and np.abs(w[still]).max() < 1e-6
    assert (np.abs(v[t > back]) > 0.2).any()         # resumed after the lidar was back


# ============================================================================ a node killed
def test_killed_planners_are_restarted_and_the_run_is_reached(make_stack):
    stack = make_stack(respawn=3)
    stack.send_goal(*GOAL)
    _moved(stack, 1.5)
    for name in ('local_planner', 'global_planner'):
        child = next(c for c in stack.children.children if c.name == name)
        os.kill(child.proc.pid, signal.SIGKILL)
        assert stack.spin(30.0, lambda: any(c.name == name and c.proc is not child.proc
                                            for c in stack.children.children)), _logs(stack)
        new = next(c for c in stack.children.children if c.name == name)
        stack.procs.append(new.proc)
        assert child.proc.returncode == -signal.SIGKILL
        _moved(stack, 1.5)                   # driving again before the next fault
    _finish(stack)
    out = stack.out.getvalue()
    for name in ('local_planner', 'global_planner'):
        assert f'{name} exited with status -9, restarting it (1/3)' in out, out
    assert stack.restarts == {'local_planner': 1, 'global_planner': 1}


# ============================================================================ map reload
WALL_ROW, WALL_COLS = 8, (1, 6)      # cells (col i, row j) of the new wall: y = 8, x = 1..6


def _walled_map(tmp_path) -> tuple[str, tuple[float, float, float, float]]:
    """The paper map with a wall across the start's corridor north of it, written to tmp_path;
    the wall's rectangle xmin, ymin, xmax, ymax [m]."""
    from fusion_nav.core.maps.map_io import load_map, save_map
    grid = load_map(PAPER)
    data = np.array(grid.data)
    assert (data[WALL_ROW, WALL_COLS[0]:WALL_COLS[1] + 1] == 0).all()
    data[WALL_ROW, WALL_COLS[0]:WALL_COLS[1] + 1] = 100
    path = tmp_path / 'paper_walled.yaml'
    save_map(grid.with_data(data), path)
    ox, oy, _ = grid.origin
    res = grid.resolution
    rect = (ox + WALL_COLS[0] * res, oy + WALL_ROW * res,
            ox + (WALL_COLS[1] + 1) * res, oy + (WALL_ROW + 1) * res)
    return str(path), rect


def _clearance(points: np.ndarray, rect) -> float:
    """Smallest distance [m] of the polyline ``points`` (sampled every 2 cm) to ``rect``
    (0 inside it)."""
    pts = [points[:1]]
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / 0.02)))
        pts.append(a + (b - a) * np.linspace(0.0, 1.0, n + 1)[1:, None])
    p = np.vstack(pts)
    x0, y0, x1, y1 = rect
    dx = np.maximum(np.maximum(x0 - p[:, 0], p[:, 0] - x1), 0.0)
    dy = np.maximum(np.maximum(y0 - p[:, 1], p[:, 1] - y1), 0.0)
    return float(np.hypot(dx, dy).min())


def test_map_reloaded_while_driving_replans_around_the_new_wall(make_stack, tmp_path):
    from nav_msgs.msg import Path as PathMsg

    from fusion_nav.nodes.convert import path_to_array, time_to_sec
    from fusion_nav.nodes.qos import STATUS_QOS

    walled, rect = _walled_map(tmp_path)
    stack = make_stack()
    mon = stack.monitor
    plans = {}                              # header stamp -> points
    mon.create_subscription(PathMsg, 'plan', lambda m: plans.__setitem__(
        time_to_sec(m.header.stamp), path_to_array(m)[:, :2]) if m.poses else None, STATUS_QOS)
    stack.send_goal(*GOAL)

    def planned(trigger):
        return [i for i in mon.infos if i.get('status') == 'planned'
                and i.get('trigger') == trigger and i['stamp'] in plans]
    assert stack.spin(60.0, lambda: planned('goal')), _logs(stack)
    first = plans[planned('goal')[0]['stamp']]
    assert _clearance(first, rect) == 0.0   # the first plan runs through the future wall
    _moved(stack, 1.0)
    assert mon.last_odom[2] < rect[1] - 2.0  # still well south of it
    n_track = len(mon.track)
    _set_param(stack, 'map_loader', 'yaml_filename', walled)
    assert stack.spin(60.0, lambda: planned('map')), _logs(stack)
    new = plans[planned('map')[0]['stamp']]
    radius = 0.25                           # the XQ-5 disc
    assert _clearance(new, rect) >= radius, _clearance(new, rect)
    assert _dist(new[-1], GOAL) < 0.5
    _finish(stack)
    track = np.asarray(mon.track)[n_track:, 1:3]
    assert _clearance(track, rect) > 0.0    # the robot drove around it, never through
    log = (Path(stack.children.log_dir) / 'global_planner.log').read_text()
    assert '(map)' in log, log[-2000:]
    loader = (Path(stack.children.log_dir) / 'map_loader.log').read_text()
    assert loader.count('published map') == 2, loader
