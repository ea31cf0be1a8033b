"""Douglas-Peucker and B-spline post-processing: never in collision, eq. 16 against scipy."""
from __future__ import annotations

from grid_oracles import first_touch, reachable
import numpy as np
import pytest
from scipy.interpolate import BSpline

from fusion_nav.core.errors import ConfigError, NoPathError
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.planning.astar import astar_search
from fusion_nav.core.planning.bspline import (
    bspline_basis,
    bspline_curve,
    clamped_uniform_knots,
    densify,
    smooth_path,
)
from fusion_nav.core.planning.douglas_peucker import (
    GridCollision,
    douglas_peucker,
    douglas_peucker_indices,
)


def make_grid(blocked: np.ndarray, resolution: float = 1.0, origin=(0.0, 0.0, 0.0)) -> GridMap:
    return GridMap(np.where(blocked, 100, 0).astype(np.int8), resolution, origin)


def sampled_hits(grid: GridMap, blocked: np.ndarray, p, q, n: int = 4000) -> bool:
    """Brute force: does a dense sampling of the segment p-q touch a blocked or off-map cell?"""
    t = np.linspace(0.0, 1.0, n)[:, None]
    cells = grid.world_to_cell(np.asarray(p) + t * (np.asarray(q) - np.asarray(p)))
    inside = grid.in_bounds(cells)
    if not inside.all():
        return True
    return bool(blocked[cells[:, 1], cells[:, 0]].any())


def zigzag_map() -> np.ndarray:
    """A 1-cell-wide serpentine corridor: the adversarial case for shortcuts and curves."""
    blocked = np.ones((15, 15), dtype=bool)
    blocked[1, 1:14] = False
    blocked[1:6, 13] = False
    blocked[5, 1:14] = False
    blocked[5:10, 1] = False
    blocked[9, 1:14] = False
    blocked[9:14, 13] = False
    blocked[13, 1:14] = False
    return blocked


def test_segment_check_is_a_supercover():
    rng = np.random.default_rng(3)
    blocked = rng.random((20, 20)) < 0.2
    grid = make_grid(blocked, 0.25, (-1.0, 2.0, 0.0))
    col = GridCollision(grid, blocked)
    for _ in range(400):
        p, q = rng.uniform((-1.0, 2.0), (4.0, 7.0), size=(2, 2))
        if sampled_hits(grid, blocked, p, q):
            assert not col.segment_free(p, q)
    # along a row of cell centres the traversal is exact: free iff no sampled cell is blocked
    for j in range(20):
        p, q = grid.cell_to_world([(0, j), (19, j)])
        assert col.segment_free(p, q) == (not blocked[j].any())


def test_segment_through_a_corner():
    blocked = np.array([[0, 1], [1, 0]], dtype=bool)
    grid = make_grid(blocked)
    assert not GridCollision(grid, blocked).segment_free((0.5, 0.5), (1.5, 1.5))
    assert GridCollision(grid, blocked, corner_cutting=True).segment_free((0.5, 0.5), (1.5, 1.5))
    assert not GridCollision(grid, blocked).segment_free((0.5, 0.5), (0.5, 3.0))  # leaves the map


def test_clearance_sweeps_a_square():
    blocked = np.zeros((5, 5), dtype=bool)
    blocked[2, 2] = True  # the cell [2, 3) x [2, 3)
    grid = make_grid(blocked)
    p, q = (0.5, 1.8), (4.5, 1.8)  # passes 0.2 below the blocked cell
    assert GridCollision(grid, blocked).segment_free(p, q)
    assert GridCollision(grid, blocked, clearance=0.1).segment_free(p, q)
    assert not GridCollision(grid, blocked, clearance=0.3).segment_free(p, q)
    # a path through cell centres keeps half a cell: free even with the largest clearance
    assert GridCollision(grid, blocked, clearance=0.5).segment_free((0.5, 1.5), (4.5, 1.5))
    assert GridCollision(grid, blocked, clearance=0.5).segment_free((1.5, 0.5), (1.5, 4.5))
    with pytest.raises(ConfigError):
        GridCollision(grid, blocked, clearance=0.7)


def test_douglas_peucker_steps():
    line = np.column_stack([np.arange(10.0), np.zeros(10)])
    assert douglas_peucker(line, 0.1).tolist() == [[0.0, 0.0], [9.0, 0.0]]
    bend = np.array([[0, 0], [1, 0.2], [2, 0], [3, 2.0], [4, 0]], dtype=float)
    # point 3 lies 2 m from the chord: kept (step 5); point 1 at 0.2 m only when below threshold
    assert douglas_peucker_indices(bend, 0.5).tolist() == [0, 2, 3, 4]
    assert douglas_peucker_indices(bend, 0.1).tolist() == [0, 1, 2, 3, 4]
    assert douglas_peucker_indices(bend, 5.0).tolist() == [0, 4]
    assert douglas_peucker(bend[:1], 1.0).tolist() == [[0.0, 0.0]]
    with pytest.raises(ConfigError):
        douglas_peucker(bend, -1.0)
    with pytest.raises(ConfigError):
        douglas_peucker(np.array([[0.0, np.nan], [1.0, 1.0]]), 1.0)


@pytest.mark.parametrize('threshold', [0.5, 1.5, 1e9])
def test_douglas_peucker_never_shortcuts_through_obstacles(threshold):
    blocked = zigzag_map()
    grid = make_grid(blocked)
    col = GridCollision(grid, blocked)
    raw = grid.cell_to_world(astar_search(blocked, (1, 1), (1, 13)).cells)
    key = douglas_peucker(raw, threshold, col)
    assert np.array_equal(key[0], raw[0]) and np.array_equal(key[-1], raw[-1])
    assert col.path_free(key)
    assert len(key) >= 8  # the serpentine has 7 bends
    # without the collision check a huge threshold keeps only the ends: that line is blocked
    assert not col.path_free(douglas_peucker(raw, 1e9))


def random_plans(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        h, w = rng.integers(10, 40, size=2)
        blocked = rng.random((h, w)) < rng.uniform(0.1, 0.35)
        free = np.argwhere(~blocked)
        a, b = free[rng.choice(len(free), 2, replace=False)]
        cc = bool(rng.integers(2))
        try:
            cells = astar_search(blocked, (a[1], a[0]), (b[1], b[0]), corner_cutting=cc).cells
        except NoPathError:
            assert not reachable(blocked, (a[1], a[0]), (b[1], b[0]), cc)
            continue
        grid = make_grid(blocked, float(rng.choice([0.05, 1.0])), (-3.0, 1.5, 0.0))
        yield grid, blocked, grid.cell_to_world(cells), cc


def test_postprocess_never_in_collision_on_random_maps():
    n = 0
    for grid, blocked, raw, cc in random_plans(5, 80):
        col = GridCollision(grid, blocked, corner_cutting=cc)
        key = douglas_peucker(raw, 1.5 * grid.resolution, col)
        assert col.path_free(key)
        path, _ = smooth_path(key, grid.resolution, col)
        assert col.path_free(path)
        assert np.allclose(path[0], raw[0]) and np.allclose(path[-1], raw[-1])
        if not cc:  # (with corner cutting a split point can fall on a cut corner: key points kept)
            assert first_touch(blocked, grid, key) == -1 and first_touch(blocked, grid, path) == -1
            assert np.hypot(*np.diff(path, axis=0).T).max() <= 1.5 * grid.resolution + 1e-9
        n += 1
    assert n >= 30


def test_bspline_repairs_the_serpentine():
    blocked = zigzag_map()
    grid = make_grid(blocked)
    col = GridCollision(grid, blocked)
    raw = grid.cell_to_world(astar_search(blocked, (1, 1), (1, 13)).cells)
    key = douglas_peucker(raw, 1.5, col)
    free_curve = bspline_curve(key, np.linspace(0, 1, 400))
    assert not col.path_free(free_curve)  # the plain spline cuts the corridor's corners
    path, smoothed = smooth_path(key, 1.0, col)
    assert col.path_free(path)
    assert smoothed


def test_basis_partition_of_unity_and_matches_scipy():
    for n_ctrl in (4, 5, 9):
        knots = clamped_uniform_knots(n_ctrl)
        for u in np.linspace(0.0, 1.0, 23):
            values = np.array([bspline_basis(i, 4, u, knots) for i in range(n_ctrl)])
            assert values.sum() == pytest.approx(1.0)
            assert (values >= -1e-12).all()
            for i in range(n_ctrl):
                ref = BSpline.basis_element(knots[i:i + 5], extrapolate=False)(u)
                ref = 0.0 if np.isnan(ref) else float(ref)
                if u < 1.0:  # scipy's basis elements are open at the right end
                    assert values[i] == pytest.approx(ref, abs=1e-12)


def test_curve_is_eq_17():
    rng = np.random.default_rng(0)
    ctrl = rng.uniform(0, 10, size=(7, 2))
    knots = clamped_uniform_knots(len(ctrl))
    u = np.linspace(0.0, 1.0, 31)
    manual = np.array([[sum(ctrl[i, d] * bspline_basis(i, 4, x, knots) for i in range(len(ctrl)))
                        for d in range(2)] for x in u])
    assert np.allclose(bspline_curve(ctrl, u), manual)
    assert np.allclose(bspline_curve(ctrl, [0.0, 1.0]), ctrl[[0, -1]])


def test_densify_keeps_the_line():
    poly = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 1.0]])
    dense = densify(poly, 1.0)
    assert dense.tolist() == [[0, 0], [1, 0], [2, 0], [3, 0], [3, 1]]
    with pytest.raises(ConfigError):
        smooth_path(poly, 0.0)
