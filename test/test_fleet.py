"""Several robots in one world (ROS-free): lidar sees the other robots, robot–robot contacts
count for both, the fleet scenario is validated, two robots swap places."""
import json
import math
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from fusion_nav.core.control.robot import RobotConfig
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.sim.fleet import FleetSimulator
from fusion_nav.core.sim.fleet_run import run_fleet
from fusion_nav.core.sim.fleet_scenario import (
    build_fleet,
    exchange_positions,
    load_fleet_file,
    validate_fleet,
)
from fusion_nav.core.sim.lidar import LidarConfig
from fusion_nav.core.sim.simulator import Simulator
from fusion_nav.core.sim.world import MovingObstacle, ScenarioError, World

ROOT = Path(__file__).resolve().parents[1]
ROBOT = RobotConfig(radius=0.25)
LIDAR = LidarConfig(beams=720, range_min=0.05, range_max=6.0)


def empty_world(**kw):
    grid = GridMap(np.zeros((200, 200), np.int8), 0.1, (0.0, 0.0, 0.0))   # 20 m x 20 m
    return World(grid, **kw)


def ray_disc(o, angles, c, r):
    """Reference: smallest t >= 0 with |o + t u - c| = r for each beam direction u, else inf."""
    out = np.full(len(angles), np.inf)
    for k, a in enumerate(angles):
        u = np.array([math.cos(a), math.sin(a)])
        f = np.asarray(o) - np.asarray(c)
        b, cc = 2 * u @ f, f @ f - r * r        # t^2 + b t + cc = 0
        disc = b * b - 4 * cc
        if disc >= 0:
            roots = [t for t in ((-b - math.sqrt(disc)) / 2, (-b + math.sqrt(disc)) / 2) if t >= 0]
            if roots:
                out[k] = min(roots)
    return out


def test_each_lidar_sees_the_other_robot_at_its_current_pose():
    poses = [(8.0, 10.0, 0.3), (10.1, 10.6, 2.0)]
    fleet = FleetSimulator(empty_world(), ROBOT, poses, LIDAR)
    for _ in range(5):                                   # robot 2 drives off; robot 1 stands
        fleet.step([(0.0, 0.0), (0.5, 0.4)], 0.1)
    a, b = fleet.sims
    assert np.allclose(a.pose, poses[0]) and not np.allclose(b.pose, poses[1])
    for me, other in ((a, b), (b, a)):
        angles = LIDAR.angles + me.pose[2]
        want = ray_disc(me.pose[:2], angles, other.pose[:2], other.robot.radius)
        want[want > LIDAR.range_max] = np.inf           # the walls are farther than range_max
        got = me.scan()
        hit = np.isfinite(want)
        assert hit.sum() > 10                           # the other disc spans many beams
        assert np.array_equal(np.isfinite(got), hit)
        assert np.allclose(got[hit], want[hit], atol=1e-9)


def test_one_robot_fleet_is_the_simulator():
    moving = [MovingObstacle(6.0, 6.0, 0.3, 0.2, -0.1)]
    sim = Simulator(empty_world(moving=moving), ROBOT, LIDAR, seed=3, initial_pose=(5, 5, 0))
    fleet = FleetSimulator(empty_world(moving=moving), ROBOT, [(5, 5, 0)], LIDAR, seed=3)
    rng = np.random.default_rng(0)
    for _ in range(100):
        v, w = rng.uniform(-1, 1, 2)
        sim.step(v, w, 0.1)
        fleet.step([(v, w)], 0.1)
        assert np.array_equal(sim.pose, fleet.sims[0].pose)
        assert sim.collisions == fleet.sims[0].collisions
    assert np.array_equal(sim.scan(), fleet.sims[0].scan())


@pytest.mark.parametrize('both_drive', [True, False])
def test_contact_between_robots_counts_for_both_and_discs_do_not_overlap(both_drive):
    fleet = FleetSimulator(empty_world(), ROBOT, [(8.0, 10.0, 0.0), (9.5, 10.0, math.pi)])
    closest = np.inf
    for _ in range(60):
        fleet.step([(0.5, 0.0), (0.5 if both_drive else 0.0, 0.0)], 0.1)
        a, b = (s.pose[:2] for s in fleet.sims)
        closest = min(closest, float(np.hypot(*(a - b))))
    assert [s.collisions for s in fleet.sims] == [1, 1]
    assert 2 * ROBOT.radius - 1e-6 <= closest < 2 * ROBOT.radius + 0.05
    assert all(s.min_clearance < 0.05 for s in fleet.sims)


def test_robots_apart_do_not_touch():
    fleet = FleetSimulator(empty_world(), ROBOT, [(8.0, 10.0, 0.0), (8.0, 12.0, 0.0)])
    for _ in range(40):
        fleet.step([(0.5, 0.0), (0.5, 0.0)], 0.1)
    assert [s.collisions for s in fleet.sims] == [0, 0]
    assert all(math.isclose(s.min_clearance, 2.0 - 2 * ROBOT.radius, abs_tol=1e-9)
               for s in fleet.sims)


ROOM = GridMap(np.pad(np.zeros((196, 196), np.int8), 2, constant_values=100), 0.05,
               (0.0, 0.0, 0.0))                        # 10 m x 10 m, 0.1 m walls


@pytest.mark.parametrize('starts, goals, robots, match', [
    ([(2, 2, 0), (2.3, 2, 0)], [(8, 8), (8, 2)], None, 'robots 1 and 2 start overlapping'),
    ([(2, 2, 0), (4, 2, 0)], [(8, 8), (8.2, 8.1)], None, 'robots 1 and 2 goal overlapping'),
    ([(2, 2, 0), (0.2, 5, 0)], [(8, 8), (8, 2)], None, r'start of robot 2 \(0.2, 5\) is inside'),
    ([(2, 2, 0), (4, 2, 0)], [(8, 8), (12, 2)], None, r'goal of robot 2 \(12, 2\) is off'),
    ([(2, 2, 0)], [(8, 8)], 0, 'robots must be an integer in 1..16, got 0'),
    ([(2, 2, 0), (4, 2, 0)], [(8, 8), (8, 2)], 3, 'robots = 3 needs 3 starts, got 2'),
    ([(2, 2, 0), (4, 2, 0)], [(8, 8)], None, 'robots = 2 needs 2 goals, got 1'),
    ([(2, 2, 0), (4, 'x', 0)], [(8, 8), (8, 2)], None, r'start\[2\] must be 3 finite'),
])
def test_fleet_scenario_validation(starts, goals, robots, match):
    with pytest.raises(ScenarioError, match=match):
        validate_fleet(ROOM, starts, goals, 0.25, robots)


def test_fleet_random_obstacles_must_leave_every_robot_clear():
    from fusion_nav.core.sim.scenario import ScenarioSpec
    spec = ScenarioSpec(obstacles=[(5.0, 5.0, 0.6)])       # a known disc on robot 2's start
    scen = build_fleet(ROOM, [(2, 2, 0), (8, 8, 0)], [(8, 2), (2, 8)], spec, 0, 0.25)
    assert len(scen.world.circles) == 1
    validate_fleet(ROOM, scen.starts, scen.goals, 0.25, world=scen.world)
    with pytest.raises(ScenarioError, match='robot 2'):
        validate_fleet(ROOM, [(2, 2, 0), (5.0, 5.5, 0)], [(8, 2), (2, 8)], 0.25,
                       world=scen.world)


@pytest.mark.parametrize('n', [2, 3, 4])
def test_exchange_on_a_circle_sends_each_robot_to_the_opposite_point(n):
    starts, goals = exchange_positions(ROOM, n, 'circle', seed=5)
    c = np.array([5.0, 5.0])
    radii = np.hypot(*(starts[:, :2] - c).T)
    assert np.allclose(radii, radii[0]) and 3.8 <= radii[0] <= 4.0
    assert np.allclose(goals, 2 * c - starts[:, :2])                     # point reflection
    heading = np.stack([np.cos(starts[:, 2]), np.sin(starts[:, 2])], axis=1)
    assert np.allclose(heading, (c - starts[:, :2]) / radii[:, None])    # facing the centre
    validate_fleet(ROOM, starts, goals, 0.25)
    other, _ = exchange_positions(ROOM, n, 'circle', seed=6)
    assert not np.allclose(other, starts)


@pytest.mark.parametrize('seed', [1, 25])
def test_two_robots_swap_in_a_room_without_contact(seed):
    """Seed 25 meets head-on on the room's centre line: each robot is the other's oncoming
    disc, and neither may wait for the other to pass."""
    starts, goals = exchange_positions(ROOM, 2, 'circle', seed=seed)
    res = run_fleet(ROOM, starts, goals, seed=seed)
    assert res.success, [(r.status, r.collisions) for r in res.robots]
    for r, g in zip(res.robots, goals):
        assert np.hypot(*(r.track[-1, :2] - g)) < 0.5
    n = min(len(r.track) for r in res.robots)           # same sub-steps while both drive
    gap = np.hypot(*(res.robots[0].track[:n, :2] - res.robots[1].track[:n, :2]).T)
    assert gap.min() > 2 * 0.25                          # the discs never met
    d = res.to_dict()
    assert d['total']['reached'] == 2 and d['total']['collisions'] == 0
    assert len(d['per_robot']) == 2 and json.dumps(d)


def sim_cli(*args):
    return subprocess.run([sys.executable, '-m', 'fusion_nav', 'sim', *args], cwd=ROOT,
                          env=os.environ.copy(), capture_output=True, text=True, timeout=300)


ROOM_MAP = str(ROOT / 'maps' / 'room_10x10.yaml')


@pytest.mark.parametrize('args', [
    ['--robots', '0', '--exchange', 'circle'],
    ['--robots', '2', '--start', '2', '2', '0', '--start', '2.2', '2', '0', '--goal', '8', '8',
     '--goal', '8', '2'],
    ['--robots', '2', '--start', '2', '2', '0', '--goal', '8', '8'],
    ['--robots', '2', '--start', '0.1', '2', '0', '--start', '4', '4', '0', '--goal', '8', '8',
     '--goal', '8', '2'],
    ['--robots', '3', '--exchange', 'corridor'],
    ['--exchange', 'circle'],
    ['--robots', '2', '--scenario', 'no/such/file.yaml'],
])
def test_cli_bad_fleet_input_exits_2_with_one_line(args):
    p = sim_cli('--map', ROOM_MAP, *args)
    assert p.returncode == 2, p.stdout + p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('fusion_nav sim: error: '), p.stderr


def test_cli_scenario_file_runs_every_robot(tmp_path):
    f = tmp_path / 'swap.yaml'
    f.write_text('robots:\n  - {start: [2.0, 5.0, 0.0], goal: [8.0, 5.5]}\n'
                 '  - {start: [8.0, 5.0, 3.14], goal: [2.0, 4.5]}\n')
    doc = load_fleet_file(f)
    assert doc['starts'].shape == (2, 3) and doc['goals'].tolist() == [[8, 5.5], [2, 4.5]]
    p = sim_cli('--map', ROOM_MAP, '--scenario', str(f), '--json')
    d = json.loads(p.stdout)
    assert p.returncode == (0 if d['total']['success'] else 1), p.stderr
    assert [r['goal'] for r in d['per_robot']] == [[8.0, 5.5], [2.0, 4.5]]
    assert d['total']['robots'] == 2
