"""Douglas-Peucker (Section 2.2.2) and its line-of-sight checker, each branch against an oracle
written here: brute-force point-segment distances, the recursion written out by hand on small
paths, a rotated map frame computed from the cell centres, and a sampled segment check."""
from __future__ import annotations

import math

from grid_oracles import touches_blocked
import numpy as np
import pytest
from test_postprocess import make_grid

from fusion_nav.core.errors import ConfigError
from fusion_nav.core.planning.douglas_peucker import (
    GridCollision,
    douglas_peucker,
    douglas_peucker_indices,
    point_segment_distance,
)


def brute_distance(p, a, b, n: int = 20001) -> float:
    """Distance from p to the segment a-b as the minimum over a dense sampling of the segment
    (error at most half the sample spacing)."""
    t = np.linspace(0.0, 1.0, n)[:, None]
    pts = np.asarray(a, float) + t * (np.asarray(b, float) - np.asarray(a, float))
    return float(np.min(np.hypot(*(pts - np.asarray(p, float)).T)))


@pytest.mark.parametrize('a, b', [((0.0, 0.0), (1.0, 0.0)),      # |ab|^2 = 1 exactly
                                  ((1.0, 2.0), (4.0, -2.0)),
                                  ((2.0, 2.0), (2.0, 2.0)),      # a point
                                  ((-3.0, 0.5), (-3.0, 0.5 + 1e-3))])
def test_point_segment_distance_equals_brute_force(a, b):
    rng = np.random.default_rng(1)
    pts = rng.uniform(-6.0, 6.0, size=(60, 2))
    # points before a, beyond b and beside the segment, in both directions along it
    d = np.subtract(b, a)
    pts = np.vstack([pts, np.add(a, -2.0 * d + (0.3, 0.0)), np.add(b, 1.5 * d + (0.0, 0.2)),
                     np.add(a, 0.5 * d + (0.0, 1.0))])
    got = point_segment_distance(pts, np.asarray(a, float), np.asarray(b, float))
    spacing = float(np.hypot(*d)) / 20000
    want = [brute_distance(p, a, b) for p in pts]
    np.testing.assert_allclose(got, want, atol=spacing + 1e-12)


def test_douglas_peucker_keeps_the_farthest_point_and_recurses():
    # hand-run recursion on this path:
    # chord 0-6 (the x axis): distances 1, 0, 3, 0, 0.2 -> split at 3
    # chord 0-3 (along (1, 1)): |x - y| / sqrt 2 -> point 1: 0, point 2: sqrt 2 -> split at 2
    # chord 0-2 (the x axis): point 1 at 1
    # chord 3-6 (along (1, -1)): |x + y - 6| / sqrt 2 -> point 4: sqrt 2 -> split at 4
    # chord 4-6: point 5 at 0.2
    pts = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 3.0], [4.0, 0.0], [5.0, 0.2],
                    [6.0, 0.0]])
    assert douglas_peucker_indices(pts, 0.1).tolist() == [0, 1, 2, 3, 4, 5, 6]
    assert douglas_peucker_indices(pts, 1.2).tolist() == [0, 2, 3, 4, 6]
    assert douglas_peucker_indices(pts, 1.5).tolist() == [0, 3, 6]
    assert douglas_peucker_indices(pts, 3.5).tolist() == [0, 6]
    # threshold 0 is allowed and keeps every point, collinear ones too (0 < 0 is false)
    line = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 1.0]])
    assert douglas_peucker_indices(line, 0.0).tolist() == [0, 1, 2, 3]
    assert douglas_peucker_indices(line, 1e-9).tolist() == [0, 2, 3]


def test_a_point_at_exactly_the_threshold_is_kept():
    # step 4 drops the stretch only when its farthest point is closer than the threshold
    pts = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])
    assert douglas_peucker_indices(pts, 1.0).tolist() == [0, 1, 2]
    assert douglas_peucker_indices(pts, np.nextafter(1.0, 2.0)).tolist() == [0, 2]


def test_short_paths():
    assert douglas_peucker_indices(np.zeros((0, 2)), 1.0).tolist() == []
    assert douglas_peucker_indices([[1.0, 2.0]], 1.0).tolist() == [0]
    assert douglas_peucker_indices([[1.0, 2.0], [3.0, 4.0]], 1.0).tolist() == [0, 1]
    # three collinear points: the middle one goes
    assert douglas_peucker_indices([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], 0.1).tolist() == [0, 2]


def test_key_points_are_floats_taken_from_the_input():
    key = douglas_peucker([[0, 0], [1, 0], [2, 0], [2, 3]], 0.1)
    assert key.dtype == np.float64
    assert key.tolist() == [[0.0, 0.0], [2.0, 0.0], [2.0, 3.0]]


@pytest.mark.parametrize('points', [np.zeros((4, 3)), np.zeros(4), np.zeros((2, 2, 2)),
                                    [[0.0, 0.0], [np.inf, 1.0]]])
def test_bad_points_are_refused(points):
    with pytest.raises(ConfigError, match=r'points must be a finite \(N, 2\) array, got shape'):
        douglas_peucker_indices(points, 1.0)


@pytest.mark.parametrize('threshold', [-0.1, math.nan, math.inf])
def test_bad_threshold_is_refused(threshold):
    with pytest.raises(ConfigError, match=r'd_threshold must be a finite distance >= 0 \[m\]'):
        douglas_peucker_indices([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]], threshold)


def test_collision_checker_refuses_a_mask_that_does_not_fit():
    grid = make_grid(np.zeros((4, 5), dtype=bool))
    for mask in (np.zeros((5, 4), dtype=bool), np.zeros((4, 5), dtype=np.uint8)):
        with pytest.raises(ConfigError, match=r'blocked mask must be bool of shape \(4, 5\)'):
            GridCollision(grid, mask)
    for clearance in (-0.01, 0.51, math.nan):
        with pytest.raises(ConfigError, match=r'clearance must lie in \[0, 0.5\] cells'):
            GridCollision(grid, np.zeros((4, 5), dtype=bool), clearance=clearance)


@pytest.mark.parametrize('yaw', [0.0, 1.0, -2.5])
def test_cells_of_a_rotated_map(yaw):
    """Continuous cell coordinates on a map whose origin is rotated: the world position of
    cell coordinates (u, v) is origin + R(yaw) (u, v) * resolution (the map_server
    convention); the checker must invert exactly that."""
    res, ox, oy = 0.25, 2.0, -1.0
    rng = np.random.default_rng(4)
    blocked = rng.random((12, 16)) < 0.25
    grid = make_grid(blocked, res, (ox, oy, yaw))
    col = GridCollision(grid, blocked)
    uv = rng.uniform(-1.0, 17.0, size=(50, 2))
    c, s = math.cos(yaw), math.sin(yaw)
    world = np.column_stack([ox + res * (c * uv[:, 0] - s * uv[:, 1]),
                             oy + res * (s * uv[:, 0] + c * uv[:, 1])])
    np.testing.assert_allclose(col.to_cells(world), uv, atol=1e-9)
    # segments on the rotated map agree with a sampled check in cell coordinates
    disagree = 0
    for _ in range(150):
        p, q = rng.uniform(0.0, (16.0, 12.0), size=(2, 2))
        wp, wq = (np.array([ox + res * (c * v[0] - s * v[1]), oy + res * (s * v[0] + c * v[1])])
                  for v in (p, q))
        disagree += col.segment_free(wp, wq) == touches_blocked(blocked, p, q)
    assert disagree == 0


def test_single_point_paths_check_their_cell():
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[1, 2] = True                       # row 1, column 2: x in [2, 3), y in [1, 2)
    col = GridCollision(make_grid(blocked), blocked)
    assert not col.path_free([[2.5, 1.5]])
    assert not col.path_free((2.5, 1.5))
    assert col.path_free([[0.5, 1.5]])
    assert col.path_free([[0.5, 1.5], [1.5, 1.5]])
    assert not col.path_free([[0.5, 1.5], [2.5, 1.5]])
    assert col.segments_free([[0.5, 0.5], [2.5, 0.5], [2.5, 2.5]]).tolist() == [True, False]


def test_the_corner_rule_reaches_every_check():
    # two blocked cells touching at a corner; the diagonal through that corner
    blocked = np.zeros((2, 2), dtype=bool)
    blocked[0, 1] = blocked[1, 0] = True
    grid = make_grid(blocked)
    diagonal = [[0.5, 0.5], [1.5, 1.5]]
    for corner_cutting, free in ((False, False), (True, True)):
        col = GridCollision(grid, blocked, corner_cutting=corner_cutting)
        assert col.segment_free(*diagonal) is free
        assert col.segments_free(diagonal).tolist() == [free]
        assert col.path_free(diagonal) is free


def test_a_single_point_is_checked_at_its_own_cell():
    # the cell at (col 1, row 1) is blocked; the points beside it on either axis are free
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[1, 1] = True
    col = GridCollision(make_grid(blocked), blocked)
    assert col.path_free([[0.5, 1.5]]) and col.path_free([[1.5, 0.5]])
    assert col.path_free([[2.5, 1.5]]) and col.path_free([[1.5, 2.5]])
    assert not col.path_free([[1.5, 1.5]])
