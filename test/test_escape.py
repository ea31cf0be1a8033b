"""The escape guard and the bounce predictions, judged by the simulator's ground truth and by
geometry computed here."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fusion_nav.core.control.escape import first_contacts, guard, guard_span, rollout_plans
from fusion_nav.core.control.predictive import MovingObstacles, predict_paths
from fusion_nav.core.control.presets import load_preset
from fusion_nav.core.errors import ConfigError
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.navigation.config import TrackerConfig
from fusion_nav.core.sim.lidar import LidarConfig
from fusion_nav.core.sim.simulator import Simulator
from fusion_nav.core.sim.world import MovingObstacle, World

ROBOT, DWA = load_preset('xq5')
DISC_R = 0.3


def _grid(width_m: float, height_m: float, res: float = 0.1) -> GridMap:
    """A walled room: a ring of occupied cells around free space."""
    data = np.zeros((int(round(height_m / res)), int(round(width_m / res))), np.int8)
    data[0, :] = data[-1, :] = 100
    data[:, 0] = data[:, -1] = 100
    return GridMap(data, res)


def _world_paths(world: World, steps: int, dt: float = 0.1) -> np.ndarray:
    """The simulated world's disc centres (K, steps + 1, 2) [m] at times k * dt [s]."""
    out = [world.moving[:, :2].copy()]
    for _ in range(steps):
        world.advance(dt)
        out.append(world.moving[:, :2].copy())
    return np.stack(out, axis=1)


@pytest.mark.parametrize('hold', [1, 3])
def test_plans_follow_the_simulated_base(hold):
    """Oracle: the simulator's base (limits, acceleration window, eq. 6 in sub-steps) given
    the first command for ``hold`` control periods, then the target each period: held, or
    (v1, w1) for t seconds after the hold and then (v2, w2)."""
    first = np.array([[0.4, 0.3], [-0.4, 0.0], [0.0, -0.5]])
    targets = np.array([[-0.4, 0.5, np.inf, -0.4, 0.5], [0.2, -0.5, np.inf, 0.2, -0.5],
                        [0.0, 0.0, np.inf, 0.0, 0.0], [0.4, 0.52, 0.6, 0.4, 0.0],
                        [-0.4, -0.52, 0.9, 0.1, 0.3]])
    pose, vel = np.array([1.0, 2.0, 0.4]), np.array([0.25, -0.2])
    plans = rollout_plans(ROBOT, pose, vel, first, targets, horizon=2.1, hold=hold)
    held = rollout_plans(ROBOT, pose, vel, first, targets[:3, :2], horizon=2.1, hold=hold)
    assert np.array_equal(held, plans[:, :3])
    world = World(_grid(40.0, 40.0))
    for c in range(len(first)):
        for e in range(len(targets)):
            sim = Simulator(world, ROBOT, LidarConfig(beams=8), initial_pose=pose)
            sim._vel = vel.copy()
            k = 0
            for p in range(7):
                late = (p - hold) * ROBOT.dt >= targets[e, 2] - 1e-9
                cmd = first[c] if p < hold else targets[e, 3:] if late else targets[e, :2]
                sim.begin_step(cmd[0], cmd[1], ROBOT.dt)
                for _ in range(3):
                    sim.move(0.1)
                    k += 1
                    assert np.allclose(plans[c, e, k, :2], sim.pose[:2], atol=1e-9)
                sim.end_step(ROBOT.dt)


def test_first_contact_is_the_first_pose_within_reach():
    """Oracle: distances of every pose to every predicted disc centre and static point."""
    rng = np.random.default_rng(5)
    plans = np.cumsum(rng.normal(0.0, 0.05, (4, 6, 31, 3)), axis=2)
    rows = np.column_stack((rng.uniform(-1, 1, (3, 2)), rng.uniform(-0.5, 0.5, (3, 2)),
                            np.full(3, DISC_R), np.full(3, 0.02), np.full(3, 0.05)))
    moving = MovingObstacles(rows, guard_margin=0.05, guard_sigmas=1.0, max_margin=0.4)
    static = rng.uniform(-1.5, 1.5, (20, 2))
    h, rr, r_sum = 0.1, 0.25, 0.3
    t_hit, least = first_contacts(plans, h, moving, static, rr, r_sum)
    tau = np.arange(1, 31) * h
    for c in range(4):
        for e in range(6):
            xy = plans[c, e, 1:, :2]
            clear = np.full(30, np.inf)
            for x, y, vx, vy, r, sp, sv in rows:
                m = 0.05 + np.minimum(np.sqrt(sp ** 2 + (tau * sv) ** 2), 0.4)
                d = np.hypot(xy[:, 0] - x - vx * tau, xy[:, 1] - y - vy * tau) - r - rr - m
                clear = np.minimum(clear, d)
            hit = clear <= 0.0
            ds = np.sqrt(((xy[:, None] - static[None]) ** 2).sum(-1)).min(axis=1) - r_sum
            d0 = np.sqrt(((plans[c, e, 0, :2] - static) ** 2).sum(-1)).min() - r_sum
            hit |= ds <= 0.0 if d0 > 0.0 else ds < d0 - 1e-9
            want = (np.argmax(hit) + 1) * h if hit.any() else math.inf
            assert t_hit[c, e] == pytest.approx(want)
            assert least[c, e] == pytest.approx(min(clear.min(), ds.min()), abs=0.02)


@pytest.mark.parametrize('measured', [True, False])
def test_guard_margin_takes_the_measured_velocity_sigma(measured):
    """Oracle: a robot standing 0.2 m outside a still disc's reach (radius + robot radius +
    guard margin). Its margin sqrt(sp^2 + (tau sv)^2) reaches 0.2 m at tau = sqrt(0.2^2 -
    sp^2) / sv: with the Kalman sv 0.3 m/s after 0.666 s (the pose at 0.7 s is the first
    within reach), with the measured 0.04 m/s never within the 4 s (0.16 m at most)."""
    sp, sv_kalman, sv_fit, margin = 0.01, 0.3, 0.04, 0.05
    rows = np.array([[1.0, 0.0, 0.0, 0.0, DISC_R, sp, sv_kalman]])
    gap = DISC_R + ROBOT.radius + margin + 0.2
    moving = MovingObstacles(rows + [[gap - 1.0, 0, 0, 0, 0, 0, 0]], guard_margin=margin,
                             guard_sigmas=1.0, max_margin=0.4, plan_sigma_vel=[sv_fit],
                             guard_measured=measured)
    plans = np.zeros((1, 1, 41, 3))                      # standing at the origin for 4 s
    t_hit, _ = first_contacts(plans, 0.1, moving, np.zeros((0, 2)), ROBOT.radius, 0.3)
    tau = math.sqrt(0.2 ** 2 - sp ** 2) / sv_kalman
    want = math.inf if measured else math.ceil(tau / 0.1) * 0.1
    assert t_hit[0, 0] == pytest.approx(want)
    with pytest.raises(ConfigError, match='guard_measured'):
        MovingObstacles(rows, guard_measured='yes')


def test_predicted_paths_bounce_like_the_simulated_discs():
    """Oracle: the simulator's world moving its discs; the prediction is exact with the
    world's own static distance and with the tracker's map distance (the same exact distance
    to the cell squares: a disc bounces where the simulated one does)."""
    from fusion_nav.core.navigation.tracker import ObstacleTracker
    grid = _grid(6.0, 4.0)
    specs = [MovingObstacle(1.0, 2.0, DISC_R, -0.5, 0.3),
             MovingObstacle(4.5, 1.0, DISC_R, 0.6, -0.4)]
    world = World(grid, moving=specs)
    rows = np.array([[m.x, m.y, m.vx, m.vy, m.r, 0.0, 0.0] for m in specs])
    truth = _world_paths(world, 60)
    paths, spread = predict_paths(rows, world.static_distance, 0.1, 60, bounce_margin=0.1)
    assert np.allclose(paths, truth, atol=1e-12)
    assert (spread[:, -1] == 0.1).all() and (spread[:, 0] == 0.0).all()
    trk = ObstacleTracker()
    trk.set_map(grid)
    tracked, _ = predict_paths(rows, trk.map_distance, 0.1, 60)
    assert np.allclose(tracked, truth, atol=1e-12)
    straight, _ = predict_paths(rows, None, 0.1, 60)
    assert np.abs(straight - truth).max() > 1.0            # the bounces matter


def test_predicted_discs_bounce_off_each_other_as_solid_discs():
    """Two discs head-on along x, 2.05 m apart at 0.5 m/s each: worked out here, they would
    touch after (2.05 - 2 r) / 1.0 = 1.45 s, so the move to 1.5 s is not made (the world's
    rule: back to the centres before the move, the velocities reversed) and they go back the
    way they came; a third far off is left alone. The simulator's world moves them the same
    way. Without ``each_other`` they pass through each other."""
    rows = np.array([[0.0, 0.0, 0.5, 0.0, DISC_R, 0.0, 0.0],
                     [2.05, 0.0, -0.5, 0.0, DISC_R, 0.0, 0.0],
                     [0.0, 5.0, 0.0, 0.3, DISC_R, 0.0, 0.0]])
    dt, steps = 0.1, 40
    paths, spread = predict_paths(rows, None, dt, steps, bounce_margin=0.1, each_other=True)
    t = np.arange(steps + 1) * dt
    x0 = 0.5 * np.minimum(t, 1.4) - 0.5 * np.maximum(t - 1.5, 0.0)
    assert np.allclose(paths[0, :, 0], x0, atol=1e-9)
    assert np.allclose(paths[1, :, 0], 2.05 - x0, atol=1e-9)
    assert np.allclose(paths[2], np.column_stack([np.zeros_like(t), 5.0 + 0.3 * t]))
    assert (spread[:2, -1] == 0.1).all() and (spread[:2, 0] == 0.0).all()
    assert (spread[2] == 0.0).all()
    world = World(_grid(40.0, 40.0, 0.5), moving=[MovingObstacle(x + 10.0, y + 10.0, r, vx, vy)
                                                    for x, y, vx, vy, r, *_ in rows])
    assert np.allclose(paths + 10.0, _world_paths(world, steps, dt), atol=1e-9)
    through, _ = predict_paths(rows, None, dt, steps)
    assert through[0, -1, 0] == pytest.approx(2.0)          # straight on through the other


def _disc(x, y, vx, vy, sp=0.02, sv=0.03, **kw):
    return MovingObstacles(np.array([[x, y, vx, vy, DISC_R, sp, sv]]), **kw)


def test_guard_replaces_a_standstill_in_a_discs_way_and_keeps_it_out_of_one():
    """A disc 1.4 m ahead closing at 0.6 m/s meets a robot that stays put after
    (1.4 - 0.3 - 0.25 - 0.05 - ~0.03) / 0.6 = ~1.3 s. A 0.4 m/s base cannot outrun it and
    turns at pi/6 rad/s, but reversing while turning swings it out of the line: standing still
    is replaced by backing away, with no contact ahead; the same disc heading away leaves the
    standstill alone; with a wall right behind the robot does not reverse into it."""
    pose, vel, r_sum = np.zeros(3), np.zeros(2), ROBOT.radius + DWA.obstacle_radius
    none = np.zeros((0, 2))
    dec = guard(ROBOT, pose, vel, (0.0, 0.0), _disc(1.4, 0.0, -0.6, 0.0), none, r_sum)
    assert dec.replaced and dec.reason.startswith('emergency: escaping from moving obstacle')
    assert dec.v < 0.0 and math.isinf(dec.t_contact)
    kept = guard(ROBOT, pose, vel, (0.0, 0.0), _disc(1.4, 0.0, 0.6, 0.0), none, r_sum)
    assert not kept.replaced and (kept.v, kept.w) == (0.0, 0.0)
    wall = np.array([[-r_sum - 0.02, y] for y in np.linspace(-2, 2, 81)])
    dec = guard(ROBOT, pose, vel, (0.0, 0.0), _disc(1.4, 0.0, -0.6, 0.0), wall, r_sum)
    assert dec.v >= 0.0 and dec.t_contact < 1.5


def _escape_after(wait: int, y0: float, speed: float) -> bool:
    """Ground truth: a robot at rest at the origin stands still for ``wait`` control periods
    while a disc at (0, y0) comes straight at it at ``speed``; then some escape manoeuvre
    (to 4 s from now) keeps it clear. The simulator's world moves the disc and measures the
    distance; the disc is given the guard margin on its radius."""
    from fusion_nav.core.control.escape import escape_plans
    world = World(_grid(12.0, 12.0), moving=[MovingObstacle(6.0, 6.0 + y0, DISC_R + 0.05,
                                                            0.0, -speed)])
    for v, w, switch, v2, w2 in escape_plans(ROBOT):
        world.reset()
        sim = Simulator(world, ROBOT, LidarConfig(beams=8), initial_pose=(6.0, 6.0, 0.0))
        for p in range(int(round(4.0 / ROBOT.dt))):
            late = (p - wait) * ROBOT.dt >= switch - 1e-9
            cmd = (0.0, 0.0) if p < wait else (v2, w2) if late else (v, w)
            sim.step(cmd[0], cmd[1], ROBOT.dt)
            if sim.collisions:
                break
        if not sim.collisions:
            return True
    return False


def test_guard_hold_turns_away_that_many_periods_before_the_last_moment():
    """Standing still in the way of a disc coming head-on at 0.5 m/s: the simulator finds, for
    each distance, how many periods the robot may still stand before no escape is left. The
    guard keeps the standstill when an escape is left after its hold (one period, or three
    with ``guard_hold`` 0.9 s) and replaces it when none is."""
    pose, vel, r_sum = np.zeros(3), np.zeros(2), ROBOT.radius + DWA.obstacle_radius
    none = np.zeros((0, 2))
    speed = 0.5
    cases = {}
    for y0 in np.arange(1.0, 2.05, 0.1):
        last = -1                  # waiting longer never helps against a disc coming closer
        while last < 6 and _escape_after(last + 1, y0, speed):
            last += 1
        if last < 6:
            cases.setdefault(last, float(y0))
    assert {0, 2, 4}.issubset(cases)
    for last, y0 in cases.items():
        for hold_s, hold in ((0.3, 1), (0.9, 3)):
            moving = _disc(0.0, y0, 0.0, -speed, sp=0.0, sv=0.0, guard_hold=hold_s)
            dec = guard(ROBOT, pose, vel, (0.0, 0.0), moving, none, r_sum)
            assert dec.replaced == (last < hold), (y0, last, hold)


def _min_gap(res) -> float:
    """Least distance [m] between the robot's disc and any moving disc, ground truth."""
    mt = np.asarray(res.moving_track)
    d = np.linalg.norm(mt - res.track[:, None, :2], axis=2) - DISC_R - ROBOT.radius
    return float(d.min())


def _run(start, goal, discs, grid, tracker=None):
    from fusion_nav.core.sim.run import run_navigation
    from fusion_nav.core.sim.scenario import ScenarioSpec
    return run_navigation(grid, start, goal, preset='xq5', global_path=[start[:2], goal],
                          seed=0, scenario=ScenarioSpec(moving=tuple(discs)),
                          tracker_cfg=tracker or TrackerConfig())


def test_robot_in_a_corridor_leaves_the_line_of_a_disc_coming_head_on():
    """A 3 m corridor; the disc drives down its middle at 0.6 m/s, 1.5 times the robot's top
    speed, straight at the robot coming the other way. The robot gets out of the disc's line
    (at the moment the disc passes it, their centres are at least the two radii apart
    across the corridor) and the discs never touch (exact distances of the ground truth)."""
    grid = _grid(16.0, 3.0)
    res = _run((2.0, 1.5, 0.0), (8.0, 1.5), [MovingObstacle(9.0, 1.5, DISC_R, -0.6, 0.0)],
               grid)
    assert res.reached and res.collisions == 0
    assert _min_gap(res) > 0.0
    mt = np.asarray(res.moving_track)[:, 0]
    k = int(np.flatnonzero(mt[:, 0] <= res.track[:, 0])[0])     # the disc passes the robot
    assert abs(mt[k, 1] - res.track[k, 1]) >= DISC_R + ROBOT.radius
    assert any('emergency' in e[2] for e in res.events)


def test_robot_waits_outside_the_line_of_a_crossing_disc():
    """The disc crosses the path 2.5 m ahead at 0.5 m/s so that both would reach the
    crossing together. The robot never touches it and never stands inside the disc's line
    (the band of half-width disc + robot radius around it) while the disc comes toward it."""
    grid = _grid(12.0, 8.0)
    x0, y0, vy = 5.5, 1.2, 0.5
    res = _run((3.0, 4.0, 0.0), (10.0, 4.0), [MovingObstacle(x0, y0, DISC_R, 0.0, vy)], grid)
    assert res.reached and res.collisions == 0 and _min_gap(res) > 0.0
    mt = np.asarray(res.moving_track)[:, 0]
    band = DISC_R + ROBOT.radius
    inside = np.abs(res.track[:, 0] - mt[:, 0]) < band
    coming = (mt[:, 1] < res.track[:, 1]) & (res.track[:, 1] - mt[:, 1] < 2.0)
    still = np.abs(res.velocities[:, 0]) < 0.02
    assert not (inside & coming & still).any()
    assert (np.abs(res.track[:, 0] - x0) < band).any()       # it does cross the line


def test_escape_choice_prefers_clearance_then_the_command_then_no_turning():
    """Oracle: the documented choice among the safe escape targets, computed here from the
    plans and their contacts: for each target its best safe continuation by clearance on the
    way (up to 0.3 m) plus clearance of its end pose from the disc over 3 s more (straight
    lines here, up to 0.3 m), plus that end clearance of the target held on (within
    +-0.3 m; -0.3 m when holding it meets the disc), minus 0.05 per unit of normalised
    distance from the command, minus 0.1 per w_max of turning."""
    from fusion_nav.core.control.escape import _limit, escape_plans, escape_targets
    rng = np.random.default_rng(11)
    r_sum = ROBOT.radius + DWA.obstacle_radius
    none = np.zeros((0, 2))
    targets = escape_targets(ROBOT)
    manoeuvres = escape_plans(ROBOT)
    checked = turned_down = 0
    for k in range(400):
        if k % 2:           # anywhere around, coming at the robot driving on
            ang = rng.uniform(-math.pi, math.pi)
            d = rng.uniform(0.9, 2.0)
            x, y = d * math.cos(ang), d * math.sin(ang)
            head = math.atan2(-y, -x) + rng.normal(0.0, 0.4)
            spd = rng.uniform(0.3, 0.6)
            vel = np.array([rng.uniform(0.0, 0.4), rng.uniform(-0.3, 0.3)])
            cmd = (0.4, float(rng.uniform(-0.5, 0.5)))
        else:               # ahead, coming on along the heading of a robot backing away
            x, y = rng.uniform(0.9, 1.6), rng.uniform(-0.15, 0.15)
            head = math.pi + rng.normal(0.0, 0.1)
            spd = rng.uniform(0.3, 0.45)
            vel = np.array([-rng.uniform(0.0, 0.4), 0.0])
            cmd = (0.0, 0.0)
        moving = _disc(x, y, spd * math.cos(head), spd * math.sin(head))
        dec = guard(ROBOT, np.zeros(3), vel, cmd, moving, none, r_sum)
        if not dec.replaced or 'first contact' in dec.reason:
            continue
        first = np.concatenate(([cmd], targets))
        plans = rollout_plans(ROBOT, np.zeros(3), vel, first, manoeuvres,
                              moving.guard_horizon)
        t_hit, least = first_contacts(plans, 0.1, moving, none, ROBOT.radius, r_sum)
        # out of the disc's way at the end: standing at the last pose for 3 s more
        t_end = (plans.shape[2] - 1) * 0.1
        tau = t_end + np.arange(31) * 0.1
        cx, cy = x + moving.rows[0, 2] * tau, y + moving.rows[0, 3] * tau
        end = plans[:, :, -1, :2]
        gap = (np.hypot(end[..., 0, None] - cx, end[..., 1, None] - cy).min(axis=-1)
               - DISC_R - ROBOT.radius - moving.guard_margin)
        value = np.minimum(least, 0.3) + np.minimum(gap, 0.3)
        safe = np.isinf(t_hit[1:]).any(axis=1)
        clear = np.where(np.isinf(t_hit[1:]), value[1:], -np.inf).max(axis=1)
        j = np.arange(len(targets))             # target j held on: plan (1 + j, j)
        own = np.where(np.isinf(t_hit[1 + j, j]), np.clip(gap[1 + j, j], -0.3, 0.3), -0.3)
        score = clear + own - 0.05 * np.hypot(
            (targets[:, 0] - cmd[0]) / ROBOT.v_max, (targets[:, 1] - cmd[1]) / ROBOT.w_max) \
            - 0.1 * np.abs(targets[:, 1]) / ROBOT.w_max
        score[~safe] = -np.inf
        i = int(np.argmax(score))
        want = _limit(ROBOT, vel[:1], vel[1:], targets[i:i + 1, 0], targets[i:i + 1, 1],
                      ROBOT.dt)
        assert (dec.v, dec.w) == pytest.approx((float(want[0][0]), float(want[1][0])))
        checked += 1
        plain = clear + own - 0.05 * np.hypot(
            (targets[:, 0] - cmd[0]) / ROBOT.v_max, (targets[:, 1] - cmd[1]) / ROBOT.w_max)
        plain[~safe] = -np.inf
        turned_down += int(targets[int(np.argmax(plain)), 1] != targets[i, 1])
    assert checked >= 10 and turned_down >= 1


def _end_pose_gap(commands, disc_x: float, speed: float) -> float:
    """Ground truth: a robot at the origin at 0.2 m/s drives ``commands`` (one (v, w) per
    control period, 4 s) while a disc comes up behind it at ``speed``; then it stands where it
    ended. Least distance [m] of the disc's edge from that pose over the next 3 s, less the
    robot radius and the guard margin."""
    world = World(_grid(40.0, 40.0), moving=[MovingObstacle(20.0 + disc_x, 20.0, DISC_R,
                                                            speed, 0.0)])
    sim = Simulator(world, ROBOT, LidarConfig(beams=8), initial_pose=(20.0, 20.0, 0.0))
    sim._vel = np.array([0.2, 0.0])
    for v, w in commands:
        sim.step(v, w, ROBOT.dt)
    end = sim.pose[:2].copy()
    gaps = []
    for _ in range(30):
        world.advance(0.1)
        gaps.append(float(np.hypot(*(world.moving[0, :2] - end))))
    return min(gaps) - DISC_R - ROBOT.radius - 0.05


def test_guard_escapes_out_of_the_line_of_a_faster_disc_from_behind():
    """A disc 1.2 m behind at 0.5 m/s, faster than the robot, and a command to stop: every
    escape straight ahead ends in the disc's way, where it catches the robot soon after
    (ground truth), so the guard turns out of its line: held with the guard hold, then turning
    for TURN_TIME and straight on, the chosen side ends clear of the disc."""
    from fusion_nav.core.control.escape import TURN_TIME
    r_sum = ROBOT.radius + DWA.obstacle_radius
    moving = _disc(-1.2, 0.0, 0.5, 0.0, guard_hold=0.9)
    dec = guard(ROBOT, np.zeros(3), np.array([0.2, 0.0]), (0.0, 0.0), moving, np.zeros((0, 2)),
                r_sum)
    n = int(round(4.0 / ROBOT.dt))
    ahead = [(ROBOT.v_max, 0.0)] * n
    assert _end_pose_gap(ahead, -1.2, 0.5) < 0.0
    assert dec.replaced and dec.reason.startswith('emergency: escaping') and dec.v > 0.0
    assert abs(dec.w) > 0.0
    turn = math.copysign(ROBOT.w_max, dec.w)
    k = 3 + int(round(TURN_TIME / ROBOT.dt))
    side = [(ROBOT.v_max, turn)] * k + [(ROBOT.v_max, 0.0)] * (n - k)
    assert _end_pose_gap(side, -1.2, 0.5) > 0.0


def test_guard_leaves_the_line_of_a_disc_it_backs_away_from():
    """Open ground; the robot, backing away at full speed, has a disc 0.7 m in front of it
    coming on along its heading at 0.39 m/s, just slower than the robot's top speed, and the
    controller asks to stop each period. Backing straight on stays safe period after period
    and never ends the chase; the guard must turn out of the disc's line instead. Ground
    truth from the simulator, each period's guard fed the disc's true state: within 6 s the
    robot's centre is the two radii off the disc's line, with no contact and less than 2.5 m
    backed along the line."""
    r_sum = ROBOT.radius + DWA.obstacle_radius
    x0, y0, speed = 20.0, 20.0, 0.39
    world = World(_grid(40.0, 40.0), moving=[MovingObstacle(
        x0, y0 + 0.7 + DISC_R + ROBOT.radius, DISC_R, 0.0, -speed)])
    sim = Simulator(world, ROBOT, LidarConfig(beams=8), initial_pose=(x0, y0, math.pi / 2))
    sim._vel = np.array([-ROBOT.v_max, 0.0])
    out_at = None
    for k in range(int(round(10.0 / ROBOT.dt))):
        d = world.moving[0]
        moving = _disc(d[0], d[1], d[3], d[4], guard_hold=0.9)
        dec = guard(ROBOT, sim.pose, sim.velocity, (0.0, 0.0), moving, np.zeros((0, 2)), r_sum)
        sim.step(dec.v, dec.w, ROBOT.dt)
        assert sim.collisions == 0, k
        if out_at is None and abs(sim.pose[0] - x0) >= DISC_R + ROBOT.radius:
            out_at = (k + 1) * ROBOT.dt
            backed = y0 - sim.pose[1]
    assert out_at is not None and out_at <= 6.0
    assert backed < 2.5


@pytest.mark.parametrize('hold, horizon', [(0.9, 4.0), (0.0, 4.0), (6.0, 4.0), (0.9, 2.5)])
def test_guard_span_covers_every_prediction_the_guard_reads(hold, horizon):
    """The supervisor predicts the discs only as far as ``guard_span`` when no timed way may
    be planned: the guard, rolling out a command that is not safe (every escape checked, the
    end clearance included), never asks for a later time. Recorded here from the guard's own
    calls."""
    asked = []

    class Recording(MovingObstacles):
        def centres(self, tau):
            asked.append(float(np.max(tau)))
            return super().centres(tau)
    rows = np.array([[1.2, 0.0, -0.5, 0.0, DISC_R, 0.02, 0.03],
                     [0.0, 1.5, 0.0, -0.4, DISC_R, 0.02, 0.03]])
    moving = Recording(rows, guard_horizon=horizon, guard_hold=hold, guard_margin=0.05)
    dec = guard(ROBOT, np.zeros(3), np.zeros(2), (0.3, 0.0), moving, np.zeros((0, 2)),
                ROBOT.radius + DWA.obstacle_radius)
    assert dec.replaced and asked
    span = guard_span(horizon, hold, ROBOT.dt)
    assert max(asked) <= span + 1e-9
    assert max(asked) >= span - 0.25 - 1e-9                 # and it is not far beyond


def test_a_disc_beside_a_wall_does_not_bounce_off_its_own_returns():
    """A disc runs south along a wall, its edge 0.05 m off it. The scan points of its own
    face nearest the wall were taken for the wall's (within the tracker's static tolerance
    of its cells), so they are among the static points, here 3 mm outside the disc's
    estimated edge. Oracle: the simulator's world moving the same disc past the same wall (it
    never touches it, so it goes straight on). The prediction with ``bounce_distance`` is the
    world's; one that bounced off those points would turn round at once. A wall point kept
    among the static points still counts: a disc heading for it bounces as in the world."""
    from fusion_nav.core.navigation.supervisor import OWN_SURFACE, bounce_distance
    from fusion_nav.core.navigation.tracker import ObstacleTracker
    data = np.array(_grid(6.0, 6.0, res=0.05).data)
    data[:, int(round(2.95 / 0.05)):] = 100                 # the wall: x >= 2.95
    grid = GridMap(data, 0.05)
    trk = ObstacleTracker()
    trk.set_map(grid)
    x0, y0, v = 2.95 - 0.05 - DISC_R, 4.0, -0.4
    rows = np.array([[x0, y0, 0.0, v, DISC_R, 0.0, 0.0]])
    a = np.radians(np.arange(-80.0, -19.0, 5.0))           # its south-east face
    own = np.column_stack((x0 + (DISC_R + 0.003) * np.cos(a), y0 + (DISC_R + 0.003) * np.sin(a)))
    assert np.hypot(*(own - (x0, y0)).T).max() < DISC_R + OWN_SURFACE
    face = np.column_stack((np.full(40, 2.95), np.linspace(0.5, 5.5, 40)))
    world = World(grid, moving=[MovingObstacle(x0, y0, DISC_R, 0.0, v)])
    truth = _world_paths(world, 30)
    assert truth[0, -1, 1] < y0 - 1.1                      # it goes on south
    static = np.vstack((own, face))
    paths, _ = predict_paths(rows, bounce_distance(trk.map_distance, static, rows, 3.0), 0.1, 30)
    assert np.allclose(paths, truth, atol=1e-9)
    # the wall's own points still turn a disc that runs into them
    at_wall = np.array([[2.95 - 0.6, y0, 0.5, 0.0, DISC_R, 0.0, 0.0]])
    x, y, vx, vy, r = at_wall[0, :5]
    world = World(grid, moving=[MovingObstacle(x, y, r, vx, vy)])
    truth = _world_paths(world, 30)
    no_map = lambda p: np.full(len(p), np.inf)              # noqa: E731  the points only
    paths, _ = predict_paths(at_wall, bounce_distance(no_map, face, at_wall, 3.0), 0.1, 30)
    assert np.allclose(paths, truth, atol=0.05)
    assert paths[0, -1, 0] < x                             # turned round at the wall
