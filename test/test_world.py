"""The simulated world: obstacle specs, exact distances, moving obstacles, rasterising."""
import math

import numpy as np
import pytest

from fusion_nav.core.errors import ConfigError
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.sim.world import (
    BoxObstacle,
    CircleObstacle,
    MovingObstacle,
    PassageCheck,
    World,
    as_specs,
    random_moving_obstacles,
    random_obstacles_on_path,
    start_goal_connected,
)


def open_grid(w=100, h=60, res=0.1, origin=(-1.0, -3.0, 0.0)):
    return GridMap(np.zeros((h, w), np.int8), res, origin)


def test_specs_are_validated():
    with pytest.raises(ConfigError, match='CircleObstacle.r'):
        CircleObstacle(0.0, 0.0, 0.0)
    with pytest.raises(ConfigError, match='xmax'):
        BoxObstacle(1.0, 0.0, 0.5, 1.0)
    with pytest.raises(ConfigError, match='MovingObstacle.vx'):
        MovingObstacle(0.0, 0.0, 0.2, float('nan'), 0.0)
    with pytest.raises(ConfigError, match='3 numbers'):
        as_specs([(1.0, 2.0)], 'circle')
    assert as_specs([(1, 2, 3, 4)], 'box') == [BoxObstacle(1.0, 2.0, 3.0, 4.0)]
    with pytest.raises(ConfigError):
        World(open_grid(), circles=[(1.0, 1.0, 0.5)])      # tuples must go through as_specs


def test_distance_to_cells_is_exact():
    data = np.zeros((60, 100), np.int8)
    data[30, 50] = 100                       # the square [4.0, 4.1] x [0.0, 0.1]
    w = World(GridMap(data, 0.1, (-1.0, -3.0, 0.0)), bounds_are_walls=False)
    pts = np.array([[3.5, 0.05], [4.05, 0.6], [4.4, 0.5], [4.05, 0.05]])
    np.testing.assert_allclose(w.distance(pts), [0.5, 0.5, 0.5, 0.0], atol=1e-12)


def test_distance_to_shapes_and_bounds():
    w = World(open_grid(), circles=[CircleObstacle(2.0, 0.0, 0.5)],
              boxes=[BoxObstacle(0.0, 1.0, 1.0, 2.0)])
    pts = np.array([[1.0, 0.0], [0.5, 0.5], [2.0, 0.2], [8.9, -2.0]])
    # (8.9, -2): map spans x in [-1, 9], y in [-3, 3]; nearest is the right edge at 0.1
    np.testing.assert_allclose(w.distance(pts), [0.5, 0.5, 0.0, 0.1], atol=1e-12)
    no_walls = World(open_grid(), bounds_are_walls=False)
    assert np.isinf(no_walls.distance([[0.0, 0.0]])).all()


def test_moving_obstacle_moves_and_bounces_off_a_wall():
    data = np.zeros((60, 100), np.int8)
    data[:, 60] = 100                        # wall x in [5.0, 5.1]
    w = World(GridMap(data, 0.1, (-1.0, -3.0, 0.0)),
              moving=[MovingObstacle(4.0, 0.0, 0.3, 1.0, 0.5)])
    w.advance(0.5)
    np.testing.assert_allclose(w.moving_circles()[0], [4.5, 0.25, 0.3])
    for _ in range(40):
        w.advance(0.05)
        assert w.grid_distance(w.moving[:, :2])[0] >= 0.3
    assert w.moving[0, 3] < 0.0 and w.moving[0, 0] < 4.8     # came back in x
    assert w.moving[0, 4] > 0.0                              # y velocity unchanged
    w.reset()
    np.testing.assert_allclose(w.moving[0], [4.0, 0.0, 0.3, 1.0, 0.5])
    assert w.time == 0.0


def test_moving_discs_collide_head_on_and_both_turn_back():
    """Head on, each disc bounces off the other as off a wall: both velocities reverse, the
    speeds kept, and the discs never pass through each other."""
    w = World(open_grid(), moving=[MovingObstacle(2.0, 0.0, 0.3, 0.5, 0.0),
                                   MovingObstacle(4.0, 0.0, 0.3, -0.3, 0.0)])
    gaps = []
    for _ in range(60):                      # 3 s; they meet after (2 - 0.6) / 0.8 = 1.75 s
        w.advance(0.05)
        gaps.append(w.moving[1, 0] - w.moving[0, 0])
    np.testing.assert_allclose(w.moving[:, 3:5], [[-0.5, 0.0], [0.3, 0.0]], atol=1e-12)
    assert min(gaps) >= 0.6 - 0.8 * 0.05     # at most one step's approach into each other
    assert w.moving[0, 0] < w.moving[1, 0]   # left stays left
    np.testing.assert_allclose(w.moving[:, 1], 0.0)


def test_a_disc_running_into_a_still_one_bounces_off_it_as_off_a_wall():
    """A glancing hit on a disc standing still: the mover's velocity is mirrored at the line
    of centres at contact (tangential part kept, normal part reversed); the still one, not
    heading toward it, stays still."""
    a = MovingObstacle(-1.0, 0.2, 0.3, 0.6, 0.0)
    b = MovingObstacle(0.0, -0.1, 0.2, 0.0, 0.0)
    w = World(open_grid(), moving=[a, b])
    v0, contact = np.array([0.6, 0.0]), None
    for _ in range(80):
        before = w.moving[:, :2].copy()
        w.advance(0.025)
        if contact is None and w.moving[0, 4] != 0.0:
            contact = before[1] - (before[0] + v0 * 0.025)   # the overlap the step would make
            assert np.linalg.norm(contact) < 0.5 <= np.linalg.norm(before[1] - before[0])
            np.testing.assert_allclose(w.moving[:, :2], before)   # the step not made
    assert contact is not None
    n = contact / np.linalg.norm(contact)
    mirrored = v0 - 2.0 * (v0 @ n) * n       # the reflection, worked out here
    np.testing.assert_allclose(w.moving[0, 3:5], mirrored, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(w.moving[0, 3:5]), 0.6, rtol=1e-12)
    np.testing.assert_allclose(w.moving[1, 3:5], [0.0, 0.0])
    assert w.moving[0, 4] > 0.0                           # deflected up, away from b


def test_many_moving_discs_in_a_box_never_overlap_and_keep_their_speeds():
    data = np.zeros((40, 40), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100     # a 4 m walled box
    rng = np.random.default_rng(7)
    centres = [(x, y) for x in (0.8, 1.6, 2.4, 3.2) for y in (0.8, 2.0, 3.2)]
    discs = [MovingObstacle(x, y, 0.25, *rng.uniform(-0.6, 0.6, 2)) for x, y in centres]
    w = World(GridMap(data, 0.1, (0.0, 0.0, 0.0)), moving=discs)
    speeds = np.hypot(w.moving[:, 3], w.moving[:, 4])
    worst, turned = np.inf, 0
    for _ in range(600):                                          # 30 s
        v = w.moving[:, 3:5].copy()
        w.advance(0.05)
        turned += int((w.moving[:, 3:5] != v).any(axis=1).sum())
        d = np.hypot(*(w.moving[:, None, :2] - w.moving[None, :, :2]).transpose(2, 0, 1))
        worst = min(worst, (d + np.eye(len(d)) * 9.0).min())
    np.testing.assert_allclose(np.hypot(w.moving[:, 3], w.moving[:, 4]), speeds, rtol=1e-9)
    assert turned > 50                                            # bounces did happen
    assert worst >= 0.5 - 2 * 0.85 * 0.05                        # two discs' one-step reach


def test_random_moving_obstacles_start_apart():
    path = np.stack([np.linspace(0.0, 12.0, 50), np.zeros(50)], axis=1)
    for seed in range(20):
        mov = random_moving_obstacles(path, 8, np.random.default_rng(seed), radius=0.3)
        xy = np.array([(m.x, m.y) for m in mov])
        d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1)) + np.eye(len(xy)) * 9.0
        assert d.min() > 0.6 + 0.05


def test_occupancy_rasterises_every_shape():
    w = World(open_grid(), circles=[CircleObstacle(2.0, 0.0, 0.25)],
              boxes=[BoxObstacle(0.0, 1.0, 1.0, 2.0)],
              moving=[MovingObstacle(-0.5, -2.0, 0.2, 0, 0)])
    occ = w.occupancy_at()
    g = w.grid
    def at(x, y):
        i, j = g.world_to_cell([x, y])
        return occ.data[j, i]
    assert at(2.0, 0.0) == 100 and at(0.5, 1.5) == 100 and at(-0.5, -2.0) == 100
    assert at(2.5, 0.5) == 0 and at(1.2, 1.5) == 0
    assert (occ.data[:20, 45:55] == 100).sum() == 0            # far from the shapes
    assert w.occupancy_at(include_moving=False).data[10, 5] == 0
    # the box covers exactly 10 x 10 cells
    assert (occ.data[40:50, 10:20] == 100).all() and occ.data[40:50, 20].max() == 0


def test_random_obstacles_on_path_are_on_the_path_and_leave_it_open():
    grid = open_grid(140, 60, 0.1, (-1.0, -3.0, 0.0))
    path = np.stack([np.linspace(0.0, 12.0, 50), np.zeros(50)], axis=1)
    w = World(grid)
    for seed in range(5):
        boxes = random_obstacles_on_path(path, 3, np.random.default_rng(seed), size=0.8, world=w,
                                         robot_radius=0.25)
        assert len(boxes) == 3
        cx = np.array([(b.xmin + b.xmax) / 2 for b in boxes])
        cy = np.array([(b.ymin + b.ymax) / 2 for b in boxes])
        assert (np.abs(cy) <= 0.3 + 1e-9).all()
        assert (cx > 2.0).all() and (cx < 10.0).all()
        assert np.all(np.diff(cx) > 0)                   # one per stretch of the path
        trial = World(grid, boxes=boxes)
        assert start_goal_connected(trial, path[0], path[-1], 0.25)
    a = random_obstacles_on_path(path, 2, np.random.default_rng(7), world=w)
    b = random_obstacles_on_path(path, 2, np.random.default_rng(7), world=w)
    assert a == b


def test_random_obstacles_never_close_a_corridor():
    data = np.full((30, 140), 100, np.int8)
    data[12:18, :] = 0                               # a 0.6 m corridor along y = 0
    grid = GridMap(data, 0.1, (-1.0, -1.5, 0.0))
    w = World(grid)
    path = np.stack([np.linspace(0.0, 12.0, 50), np.zeros(50)], axis=1)
    assert start_goal_connected(w, path[0], path[-1], 0.2)
    with pytest.raises(ConfigError, match='without blocking'):
        random_obstacles_on_path(path, 1, np.random.default_rng(0), size=0.5, world=w,
                                 robot_radius=0.2, max_tries=20)


def test_random_moving_obstacles_head_across_the_path():
    path = np.stack([np.linspace(0.0, 12.0, 50), np.zeros(50)], axis=1)
    mov = random_moving_obstacles(path, 4, np.random.default_rng(1), speed=0.4)
    for m in mov:
        assert abs(m.y) >= 1.0 and m.vy * m.y < 0 and math.isclose(math.hypot(m.vx, m.vy), 0.4)


def test_box_clearance_and_wall_gap():
    data = np.zeros((60, 140), np.int8)
    data[50, :] = 100                                # wall squares y in [2.0, 2.1]
    grid = GridMap(data, 0.1, (-1.0, -3.0, 0.0))     # x in [-1, 13], y in [-3, 3]
    w = World(grid, boxes=[BoxObstacle(3.0, -2.5, 4.0, -2.0)])
    assert math.isclose(w.box_clearance(BoxObstacle(7.0, -0.5, 8.0, 0.5)), 1.5)       # to the wall
    assert math.isclose(w.box_clearance(BoxObstacle(3.0, -1.5, 4.0, -1.0)), 0.5)      # to the box
    assert math.isclose(w.box_clearance(BoxObstacle(-0.8, -1.0, -0.5, -0.5)), 0.2)    # map edge
    path = np.stack([np.linspace(0.0, 12.0, 50), np.zeros(50)], axis=1)
    for seed in range(3):
        boxes = random_obstacles_on_path(path, 2, np.random.default_rng(seed), size=0.6,
                                         world=World(grid), wall_gap=1.0)
        assert min(World(grid).box_clearance(b) for b in boxes) >= 1.0
    with pytest.raises(ConfigError, match='without blocking'):
        random_obstacles_on_path(path, 1, np.random.default_rng(0), size=0.6, world=World(grid),
                                 wall_gap=2.5, max_tries=10)


def test_random_moving_obstacles_start_clear_of_walls():
    data = np.zeros((60, 140), np.int8)
    data[42:, :] = 100                               # solid above y = 1.2: no start 1-2 m
    grid = GridMap(data, 0.1, (-1.0, -3.0, 0.0))     # above the path is 0.35 m clear of it
    w = World(grid)
    path = np.stack([np.linspace(0.0, 12.0, 50), np.zeros(50)], axis=1)
    mov = random_moving_obstacles(path, 6, np.random.default_rng(2), radius=0.3, world=w)
    for m in mov:
        assert -2.0 <= m.y <= -1.0 and -1.0 + 0.35 < m.x < 13.0 - 0.35


def test_passage_check_is_conservative_at_the_gap_width():
    data = np.full((30, 140), 100, np.int8)
    data[12:18, :] = 0                               # a 0.6 m corridor along y = 0
    w = World(GridMap(data, 0.1, (-1.0, -1.5, 0.0)))
    ends = (0.0, 0.0), (12.0, 0.0)
    assert PassageCheck(w, *ends, 0.2).connected()         # 0.06 m of slack: conservative
    assert not PassageCheck(w, *ends, 0.3).connected()        # the disc is as wide as the gap
    check = PassageCheck(w, *ends, 0.2)
    free = check.free.copy()
    check.carve(free, BoxObstacle(5.0, -0.3, 5.1, -0.05))     # leaves a 0.35 m gap above it
    assert not check.connected(free) and check.connected()
    assert PassageCheck(w, (0.0, 0.2), ends[1], 0.0).end_is_free(0)
    assert not PassageCheck(w, (0.0, 0.2), ends[1], 0.1).end_is_free(0)
    assert not PassageCheck(w, (50.0, 0.0), ends[1], 0.0).end_is_free(0)    # off the map
