"""Lidar ray casting: exact ranges against cells and shapes, limits, noise."""
import math

import numpy as np
import pytest

from fusion_nav.core.errors import ConfigError
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.sim.lidar import Lidar, LidarConfig, cast_rays
from fusion_nav.core.sim.world import BoxObstacle, CircleObstacle, MovingObstacle, World


def walled(x_wall_col=60):
    data = np.zeros((60, 100), np.int8)
    data[:, x_wall_col] = 100                         # wall face at x = -1 + 0.1 * col
    return GridMap(data, 0.1, (-1.0, -3.0, 0.0))


def test_config_validation():
    for kwargs, field in [({'beams': 0}, 'beams'),
                          ({'range_min': 2.0, 'range_max': 1.0}, 'range_max'),
                          ({'noise_std': -0.1}, 'noise_std'), ({'rate_hz': 0.0}, 'rate_hz'),
                          ({'range_max': float('inf')}, 'range_max')]:
        with pytest.raises(ConfigError, match=field):
            LidarConfig(**kwargs)
    cfg = LidarConfig()
    assert cfg.beams == 360 and cfg.range_min == 0.15 and cfg.range_max == 12.0
    assert cfg.rate_hz == 10.0 and cfg.angle_min == -math.pi
    assert math.isclose(cfg.increment, math.radians(1.0))


def test_wall_range_is_exact_at_any_angle():
    w = World(walled(), bounds_are_walls=False)
    angles = np.radians([0.0, 30.0, -25.0, 60.0])
    r = cast_rays(w, (0.0, 0.0), angles, 12.0)
    # wall face at x = 5.0: range = 5 / cos(angle); 60 deg leaves the map (y > 3) first
    np.testing.assert_allclose(r[:3], 5.0 / np.cos(angles[:3]), atol=1e-9)
    assert np.isinf(r[3])


def test_map_edge_is_a_wall_when_asked():
    w = World(walled(), bounds_are_walls=True)
    r = cast_rays(w, (0.0, 0.5), np.array([math.pi, math.pi / 2]), 12.0)
    np.testing.assert_allclose(r, [1.0, 2.5], atol=1e-9)


def test_circle_and_box_ranges_are_exact():
    grid = GridMap(np.zeros((60, 100), np.int8), 0.1, (-1.0, -3.0, 0.0))
    w = World(grid, circles=[CircleObstacle(3.0, 0.0, 0.5)],
              boxes=[BoxObstacle(-0.5, 1.0, 0.5, 2.0)],
              moving=[MovingObstacle(0.0, -2.0, 0.25, 0.0, 0.0)], bounds_are_walls=False)
    a = math.atan2(0.3, 3.0)
    r = cast_rays(w, (0.0, 0.0), np.array([0.0, math.pi / 2, -math.pi / 2, a, math.pi]), 12.0)
    d = math.hypot(3.0, 0.3)
    # ray at angle a: foot of the centre at distance d*cos(beta) with beta the offset angle
    beta = a
    t_circle = 3.0 * math.cos(beta) - math.sqrt(0.25 - (3.0 * math.sin(beta)) ** 2)
    np.testing.assert_allclose(r[:4], [2.5, 1.0, 1.75, t_circle], atol=1e-9)
    assert np.isinf(r[4]) and d > 0
    assert cast_rays(w, (0.0, 1.5), np.array([0.3]), 12.0)[0] == 0.0     # inside the box
    assert np.isinf(cast_rays(w, (0.0, 0.0), np.array([0.0]), 2.0)[0])   # beyond max range


def test_scan_limits_and_layout():
    w = World(walled(), bounds_are_walls=False)
    lidar = Lidar(LidarConfig(beams=4, range_max=6.0))     # beams at -180, -90, 0, 90 deg
    r = lidar.scan(w, (0.0, 0.0, 0.0))
    assert r.shape == (4,)
    assert np.isinf(r[0]) and r[0] > 0 and np.isinf(r[1]) and math.isclose(r[2], 5.0) \
        and np.isinf(r[3])
    # rotate the robot: the wall is now seen by beam index 1 (-90 deg)
    r = lidar.scan(w, (0.0, 0.0, math.pi / 2))
    assert math.isclose(r[1], 5.0)
    near = Lidar(LidarConfig(beams=4, range_min=0.5)).scan(w, (4.8, 0.0, 0.0))
    assert near[2] == -np.inf                                # closer than range_min
    short = Lidar(LidarConfig(beams=4, range_max=4.0)).scan(w, (0.0, 0.0, 0.0))
    assert np.isinf(short).all() and (short > 0).all()


def test_noise_is_seeded_and_deterministic():
    w = World(walled(), bounds_are_walls=False)
    cfg = LidarConfig(beams=90, noise_std=0.02, angle_min=-math.pi / 4,
                      angle_increment=math.radians(1))
    a, b = Lidar(cfg, seed=3), Lidar(cfg, seed=3)
    ra1, ra2 = a.scan(w, (0, 0, 0)), a.scan(w, (0, 0, 0))
    np.testing.assert_array_equal(ra1, b.scan(w, (0, 0, 0)))
    np.testing.assert_array_equal(ra2, b.scan(w, (0, 0, 0)))
    assert not np.array_equal(ra1, ra2)
    clean = Lidar(LidarConfig(beams=90, angle_min=-math.pi / 4,
                              angle_increment=math.radians(1))).scan(w, (0, 0, 0))
    fin = np.isfinite(clean)
    err = ra1[fin] - clean[fin]
    assert 0.01 < err.std() < 0.03 and abs(err.mean()) < 0.01
    other = Lidar(cfg, seed=4).scan(w, (0, 0, 0))
    assert not np.array_equal(ra1, other)


def test_compiled_shape_intersections_match_the_numpy_reference():
    from fusion_nav.core.sim.lidar import ray_boxes, ray_circles
    rng = np.random.default_rng(0)
    grid = GridMap(np.zeros((100, 100), np.int8), 0.1, (-5.0, -5.0, 0.0))
    circles = [CircleObstacle(*rng.uniform(-4, 4, 2), rng.uniform(0.1, 0.8)) for _ in range(5)]
    boxes = [BoxObstacle.square(*rng.uniform(-4, 4, 2), rng.uniform(0.2, 1.0)) for _ in range(5)]
    w = World(grid, circles=circles, boxes=boxes, bounds_are_walls=False)
    angles = np.linspace(-math.pi, math.pi, 720, endpoint=False)
    for origin in rng.uniform(-4, 4, (20, 2)):
        ref = np.minimum(ray_circles(origin, np.cos(angles), np.sin(angles), w.circle_array),
                         ray_boxes(origin, np.cos(angles), np.sin(angles), w.box_array))
        ref[ref > 12.0] = np.inf
        np.testing.assert_allclose(cast_rays(w, origin, angles, 12.0), ref, rtol=1e-12, atol=1e-12)
