"""The seeded scenario builder: determinism, passages, moving-disc starts, bad specs."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fusion_nav.core import ConfigError, ScenarioError, ScenarioSpec, build_world, load_map
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.sim.scenario import MAX_MOVING, MAX_OBSTACLES
from fusion_nav.core.sim.world import BoxObstacle, CircleObstacle, MovingObstacle, World

MAPS = Path(__file__).resolve().parents[1] / 'maps'
PAPER = ('paper_30x30.yaml', (5.0, 2.0), (23.0, 25.0))
DWA1 = ('dwa_map1.yaml', (0.0, 0.0), (10.0, 8.0))
RADIUS = 0.25
_GRIDS: dict = {}


def grid(name: str) -> GridMap:
    if name not in _GRIDS:
        _GRIDS[name] = load_map(MAPS / name)
    return _GRIDS[name]


def build(case, spec: ScenarioSpec, seed: int, radius: float = RADIUS):
    name, start, goal = case
    return build_world(grid(name), start, goal, spec, seed, radius)


# --------------------------------------------------------------- an independent passage check

def lattice_free(world: World, spacing: float, radius: float) -> tuple[np.ndarray, float]:
    """Lattice centres (spacing h) whose exact distance to the map's cells and edge
    (``World.grid_distance``) and to the world's boxes (computed here) exceeds radius + h/2:
    between two 4-neighbours the distance then never drops to ``radius``."""
    g = world.grid
    w, h = g.size_m
    nx, ny = int(round(w / spacing)), int(round(h / spacing))
    xs = g.origin[0] + (np.arange(nx) + 0.5) * spacing
    ys = g.origin[1] + (np.arange(ny) + 0.5) * spacing
    px, py = np.meshgrid(xs, ys)
    pts = np.stack([px.ravel(), py.ravel()], axis=1)
    d = World(g).grid_distance(pts)
    for x0, y0, x1, y1 in world.box_array:
        dx = np.maximum(np.maximum(x0 - pts[:, 0], pts[:, 0] - x1), 0.0)
        dy = np.maximum(np.maximum(y0 - pts[:, 1], pts[:, 1] - y1), 0.0)
        d = np.minimum(d, np.hypot(dx, dy))
    return (d > radius + 0.5 * spacing - 1e-9).reshape(ny, nx), spacing


def bfs_connected(free: np.ndarray, spacing: float, origin, a, b) -> bool:
    """Breadth-first search over the 4-neighbours of ``free`` from point a to point b."""
    hgt, wid = free.shape
    padded = np.zeros((hgt + 2, wid + 2), bool)
    padded[1:-1, 1:-1] = free
    flat = padded.ravel()
    stride = wid + 2

    def index(p):
        i = int(math.floor((p[0] - origin[0]) / spacing))
        j = int(math.floor((p[1] - origin[1]) / spacing))
        return (j + 1) * stride + i + 1
    s, g = index(a), index(b)
    if not (flat[s] and flat[g]):
        return False
    seen = np.zeros_like(flat)
    seen[s] = True
    frontier = np.array([s])
    while frontier.size and not seen[g]:
        nb = np.concatenate([frontier + 1, frontier - 1, frontier + stride, frontier - stride])
        nb = np.unique(nb[flat[nb] & ~seen[nb]])
        seen[nb] = True
        frontier = nb
    return bool(seen[g])


def test_bfs_check_itself_sees_a_closed_gap():
    data = np.zeros((40, 60), np.int8)
    data[:, 30] = 100
    data[18:22, 30] = 0                              # a 0.4 m door at x = 3.0..3.1
    world = World(GridMap(data, 0.1, (0.0, 0.0, 0.0)))
    free, h = lattice_free(world, 0.1 / 6, 0.15)
    assert bfs_connected(free, h, (0.0, 0.0), (1.0, 2.0), (5.0, 2.0))
    free, h = lattice_free(world, 0.1 / 6, 0.21)
    assert not bfs_connected(free, h, (0.0, 0.0), (1.0, 2.0), (5.0, 2.0))


# --------------------------------------------------------------- determinism

@pytest.mark.parametrize('case', [PAPER, DWA1])
def test_same_seed_same_world_other_seed_other_world(case):
    spec = ScenarioSpec(obstacles=3, moving=2)
    a = build(case, spec, 7).world.describe()
    b = build(case, ScenarioSpec(obstacles=3, moving=2), 7).world.describe()
    assert json.dumps(a) == json.dumps(b)
    assert len(a['boxes']) == 3 and len(a['moving']) == 2
    others = [build(case, spec, seed).world.describe() for seed in (8, 9)]
    assert all(o['boxes'] != a['boxes'] and o['moving'] != a['moving'] for o in others)


def test_boxes_are_drawn_before_moving_discs():
    only_boxes = build(PAPER, ScenarioSpec(obstacles=2), 3).world.describe()
    both = build(PAPER, ScenarioSpec(obstacles=2, moving=2), 3).world.describe()
    assert both['boxes'] == only_boxes['boxes']


def test_explicit_specs_are_used_as_given():
    spec = ScenarioSpec(obstacles=[(10.0, 10.0, 0.5), (12.0, 12.0, 13.0, 13.0)],
                        moving=[MovingObstacle(15.0, 15.0, 0.3, 0.1, 0.0)])
    sc = build(PAPER, spec, 0)
    assert sc.world.circles == (CircleObstacle(10.0, 10.0, 0.5),)
    assert sc.world.boxes == (BoxObstacle(12.0, 12.0, 13.0, 13.0),)
    assert sc.world.moving_specs == (MovingObstacle(15.0, 15.0, 0.3, 0.1, 0.0),)
    assert sc.reference_path is None
    assert build(PAPER, spec, 5).world.describe() == sc.world.describe()


def test_reference_path_runs_from_start_to_goal_on_the_static_map():
    sc = build(PAPER, ScenarioSpec(obstacles=1), 0)
    path = sc.reference_path
    np.testing.assert_allclose(path[[0, -1]], [PAPER[1], PAPER[2]])
    assert (World(grid(PAPER[0])).static_distance(path) > RADIUS).all()


# --------------------------------------------------------------- passages and starts

@pytest.mark.parametrize('case,n,seeds', [(PAPER, 4, range(4)), (DWA1, 3, range(3))])
def test_boxes_leave_a_passage_for_robot_radius_plus_margin(case, n, seeds):
    name, start, goal = case
    g = grid(name)
    k = max(1, math.ceil(g.resolution / 0.05 - 1e-9))
    spacing = g.resolution / k / 3
    for seed in seeds:
        world = build(case, ScenarioSpec(obstacles=n, passage_margin=0.15), seed).world
        assert len(world.boxes) == n
        free, h = lattice_free(world, spacing, RADIUS + 0.15)
        assert bfs_connected(free, h, g.origin[:2], start, goal), f'seed {seed}'


def test_the_margin_decides_in_a_corridor_a_box_can_narrow():
    """In a 1.8 m corridor a 0.5 m box leaves gaps of 0.35-0.95 m beside it: the robot
    (0.5 m across) fits through many draws, the disc with the margin (0.8 m) through few."""
    data = np.full((40, 400), 100, np.int8)
    data[2:38, :] = 0                                # free y in [-0.9, 0.9] at 0.05 m cells
    corridor = GridMap(data, 0.05, (-1.0, -1.0, 0.0))
    start, goal = (0.0, 0.0), (18.0, 0.0)
    for seed in range(4):
        world = build_world(corridor, start, goal, ScenarioSpec(obstacles=2, obstacle_size=0.5),
                            seed, RADIUS).world
        free, h = lattice_free(world, 0.05 / 3, RADIUS + 0.15)
        assert bfs_connected(free, h, corridor.origin[:2], start, goal), f'seed {seed}'


def test_random_boxes_stay_clear_of_start_and_goal():
    name, start, goal = PAPER
    for seed in range(5):
        world = build(PAPER, ScenarioSpec(obstacles=4), seed).world
        d = World(grid(name), boxes=world.boxes).static_distance(np.array([start, goal]))
        assert (d > RADIUS).all()


@pytest.mark.parametrize('case', [PAPER, DWA1])
def test_moving_discs_start_clear_of_walls_boxes_start_and_goal(case):
    name, start, goal = case
    for seed in range(6):
        world = build(case, ScenarioSpec(obstacles=2, moving=5), seed).world
        centres = world.moving[:, :2]
        r = world.moving[:, 2]
        assert (world.static_distance(centres) > r).all(), f'seed {seed}'
        for end in (start, goal):
            assert (np.hypot(*(centres - end).T) > RADIUS + r + 0.15).all()


def test_moving_discs_beside_a_wall_or_a_box_never_start_inside_it():
    data = np.zeros((60, 200), np.int8)
    data[44:, :] = 100                               # solid above y = 1.4
    g = GridMap(data, 0.1, (-1.0, -3.0, 0.0))
    for seed in range(5):
        world = build_world(g, (0.0, 0.0), (18.0, 0.0), ScenarioSpec(moving=8), seed, 0.2).world
        assert (world.static_distance(world.moving[:, :2]) > world.moving[:, 2]).all()
    g = GridMap(np.zeros((60, 200), np.int8), 0.1, (-1.0, -3.0, 0.0))
    spec = ScenarioSpec(obstacles=[(2.0, 0.8, 16.0, 2.5)], moving=8)    # a box along one side
    for seed in range(5):
        world = build_world(g, (0.0, 0.0), (18.0, 0.0), spec, seed, 0.2).world
        assert (world.static_distance(world.moving[:, :2]) > world.moving[:, 2]).all()
        assert (world.moving[:, 1] < 0.0).all()


# --------------------------------------------------------------- bad specs

@pytest.mark.parametrize('kwargs,field,value', [
    ({'obstacles': -1}, 'ScenarioSpec.obstacles', '-1'),
    ({'moving': -2}, 'ScenarioSpec.moving', '-2'),
    ({'obstacles': MAX_OBSTACLES + 1}, 'ScenarioSpec.obstacles', f'cap of {MAX_OBSTACLES}'),
    ({'moving': 10 ** 6}, 'ScenarioSpec.moving', '1000000'),
    ({'obstacles': True}, 'ScenarioSpec.obstacles', 'True'),
    ({'obstacles': [(1.0, 2.0)]}, 'ScenarioSpec.obstacles[0]', '(1.0, 2.0)'),
    ({'obstacles': [(1.0, 2.0, -1.0)]}, 'ScenarioSpec.obstacles[0]', '-1.0'),
    ({'moving': [(1.0, 2.0, 0.3)]}, 'ScenarioSpec.moving[0]', '(1.0, 2.0, 0.3)'),
    ({'obstacle_size': 0.0}, 'ScenarioSpec.obstacle_size', '0.0'),
    ({'moving_radius': float('nan')}, 'ScenarioSpec.moving_radius', 'nan'),
    ({'moving_speed': -0.1}, 'ScenarioSpec.moving_speed', '-0.1'),
    ({'passage_margin': -0.1}, 'ScenarioSpec.passage_margin', '-0.1'),
    ({'wall_gap': float('inf')}, 'ScenarioSpec.wall_gap', 'inf'),
    ({'snap': 'yes'}, 'ScenarioSpec.snap', "'yes'"),
])
def test_bad_specs_name_the_field_and_the_value(kwargs, field, value):
    with pytest.raises(ConfigError) as err:
        ScenarioSpec(**kwargs)
    assert field in str(err.value) and value in str(err.value)


def test_caps_are_stated():
    with pytest.raises(ConfigError, match=f'cap of {MAX_MOVING}'):
        ScenarioSpec(moving=MAX_MOVING + 1)
    ScenarioSpec(obstacles=MAX_OBSTACLES, moving=MAX_MOVING)


def test_bad_arguments():
    spec = ScenarioSpec(obstacles=1)
    g = grid(PAPER[0])
    with pytest.raises(ConfigError, match='seed'):
        build_world(g, PAPER[1], PAPER[2], spec, -1, RADIUS)
    with pytest.raises(ConfigError, match='robot_radius'):
        build_world(g, PAPER[1], PAPER[2], spec, 0, -0.1)
    with pytest.raises(ConfigError, match='start_xy'):
        build_world(g, (1.0, 2.0, 3.0), PAPER[2], spec, 0, RADIUS)
    with pytest.raises(ConfigError, match='spec'):
        build_world(g, PAPER[1], PAPER[2], {'obstacles': 1}, 0, RADIUS)


def test_impossible_scenarios_raise_scenario_error():
    g = grid(PAPER[0])
    wall = tuple(float(v) for v in g.cell_to_world(np.argwhere(g.occupied_mask())[0][::-1]))
    with pytest.raises(ScenarioError, match=r'start .* inside or touching a wall'):
        build_world(g, wall, PAPER[2], ScenarioSpec(obstacles=1), 0, RADIUS)
    with pytest.raises(ScenarioError, match=r'goal .* off the map'):
        build_world(g, PAPER[1], (99.0, 99.0), ScenarioSpec(moving=1), 0, RADIUS)
    with pytest.raises(ScenarioError, match='passage_margin 1.2 is too wide'):
        build_world(g, PAPER[1], PAPER[2], ScenarioSpec(obstacles=1, passage_margin=1.2), 0,
                    RADIUS)
    with pytest.raises(ScenarioError, match='too short'):
        build_world(g, PAPER[1], (7.0, 2.0), ScenarioSpec(obstacles=1), 0, RADIUS)
    data = np.zeros((20, 40), np.int8)
    data[:, 20] = 100                                # a wall cuts the map in two
    split = GridMap(data, 0.1, (0.0, 0.0, 0.0))
    with pytest.raises(ScenarioError, match='not connected'):
        build_world(split, (0.5, 1.0), (3.5, 1.0), ScenarioSpec(moving=1), 0, 0.1)
    assert issubclass(ScenarioError, ConfigError)


def test_a_count_that_cannot_be_placed_is_a_scenario_error_not_a_hang():
    data = np.full((30, 200), 100, np.int8)
    data[12:18, :] = 0                               # a 0.6 m corridor along y = 0
    corridor = GridMap(data, 0.1, (-1.0, -1.5, 0.0))
    spec = ScenarioSpec(obstacles=1, obstacle_size=0.3, passage_margin=0.0)
    with pytest.raises(ScenarioError, match='without blocking'):
        build_world(corridor, (0.0, 0.0), (18.0, 0.0), spec, 0, 0.2)


# --------------------------------------------------------------- sim_base builds the same world

def test_sim_base_builds_the_world_of_build_world():
    pytest.importorskip('rclpy')
    from fusion_nav.nodes.sim_base import ARRAYS, PARAMS, SimBase
    p = {name: default for name, (default, _) in PARAMS.items()}
    p.update({name: [] for name in ARRAYS})
    p.update(map_yaml=str(MAPS / PAPER[0]), preset='paper', initial_pose=[*PAPER[1], 1.57],
             obstacle_goal=list(PAPER[2]), random_obstacles=3, random_moving=2, seed=4,
             obstacle_size=0.0)
    sim = SimBase._make_fleet(None, p)          # no rclpy context, no node
    expected = build(PAPER, ScenarioSpec(obstacles=3, moving=2), 4).world.describe()
    assert sim.world.describe() == expected
    p.update(random_obstacles=0, random_moving=0, boxes=[10.0, 10.0, 11.0, 11.0])
    assert SimBase._make_fleet(None, p).world.describe()['boxes'] == [[10.0, 10.0, 11.0, 11.0]]
    p.update(random_obstacles=1)
    with pytest.raises(ConfigError, match='exclude each other'):
        SimBase._make_fleet(None, p)
