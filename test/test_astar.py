"""A* and adaptive A*: optimality against an independent Dijkstra, the corner rule, termination."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from fusion_nav.core.errors import ConfigError, NoPathError
from fusion_nav.core.planning.astar import (
    adaptive_cost,
    adaptive_weight,
    astar_search,
    euclidean_heuristic,
    octile_heuristic,
    traditional_cost,
)

PAPER_MAP = Path(__file__).resolve().parents[1] / 'maps' / 'paper_30x30.yaml'


def grid_graph(blocked: np.ndarray, corner_cutting: bool):
    """The 8-connected grid graph as a sparse matrix over flat indices j * W + i."""
    h, w = blocked.shape
    free = ~blocked
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, costs = [], [], []
    for dj, di in ((0, 1), (1, 0), (1, 1), (1, -1)):
        j, i = np.mgrid[0:h, 0:w]
        j2, i2 = j + dj, i + di
        ok = (j2 < h) & (i2 >= 0) & (i2 < w)
        j, i, j2, i2 = j[ok], i[ok], j2[ok], i2[ok]
        edge = free[j, i] & free[j2, i2]
        diag = di != 0 and dj != 0
        if diag and not corner_cutting:
            edge &= free[j, i2] & free[j2, i]
        rows.append(idx[j[edge], i[edge]])
        cols.append(idx[j2[edge], i2[edge]])
        costs.append(np.full(edge.sum(), math.sqrt(2.0) if diag else 1.0))
    n = h * w
    return coo_matrix((np.concatenate(costs), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(n, n)).tocsr()


def step_costs(cells: np.ndarray) -> float:
    steps = np.diff(cells, axis=0)
    return float(np.hypot(steps[:, 0], steps[:, 1]).sum())


def assert_valid(cells: np.ndarray, blocked: np.ndarray, start, goal,
                 corner_cutting: bool) -> None:
    assert tuple(cells[0]) == tuple(start) and tuple(cells[-1]) == tuple(goal)
    assert not blocked[cells[:, 1], cells[:, 0]].any()
    steps = np.diff(cells, axis=0)
    assert (np.abs(steps).max(axis=1) == 1).all()
    if not corner_cutting:
        diag = (steps[:, 0] != 0) & (steps[:, 1] != 0)
        a = cells[:-1][diag]
        s = steps[diag]
        assert not blocked[a[:, 1], a[:, 0] + s[:, 0]].any()
        assert not blocked[a[:, 1] + s[:, 1], a[:, 0]].any()


def random_case(rng: np.random.Generator):
    h, w = rng.integers(8, 28, size=2)
    blocked = rng.random((h, w)) < rng.uniform(0.1, 0.4)
    free = np.argwhere(~blocked)
    a, b = free[rng.choice(len(free), 2, replace=False)]
    return blocked, (int(a[1]), int(a[0])), (int(b[1]), int(b[0]))


def test_equation_functions():
    assert euclidean_heuristic(3.0, -4.0) == pytest.approx(5.0)
    assert octile_heuristic(3.0, -4.0) == pytest.approx(4.0 + (math.sqrt(2) - 1) * 3.0)
    assert traditional_cost(2.0, 3.0) == pytest.approx(5.0)
    assert adaptive_weight(2.0, 6.0) == pytest.approx(3.0)
    assert adaptive_cost(2.0, 6.0) == pytest.approx((2.0 ** 2 + 6.0 ** 2) / 2.0)
    # g below one cell step (the start) is floored for the weight
    assert adaptive_weight(0.0, 6.0) == pytest.approx(6.0)
    assert adaptive_cost(0.0, 6.0) == pytest.approx(36.0)
    # tau > 1 near the start, < 1 near the goal (Section 2.2.1)
    assert adaptive_weight(2.0, 10.0) > 1.0 > adaptive_weight(10.0, 2.0)


@pytest.mark.parametrize('corner_cutting', [False, True])
@pytest.mark.parametrize('heuristic', ['euclidean', 'octile'])
def test_traditional_astar_is_optimal(corner_cutting, heuristic):
    rng = np.random.default_rng(7 + corner_cutting)
    checked = 0
    for _ in range(40):
        blocked, start, goal = random_case(rng)
        w = blocked.shape[1]
        dist = dijkstra(grid_graph(blocked, corner_cutting), directed=False,
                        indices=start[1] * w + start[0])[goal[1] * w + goal[0]]
        if not np.isfinite(dist):
            with pytest.raises(NoPathError):
                astar_search(blocked, start, goal, heuristic=heuristic,
                             corner_cutting=corner_cutting)
            continue
        res = astar_search(blocked, start, goal, heuristic=heuristic,
                           corner_cutting=corner_cutting, resolution=0.5)
        assert_valid(res.cells, blocked, start, goal, corner_cutting)
        assert step_costs(res.cells) == pytest.approx(dist, abs=1e-9)
        assert res.cost_m == pytest.approx(0.5 * dist, abs=1e-9)
        checked += 1
    assert checked >= 15


def test_adaptive_paths_valid_and_no_shorter_than_optimal():
    rng = np.random.default_rng(11)
    for _ in range(40):
        blocked, start, goal = random_case(rng)
        w = blocked.shape[1]
        dist = dijkstra(grid_graph(blocked, False), directed=False,
                        indices=start[1] * w + start[0])[goal[1] * w + goal[0]]
        if not np.isfinite(dist):
            continue
        res = astar_search(blocked, start, goal, algorithm='adaptive')
        assert_valid(res.cells, blocked, start, goal, False)
        assert step_costs(res.cells) >= dist - 1e-9
        assert res.cost_m == pytest.approx(step_costs(res.cells))


def test_corner_cutting_rule():
    # the only way on is the diagonal between two blocked cells that touch at a corner
    blocked = np.array([[0, 1, 1],
                        [1, 0, 1],
                        [1, 1, 0]], dtype=bool)
    with pytest.raises(NoPathError):
        astar_search(blocked, (0, 0), (2, 2))
    res = astar_search(blocked, (0, 0), (2, 2), corner_cutting=True)
    assert res.cells.tolist() == [[0, 0], [1, 1], [2, 2]]
    assert res.cost_m == pytest.approx(2 * math.sqrt(2))
    # one free side is not enough either: both orthogonal neighbours must be free
    blocked = np.array([[0, 0], [1, 0]], dtype=bool)
    res = astar_search(blocked, (0, 0), (1, 1))
    assert res.cells.tolist() == [[0, 0], [1, 0], [1, 1]]


def test_unreachable_goal_terminates_after_one_search():
    blocked = np.zeros((200, 200), dtype=bool)
    blocked[90:111, 90] = blocked[90:111, 110] = True
    blocked[90, 90:111] = blocked[110, 90:111] = True  # a closed box around the goal
    with pytest.raises(NoPathError, match='cells searched'):
        astar_search(blocked, (5, 5), (100, 100), algorithm='adaptive')
    with pytest.raises(NoPathError):
        astar_search(blocked, (5, 5), (100, 100))


def test_start_equals_goal_and_bad_input():
    blocked = np.zeros((4, 5), dtype=bool)
    res = astar_search(blocked, (2, 1), (2, 1))
    assert res.cells.tolist() == [[2, 1]] and res.expanded == 1 and res.cost_m == 0.0
    with pytest.raises(ConfigError):
        astar_search(blocked, (5, 0), (0, 0))
    blocked[0, 0] = True
    with pytest.raises(ConfigError):
        astar_search(blocked, (0, 0), (2, 2))
    with pytest.raises(ConfigError):
        astar_search(blocked, (1, 1), (2, 2), algorithm='dijkstra')
    with pytest.raises(ConfigError):
        astar_search(blocked, (1, 1), (2, 2), heuristic='manhattan')


def test_adaptive_expands_fewer_nodes_on_the_paper_map():
    from fusion_nav.core.maps.map_io import load_map
    grid = load_map(PAPER_MAP)
    blocked = grid.blocked_mask(0.3)
    start, goal = tuple(grid.world_to_cell((5.0, 2.0))), tuple(grid.world_to_cell((23.0, 25.0)))
    assert start == (5, 2) and goal == (23, 25)
    trad = astar_search(blocked, start, goal, algorithm='astar')
    adapt = astar_search(blocked, start, goal, algorithm='adaptive')
    assert adapt.expanded <= 0.6 * trad.expanded
    assert adapt.cost_m >= trad.cost_m - 1e-9
