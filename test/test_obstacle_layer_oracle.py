"""The obstacle layer (fusion_nav.core.navigation.obstacle_layer) against references written
here: beam sampling and hit marking cell by cell, the footprint as the cells a disc overlaps,
decay times, pose interpolation by hand and the blocked mask by a brute-force distance loop."""
from __future__ import annotations

from decimal import Decimal
import math

import numpy as np
import pytest

from fusion_nav.core.errors import ConfigError
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.navigation.config import ObstacleLayerConfig
from fusion_nav.core.navigation.obstacle_layer import ObstacleLayer, pose_at

# ---------------------------------------------------------------- references


def _cell_of(origin, res, px, py):
    """(i, j) of a world point, by the cell edges origin + k * res."""
    return math.floor((px - origin[0]) / res), math.floor((py - origin[1]) / res)


def _centre(origin, res, i, j):
    return origin[0] + (i + 0.5) * res, origin[1] + (j + 0.5) * res


def _reaches(ranges, res, range_min, range_max, clear_range):
    """How far each beam clears: half a cell before a valid return, min(range_max,
    clear_range) for +inf (no return), nothing for any other reading."""
    out = []
    for r in ranges:
        r = float(r)
        if math.isfinite(r) and range_min <= r <= range_max:
            out.append(min(r - 0.5 * res, clear_range))
        elif r == math.inf:
            out.append(min(range_max, clear_range))
        else:
            out.append(0.0)
    return out


def _cleared(shape, origin, res, pose, ranges, angles, range_min, range_max, clear_range):
    """Cells the beams clear: samples every half cell from the robot, up to each beam's reach;
    the samples are a common set k * res / 2 below the longest reach (an open end)."""
    x, y, yaw = pose
    reaches = _reaches(ranges, res, range_min, range_max, clear_range)
    longest = max(reaches, default=0.0)
    step = 0.5 * res
    cells = set()
    for reach, ang in zip(reaches, angles):
        a = float(ang) + yaw
        k = 0
        while k * step < longest and k * step <= reach:
            i, j = _cell_of(origin, res, x + math.cos(a) * k * step, y + math.sin(a) * k * step)
            if 0 <= i < shape[1] and 0 <= j < shape[0]:
                cells.add((i, j))
            k += 1
    return cells


def _marks(static, origin, res, pose, ranges, angles, range_min, range_max, mark_range, tol):
    """Cells valid returns within mark_range mark: the cell a fifth of a cell beyond the return,
    unless a static cell or the map's outside lies within the square of half-side
    max(tol, res / 10) around the return, or the cell itself is static or off the map."""
    x, y, yaw = pose
    h, w = static.shape
    e = max(tol, 0.1 * res)
    cells = set()
    for r, ang in zip(ranges, angles):
        r, a = float(r), float(ang) + yaw
        if not (math.isfinite(r) and range_min <= r <= range_max and r <= mark_range):
            continue
        hx, hy = x + math.cos(a) * r, y + math.sin(a) * r
        i0, j0 = _cell_of(origin, res, hx - e, hy - e)
        i1, j1 = _cell_of(origin, res, hx + e, hy + e)
        explained = any(not (0 <= i < w and 0 <= j < h) or static[j, i]
                        for i in range(i0, i1 + 1) for j in range(j0, j1 + 1))
        if explained:
            continue
        d = r + 0.2 * res
        i, j = _cell_of(origin, res, x + math.cos(a) * d, y + math.sin(a) * d)
        if 0 <= i < w and 0 <= j < h and not static[j, i]:
            cells.add((i, j))
    return cells


def _footprint(shape, origin, res, x, y, radius):
    """Cells whose square comes closer than ``radius`` to (x, y), and the robot's own cell."""
    cells = set()
    own = _cell_of(origin, res, x, y)
    if 0 <= own[0] < shape[1] and 0 <= own[1] < shape[0]:
        cells.add(own)
    for j in range(shape[0]):
        for i in range(shape[1]):
            lo_x, lo_y = origin[0] + i * res, origin[1] + j * res
            dx = max(lo_x - x, 0.0, x - (lo_x + res))
            dy = max(lo_y - y, 0.0, y - (lo_y + res))
            if math.hypot(dx, dy) < radius:
                cells.add((i, j))
    return cells


def _cells(mask):
    return {(int(i), int(j)) for j, i in zip(*np.nonzero(mask))}


def _layer(data, res, origin, **cfg):
    return ObstacleLayer(GridMap(np.asarray(data, np.int8), res, origin),
                         ObstacleLayerConfig(**cfg))


# ---------------------------------------------------------------- update: random scans

SCAN_CFG = dict(mark_range=5.0, clear_range=6.0, static_tolerance=0.1, decay_time=0.0,
                footprint_radius=0.4)


def _random_scene(seed):
    rng = np.random.default_rng(seed)
    h, w, res, origin = 24, 30, 0.25, (-2.0, 1.0, 0.0)
    data = np.where(rng.random((h, w)) < 0.08, 100, 0).astype(np.int8)
    data[8:16, 10:20] = 0
    pose = (origin[0] + 15.3 * res, origin[1] + 11.6 * res, 0.7)
    angles, ranges = random_beams(rng, 80, (0.0, 8.0), 0.2, (7.0, 9.0))
    return data, res, origin, pose, ranges, angles


def random_beams(rng, n: int, span, below: float, above):
    """``n`` random beam angles and ranges: uniform in ``span``, and about one in eight each
    +inf, NaN, in [0, ``below``) (under range_min), in ``above`` (over range_max) and -inf."""
    angles = rng.uniform(-math.pi, math.pi, n)
    ranges = rng.uniform(span[0], span[1], n)
    kind = rng.integers(0, 8, n)
    ranges[kind == 0] = np.inf
    ranges[kind == 1] = np.nan
    ranges[kind == 2] = rng.uniform(0.0, below, (kind == 2).sum())
    ranges[kind == 3] = rng.uniform(above[0], above[1], (kind == 3).sum())
    ranges[kind == 4] = -np.inf
    return angles, ranges


@pytest.mark.parametrize('seed', [1, 2, 3])
@pytest.mark.parametrize('premarked', [False, True])
def test_update_marks_and_clears_as_the_reference_ray_cast(seed, premarked):
    data, res, origin, pose, ranges, angles = _random_scene(seed)
    layer = _layer(data, res, origin, **SCAN_CFG)
    static = data == 100
    shape = data.shape
    if premarked:
        layer.marked[:] = ~static
        layer.seen[~static] = 0.0
    before = _cells(layer.marked)
    rmin, rmax = 0.2, 7.0
    new = layer.update(3.0, pose, ranges, angles, rmin, rmax)
    cleared = _cleared(shape, origin, res, pose, ranges, angles, rmin, rmax,
                       SCAN_CFG['clear_range'])
    marks = _marks(static, origin, res, pose, ranges, angles, rmin, rmax,
                   SCAN_CFG['mark_range'], SCAN_CFG['static_tolerance'])
    foot = _footprint(shape, origin, res, pose[0], pose[1], SCAN_CFG['footprint_radius'])
    expected = ((before - cleared) | marks) - foot
    assert marks and cleared - foot and (before & cleared or not premarked)
    assert _cells(layer.marked) == expected
    fresh = (marks - (before - cleared)) - foot
    assert {_cell_of(origin, res, px, py) for px, py in new} == fresh
    assert len(new) == len(fresh)
    for px, py in new:                                   # the returned points are cell centres
        i, j = _cell_of(origin, res, px, py)
        assert (px, py) == pytest.approx(_centre(origin, res, i, j), abs=1e-12)
    for i, j in marks:
        assert layer.seen[j, i] == 3.0                   # even if the footprint cleared it
    if not premarked:
        assert (layer.seen[layer.marked] == 3.0).all()


def test_update_takes_only_x_y_yaw_of_a_longer_pose():
    data, res, origin, pose, ranges, angles = _random_scene(4)
    a = _layer(data, res, origin, **SCAN_CFG)
    b = _layer(data, res, origin, **SCAN_CFG)
    np.testing.assert_array_equal(a.update(0.0, (*pose, 0.9), ranges, angles, 0.2, 7.0),
                                  b.update(0.0, np.array(pose), ranges, angles, 0.2, 7.0))
    np.testing.assert_array_equal(a.marked, b.marked)
    assert a.marked.any()


def test_an_empty_scan_changes_nothing_but_the_footprint():
    layer = _layer(np.zeros((6, 8), np.int8), 0.5, (0.0, 0.0, 0.0), decay_time=0.0,
                   footprint_radius=0.0)
    layer.marked[:] = True
    new = layer.update(1.0, (1.2, 1.3, 0.0), [], [], 0.1, 5.0)
    assert new.shape == (0, 2)
    assert _cells(~layer.marked) == {(2, 2)}


def test_scan_shape_mismatch_is_a_config_error():
    layer = _layer(np.zeros((6, 8), np.int8), 0.5, (0.0, 0.0, 0.0))
    with pytest.raises(ConfigError, match=r'one angle per range, got \(2,\) and \(3,\)'):
        layer.update(0.0, (1.0, 1.0, 0.0), [1.0, 2.0], [0.0, 0.1, 0.2], 0.1, 5.0)


# ---------------------------------------------------------------- update: boundaries

CORRIDOR = np.zeros((5, 20), np.int8)          # 10 m x 2.5 m, 0.5 m cells


def _corridor(**cfg):
    base = dict(decay_time=0.0, footprint_radius=0.0)
    base.update(cfg)
    return _layer(CORRIDOR, 0.5, (0.0, 0.0, 0.0), **base)


@pytest.mark.parametrize('r, rmin, rmax, mark_range, cell', [
    (1.0, 1.0, 3.0, 5.0, 4),             # exactly range_min: a return
    (3.0, 0.5, 3.0, 5.0, 8),             # exactly range_max: a return
    (2.5, 0.5, 4.0, 2.5, 7),             # exactly mark_range: marked
])
def test_returns_at_the_range_limits_mark(r, rmin, rmax, mark_range, cell):
    layer = _corridor(mark_range=mark_range)
    new = layer.update(0.0, (1.1, 1.25, 0.0), [r], [0.0], rmin, rmax)
    assert _cells(layer.marked) == {(cell, 2)}             # 1.1 + r + 0.1 lies in this cell
    np.testing.assert_allclose(new, [[cell * 0.5 + 0.25, 1.25]])


@pytest.mark.parametrize('r', [0.99, 3.01, np.nan, -np.inf, 50.0])
def test_invalid_readings_neither_mark_nor_clear(r):
    layer = _corridor(mark_range=5.0, clear_range=8.0)
    layer.marked[2, 3:] = True
    layer.update(0.0, (1.1, 1.25, 0.0), [r], [0.0], 1.0, 3.0)
    assert _cells(layer.marked) == {(i, 2) for i in range(3, 20)}


def test_no_return_clears_to_the_smaller_of_range_max_and_clear_range():
    for rmax, clear_range, last in ((3.0, 8.0, 7), (8.0, 2.0, 5)):
        layer = _corridor(clear_range=clear_range)
        layer.marked[2, :] = True
        layer.update(0.0, (1.1, 1.25, 0.0), [np.inf], [0.0], 0.1, rmax)
        # samples at 1.1 + k * 0.25 below 1.1 + reach (the one longest beam's open end)
        assert _cells(layer.marked) == {(i, 2) for i in range(20) if i < 2 or i > last}


def test_a_beam_clears_the_sample_at_its_reach_unless_it_is_the_longest():
    # reach 2.0 - 0.25 = 1.75 from x = 0.8: the sample at 2.55 is alone in cell 5
    layer = _corridor(mark_range=1.0, clear_range=8.0)
    layer.marked[2, 5] = True
    layer.update(0.0, (0.8, 1.25, 0.0), [2.0, np.inf], [0.0, math.pi / 2], 0.1, 5.0)
    assert not layer.marked.any()
    # the only beam: reach 0.5 - 0.125 = 0.375 from x = 0.2, the sample at 0.575 is not taken
    layer = _layer(np.zeros((4, 8), np.int8), 0.25, (0.0, 0.0, 0.0), mark_range=0.4,
                   decay_time=0.0, footprint_radius=0.0)
    layer.marked[1, 2] = True
    layer.update(0.0, (0.2, 0.3, 0.0), [0.5], [0.0], 0.1, 5.0)
    assert _cells(layer.marked) == {(2, 1)}


def test_static_tolerance_square_corners_and_centre():
    res = 0.5
    # static cells diagonal to the return: each corner of the tolerance square alone
    for di, dj in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
        data = np.zeros((5, 20), np.int8)
        data[2 + dj, 6 + di] = 100
        layer = _layer(data, res, (0.0, 0.0, 0.0), static_tolerance=0.1, decay_time=0.0,
                       footprint_radius=0.0)
        # a return at (3.0 + 0.25 + 0.17 di, 1.25 + 0.17 dj) along a beam from (1.1, y)
        hx, hy = 3.25 + 0.17 * di, 1.25 + 0.17 * dj
        layer.update(0.0, (1.1, hy, 0.0), [hx - 1.1], [0.0], 0.1, 9.0)
        assert not layer.marked.any(), (di, dj)
        # slightly farther than the tolerance: marked
        hx, hy = 3.25 + 0.14 * di, 1.25 + 0.14 * dj
        layer.update(0.0, (1.1, hy, 0.0), [hx - 1.1], [0.0], 0.1, 9.0)
        assert _cells(layer.marked) == {_cell_of((0.0, 0.0), res, hx + 0.1, hy)}, (di, dj)
    # a tolerance over half a cell: a return inside a one-cell pillar is that pillar even when
    # no corner of the square falls in it
    data = np.zeros((5, 20), np.int8)
    data[2, 6] = 100
    layer = _layer(data, res, (0.0, 0.0, 0.0), static_tolerance=0.3, decay_time=0.0,
                   footprint_radius=0.0)
    layer.update(0.0, (1.1, 1.25, 0.0), [3.45 - 1.1], [0.0], 0.1, 9.0)
    assert not layer.marked.any()


def test_the_tolerance_is_at_least_a_tenth_of_a_cell():
    data = np.zeros((5, 20), np.int8)
    data[4, :] = 100                                  # a wall from y = 2.0
    for gap, marked in ((0.04, False), (0.06, True), (0.15, True)):
        layer = _layer(data, 0.5, (0.0, 0.0, 0.0), static_tolerance=0.0, decay_time=0.0,
                       footprint_radius=0.0)
        layer.update(0.0, (1.1, 2.0 - gap, 0.0), [2.1], [0.0], 0.1, 9.0)   # along the wall
        assert layer.marked.any() == marked, gap


def test_the_maps_edge_explains_a_return():
    layer = _corridor(static_tolerance=0.1)
    layer.update(0.0, (1.1, 0.05, 0.0), [2.1], [0.0], 0.1, 9.0)    # 0.05 m from y = 0
    assert not layer.marked.any()
    layer.update(0.0, (1.1, 0.15, 0.0), [2.1], [0.0], 0.1, 9.0)    # 0.15 m from it
    assert _cells(layer.marked) == {(6, 0)}


def test_float32_scans_are_computed_in_double_precision():
    free = np.zeros((8, 8), np.int8)
    # the return 2.8f nudged 0.2 m: 2.99999995 in double precision, 3.0 in single
    layer = _layer(free, 1.0, (0.0, 0.0, 0.0), decay_time=0.0, footprint_radius=0.0)
    r = np.array([2.8], np.float32)
    layer.update(0.0, (0.0, 4.5, 0.0), r, [0.0], 0.1, 7.0)
    assert _cells(layer.marked) == {(math.floor(float(r[0]) + 0.2), 4)} == {(2, 4)}
    # a float32 angle plus the yaw: the nudged return 1e-8 m below the edge y = 3
    layer = _layer(free, 1.0, (0.0, 0.0, 0.0), decay_time=0.0, footprint_radius=0.0)
    a = np.array([0.05], np.float32)
    th = float(a[0]) + 0.1
    y = 3.0 - 1e-8 - math.sin(th) * 5.2
    layer.update(0.0, (0.5, y, 0.1), [5.0], a, 0.1, 7.0)
    assert _cells(layer.marked) == {(math.floor(0.5 + math.cos(th) * 5.2), 2)}


def test_config_is_used_and_checked():
    cfg = ObstacleLayerConfig(mark_range=1.5, decay_time=0.0, footprint_radius=0.0)
    assert ObstacleLayer(GridMap(CORRIDOR, 0.5, (0.0, 0.0, 0.0)), cfg).cfg is cfg
    with pytest.raises(ConfigError, match='^cfg must be an ObstacleLayerConfig, got dict$'):
        ObstacleLayer(GridMap(CORRIDOR, 0.5), {'mark_range': 1.0})


def test_config_mark_range_limits_marking():
    cfg = ObstacleLayerConfig(mark_range=1.5, decay_time=0.0, footprint_radius=0.0)
    data = np.zeros((5, 20), np.int8)
    layer = ObstacleLayer(GridMap(data, 0.5, (0.0, 0.0, 0.0)), cfg)
    layer.update(0.0, (5.1, 1.25, 0.0), [2.0, 1.4], [0.0, math.pi], 0.1, 9.0)   # 2 m > 1.5 m
    assert _cells(layer.marked) == {_cell_of((0.0, 0.0), 0.5, 5.1 - 1.4 - 0.1, 1.25)}


# ---------------------------------------------------------------- footprint


@pytest.mark.parametrize('res, radius, x, y', [
    (0.25, 0.4, 3.13, 1.71),
    (0.1, 0.35, 0.07, 2.93),             # beside the left and top edges
    (1.0, 1.0, 7.2, 0.6),                # beside the right and bottom edges, r / res integer
    (0.5, 0.9, 1.23, 0.72),
])
def test_footprint_clears_the_cells_the_disc_overlaps(res, radius, x, y):
    h, w = round(3.0 / res), round(8.0 / res)
    layer = _layer(np.zeros((h, w), np.int8), res, (0.0, 0.0, 0.0), decay_time=0.0,
                   footprint_radius=radius)
    layer.marked[:] = True
    layer.update(0.0, (x, y, 0.0), [], [], 0.1, 5.0)
    foot = _footprint((h, w), (0.0, 0.0), res, x, y, radius)
    assert _cells(~layer.marked) == foot
    assert len(foot) > 1


def test_footprint_touching_a_cell_does_not_clear_it():
    layer = _layer(np.zeros((4, 4), np.int8), 1.0, (0.0, 0.0, 0.0), decay_time=0.0,
                   footprint_radius=0.5)
    layer.marked[:] = True
    layer.update(0.0, (1.5, 0.5, 0.0), [], [], 0.1, 5.0)         # 0.5 m from cells 0, 2 (row 0)
    assert _cells(~layer.marked) == {(1, 0)}


def test_footprint_with_an_origin_off_zero_and_off_the_map():
    layer = _layer(np.zeros((6, 10), np.int8), 0.5, (-3.0, 2.0, 0.0), decay_time=0.0,
                   footprint_radius=0.6)
    layer.marked[:] = True
    layer.update(0.0, (-1.4, 3.1, 0.0), [], [], 0.1, 5.0)
    assert _cells(~layer.marked) == _footprint((6, 10), (-3.0, 2.0), 0.5, -1.4, 3.1, 0.6)
    layer.marked[:] = True
    for pose in ((-6.85, 3.1, 0.0), (-10.0, 3.1, 0.0), (10.0, 3.1, 0.0), (-1.4, -0.85, 0.0),
                 (-1.4, -5.0, 0.0), (-1.4, 9.0, 0.0)):
        layer.update(0.0, pose, [], [], 0.1, 5.0)              # far off the map: no effect
        assert layer.marked.all()


def test_without_footprint_only_the_own_cell_is_cleared():
    layer = _layer(np.zeros((6, 10), np.int8), 0.5, (0.0, 0.0, 0.0), decay_time=0.0,
                   footprint_radius=0.0)
    layer.marked[:] = True
    layer.update(0.0, (3.9, 0.6, 0.0), [], [], 0.1, 5.0)
    assert _cells(~layer.marked) == {(7, 1)}


# ---------------------------------------------------------------- decay, reset, clear_around


def _one_mark(layer, t):
    return layer.update(t, (1.1, 1.25, 0.0), [2.0], [0.0], 0.1, 9.0)


def test_decay_forgets_marks_seen_more_than_decay_time_ago():
    layer = _corridor(decay_time=2.0)
    assert np.isneginf(layer.seen).all() and not layer.marked.any()
    _one_mark(layer, 0.0)
    assert _cells(layer.marked) == {(6, 2)} and layer.seen[2, 6] == 0.0
    layer.decay(2.0)                                   # exactly decay_time ago: kept
    assert layer.marked[2, 6]
    _one_mark(layer, 1.0)                              # seen again
    assert layer.seen[2, 6] == 1.0
    layer.decay(3.0)
    assert layer.marked[2, 6]
    layer.update(3.25, (1.1, 1.25, 0.0), [], [], 0.1, 9.0)    # update decays too
    assert not layer.marked.any() and np.isneginf(layer.seen).all()


def test_a_short_decay_time_and_no_decay():
    layer = _corridor(decay_time=0.5)
    _one_mark(layer, 0.0)
    layer.decay(0.6)
    assert not layer.marked.any() and np.isneginf(layer.seen[2, 6])
    layer = _corridor(decay_time=0.0)
    _one_mark(layer, 0.0)
    layer.decay(1e6)
    assert _cells(layer.marked) == {(6, 2)} and layer.seen[2, 6] == 0.0


def test_reset_forgets_every_mark():
    layer = _corridor()
    _one_mark(layer, 5.0)
    layer.update(5.0, (1.1, 1.25, 0.0), [1.5], [math.pi / 2], 0.1, 9.0)
    assert layer.marked.sum() == 1            # off the map above: only one mark
    layer.reset()
    assert not layer.marked.any() and np.isneginf(layer.seen).all()


def test_clear_around_forgets_the_marks_with_centres_within_radius():
    rng = np.random.default_rng(7)
    res, origin = 0.5, (-1.0, 2.0)
    layer = _layer(np.zeros((16, 22), np.int8), res, (*origin, 0.0), decay_time=0.0)
    assert layer.clear_around((0.0, 0.0), 5.0) == 0
    layer.marked[:] = rng.random((16, 22)) < 0.4
    layer.seen[layer.marked] = 4.0
    centre = _centre(origin, res, 9, 7)
    # cells 3 columns right and 3, 4 up: 1.5 m and 2.5 m (3-4-5) from the centre
    layer.marked[7, 12] = layer.marked[11, 12] = layer.marked[12, 12] = True
    before = _cells(layer.marked)
    near = {(i, j) for i, j in before
            if math.hypot(_centre(origin, res, i, j)[0] - centre[0],
                          _centre(origin, res, i, j)[1] - centre[1]) <= 2.5}
    assert (12, 7) in near and (12, 11) in near and (12, 12) not in near
    assert layer.clear_around(np.array(centre), 2.5) == len(near) > 5
    assert _cells(layer.marked) == before - near
    assert all(np.isneginf(layer.seen[j, i]) for i, j in near)
    assert (layer.seen[layer.marked] == 4.0).all()
    left = _cells(layer.marked)
    assert layer.clear_around([centre[0] + 3.0, centre[1] - 1.0], 1.5) == len(
        {(i, j) for i, j in left if math.hypot(_centre(origin, res, i, j)[0] - centre[0] - 3.0,
                                               _centre(origin, res, i, j)[1] - centre[1] + 1.0)
         <= 1.5})


def test_marked_points_are_the_centres_of_the_marks():
    res, origin = 0.5, (-1.0, 2.0)
    layer = _layer(np.zeros((6, 9), np.int8), res, (*origin, 0.0))
    assert layer.marked_points().shape == (0, 2)
    for cells in ({(0, 0), (8, 5), (3, 1)}, {(4, 2), (1, 3)}):
        layer.reset()
        for i, j in cells:
            layer.marked[j, i] = True
        pts = layer.marked_points()
        assert pts.shape == (len(cells), 2)
        assert sorted(map(tuple, pts.tolist())) == sorted(_centre(origin, res, i, j)
                                                          for i, j in cells)


# ---------------------------------------------------------------- blocked


def _brute_blocked(data, marked, res, radius, allow_unknown):
    h, w = data.shape
    obstacles = [(j, i) for j in range(h) for i in range(w) if data[j, i] == 100 or marked[j, i]]
    out = np.zeros((h, w), bool)
    for j in range(h):
        for i in range(w):
            if data[j, i] == -1 and not allow_unknown:
                out[j, i] = True
                continue
            out[j, i] = any(math.sqrt(((oj - j) * res) ** 2 + ((oi - i) * res) ** 2)
                            <= radius + 1e-9 for oj, oi in obstacles)
    return out


BLOCK_DATA = np.zeros((18, 24), np.int8)
BLOCK_DATA[5, 7] = BLOCK_DATA[12, 3] = 100
BLOCK_DATA[9, 15:18] = -1
BLOCK_DATA[0, 20] = -1


def _block_layer():
    layer = ObstacleLayer(GridMap(BLOCK_DATA, 0.1, (0.0, 0.0, 0.0)))
    for j, i in ((0, 11), (17, 5), (8, 0), (13, 23), (9, 9), (10, 9)):
        layer.marked[j, i] = True
    return layer


@pytest.mark.parametrize('radius', [0.0, 0.25, 0.3])
@pytest.mark.parametrize('allow_unknown', [False, True])
def test_blocked_is_the_static_map_or_marks_inflated(radius, allow_unknown):
    layer = _block_layer()
    got = layer.blocked(radius, allow_unknown)
    np.testing.assert_array_equal(got, _brute_blocked(BLOCK_DATA, layer.marked, 0.1, radius,
                                                      allow_unknown))
    assert not got.flags.writeable
    with pytest.raises(ValueError):
        got[0, 0] = True


def test_blocked_exactly_at_the_radius_and_by_default_unknown():
    layer = _block_layer()
    d = math.sqrt(0.2 ** 2 + 0.1 ** 2)
    radius = d - 1e-9
    for _ in range(8):                         # the float whose radius + 1e-9 is that distance
        if radius + 1e-9 < d:
            radius = math.nextafter(radius, 1.0)
        elif radius + 1e-9 > d:
            radius = math.nextafter(radius, 0.0)
    assert radius + 1e-9 == d
    got = layer.blocked(radius)
    np.testing.assert_array_equal(got, _brute_blocked(BLOCK_DATA, layer.marked, 0.1, radius,
                                                      False))
    assert got[12, 10] and not got[12, 11]          # (2, 1) cells from the mark (10, 9)


def test_blocked_is_cached_until_the_marks_change():
    layer = _block_layer()
    a = layer.blocked(0.2, False)
    assert layer.blocked(0.2, False) is a
    b = layer.blocked(0.2, True)                  # other options: computed for them
    np.testing.assert_array_equal(b, _brute_blocked(BLOCK_DATA, layer.marked, 0.1, 0.2, True))
    assert layer.blocked(0.2, True) is b
    layer.marked[9, 9] = False
    layer.marked[3, 20] = True
    c = layer.blocked(0.2, True)
    np.testing.assert_array_equal(c, _brute_blocked(BLOCK_DATA, layer.marked, 0.1, 0.2, True))
    assert layer.blocked(0.2, True) is c
    layer.reset()
    np.testing.assert_array_equal(layer.blocked(0.2), _brute_blocked(
        BLOCK_DATA, layer.marked, 0.1, 0.2, False))


# ---------------------------------------------------------------- pose_at


def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _lerp(t0, p0, t1, p1, t):
    f = (t - t0) / (t1 - t0)
    return [p0[0] + f * (p1[0] - p0[0]), p0[1] + f * (p1[1] - p0[1]),
            p0[2] + f * _wrap(p1[2] - p0[2])]


POSES = [(10.0, (1.0, -2.0, 0.3)), (10.4, (3.0, 5.0, -2.9)), (10.5, (-4.0, 6.5, 2.0)),
         (12.0, (0.0, 0.0, 0.0)), (12.3, (2.0, 1.0, 1.0))]


@pytest.mark.parametrize('t', [10.1, 10.37, 10.45, 12.2])
def test_pose_at_interpolates_x_y_and_the_shortest_yaw(t):
    k = next(n for n, (tn, _) in enumerate(POSES) if tn > t)
    expected = _lerp(*POSES[k - 1], *POSES[k], t)
    np.testing.assert_allclose(pose_at(POSES, t), expected, rtol=0, atol=1e-12)


def test_pose_at_exact_stamps_within_a_millisecond():
    for tn, p in POSES:
        for dt in (0.0, 0.0009, -0.0009):
            got = pose_at(POSES, tn + dt)
            np.testing.assert_array_equal(got, p)
            assert got.dtype == np.float64
    # just over a millisecond off: interpolated
    poses = [(0.0, (0.0, 0.0, 0.0)), (0.25, (10.0, 20.0, 1.0))]
    np.testing.assert_allclose(pose_at(poses, 0.00101), _lerp(*poses[0], *poses[1], 0.00101),
                               rtol=0, atol=1e-12)
    t = 0.001
    assert abs(poses[0][0] - t) == 1e-3
    np.testing.assert_allclose(pose_at(poses, t), _lerp(*poses[0], *poses[1], t), rtol=0,
                               atol=1e-12)
    assert pose_at(poses, t)[0] != 0.0


def test_pose_at_gaps_and_ends():
    assert pose_at(POSES, 11.0) is None                   # 10.5 .. 12.0: 1.5 s apart
    assert pose_at(POSES, 9.9) is None                    # no pose before
    assert pose_at(POSES, 12.5) is None                   # no newer pose yet
    assert pose_at([], 1.0) is None
    poses = [(0.0, (0.0, 0.0, 0.0)), (0.5, (1.0, 2.0, 0.5)), (1.5, (3.0, 3.0, 0.5))]
    np.testing.assert_allclose(pose_at(poses, 0.2), [0.4, 0.8, 0.2], rtol=0, atol=1e-12)
    assert pose_at(poses, 1.0) is None                    # 1 s gap, default max_gap 0.5 s
    np.testing.assert_allclose(pose_at(poses, 1.0, max_gap=1.0), [2.0, 2.5, 0.5], rtol=0,
                               atol=1e-12)
    assert pose_at(poses, 1.0, max_gap=0.99) is None


def test_pose_at_converts_any_real_numbers_to_float():
    # integers and decimals (a JSON log read with parse_float=Decimal)
    poses = [(Decimal('1.0'), (Decimal('1.5'), 2, Decimal('0.25'))),
             (Decimal('1.2'), (Decimal('2.5'), 4, Decimal('-0.25')))]
    for t, p in poses:
        got = pose_at(poses, float(t))
        assert got.dtype == np.float64
        np.testing.assert_array_equal(got, [float(v) for v in p])
    np.testing.assert_allclose(pose_at(poses, 1.05), [1.75, 2.5, 0.125], rtol=0, atol=1e-12)
    assert pose_at(poses, 1.05).dtype == np.float64
