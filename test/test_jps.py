"""Jump point search: optimal lengths against an independent Dijkstra and the MovingAI optimal
lengths, valid full-cell paths, node counts, the planner and the CLI."""
from __future__ import annotations

import json
import math
from pathlib import Path
import subprocess
import sys

from grid_oracles import shortest_length
import numpy as np
import pytest

from fusion_nav.core import GridMap, plan_path
from fusion_nav.core.errors import NoPathError
from fusion_nav.core.planning.astar import ALGORITHMS, astar_search
from fusion_nav.core.planning.douglas_peucker import GridCollision

ROOT = Path(__file__).resolve().parents[1]
MOVINGAI = ROOT.parent / 'shared' / 'benchmarks' / 'movingai'
PAPER_MAP = ROOT / 'maps' / 'paper_30x30.yaml'
FAST = ('jps', 'adaptive_jps')


def check_path(cells: np.ndarray, blocked: np.ndarray, start, goal, corner_cutting: bool) -> float:
    """Assert a full-cell path start -> goal: 8-connected unit steps, free cells, no corner cut
    unless allowed. Returns its length [cells]."""
    h, w = blocked.shape
    pts = [tuple(int(v) for v in c) for c in cells]
    assert pts[0] == tuple(start) and pts[-1] == tuple(goal)
    length = 0.0
    for (i, j), (a, b) in zip(pts, pts[1:]):
        assert 0 <= a < w and 0 <= b < h
        assert max(abs(a - i), abs(b - j)) == 1, f'step {(i, j)} -> {(a, b)} is not one cell'
        assert not blocked[b, a], f'{(a, b)} is blocked'
        if a != i and b != j:
            if not corner_cutting:
                assert not blocked[j, a] and not blocked[b, i], f'corner cut at {(i, j)}'
            length += math.sqrt(2.0)
        else:
            length += 1.0
    assert not blocked[pts[0][1], pts[0][0]]
    return length


def random_case(rng: np.random.Generator, max_side: int = 40):
    h, w = rng.integers(2, max_side, size=2)
    blocked = rng.random((h, w)) < rng.uniform(0.0, 0.45)
    if rng.random() < 0.3:                         # rooms: long walls with doors
        for col in rng.choice(w, size=min(3, w), replace=False):
            blocked[:, col] = True
            blocked[rng.integers(h), col] = False
    free = np.argwhere(~blocked)
    if len(free) == 0:
        return None
    a, b = free[rng.choice(len(free), 2)]
    return blocked, (int(a[1]), int(a[0])), (int(b[1]), int(b[0]))


def test_algorithms_listed():
    assert ALGORITHMS[:2] == ('astar', 'adaptive') and set(FAST) <= set(ALGORITHMS)


@pytest.mark.parametrize('corner_cutting', [False, True])
@pytest.mark.parametrize('heuristic', ['euclidean', 'octile'])
def test_jps_optimal_and_valid_on_random_grids(corner_cutting, heuristic):
    rng = np.random.default_rng(31 + 2 * corner_cutting + (heuristic == 'octile'))
    found = unreachable = 0
    for _ in range(120):
        case = random_case(rng)
        if case is None:
            continue
        blocked, start, goal = case
        best = shortest_length(blocked, start, goal, corner_cutting)
        for algorithm in FAST:
            if not math.isfinite(best):
                with pytest.raises(NoPathError):
                    astar_search(blocked, start, goal, algorithm=algorithm,
                                 heuristic=heuristic, corner_cutting=corner_cutting)
                continue
            res = astar_search(blocked, start, goal, algorithm=algorithm, heuristic=heuristic,
                               corner_cutting=corner_cutting, resolution=0.5)
            length = check_path(res.cells, blocked, start, goal, corner_cutting)
            assert res.cost_m == pytest.approx(0.5 * length, abs=1e-9)
            if algorithm == 'jps':
                assert length == pytest.approx(best, abs=1e-9)
            else:
                assert length >= best - 1e-9
            assert 1 <= res.expanded <= res.generated
        found += math.isfinite(best)
        unreachable += not math.isfinite(best)
    assert found >= 60 and unreachable >= 5


def test_jps_equals_astar_and_expands_far_fewer_nodes_on_open_maps():
    blocked = np.zeros((300, 400), dtype=bool)
    blocked[50:250, 120] = blocked[50:250, 280] = True
    blocked[150, 120:281] = True
    for cc in (False, True):
        a = astar_search(blocked, (5, 5), (390, 290), algorithm='astar', corner_cutting=cc)
        j = astar_search(blocked, (5, 5), (390, 290), algorithm='jps', corner_cutting=cc)
        assert j.cost_m == pytest.approx(a.cost_m, abs=1e-9)
        check_path(j.cells, blocked, (5, 5), (390, 290), cc)
        assert 10 * j.expanded < a.expanded and j.generated < a.generated


def test_workspace_is_reset_between_searches():
    rng = np.random.default_rng(3)
    blocked = rng.random((60, 60)) < 0.15
    blocked[:3, :3] = blocked[-3:, -3:] = False
    boxed = np.zeros_like(blocked)
    boxed[20:31, 20] = boxed[20:31, 30] = boxed[20, 20:31] = boxed[30, 20:31] = True
    first = astar_search(blocked, (0, 0), (59, 59), algorithm='jps')
    with pytest.raises(NoPathError):               # same size: the same workspace, run dry
        astar_search(boxed, (0, 0), (25, 25), algorithm='jps')
    astar_search(boxed, (0, 0), (59, 59), algorithm='adaptive_jps')
    again = astar_search(blocked, (0, 0), (59, 59), algorithm='jps')
    assert np.array_equal(first.cells, again.cells)
    assert (first.expanded, first.generated) == (again.expanded, again.generated)


def test_start_equals_goal():
    res = astar_search(np.zeros((3, 4), bool), (2, 1), (2, 1), algorithm='jps')
    assert res.cells.tolist() == [[2, 1]] and res.expanded == 1 and res.cost_m == 0.0


def test_corner_cutting_rule():
    blocked = np.array([[0, 1, 1],
                        [1, 0, 1],
                        [1, 1, 0]], dtype=bool)
    for algorithm in FAST:
        with pytest.raises(NoPathError):
            astar_search(blocked, (0, 0), (2, 2), algorithm=algorithm)
        res = astar_search(blocked, (0, 0), (2, 2), algorithm=algorithm, corner_cutting=True)
        assert res.cells.tolist() == [[0, 0], [1, 1], [2, 2]]


def test_table1_searches_unchanged():
    from fusion_nav.core import load_map
    grid = load_map(PAPER_MAP)
    counts = {a: plan_path(grid, (5.0, 2.0), (23.0, 25.0), algorithm=a).expanded
              for a in ('astar', 'adaptive')}
    assert counts == {'astar': 284, 'adaptive': 148}
    jps = plan_path(grid, (5.0, 2.0), (23.0, 25.0), algorithm='jps', postprocess=False)
    astar = plan_path(grid, (5.0, 2.0), (23.0, 25.0), algorithm='astar', postprocess=False)
    assert jps.raw_length_m == pytest.approx(astar.raw_length_m, abs=1e-9)


@pytest.mark.parametrize('algorithm', FAST)
def test_plan_path_postprocessing_on_jps_paths(algorithm):
    """The raw path is the full cell path, so Douglas-Peucker and the B-spline work as usual."""
    data = np.zeros((80, 120), dtype=np.int8)
    data[10:70, 40] = data[10:70, 80] = 100
    data[40, 40:81] = 100
    grid = GridMap(data, 0.05, (-1.0, 2.0, 0.0))
    res = plan_path(grid, (-0.9, 2.1), (4.9, 5.9), algorithm=algorithm, robot_radius=0.1)
    blocked = grid.blocked_mask(0.1)
    check_path(grid.world_to_cell(res.raw_path), blocked, res.start_cell, res.goal_cell, False)
    col = GridCollision(grid, blocked)
    assert col.path_free(res.key_points) and col.path_free(res.path)
    assert len(res.key_points) < len(res.raw_path) and res.smoothed
    assert res.generated >= res.expanded >= 1


def test_cached_masks_follow_the_grid_and_a_writeable_mask_is_not_cached():
    data = np.zeros((20, 30), dtype=np.int8)
    data[:17, 15] = 100
    grid = GridMap(data, 1.0)
    a = plan_path(grid, (2.5, 2.5), (27.5, 2.5), algorithm='jps')
    mask = grid.blocked_mask()
    mask[17:, 15] = True                           # a writeable mask changed between plans
    with pytest.raises(NoPathError):
        plan_path(grid, (2.5, 2.5), (27.5, 2.5), algorithm='jps', blocked=mask)
    mask[17:, 15] = False
    b = plan_path(grid, (2.5, 2.5), (27.5, 2.5), algorithm='jps', blocked=mask)
    assert b.raw_length_m == pytest.approx(a.raw_length_m)
    ro = grid.blocked_mask()
    ro[17:, 15] = True
    ro.setflags(write=False)
    with pytest.raises(NoPathError):
        plan_path(grid, (2.5, 2.5), (27.5, 2.5), algorithm='jps', blocked=ro)


def load_shared(name: str):
    from fusion_nav.core.maps.movingai import load_movingai_map, load_scenarios
    if not MOVINGAI.is_dir():
        pytest.skip(f'MovingAI benchmark files not found at {MOVINGAI}')
    return load_movingai_map(MOVINGAI / f'{name}.map'), \
        load_scenarios(MOVINGAI / f'{name}.map.scen')


@pytest.mark.parametrize('name', ['arena', 'Berlin_1_256', 'maze512-1-0', 'random512-25-0'])
def test_jps_matches_movingai_optimal_lengths(name):
    from fusion_nav.core.maps.movingai import scenario_endpoints
    grid, scen = load_shared(name)
    idx = np.unique(np.r_[np.linspace(0, len(scen) - 1, 40).astype(int), len(scen) - 1])
    scen = scen[idx]
    starts, goals = scenario_endpoints(grid, scen)
    blocked = grid.blocked_mask()
    for s, g, row in zip(starts, goals, scen):
        res = plan_path(grid, s, g, algorithm='jps', postprocess=False, blocked=blocked)
        optimal = float(row['optimal_length'])
        assert res.raw_length_m == pytest.approx(optimal, rel=1e-5, abs=1e-3), (
            f'{name} bucket {row["bucket"]}: {res.raw_length_m} vs optimal {optimal}')
        check_path(grid.world_to_cell(res.raw_path), blocked, res.start_cell, res.goal_cell,
                   False)


def test_cli_algorithm_jps():
    out = subprocess.run([sys.executable, '-m', 'fusion_nav', 'plan', '--map', str(PAPER_MAP),
                          '--start', '5', '2', '--goal', '23', '25', '--algorithm', 'jps',
                          '--json'], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d['algorithm'] == 'jps' and d['generated'] >= d['expanded'] >= 1
    assert d['raw_length_m'] == pytest.approx(34.80, abs=0.01)
