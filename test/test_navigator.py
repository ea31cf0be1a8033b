"""The core navigator's two halves (fusion_nav.core.navigation), ROS-free, clock-free.

The expected behaviour is written out here from the specification (Nav2's recovery order,
the obstacle layer's rules), not derived from the code under test.
"""
from __future__ import annotations

from dataclasses import replace
import math

import numpy as np
import pytest

from fusion_nav.core import ConfigError, GridMap, load_preset
from fusion_nav.core.navigation.config import (
    NavigatorConfig,
    ObstacleLayerConfig,
    PlannerConfig,
    SupervisorConfig,
    TrackerConfig,
)
from fusion_nav.core.navigation.global_navigator import GlobalNavigator, Plan
from fusion_nav.core.navigation.obstacle_layer import ObstacleLayer
from fusion_nav.core.navigation.supervisor import LocalSupervisor, TrackMonitor

ROBOT, DWA = load_preset('xq5')


def _room(n: int = 40, res: float = 0.25) -> GridMap:
    data = np.zeros((n, n), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    return GridMap(data, res)


def _plan(goal=(8.0, 5.0), start=(2.0, 5.0), goal_id=1, plan_id=1) -> Plan:
    path = np.stack([np.linspace(start[0], goal[0], 61), np.linspace(start[1], goal[1], 61)], 1)
    return Plan(plan_id, goal_id, 0.0, tuple(goal), None, path, path[[0, -1]], path, 'goal',
                (start[0], start[1], 0.0))


# ---------------------------------------------------------------- the recovery ladder
def test_a_robot_that_cannot_move_climbs_the_recovery_ladder_in_nav2_order_then_gives_up():
    sup = LocalSupervisor(ROBOT, DWA)
    sup.on_plan(0.0, _plan())
    pose, t, seen = np.array([2.0, 5.0, 0.0]), 0.0, []
    commands = {}
    while sup.status not in ('failed',) and t < 600.0:
        sup.set_odom(t, pose, np.zeros(2))              # the base never moves (stuck wheels)
        sup.set_scan(t, np.zeros((0, 2)))
        cmd = sup.step(t)
        if sup.recovery and (not seen or seen[-1] != sup.recovery):
            seen.append(sup.recovery)
        if sup.recovery:
            commands.setdefault(sup.recovery, []).append((cmd.v, cmd.w))
        if sup.request is not None:                     # the global side answers: same plan
            sup.on_plan(t, replace(_plan(), plan_id=len(seen) + 1))
        t = round(t + ROBOT.dt, 6)
    assert seen == ['clear_layer', 'replan', 'backup', 'rotate', 'wait']
    assert sup.status == 'failed' and 'gave up after 5 recoveries' in sup.reason
    assert min(v for v, _ in commands['backup']) < 0.0          # backing up drives backwards
    assert all(v == 0.0 for v, _ in commands['wait'] + commands['rotate'])


def test_the_ladder_is_configurable_and_empty_means_give_up_at_once():
    sup = LocalSupervisor(ROBOT, DWA, cfg=SupervisorConfig(recoveries=('wait',), wait_time=1.0))
    sup.on_plan(0.0, _plan())
    t = 0.0
    while sup.status != 'failed' and t < 200.0:
        sup.set_odom(t, (2.0, 5.0, 0.0), (0.0, 0.0))
        sup.set_scan(t, np.zeros((0, 2)))
        sup.step(t)
        t += ROBOT.dt
    assert sup.recoveries == 1 and sup.status == 'failed'
    with pytest.raises(ConfigError, match='unknown recovery'):
        SupervisorConfig(recoveries=('spin_forever',))


def test_circling_is_detected_from_the_track_even_when_replans_keep_coming():
    mon = TrackMonitor(SupervisorConfig())
    w = 0.5                                   # rad/s on a 1 m circle 5 m from the goal
    why, t = '', 0.0
    while not why and t < 60.0:
        a = w * t
        pose = np.array([math.cos(a), math.sin(a), a + math.pi / 2])
        goal_dist = float(np.hypot(pose[0] - 6.0, pose[1]))
        if int(t) % 2 == 0 and abs(t - round(t)) < 1e-9:
            mon.new_plan()                    # a replan every 2 s resets the plan progress
        why = mon.update(t, pose, goal_dist, 0.0)
        t = round(t + 0.1, 6)
    assert why.startswith('circling')
    # one full turn at 0.5 rad/s takes 12.6 s; the best goal distance stops improving at once
    assert 2 * math.pi / w - 1.0 <= t <= 2 * math.pi / w + 6.0


def test_driving_straight_at_the_goal_is_never_a_failure():
    mon = TrackMonitor(SupervisorConfig())
    for k in range(600):
        t = 0.1 * k
        assert mon.update(t, np.array([0.04 * k, 0.0, 0.0]), 30.0 - 0.04 * k, 0.04 * k) == ''


def test_stale_pose_or_scan_stops_the_robot_by_header_stamp():
    sup = LocalSupervisor(ROBOT, DWA, cfg=SupervisorConfig(odom_timeout=0.5, scan_timeout=1.0))
    sup.on_plan(0.0, _plan())
    sup.set_odom(10.0, (2.0, 5.0, 0.0), (0.2, 0.0))
    sup.set_scan(10.0, np.zeros((0, 2)))
    assert sup.step(10.1).v > 0.0
    cmd = sup.step(10.7)                      # the pose is 0.7 s old
    assert (cmd.v, cmd.w) == (0.0, 0.0) and 'pose' in cmd.reason
    sup.set_odom(11.4, (2.0, 5.0, 0.0), (0.0, 0.0))
    cmd = sup.step(11.5)                      # the scan is 1.5 s old
    assert (cmd.v, cmd.w) == (0.0, 0.0) and 'scan' in cmd.reason


def test_a_plan_of_an_ended_goal_is_not_followed():
    sup = LocalSupervisor(ROBOT, DWA)
    sup.on_plan(0.0, _plan(goal_id=3))
    sup.on_goal_failed(1.0, 'given up')
    assert not sup.on_plan(2.0, _plan(goal_id=3, plan_id=2))
    assert sup.on_plan(3.0, _plan(goal_id=4, plan_id=3)) and sup.status == 'following'


# ---------------------------------------------------------------- the global navigator
def _scan_at_wall(x_hit: float, pose=(2.0, 5.0, 0.0)):
    """One beam straight ahead hitting at x_hit, the rest without return."""
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    ranges = np.full(360, np.inf)
    ranges[180] = x_hit - pose[0]
    return pose, ranges, angles


def test_a_sensed_obstacle_on_the_plan_asks_for_a_replan_around_it():
    nav = GlobalNavigator(ROBOT)
    nav.set_map(_room())
    nav.set_pose(0.0, (2.0, 5.0, 0.0))
    nav.set_goal(0.0, (8.0, 5.0))
    first = nav.step(0.0)
    assert first.kind == 'planned' and first.plan.trigger == 'goal'
    np.testing.assert_allclose(first.plan.path[-1], (8.0, 5.0))     # ends at the exact goal
    pose, ranges, angles = _scan_at_wall(5.0)
    # within replan_min_interval (2 s) of the first plan the replan is deferred, not dropped
    assert not nav.update_scan(1.0, pose, ranges, angles, 0.15, 12.0)
    assert nav.step(1.5) is None and not nav.tick(1.9)
    assert nav.tick(2.1)
    second = nav.step(2.1)
    assert second.kind == 'planned' and second.plan.trigger == 'blocked_path'
    # the new path keeps the planning radius from the sensed cell (an independent distance)
    hit = np.array([5.0 + 0.05, 5.0])
    clearance = np.hypot(*(second.plan.raw_path - hit).T).min()
    assert clearance >= ROBOT.radius + PlannerConfig().inflation - 0.25


def test_a_new_goal_resets_the_layer_and_clear_layer_forgets_marks_near_the_robot():
    nav = GlobalNavigator(ROBOT, layer=ObstacleLayerConfig(clear_around_radius=2.0))
    nav.set_map(_room())
    nav.set_pose(0.0, (2.0, 5.0, 0.0))
    nav.set_goal(0.0, (8.0, 5.0))
    nav.step(0.0)
    pose, ranges, angles = _scan_at_wall(3.5)                         # 1.5 m ahead
    ranges[270] = 3.0                                                # and 3 m to the left
    nav.update_scan(0.5, pose, ranges, angles, 0.15, 12.0)
    assert nav.layer.marked.sum() == 2
    assert nav.on_status(1.0, {'status': 'blocked', 'request': 'clear_layer', 'request_id': 1,
                               'goal_id': 1})
    left = nav.layer.marked_points()
    assert len(left) == 1 and left[0][1] > 7.5                       # the far one is kept
    assert not nav.on_status(1.2, {'status': 'blocked', 'request': 'clear_layer',
                                   'request_id': 1, 'goal_id': 1})   # the same request again
    nav.update_scan(2.0, *_scan_at_wall(3.5), 0.15, 12.0)   # the left beam has no return now
    pts = nav.layer.marked_points()
    assert len(pts) == 1 and abs(pts[0][1] - 5.0) < 0.25 and 3.5 < pts[0][0] < 3.8
    nav.set_goal(3.0, (8.0, 7.0))
    assert not nav.layer.marked.any()


def test_marks_not_seen_again_decay_in_caller_time():
    layer = ObstacleLayer(_room(), ObstacleLayerConfig(decay_time=5.0))
    pose, ranges, angles = _scan_at_wall(5.0)
    layer.update(0.0, pose, ranges, angles, 0.15, 12.0)
    assert layer.marked.sum() == 1
    blind = np.full(360, np.nan)                                     # no information at all
    layer.update(4.9, pose, blind, angles, 0.15, 12.0)
    assert layer.marked.sum() == 1
    layer.update(5.1, pose, blind, angles, 0.15, 12.0)
    assert layer.marked.sum() == 0


def test_the_footprint_is_kept_clear():
    layer = ObstacleLayer(_room(), ObstacleLayerConfig(footprint_radius=0.35))
    pose, ranges, angles = _scan_at_wall(2.3)                         # 0.3 m ahead of the robot
    layer.update(0.0, pose, ranges, angles, 0.15, 12.0)
    assert not layer.marked.any()
    pose, ranges, angles = _scan_at_wall(2.6)                         # 0.6 m: outside
    layer.update(0.0, pose, ranges, angles, 0.15, 12.0)
    assert layer.marked.sum() == 1


def test_missing_inputs_fail_the_goal_after_input_wait_of_caller_time():
    nav = GlobalNavigator(ROBOT, nav=NavigatorConfig(input_wait=5.0))
    nav.set_goal(100.0, (3.0, 3.0))
    assert nav.take_job(104.0) is None
    ev = nav.take_job(105.5)
    assert ev.kind == 'failed' and 'no map' in ev.reason


def test_replan_failures_keep_the_plan_then_give_up():
    data = np.zeros((40, 40), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    grid = GridMap(data, 0.25)
    nav = GlobalNavigator(ROBOT, nav=NavigatorConfig(max_replan_failures=2))
    nav.set_map(grid)
    nav.set_pose(0.0, (2.0, 5.0, 0.0))
    nav.set_goal(0.0, (8.0, 5.0))
    assert nav.step(0.0).kind == 'planned'
    walled = data.copy()
    walled[:, 20] = 100                                             # the room is cut in two
    nav.set_map(GridMap(walled, 0.25))
    kinds = []
    for k in range(2):
        nav.on_status(1.0 + k, {'status': 'blocked', 'request': 'replan', 'request_id': k + 1,
                                'goal_id': 1})
        kinds.append(nav.step(1.0 + k).kind)
    assert kinds == ['replan_failed', 'failed']
    assert nav.goal is None


# ---------------------------------------------------------------- looking for shortcuts
def _detour_plan(goal_id: int) -> Plan:
    """From (2, 5) up to y = 8, across and down to (8, 5): 3 + 6 + 3 = 12 m."""
    corners = np.array([[2.0, 5.0], [2.0, 8.0], [8.0, 8.0], [8.0, 5.0]])
    path = np.concatenate([np.linspace(a, b, 31)[:-1] for a, b in zip(corners, corners[1:])]
                          + [corners[-1:]])
    return Plan(7, goal_id, 0.0, (8.0, 5.0), None, path, corners, path, 'goal',
                (2.0, 5.0, math.pi / 2))


def _navigator_on_detour(**cfg) -> GlobalNavigator:
    nav = GlobalNavigator(ROBOT, nav=NavigatorConfig(**cfg))
    nav.set_map(_room())
    nav.set_pose(0.0, (2.0, 5.0, 0.0))
    goal_id = nav.set_goal(0.0, (8.0, 5.0))
    assert nav.step(0.0).kind == 'planned'
    nav.adopt(_detour_plan(goal_id))
    return nav


def test_a_periodic_replan_follows_a_route_shortcut_gain_shorter_and_keeps_the_plan_otherwise():
    nav = _navigator_on_detour(replan_period=2.0, shortcut_gain=1.0)
    assert not nav.tick(1.9)                          # the period counts from the goal
    assert nav.tick(2.0)
    ev = nav.step(2.0)
    # the straight 6 m against the 12 m detour: followed
    assert ev.kind == 'planned' and ev.plan.trigger == 'period'
    assert abs(np.hypot(*np.diff(ev.plan.path, axis=0).T).sum() - 6.0) < 0.3
    # made on the static map alone (no sensed marks): no shorter way can appear, no looking
    assert not ev.plan.info['marked'] and not nav.tick(4.0) and not nav.tick(6.0)
    # made with a sensed mark (far off the way): looked for again, nothing shorter, kept
    nav = _navigator_on_detour(replan_period=2.0, shortcut_gain=1.0)
    nav.layer.marked[35, 35], nav.layer.seen[35, 35] = True, 0.0
    assert nav.tick(2.0) and nav.step(2.0).plan.info['marked']
    straight = nav.plan
    assert nav.tick(4.0) and nav.step(4.0) is None
    assert nav.plan is straight and nav.replans == 1
    # facing up the detour, the straight route to the right costs a quarter turn as well,
    # pi / 2 x v_max / w_max = 1.2 m: it saves 12 - 6 - 1.2 = 4.8 m
    for gain, follows in ((5.2, False), (4.4, True)):
        nav = _navigator_on_detour(replan_period=2.0, shortcut_gain=gain)
        nav.set_pose(1.0, (2.0, 5.0, math.pi / 2))
        assert nav.tick(2.0)
        ev = nav.step(2.0)
        assert (ev is not None and ev.plan.trigger == 'period') == follows, gain
    nav = _navigator_on_detour(replan_period=0.0)
    assert not nav.tick(100.0)                        # period 0: never


def test_a_periodic_replan_that_finds_no_way_keeps_the_plan_and_is_no_failure():
    nav = _navigator_on_detour(replan_period=1.0, max_replan_failures=2)
    detour = nav.plan
    nav.layer.marked[:, 20] = True                    # sensed marks cut the room in two
    nav.layer.seen[:, 20] = 10.0
    for t in (1.0, 2.0, 3.0, 4.0):
        assert nav.tick(t) and nav.step(t) is None
    assert nav.plan is detour and nav.goal is not None


# ---------------------------------------------------------------- moving obstacles
def _disc_scan(origin, cx, cy, r, beams=360):
    """Returns of a full-turn scan from ``origin`` against one disc (world points)."""
    ang = np.linspace(-math.pi, math.pi, beams, endpoint=False)
    d = np.stack((np.cos(ang), np.sin(ang)), 1)
    rel = np.array([cx, cy]) - np.asarray(origin, float)
    b = d @ rel
    disc = b * b - (rel @ rel - r * r)
    t = np.where(disc >= 0.0, b - np.sqrt(np.maximum(disc, 0.0)), np.inf)
    ok = np.isfinite(t) & (t > 0.0)
    return np.asarray(origin, float) + d[ok] * t[ok, None]


def test_a_disc_coming_head_on_gives_an_emergency_in_the_status_and_bad_input_stops():
    """A disc drives at the robot at 0.6 m/s: the supervisor stops, backs away or swerves,
    says 'emergency' in its status, and the robot (moved as a unicycle by each command) never
    comes within the two radii of the disc; NaN/inf points are dropped; odometry that stops:
    stop."""
    sup = LocalSupervisor(ROBOT, DWA)
    sup.set_map(_room())
    sup.on_plan(0.0, _plan())
    pose, vel, reasons = np.array([2.0, 5.0, 0.0]), np.array([0.0, 0.0]), []
    for k in range(20):
        t = 0.3 * k
        sup.set_odom(t, pose, vel)
        pts = _disc_scan(pose[:2], 5.5 - 0.6 * t, 5.0, 0.3)
        pts[::7] = np.nan
        pts[1::9] = np.inf
        sup.set_scan(t, pts)
        cmd = sup.step(t)
        reasons.append(sup.status_dict()['reason'])
        vel = np.array([cmd.v, cmd.w])
        for _ in range(3):
            pose = pose + [cmd.v * 0.1 * math.cos(pose[2]), cmd.v * 0.1 * math.sin(pose[2]),
                           cmd.w * 0.1]
            tau = t + 0.1 * (_ + 1)
            assert math.hypot(pose[0] - (5.5 - 0.6 * tau), pose[1] - 5.0) > 0.3 + ROBOT.radius
    assert any(r.startswith('emergency') for r in reasons), reasons
    cmd = sup.step(5.7 + 1.0)                   # odometry stopped 1 s ago
    assert (cmd.v, cmd.w) == (0.0, 0.0) and 'pose' in cmd.reason and 'stale' in cmd.reason


def test_a_new_map_is_replanned_on_at_once_whenever_the_last_plan_was_made():
    """A map replaced while a goal is active is planned on at the next step, also when the
    current plan was made after the goal (the usual case: planning takes time)."""
    data = np.zeros((40, 40), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    nav = GlobalNavigator(ROBOT)
    nav.set_map(GridMap(data, 0.25))
    nav.set_pose(0.0, (2.0, 5.0, 0.0))
    nav.set_goal(0.0, (8.0, 5.0))
    assert nav.step(3.0).kind == 'planned'                          # 3 s after the goal
    walled = data.copy()
    walled[4:36, 20] = 100                                          # a wall across the room
    nav.set_map(GridMap(walled, 0.25))
    ev = nav.step(3.1)
    assert ev is not None and ev.kind == 'planned' and ev.trigger == 'map'
    cells = np.floor(np.asarray(ev.plan.path) / 0.25).astype(int)  # (col, row) of each point
    assert not (walled[cells[:, 1], cells[:, 0]] == 100).any()


def test_the_obstacle_layer_tracker_takes_the_navigators_tracker_settings():
    """The tracker settings given to the navigator (a node's tracker_* parameters) reach the
    obstacle layer's tracker, at start and when they change while a map is loaded."""
    off = TrackerConfig(enabled=False)
    nav = GlobalNavigator(ROBOT, tracker=off)
    nav.set_map(_room())
    assert nav.layer.tracker.cfg is off
    on = TrackerConfig(gate=2.5)
    nav.configure(PlannerConfig(), NavigatorConfig(), ObstacleLayerConfig(), on)
    assert nav.layer.tracker.cfg is on
    nav.set_map(_room(30))
    assert nav.layer.tracker.cfg is on
    nav.configure(PlannerConfig(), NavigatorConfig(), ObstacleLayerConfig())
    assert nav.layer.tracker.cfg is on
