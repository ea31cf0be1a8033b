"""Improved DWA: each equation's unit and the planner's behaviour."""
from dataclasses import replace
import json
import math
from pathlib import Path

import numpy as np
import pytest

from fusion_nav.core.control import dwa as D
from fusion_nav.core.control.dwa import DWAConfig, DWAPlanner
from fusion_nav.core.control.predictive import MovingObstacles
from fusion_nav.core.control.presets import load_preset
from fusion_nav.core.control.robot import RobotConfig, step
from fusion_nav.core.errors import ConfigError

PAPER, PAPER_DWA = load_preset('paper')


def wall(x, y0=-3.0, y1=3.0, n=121):
    return np.c_[np.full(n, x), np.linspace(y0, y1, n)]


# --- eqs. 7-10 ---------------------------------------------------------------------------

def test_velocity_space_eq7():
    r = RobotConfig(v_min=-0.2, v_max=0.8, w_max=1.5)
    assert D.velocity_space(r) == (-0.2, 0.8, -1.5, 1.5)


def test_dynamic_window_eq8():
    lo_v, hi_v, lo_w, hi_w = D.dynamic_window(PAPER, 0.5, 0.2)
    assert (lo_v, hi_v) == pytest.approx((0.46, 0.54))
    assert (lo_w, hi_w) == pytest.approx((0.2 - math.pi / 2, 0.2 + math.pi / 2))


@pytest.mark.parametrize('v, w, expect', [
    (0.0, 0.0, (0.0, 0.04, -math.pi / 2, math.pi / 2)),          # clipped at v_min
    (1.0, 6.0, (0.96, 1.0, 6.0 - math.pi / 2, 2 * math.pi)),       # clipped at v_max, w_max
    (-0.5, 0.0, (0.0, 0.0, -math.pi / 2, math.pi / 2)),           # outside V_s: clamped in
])
def test_window_is_clipped_to_the_velocity_space(v, w, expect):
    assert D.window_bounds(PAPER, v, w) == pytest.approx(expect)


def test_samples_cover_the_window_at_the_resolution():
    planner = DWAPlanner(PAPER, DWAConfig(max_turn=None))
    r = planner.compute([0, 0, 0], [0.5, 0.0], [5, 0], None)
    vs, ws = np.unique(r.samples[:, 0]), np.unique(r.samples[:, 1])
    assert vs.min() == pytest.approx(0.46) and vs.max() == pytest.approx(0.54)
    assert ws.min() == pytest.approx(-math.pi / 2) and ws.max() == pytest.approx(math.pi / 2)
    assert np.diff(vs).max() <= PAPER.v_resolution + 1e-12
    assert np.diff(ws).max() <= PAPER.w_resolution + 1e-12
    assert len(r.samples) == len(vs) * len(ws)


def test_max_turn_limits_the_sampled_turn_rate():
    r = DWAPlanner(PAPER, DWAConfig(max_turn=math.pi)).compute([0, 0, 0], [0.5, 0.0], [5, 0], None)
    assert np.abs(r.samples[:, 1]).max() <= math.pi / 3.0 + 1e-12
    assert D.limit_turn(1.2, 2.0, 1.0) == (1.2, 1.2)          # robot turning faster already


def test_admissibility_eq9():
    v = np.array([0.6, 0.65, 0.1, 0.1])
    w = np.array([0.0, 0.0, 3.9, 4.0])
    dist = np.full(4, 0.5)            # sqrt(2*0.5*0.4) = 0.632 m/s, sqrt(2*0.5*5pi) = 3.96 rad/s
    assert D.admissible_velocities(v, w, dist, PAPER).tolist() == [True, False, True, False]
    assert D.admissible_velocities(v, w, np.full(4, np.inf), PAPER).all()
    assert not D.admissible_velocities(np.array([0.01]), np.array([0.0]), np.array([0.0]),
                                       PAPER)[0]


def test_stopping_distance_limits_speed_toward_a_wall():
    # At 0.6 m/s straight at a wall 1.0 m ahead (0.3 m of radii): the stopping distance
    # 0.6^2 / 0.8 = 0.45 m fits, but the arcs that reach the wall are excluded or inadmissible.
    r = DWAPlanner(PAPER, DWAConfig(max_turn=None)).compute([0, 0, 0], [0.6, 0.0], [5, 0],
                                                            wall(1.3))
    straight = np.abs(r.samples[:, 1]) < 1e-9
    assert (r.colliding[straight]).all() and not r.valid[straight].any()


# --- scoring ------------------------------------------------------------------------------

def test_normalisation_eqs12_14_sums_to_one_over_valid():
    term = np.array([2.0, 3.0, 5.0, 100.0])
    valid = np.array([True, True, True, False])
    out = D.normalise(term, valid)
    assert out.sum() == pytest.approx(1.0) and out[3] == 0.0
    assert out[:3] == pytest.approx([0.2, 0.3, 0.5])
    assert D.normalise(np.zeros(3), np.ones(3, bool)).tolist() == [0.0, 0.0, 0.0]


def test_planner_terms_are_normalised():
    r = DWAPlanner(PAPER, PAPER_DWA).compute([0, 0, 0], [0.3, 0.0], [4, 2], wall(3.0))
    for name, t in r.terms.items():
        assert t.sum() == pytest.approx(1.0), name
        assert (t[~r.valid] == 0).all()


def test_heading_score():
    goal = np.array([1.0, 0.0])
    poses = np.array([[0, 0, 0], [0, 0, math.pi / 2], [0, 0, math.pi], [2, 0, 0]], float)
    assert D.heading_score(poses, goal) == pytest.approx([180, 90, 0, 0])
    # 'turn' mode: an arc that turned a full circle does not count as facing the goal
    assert D.heading_score(np.array([[0, 0, 2 * math.pi]]), goal,
                           yaw0=0.0)[0] == pytest.approx(0.0)
    assert D.heading_score(np.array([[0, 0, 2 * math.pi]]), goal)[0] == pytest.approx(180.0)


def test_trajcost_prefers_clear_arcs_that_face_the_goal():
    heading = np.array([[180.0, 175, 170], [180.0, 120, 60]])
    clear = np.array([[0.5, 0.5, 0.5], [0.5, 0.1, 0.0]])
    tc = D.trajcost(heading, clear, 0.5)
    assert tc[0] > tc[1]
    assert tc[0] == pytest.approx(np.mean([180, 175, 170]) / 180 + 1.0)
    # unreachable points (after a collision) add nothing
    assert D.trajcost(heading, clear, 0.5, reachable=np.zeros((2, 3), bool)).tolist() == [0.0, 0.0]


def test_trajcost_term_in_the_planner_favours_the_side_away_from_obstacles():
    obs = np.c_[np.linspace(0, 3, 61), np.full(61, 0.9)]          # a wall 0.9 m to the left
    r = DWAPlanner(PAPER, PAPER_DWA).compute([0, 0, 0], [0.5, 0.0], [4, 0], obs)
    tc, s = r.terms['trajcost'], r.samples
    compared = 0
    for v, w in [(v, w) for v in np.unique(s[:, 0]) for w in (0.26, 0.39, 0.52)]:
        at_v = r.valid & np.isclose(s[:, 0], v)
        left = np.flatnonzero(at_v & np.isclose(s[:, 1], w, atol=0.02))
        right = np.flatnonzero(at_v & np.isclose(s[:, 1], -w, atol=0.02))
        if left.size and right.size:
            assert tc[right].max() > tc[left].max()
            compared += 1
    assert compared >= 2


@pytest.mark.parametrize('length', ['window', 'full'])
def test_trajcost_length(length):
    # Straight arcs toward a wall 3.25 m ahead: the fastest gets nearer to it in 3 s.
    cfg = DWAConfig(trajcost_length=length, max_turn=None)
    r = DWAPlanner(PAPER, cfg).compute([0, 0, 0], [0.9, 0.0], [10, 0], wall(3.25))
    straight = np.flatnonzero(np.abs(r.samples[:, 1]) < 1e-9)
    tc = r.terms['trajcost'][straight]
    if length == 'full':
        assert tc[-1] < tc[0] * 0.99                  # the faster arc is marked down
    else:
        assert tc[-1] == pytest.approx(tc[0], rel=0.01)   # judged over the same length


def test_theta_zero_is_the_traditional_evaluation_eq11():
    cfg = DWAConfig(theta=0.0)
    r = DWAPlanner(PAPER, cfg).compute([0, 0, 0], [0.3, 0.0], [4, 2], wall(3.0))
    t = r.terms
    expect = 0.06 * t['heading'] + 0.20 * t['dist'] + 0.25 * t['velocity']
    assert r.scores[r.valid] == pytest.approx(expect[r.valid])
    full = DWAPlanner(PAPER, DWAConfig(theta=2.0)).compute([0, 0, 0], [0.3, 0.0], [4, 2],
                                                           wall(3.0))
    assert full.scores[full.valid] == pytest.approx(
        (expect + 2.0 * full.terms['trajcost'])[full.valid])


# --- planner behaviour ------------------------------------------------------------------

def test_colliding_arcs_are_excluded():
    obs = wall(1.0, -0.5, 0.5, 41)
    r = DWAPlanner(PAPER, PAPER_DWA).compute([0, 0, 0], [0.5, 0.0], [5, 0], obs,
                                              keep_trajectories=True)
    assert r.colliding.any() and not (r.valid & r.colliding).any()
    d = np.sqrt(((r.trajectories[..., None, :2] - obs) ** 2).sum(-1)).min(axis=(1, 2))
    assert (d[r.colliding] <= PAPER.radius + PAPER_DWA.obstacle_radius + 1e-9).all()
    assert (d[r.valid] > PAPER.radius + PAPER_DWA.obstacle_radius).all()
    traj_d = np.sqrt(((r.trajectory[:, None, :2] - obs) ** 2).sum(-1)).min()
    assert traj_d > PAPER.radius + PAPER_DWA.obstacle_radius


def test_no_admissible_velocity_stops_and_turns_toward_the_goal():
    # 1 m/s, a wall 0.55 m ahead: no arc in the window [0.96, 1] m/s avoids it.
    planner = DWAPlanner(PAPER, PAPER_DWA)
    r = planner.compute([0, 0, 0], [1.0, 0.4], [0, 5], wall(0.55, -5, 5, 201))
    assert not r.admissible and r.best == -1 and r.v == 0.0
    assert r.w == pytest.approx(0.4 * 0.96)           # still rolling: brake on the same arc
    assert r.trajectory.shape == (planner.steps + 1, 3)
    assert np.all(np.isneginf(r.scores))
    # nearly at rest (a base that cannot sample v = 0): turn in place toward the goal
    slow = DWAPlanner(RobotConfig(v_min=0.02), PAPER_DWA)
    r = slow.compute([0, 0, 0], [0.03, 0.0], [0, 5], wall(0.32, -5, 5, 401))
    assert not r.admissible and r.v == 0.0 and r.w > 0.0   # goal to the left
    r = slow.compute([0, 0, 0], [0.03, 0.0], [0, -5], wall(0.32, -5, 5, 401))
    assert not r.admissible and r.w < 0.0


def test_no_admissible_velocity_in_contact_does_not_turn():
    obs = np.array([[0.2, 0.0]])                      # inside the robot's disc, ahead
    r = DWAPlanner(PAPER, PAPER_DWA).compute([0, 0, 0], [1.0, 0.0], [0, 5], obs)
    assert not r.admissible and r.v == 0.0 and r.w == 0.0
    # at rest the robot may back off / turn: arcs that do not go deeper are allowed
    r = DWAPlanner(PAPER, PAPER_DWA).compute([0, 0, 0], [0.0, 0.0], [0, 5], obs)
    assert r.admissible and r.v == pytest.approx(0.0)


@pytest.mark.parametrize('obstacles', [None, [], np.zeros((0, 2)), [[np.nan, np.nan]]])
def test_empty_obstacles_drive_straight_to_the_goal(obstacles):
    r = DWAPlanner(PAPER, PAPER_DWA).compute([0, 0, 0], [0.5, 0.0], [5, 0], obstacles)
    assert r.admissible and r.valid.all()
    assert r.v == pytest.approx(0.54) and r.w == pytest.approx(0.0, abs=1e-9)


def test_smoothing_option():
    obs = wall(1.5, -0.4, 0.4, 33)
    base = DWAPlanner(PAPER, DWAConfig(smoothing='none')).compute([0, 0, 0], [0.5, 0.0], [5, 0],
                                                                  obs)
    fox = DWAPlanner(PAPER, DWAConfig(smoothing='fox', smoothing_sigma=1.5)).compute(
        [0, 0, 0], [0.5, 0.0], [5, 0], obs)
    assert fox.valid[fox.best] and np.isneginf(fox.scores[~fox.valid]).all()
    assert not np.allclose(fox.scores[fox.valid], base.scores[base.valid])
    # a sample next to an excluded one loses score against one far from it
    valid = np.array([True, True, True, True, False, True])
    sm = D.smooth(np.ones(6), valid, (1, 6), 1.0)
    assert sm[3] < sm[1] < sm[0] + 1e-12 and np.isneginf(sm[4])


def test_grid_clearance_agrees_with_exact_methods():
    rng = np.random.default_rng(3)
    obs = rng.uniform(-3, 3, (200, 2))
    obs = obs[np.hypot(*obs.T) > 0.6]
    out = {m: DWAPlanner(PAPER, DWAConfig(clearance_method=m)).compute(
        [0, 0, 0.3], [0.4, 0.5], [3, 2], obs) for m in ('grid', 'kdtree', 'brute')}
    for m in ('grid', 'kdtree'):
        assert (out[m].colliding == out['brute'].colliding).all(), m
        np.testing.assert_allclose(out[m].clearance, out['brute'].clearance, atol=0.08)
        np.testing.assert_allclose(out[m].terms['heading'], out['brute'].terms['heading'],
                                   rtol=1e-4)
        np.testing.assert_allclose(out[m].terms['trajcost'], out['brute'].terms['trajcost'],
                                   rtol=0.05)
    pts = rng.uniform(-2, 2, (500, 2))
    exact = D.point_clearance(pts, obs, 1.0, 'brute')
    grid = D.point_clearance(pts, obs, 1.0, 'grid', cell=0.05, exact_below=0.3)
    assert np.abs(grid - exact).max() < 0.08
    assert grid[exact < 0.2] == pytest.approx(exact[exact < 0.2])      # exact near obstacles


def test_compiled_rollout_is_eq6():
    planner = DWAPlanner(PAPER, PAPER_DWA)
    samples = np.array([[0.5, 0.3], [1.0, -2.0], [0.0, 1.0]])
    fast = planner.rollout_samples(np.array([1.0, 2.0, 0.4]), samples)
    ref = D.rollout(np.array([1.0, 2.0, 0.4]), samples[:, 0], samples[:, 1], planner.dt,
                    planner.steps)
    np.testing.assert_allclose(fast, ref, atol=1e-9)
    pose = np.array([1.0, 2.0, 0.4])
    for _ in range(planner.steps):
        pose = step(pose, 0.5, 0.3, planner.dt)
    np.testing.assert_allclose(fast[0, -1], pose, atol=1e-9)


def test_an_arc_through_the_goal_is_not_penalised():
    r = DWAPlanner(PAPER, PAPER_DWA).compute([0, 0, 0], [1.0, 0.0], [0.8, 0.0], None)
    assert r.w == pytest.approx(0.0, abs=1e-9)


def test_deterministic():
    obs = wall(2.0, -1, 1, 41)
    a = DWAPlanner(PAPER, PAPER_DWA).compute([0, 0, 0.1], [0.5, 0.1], [4, 1], obs)
    b = DWAPlanner(PAPER, PAPER_DWA).compute([0, 0, 0.1], [0.5, 0.1], [4, 1], obs)
    assert (a.v, a.w) == (b.v, b.w)
    np.testing.assert_array_equal(a.scores, b.scores)


@pytest.mark.parametrize('args', [
    ([0, 0], [0, 0], [1, 1], None),
    ([0, 0, np.nan], [0, 0], [1, 1], None),
    ([0, 0, 0], [0, 0], [1, 1], [[1, 2, 3]]),
    ([0, 0, 0], [0, 0], [np.inf, 1], None),
])
def test_bad_input_raises(args):
    with pytest.raises(ConfigError):
        DWAPlanner(PAPER, PAPER_DWA).compute(*args)


@pytest.mark.parametrize('kwargs, field', [
    (dict(alpha=-1.0), 'alpha'), (dict(dist_cap=0.0), 'dist_cap'),
    (dict(smoothing='gauss'), 'smoothing'), (dict(clearance_method='x'), 'clearance_method'),
    (dict(heading_mode='x'), 'heading_mode'), (dict(theta=math.nan), 'theta'),
    (dict(alpha=0, beta=0, gamma=0, theta=0), 'at least one'),
    (dict(predict_time=-1), 'predict_time'),
])
def test_dwa_config_validation(kwargs, field):
    with pytest.raises(ConfigError, match=field):
        DWAConfig(**kwargs)


def test_slow_arcs_are_judged_where_they_lead():
    # At rest, 1 m before a wall: creeping straight at it is safe for 3 s but leads into it.
    r = DWAPlanner(PAPER, PAPER_DWA).compute([0, 0, 0], [0.0, 0.0], [5, 0], wall(1.0))
    straight = np.flatnonzero(np.abs(r.samples[:, 1]) < 1e-9)
    assert r.valid[straight].all() and not r.colliding[straight].any()
    assert (r.clearance[straight] <= 0.0).all() and (r.terms['dist'][straight] == 0.0).all()
    off = DWAPlanner(PAPER, DWAConfig(v_floor=0.0)).compute([0, 0, 0], [0.0, 0.0], [5, 0],
                                                            wall(1.0))
    assert (off.clearance[straight] > 0.5).all()


def test_max_speed_caps_the_sampled_speed():
    r = DWAPlanner(PAPER, PAPER_DWA).compute([0, 0, 0], [0.5, 0.0], [5, 0], None, max_speed=0.48)
    assert r.samples[:, 0].max() == pytest.approx(0.48) and r.v <= 0.48
    r = DWAPlanner(PAPER, PAPER_DWA).compute([0, 0, 0], [0.5, 0.0], [5, 0], None, max_speed=0.1)
    assert r.samples[:, 0].max() == pytest.approx(0.46)       # cannot brake harder than eq. 8


def test_bench_script_runs_and_prints_json():
    import json
    from pathlib import Path
    import subprocess
    import sys
    script = Path(__file__).resolve().parents[1] / 'scripts' / 'bench_dwa.py'
    out = subprocess.run([sys.executable, str(script), '--trajectories', '40', '--steps', '11',
                          '--beams', '90', '--repeats', '3', '--json'],
                         capture_output=True, text=True, timeout=120, check=True)
    data = json.loads(out.stdout)
    assert data['steps'] == 11 and 30 <= data['trajectories'] <= 60 and data['median_step_ms'] > 0


# --- moving obstacles: the predictive check ------------------------------------------

REFERENCE = Path(__file__).parent / 'data' / 'dwa_reference.json'


def _ref_planner(case):
    robot, cfg = load_preset(case['preset'])
    return DWAPlanner(robot, replace(cfg, clearance_method=case['method']))


@pytest.mark.parametrize('case', json.loads(REFERENCE.read_text()),
                         ids=lambda c: f"{c['preset']}-{c['method']}")
def test_without_moving_obstacles_the_decision_is_bit_identical_to_the_paper_dwa(case):
    """Stored decisions of the DWA before moving obstacles existed (data/make_dwa_reference.py
    run on that code): the same command and best index bit for bit, every score and clearance
    to 1e-12, with no moving obstacles, with an empty set and with one far beyond reach."""
    planner = _ref_planner(case)
    args = (case['pose'], case['velocity'], case['goal'], np.array(case['obstacles']))
    far = MovingObstacles(np.array([[100.0, 100.0, 0.1, 0.0, 0.3, 0.05, 0.1]]))
    for moving in (None, MovingObstacles(np.zeros((0, 7))), far):
        r = planner.compute(*args, moving=moving)
        assert r.v.hex() == case['v'] and r.w.hex() == case['w'] and r.best == case['best']
        # numba compiles for the host CPU (fused multiply-add or not): the sums may differ in
        # their last bits from the machine that stored them, never by more
        scores = [float.fromhex(h) for h in case['scores']]
        clearance = [float.fromhex(h) for h in case['clearance']]
        np.testing.assert_allclose(r.scores, scores, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(r.clearance, clearance, rtol=1e-12, atol=1e-15)


def _crossing(planner, method='grid'):
    """The robot drives +x at 0.4 m/s; a disc 1.4 m ahead and 1.2 m to the right heads
    across its path at 0.5 m/s (it reaches the path in 2.4 s, the margin earlier)."""
    pose, vel, goal = np.array([0.0, 0.0, 0.0]), np.array([0.4, 0.0]), np.array([4.0, 0.0])
    disc = np.array([[1.4, -1.2, 0.0, 0.5, 0.3, 0.02, 0.05]])
    return pose, vel, goal, MovingObstacles(disc)


@pytest.mark.parametrize('method', ['grid', 'kdtree'])
def test_predicted_disc_blocks_the_arcs_that_meet_it_in_time(method):
    """Oracle: each arc's poses checked here against the disc's position at the same time."""
    robot, cfg = load_preset('xq5')
    planner = DWAPlanner(robot, replace(cfg, clearance_method=method))
    pose, vel, goal, moving = _crossing(planner)
    r = planner.compute(pose, vel, goal, np.zeros((0, 2)), moving=moving, keep_trajectories=True)
    x, y, vx, vy, rad, sp, sv = moving.rows[0]
    tau = np.arange(r.trajectories.shape[1]) * planner.dt
    live = tau <= moving.horizon + 1e-9
    margin = np.minimum(moving.margin_sigmas * np.sqrt(sp ** 2 + (tau * sv) ** 2),
                        moving.max_margin)
    d = np.hypot(r.trajectories[..., 0] - (x + vx * tau), r.trajectories[..., 1] - (y + vy * tau))
    hits = ((d - rad - planner.r_sum - margin <= 0.0) & live)[:, 1:].any(axis=1)
    assert hits.any() and (~hits).any()
    assert np.array_equal(r.colliding, hits)
    assert not r.valid[hits].any()
    # the static DWA (the disc as a still wall where it is now) picks an arc that meets it
    static = planner.compute(pose, vel, goal, _disc_points(x, y, rad), keep_trajectories=True)
    assert static.admissible and hits[static.best]


def _disc_points(x, y, r, n=24):
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.stack((x + r * np.cos(a), y + r * np.sin(a)), axis=1)


def test_moving_points_count_only_for_the_start_pose():
    """The disc's own scan points do not block the arcs (the disc is somewhere else by then)
    but the start pose's clearance includes them."""
    robot, cfg = load_preset('xq5')
    planner = DWAPlanner(robot, cfg)
    pts = _disc_points(0.9, 0.0, 0.3)              # right in front, moving away fast
    moving = MovingObstacles(np.array([[0.9, 0.0, 1.0, 0.0, 0.3, 0.0, 0.0]]), points=pts)
    r = planner.compute([0, 0, 0], [0.3, 0.0], [4.0, 0.0], np.zeros((0, 2)), moving=moving)
    wall = planner.compute([0, 0, 0], [0.3, 0.0], [4.0, 0.0], pts)
    assert r.valid.sum() > wall.valid.sum()
    assert r.clearance.max() <= 0.9 - 0.3 - planner.r_sum + 1e-9


def test_track_clearance_reference_agrees_with_the_kernel():
    robot, cfg = load_preset('xq5')
    rng = np.random.default_rng(3)
    rows = np.column_stack((rng.uniform(-2, 2, (6, 2)), rng.uniform(-0.6, 0.6, (6, 2)),
                            rng.uniform(0.2, 0.4, 6), rng.uniform(0, 0.1, (6, 2))))
    moving = MovingObstacles(rows)
    res = {m: DWAPlanner(robot, replace(cfg, clearance_method=m)).compute(
        [0, 0, 0.3], [0.2, 0.1], [3, 1], np.zeros((0, 2)), moving=moving)
        for m in ('grid', 'kdtree')}
    assert np.array_equal(res['grid'].colliding, res['kdtree'].colliding)
    assert np.allclose(res['grid'].clearance, res['kdtree'].clearance, atol=1e-9)


def test_plan_sigma_vel_sets_the_dwa_margin_and_not_the_rows_margin():
    """Oracle: the margin formula written out, min(sigmas sqrt(sp^2 + (tau sv)^2), cap), with
    the DWA's sv from plan_sigma_vel and ``margins(plan=False)`` from the rows."""
    from fusion_nav.core.control.predictive import track_points
    rows = np.array([[1.0, 0.0, 0.2, 0.0, 0.3, 0.04, 0.2], [np.nan] * 7,
                     [-1.0, 1.0, 0.0, -0.3, 0.25, 0.02, 0.15]])
    moving = MovingObstacles(rows, plan_sigma_vel=[0.03, 0.5, 0.15], horizon=2.0,
                             margin_sigmas=2.0, max_margin=0.4)
    tau = np.arange(21) * 0.1
    sp, sv_plan, sv_rows = np.array([0.04, 0.02]), np.array([0.03, 0.15]), np.array([0.2, 0.15])
    want = np.minimum(2.0 * np.sqrt(sp[:, None] ** 2 + (tau * sv_plan[:, None]) ** 2), 0.4)
    reach = track_points(moving, 21, 0.1, 0.3)[..., 2]
    np.testing.assert_allclose(reach, np.array([0.3, 0.25])[:, None] + 0.3 + want)
    guard = np.minimum(1.0 * np.sqrt(sp[:, None] ** 2 + (tau * sv_rows[:, None]) ** 2), 0.4)
    np.testing.assert_allclose(moving.margins(tau, 1.0, 0.4), guard)
    np.testing.assert_allclose(MovingObstacles(rows).margins(tau, 2.0, 0.4, plan=True),
                               np.minimum(2.0 * np.sqrt(sp[:, None] ** 2
                                                        + (tau * sv_rows[:, None]) ** 2), 0.4))
    for bad in ([0.1, 0.2], [0.1, 0.2, -0.1]):
        with pytest.raises(ConfigError, match='plan_sigma_vel'):
            MovingObstacles(rows, plan_sigma_vel=bad)
