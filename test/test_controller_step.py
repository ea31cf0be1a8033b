"""FusionController's control step on hand-made scenes: settings and path checks, the state a
new path starts from, the commands when not following, the goal (braking, turning to the goal
yaw), the turn in place, the speed caps handed to the DWA, the progress along the path and
the progress checker, the line-of-sight test and the escape guard's hand-over. Expected
values are worked out by hand from the geometry and the limits of the 'paper' preset
(acc_v_max * dt = 0.04 m/s, acc_w_max * dt = pi / 2 rad/s, w_max = 2 pi rad/s), or by
brute force in the test."""
import math

import numpy as np
import pytest
from test_controller_units import line

from fusion_nav.core.control.controller import (
    ControllerConfig,
    FusionController,
    NavStatus,
    _visible,
)
from fusion_nav.core.control.escape import GuardDecision
from fusion_nav.core.control.predictive import MovingObstacles
from fusion_nav.core.control.presets import load_preset
from fusion_nav.core.errors import ConfigError

ROBOT, DWA = load_preset('paper')
NONE = np.zeros((0, 2))
DW = 0.5 * math.pi                     # acc_w_max * dt: the w window half-width [rad/s]


def ctrl_on(kp, path=None, goal_yaw=None, **cfg):
    ctrl = FusionController(ROBOT, DWA, ControllerConfig(**cfg))
    kp = np.asarray(kp, float)
    ctrl.set_path(kp, kp if path is None else np.asarray(path, float), goal_yaw=goal_yaw)
    return ctrl


def wrap(a):
    """Reference wrap to [-pi, pi)."""
    return math.atan2(math.sin(a), math.cos(a)) if abs(a) != math.pi else -math.pi


# --- settings ------------------------------------------------------------------------------

NON_NEGATIVE = ('hidden_skip_m', 'detour_search_m', 'rotate_in_place_angle',
                'waypoint_turn_factor')
POSITIVE = ('xy_goal_tolerance', 'yaw_goal_tolerance', 'waypoint_tolerance', 'cover_radius',
            'lookahead_m', 'progress_distance', 'progress_reach', 'progress_time',
            'no_admissible_time', 'yaw_gain', 'rotate_exit_angle')


@pytest.mark.parametrize('name', NON_NEGATIVE)
def test_config_non_negative_fields_take_zero_and_refuse_negatives(name):
    cfg = ControllerConfig(**{name: 0})
    assert getattr(cfg, name) == 0.0 and type(getattr(cfg, name)) is float
    cfg = ControllerConfig(**{name: 3})
    assert getattr(cfg, name) == 3.0 and type(getattr(cfg, name)) is float
    with pytest.raises(ConfigError, match=rf'^{name} must be >= 0, got -0.1$'):
        ControllerConfig(**{name: -0.1})


@pytest.mark.parametrize('name', POSITIVE)
def test_config_positive_fields_refuse_zero_and_become_floats(name):
    cfg = ControllerConfig(**{name: 2})
    assert getattr(cfg, name) == 2.0 and type(getattr(cfg, name)) is float
    with pytest.raises(ConfigError, match=rf'^{name} must be > 0, got 0$'):
        ControllerConfig(**{name: 0})
    with pytest.raises(ConfigError, match=rf'^{name} must be a number, got \'1\'$'):
        ControllerConfig(**{name: '1'})


@pytest.mark.parametrize('name', ['rotate_to_goal_yaw', 'slow_near_goal'])
def test_config_flags_must_be_bools(name):
    assert getattr(ControllerConfig(**{name: False}), name) is False
    with pytest.raises(ConfigError, match=rf'^{name} must be true or false, got 1$'):
        ControllerConfig(**{name: 1})


def test_config_choices():
    assert ControllerConfig(mode='lookahead').mode == 'lookahead'
    assert ControllerConfig(progress_metric='displacement').progress_metric == 'displacement'
    with pytest.raises(ConfigError) as exc:
        ControllerConfig(mode='carrot')
    assert str(exc.value) == "mode must be one of ('keypoints', 'lookahead'), got 'carrot'"
    with pytest.raises(ConfigError) as exc:
        ControllerConfig(progress_metric='speed')
    assert str(exc.value) == ("progress_metric must be one of ('goal', 'displacement'), "
                              "got 'speed'")


def test_controller_refuses_a_config_of_another_type():
    with pytest.raises(ConfigError) as exc:
        FusionController(ROBOT, DWA, DWA)
    assert str(exc.value) == 'ctrl_cfg must be a ControllerConfig, got DWAConfig'
    ctrl = FusionController(ROBOT)                      # defaults for both
    assert ctrl.cfg == ControllerConfig() and ctrl.dwa.cfg.alpha == 0.06
    assert ctrl.r_sum == ROBOT.radius + ctrl.dwa.cfg.obstacle_radius


# --- set_path ------------------------------------------------------------------------------

def test_set_path_fills_a_missing_half_from_the_other():
    ctrl = FusionController(ROBOT, DWA)
    ctrl.set_path(None, [(0, 0), (3, 0), (3, 4)])
    np.testing.assert_array_equal(ctrl.key_points, [(3, 4)])
    assert ctrl.path_length_m == 7.0 and list(ctrl._kp_s) == [7.0]
    ctrl.set_path([], [(0, 0), (3, 0)])
    np.testing.assert_array_equal(ctrl.key_points, [(3, 0)])
    ctrl.set_path([(0, 0), (0, 2)], [])
    np.testing.assert_array_equal(ctrl.path, [(0, 0), (0, 2)])
    assert ctrl.path_length_m == 2.0 and list(ctrl._kp_s) == [0.0, 2.0]
    assert (ctrl.status, ctrl.reason) == (NavStatus.FOLLOWING, 'following path')
    np.testing.assert_array_equal(ctrl.goal, (0, 2))
    ctrl.set_path([(1.5, 2.5)], None)
    np.testing.assert_array_equal(ctrl.path, [(1.5, 2.5)])
    assert ctrl.path_length_m == 0.0 and list(ctrl._kp_s) == [0.0]


@pytest.mark.parametrize('kp, path, message', [
    ([], [], 'set_path needs at least one key point or path point'),
    (None, None, 'set_path needs at least one key point or path point'),
    ([(0, 0, 0)], None, 'key_points must have shape (N, 2), got (1, 3)'),
    ([1.0, 2.0], None, 'key_points must have shape (N, 2), got (2,)'),
    ([(0, 0)], [[[0, 0]]], 'path must have shape (N, 2), got (1, 1, 2)'),
    ([(0, math.inf)], None, 'key_points must be finite'),
    ([(0, 0)], [(0, 0), (math.nan, 1)], 'path must be finite'),
])
def test_set_path_messages(kp, path, message):
    with pytest.raises(ConfigError) as exc:
        FusionController(ROBOT, DWA).set_path(kp, path)
    assert str(exc.value) == message


def test_set_path_goal_yaw():
    ctrl = FusionController(ROBOT, DWA)
    ctrl.set_path([(1, 0)], None, goal_yaw=1)
    assert ctrl.goal_yaw == 1.0 and type(ctrl.goal_yaw) is float
    ctrl.set_path([(1, 0)], None)
    assert ctrl.goal_yaw is None
    with pytest.raises(ConfigError, match='^goal_yaw must be finite, got nan$'):
        ctrl.set_path([(1, 0)], None, goal_yaw=math.nan)


def test_key_point_arc_lengths_follow_the_path_without_going_back():
    # A U: out along y = 0 to (4, 0), up to (4, 1), back along y = 1 (1 m samples).
    path = np.r_[line(0, 4, 1.0), line(0, 4, 1.0, 1.0)[::-1]]
    ctrl = FusionController(ROBOT, DWA)
    kp = np.array([(0, 0), (3, 0.1), (4, 1), (1, 0.9), (1, 0.1), (0, 1)])
    ctrl.set_path(kp, path)
    assert ctrl.path_length_m == 9.0
    # (3, 0.1) -> sample (3, 0) at 3 m; (4, 1) at 5 m; (1, 0.9) -> (1, 1) at 8 m; (1, 0.1)
    # is nearer (1, 0) at 1 m, but that lies behind: (1, 1) at 8 m; (0, 1) at 9 m
    assert list(ctrl._kp_s) == [0.0, 3.0, 5.0, 8.0, 8.0, 9.0]
    kp[1] = (9, 9)
    assert tuple(ctrl.key_points[1]) == (3, 0.1)       # a copy


def test_a_new_path_starts_afresh():
    ctrl = FusionController(ROBOT, DWA)
    assert (ctrl.status, ctrl.reason, ctrl.goal, ctrl.goal_yaw) == (NavStatus.IDLE, 'no path',
                                                                    None, None)
    assert (ctrl.path_length_m, ctrl.progress_m, ctrl.at_goal, ctrl.index) == (0.0, 0.0,
                                                                                False, 0)
    assert ctrl.key_points.shape == (0, 2) and ctrl.path.shape == (0, 2)
    # first path: key point 0 reached, 2.3 m along, nothing admissible since t = 0 (a point
    # inside the robot's disc ahead at 1 m/s), then turning in place toward key point 1
    # behind the robot
    ctrl.set_path([(2, 0), (4, 0), (4, 3)], np.r_[line(0, 4), [(4, 1), (4, 2), (4, 3)]],
                  goal_yaw=1.0)
    out = ctrl.update(0.0, [2.3, 0.0, 0.0], [1.0, 0.0], np.array([[2.5, 0.0]]))
    assert out.reason == 'key point reached' and ctrl._no_adm_since == 0.0
    out = ctrl.update(0.1, [2.3, 0.0, math.pi], [0.0, 0.0], None)
    assert out.reason == 'turning in place toward the path'
    assert ctrl.index == 1 and ctrl.progress_m == pytest.approx(2.3) and ctrl._turning
    assert ctrl._checkpoint[0] == 0.0
    ring = np.array([[0.2, 0.0]])
    # a new path: the goal 1 rad off the heading (inside the turn-in-place limit, outside
    # its exit angle); at t = 3.2 nothing admissible again, the robot where it was at t = 0
    ctrl.set_path([(0, 0), (3, 3 * math.tan(1.0))], None)
    assert (ctrl.index, ctrl.progress_m, ctrl.at_goal, ctrl.goal_yaw) == (0, 0.0, False, None)
    assert ctrl._checkpoint is None and ctrl._no_adm_since is None and not ctrl._turning
    assert ctrl._prog == 0 and list(ctrl._kp_s) == [0.0, ctrl.path_length_m]
    out = ctrl.update(3.2, [0.0, 0.0, 0.0], [1.0, 0.0], ring)
    assert out.status is NavStatus.FOLLOWING and out.reason == 'key point reached'
    assert not out.dwa.admissible and ctrl._no_adm_since == 3.2
    assert ctrl._checkpoint[0] == 3.2
    out = ctrl.update(3.3, [0.0, 0.0, 0.0], [0.0, 0.0], None)
    assert out.reason == 'following path'
    np.testing.assert_array_equal(out.local_goal, (3, 3 * math.tan(1.0)))
    ctrl.update(3.4, [1.0, math.tan(1.0), 1.0], [0.3, 0.0], None)
    assert ctrl.progress_m == pytest.approx(1.0 / math.cos(1.0))


# --- not following ---------------------------------------------------------------------------

def test_idle_is_a_zero_command_and_a_held_status_brakes_along_the_arc():
    ctrl = FusionController(ROBOT, DWA)
    out = ctrl.update(0.0, [0, 0, 0], [0.5, 1.0], None)
    assert (out.v, out.w, out.status, out.reason) == (0.0, 0.0, NavStatus.IDLE, 'no path')
    ctrl.set_path([(0.1, 0.0)], None)
    assert ctrl.update(0.0, [0, 0, 0], [0.0, 0.0], None).status is NavStatus.REACHED
    # REACHED held: brake keeping the curvature, w = w0 (v0 - 0.04) / v0
    out = ctrl.update(0.1, [0, 0, 0], [0.5, 1.0], None)
    assert (out.v, out.status, out.reason) == (0.0, NavStatus.REACHED, 'goal reached')
    assert out.w == pytest.approx(1.0 * 0.46 / 0.5, abs=1e-12)
    assert out.local_goal is None and out.dwa is None
    out = ctrl.update(0.2, [0, 0, 0], [-0.5, -1.0], None)          # reversing: |v|
    assert out.w == pytest.approx(-0.92, abs=1e-12)
    for v in (0.04, 0.0, -0.04):                                    # within one step of rest
        assert ctrl.update(0.3, [0, 0, 0], [v, 1.0], None).w == 0.0
    out = ctrl.update(0.4, [0, 0, 0], [0.05, 2.0], None)
    assert out.w == pytest.approx(2.0 * 0.01 / 0.05, abs=1e-12)


# --- the goal --------------------------------------------------------------------------------

def test_at_the_goal_a_rolling_base_brakes_first_and_stays_at_the_goal():
    ctrl = ctrl_on([(0, 0), (2, 0)], goal_yaw=0.0)
    out = ctrl.update(0.0, [1.8, 0.1, 0.0], [0.5, 1.0], None)     # 0.224 m from the goal
    assert (out.v, out.status, out.reason) == (0.0, NavStatus.FOLLOWING, 'at the goal: braking')
    assert out.w == pytest.approx(0.92, abs=1e-12) and ctrl.at_goal
    np.testing.assert_array_equal(out.local_goal, (2, 0))
    out.local_goal[0] = 7.0
    np.testing.assert_array_equal(ctrl.goal, (2, 0))               # a copy
    # rolled on to 0.5 m past the goal: still braking there, not driving back
    out = ctrl.update(0.1, [2.5, 0.0, 0.0], [0.3, 0.0], None)
    assert (out.v, out.w, out.reason) == (0.0, 0.0, 'at the goal: braking')
    dv = ROBOT.acc_v_max * ROBOT.dt
    out = ctrl.update(0.2, [2.5, 0.0, 0.0], [dv, 0.0], None)      # one step from rest
    assert (out.v, out.w, out.status, out.reason) == (0.0, 0.0, NavStatus.REACHED,
                                                      'goal reached')
    np.testing.assert_array_equal(out.local_goal, (2, 0))


def test_the_goal_tolerance_is_inclusive():
    ctrl = ctrl_on([(0.25, 0.0)])
    assert ctrl.update(0.0, [0, 0, 0], [0, 0], None).status is NavStatus.REACHED
    ctrl = ctrl_on([(0.3, 0.0)], xy_goal_tolerance=0.3)
    assert ctrl.update(0.0, [0, 0, 0], [0, 0], None).status is NavStatus.REACHED
    ctrl = ctrl_on([(0.26, 0.0)])
    assert ctrl.update(0.0, [0, 0, 0], [0, 0], None).status is NavStatus.FOLLOWING


@pytest.mark.parametrize('goal_yaw, yaw, w0, want', [
    (0.5 * math.pi, 0.0, 0.0, DW),                        # 1.5 * pi / 2 > the window: pi / 2
    (0.5 * math.pi, 0.0, 1.0, 1.5 * 0.5 * math.pi),       # the window reaches 1 + pi / 2
    (-0.5 * math.pi, 0.0, 0.0, -DW),
    (0.3, 0.0, 0.0, 1.5 * 0.3),
    (math.pi - 0.2, -math.pi + 0.2, 0.0, -1.5 * 0.4),     # across +/- pi: -0.4 rad, not 5.88
    (0.3, 0.0, 3.0, 3.0 - DW),                            # the window round w0 = 3
])
def test_turning_to_the_goal_yaw(goal_yaw, yaw, w0, want):
    ctrl = ctrl_on([(0, 0), (2, 0)], goal_yaw=goal_yaw)
    out = ctrl.update(0.0, [2.0, 0.1, yaw], [0.0, w0], None)
    assert (out.v, out.status, out.reason) == (0.0, NavStatus.FOLLOWING,
                                               'rotating to the goal yaw')
    assert out.w == pytest.approx(want, abs=1e-9)
    np.testing.assert_array_equal(out.local_goal, (2, 0))


@pytest.mark.parametrize('err', [0.05, -0.05])
def test_turning_to_the_goal_yaw_at_least_0_1_rad_s(err):
    ctrl = ctrl_on([(2, 0)], goal_yaw=err, yaw_goal_tolerance=0.01)
    out = ctrl.update(0.0, [2.0, 0.0, 0.0], [0.0, 0.0], None)
    assert out.w == pytest.approx(math.copysign(0.1, err), abs=1e-12)   # not 1.5 * 0.05


def test_goal_yaw_within_tolerance_or_not_asked_for_is_reached():
    for kwargs, goal_yaw in ((dict(), 0.25), (dict(rotate_to_goal_yaw=False), 2.0),
                             (dict(), None)):
        ctrl = ctrl_on([(2, 0)], goal_yaw=goal_yaw, **kwargs)
        out = ctrl.update(0.0, [2.0, 0.0, 0.0], [0.0, 0.0], None)
        assert (out.v, out.w, out.status, out.reason) == (0.0, 0.0, NavStatus.REACHED,
                                                          'goal reached'), kwargs
        assert ctrl.status is NavStatus.REACHED and ctrl.reason == 'goal reached'
    ctrl = ctrl_on([(2, 0)], goal_yaw=0.26)
    assert ctrl.update(0.0, [2.0, 0.0, 0.0], [0.0, 0.0], None).reason == \
        'rotating to the goal yaw'


# --- turning in place toward the local goal --------------------------------------------------

def test_turn_in_place_hysteresis_and_command():
    """Goal 2.5 rad off the heading (> rotate_in_place_angle 2): turn in place at
    yaw_gain * err within the w window; keep turning until within rotate_exit_angle 0.5."""
    gx, gy = 3 * math.cos(2.5), 3 * math.sin(2.5)
    ctrl = ctrl_on([(gx, gy)], path=[(0, 0), (gx, gy)])
    out = ctrl.update(0.0, [0, 0, 0], [0.0, 3.0], None)
    assert (out.v, out.status, out.reason) == (0.0, NavStatus.FOLLOWING,
                                               'turning in place toward the path')
    assert out.w == pytest.approx(1.5 * 2.5, abs=1e-9)          # window 3 +/- pi / 2
    np.testing.assert_array_equal(out.local_goal, (gx, gy))
    assert ctrl.reason == 'turning in place toward the path'
    out = ctrl.update(0.1, [0, 0, 1.5], [0.0, 0.0], None)       # 1 rad off: still turning
    assert out.reason == 'turning in place toward the path'
    assert out.w == pytest.approx(1.5, abs=1e-9)
    out = ctrl.update(0.2, [0, 0, 2.1], [0.0, 0.0], None)       # 0.4 rad: the DWA drives
    assert out.reason == 'following path' and out.dwa is not None
    out = ctrl.update(0.3, [0, 0, 1.5], [0.0, 0.0], None)       # 1 rad again: still the DWA
    assert out.reason == 'following path'
    out = ctrl.update(0.4, [0, 0, 0.4], [0.0, 0.0], None)       # 2.1 rad: turn again
    assert out.reason == 'turning in place toward the path' and out.w == pytest.approx(DW)
    out = ctrl.update(0.5, [0, 0, 4.6], [0.0, 0.0], None)       # -2.1 rad (wrapped)
    assert out.w == pytest.approx(-DW)


def test_turn_in_place_brakes_first_and_is_capped():
    gx, gy = -3.0, 0.0
    ctrl = ctrl_on([(gx, gy)], path=[(0, 0), (gx, gy)])
    out = ctrl.update(0.0, [0, 0, 0], [0.5, 1.0], None)         # rolling: brake on the arc
    assert (out.v, out.status, out.reason) == (0.0, NavStatus.FOLLOWING,
                                               'braking to turn toward the path')
    assert out.w == pytest.approx(0.92, abs=1e-12) and ctrl.reason == out.reason
    np.testing.assert_array_equal(out.local_goal, (gx, gy))
    # at rest: err = -pi (wrapped to [-pi, pi)), 1.5 * err = -4.71 within w_max; window
    # round w0 = -4
    out = ctrl.update(0.1, [0, 0, 0], [0.0, -4.0], None)
    assert out.w == pytest.approx(-1.5 * math.pi, abs=1e-9)
    ctrl = ctrl_on([(gx, gy)], path=[(0, 0), (gx, gy)], yaw_gain=3.0)
    out = ctrl.update(0.0, [0, 0, 0], [0.0, -6.0], None)        # -3 pi capped at -w_max
    assert out.w == pytest.approx(-2.0 * math.pi, abs=1e-9)
    ctrl = ctrl_on([(gx, gy)], path=[(0, 0), (gx, gy)], yaw_gain=3.0)
    out = ctrl.update(0.0, [0, 0, math.pi - 2.2], [0.0, 6.0], None)     # +2.2 rad
    assert out.w == pytest.approx(2.0 * math.pi, abs=1e-9)


def test_turn_in_place_at_least_0_1_rad_s():
    ctrl = ctrl_on([(-3.0, 0.0)], path=[(0, 0), (-3, 0)], rotate_exit_angle=0.01)
    ctrl.update(0.0, [0, 0, 0], [0.0, 0.0], None)
    out = ctrl.update(0.1, [0, 0, math.pi - 0.05], [0.0, 0.0], None)
    assert out.reason == 'turning in place toward the path'
    assert out.w == pytest.approx(0.1, abs=1e-12)
    out = ctrl.update(0.2, [0, 0, -math.pi + 0.05], [0.0, 0.0], None)
    assert out.w == pytest.approx(-0.1, abs=1e-12)


def test_turn_in_place_limits():
    ctrl = ctrl_on([(-3.0, 0.0)], path=[(0, 0), (-3, 0)], rotate_in_place_angle=0.0)
    assert ctrl.update(0.0, [0, 0, 0], [0.0, 0.0], None).reason == 'following path'
    # a limit below 1 rad: a goal 1 rad off is turned to
    ctrl = ctrl_on([(3.0, 3 * math.tan(1.0))], path=[(0, 0), (3.0, 3 * math.tan(1.0))],
                   rotate_in_place_angle=0.8, rotate_exit_angle=0.3)
    out = ctrl.update(0.0, [0, 0, 0], [0.0, 0.0], None)
    assert out.reason == 'turning in place toward the path'
    assert out.w == pytest.approx(1.5, abs=1e-9)
    # exactly at the limit: the DWA drives
    gx, gy = 3 * math.cos(2.5), 3 * math.sin(2.5)
    err = wrap(math.atan2(gy, gx))
    ctrl = ctrl_on([(gx, gy)], path=[(0, 0), (gx, gy)], rotate_in_place_angle=err)
    assert ctrl.update(0.0, [0, 0, 0], [0.0, 0.0], None).reason == 'following path'
    ctrl = ctrl_on([(gx, gy)], path=[(0, 0), (gx, gy)], rotate_in_place_angle=err - 1e-9)
    assert ctrl.update(0.0, [0, 0, 0], [0.0, 0.0], None).reason.startswith('turning')
    # exactly at the exit angle: the turn ends
    ctrl = ctrl_on([(gx, gy)], path=[(0, 0), (gx, gy)], rotate_exit_angle=err - 1.0)
    ctrl.update(0.0, [0, 0, 0], [0.0, 0.0], None)
    assert ctrl.update(0.1, [0, 0, 1.0], [0.0, 0.0], None).reason == 'following path'


def test_turn_in_place_ignores_a_local_goal_on_the_robot():
    ctrl = ctrl_on([(-3.0, 0.0)], path=[(0, 0), (-3, 0)])
    p, vel = np.zeros(3), np.zeros(2)
    assert ctrl._rotate_first(p, vel, np.array([0.0, 0.0])) is None
    assert ctrl._rotate_first(p, vel, np.array([-1e-6 / 2, 0.0])) is None
    out = ctrl._rotate_first(p, vel, np.array([-1e-6, 0.0]))    # 1e-6 m: a direction
    assert out.reason == 'turning in place toward the path'
    assert ctrl._turning


# --- the speed caps handed to the DWA --------------------------------------------------------

@pytest.fixture
def dwa_calls(monkeypatch):
    calls = []

    def wrap_compute(ctrl):
        real = ctrl.dwa.compute

        def compute(*args, **kwargs):
            calls.append((args, kwargs))
            return real(*args, **kwargs)

        monkeypatch.setattr(ctrl.dwa, 'compute', compute)
        return ctrl

    wrap_compute.calls = calls
    return wrap_compute


def _disc(x, y, vx, vy, **kw):
    return MovingObstacles(np.array([[x, y, vx, vy, 0.3, 0.02, 0.03]]), ids=(7,), **kw)


def test_slow_near_goal_caps_v_at_the_braking_speed(dwa_calls):
    ctrl = dwa_calls(ctrl_on([(3, 0)], path=line(0, 3)))
    ring = np.array([[1.0, 2.0]])
    out = ctrl.update(0.0, [1.0, 0.0, 0.0], [0.5, 0.0], ring)
    args, kwargs = dwa_calls.calls[-1]
    # sqrt(2 a d) with d = 2 m less half the xy tolerance (0.125 m)
    assert kwargs['max_speed'] == pytest.approx(math.sqrt(2 * 0.4 * 1.875), abs=1e-12)
    assert kwargs['moving'] is None and len(args) == 4
    np.testing.assert_array_equal(args[0], (1.0, 0.0, 0.0))
    np.testing.assert_array_equal(args[1], (0.5, 0.0))
    np.testing.assert_array_equal(args[2], (3, 0))
    np.testing.assert_array_equal(args[3], ring)
    assert out.dwa is not None and (out.v, out.w) == (out.dwa.v, out.dwa.w)
    np.testing.assert_array_equal(out.local_goal, (3, 0))
    # 0.3 m from the goal (outside the 0.25 m tolerance): the cap for 0.175 m
    ctrl.update(0.1, [2.7, 0.0, 0.0], [0.5, 0.0], None)
    assert dwa_calls.calls[-1][1]['max_speed'] == pytest.approx(math.sqrt(0.8 * 0.175))
    ctrl = dwa_calls(ctrl_on([(3, 0)], path=line(0, 3), slow_near_goal=False))
    ctrl.update(0.0, [1.0, 0.0, 0.0], [0.5, 0.0], None)
    assert dwa_calls.calls[-1][1]['max_speed'] is None


def test_a_goal_inside_the_turn_caps_v_so_the_tightest_turn_reaches_it(dwa_calls):
    """The goal 1 m away, 60 deg to the left: the circle tangent to the heading through it has
    radius 1 / (2 sin 60 deg) (a chord of length 2 R sin a), so v <= w_max x that radius;
    the braking cap for 1 m is higher and the lower one is given to the DWA (the XQ-5, whose
    turn at full speed is 0.76 m across)."""
    robot, dwa = load_preset('xq5')
    goal = np.array([[0.5, math.sqrt(0.75)]])
    ctrl = FusionController(robot, dwa, ControllerConfig())
    ctrl.set_path(goal, np.array([[0.0, 0.0], goal[0]]))
    ctrl = dwa_calls(ctrl)
    ctrl.update(0.0, [0.0, 0.0, 0.0], [0.3, 0.0], None)
    radius = 1.0 / (2.0 * math.sin(math.pi / 3.0))
    assert dwa_calls.calls[-1][1]['max_speed'] == pytest.approx(robot.w_max * radius, rel=1e-9)
    assert robot.w_max * radius < math.sqrt(2 * robot.acc_v_max * (1.0 - 0.125))


def test_a_near_moving_obstacle_caps_v_at_its_slow_speed(dwa_calls):
    """A disc 1 m to the side standing still, slow_distance 1 m: its edge (0.7 m) is within it,
    so v is capped at slow_speed; the lower of that and the braking cap wins."""
    ctrl = dwa_calls(ctrl_on([(5, 0)], path=line(0, 5)))
    near = _disc(0.0, 1.0, 0.0, 0.0, slow_distance=1.0, slow_speed=0.3)
    ctrl.update(0.0, [0.0, 0.0, 0.0], [0.2, 0.0], None, near)
    assert dwa_calls.calls[-1][1]['max_speed'] == 0.3
    assert dwa_calls.calls[-1][1]['moving'] is near
    ctrl.update(0.1, [4.6, 0.0, 0.0], [0.2, 0.0], None, _disc(4.6, 1.0, 0.0, 0.0,
                                                               slow_distance=1.0,
                                                               slow_speed=0.6))
    assert dwa_calls.calls[-1][1]['max_speed'] == pytest.approx(math.sqrt(0.8 * 0.275))
    ctrl = dwa_calls(ctrl_on([(5, 0)], path=line(0, 5), slow_near_goal=False))
    ctrl.update(0.0, [0.0, 0.0, 0.0], [0.2, 0.0], None, near)
    assert dwa_calls.calls[-1][1]['max_speed'] == 0.3
    far = _disc(1.0, 5.0, 0.0, 0.0, slow_distance=1.0, slow_speed=0.3)
    ctrl.update(0.1, [0.0, 0.0, 0.0], [0.2, 0.0], None, far)
    assert dwa_calls.calls[-1][1]['max_speed'] is None


# --- the line-of-sight test ------------------------------------------------------------------

def brute_gap(p, targets, obstacles, n=2001):
    """Oracle: least distance of the obstacle points to n samples of each segment p-target."""
    s = np.linspace(0.0, 1.0, n)
    out = []
    for q in targets:
        pts = p + s[:, None] * (q - p)
        out.append(np.sqrt(((obstacles[:, None] - pts[None]) ** 2).sum(-1)).min()
                   if len(obstacles) else np.inf)
    return np.array(out)


def test_visible_matches_brute_force():
    rng = np.random.default_rng(11)
    checked = at_p = far_only = 0
    for k in range(400):
        p = rng.uniform(-2.0, 2.0, 2)
        targets = p + rng.uniform(-2.0, 2.0, (int(rng.integers(1, 6)), 2))
        if k % 5 == 0:
            targets[0] = p                                 # a zero-length sight line
        obs = p + rng.uniform(-3.0, 3.0, (int(rng.integers(1, 5)), 2))
        radius = float(rng.uniform(0.05, 0.8))
        gap = brute_gap(p, targets, obs)
        if np.abs(gap - radius).min() < 2e-3:
            continue
        np.testing.assert_array_equal(_visible(p, targets, obs, radius), gap >= radius)
        checked += 1
        at_p += k % 5 == 0
        far_only += bool((np.hypot(*(obs - p).T) > np.hypot(*(targets - p).T).max()).all())
    assert checked > 350 and at_p > 60 and far_only > 40


def test_visible_hand_cases():
    p = np.array([1.0, 1.0])
    targets = np.array([(3.0, 1.0), (1.0, 3.0), (1.0, 1.0)])
    out = _visible(p, targets, NONE, 0.5)
    assert out.dtype == bool and out.tolist() == [True, True, True]
    # one point 0.3 m beside the first line, 1.45 m from p, 2.01 m from (1, 3): only the
    # first line is cut (a point just beyond the farthest target still counts)
    obs = np.array([(2.0, 1.3)])
    assert _visible(p, targets, obs, 0.5).tolist() == [False, True, True]
    assert _visible(p, targets, obs, 0.3).tolist() == [True, True, True]   # exactly r: clear
    # past the end of the line to (3, 1): 0.4 m beyond it counts, 0.6 m does not
    assert _visible(p, targets[:1], np.array([(3.4, 1.0)]), 0.5).tolist() == [False]
    assert _visible(p, targets[:1], np.array([(3.6, 1.0)]), 0.5).tolist() == [True]
    # behind p: 0.4 m cuts every line (p itself included), 0.6 m none
    assert _visible(p, targets, np.array([(0.6, 1.0)]), 0.5).tolist() == [False] * 3
    assert _visible(p, targets, np.array([(0.4, 1.0)]), 0.5).tolist() == [True] * 3
    # the sight line to p itself: a point 0.45 m from p cuts it, 0.55 m not
    assert _visible(p, targets[2:], np.array([(1.45, 1.0)]), 0.5).tolist() == [False]
    assert _visible(p, targets[2:], np.array([(1.0, 1.55)]), 0.5).tolist() == [True]
    # exactly the radius from the middle of a line: clear
    assert _visible(p, targets[:1], np.array([(2.0, 1.5)]), 0.5).tolist() == [True]
    assert _visible(p, targets[:1], np.array([(2.0, 1.49)]), 0.5).tolist() == [False]
    # a target on the other side of the origin: the point 0.2 m off the middle of the line
    assert _visible(p, np.array([(-1.0, -1.0)]), np.array([(0.0, 0.2)]), 0.5).tolist() == \
        [False]
    # far points only (beyond the farthest target plus the radius)
    assert _visible(p, targets, np.array([(9.0, 9.0), (-5, 1)]), 0.5).tolist() == [True] * 3


# --- progress along the path -----------------------------------------------------------------

def test_progress_is_the_projection_onto_the_path_and_never_decreases():
    ctrl = ctrl_on([(10, 0)], path=line(0, 10, 1.0))
    assert ctrl._update_progress_index(np.array([2.3, 0.4]), NONE) == pytest.approx(2.3)
    assert ctrl.progress_m == pytest.approx(2.3) and ctrl._prog == 2
    assert ctrl._update_progress_index(np.array([1.0, 0.0]), NONE) == pytest.approx(2.3)
    assert ctrl._prog == 2
    assert ctrl._update_progress_index(np.array([5.0, 1.6]), NONE) == pytest.approx(2.3)
    assert ctrl._update_progress_index(np.array([5.0, 1.5]), NONE) == 5.0    # reach: <=
    assert ctrl._prog in (4, 5)
    # before the start of the path: its first point
    ctrl = ctrl_on([(10, 0)], path=line(0, 10, 1.0))
    assert ctrl._update_progress_index(np.array([-0.5, 0.0]), NONE) == 0.0
    assert ctrl._update_progress_index(np.array([12.0, 0.0]), NONE) == 0.0   # out of range
    ctrl = ctrl_on([(3, 0)], path=[(0, 0), (1, 0), (2, 0), (3, 0)], progress_reach=3.0)
    assert ctrl._update_progress_index(np.array([4.0, 0.0]), NONE) == 3.0    # the end


def test_progress_skips_what_the_robot_cannot_see():
    # robot at (5, 1), a point at (5, 0.5) cuts its sight of (5, 0); (4, 0) is 1.41 m away
    # and in sight (the point 0.35 m from that line)
    ctrl = ctrl_on([(10, 0)], path=line(0, 10, 1.0))
    assert ctrl._update_progress_index(np.array([5.0, 1.0]), np.array([(5.0, 0.5)])) == 4.0
    # the point 0.09 m from the line of sight to (5, 0): cut (radius 0.1); 0.11 m: seen
    ctrl = ctrl_on([(10, 0)], path=line(0, 10, 1.0))
    assert ctrl._update_progress_index(np.array([5.0, 1.0]), np.array([(5.09, 0.5)])) == 4.0
    ctrl = ctrl_on([(10, 0)], path=line(0, 10, 1.0))
    assert ctrl._update_progress_index(np.array([5.0, 1.0]), np.array([(5.11, 0.5)])) == 5.0


def test_progress_on_a_path_of_few_long_segments():
    ctrl = ctrl_on([(10, 0)], path=[(0, 0), (10, 0)])
    assert ctrl._update_progress_index(np.array([5.0, 0.2]), NONE) == 5.0
    assert ctrl._update_progress_index(np.array([9.0, -0.2]), NONE) == 9.0
    # 10 m legs: at the end of the first leg the search (to 14.5 m) takes in the second, so
    # the robot 3 m up it is 13 m along (searched from the start, only the first leg)
    ctrl = ctrl_on([(0, 10)], path=[(0, 0), (10, 0), (10, 10), (0, 10)])
    assert ctrl._update_progress_index(np.array([10.2, 3.0]), NONE) == 0.0
    assert ctrl._update_progress_index(np.array([10.0, 0.3]), NONE) == 10.0
    assert ctrl._update_progress_index(np.array([10.2, 3.0]), NONE) == 13.0
    assert ctrl._update_progress_index(np.array([10.2, 9.0]), NONE) == 19.0
    assert ctrl._update_progress_index(np.array([3.0, 10.2]), NONE) == 27.0
    ctrl = ctrl_on([(1, 0)], path=[(0, 0), (1, 0)])
    assert ctrl._update_progress_index(np.array([0.5, 0.0]), NONE) == 0.5
    ctrl = ctrl_on([(1, 0)], path=[(1, 0)])
    assert ctrl._update_progress_index(np.array([1.0, 0.0]), NONE) == 0.0


def test_progress_does_not_jump_to_a_later_leg_of_a_looping_path():
    # out along y = 0 to (10, 0), up to (10, 1), back along y = 1 (1 m samples): the robot at
    # (1, 0.6) is nearest the way back (1, 1), 20 m along, but that is beyond the 4.5 m
    # searched ahead: progress 1 m; 4.4 m along, (5.5, 0.6) -> 5.5 m
    path = np.r_[line(0, 10, 1.0), line(0, 10, 1.0, 1.0)[::-1]]
    ctrl = ctrl_on([(0, 1)], path=path)
    assert ctrl._update_progress_index(np.array([1.0, 0.6]), NONE) == 1.0
    assert ctrl._update_progress_index(np.array([5.0, 0.1]), NONE) == 5.0
    # from 5 m the search reaches 9.5 m (sample 9): (9.4, 0.6) projects to 9.4 m
    assert ctrl._update_progress_index(np.array([9.4, 0.6]), NONE) == pytest.approx(9.4)
    ctrl = ctrl_on([(0, 1)], path=path, lookahead_m=20.0)     # the search 23 m ahead
    assert ctrl._update_progress_index(np.array([1.0, 0.6]), NONE) == 20.0


def test_progress_before_a_segment_is_its_first_point():
    # an L: the robot 0.5 m below the corner (1, 0), in line with the second leg: progress
    # 1 m (the corner), not 0.5 m (a point on the second leg's line behind its start)
    ctrl = ctrl_on([(1, 2)], path=[(0, 0), (1, 0), (1, 1), (1, 2)])
    assert ctrl._update_progress_index(np.array([1.0, -0.5]), NONE) == 1.0


def test_progress_search_takes_in_the_segment_that_starts_at_its_end():
    # out 2.25 m and back to the start (4.5 m = 3 m + the look-ahead), then 1 m down: the
    # robot 0.5 m down is 5 m along (the third leg starts exactly where the search ends)
    ctrl = ctrl_on([(0, -1)], path=[(0, 0), (2.25, 0), (0, 0), (0, -1)])
    assert ctrl._update_progress_index(np.array([0.0, -0.5]), NONE) == 5.0
    ctrl = ctrl_on([(0, -1)], path=[(0, 0), (2.25, 0), (0, 0), (0, -1)], lookahead_m=1.4)
    assert ctrl._update_progress_index(np.array([0.0, -0.5]), NONE) == 0.0


def test_progress_across_a_repeated_sample():
    ctrl = ctrl_on([(3, 0)], path=[(0, 0), (1, 0), (1, 0), (3, 0)])
    assert ctrl._update_progress_index(np.array([1.0, 0.5]), NONE) == 1.0
    assert ctrl._update_progress_index(np.array([1.5, 0.2]), NONE) == 1.5


# --- the progress checker --------------------------------------------------------------------

def test_progress_checker_goal_metric():
    """Checkpoint at t = 0 at (0, 0), 5 m from the key point (5, 0): 0.5 m closer, or 0.5 m
    farther along the path, is progress (a new checkpoint); after 10 s without, 'detour'
    when the robot moved 0.5 m, else 'stuck'."""
    ctrl = ctrl_on([(5, 0)], path=line(0, 5))
    ctrl._set_checkpoint(0.0, np.zeros(3))
    assert ctrl._checkpoint[2] == 5.0 and ctrl._checkpoint[3] == 0.0
    assert ctrl._progress(9.9, np.array([0.0, 0.4, 0.0])) == ''
    assert ctrl._progress(10.0, np.array([0.0, 0.4, 0.0])) == 'stuck'
    assert ctrl._progress(10.0, np.array([0.0, 0.5, 0.0])) == 'detour'
    assert ctrl._progress(10.0, np.array([-0.3, -0.4, 0.0])) == 'detour'
    assert ctrl._checkpoint[0] == 0.0
    assert ctrl._progress(10.0, np.array([0.5, 0.0, 0.0])) == ''        # 4.5 m: 0.5 closer
    assert ctrl._checkpoint[0] == 10.0 and ctrl._checkpoint[2] == 4.5
    np.testing.assert_array_equal(ctrl._checkpoint[1], (0.5, 0.0, 0.0))
    assert ctrl._progress(19.9, np.array([0.9, 0.0, 0.0])) == ''
    assert ctrl._checkpoint[0] == 10.0
    assert ctrl._progress(20.0, np.array([0.9, 0.0, 0.0])) == 'stuck'


def test_progress_checker_counts_progress_along_the_path():
    # a U path: along it the robot gets farther from the key point (0, 2) at first
    ctrl = ctrl_on([(0, 2)], path=[(0, 0), (4, 0), (4, 2), (0, 2)])
    ctrl._set_checkpoint(0.0, np.zeros(3))
    p = np.array([0.5, 0.0, 0.0])
    ctrl._update_progress_index(p[:2], NONE)
    assert ctrl._progress(10.0, p) == ''                 # 0.5 m along the path
    assert ctrl._checkpoint[3] == 0.5
    p = np.array([0.9, 0.0, 0.0])
    ctrl._update_progress_index(p[:2], NONE)
    assert ctrl._progress(20.0, p) == 'stuck'            # 0.4 m along


def test_progress_checker_displacement_metric():
    ctrl = ctrl_on([(5, 0)], path=line(0, 5), progress_metric='displacement',
                   progress_distance=0.4, progress_time=2.0)
    ctrl._set_checkpoint(0.0, np.zeros(3))
    assert ctrl._progress(2.0, np.array([0.0, 0.3, 0.0])) == 'stuck'
    assert ctrl._progress(1.0, np.array([0.0, -0.4, 0.0])) == ''       # moved away: progress
    assert ctrl._checkpoint[0] == 1.0
    assert ctrl._progress(3.0, np.array([0.3, -0.4, 0.0])) == 'stuck'


def test_progress_target_is_the_current_key_point_or_the_goal():
    ctrl = ctrl_on([(0, 0), (3, 4), (6, 0)])
    xy = np.array([0.0, 0.0])
    assert ctrl._goal_distance(xy) == 0.0
    ctrl.index = 1
    assert ctrl._goal_distance(xy) == 5.0
    ctrl = ctrl_on([(0, 0), (3, 4), (6, 8)], mode='lookahead')
    assert ctrl._goal_distance(xy) == 10.0


def test_blocked_reasons_name_the_settings():
    ctrl = ctrl_on([(5, 0)], path=line(0, 5), progress_time=2.0, progress_distance=0.25)
    ctrl.update(0.0, [0, 0, 0], [0, 0], None)
    out = ctrl.update(2.0, [0, 0.3, 0], [0.3, 0.5], None)
    assert (out.v, out.status) == (0.0, NavStatus.BLOCKED)
    assert out.reason == 'blocked: moving without 0.25 m progress toward the key point in 2 s'
    assert ctrl.reason == out.reason and ctrl.status is NavStatus.BLOCKED
    assert out.w == pytest.approx(0.5 * 0.26 / 0.3, abs=1e-12)
    ctrl = ctrl_on([(5, 0)], path=line(0, 5), progress_time=2.0, progress_distance=0.25)
    ctrl.update(0.0, [0, 0, 0], [0, 0], None)
    out = ctrl.update(2.0, [0, 0.2, 0], [0.3, 0.5], None)
    assert (out.v, out.status) == (0.0, NavStatus.BLOCKED)
    assert out.reason == 'blocked: less than 0.25 m progress in 2 s'
    assert out.w == pytest.approx(0.5 * 0.26 / 0.3, abs=1e-12)


# --- advancing the key points ----------------------------------------------------------------

KPS = [(0, 0), (2, 0), (4, 0), (6, 0)]


def _kp_ctrl(index=0, **cfg):
    ctrl = ctrl_on(KPS, path=line(0, 6), **cfg)
    ctrl.index = index
    return ctrl


@pytest.mark.parametrize('index, xy, s_robot, obs, want_index, why', [
    (0, (0.3, 0.3), 0.3, [], 1, 'key point reached'),
    (0, (0.5, 0.0), 0.5, [], 1, 'key point reached'),              # exactly 0.5 m
    (1, (2.0, 0.51), 1.99, [], 1, ''),                             # 0.51 m: not reached
    (0, (2.0, 0.4), 2.0, [], 2, 'key point reached'),              # passed 0, reached 1
    (1, (3.0, 1.0), 1.0, [], 2, 'key point passed, skipped'),      # nearer (4, 0) than 1
    (1, (4.0, 2.0), 1.0, [], 1, ''),                               # exactly as near: not
    (1, (2.0, 0.6), 2.0, [], 2, 'key point passed, skipped'),      # as far along as it
    (1, (2.0, 0.6), 1.99, [], 1, ''),
    (1, (3.0, 1.0), 2.5, [(3.5, 0.5)], 1, ''),                     # (4, 0) not in sight
    (1, (3.0, 1.0), 2.5, [(4.0, -0.2)], 2,                          # (4, 0) covered, not hidden:
     'key point covered by an obstacle, moved along the path'),     # passed, (4, 0) moved
    (3, (5.0, 0.6), 6.0, [], 3, ''),                               # never past the goal
])
def test_advance_key_points(index, xy, s_robot, obs, want_index, why):
    ctrl = _kp_ctrl(index)
    obs = np.array(obs, float).reshape(-1, 2)
    assert ctrl._advance_keypoints(np.array(xy, float), s_robot, obs) == why
    assert ctrl.index == want_index
    want = np.array(KPS, float)
    if 'moved' in why:
        want[2] = (4.5, 0)                 # the first free sample after (4, 0)
    np.testing.assert_array_equal(ctrl.key_points, want)


def test_waypoint_reach_grows_with_the_turning_radius():
    from fusion_nav.core.control.robot import RobotConfig
    assert FusionController(ROBOT, DWA).waypoint_reach == 0.5        # 0.9 * 1 / (2 pi) < 0.5
    slow = RobotConfig(v_max=0.9, w_max=0.76)
    ctrl = FusionController(slow, DWA)
    assert ctrl.waypoint_reach == pytest.approx(0.9 * 0.9 / 0.76, abs=1e-12)
    ctrl.set_path(KPS, line(0, 6))
    ctrl._advance_keypoints(np.array([1.0, 0.0]), 1.0, NONE)          # 1 m < 1.066 m
    assert ctrl.index == 2
    ctrl = FusionController(slow, DWA, ControllerConfig(waypoint_turn_factor=0.0))
    assert ctrl.waypoint_reach == 0.5


def test_a_passed_key_point_whose_successor_is_covered_moves_that_one_along_the_path():
    # (4.05, 0) covers (4, 0) (0.05 m < 0.3 m) and cuts the sight line to it: key point 1 is
    # passed all the same; key point 2 moves to the first free sample after it, (4.5, 0)
    # (0.45 m from the point, 0.25 m from the sight line (3, 1) -> (4.5, 0))
    ctrl = _kp_ctrl(1)
    why = ctrl._advance_keypoints(np.array([3.0, 1.0]), 2.5, np.array([(4.05, 0.0)]))
    assert why == 'key point covered by an obstacle, moved along the path'
    assert ctrl.index == 2
    np.testing.assert_array_equal(ctrl.key_points, [(0, 0), (2, 0), (4.5, 0), (6, 0)])
    ctrl = _kp_ctrl(1, detour_search_m=0.0)
    why = ctrl._advance_keypoints(np.array([3.0, 1.0]), 2.5, np.array([(4.05, 0.0)]))
    assert why == 'key point covered by an obstacle, skipped' and ctrl.index == 3


def test_integer_key_points_move_to_a_sample_between_grid_points():
    ctrl = FusionController(ROBOT, DWA)
    ctrl.set_path([[0, 0], [2, 0], [6, 0]], [[0, 0], [1, 0], [2, 0], [2.5, 0], [3, 0], [6, 0]])
    assert ctrl.key_points.dtype == np.float64 and ctrl.path.dtype == np.float64
    assert ctrl._move_along_path(1, np.zeros(2), np.array([(2.0, 0.1)]))
    np.testing.assert_array_equal(ctrl.key_points[1], (2.5, 0))


def test_a_key_point_moved_along_the_path_is_judged_again():
    # (2, -0.2) covers (2, 0); it moves to (2.5, 0) (0.54 m from the point), which is within
    # 0.5 m of the robot: reached at once
    ctrl = _kp_ctrl(1)
    why = ctrl._advance_keypoints(np.array([2.5, 0.45]), 2.5, np.array([(2.0, -0.2)]))
    assert why == 'key point reached' and ctrl.index == 2
    np.testing.assert_array_equal(ctrl.key_points[1], (2.5, 0))


def test_a_hidden_key_point_moves_along_the_path():
    # (1.6, 0): 0.4 m from (2, 0) (not covering it) but on the sight line within 0.6 m of it
    ctrl = _kp_ctrl(1)
    why = ctrl._advance_keypoints(np.array([1.0, 0.0]), 1.0, np.array([(1.6, 0.0)]))
    assert why == 'key point covered by an obstacle, moved along the path'
    assert ctrl.index == 1
    np.testing.assert_array_equal(ctrl.key_points[1], (2.5, 0))
    assert ctrl._kp_s[1] == 2.5


def test_reaching_a_key_point_starts_a_fresh_progress_window():
    """progress_distance 1 m in 2 s: at t = 1.5 the robot (0.55 m on) reaches key point 0,
    which starts a new window; at t = 2 it is not blocked."""
    ctrl = ctrl_on([(1, 0), (5, 0)], path=line(0, 5), progress_time=2.0, progress_distance=1.0)
    assert ctrl.update(0.0, [0, 0, 0], [0, 0], None).reason == 'following path'
    out = ctrl.update(1.5, [0.55, 0, 0], [0, 0], None)
    assert out.reason == 'key point reached' and ctrl.index == 1
    assert ctrl._checkpoint[0] == 1.5 and ctrl._checkpoint[2] == pytest.approx(4.45)
    out = ctrl.update(2.0, [0.55, 0, 0], [0, 0], None)
    assert out.status is NavStatus.FOLLOWING and out.reason == 'following path'
    assert ctrl.reason == 'following path'
    assert ctrl.update(3.5, [0.55, 0, 0], [0, 0], None).status is NavStatus.BLOCKED


def test_a_turn_in_place_counts_against_the_progress_window():
    ctrl = ctrl_on([(-3, 0)], path=[(0, 0), (-3, 0)], progress_time=2.0)
    assert ctrl.update(0.0, [0, 0, 0], [0, 0], None).reason.startswith('turning')
    assert ctrl.update(1.9, [0, 0, 0], [0, 0], None).reason.startswith('turning')
    ctrl.update(2.0, [0, 0, 0], [0, 0], None)
    assert ctrl._checkpoint[0] == 0.0
    out = ctrl.update(2.1, [0, 0.1, math.pi], [0, 0], None)
    assert out.status is NavStatus.BLOCKED
    assert out.reason == 'blocked: less than 0.5 m progress in 2 s'


def test_lookahead_mode_keeps_the_key_point_index():
    ctrl = ctrl_on(KPS, path=line(0, 6), mode='lookahead')
    out = ctrl.update(0.0, [0.3, 0.0, 0.0], [0, 0], None)
    assert ctrl.index == 0 and out.reason == 'following path'
    np.testing.assert_array_equal(out.local_goal, (1.5, 0))


# --- checking the input of a step ------------------------------------------------------------

@pytest.mark.parametrize('t, pose, vel, obs, message', [
    (math.nan, [0, 0, 0], [0, 0], None, 't must be finite, got nan'),
    ('0', [0, 0, 0], [0, 0], None, "t must be a number, got '0'"),
    (0.0, [0, 0], [0, 0], None,
     'pose (3,) and velocity (2,) must be finite, got [0, 0], [0, 0]'),
    (0.0, [0, 0, 0], [0, 0, 0], None,
     'pose (3,) and velocity (2,) must be finite, got [0, 0, 0], [0, 0, 0]'),
    (0.0, [0, math.inf, 0], [0, 0], None,
     'pose (3,) and velocity (2,) must be finite, got [0, inf, 0], [0, 0]'),
    (0.0, [0, 0, 0], [math.nan, 0], None,
     'pose (3,) and velocity (2,) must be finite, got [0, 0, 0], [nan, 0]'),
    (0.0, [0, 0, 0], [0, 0], [[1, 2, 3]], 'obstacles must have shape (N, 2), got (1, 3)'),
    (0.0, [0, 0, 0], [0, 0], [1, 2], 'obstacles must have shape (N, 2), got (2,)'),
    (0.0, 'abc', [0, 0], None, "could not convert string to float: 'abc'"),
    (0.0, [0, 0, 0], [0, 0], 'xy', "could not convert string to float: 'xy'"),
])
def test_bad_input_fails_the_step_and_keeps_the_state(t, pose, vel, obs, message):
    ctrl = ctrl_on([(3, 0)], path=line(0, 3))
    out = ctrl.update(t, pose, vel, obs)
    assert (out.v, out.w, out.status) == (0.0, 0.0, NavStatus.FAILED)
    assert out.reason == f'bad input: {message}'
    assert out.local_goal is None and out.dwa is None
    assert (ctrl.status, ctrl.reason, ctrl._checkpoint) == (NavStatus.FOLLOWING,
                                                            'following path', None)


def test_bad_input_of_the_wrong_type_fails_the_step():
    ctrl = ctrl_on([(3, 0)], path=line(0, 3))
    out = ctrl.update(0.0, [0, 0, 0], {'v': 1}, None)
    assert out.status is NavStatus.FAILED and out.reason.startswith('bad input: ')


def test_numbers_given_as_strings_are_read_as_numbers(dwa_calls):
    ctrl = dwa_calls(ctrl_on([(3, 0)], path=line(0, 3)))
    out = ctrl.update(0.0, ['0', '0', '0'], ['0.3', '0'], [('1', '2')])
    assert out.status is NavStatus.FOLLOWING
    args = dwa_calls.calls[-1][0]
    np.testing.assert_array_equal(args[1], (0.3, 0.0))
    assert args[1].dtype == np.float64 and args[0].dtype == np.float64
    np.testing.assert_array_equal(args[3], [(1.0, 2.0)])


def test_input_shapes_accepted_and_unusable_obstacle_rows_dropped(dwa_calls):
    ctrl = dwa_calls(ctrl_on([(3, 0)], path=line(0, 3), slow_near_goal=False))
    for obs in (None, [], np.zeros((0, 3)), np.zeros((0, 2))):
        out = ctrl.update(0.0, [[0.0, 0.0, 0.0]], [[0.0], [0.0]], obs)
        assert out.status is NavStatus.FOLLOWING, obs
        args = dwa_calls.calls[-1][0]
        assert args[3].shape == (0, 2)
        np.testing.assert_array_equal(args[0], (0.0, 0.0, 0.0))
        np.testing.assert_array_equal(args[1], (0.0, 0.0))
    rows = [(1.0, 2.0), (math.nan, 0.5), (0.5, math.inf), (-1.0, -2.0), (math.nan, math.nan)]
    ctrl.update(0.1, (1.0, 0.0, 0.0), (0.1, 0.0), rows)
    got = dwa_calls.calls[-1][0][3]
    np.testing.assert_array_equal(got, [(1.0, 2.0), (-1.0, -2.0)])
    assert got.dtype == np.float64 and got.flags.c_contiguous
    ctrl.update(0.2, (1.0, 0.0, 0.0), (0.1, 0.0), [(1, 2)])
    assert dwa_calls.calls[-1][0][3].dtype == np.float64


# --- the escape guard's hand-over ------------------------------------------------------------

def test_the_guard_replaces_the_command_only_while_following_near_moving_obstacles(
        monkeypatch):
    ctrl = ctrl_on([(5, 0)], path=line(0, 5))
    asked = []

    def fake(pose, vel, command, obstacles, moving, res=None):
        asked.append((pose, vel, command, obstacles, moving, res))
        return GuardDecision(-0.2, 0.7, True, 'emergency: test', 0.3, 0.1)

    monkeypatch.setattr(ctrl, 'guard', fake)
    disc = _disc(3.0, 0.0, -0.5, 0.0)
    wall = np.array([(0.0, 3.0)])
    out = ctrl.update(0.0, [0, 0, 0], [0.3, 0], wall, disc)
    pose, vel, command, obstacles, moving, res = asked[-1]
    np.testing.assert_array_equal(pose, (0, 0, 0))
    np.testing.assert_array_equal(vel, (0.3, 0))
    np.testing.assert_array_equal(obstacles, wall)
    assert moving is disc and res is out.dwa and res is not None
    assert command == (res.v, res.w)
    assert (out.v, out.w, out.status, out.reason) == (-0.2, 0.7, NavStatus.FOLLOWING,
                                                      'emergency: test')
    np.testing.assert_array_equal(out.local_goal, (5, 0))
    assert ctrl.reason == 'emergency: test'
    n = len(asked)
    for moving in (None, MovingObstacles(np.zeros((0, 7)))):
        out = ctrl.update(0.1, [0, 0, 0], [0.3, 0], wall, moving)
        assert out.reason == 'following path' and (out.v, out.w) == (out.dwa.v, out.dwa.w)
    assert len(asked) == n
    # braking at the goal is following: guarded; the goal reached is not
    out = ctrl.update(0.2, [4.9, 0, 0], [0.3, 0], wall, disc)
    assert out.reason == 'emergency: test' and len(asked) == n + 1
    assert asked[-1][2] == (0.0, pytest.approx(0.0)) and asked[-1][5] is None
    out = ctrl.update(0.3, [4.9, 0, 0], [0.0, 0], wall, disc)
    assert out.status is NavStatus.REACHED and len(asked) == n + 1


def test_a_kept_command_passes_unchanged(monkeypatch):
    ctrl = ctrl_on([(5, 0)], path=line(0, 5))
    monkeypatch.setattr(ctrl, 'guard', lambda *a, **k: GuardDecision(9.0, 9.0, False, 'x',
                                                                      math.inf, 1.0))
    out = ctrl.update(0.0, [0, 0, 0], [0.3, 0], None, _disc(3.0, 0.0, -0.5, 0.0))
    assert out.reason == 'following path' and ctrl.reason == 'following path'
    assert (out.v, out.w) == (out.dwa.v, out.dwa.w) and out.v < 9.0
