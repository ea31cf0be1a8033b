"""Independent oracles for the planner: the paper map's Table 1 pinned to exact figures, a
reference A* written here (heapq, eq. 1-5), and a collision check that shares no code with
``GridCollision`` (dense sampling of the segment with a tiny square, against the grid)."""
from __future__ import annotations

import heapq
import math
from pathlib import Path

from grid_oracles import first_touch, reachable
import numpy as np
import pytest

from fusion_nav.core import load_map, plan_path
from fusion_nav.core.errors import NoPathError
from fusion_nav.core.maps.grid import GridMap

PAPER_MAP = Path(__file__).resolve().parents[1] / 'maps' / 'paper_30x30.yaml'
SQRT2 = math.sqrt(2.0)


def reference_astar(blocked: np.ndarray, start, goal, adaptive: bool):
    """A* on the 8-connected grid without corner cutting, Euclidean h (eq. 2); f = g + h
    (eq. 1) or f = g + (h / max(g, 1)) * h (eq. 3-5). Returns (cost, expanded, cells)."""
    height, width = blocked.shape
    gx, gy = goal

    def h(x, y):
        return math.hypot(gx - x, gy - y)

    g = {start: 0.0}
    parent = {start: None}
    closed = set()
    heap = [(0.0, start)]
    while heap:
        _, cur = heapq.heappop(heap)
        if cur in closed:
            continue
        closed.add(cur)
        if cur == goal:
            cells = []
            while cur is not None:
                cells.append(cur)
                cur = parent[cur]
            return g[goal], len(closed), cells[::-1]
        x, y = cur
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                nx, ny = x + dx, y + dy
                if (dx, dy) == (0, 0) or not (0 <= nx < width and 0 <= ny < height):
                    continue
                if blocked[ny, nx] or (nx, ny) in closed:
                    continue
                if dx and dy and (blocked[y, nx] or blocked[ny, x]):
                    continue            # no corner cutting
                ng = g[cur] + (SQRT2 if dx and dy else 1.0)
                if ng < g.get((nx, ny), math.inf):
                    g[(nx, ny)] = ng
                    parent[(nx, ny)] = cur
                    hn = h(nx, ny)
                    f = ng + (hn / max(ng, 1.0)) * hn if adaptive else ng + hn
                    heapq.heappush(heap, (f, (nx, ny)))
    return math.inf, len(closed), []


@pytest.fixture(scope='module')
def paper():
    return load_map(PAPER_MAP)


# (algorithm, postprocess, smoothing) -> expanded, straight and diagonal raw steps,
# length [m], turning angle [deg], turning points of the returned path
TABLE1 = {
    ('astar', False, False): (284, 15, 14, 34.798989873, 630.0, 11),
    ('astar', True, False): (284, 15, 14, 34.086751883, 368.972626615, 6),
    ('adaptive', False, False): (148, 13, 16, 35.627416998, 630.0, 9),
    ('adaptive', True, False): (148, 13, 16, 34.111234205, 374.036243468, 6),
    ('adaptive', True, True): (148, 13, 16, 33.237138567, 361.724589444, 31),
}


@pytest.mark.parametrize('key', sorted(TABLE1))
def test_table1_figures_pinned(paper, key):
    algorithm, postprocess, smoothing = key
    nodes, straight, diagonal, length, turning, points = TABLE1[key]
    r = plan_path(paper, (5.0, 2.0), (23.0, 25.0), algorithm=algorithm,
                  postprocess=postprocess, smoothing=smoothing)
    steps = np.abs(np.diff(paper.world_to_cell(r.raw_path), axis=0)).sum(axis=1)
    assert r.expanded == nodes
    assert ((steps == 1).sum(), (steps == 2).sum()) == (straight, diagonal)
    assert r.raw_length_m == pytest.approx(straight + diagonal * SQRT2, abs=1e-9)
    assert r.length_m == pytest.approx(length, abs=1e-6)
    assert r.turning_angle_deg == pytest.approx(turning, abs=1e-6)
    assert r.turning_points == points


@pytest.mark.parametrize('algorithm', ['astar', 'adaptive'])
def test_search_matches_the_reference_on_the_paper_map(paper, algorithm):
    blocked = paper.blocked_mask(0.0)
    cost, expanded, cells = reference_astar(blocked, (5, 2), (23, 25), algorithm == 'adaptive')
    r = plan_path(paper, (5.0, 2.0), (23.0, 25.0), algorithm=algorithm, postprocess=False)
    assert r.raw_length_m == pytest.approx(cost, abs=1e-9)
    assert r.expanded == expanded
    assert paper.world_to_cell(r.raw_path).tolist() == [list(c) for c in cells]


def random_grid(rng: np.random.Generator, size: int, density: float) -> GridMap:
    data = np.where(rng.random((size, size)) < density, 100, 0).astype(np.int8)
    return GridMap(data, 1.0, (0.0, 0.0, 0.0))


def free_pair(rng: np.random.Generator, blocked: np.ndarray):
    free = np.argwhere(~blocked)
    a, b = free[rng.choice(len(free), 2, replace=False)]
    return (int(a[1]), int(a[0])), (int(b[1]), int(b[0]))


def test_search_matches_the_reference_on_random_grids():
    """'astar': the reference's optimal cost on every pair. 'adaptive': its heap may break
    ties in f another way than heapq does, so the cost and the expanded count agree on most
    pairs, not all (measured: 96 % and 93 %; with f computed from the parent's g: 50 % and
    14 %). "No path" exactly when the reference finds none."""
    rng = np.random.default_rng(11)
    pairs = same_cost = same_expanded = 0
    for _ in range(120):
        grid = random_grid(rng, 24, 0.3)
        blocked = grid.blocked_mask(0.0)
        s, t = free_pair(rng, blocked)
        xy = grid.cell_to_world([s, t])
        cost, _, _ = reference_astar(blocked, s, t, adaptive=False)
        try:
            r = plan_path(grid, xy[0], xy[1], algorithm='astar', postprocess=False)
        except NoPathError:
            assert cost == math.inf
            with pytest.raises(NoPathError):
                plan_path(grid, xy[0], xy[1], algorithm='adaptive', postprocess=False)
            continue
        assert r.raw_length_m == pytest.approx(cost, abs=1e-9)
        cost, expanded, _ = reference_astar(blocked, s, t, adaptive=True)
        r = plan_path(grid, xy[0], xy[1], algorithm='adaptive', postprocess=False)
        pairs += 1
        same_cost += abs(r.raw_length_m - cost) < 1e-9
        same_expanded += r.expanded == expanded
    assert pairs >= 80
    assert same_cost >= 0.9 * pairs and same_expanded >= 0.85 * pairs


def test_pruned_and_smoothed_paths_never_touch_a_blocked_cell():
    """Checked by sampling against the grid itself, not by the planner's own GridCollision."""
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(140):
        grid = random_grid(rng, 30, 0.25)
        blocked = grid.blocked_mask(0.0)
        s, t = free_pair(rng, blocked)
        xy = grid.cell_to_world([s, t])
        try:
            r = plan_path(grid, xy[0], xy[1], algorithm='adaptive')
        except NoPathError:
            assert not reachable(blocked, s, t)
            continue
        assert first_touch(blocked, grid, r.raw_path) == -1
        assert first_touch(blocked, grid, r.key_points) == -1
        assert first_touch(blocked, grid, r.path) == -1
        checked += 1
    assert checked >= 60


def test_inflated_plans_keep_the_robot_radius_from_occupied_cells():
    """With a robot radius, every point of the returned path is at least the radius minus
    half a cell's diagonal from every occupied cell centre (distance computed here)."""
    rng = np.random.default_rng(8)
    data = np.zeros((60, 60), dtype=np.int8)
    for _ in range(25):
        x, y = rng.integers(0, 55, 2)
        data[y:y + rng.integers(1, 6), x:x + rng.integers(1, 6)] = 100
    grid = GridMap(data, 0.1, (0.0, 0.0, 0.0))
    occ = grid.cell_to_world(np.argwhere(data >= 65)[:, ::-1])
    radius = 0.25
    planned = 0
    for _ in range(30):
        free = grid.blocked_mask(radius)
        s, t = free_pair(rng, free)
        xy = grid.cell_to_world([s, t])
        try:
            r = plan_path(grid, xy[0], xy[1], robot_radius=radius)
        except NoPathError:
            continue
        seg = r.path
        dense = np.concatenate([np.linspace(seg[k], seg[k + 1], 20) for k in range(len(seg) - 1)])
        d = np.sqrt(((dense[:, None, :] - occ[None, :, :]) ** 2).sum(-1)).min()
        assert d >= radius - 0.5 * SQRT2 * grid.resolution - 1e-9
        planned += 1
    assert planned >= 10
