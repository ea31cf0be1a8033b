"""plan_path: endpoint validation, goal tolerance, start in the inflated zone, valid paths."""
from __future__ import annotations

import json
from pathlib import Path

from grid_oracles import first_touch, reachable
import numpy as np
import pytest

from fusion_nav.core import PlanResult, plan_path
from fusion_nav.core.errors import ConfigError, InvalidEndpointError, NoPathError, PlanningError
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.planning.douglas_peucker import GridCollision

PAPER_MAP = Path(__file__).resolve().parents[1] / 'maps' / 'paper_30x30.yaml'


def room(width: int = 20, height: int = 12, resolution: float = 1.0) -> np.ndarray:
    """A walled room with a wall in the middle that has a door at the top."""
    data = np.zeros((height, width), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    data[:height - 3, width // 2] = 100
    return data


def grid_of(data, resolution=1.0, origin=(0.0, 0.0, 0.0)) -> GridMap:
    return GridMap(np.asarray(data, dtype=np.int8), resolution, origin)


def test_paper_map_both_algorithms():
    from fusion_nav.core import load_map
    grid = load_map(PAPER_MAP)
    out = {}
    for algorithm in ('astar', 'adaptive'):
        res = plan_path(grid, (5.0, 2.0), (23.0, 25.0), algorithm=algorithm, robot_radius=0.3)
        assert isinstance(res, PlanResult)
        assert res.start_cell == (5, 2) and res.goal_cell == (23, 25)
        assert np.allclose(res.raw_path[0], (5, 2)) and np.allclose(res.raw_path[-1], (23, 25))
        col = GridCollision(grid, grid.blocked_mask(0.3))
        assert col.path_free(res.raw_path) and col.path_free(res.key_points) \
            and col.path_free(res.path)
        assert res.smoothed and len(res.key_points) < len(res.raw_path)
        assert res.length_m <= res.raw_length_m + 1e-9
        assert res.turning_angle_deg < res.raw_turning_angle_deg
        out[algorithm] = res
    assert out['adaptive'].expanded <= 0.6 * out['astar'].expanded
    # the paper's comparison: adaptive + post-processing against the raw traditional A*
    assert out['adaptive'].length_m < out['astar'].raw_length_m
    assert out['adaptive'].turning_angle_deg < out['astar'].raw_turning_angle_deg


def corners_free(grid: GridMap, blocked: np.ndarray, path: np.ndarray, half: float) -> bool:
    """Dense independent check: a square of half-size ``half`` [cells] around every point of
    the polyline lies in free cells (its four corners do, as it is smaller than a cell)."""
    seg = np.diff(path, axis=0)
    n = np.maximum(np.ceil(np.hypot(*seg.T) / (0.01 * grid.resolution)).astype(int), 1)
    t = np.concatenate([np.linspace(0, 1, k, endpoint=False) for k in n])
    base = np.repeat(np.arange(len(seg)), n)
    pts = np.vstack([path[base] + t[:, None] * seg[base], path[-1:]])
    ok = True
    for sx in (-half, half):
        for sy in (-half, half):
            cells = grid.world_to_cell(pts + np.array([sx, sy]) * grid.resolution)
            ok &= bool(grid.in_bounds(cells).all()) and not blocked[cells[:, 1], cells[:, 0]].any()
    return ok


def test_coarse_map_paths_keep_the_robot_radius():
    from fusion_nav.core import load_map
    grid = load_map(PAPER_MAP)  # 1 m cells: a 0.3 m inflation blocks no neighbour
    blocked = grid.blocked_mask(0.3)
    for algorithm in ('astar', 'adaptive'):
        res = plan_path(grid, (5.0, 2.0), (23.0, 25.0), algorithm=algorithm, robot_radius=0.3)
        assert corners_free(grid, blocked, res.raw_path, 0.3)
        assert corners_free(grid, blocked, res.key_points, 0.299)
        assert corners_free(grid, blocked, res.path, 0.299)
        assert res.smoothed and res.length_m < res.raw_length_m


@pytest.mark.parametrize('bad', [(np.nan, 1.0), (1.0, np.inf), (1.0,), 'here', (1.0, 2.0, 3.0)])
def test_bad_coordinates(bad):
    grid = grid_of(room())
    with pytest.raises(InvalidEndpointError):
        plan_path(grid, bad, (15.5, 5.5))
    with pytest.raises(InvalidEndpointError):
        plan_path(grid, (3.5, 5.5), bad)


def test_outside_the_map():
    grid = grid_of(room(), 0.5, (-2.0, -1.0, 0.0))
    with pytest.raises(InvalidEndpointError, match='outside the map'):
        plan_path(grid, (-2.5, 1.0), (3.0, 2.0))
    with pytest.raises(InvalidEndpointError, match='outside the map'):
        plan_path(grid, (0.0, 1.0), (8.0, 2.0))  # map spans x in [-2, 8)


def test_bad_options():
    grid = grid_of(room())
    for kwargs in ({'algorithm': 'rrt'}, {'heuristic': 'manhattan'}, {'robot_radius': -0.1},
                   {'goal_tolerance': np.nan}, {'dp_threshold': -1.0},
                   {'blocked': np.zeros((3, 3), bool)}, {'blocked': np.zeros(room().shape, int)}):
        with pytest.raises(ConfigError):
            plan_path(grid, (3.5, 5.5), (15.5, 5.5), **kwargs)


def test_goal_on_obstacle_and_tolerance():
    grid = grid_of(room())
    with pytest.raises(InvalidEndpointError, match='goal'):
        plan_path(grid, (3.5, 5.5), (10.5, 5.5))  # on the middle wall
    res = plan_path(grid, (3.5, 5.5), (10.4, 5.5), goal_tolerance=1.0)
    assert res.goal_cell == (9, 5)  # nearest free cell centre (0.9 m away, left of the wall)
    with pytest.raises(InvalidEndpointError):
        plan_path(grid, (3.5, 5.5), (10.5, 5.5), goal_tolerance=0.5)


def test_goal_tolerance_prefers_a_reachable_cell():
    data = room()
    data[:, 10] = 100  # close the door: the two halves are separate
    grid = grid_of(data)
    res = plan_path(grid, (3.5, 5.5), (10.6, 5.5), goal_tolerance=1.5)
    assert res.goal_cell == (9, 5)  # not (11, 5), which is nearer but unreachable
    with pytest.raises(NoPathError):
        plan_path(grid, (3.5, 5.5), (15.5, 5.5))


def test_start_inside_the_inflated_zone():
    data = room(20, 16)
    data[8:15, 10] = 0  # a wide door
    grid = grid_of(data, 0.25)  # 5 m x 4 m, middle wall at x in [2.5, 2.75), y < 2
    # 0.3 m robot: cells within 0.3 m of the wall are blocked; the start is 0.2 m from it
    res = plan_path(grid, (2.3, 1.0), (3.8, 1.0), robot_radius=0.3)
    start_centre = grid.cell_to_world(res.start_cell)
    assert np.hypot(*(start_centre - (2.3, 1.0))) <= 0.3
    assert not grid.blocked_mask(0.3)[res.start_cell[1], res.start_cell[0]]
    assert np.allclose(res.raw_path[0], start_centre)
    # deep inside the wall: no free cell within the robot radius
    with pytest.raises(InvalidEndpointError, match='start'):
        plan_path(grid, (2.6, 1.0), (3.8, 1.0), robot_radius=0.1)


def test_no_path_is_a_planning_error():
    data = room()
    data[:, 10] = 100
    with pytest.raises(PlanningError):
        plan_path(grid_of(data), (3.5, 5.5), (15.5, 5.5), algorithm='adaptive')


def test_blocked_mask_is_used():
    grid = grid_of(room())
    mask = grid.blocked_mask()
    mask[9:11, 9:12] = True  # an obstacle layer closes the door
    with pytest.raises(NoPathError):
        plan_path(grid, (3.5, 5.5), (15.5, 5.5), blocked=mask)
    res = plan_path(grid, (3.5, 5.5), (15.5, 5.5))
    assert res.raw_path[:, 1].max() >= 9.0  # without the mask it goes through the door


def test_postprocess_and_smoothing_switches():
    grid = grid_of(room())
    res = plan_path(grid, (3.5, 2.5), (15.5, 2.5), postprocess=False)
    assert np.array_equal(res.key_points, res.raw_path) and np.array_equal(res.path, res.raw_path)
    assert res.length_m == res.raw_length_m and res.turning_points == res.raw_turning_points
    res = plan_path(grid, (3.5, 2.5), (15.5, 2.5), smoothing=False)
    assert np.array_equal(res.path, res.key_points) and not res.smoothed
    assert len(res.key_points) < len(res.raw_path)


def test_to_dict_is_json():
    res = plan_path(grid_of(room()), (3.5, 2.5), (15.5, 2.5), algorithm='astar',
                    heuristic='octile')
    d = json.loads(json.dumps(res.to_dict()))
    assert d['algorithm'] == 'astar' and d['heuristic'] == 'octile'
    assert d['expanded'] == res.expanded and d['start_cell'] == [3, 2]
    assert np.allclose(d['path'], res.path) and np.allclose(d['raw_path'], res.raw_path)
    for key in ('search_time_s', 'raw_length_m', 'length_m', 'turning_angle_deg', 'turning_points',
                'raw_turning_angle_deg', 'raw_turning_points', 'key_points'):
        assert key in d


@pytest.mark.parametrize('algorithm', ['astar', 'adaptive'])
def test_random_maps_paths_are_connected_and_free(algorithm):
    rng = np.random.default_rng(21)
    found = 0
    for _ in range(40):
        h, w = rng.integers(10, 40, size=2)
        data = np.where(rng.random((h, w)) < rng.uniform(0.05, 0.3), 100, 0).astype(np.int8)
        res_m = float(rng.choice([0.05, 0.5]))
        grid = grid_of(data, res_m, (float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5)), 0.0))
        radius = float(rng.choice([0.0, 0.8 * res_m]))
        blocked = grid.blocked_mask(radius)
        free = np.argwhere(~blocked)
        if len(free) < 2:
            continue
        a, b = free[rng.choice(len(free), 2, replace=False)]
        start, goal = grid.cell_to_world(a[::-1]), grid.cell_to_world(b[::-1])
        try:
            res = plan_path(grid, start, goal, algorithm=algorithm, robot_radius=radius)
        except NoPathError:
            assert not reachable(blocked, tuple(a[::-1]), tuple(b[::-1]))
            continue
        cells = grid.world_to_cell(res.raw_path)
        assert np.abs(np.diff(cells, axis=0)).max(initial=0) <= 1
        assert not blocked[cells[:, 1], cells[:, 0]].any()
        for p in (res.raw_path, res.key_points, res.path):
            assert first_touch(blocked, grid, p) == -1
        for p in (res.raw_path, res.key_points, res.path):
            assert np.allclose(p[0], start) and np.allclose(p[-1], goal)
        found += 1
    assert found >= 15
