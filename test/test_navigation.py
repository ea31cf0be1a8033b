"""Plan + fusion controller + simulator, end to end, with the default parameters."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from fusion_nav.core.control.presets import load_preset
from fusion_nav.core.errors import ConfigError, InvalidEndpointError
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.maps.map_io import load_map
from fusion_nav.core.sim.run import run_navigation
from fusion_nav.core.sim.world import BoxObstacle, MovingObstacle, World

MAPS = Path(__file__).resolve().parents[1] / 'maps'


def room(w_m=14.0, h_m=8.0, res=0.1, origin=(-2.0, -4.0, 0.0)):
    w, h = round(w_m / res), round(h_m / res)
    data = np.zeros((h, w), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    return GridMap(data, res, origin)


def assert_drove_the_plan(r) -> None:
    """Physics and the plan: the robot cannot beat v_max, drove the planned route (within
    10 %; measured 0.3-2.4 %), and lost little time (measured: 1-2.5 % above length / v_max)."""
    v_max = load_preset('xq5')[0].v_max
    assert abs(r.length_m - r.planned_length_m) <= 0.1 * r.planned_length_m
    assert r.length_m / v_max <= r.travel_time_s <= 1.3 * r.length_m / v_max


@pytest.mark.parametrize('name, goal', [('dwa_map1', (10.0, 8.0)), ('dwa_map2', (10.0, 4.0))])
def test_reaches_the_goal_on_the_dwa_maps(name, goal):
    r = run_navigation(load_map(MAPS / f'{name}.yaml'), (0.0, 0.0, 0.0), goal)
    assert r.reached and r.collisions == 0, r.reason
    assert math.dist(r.track[-1, :2], goal) <= 0.25 + 1e-9
    assert r.min_clearance_m > 0.0
    assert_drove_the_plan(r)


def test_reaches_the_goal_on_the_paper_map():
    r = run_navigation(load_map(MAPS / 'paper_30x30.yaml'), (5.0, 2.0, math.pi / 2), (23.0, 25.0))
    assert r.reached and r.collisions == 0, r.reason
    assert_drove_the_plan(r)
    d = json.loads(json.dumps(r.to_dict(arrays=True)))
    assert d['reached'] is True and len(d['track']) == len(r.track)
    np.testing.assert_allclose(d['track'][-1], r.track[-1])


def test_unknown_obstacle_on_the_path_is_avoided():
    grid = room()
    box = BoxObstacle(4.5, -0.4, 5.5, 0.4)               # squarely on the straight path
    r = run_navigation(grid, (0.0, 0.0, 0.0), (10.0, 0.0), obstacles=[box])
    assert r.reached and r.collisions == 0, r.reason
    d = World(grid, boxes=[box]).distance(r.track[:, :2])
    assert d.min() > 0.25                                 # the robot's radius
    assert np.abs(r.track[:, 1]).max() > 0.5              # it went around


def test_random_unknown_obstacles_are_deterministic_per_seed():
    grid = room()
    a = run_navigation(grid, (0.0, 0.0, 0.0), (10.0, 0.0), obstacles=2, seed=3, timeout_s=40.0)
    b = run_navigation(grid, (0.0, 0.0, 0.0), (10.0, 0.0), obstacles=2, seed=3, timeout_s=40.0)
    c = run_navigation(grid, (0.0, 0.0, 0.0), (10.0, 0.0), obstacles=2, seed=4, timeout_s=1.0)
    np.testing.assert_array_equal(a.track, b.track)
    assert a.obstacles == b.obstacles and a.obstacles != c.obstacles
    assert len(a.obstacles['boxes']) == 2


@pytest.mark.parametrize('x0, speed', [(4.0, 0.2), (6.0, 0.2), (4.0, 0.3), (6.0, 0.3)])
def test_moving_obstacle_crossing_the_path_causes_no_collision(x0, speed):
    """A disc crossing the straight path ahead of the robot. (The DWA takes scan points as
    static, so a disc timed to cut in from the side exactly as the robot passes can still
    hit it; these crossings start 1.5 m off the path.)"""
    grid = room()
    mover = MovingObstacle(x0, 1.5, 0.3, 0.0, -speed)
    r = run_navigation(grid, (0.0, 0.0, 0.0), (10.0, 0.0), moving=[mover], preset='paper')
    assert r.reached and r.collisions == 0, r.reason
    assert r.moving_track[-1, 0, 1] < -0.5                 # it did cross the path
    gap = np.hypot(*(r.moving_track[:, 0, :] - r.track[:, :2]).T)
    assert 0.55 < gap.min() < 1.6                         # close, yet never touching (0.25 + 0.3)


def test_goal_behind_an_unknown_wall_stops_short_without_collision():
    planner_map = room()
    data = np.array(planner_map.data)
    res, (ox, _, _) = planner_map.resolution, planner_map.origin
    col = round((7.0 - ox) / res)
    data[:, col:col + 2] = 100                           # a wall the planner does not know
    truth = planner_map.with_data(data)
    r = run_navigation(planner_map, (0.0, 0.0, 0.0), (10.0, 0.0), world_grid=truth,
                       timeout_s=150.0)
    assert not r.reached and r.collisions == 0
    assert r.track[:, 0].max() < 7.0 - 0.25
    assert r.min_clearance_m > 0.0
    # blocked -> replans on the sensed wall find no path (or the recovery ladder runs out):
    # the goal is given up with the reason, the robot at rest
    assert r.status == 'failed' and r.replans >= 1
    assert 'replans failed in a row: no path' in r.reason or 'gave up after' in r.reason
    assert r.travel_time_s < 150.0 and np.abs(r.velocities[-1]).max() < 1e-9


def test_goal_inside_a_known_obstacle_is_rejected():
    grid = load_map(MAPS / 'dwa_map1.yaml')
    with pytest.raises((InvalidEndpointError, ConfigError), match='goal'):
        run_navigation(grid, (0.0, 0.0, 0.0), (4.0, 3.5))   # inside a square


def test_noisy_lidar_runs_are_deterministic_per_seed():
    from fusion_nav.core.sim.lidar import LidarConfig
    grid = load_map(MAPS / 'dwa_map1.yaml')
    cfg = LidarConfig(noise_std=0.03)
    a = run_navigation(grid, (0.0, 0.0, 0.0), (10.0, 8.0), lidar_cfg=cfg, seed=4)
    b = run_navigation(grid, (0.0, 0.0, 0.0), (10.0, 8.0), lidar_cfg=cfg, seed=4)
    c = run_navigation(grid, (0.0, 0.0, 0.0), (10.0, 8.0), lidar_cfg=cfg, seed=5, timeout_s=5.0)
    np.testing.assert_array_equal(a.track, b.track)
    assert not np.array_equal(a.track[:len(c.track)], c.track)   # other noise, other drive
    assert a.reached and a.collisions == 0
