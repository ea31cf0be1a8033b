"""Fusion controller in a tiny kinematic loop of its own (eq. 6 via ``step``, static points)."""
import math

import numpy as np
import pytest

from fusion_nav.core.control.controller import ControllerConfig, FusionController, NavStatus
from fusion_nav.core.control.presets import load_preset
from fusion_nav.core.control.robot import step
from fusion_nav.core.errors import ConfigError

ROBOT, DWA = load_preset('paper')
SENSOR_RANGE = 8.0


def box(cx, cy, w, h, spacing=0.05):
    xs = np.arange(cx - w / 2, cx + w / 2 + 1e-9, spacing)
    ys = np.arange(cy - h / 2, cy + h / 2 + 1e-9, spacing)
    return np.concatenate([np.c_[xs, np.full_like(xs, cy - h / 2)],
                           np.c_[xs, np.full_like(xs, cy + h / 2)],
                           np.c_[np.full_like(ys, cx - w / 2), ys],
                           np.c_[np.full_like(ys, cx + w / 2), ys]])


def polyline(points, spacing=0.1):
    pts = np.asarray(points, float)
    out = [pts[0]]
    for a, b in zip(pts[:-1], pts[1:]):
        n = max(1, int(math.ceil(np.hypot(*(b - a)) / spacing)))
        out.extend(a + (b - a) * k / n for k in range(1, n + 1))
    return np.array(out)


def drive(ctrl, obstacles, start=(0.0, 0.0, 0.0), t_max=120.0):
    """Run until the controller leaves FOLLOWING; returns (last output, track, reasons)."""
    obstacles = np.asarray(obstacles, float).reshape(-1, 2)
    pose, vel, t = np.array(start, float), np.zeros(2), 0.0
    track, reasons = [pose.copy()], []
    while t < t_max:
        near = obstacles[((obstacles - pose[:2]) ** 2).sum(1) <= SENSOR_RANGE ** 2]
        out = ctrl.update(t, pose, vel, near)
        reasons.append(out.reason)
        if out.status is not NavStatus.FOLLOWING:
            break
        vel = np.array([out.v, out.w])
        pose = step(pose, out.v, out.w, ROBOT.dt)
        t += ROBOT.dt
        track.append(pose.copy())
    return out, np.array(track), reasons


def min_gap(track, obstacles):
    if len(obstacles) == 0:
        return np.inf
    return float(np.sqrt(((track[:, None, :2] - obstacles[None]) ** 2).sum(-1)).min())


def test_drives_through_key_points_on_an_open_field():
    kp = np.array([[0, 0], [3, 0], [3, 3]], float)
    ctrl = FusionController(ROBOT, DWA, ControllerConfig())
    ctrl.set_path(kp, polyline(kp))
    out, track, _ = drive(ctrl, np.zeros((0, 2)))
    assert out.status is NavStatus.REACHED
    assert np.hypot(*(track[-1, :2] - kp[-1])) <= 0.25
    assert np.hypot(*(track[:, :2] - kp[1]).T).min() <= 0.5          # passed by the corner
    assert track[:, 0].max() < 4.2             # overshoot at 1 m/s with 0.4 m/s^2 is bounded


def test_avoids_a_box_of_points_on_the_path():
    obs = box(3.0, 0.0, 1.0, 1.0)
    kp = np.array([[0, 0], [6, 0]], float)
    ctrl = FusionController(ROBOT, DWA)
    ctrl.set_path(kp, polyline(kp))
    out, track, _ = drive(ctrl, obs)
    assert out.status is NavStatus.REACHED, out.reason
    assert min_gap(track, obs) > ROBOT.radius
    assert np.abs(track[:, 1]).max() > 0.5                            # went around


def test_key_point_inside_a_sensed_obstacle_is_skipped():
    obs = box(3.0, 0.0, 1.0, 1.0)
    kp = np.array([[0, 0], [3, 0], [6, 0]], float)                   # (3, 0) is inside the box
    ctrl = FusionController(ROBOT, DWA)
    ctrl.set_path(kp, polyline(kp))
    out = ctrl.update(0.0, [0, 0, 0], [0, 0], obs)
    assert out.local_goal == pytest.approx([3.0, 0.0])                # too far to judge yet
    out = ctrl.update(0.1, [1.2, 0, 0], [0, 0], obs)
    # moved along the path to the first free sample behind the box, not past the next one
    assert 'covered' in out.reason and out.local_goal[1] == pytest.approx(0.0)
    assert 3.5 + ROBOT.radius < out.local_goal[0] < 4.5
    ctrl.set_path(kp, polyline(kp))
    assert kp[1] == pytest.approx([3.0, 0.0])                         # caller's array untouched
    no_detour = FusionController(ROBOT, DWA, ControllerConfig(detour_search_m=0.0))
    no_detour.set_path(kp, polyline(kp))
    no_detour.update(0.0, [0, 0, 0], [0, 0], obs)
    out = no_detour.update(0.1, [1.2, 0, 0], [0, 0], obs)
    assert out.local_goal == pytest.approx([6.0, 0.0]) and 'skipped' in out.reason
    out, track, _ = drive(ctrl, obs)
    assert out.status is NavStatus.REACHED and min_gap(track, obs) > ROBOT.radius


def test_key_point_already_passed_is_skipped():
    kp = np.array([[0, 0], [1, 0], [4, 0]], float)
    ctrl = FusionController(ROBOT, DWA)
    ctrl.set_path(kp, polyline(kp))
    out = ctrl.update(0.0, [2.0, 0.05, 0.0], [0, 0], None)
    assert out.local_goal == pytest.approx([4.0, 0.0])


@pytest.mark.parametrize('rotate', [True, False])
def test_goal_yaw_rotation(rotate):
    kp = np.array([[0, 0], [3, 0]], float)
    cfg = ControllerConfig(rotate_to_goal_yaw=rotate, yaw_goal_tolerance=0.1)
    ctrl = FusionController(ROBOT, DWA, cfg)
    ctrl.set_path(kp, polyline(kp), goal_yaw=math.pi / 2)
    out, track, reasons = drive(ctrl, np.zeros((0, 2)))
    assert out.status is NavStatus.REACHED
    yaw_err = abs((track[-1, 2] - math.pi / 2 + math.pi) % (2 * math.pi) - math.pi)
    if rotate:
        assert yaw_err <= 0.1 and 'rotating to the goal yaw' in reasons
    else:
        assert yaw_err > 0.5 and 'rotating to the goal yaw' not in reasons


def test_goal_behind_a_wall_stops_short_without_collision_and_is_blocked():
    obs = box(5.0, 0.0, 2.0, 2.0)                                     # goal walled in
    kp = np.array([[0, 0], [5, 0]], float)
    cfg = ControllerConfig(progress_time=4.0)
    ctrl = FusionController(ROBOT, DWA, cfg)
    ctrl.set_path(kp, polyline(kp))
    out, track, reasons = drive(ctrl, obs)
    assert out.status is NavStatus.BLOCKED and out.v == 0.0           # (w: brakes on its arc)
    inside = (np.abs(track[:, 0] - 5.0) < 1.0) & (np.abs(track[:, 1]) < 1.0)
    assert not inside.any()                                           # stopped short of the wall
    assert min_gap(track, obs) > ROBOT.radius                         # no collision
    assert np.hypot(*(track[-1, :2] - kp[-1])) > 1.0
    assert out.reason.startswith('blocked')
    # BLOCKED latches until a new path arrives; then it drives again
    assert ctrl.update(99.0, track[-1], [0, 0], obs).status is NavStatus.BLOCKED
    ctrl.set_path(np.array([[0, 0], [-2, 0]], float), polyline([[0, 0], [-2, 0]]))
    again = ctrl.update(100.0, track[-1], [0, 0], obs)
    assert again.status is NavStatus.FOLLOWING


def test_driving_around_without_progress_is_blocked_without_recovery():
    # The goal sits inside a closed box that the robot circles: it moves, but gets no closer.
    obs = box(5.0, 0.0, 2.0, 2.0)
    ctrl = FusionController(ROBOT, DWA, ControllerConfig(progress_time=5.0))
    ctrl.set_path(np.array([[5, 0]], float), polyline([[5, -3], [5, 0]]))
    out, track, reasons = drive(ctrl, obs, start=(5.0, -3.0, 0.0))
    assert out.status is NavStatus.BLOCKED and 'moving without' in out.reason
    assert min_gap(track, obs) > ROBOT.radius


def test_progress_checker_blocks_after_progress_time():
    # A robot that never moves (the commands are ignored) makes no progress: BLOCKED once
    # progress_time has passed, not before (recovery is the supervisor's, not the controller's).
    ctrl = FusionController(ROBOT, DWA, ControllerConfig(progress_time=2.0))
    ctrl.set_path(np.array([[5, 0]], float), polyline([[0, 0], [5, 0]]))
    statuses, reasons = [], []
    for k in range(100):
        out = ctrl.update(k * 0.1, [0, 0, 0], [0, 0], None)
        statuses.append(out.status)
        reasons.append(out.reason)
        if out.status is NavStatus.BLOCKED:
            break
    assert statuses[-1] is NavStatus.BLOCKED and 'less than 0.5 m progress' in reasons[-1]
    assert 1.95 <= (len(statuses) - 1) * 0.1 <= 2.05                 # at progress_time
    ctrl.resume()                                                     # a fresh window
    assert ctrl.update(10.0, [0, 0, 0], [0, 0], None).status is NavStatus.FOLLOWING
    assert ctrl.update(11.9, [0, 0, 0], [0, 0], None).status is NavStatus.FOLLOWING
    assert ctrl.update(12.1, [0, 0, 0], [0, 0], None).status is NavStatus.BLOCKED


def test_lookahead_mode_reaches_the_goal():
    kp = np.array([[0, 0], [3, 0], [3, 3]], float)
    ctrl = FusionController(ROBOT, DWA, ControllerConfig(mode='lookahead', lookahead_m=1.5))
    ctrl.set_path(kp, polyline(kp))
    first = ctrl.update(0.0, [0, 0, 0], [0, 0], None)
    assert np.hypot(*first.local_goal) == pytest.approx(1.5, abs=0.11)
    out, track, _ = drive(ctrl, np.zeros((0, 2)))
    assert out.status is NavStatus.REACHED


@pytest.mark.parametrize('mode', ['keypoints', 'lookahead'])
def test_a_long_winding_path_needs_no_recovery(mode):
    # The path first leads away from the goal: neither mode may mistake that for no progress.
    kp = np.array([[0, 0], [8, 0], [8, 6], [2, 6], [2, 3]], float)
    ctrl = FusionController(ROBOT, DWA, ControllerConfig(mode=mode))
    ctrl.set_path(kp, polyline(kp))
    out, track, reasons = drive(ctrl, np.zeros((0, 2)), t_max=200.0)
    assert out.status is NavStatus.REACHED
    assert not any(r.startswith('blocked') for r in reasons)


def test_deterministic_tracks():
    obs = box(3.0, 0.2, 1.0, 1.0)
    kp = np.array([[0, 0], [6, 0]], float)
    tracks = []
    for _ in range(2):
        ctrl = FusionController(ROBOT, DWA)
        ctrl.set_path(kp, polyline(kp))
        tracks.append(drive(ctrl, obs)[1])
    np.testing.assert_array_equal(tracks[0], tracks[1])


def test_idle_cancel_and_bad_input():
    ctrl = FusionController(ROBOT, DWA)
    assert ctrl.update(0.0, [0, 0, 0], [0, 0], None).status is NavStatus.IDLE
    ctrl.set_path(np.array([[1, 0]], float), None)
    bad = ctrl.update(0.0, [0, np.nan, 0], [0, 0], None)
    assert bad.status is NavStatus.FAILED and (bad.v, bad.w) == (0.0, 0.0)
    assert ctrl.update(0.0, [0, 0, 0], [0, 0], [[1, 2, 3]]).status is NavStatus.FAILED
    assert ctrl.update(0.0, [0, 0, 0], [0, 0], None).status is NavStatus.FOLLOWING
    ctrl.cancel()
    out = ctrl.update(0.1, [0, 0, 0], [0, 0], None)
    assert out.status is NavStatus.IDLE and (out.v, out.w) == (0.0, 0.0)
    assert NavStatus('blocked') is NavStatus.BLOCKED and NavStatus.REACHED == 'reached'


@pytest.mark.parametrize('kp, path', [
    (None, None), ([[0, 0, 0]], None), ([[np.nan, 0]], None), ([], [[1, 2, 3]]),
])
def test_set_path_rejects_bad_paths(kp, path):
    with pytest.raises(ConfigError):
        FusionController(ROBOT, DWA).set_path(kp, path)


@pytest.mark.parametrize('kwargs, field', [
    (dict(xy_goal_tolerance=0.0), 'xy_goal_tolerance'), (dict(mode='carrot'), 'mode'),
    (dict(no_admissible_time=-1.0), 'no_admissible_time'),
    (dict(progress_time=math.nan), 'progress_time'),
    (dict(rotate_to_goal_yaw='yes'), 'rotate_to_goal_yaw'),
    (dict(progress_metric='x'), 'progress_metric'),
    (dict(progress_reach=0.0), 'progress_reach'),
])
def test_controller_config_validation(kwargs, field):
    with pytest.raises(ConfigError, match=field):
        ControllerConfig(**kwargs)


def test_corner_key_point_is_not_skipped_before_the_robot_gets_there():
    # One key point per cell: the robot beside the corner (1, 1), level with it but not past
    # it along the path, is nearer that vertex than any other; its projection onto the path
    # is still on the segment before it, so (1, 1) stays the local goal.
    kp = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    ctrl = FusionController(ROBOT, DWA)
    ctrl.set_path(kp, kp)
    out = ctrl.update(0.0, [1.77, 0.51, 2.36], [0.3, 0.0], None)
    assert out.local_goal == pytest.approx([1.0, 1.0])
    out = ctrl.update(0.1, [0.5, 1.05, math.pi], [0.3, 0.0], None)    # past it: advance
    assert out.local_goal == pytest.approx([0.0, 1.0])


def test_passed_key_point_advances_when_the_next_one_is_covered():
    # The robot went round a box that covers the next key point (2, 0) and is past (1, 0)
    # along the path: it aims on along the path (3, 0), not back at (1, 0) (a loop).
    kp = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [4, 0]], float)
    ctrl = FusionController(ROBOT, DWA)
    ctrl.set_path(kp, kp)
    out = ctrl.update(0.0, [1.6, -0.9, 0.3], [1.0, 0.0], box(2.0, 0.0, 0.5, 0.5))
    assert out.local_goal == pytest.approx([3.0, 0.0])


# A corridor (2 cells wide) running east that turns north through a 3-cell opening and
# jogs one cell west around a 1 m gap before it goes on north (1 m cells, top row first).
S_BEND = [
    '######################',
    '#...................##',
    '#..####.............##',
    '#..####.............##',
    '#..####.............##',
    '#.............###...##',
    '#.............#####.##',
    '#.............#####.##',
    '######...........##.##',
    '##############...##.##',
    '#................##.##',
    '#..............####.##',
    '##.........########.##',
    '######################',
]


def test_dense_grid_path_round_a_sharp_corner_with_the_traditional_dwa():
    # The raw A* path (one key point per cell) driven at the paper preset with theta = 0:
    # the robot overshoots the corner at 1 m/s; it must still follow the path through the
    # jog without circling back down the corridor (no BLOCKED, no replan).
    from fusion_nav.core.maps.grid import GridMap
    from fusion_nav.core.sim.run import run_navigation

    data = np.array([[100 if c == '#' else 0 for c in row] for row in S_BEND[::-1]], np.int8)
    grid = GridMap(data, 1.0, (-0.5, -0.5, 0.0))
    res = run_navigation(grid, (1.0, 3.0, 0.0), (14.0, 11.0), planner='astar', theta=0.0,
                         replan=False)
    assert len(res.key_points[0]) == len(res.plans[0]) > 20                # dense key points
    assert res.reached, res.reason
    assert res.collisions == 0 and res.replans == 0
    assert res.length_m < 1.2 * res.planned_length_m                       # no loop
