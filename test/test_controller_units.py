"""FusionController's parts one at a time on hand-made scenes: the segment check, the look-ahead
goal, covered and hidden key points, moving a key point along the path, cancel and resume,
the rotation window and the escape guard's inputs. Expected values are worked out by hand
(or by brute force) in the tests."""
import dataclasses
import math

import numpy as np
import pytest

from fusion_nav.core.control import controller as controller_mod
from fusion_nav.core.control.controller import (
    ControllerConfig,
    FusionController,
    NavStatus,
    arc_speed_limit,
    segment_clear,
)
from fusion_nav.core.control.dwa import DWAResult
from fusion_nav.core.control.escape import guard as escape_guard
from fusion_nav.core.control.predictive import MovingObstacles
from fusion_nav.core.control.presets import load_preset

ROBOT, DWA = load_preset('paper')
NONE = np.zeros((0, 2))


def line(x0, x1, step=0.5, y=0.0):
    """Samples (x, y) from x0 to x1 every ``step`` (exact binary fractions for 0.5/0.25)."""
    xs = np.arange(x0, x1 + step / 2, step)
    return np.c_[xs, np.full_like(xs, y)]


def brute_clear(p, q, obstacles, radius, n=4001):
    """Oracle: least distance of each obstacle point to n samples of the segment p-q."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    pts = np.asarray(p, float) + s * (np.asarray(q, float) - np.asarray(p, float))
    d = np.sqrt(((obstacles[:, None, :] - pts[None]) ** 2).sum(-1)).min(axis=1)
    return d


# --- segment_clear -----------------------------------------------------------------------

def test_segment_clear_matches_brute_force_distances():
    rng = np.random.default_rng(3)
    checked = zero_len = single = 0
    for k in range(600):
        p = rng.uniform(-2.0, 2.0, 2)
        q = p.copy() if k % 7 == 0 else p + rng.uniform(-1.5, 1.5, 2)
        n = 1 if k % 3 == 0 else int(rng.integers(2, 6))
        obs = p + rng.uniform(-2.0, 2.0, (n, 2))
        radius = float(rng.uniform(0.1, 1.0))
        d = brute_clear(p, q, obs, radius)
        if np.abs(d - radius).min() < 2e-3:
            continue                       # too close to the radius for the sampled oracle
        assert segment_clear(p, q, obs, radius) == bool((d >= radius).all()), (p, q, obs)
        checked += 1
        zero_len += k % 7 == 0
        single += n == 1
    assert checked > 500 and zero_len > 50 and single > 150


def test_segment_clear_hand_cases():
    p, q = np.array([1.0, 1.0]), np.array([3.0, 1.0])
    assert segment_clear(p, q, NONE, 0.5)
    assert not segment_clear(p, q, np.array([[2.0, 1.2]]), 0.5)          # one point on it
    assert segment_clear(p, q, np.array([[0.4, 1.0]]), 0.5)              # 0.6 m behind p
    assert not segment_clear(p, q, np.array([[0.6, 1.0]]), 0.5)          # 0.4 m behind p
    assert segment_clear(p, q, np.array([[3.6, 1.0]]), 0.5)              # 0.6 m beyond q
    assert not segment_clear(p, q, np.array([[3.4, 1.0]]), 0.5)          # 0.4 m beyond q
    assert segment_clear(p, q, np.array([[4.5, 1.0], [5.0, 1.0]]), 0.5)
    # a short segment (length 0.5): the point is 0.1 m from q, 0.6 m from p
    assert not segment_clear(p, p + [0.5, 0.0], np.array([[1.6, 1.0]]), 0.2)
    # exactly at the radius counts as clear (0.5 m above the middle of the segment)
    assert segment_clear(np.zeros(2), np.array([2.0, 0.0]), np.array([[1.0, 0.5]]), 0.5)
    assert not segment_clear(np.zeros(2), np.array([2.0, 0.0]), np.array([[1.0, 0.49]]), 0.5)


def test_segment_clear_zero_length_segment_is_a_point():
    p = np.array([1.0, 2.0])
    assert segment_clear(p, p.copy(), np.array([[1.0, 3.0], [2.0, 2.0]]), 0.9)
    assert not segment_clear(p, p.copy(), np.array([[1.0, 3.0], [1.5, 2.0]]), 0.9)
    assert segment_clear(p, p.copy(), np.array([[1.0, 2.5]]), 0.5)        # exactly at radius
    assert segment_clear(p, p.copy(), NONE, 0.5)


# --- covered and hidden key points --------------------------------------------------------

def test_kp_blocked_is_an_obstacle_point_nearer_than_robot_plus_obstacle_radius():
    ctrl = FusionController(ROBOT, DWA)
    r = ROBOT.radius + DWA.obstacle_radius
    assert ctrl.r_sum == r
    p = np.array([2.0, 1.0])
    assert not ctrl._kp_blocked(p, NONE)
    near = np.array([[5.0, 5.0], [2.2, 1.1]])                     # 0.224 m < 0.3 m
    assert np.hypot(*(near[1] - p)) < r
    assert ctrl._kp_blocked(p, near)
    assert ctrl._kp_blocked(p, near[::-1].copy())
    assert not ctrl._kp_blocked(p, np.array([[5.0, 5.0], [2.0, 1.35]]))   # 0.35 m
    assert not ctrl._kp_blocked(p, np.array([[-2.2, -1.1]]))
    assert not ctrl._kp_blocked(np.zeros(2), np.array([[r, 0.0]]))   # exactly r: not covered


@pytest.mark.parametrize('xy, p, obs, hidden', [
    ((0, 0), (1.5, 0), [], False),                       # nothing sensed
    ((0, 0), (1.5, 0), [(1.2, 0.0)], True),              # one point 0.3 m before the key point
    ((0, 0), (1.5, 0), [(1.2, 0.0), (9, 9)], True),
    ((0, 0), (2.0, 0), [(1.8, 0.0)], True),              # exactly hidden_skip_m away
    ((0, 0), (2.5, 0), [(2.3, 0.0)], False),             # farther than hidden_skip_m
    ((0, 0), (1.5, 0), [(0.7, 0.0)], False),             # on the line, 0.8 m > cover_radius
    ((0, 0), (1.5, 0), [(1.0, 0.0)], True),              # exactly cover_radius from it
    ((2, 2), (1, 1), [(1.3, 1.3)], True),                # 0.42 m from it, on the line
    ((0, 0), (1.5, 0), [(1.5, 0.3)], False),             # near it but 0.3 m off the line
    ((0, 0), (1.5, 0), [(1.2, 0.12)], False),            # 0.12 m off the line (sight: 0.1)
    ((0, 0), (1.5, 0), [(1.2, 0.08)], True),
])
def test_kp_hidden(xy, p, obs, hidden):
    """Hidden: the key point within hidden_skip_m (2 m) of the robot, and an obstacle point
    within cover_radius (0.5 m) of it closer than obstacle_radius + 0.05 = 0.1 m to the
    line of sight."""
    ctrl = FusionController(ROBOT, DWA, ControllerConfig(cover_radius=0.5, hidden_skip_m=2.0))
    obs = np.array(obs, float).reshape(-1, 2)
    assert ctrl._kp_hidden(np.array(xy, float), np.array(p, float), obs) is hidden


# --- moving a covered key point along the path ------------------------------------------

def _moving_ctrl(kp, path, **cfg):
    ctrl = FusionController(ROBOT, DWA, ControllerConfig(**cfg))
    ctrl.set_path(np.array(kp, float), path)
    return ctrl


KP = [(0, 0), (2, 0), (6, 0)]          # key point 1 at s = 2 m; detour search 3 m: s < 5 m


@pytest.mark.parametrize('xy, obs, want', [
    ((0, 0), [], (2.5, 0)),                                      # the first sample after it
    ((0, 0), [(2.25, 0.1)], (3.0, 0)),                           # 2.5 is 0.27 m from a point
    ((0, 0), [(3.1, 0.0)], (2.5, 0)),                            # 2.5 is 0.6 m from it
    ((0, 0), [(2.5, None)], (2.5, 0)),                           # exactly r_sum + 0.1 away
    ((0, 0), [(2.5, 0.39)], (3.0, 0)),
    ((0, 0), [(x, 0.1) for x in np.arange(2.5, 4.05, 0.1)], (4.5, 0)),
    ((1, 0), [(2.0, 0.05)], (3.0, 0)),                           # 2.5 free but hidden
])
def test_move_along_path_takes_the_first_free_visible_sample(xy, obs, want):
    ctrl = _moving_ctrl(KP, line(0, 6))
    r = ctrl.r_sum + 0.1
    obs = np.array([(x, r if y is None else y) for x, y in obs], float).reshape(-1, 2)
    assert ctrl._move_along_path(1, np.array(xy, float), obs)
    np.testing.assert_array_equal(ctrl.key_points[1], want)
    assert ctrl._kp_s[1] == want[0]                # its arc length along the straight path
    np.testing.assert_array_equal(ctrl.key_points[[0, 2]], [KP[0], KP[2]])


def test_move_along_path_without_a_free_sample_keeps_the_key_point():
    # every sample from 2.5 to 4.5 within 0.1 m of a point; 5.0 and 5.5 free but past the
    # detour search (2 + 3 m)
    ctrl = _moving_ctrl(KP, line(0, 6))
    obs = np.c_[np.arange(2.4, 4.65, 0.1), np.full(23, 0.1)]
    assert not ctrl._move_along_path(1, np.zeros(2), obs)
    np.testing.assert_array_equal(ctrl.key_points, KP)
    assert list(ctrl._kp_s) == [0.0, 2.0, 6.0]


def test_move_along_path_stops_before_the_next_key_point():
    ctrl = _moving_ctrl([(0, 0), (2, 0), (3, 0)], line(0, 6))
    assert ctrl._move_along_path(1, np.zeros(2), NONE)           # the only sample between
    np.testing.assert_array_equal(ctrl.key_points[1], (2.5, 0))
    ctrl = _moving_ctrl([(0, 0), (2, 0), (3, 0)], line(0, 6))
    # 2.5 covered, the next key point's own sample (3, 0) free: not a candidate
    assert not ctrl._move_along_path(1, np.zeros(2), np.array([[2.5, 0.2]]))
    np.testing.assert_array_equal(ctrl.key_points[1], (2, 0))


def test_move_along_path_ignores_rounding_duplicates_of_the_key_points():
    """Samples 1e-9 m after key point 1 and 1e-9 m before key point 2 are the key points
    themselves: with the sample between them covered there is nothing to move to."""
    path = np.array([(0, 0), (1, 0), (2, 0), (2 + 1e-9, 0), (2.5, 0), (3 - 1e-9, 0), (3, 0)])
    ctrl = _moving_ctrl([(0, 0), (2, 0), (3, 0)], path)
    assert ctrl._path_s[3] == ctrl._kp_s[1] + 1e-9 and ctrl._path_s[5] == ctrl._kp_s[2] - 1e-9
    assert not ctrl._move_along_path(1, np.zeros(2), np.array([[2.5, 0.2]]))
    np.testing.assert_array_equal(ctrl.key_points[1], (2, 0))
    assert ctrl._move_along_path(1, np.zeros(2), NONE)
    np.testing.assert_array_equal(ctrl.key_points[1], (2.5, 0))


# --- the look-ahead goal -----------------------------------------------------------------

def _look(kp_goal, path, lookahead=1.5):
    ctrl = FusionController(ROBOT, DWA, ControllerConfig(mode='lookahead',
                                                         lookahead_m=lookahead))
    ctrl.set_path(np.array([kp_goal], float), np.asarray(path, float))
    return ctrl


def test_lookahead_straight_path_farthest_visible_point_within_l():
    ctrl = _look((5, 0), line(0, 5))
    np.testing.assert_array_equal(ctrl._lookahead_goal(np.zeros(2), NONE), (1.5, 0))  # at L
    np.testing.assert_array_equal(ctrl._lookahead_goal(np.array([0.2, 0.0]), NONE), (1.5, 0))
    # a wall point 0.25 m from the line to (1.5, 0) but 0.32 m from (1.0, 0)
    wall = np.array([[1.2, 0.25]])
    np.testing.assert_array_equal(ctrl._lookahead_goal(np.zeros(2), wall), (1.0, 0))
    # the goal within L and in sight
    np.testing.assert_array_equal(ctrl._lookahead_goal(np.array([4.0, 0.0]),
                                                       np.array([[0.0, 3.0]])), (5, 0))


def test_lookahead_l_shaped_path_with_a_wall_hiding_the_second_leg():
    path = np.r_[line(0, 1, 0.25), np.c_[np.ones(4), [0.25, 0.5, 0.75, 1.0]]]
    ctrl = _look((1, 1), path)
    far = np.array([[5.0, 5.0]])
    # the whole L lies within 1.5 m; the goal (1, 1) is 1.41 m away and in sight
    np.testing.assert_array_equal(ctrl._lookahead_goal(np.zeros(2), far), (1, 1))
    ctrl = _look((1, 3), np.r_[path, [(1, 2), (1, 3)]])
    np.testing.assert_array_equal(ctrl._lookahead_goal(np.zeros(2), far), (1, 1))
    # (0.8, 0.6): 0.14 m from the line to (1, 1), 0 to (1, 0.75), 0.18 to (1, 0.5),
    # 0.39 m to (1, 0.25)
    wall = np.array([[0.8, 0.6], [5.0, 5.0]])
    np.testing.assert_array_equal(ctrl._lookahead_goal(np.zeros(2), wall), (1, 0.25))


def test_lookahead_u_shaped_path_takes_the_run_that_starts_at_the_robot():
    # up 2 m, across 1.5 m, down to the goal: from (1, 1) the goal is exactly L = 1.5 m away
    up = np.c_[np.ones(5), 1 + np.arange(5) * 0.5]
    across = np.array([(1.5, 3.0), (2.0, 3.0), (2.5, 3.0)])
    down = np.c_[np.full(4, 2.5), [2.5, 2.0, 1.5, 1.0]]
    path = np.r_[up, across, down]
    xy = np.array([1.0, 1.0])
    far = np.array([[9.0, 9.0]])
    ctrl = _look((2.5, 1.0), path)
    np.testing.assert_array_equal(ctrl._lookahead_goal(xy, far), (2.5, 1.0))
    np.testing.assert_array_equal(ctrl._lookahead_goal(xy, NONE), (2.5, 1.0))
    # the goal 2 m on: within L are up[:4] (run 1), then (2.5, 1.0) (run 2, in sight too):
    # the look-ahead point is the end of run 1
    path2 = np.r_[path, [(3.0, 1.0), (3.5, 1.0), (4.5, 1.0)]]
    ctrl = _look((4.5, 1.0), path2)
    np.testing.assert_array_equal(ctrl._lookahead_goal(xy, NONE), (1.0, 2.5))
    np.testing.assert_array_equal(ctrl._lookahead_goal(xy, far), (1.0, 2.5))


def test_lookahead_one_sample_outside_l_breaks_the_run():
    path = np.array([(0, 0), (0.5, 0), (1.0, 0), (1.6, 0), (1.0, 0.5), (1.0, 1.0), (3, 3)])
    ctrl = _look((3, 3), path)
    np.testing.assert_array_equal(ctrl._lookahead_goal(np.zeros(2), NONE), (1.0, 0))


def test_lookahead_fallback_is_the_next_path_sample():
    # nothing within L (the robot 3 m off the path): the second sample
    ctrl = _look((5, 0), line(0, 5))
    np.testing.assert_array_equal(ctrl._lookahead_goal(np.array([0.0, 3.0]), NONE), (0.5, 0))
    # every sample within L hidden (a point right in front of the robot)
    wall = np.array([[0.2, 0.0]])
    np.testing.assert_array_equal(ctrl._lookahead_goal(np.array([0.0, 0.0]), wall), (0.5, 0))
    ctrl = _look((5, 0), [(0, 0), (5, 0)])
    np.testing.assert_array_equal(ctrl._lookahead_goal(np.array([0.0, 3.0]), NONE), (5, 0))
    ctrl = _look((5, 0), [(5, 0)])
    np.testing.assert_array_equal(ctrl._lookahead_goal(np.array([0.0, 3.0]), NONE), (5, 0))


# --- cancel, resume, the rotation window ------------------------------------------------

def test_cancel_drops_the_path_with_its_reason():
    ctrl = FusionController(ROBOT, DWA)
    ctrl.set_path(np.array([[3.0, 0.0]]), None)
    ctrl.cancel()
    assert ctrl.status is NavStatus.IDLE and ctrl.reason == 'cancelled'
    assert ctrl.goal is None and ctrl.path_length_m == 0.0
    out = ctrl.update(0.0, [0, 0, 0], [0, 0], None)
    assert (out.v, out.w, out.status, out.reason) == (0.0, 0.0, NavStatus.IDLE, 'cancelled')


def test_resume_after_blocked_starts_a_fresh_no_admissible_window():
    """Rolling at 1 m/s with an obstacle point inside the robot's disc ahead: every arc in
    the window goes deeper, nothing is admissible, BLOCKED after no_admissible_time (3 s);
    resume follows again and counts the 3 s afresh."""
    ctrl = FusionController(ROBOT, DWA, ControllerConfig(no_admissible_time=3.0))
    ctrl.set_path(np.array([[5.0, 0.0]]), line(0, 5))
    ring = np.array([[0.2, 0.0]])
    pose, vel = [0.0, 0.0, 0.0], [1.0, 0.0]
    ctrl.resume()                                          # not blocked: nothing changes
    assert (ctrl.status, ctrl.reason) == (NavStatus.FOLLOWING, 'following path')
    out = ctrl.update(0.0, pose, vel, ring)
    assert out.status is NavStatus.FOLLOWING and out.reason == 'no admissible velocity: stop'
    assert ctrl.update(2.9, pose, vel, ring).status is NavStatus.FOLLOWING
    out = ctrl.update(3.0, pose, vel, ring)
    assert out.status is NavStatus.BLOCKED
    assert out.reason == 'blocked: no admissible velocity for 3.0 s'
    ctrl.resume()
    assert (ctrl.status, ctrl.reason) == (NavStatus.FOLLOWING, 'following path (resumed)')
    assert ctrl.index == 0 and ctrl.path_length_m == 5.0      # the path kept
    for t in (3.1, 6.0):
        out = ctrl.update(t, pose, vel, ring)
        assert out.status is NavStatus.FOLLOWING and out.reason == 'no admissible velocity: stop'
    out = ctrl.update(6.2, pose, vel, ring)
    assert out.status is NavStatus.BLOCKED
    assert out.reason == 'blocked: no admissible velocity for 3.1 s'


@pytest.mark.parametrize('w0, w, want', [
    (0.0, -1.0, -1.0),                       # inside the window: as asked
    (0.0, 1.0, 1.0),
    (0.0, -3.0, -0.5 * math.pi),             # window +/- acc_w_max * dt = 5 pi * 0.1
    (0.0, 3.0, 0.5 * math.pi),
    (1.0, 5.0, 1.0 + 0.5 * math.pi),
    (-6.0, -7.0, -2.0 * math.pi),            # w_max = 2 pi
    (6.0, 7.0, 2.0 * math.pi),
])
def test_window_w(w0, w, want):
    ctrl = FusionController(ROBOT, DWA)
    assert ctrl._window_w(np.array([0.3, w0]), w) == pytest.approx(want, abs=1e-12)


# --- the escape guard ---------------------------------------------------------------------

def _result(scores, valid):
    scores, valid = np.asarray(scores, float), np.asarray(valid, bool)
    n = len(scores)
    samples = np.c_[np.linspace(0.0, 1.0, n), np.linspace(-1.0, 1.0, n)]
    return DWAResult(0.0, 0.0, np.zeros((1, 3)), bool(valid.any()), samples,
                     np.where(valid, scores, -np.inf), valid, ~valid, np.zeros(n),
                     int(np.argmax(np.where(valid, scores, -np.inf))) if valid.any() else -1)


@pytest.fixture
def spy(monkeypatch):
    calls = []

    def fake(*args, **kwargs):
        calls.append((args, kwargs))
        return escape_guard(*args, **kwargs)

    monkeypatch.setattr(controller_mod, 'guard', fake)
    return calls


def _disc(x, y, vx, vy):
    return MovingObstacles(np.array([[x, y, vx, vy, 0.3, 0.02, 0.03]]), ids=(7,))


def test_guard_passes_the_best_admissible_samples_in_score_order(spy):
    dwa = dataclasses.replace(DWA, sim_dt=0.05)
    ctrl = FusionController(ROBOT, dwa)
    pose, vel = np.array([0.0, 0.0, 0.0]), np.array([0.5, 0.0])
    moving = _disc(-3.0, 0.0, -0.5, 0.0)
    static = np.array([[0.0, 4.0]])
    # 20 samples, scores with ties; 3 and 11 invalid (their scores would be the best)
    scores = np.array([2, 5, 5, 9, 1, 5, 3, 2, 5, 3, 1, 9, 2, 2, 4, 5, 0, 3, 2, 5], float)
    valid = np.ones(20, bool)
    valid[[3, 11]] = False
    res = _result(scores, valid)
    res.scores[[3, 11]] = 9.0                  # stale scores must not matter
    ranked = [1, 2, 5, 8, 15, 19, 14, 6, 9, 17, 0, 7, 12, 13, 18, 4, 10, 16]   # by hand
    out = ctrl.guard(pose, vel, (0.5, 0.0), static, moving, res)
    args, kwargs = spy[-1]
    assert args[0] is ROBOT and args[1] is pose and args[2] is vel
    assert args[3] == (0.5, 0.0) and args[4] is moving and args[5] is static
    assert args[6] == ctrl.r_sum and args[8] == 0.05 and not kwargs and len(args) == 9
    np.testing.assert_array_equal(args[7], res.samples[ranked[:8]])
    assert out == escape_guard(ROBOT, pose, vel, (0.5, 0.0), moving, static, ctrl.r_sum,
                               res.samples[ranked[:8]], 0.05)
    ctrl.guard(pose, vel, (0.5, 0.0), static, moving, res, alternatives=30)
    np.testing.assert_array_equal(spy[-1][0][7], res.samples[ranked])      # all 18 valid
    ctrl.guard(pose, vel, (0.5, 0.0), static, moving, res, alternatives=3)
    np.testing.assert_array_equal(spy[-1][0][7], res.samples[ranked[:3]])
    res.valid[:] = False
    ctrl.guard(pose, vel, (0.5, 0.0), static, moving, res)
    assert spy[-1][0][7] is None
    ctrl.guard(pose, vel, (0.5, 0.0), static, moving, None)
    assert spy[-1][0][7] is None
    assert len(spy) == 5


def test_guard_keeps_a_safe_command_and_replaces_one_into_a_closing_disc():
    """Nothing near, or a disc behind going away: the command is kept. A disc 1.5 m ahead
    closing at 2 m/s meets the robot within (1.5 - 0.3 - 0.25) / 2.5 = 0.4 s whatever it
    does (0.4 m/s^2 cannot get it out of the way): the command is replaced."""
    ctrl = FusionController(ROBOT, DWA)
    pose, vel, cmd = np.zeros(3), np.array([0.5, 0.0]), (0.6, 0.0)
    res = _result(np.arange(10.0), np.ones(10, bool))
    for moving in (None, MovingObstacles(np.zeros((0, 7))), _disc(-1.5, 0.0, -0.5, 0.0)):
        dec = ctrl.guard(pose, vel, cmd, NONE, moving, res)
        assert not dec.replaced and (dec.v, dec.w) == cmd and dec.reason == ''
    dec = ctrl.guard(pose, vel, cmd, NONE, _disc(1.5, 0.0, -2.0, 0.0), res)
    assert dec.replaced and dec.reason.startswith('emergency: escaping from moving obstacle 7')
    assert dec.t_contact < 0.5
    dec = ctrl.guard(pose, vel, cmd, NONE, _disc(1.5, 0.0, -2.0, 0.0), None)
    assert dec.replaced and dec.t_contact < 0.5


# --- arc_speed_limit -----------------------------------------------------------------------
def _closest_approach(pose, v, w, target, t_end=30.0, dt=1e-3):
    """Oracle: a unicycle integrated at constant (v, w); its least distance to ``target``."""
    t = np.arange(0.0, t_end, dt)
    x = pose[0] + v / w * (np.sin(pose[2] + w * t) - math.sin(pose[2]))
    y = pose[1] - v / w * (np.cos(pose[2] + w * t) - math.cos(pose[2]))
    return float(np.hypot(x - target[0], y - target[1]).min())


@pytest.mark.parametrize('pose, target', [
    ((0.0, 0.0, 0.0), (0.5, 0.4)),        # ahead, to the left
    ((1.0, 2.0, 2.0), (0.4, 2.2)),        # heading up-left, target to its left
    ((0.0, 0.0, 0.3), (0.3, -0.8)),       # to the right, behind the side
])
def test_arc_speed_limit_is_the_fastest_speed_whose_tightest_turn_passes_the_target(pose, target):
    w_max = 0.5
    v = arc_speed_limit(np.array(pose), np.array(target), w_max)
    side = math.copysign(1.0, math.sin(math.atan2(target[1] - pose[1], target[0] - pose[0])
                                       - pose[2]))
    assert _closest_approach(pose, v, side * w_max, target) < 2e-3
    # 10 % faster at the same turn rate the arc is wider and misses the target
    assert _closest_approach(pose, 1.1 * v, side * w_max, target) > 0.02


def test_arc_speed_limit_straight_ahead_is_unlimited():
    assert arc_speed_limit(np.array([0.0, 0.0, 0.0]), np.array([2.0, 0.0]), 0.5) == math.inf
