"""The improved DWA against a reference written here from the paper (eq. 6-15) and the
planner's documented options, sharing no code with ``fusion_nav.core.control.dwa``.

The planner runs with an exact band wide enough that its distance field is never used for a
score (every clearance is the exact nearest-point distance), so the compiled kernels must
agree with the reference to rounding: a wrong term, a wrong index or a point counted after
a collision cannot hide inside a tolerance."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fusion_nav.core.control.dwa import DWAConfig, DWAPlanner
from fusion_nav.core.control.presets import load_preset

ROBOTS = {name: load_preset(name) for name in ('paper', 'xq5')}


def exact(cfg: DWAConfig) -> DWAConfig:
    """The same weights and options, with every clearance computed exactly."""
    return DWAConfig(**{**cfg.__dict__, 'exact_margin': 5.0})


def axis(lo: float, hi: float, res: float) -> np.ndarray:
    if hi - lo <= 1e-12:
        return np.array([lo])
    return np.linspace(lo, hi, int(math.ceil((hi - lo) / res - 1e-9)) + 1)


def arcs(pose, samples, dt, steps) -> np.ndarray:
    """Eq. 6: x += v dt cos(yaw), y += v dt sin(yaw), then yaw += w dt."""
    out = np.empty((len(samples), steps + 1, 3))
    for s, (v, w) in enumerate(samples):
        x, y, yaw = pose
        out[s, 0] = x, y, yaw
        for k in range(1, steps + 1):
            x, y = x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw)
            yaw = pose[2] + w * dt * k
            out[s, k] = x, y, yaw
    return out


def wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def arc_terms(traj, obs, goal, c0, r_sum, upper, cfg, last):
    """(min clearance of points 1.., index of the first colliding point or -1, heading [deg]
    at the end or, in 'mean' mode, averaged over the points, trajcost) of one arc, point by
    point."""
    yaw0 = traj[0, 2]
    dyaw = traj[1, 2] - yaw0
    heads, clears = [], []
    at_goal = False
    # every point's distance to every obstacle point, by brute force
    near = (np.sqrt(((traj[:, None, :2] - obs[None, :, :]) ** 2).sum(-1)).min(axis=1)
            if len(obs) else np.full(len(traj), math.inf))
    for k, (x, y, yaw) in enumerate(traj):
        if k == 0:
            cl = c0
        else:
            cl = min(float(near[k]), upper) - r_sum
        clears.append(cl)
        at_goal = at_goal or math.hypot(goal[0] - x, goal[1] - y) <= cfg.goal_radius
        bearing = math.atan2(goal[1] - y, goal[0] - x)
        if at_goal:
            err = 0.0
        elif cfg.heading_mode == 'end':
            err = abs(wrap(bearing - yaw))
        else:                      # 'turn': the turn made so far against the goal's bearing
            err = min(abs(k * dyaw - wrap(bearing - yaw0)), math.pi)
        heads.append(180.0 - math.degrees(err))
    hits = [k for k in range(1, len(traj)) if clears[k] <= 0.0]
    first = hits[0] if hits else -1
    h_unit, c_unit = (180.0, cfg.dist_cap) if cfg.trajcost_units == 'unit' else (1.0, 1.0)
    total = 0.0
    for k in range(min(last, len(traj) - 1) + 1):
        if first >= 0 and k >= first:
            break                  # unreachable from the first collision on
        total += heads[k] / h_unit + min(max(clears[k], 0.0), cfg.dist_cap) / c_unit
    head = sum(heads) / len(heads) if cfg.heading_mode == 'mean' else heads[-1]
    return min(clears[1:]), first, head, total / (min(last, len(traj) - 1) + 1)


def reference_dwa(robot, cfg, pose, vel, goal, obs):
    """(samples, valid, scores) of eq. 10 and eq. 15 with the v_floor look-ahead and max_turn,
    for every heading mode, trajcost unit and length and no smoothing."""
    assert cfg.smoothing == 'none'
    dt = cfg.sim_dt or robot.dt
    steps = max(1, int(round((cfg.predict_time or robot.predict_time) / dt)))
    r_sum = robot.radius + cfg.obstacle_radius
    upper = r_sum + max(cfg.dist_cap, robot.v_max ** 2 / (2 * robot.acc_v_max),
                        robot.w_max ** 2 / (2 * robot.acc_w_max)) + 1e-6
    v_lo = max(robot.v_min, vel[0] - robot.acc_v_max * robot.dt)             # eq. 7-8
    v_hi = min(robot.v_max, vel[0] + robot.acc_v_max * robot.dt)
    w_lo = max(-robot.w_max, vel[1] - robot.acc_w_max * robot.dt)
    w_hi = min(robot.w_max, vel[1] + robot.acc_w_max * robot.dt)
    assert v_lo <= v_hi and w_lo <= w_hi
    if cfg.max_turn is not None:
        limit = cfg.max_turn / (steps * dt)
        w_lo, w_hi = max(w_lo, -limit), min(w_hi, limit)
        assert w_lo <= w_hi
    samples = np.array([(v, w) for v in axis(v_lo, v_hi, robot.v_resolution)
                        for w in axis(w_lo, w_hi, robot.w_resolution)])
    v_floor = min(cfg.v_floor, robot.v_max)
    c0 = (min(math.hypot(pose[0] - ox, pose[1] - oy) for ox, oy in obs)
          if len(obs) else math.inf)
    c0 = min(c0, upper) - r_sum
    length = max(v_lo, v_floor) * steps * dt            # every arc judged over this length

    def last_point(v):
        if cfg.trajcost_length == 'full' or abs(v) <= 1e-9:
            return steps
        return min(int(math.floor(length / (abs(v) * dt) + 1e-9)), steps)

    real = arcs(pose, samples, dt, steps)
    valid, clear, head, tcost = [], [], [], []
    for s, (v, w) in enumerate(samples):
        m, first, h_end, tc = arc_terms(real[s], obs, goal, c0, r_sum, upper, cfg, last_point(v))
        colliding = m <= 0.0 if c0 > 0.0 else m < c0 - 1e-9
        cl = min(m, c0)
        stop = first * abs(v) * dt if first >= 0 else math.inf
        if v < v_floor:                    # judged where it leads: the arc (v_floor, w)
            ahead = arcs(pose, [(v_floor, w)], dt, steps)[0]
            m2, first2, _, tc = arc_terms(ahead, obs, goal, c0, r_sum, upper, cfg,
                                          last_point(v_floor))
            cl = min(cl, m2)
            stop = first2 * v_floor * dt if first2 >= 0 else math.inf
        d = max(stop, 0.0)                                                    # eq. 9
        admissible = (v <= math.sqrt(2 * d * robot.acc_v_max) + 1e-12
                      and abs(w) <= math.sqrt(2 * d * robot.acc_w_max) + 1e-12) \
            if c0 > 0.0 else True
        valid.append(admissible and not colliding)
        clear.append(min(max(cl, 0.0), cfg.dist_cap))
        head.append(h_end)
        tcost.append(tc)
    valid = np.array(valid)

    def norm(term):                                                          # eq. 12-14
        term = np.where(valid, np.array(term, float), 0.0)
        return term / term.sum() if term.sum() > 0 else np.zeros_like(term)

    terms = {'raw': {'heading': np.array(head), 'trajcost': np.array(tcost)},
             'heading': norm(head), 'dist': norm(clear),
             'velocity': norm(np.maximum(samples[:, 0], 0.0)), 'trajcost': norm(tcost)}
    g = (cfg.alpha * terms['heading'] + cfg.beta * terms['dist']             # eq. 15
         + cfg.gamma * terms['velocity'] + cfg.theta * terms['trajcost'])
    return samples, valid, np.where(valid, g, -np.inf), terms


def check_terms(cfg, r, terms, scores, valid) -> None:
    """dist and velocity to rounding; heading and trajcost to what the kernel's atan2 (within
    1e-5 rad = 5.7e-4 deg) can move a term normalised over the valid arcs (eq. 12-14):
    |d(x_i / sum x)| <= (e + x_i * n * e / sum x) / sum x, e the error of one arc's x."""
    n = int(valid.sum())
    bounds = {}
    e_tc = 5.73e-4 / 180.0 if cfg.trajcost_units == 'unit' else 5.73e-4   # [deg] raw
    for name, e in (('heading', 5.73e-4), ('trajcost', e_tc)):
        x = terms['raw'][name][valid]
        bounds[name] = (e + x.max() * n * e / x.sum()) / x.sum() if x.sum() > 0 else 1e-12
        np.testing.assert_allclose(r.terms[name][valid], terms[name][valid], rtol=0,
                                   atol=bounds[name] + 1e-12, err_msg=name)
    for name in ('dist', 'velocity'):
        np.testing.assert_allclose(r.terms[name][valid], terms[name][valid], rtol=1e-9,
                                   atol=1e-12, err_msg=name)
    np.testing.assert_allclose(r.scores[valid], scores[valid], rtol=0, atol=1e-12 + (
        cfg.alpha * bounds['heading'] + cfg.theta * bounds['trajcost']))


def scene(rng: np.random.Generator):
    """Random pose and speed, a goal a few metres away, walls and scattered points."""
    pose = np.array([0.0, 0.0, rng.uniform(-math.pi, math.pi)])
    vel = np.array([rng.uniform(0.0, 0.5), rng.uniform(-1.0, 1.0)])
    goal = rng.uniform(-4.0, 4.0, 2)
    pts = [rng.uniform(-2.5, 2.5, (rng.integers(0, 30), 2))]
    for _ in range(rng.integers(0, 3)):
        a, b = rng.uniform(-2.5, 2.5, (2, 2))
        pts.append(np.linspace(a, b, 40))
    obs = np.concatenate(pts)
    obs = obs[np.hypot(obs[:, 0], obs[:, 1]) > 0.45]       # start outside every obstacle
    return pose, vel, goal, obs


def assert_equals_reference(planner, robot, cfg, pose, vel, goal, obs):
    """The planner's samples, validity, terms and choice against the reference DWA's on one
    scene; returns the reference's samples and validity."""
    r = planner.compute(pose, vel, goal, obs)
    samples, valid, scores, terms = reference_dwa(robot, cfg, pose, vel, goal, obs)
    np.testing.assert_allclose(r.samples, samples, rtol=0, atol=1e-12)
    assert r.valid.tolist() == valid.tolist()
    check_terms(cfg, r, terms, scores, valid)
    if valid.any():
        assert (r.v, r.w) == pytest.approx(tuple(samples[np.argmax(scores)]), abs=1e-12)
    return samples, valid


@pytest.mark.parametrize('preset', sorted(ROBOTS))
def test_planner_equals_the_reference_on_random_scenes(preset):
    robot, cfg = ROBOTS[preset]
    cfg = exact(cfg)
    planner = DWAPlanner(robot, cfg)
    rng = np.random.default_rng(21)
    blocked_somewhere = slow_seen = 0
    for _ in range(12):
        pose, vel, goal, obs = scene(rng)
        samples, valid = assert_equals_reference(planner, robot, cfg, pose, vel, goal, obs)
        blocked_somewhere += int((~valid).any())
        slow_seen += int((samples[:, 0] < cfg.v_floor).any())
    assert blocked_somewhere >= 3 and slow_seen >= 3     # the scenes exercise both branches


@pytest.mark.parametrize('heading_mode', ['turn', 'end'])
def test_arcs_that_hit_a_wall_stop_counting_at_the_hit(heading_mode):
    """Slow arcs toward a wall 1 m ahead, from rest: their look-ahead arcs (v_floor, w) hit
    the wall, yet the slow arcs stay valid; trajcost counts only the look-ahead points before
    the first collision, the reference's figure to rounding."""
    robot, cfg = ROBOTS['paper']
    cfg = DWAConfig(**{**exact(cfg).__dict__, 'heading_mode': heading_mode})
    wall = np.column_stack((np.full(61, 1.0), np.linspace(-3.0, 3.0, 61)))
    pose, vel, goal = np.zeros(3), np.array([0.0, 0.0]), np.array([4.0, 0.5])
    r = DWAPlanner(robot, cfg).compute(pose, vel, goal, wall)
    samples, valid, scores, terms = reference_dwa(robot, cfg, pose, vel, goal, wall)
    straight = np.abs(samples[:, 1]) < 1e-9
    assert valid[straight].all() and (r.clearance[straight] <= 0.0).all()
    assert r.valid.tolist() == valid.tolist()
    check_terms(cfg, r, terms, scores, valid)


@pytest.mark.parametrize('method, options', [
    ('kdtree', {}),
    ('brute', {'heading_mode': 'end'}),
    ('kdtree', {'heading_mode': 'mean', 'trajcost_units': 'paper', 'trajcost_length': 'full'}),
    ('grid', {'heading_mode': 'mean', 'trajcost_units': 'paper', 'trajcost_length': 'full'}),
])
def test_every_clearance_method_and_option_equals_the_reference(method, options):
    """The numpy path ('kdtree', 'brute': the reference functions of dwa.py) and the kernel
    with the other heading, trajcost unit and length options, on a few random scenes."""
    robot, cfg = ROBOTS['paper']
    cfg = DWAConfig(**{**exact(cfg).__dict__, 'clearance_method': method, **options})
    planner = DWAPlanner(robot, cfg)
    rng = np.random.default_rng(8)
    blocked_somewhere = 0
    for _ in range(3):
        pose, vel, goal, obs = scene(rng)
        samples, valid = assert_equals_reference(planner, robot, cfg, pose, vel, goal, obs)
        blocked_somewhere += int((~valid).any())
    assert blocked_somewhere >= 1


@pytest.mark.parametrize('method', ['grid', 'kdtree'])
def test_eq9_limits_the_turn_of_slow_arcs_whose_look_ahead_hits_at_once(method):
    """At rest 0.02 m from a wall: every look-ahead arc (v_floor, w) touches it at its first
    point, 0.03 m on, so eq. 9 allows |w| <= sqrt(2 * 0.03 * a_w) = 0.97 rad/s only; the
    turns in place faster than that are inadmissible though they collide with nothing."""
    robot, cfg = ROBOTS['paper']
    cfg = DWAConfig(**{**exact(cfg).__dict__, 'clearance_method': method})
    wall = np.column_stack((np.full(81, 0.32), np.linspace(-2.0, 2.0, 81)))
    pose, vel, goal = np.zeros(3), np.zeros(2), np.array([0.0, 3.0])
    r = DWAPlanner(robot, cfg).compute(pose, vel, goal, wall)
    samples, valid, scores, terms = reference_dwa(robot, cfg, pose, vel, goal, wall)
    in_place = samples[:, 0] == 0.0
    fast_turn = in_place & (np.abs(samples[:, 1]) > math.sqrt(2 * 0.03 * robot.acc_w_max))
    assert fast_turn.any() and not valid[fast_turn].any() and not r.colliding[fast_turn].any()
    assert valid[in_place & ~fast_turn].all()
    assert r.valid.tolist() == valid.tolist()
    check_terms(cfg, r, terms, scores, valid)
