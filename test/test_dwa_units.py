"""Improved DWA, helper by helper: each function of ``core.control.dwa`` against a reference
written here - the window from the robot's limits, the paper's equations as loops over
points, distances by brute force, the Gaussian of the sigma smoothing from its formula."""
from __future__ import annotations

from dataclasses import replace
import math

import numpy as np
import pytest
from test_oracles_dwa import reference_dwa

from fusion_nav.core.control import dwa as D
from fusion_nav.core.control import predictive as P
from fusion_nav.core.control.dwa import DWAConfig, DWAPlanner
from fusion_nav.core.control.predictive import MovingObstacles
from fusion_nav.core.control.presets import load_preset
from fusion_nav.core.control.robot import RobotConfig
from fusion_nav.core.errors import ConfigError

PAPER, PAPER_DWA = load_preset('paper')
# Limits whose products are exact in binary: dv = 0.125 m/s, dw = 0.5 rad/s per 0.25 s step.
EXACT = RobotConfig(v_min=-0.25, v_max=1.0, w_max=2.0, v_resolution=0.0625, w_resolution=0.25,
                    acc_v_max=0.5, acc_w_max=2.0, dt=0.25, predict_time=2.0, radius=0.25)


def wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def nearest(p, obs) -> float:
    return min(math.hypot(p[0] - ox, p[1] - oy) for ox, oy in obs)


# --- DWAConfig ------------------------------------------------------------------------

@pytest.mark.parametrize('name', ['alpha', 'beta', 'gamma', 'theta', 'obstacle_radius',
                                  'v_floor', 'goal_radius'])
def test_non_negative_fields_take_zero_and_refuse_negatives(name):
    weights = dict(alpha=1.0) if name != 'alpha' else dict(beta=1.0)
    cfg = DWAConfig(**{**weights, name: 0})
    assert getattr(cfg, name) == 0.0 and type(getattr(cfg, name)) is float
    with pytest.raises(ConfigError, match=name):
        DWAConfig(**{name: -0.01})


@pytest.mark.parametrize('name', ['dist_cap', 'smoothing_sigma', 'turn_gain', 'grid_resolution',
                                  'exact_margin', 'predict_time', 'sim_dt', 'max_turn'])
def test_positive_fields_refuse_zero(name):
    with pytest.raises(ConfigError, match=name):
        DWAConfig(**{name: 0.0})
    value = 0.04 if name == 'grid_resolution' else 1
    cfg = DWAConfig(**{name: value})
    assert getattr(cfg, name) == value and type(getattr(cfg, name)) is float


@pytest.mark.parametrize('name', ['predict_time', 'sim_dt', 'max_turn'])
def test_optional_fields_take_none(name):
    assert getattr(DWAConfig(**{name: None}), name) is None
    with pytest.raises(ConfigError, match=name):
        DWAConfig(**{name: 'x'})


@pytest.mark.parametrize('name, allowed', [
    ('smoothing', ('none', 'fox')), ('clearance_method', ('grid', 'kdtree', 'brute')),
    ('heading_mode', ('turn', 'end', 'mean')), ('trajcost_units', ('paper', 'unit')),
    ('trajcost_length', ('window', 'full'))])
def test_option_fields_take_exactly_their_choices(name, allowed):
    for value in allowed:
        assert getattr(DWAConfig(**{name: value}), name) == value
    for value in ('', value.upper(), 'XX' + value + 'XX'):
        with pytest.raises(ConfigError, match=name):
            DWAConfig(**{name: value})


def test_exact_margin_must_cover_two_point_two_cells():
    DWAConfig(grid_resolution=0.05, exact_margin=2.2 * 0.05)      # the bound itself is fine
    with pytest.raises(ConfigError, match='exact_margin'):
        DWAConfig(grid_resolution=0.05, exact_margin=0.1099)
    DWAConfig(grid_resolution=0.1, exact_margin=0.25)
    with pytest.raises(ConfigError, match=r'exact_margin \(0\.2\) must be >= 2\.2 \* '
                                          r'grid_resolution \(0\.22\)'):
        DWAConfig(grid_resolution=0.1, exact_margin=0.2)


def test_one_positive_weight_is_enough():
    for name in ('alpha', 'beta', 'gamma', 'theta'):
        weights = dict(alpha=0.0, beta=0.0, gamma=0.0, theta=0.0)
        DWAConfig(**{**weights, name: 1e-6})
    with pytest.raises(ConfigError, match=r'^at least one of alpha, beta, gamma, theta must be '
                                          r'> 0$'):
        DWAConfig(alpha=0.0, beta=0.0, gamma=0.0, theta=0.0)


# --- eqs. 7-10: the window --------------------------------------------------------------

def test_velocity_space_and_dynamic_window_from_the_limits():
    assert D.velocity_space(EXACT) == (-0.25, 1.0, -2.0, 2.0)
    assert D.dynamic_window(EXACT, 0.5, -0.75) == (0.375, 0.625, -1.25, -0.25)


@pytest.mark.parametrize('v, w, expect', [
    (0.5, 0.0, (0.375, 0.625, -0.5, 0.5)),             # inside V_s: V_d itself
    (0.95, 1.75, (0.825, 1.0, 1.25, 2.0)),             # upper limits cut
    (-0.2, -1.75, (-0.25, -0.075, -2.0, -1.25)),       # lower limits cut
    (1.5, 3.0, (1.0, 1.0, 2.0, 2.0)),                  # beyond V_s above: clamped to its edge
    (-1.0, -3.0, (-0.25, -0.25, -2.0, -2.0)),          # beyond V_s below
    (1.125, 2.5, (1.0, 1.0, 2.0, 2.0)),                # V_d touches V_s at one point
])
def test_window_bounds(v, w, expect):
    assert D.window_bounds(EXACT, v, w) == pytest.approx(expect, abs=1e-12)


@pytest.mark.parametrize('lo, hi, limit, expect', [
    (-1.0, 1.0, 0.5, (-0.5, 0.5)),
    (-0.25, 0.25, 0.5, (-0.25, 0.25)),
    (0.75, 1.5, 0.5, (0.75, 0.75)),      # all beyond +limit: the edge nearest 0
    (-1.5, -0.75, 0.5, (-0.75, -0.75)),  # all beyond -limit
    (0.5, 1.0, 0.5, (0.5, 0.5)),         # touching the limit
    (-1.0, -0.5, 0.5, (-0.5, -0.5)),
])
def test_limit_turn(lo, hi, limit, expect):
    assert D.limit_turn(lo, hi, limit) == expect


@pytest.mark.parametrize('lo, hi, res, n', [
    (0.0, 0.3, 0.1, 4), (0.0, 0.31, 0.1, 5), (-1.0, 1.0, 0.25, 9), (0.2, 0.2, 0.1, 1),
    (0.2, 0.2 + 1e-13, 0.1, 1), (0.0, 0.05, 0.1, 2),
    (0.0, 0.1 * 3, 0.1, 4)])                    # 0.30000000000000004 / 0.1 is just above 3
def test_sample_axis(lo, hi, res, n):
    s = D.sample_axis(lo, hi, res)
    assert len(s) == n and s[0] == lo and s[-1] == pytest.approx(hi, abs=1e-12)
    if n > 1:
        assert np.diff(s) == pytest.approx(np.full(n - 1, (hi - lo) / (n - 1)))
        assert (hi - lo) / (n - 2 if n > 2 else 1) > res or n == 2   # no fewer would do


def test_a_window_up_to_1e_12_wide_is_one_sample():
    # even at a resolution finer than that width
    assert D.sample_axis(0.0, 1e-12, 1e-4).tolist() == [0.0]
    assert len(D.sample_axis(0.0, 3e-12, 1e-12)) == 4


def test_admissible_velocities_eq9():
    r = EXACT                   # sqrt(2 d a_v) = 1 m/s and sqrt(2 d a_w) = 2 rad/s at d = 1 m
    v = np.array([1.0, 1.001, 0.5, 0.5, 0.0, 1.001])
    w = np.array([2.0, 0.0, -2.0, -2.001, 0.0, 2.001])
    out = D.admissible_velocities(v, w, np.ones(6), r)
    assert out.tolist() == [True, False, True, False, True, False]
    # the bound itself, up to 1e-12 of rounding slack, is admissible (eq. 9 is <=)
    edge = D.admissible_velocities(np.array([1.0 + 1e-12, 0.0]), np.array([0.0, 2.0 + 1e-12]),
                                   np.ones(2), r)
    assert edge.tolist() == [True, True]
    # behind the start (negative distance) counts as zero: only standing still is admissible
    d = np.full(3, -1.0)
    assert D.admissible_velocities(np.array([0.0, 0.01, 0.0]), np.array([0.0, 0.0, 0.01]), d,
                                   r).tolist() == [True, False, False]


# --- eq. 6 and the clearances -----------------------------------------------------------

def test_rollout_eq6_step_by_step():
    pose = np.array([0.5, -1.0, 2.0])
    v, w = np.array([0.4, 1.0, 0.0]), np.array([0.7, -2.0, 1.0])
    out = D.rollout(pose, v, w, 0.2, 6)
    assert out.shape == (3, 7, 3)
    for s in range(3):
        x, y, yaw = pose
        for k in range(7):
            assert out[s, k] == pytest.approx([x, y, yaw], abs=1e-12)
            x, y, yaw = x + v[s] * 0.2 * math.cos(yaw), y + v[s] * 0.2 * math.sin(yaw), \
                yaw + w[s] * 0.2


def test_point_clearance_methods_against_brute_force():
    rng = np.random.default_rng(5)
    obs = rng.uniform(-2.0, 2.0, (40, 2))
    pts = rng.uniform(-2.5, 2.5, (3, 50, 2))
    want = np.array([[min(nearest(p, obs), 0.6) for p in row] for row in pts])
    for method in ('brute', 'kdtree'):
        got = D.point_clearance(pts, obs, 0.6, method)
        assert got.shape == (3, 50)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12, err_msg=method)
    grid = D.point_clearance(pts, obs, 0.6, 'grid', cell=0.04, exact_below=0.2)
    assert grid.shape == (3, 50) and grid.max() <= 0.6
    # bilinear over a field of cell 0.04 m: within ~1.5 cells, exact below exact_below
    assert np.abs(grid - want).max() < 1.5 * 0.04
    close = want < 0.1
    assert close.any() and grid[close] == pytest.approx(want[close], abs=1e-12)


def test_point_clearance_without_obstacles_in_reach_is_the_cap():
    pts = np.array([[[0.0, 0.0], [1.0, 0.0]]])
    far = np.array([[10.0, 10.0]])
    for method in ('brute', 'kdtree', 'grid'):
        assert D.point_clearance(pts, np.zeros((0, 2)), 0.7, method).tolist() == [[0.7, 0.7]]
        assert D.point_clearance(pts, far, 0.7, method).tolist() == [[0.7, 0.7]]
        assert D.point_clearance(np.zeros((0, 2)), far, 0.7, method).shape == (0,)


def test_grid_field_is_the_distance_to_the_nearest_marked_cell():
    pts = np.array([[0.0, 0.0], [0.625, 0.25]])
    upper, cell = 0.5, 0.125                     # box [-0.5, 1.125] x [-0.5, 0.75], exact
    inside = np.array([[0.375, 0.5], [-0.25, -0.125], [1.125, 0.0], [-0.5, 0.75]])
    obs = np.concatenate((inside, [[5.0, 5.0], [1.2, 0.0], [0.0, -0.6]]))
    field, lo, near = D._grid_field(pts, obs, upper, cell)
    assert lo.tolist() == [-0.5, -0.5]
    assert near.tolist() == inside.tolist()      # the edges of the box belong to it
    assert field.shape == (10 + 2, 13 + 2)       # rows = y, cols = x: box / cell + 2
    marked = [(round((ox + 0.5) / cell), round((oy + 0.5) / cell)) for ox, oy in inside]
    for r in range(field.shape[0]):
        for c in range(field.shape[1]):
            want = min(math.hypot(c - mc, r - mr) for mc, mr in marked) * cell
            assert field[r, c] == pytest.approx(want, abs=1e-12)
    assert D._grid_field(pts, obs[4:], upper, cell) is None


# --- heading, trajcost, eqs. 12-15 --------------------------------------------------------

def test_heading_score_end_and_turn_modes():
    rng = np.random.default_rng(7)
    poses = np.column_stack((rng.uniform(-2, 2, (30, 2)), rng.uniform(-7, 7, 30)))
    goal, yaw0 = np.array([0.7, -0.4]), 0.9
    end = D.heading_score(poses, goal)
    turn = D.heading_score(poses.reshape(5, 6, 3), goal, yaw0)
    assert turn.shape == (5, 6)
    for i, (x, y, yaw) in enumerate(poses):
        bearing = math.atan2(goal[1] - y, goal[0] - x)
        assert end[i] == pytest.approx(180.0 - math.degrees(abs(wrap(bearing - yaw))))
        err = min(abs((yaw - yaw0) - wrap(bearing - yaw0)), math.pi)
        assert turn.ravel()[i] == pytest.approx(180.0 - math.degrees(err))


def _trajcost_reference(heading, clear, cap, units, reachable, included):
    hs, cs = (1 / 180, 1 / cap) if units == 'unit' else (1.0, 1.0)
    out = []
    for h_row, c_row, r_row, i_row in zip(heading, clear, reachable, included):
        total = sum(h * hs + min(max(c, 0.0), cap) * cs
                    for h, c, r, i in zip(h_row, c_row, r_row, i_row) if r and i)
        out.append(total / max(sum(i_row), 1))
    return out


@pytest.mark.parametrize('units', ['unit', 'paper'])
def test_trajcost_per_point_sum_over_the_included_points(units):
    rng = np.random.default_rng(11)
    heading = rng.uniform(0, 180, (6, 5))
    clear = rng.uniform(-0.3, 0.9, (6, 5))
    reachable = rng.random((6, 5)) > 0.3
    included = np.arange(5)[None, :] <= np.array([4, 3, 0, 2, 1, 0])[:, None]
    got = D.trajcost(heading, clear, 0.5, units, reachable, included)
    want = _trajcost_reference(heading, clear, 0.5, units, reachable, included)
    np.testing.assert_allclose(got, want, rtol=1e-12)
    every = np.ones((6, 5), bool)
    np.testing.assert_allclose(D.trajcost(heading, clear, 0.5, units),
                               _trajcost_reference(heading, clear, 0.5, units, every, every),
                               rtol=1e-12)
    # nothing included: 0, not a division by zero
    none = np.zeros((6, 5), bool)
    assert D.trajcost(heading, clear, 0.5, units, None, none).tolist() == [0.0] * 6


def test_normalise_and_evaluate_eqs12_15():
    valid = np.array([True, False, True, True])
    t = np.array([1.0, 50.0, 3.0, 0.0])
    assert D.normalise(t, valid).tolist() == [0.25, 0.0, 0.75, 0.0]
    assert D.normalise(t, np.zeros(4, bool)).tolist() == [0.0] * 4
    cfg = DWAConfig(alpha=1.0, beta=10.0, gamma=100.0, theta=1000.0)
    h, d, v, c = (np.array([x]) for x in (0.1, 0.2, 0.3, 0.4))
    assert D.evaluate(cfg, h, d, v, c) == pytest.approx([0.1 + 2 + 30 + 400])


def _gauss_reference(g, sigma, truncate):
    """scipy's gaussian_filter written out: separable, radius int(truncate*sigma + 0.5),
    edges repeated ('nearest')."""
    radius = int(truncate * sigma + 0.5)
    x = np.arange(-radius, radius + 1)
    k = np.exp(-0.5 * (x / sigma) ** 2)
    k /= k.sum()
    out = np.array(g, float)
    for axis in (0, 1):
        src = out.copy()
        n = src.shape[axis]
        for i in range(n):
            acc = 0.0
            for j, kj in zip(x, k):
                idx = min(max(i + j, 0), n - 1)
                acc = acc + kj * np.take(src, idx, axis=axis)
            if axis == 0:
                out[i, :] = acc
            else:
                out[:, i] = acc
    return out


@pytest.mark.parametrize('sigma', [1.0, 1.6])
def test_smooth_is_a_gaussian_over_the_sample_grid(sigma):
    rng = np.random.default_rng(2)
    shape = (4, 7)
    scores = rng.uniform(0, 1, shape[0] * shape[1])
    valid = rng.random(scores.size) > 0.25
    got = D.smooth(scores, valid, shape, sigma)
    want = _gauss_reference(np.where(valid, scores, 0.0).reshape(shape), sigma, 2.0).ravel()
    assert np.isneginf(got[~valid]).all()
    np.testing.assert_allclose(got[valid], want[valid], rtol=1e-12)


# --- the planner's parts ----------------------------------------------------------------

def test_as_points():
    assert D._as_points(None).shape == (0, 2) and D._as_points([]).shape == (0, 2)
    pts = D._as_points([[1, 2], [np.inf, 0], [3, np.nan], [4, 5]])
    assert pts.tolist() == [[1.0, 2.0], [4.0, 5.0]] and pts.dtype == np.float64
    assert pts.flags.c_contiguous
    assert D._as_points([[1, 2], [3, 4]]).dtype == np.float64          # ints become floats
    assert D._as_points(np.zeros((0, 3))).shape == (0, 2)
    for bad in ([1.0, 2.0], [[1, 2, 3]], np.zeros((2, 2, 2))):
        with pytest.raises(ConfigError, match='shape'):
            D._as_points(bad)


def test_planner_construction():
    with pytest.raises(ConfigError, match='^robot must be a RobotConfig, got str$'):
        DWAPlanner('paper')
    with pytest.raises(ConfigError, match='^cfg must be a DWAConfig, got dict$'):
        DWAPlanner(EXACT, {'alpha': 1.0})
    p = DWAPlanner(EXACT)
    assert p.cfg == DWAConfig() and p.dt == 0.25 and p.steps == 8
    assert p.r_sum == pytest.approx(0.25 + 0.05) and p.v_floor == pytest.approx(0.3)
    # beyond: max(dist_cap, v_max^2 / 2a_v = 1, w_max^2 / 2a_w = 1)
    assert p.upper == pytest.approx(0.3 + 1.0 + 1e-6, abs=1e-12)
    p = DWAPlanner(EXACT, DWAConfig(sim_dt=0.1, predict_time=0.94, v_floor=2.0, dist_cap=3.0))
    assert p.dt == 0.1 and p.steps == 9 and p.v_floor == 1.0
    assert p.upper == pytest.approx(0.3 + 3.0 + 1e-6, abs=1e-12)
    assert DWAPlanner(EXACT, DWAConfig(predict_time=0.01)).steps == 1
    # the braking distances: v_max^2 / (2 a_v) = 2.5 m, w_max^2 / (2 a_w) = 3 (rad^2/s^2 / rad/s^2)
    fast = RobotConfig(v_max=2.0, acc_v_max=0.8, v_resolution=0.1)
    assert DWAPlanner(fast).upper == pytest.approx(0.3 + 2.5 + 1e-6, abs=1e-12)
    fast_turn = RobotConfig(w_max=3.0, acc_w_max=1.5, w_resolution=0.25)
    assert DWAPlanner(fast_turn).upper == pytest.approx(0.3 + 3.0 + 1e-6, abs=1e-12)


def test_trajcost_points_cover_the_slowest_arcs_length():
    p = DWAPlanner(EXACT, DWAConfig(v_floor=0.25))          # 8 steps of 0.25 s
    v = np.array([0.5, 1.0, -0.5, 0.0, 0.2, 0.375])
    # length max(v_lo, v_floor) * 2 s; points of arc v: floor(length / (|v| dt)), at most 8
    assert p._trajcost_points(v, 0.125).tolist() == [4, 2, 4, 8, 8, 5]
    assert p._trajcost_points(v, 0.5).tolist() == [8, 4, 8, 8, 8, 8]
    # v_floor = 0 from rest: the window's length is 0, moving arcs count only their start
    # and arcs standing still (|v| <= 1e-9) their whole rollout
    rest = DWAPlanner(EXACT, DWAConfig(v_floor=0.0))
    assert rest._trajcost_points(np.array([0.0, 1e-9, 0.0625, -0.0625]), 0.0).tolist() == \
        [8, 8, 0, 0]
    full = DWAPlanner(EXACT, DWAConfig(trajcost_length='full'))
    assert full._trajcost_points(v, 0.125).tolist() == [8] * 6


# --- nothing admissible: the safe turn ----------------------------------------------------

def _turn(pose, goal, w0, robot=EXACT, gain=2.0):
    """The documented rule at rest: gain * (bearing of the goal - yaw), wrapped, inside
    [w0 - a_w dt, w0 + a_w dt] & [-w_max, w_max]; 0 when that is empty."""
    err = wrap(math.atan2(goal[1] - pose[1], goal[0] - pose[0]) - pose[2])
    lo = max(-robot.w_max, w0 - robot.acc_w_max * robot.dt)
    hi = min(robot.w_max, w0 + robot.acc_w_max * robot.dt)
    return min(max(gain * err, lo), hi) if lo <= hi else 0.0


def test_safe_turn_while_rolling_keeps_the_curvature():
    p = DWAPlanner(EXACT)                    # brakes 0.125 m/s per step
    for v0, w0 in ((0.5, 1.0), (-0.5, 1.0), (0.25, -0.4)):
        want = w0 * (abs(v0) - 0.125) / abs(v0)      # same w / v after one step of braking
        assert p._safe_turn(np.zeros(3), np.array([v0, w0]), np.array([0.0, 5.0]),
                            1.0) == pytest.approx(want)


@pytest.mark.parametrize('pose, goal', [
    ((1.0, 2.0, 0.3), (1.5, 2.6)), ((-0.5, 0.7, -2.9), (-1.0, 0.2)),
    ((2.0, -1.0, 3.0), (1.0, -1.15)), ((0.3, 0.4, 1.2), (0.0, 1.5))])   # |err| < 0.8 rad
def test_safe_turn_at_rest_turns_toward_the_goal(pose, goal):
    p = DWAPlanner(EXACT)
    pose, goal = np.array(pose), np.array(goal)
    err = wrap(math.atan2(goal[1] - pose[1], goal[0] - pose[0]) - pose[2])
    w0 = float(np.clip(2.0 * err, -1.6, 1.6))     # the window w0 +/- 0.5 holds 2 * err
    for v0 in (0.0, 0.1, 0.125):                   # 0.125 = a_v dt: stops within the step
        got = p._safe_turn(pose, np.array([v0, w0]), goal, 0.5)
        assert got == pytest.approx(_turn(pose, goal, w0))
    assert abs(2.0 * err - w0) < 0.5 and got == pytest.approx(2.0 * err)
    # from rest the turn is limited by the acceleration (0.5 rad/s per step) and w_max
    for w0 in (0.0, -1.75, 1.75, 2.25, -2.25, 2.5, -2.5, 3.0):
        got = p._safe_turn(pose, np.array([0.0, w0]), goal, 0.5)
        assert got == pytest.approx(_turn(pose, goal, w0)), w0
    assert p._safe_turn(pose, np.array([0.0, 2.5]), goal, 0.5) == 2.0     # lo = hi = w_max
    assert p._safe_turn(pose, np.array([0.0, 3.0]), goal, 0.5) == 0.0     # window empty


def test_safe_turn_limits_and_gain():
    p = DWAPlanner(EXACT, DWAConfig(turn_gain=0.5))
    pose = np.zeros(3)
    left, right = np.array([0.0, 1.0]), np.array([0.0, -1.0])      # err = +-pi/2
    assert p._safe_turn(pose, np.array([0.0, 0.0]), left, 0.5) == pytest.approx(0.5)
    assert p._safe_turn(pose, np.array([0.0, 0.0]), right, 0.5) == pytest.approx(-0.5)
    assert p._safe_turn(pose, np.array([0.0, 0.6]), left, 0.5) == pytest.approx(0.25 * math.pi)
    assert p._safe_turn(pose, np.array([0.0, -0.6]), right, 0.5) == pytest.approx(-0.25 * math.pi)
    ahead = np.array([1.0, 0.1])                                    # err = atan(0.1)
    assert p._safe_turn(pose, np.array([0.0, 0.0]), ahead, 0.5) == pytest.approx(
        0.5 * math.atan(0.1))


def test_safe_turn_in_contact_does_not_turn():
    p = DWAPlanner(EXACT)                    # obstacle_radius 0.05: the disc touches at -0.05
    goal, vel = np.array([0.0, 1.0]), np.array([0.0, 0.0])
    assert p._safe_turn(np.zeros(3), vel, goal, -0.2) == 0.0
    assert p._safe_turn(np.zeros(3), vel, goal, -0.05) == 0.0
    assert p._safe_turn(np.zeros(3), vel, goal, -0.04) == pytest.approx(0.5)


# --- one control step ---------------------------------------------------------------------

def _eq6(pose, samples, dt, steps):
    out = np.empty((len(samples), steps + 1, 3))
    for s, (v, w) in enumerate(samples):
        x, y, yaw = pose
        for k in range(steps + 1):
            out[s, k] = x, y, yaw
            x, y, yaw = x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw), yaw + w * dt
    return out


@pytest.mark.parametrize('cap', [None, math.inf, -math.inf, math.nan])
def test_a_speed_cap_that_is_not_finite_leaves_the_window(cap):
    r = DWAPlanner(PAPER, PAPER_DWA).compute([0, 0, 0], [0.5, 0.0], [5, 0], None, max_speed=cap)
    assert np.unique(r.samples[:, 0]) == pytest.approx(np.linspace(0.46, 0.54, 4))


def test_trajectories_and_first_contact():
    obs = np.column_stack((np.full(41, 1.3), np.linspace(-1.0, 1.0, 41)))
    planner = DWAPlanner(PAPER, DWAConfig(clearance_method='kdtree'))
    pose = np.array([0.2, -0.1, 0.15])
    r = planner.compute(pose, [0.5, 0.3], [5, 0], obs, keep_trajectories=True)
    assert planner.compute(pose, [0.5, 0.3], [5, 0], obs).trajectories is None
    ref = _eq6(pose, r.samples, 0.1, 30)
    np.testing.assert_allclose(r.trajectories, ref, atol=1e-9)
    np.testing.assert_allclose(r.trajectory, ref[r.best], atol=1e-9)
    want = []
    for arc in ref:
        hit = [k for k in range(1, 31) if nearest(arc[k], obs) <= 0.3]
        want.append(hit[0] * 0.1 if hit else math.inf)
    assert np.isfinite(want).any() and np.isinf(want).any()
    np.testing.assert_allclose(r.first_contact, want, rtol=1e-12)


def test_with_nothing_admissible_the_trajectory_is_the_turn_in_place():
    slow = DWAPlanner(RobotConfig(v_min=0.02), PAPER_DWA)
    wall = np.column_stack((np.full(401, 1.32), np.linspace(-3, 7, 401)))
    r = slow.compute([1.0, 2.0, 0.0], [0.03, 0.0], [1, 7], wall)
    assert not r.admissible and r.v == 0.0 and r.w > 0.0
    k = np.arange(31)
    np.testing.assert_allclose(r.trajectory, np.column_stack(
        (np.full(31, 1.0), np.full(31, 2.0), r.w * 0.1 * k)), atol=1e-12)


def test_fox_smoothing_of_the_reference_scores():
    """sigma of eq. 15 after Fox et al.: the reference DWA's weighted sums (test_oracles_dwa),
    0 where excluded, smoothed over the (v, w) grid by the Gaussian written out above."""
    robot, cfg = load_preset('paper')
    cfg = DWAConfig(**{**cfg.__dict__, 'exact_margin': 5.0})
    fox = DWAConfig(**{**cfg.__dict__, 'smoothing': 'fox', 'smoothing_sigma': 1.3})
    obs = np.column_stack((np.full(31, 1.2), np.linspace(-0.2, 0.6, 31)))
    pose, vel, goal = np.array([0.0, 0.0, 0.1]), np.array([0.5, 0.2]), np.array([4.0, 0.5])
    r = DWAPlanner(robot, fox).compute(pose, vel, goal, obs)
    samples, valid, _, terms = reference_dwa(robot, cfg, pose, vel, goal, obs)
    assert (~valid).any() and valid.any()
    g = (cfg.alpha * terms['heading'] + cfg.beta * terms['dist']
         + cfg.gamma * terms['velocity'] + cfg.theta * terms['trajcost'])
    shape = (len(np.unique(samples[:, 0])), len(np.unique(samples[:, 1])))
    assert shape[0] != shape[1]
    want = _gauss_reference(np.where(valid, g, 0.0).reshape(shape), 1.3, 2.0).ravel()
    assert r.valid.tolist() == valid.tolist() and np.isneginf(r.scores[~valid]).all()
    np.testing.assert_allclose(r.scores[valid], want[valid], rtol=0, atol=1e-6)
    assert r.best == int(np.argmax(np.where(valid, want, -np.inf)))


@pytest.mark.parametrize('method', ['grid', 'kdtree'])
@pytest.mark.parametrize('v0, v', [(-0.5, 0.0), (1.5, 1.0)])
def test_a_window_of_one_sample_is_evaluated(method, v0, v):
    # outside V_s (v clamped to its edge: 0 below, v_max above) and turning at 3 rad/s,
    # faster than max_turn allows (pi / 3 s): the window is the single sample (v, 3 - a_w dt)
    planner = DWAPlanner(PAPER, DWAConfig(clearance_method=method))
    r = planner.compute([0, 0, 0], [v0, 3.0], [5, 0], [[-3.0, 0.0]])
    assert r.samples.shape == (1, 2)
    assert r.samples[0] == pytest.approx([v, 3.0 - 0.5 * math.pi])
    assert r.admissible and r.best == 0
    assert (r.v, r.w) == pytest.approx((v, 3.0 - 0.5 * math.pi))


@pytest.mark.parametrize('method', ['grid', 'kdtree'])
@pytest.mark.parametrize('mode', ['turn', 'end', 'mean'])
def test_starting_on_the_goal_circle_every_arc_scores_full_heading(method, mode):
    """A point within goal_radius (<=, the start pose included) of the local goal and every
    later point score heading 180: from exactly goal_radius away all arcs tie on heading,
    even those that leave the circle at once."""
    cfg = DWAConfig(clearance_method=method, heading_mode=mode, goal_radius=0.2)
    r = DWAPlanner(PAPER, cfg).compute([0, 0, math.pi], [0.5, 0.0], [0.2, 0.0], None)  # away
    assert r.valid.all()
    assert r.terms['heading'] == pytest.approx(np.full(len(r.samples), 1 / len(r.samples)))


def test_long_horizons_coarsen_the_field_to_its_cell_cap(monkeypatch):
    """60 s arcs: the field over their box grown by ``upper`` would need far more than
    MAX_FIELD_CELLS cells of 0.05 m, so the cell grows until the box holds that many (the
    2-cell border aside); collision tests stay those of the exact method."""
    seen = []
    real = D._grid_field

    def spy(pts, obs, upper, cell):
        out = real(pts, obs, upper, cell)
        seen.append((np.array(pts), upper, cell, out[0].shape))
        return out

    monkeypatch.setattr(D, '_grid_field', spy)
    rng = np.random.default_rng(4)
    obs = np.concatenate((np.column_stack((np.full(91, 9.0), np.linspace(-3, 1.5, 91))),
                          rng.uniform([15.0, -15.0], [40.0, 15.0], (20, 2))))
    cfg = DWAConfig(predict_time=60.0)
    args = ([0.0, 0.0, 0.05], [0.9, 0.0], [30.0, 2.0], obs)
    r = DWAPlanner(PAPER, cfg).compute(*args)
    (lo, hi), upper, cell, shape = seen[-1]
    w, h = hi - lo + 2.0 * upper
    assert w * h / 0.05 ** 2 > 2 * D.MAX_FIELD_CELLS and cell > 0.05
    assert D.MAX_FIELD_CELLS <= (shape[0] - 2) * (shape[1] - 2) <= 1.02 * D.MAX_FIELD_CELLS
    exact = DWAPlanner(PAPER, DWAConfig(predict_time=60.0, clearance_method='kdtree'))
    ref = exact.compute(*args)
    assert r.colliding.any() and (~r.colliding).any()
    assert r.colliding.tolist() == ref.colliding.tolist()


# Binary-exact geometry: 0.125 s steps at 0.5 m/s are 1/16 m, w samples 1/8 rad/s apart from
# -0.5 to 0.5 (0 among them), r_sum = 0.25 + 0.0625 m.
TOUCH = RobotConfig(v_max=1.0, dt=0.125, predict_time=1.0, acc_v_max=0.5, v_resolution=0.0625,
                    acc_w_max=4.0, w_resolution=0.125, radius=0.25)


@pytest.mark.parametrize('method', ['grid', 'kdtree'])
def test_an_arc_that_touches_a_disc_collides(method):
    """The straight arc at 0.5 m/s ends at (0.5, 0); an obstacle at (0.5, 0.3125) is exactly
    r_sum from that point: clearance 0, which counts as contact."""
    planner = DWAPlanner(TOUCH, DWAConfig(obstacle_radius=0.0625, clearance_method=method))
    r = planner.compute([0, 0, 0], [0.5, 0.0], [5, 0], [[0.5, 0.3125]])
    i = np.flatnonzero((r.samples[:, 0] == 0.5) & (r.samples[:, 1] == 0.0))
    assert len(i) == 1
    assert r.clearance[i[0]] == 0.0 and r.colliding[i[0]] and not r.valid[i[0]]
    assert r.first_contact[i[0]] == 1.0
    assert not r.colliding[r.clearance > 0.0].any()


@pytest.mark.parametrize('method', ['grid', 'kdtree'])
def test_touching_at_the_start_is_contact(method):
    """An obstacle exactly r_sum ahead (start clearance 0): in contact, eq. 9 gives way to
    escaping and only going deeper collides, so standing still and turning in place (no
    closer) are valid at every sampled turn rate."""
    planner = DWAPlanner(PAPER, DWAConfig(clearance_method=method))
    r = planner.compute([0, 0, 0], [0.0, 0.0], [0, 5], [[0.3, 0.0]])
    still = r.samples[:, 0] == 0.0
    assert still.sum() >= 9 and np.abs(r.samples[still, 1]).max() > 1.0
    assert r.valid[still].all() and not r.colliding[still].any()
    assert r.admissible and r.v == 0.0


def test_the_decision_does_not_depend_on_where_the_frame_is():
    """Shifting pose, goal and obstacles by the same offset (far from the origin) changes
    nothing: the obstacles are cropped around the robot, not around the origin."""
    rng = np.random.default_rng(9)
    obs = np.concatenate((np.column_stack((np.full(41, 1.4), np.linspace(-1, 1, 41))),
                          rng.uniform(-3.0, 3.0, (40, 2))))
    obs = obs[np.hypot(obs[:, 0], obs[:, 1]) > 1.2]
    planner = DWAPlanner(PAPER, DWAConfig(clearance_method='kdtree'))
    a = planner.compute([0, 0, 0.2], [0.5, 0.1], [4, 1], obs)
    off = np.array([25.0, -40.0])
    b = planner.compute([25.0, -40.0, 0.2], [0.5, 0.1], off + [4, 1], obs + off)
    assert (~a.valid).any() and a.valid.any()
    assert a.valid.tolist() == b.valid.tolist()
    np.testing.assert_allclose(b.clearance, a.clearance, atol=1e-9)
    np.testing.assert_allclose(b.scores[b.valid], a.scores[a.valid], atol=1e-9)


@pytest.mark.parametrize('args, message', [
    (([0, 0, 0, 0], [0, 0], [1, 1]), 'pose'),
    (([0, 0, 0], [0, 0, 0], [1, 1]), 'pose'),
    (([0, 0, 0], [0, 0], [1, 1, 1]), 'pose'),
])
def test_each_input_shape_is_checked(args, message):
    with pytest.raises(ConfigError, match=r'^pose \(3,\), velocity \(2,\), local_goal \(2,\) '
                                          r'expected, got '):
        DWAPlanner(PAPER, PAPER_DWA).compute(*args, None)


@pytest.mark.parametrize('args', [
    ([0, 0, np.inf], [0, 0], [1, 1]), ([0, 0, 0], [np.nan, 0], [1, 1]),
    ([0, 0, 0], [0, 0], [1, -np.inf])])
def test_each_input_must_be_finite(args):
    with pytest.raises(ConfigError, match=r'^pose, velocity and local_goal must be finite$'):
        DWAPlanner(PAPER, PAPER_DWA).compute(*args, None)


def test_inputs_are_flattened_and_converted_to_float():
    from fractions import Fraction
    planner = DWAPlanner(PAPER, PAPER_DWA)
    wall = np.column_stack((np.full(21, 1.5), np.linspace(-1, 1, 21)))
    want = planner.compute([0.1, 0.2, 0.3], [0.5, 0.25], [4.0, 1.0], wall)
    shaped = planner.compute(np.array([[0.1, 0.2, 0.3]]), np.array([[0.5], [0.25]]),
                             np.array([[4.0, 1.0]]), wall)
    exact = planner.compute([Fraction(1, 10), Fraction(1, 5), Fraction(3, 10)],
                            [Fraction(1, 2), Fraction(1, 4)], [Fraction(4), Fraction(1)], wall)
    for r in (shaped, exact):
        assert (r.v, r.w, r.best) == (want.v, want.w, want.best)
        np.testing.assert_array_equal(r.scores, want.scores)


def test_moving_set_without_tracks_still_counts_its_points_at_the_start():
    from fusion_nav.core.control.predictive import MovingObstacles
    pts = np.array([[0.6, 0.0], [0.6, 0.1]])
    moving = MovingObstacles(np.zeros((0, 7)), points=pts)
    r = DWAPlanner(PAPER, PAPER_DWA).compute([0, 0, 0], [0.3, 0.0], [4, 0], None, moving=moving)
    assert r.clearance.max() == pytest.approx(0.6 - 0.3)


@pytest.mark.parametrize('robot, vel, obstacle', [
    (PAPER, (0.5, 0.0), (3.0, 0.0)),      # ahead, beyond the slowest arc's reach (2.94 m)
    (PAPER, (0.0, 0.0), (2.2, 0.0)),      # at rest: only the v_floor look-ahead reaches it
    (RobotConfig(v_min=-1.0, v_max=1.0, acc_v_max=0.5, dt=0.25, predict_time=2.0,
                 v_resolution=0.0625, w_max=2.0, acc_w_max=2.0, w_resolution=0.25),
     (-0.9, 0.0), (-3.0, 0.0)),           # backing up: the fastest backward arc reaches it
])
def test_every_obstacle_within_reach_of_an_arc_counts(robot, vel, obstacle):
    """Reported clearance: the least exact distance (capped at ``upper``) minus r_sum over
    the start and the arc's points, and over its (v_floor, w) look-ahead when slower than
    v_floor - brute force over eq. 6 arcs - for an obstacle less than ``upper`` from the
    farthest arc end only."""
    planner = DWAPlanner(robot, DWAConfig(clearance_method='kdtree'))
    obs = np.array([obstacle])
    r = planner.compute([0, 0, 0], vel, [5, 1], obs)
    dt, steps, cap = planner.dt, planner.steps, planner.upper

    def least(arc):
        return min(min(nearest(p, obs), cap) for p in arc[1:]) - planner.r_sum

    c0 = min(nearest((0, 0), obs), cap) - planner.r_sum
    want = []
    for v, w in r.samples:
        c = min(c0, least(_eq6((0, 0, 0), [(v, w)], dt, steps)[0]))
        if v < planner.v_floor:
            c = min(c, least(_eq6((0, 0, 0), [(planner.v_floor, w)], dt, steps)[0]))
        want.append(c)
    want = np.array(want)
    assert want.min() < cap - planner.r_sum - 0.1           # the obstacle matters to some arc
    np.testing.assert_allclose(r.clearance, want, atol=1e-9)


# a disc passing 1.2 m ahead of a robot at rest (x = 1.2, y from -1 at 0.6 m/s: at 4 s it is
# at y = 1.4, never nearer than 1.2 m to the robot, more than its reach of at most 0.3 + r_sum
# + 0.4 m), and one coming straight at it (from 2.4 m at 0.6 m/s: there within 4 s)
CROSSING = (1.2, -1.0, 0.0, 0.6, 0.3, 0.02, 0.05)
ONCOMING = (2.4, 0.0, -0.6, 0.0, 0.3, 0.02, 0.05)


@pytest.mark.parametrize('method', ['kdtree', 'grid'])
@pytest.mark.parametrize('disc_row, on_look_ahead', [(CROSSING, False), (ONCOMING, True)],
                         ids=['crossing', 'oncoming'])
def test_a_moving_disc_counts_on_the_v_floor_look_ahead_only_when_it_comes_at_the_robot(
        method, disc_row, on_look_ahead):
    """At rest, every sample is slower than v_floor. Reported clearance, brute force: start,
    the real arc's points against the wall and against the disc at each point's time (radius
    + r_sum + margin), the (v_floor, w) look-ahead's points against the wall - and against
    the disc in time only when it would reach the robot standing where it is (the oncoming
    disc; the crossing one passes ahead, and waiting for it is safe)."""
    robot, cfg = load_preset('xq5')
    planner = DWAPlanner(robot, replace(cfg, clearance_method=method))
    wall = np.array([[-1.0, y] for y in np.linspace(-1.0, 1.0, 21)])     # behind the robot
    x, y, vx, vy, rad, sp, sv = disc_row
    moving = MovingObstacles(np.array([disc_row]))
    r = planner.compute([0, 0, 0], [0.0, 0.0], [4.0, 0.0], wall, moving=moving)
    dt, steps, cap = planner.dt, planner.steps, planner.upper

    def static(arc):
        return min(min(nearest(p, wall), cap) for p in arc[1:]) - planner.r_sum

    def disc(arc):
        out = math.inf
        for k, (px, py, _) in enumerate(arc):
            tau = k * dt
            if k == 0 or tau > moving.horizon + 1e-9:
                continue
            margin = min(moving.margin_sigmas * math.hypot(sp, tau * sv), moving.max_margin)
            out = min(out, math.hypot(px - x - vx * tau, py - y - vy * tau)
                      - (rad + planner.r_sum + margin))
        return out

    c0 = min(nearest((0, 0), wall), cap) - planner.r_sum
    want, other = [], []
    for v, w in r.samples:
        real = _eq6((0, 0, 0), [(v, w)], dt, steps)[0]
        look = _eq6((0, 0, 0), [(planner.v_floor, w)], dt, steps)[0]
        assert v < planner.v_floor
        without = min(c0, static(real), disc(real), static(look))
        with_disc = min(without, disc(look))
        want.append(with_disc if on_look_ahead else without)
        other.append(without if on_look_ahead else with_disc)
    assert not np.allclose(want, other, atol=0.05)     # the look-ahead rule decides the scene
    np.testing.assert_allclose(r.clearance, want, atol=1e-9 if method == 'kdtree' else 0.02)


def test_reach_standing_against_the_closest_approach_of_a_straight_line():
    """Closed form: a disc moving straight at constant velocity comes nearest to a point at
    tau* = clamp(-(p0 . v) / |v|^2, 0, T); it reaches a robot standing there when that
    distance is at most its radius + r_sum + margin (here without sigmas: margin 0)."""
    rng = np.random.default_rng(5)
    n = 400
    rows = np.column_stack((rng.uniform(-3, 3, (n, 2)), rng.uniform(-0.8, 0.8, (n, 2)),
                            np.full(n, 0.3), np.zeros(n), np.zeros(n)))
    moving = MovingObstacles(rows, guard_horizon=4.0)
    got = P.reach_standing(moving, np.array([0.0, 0.0]), 0.3, 0.01)
    want = []
    for x, y, vx, vy, rad, _, _ in rows:
        tau = min(max(-(x * vx + y * vy) / (vx * vx + vy * vy), 0.0), 4.0)
        want.append(math.hypot(x + vx * tau, y + vy * tau) <= rad + 0.3)
    assert 20 < sum(want) < 380
    # sampled every 0.01 s: a closest approach within 1 cm of the reach may round either way
    close = [abs(math.hypot(x + vx * t, y + vy * t) - 0.6) < 0.01 for x, y, vx, vy, *_ in rows
             for t in [min(max(-(x * vx + y * vy) / (vx * vx + vy * vy), 0.0), 4.0)]]
    assert [g for g, c in zip(got, close) if not c] == [w for w, c in zip(want, close) if not c]


def test_grid_clearance_is_the_bilinear_lookup_of_the_distance_field():
    """point_clearance('grid') with its defaults (cell 0.05 m, no exact band): the distance
    to the nearest marked cell, computed here by brute force, interpolated bilinearly."""
    rng = np.random.default_rng(12)
    pts = rng.uniform(0.0, 0.5, (40, 2))
    obs = rng.uniform(-0.3, 0.8, (6, 2))
    upper, cell = 0.3, 0.05
    got = D.point_clearance(pts, obs, upper, 'grid')
    lo = pts.min(axis=0) - upper
    hi = pts.max(axis=0) + upper
    inside = obs[((obs >= lo) & (obs <= hi)).all(axis=1)]
    marked = np.rint((inside - lo) / cell)
    cols, rows = (np.ceil((hi - lo) / cell) + 2).astype(int)

    def field(r, c):
        return np.hypot(marked[:, 0] - c, marked[:, 1] - r).min() * cell

    for (x, y), g in zip(pts, got):
        fx, fy = (x - lo[0]) / cell, (y - lo[1]) / cell
        ix, iy = min(max(math.floor(fx), 0), cols - 2), min(max(math.floor(fy), 0), rows - 2)
        tx, ty = min(max(fx - ix, 0.0), 1.0), min(max(fy - iy, 0.0), 1.0)
        d = (field(iy, ix) * (1 - tx) * (1 - ty) + field(iy, ix + 1) * tx * (1 - ty)
             + field(iy + 1, ix) * (1 - tx) * ty + field(iy + 1, ix + 1) * tx * ty)
        assert g == pytest.approx(min(d, upper), abs=1e-12)
    exact = D.point_clearance(pts, obs, upper, 'brute')
    assert np.abs(got - exact).max() > 1e-4          # the field is not the exact distance
