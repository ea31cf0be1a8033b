"""The obstacle layer's moving-obstacle filter (fusion_nav.core.navigation.obstacle_layer:
``skip_moving``, ``moving_margin``, ``_on_moving``, ``_clear_disc``) against references written
here: a fake tracker records what the layer feeds it and answers with chosen tracks and moving
mask, the expected grid is built beam by beam (the reference ray cast of
test_obstacle_layer_oracle) with the skipped returns and the cleared discs worked out by
distance loops; end to end, the real tracker and a disc crossing at a known speed seen by exact
synthetic scans (grid_oracles.exact_ranges)."""
from __future__ import annotations

import math

from grid_oracles import exact_ranges
import numpy as np
import pytest
from test_obstacle_layer_oracle import (
    _cell_of,
    _cells,
    _centre,
    _cleared,
    _footprint,
    _marks,
    random_beams,
)

from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.navigation.config import ObstacleLayerConfig, TrackerConfig
from fusion_nav.core.navigation.obstacle_layer import ObstacleLayer
from fusion_nav.core.navigation.tracker import TRACK_COLUMNS, ObstacleTracker

# ---------------------------------------------------------------- the fake tracker


class FakeTracker:
    """Stands in for ``ObstacleTracker``: records each ``update(t, pose, points)`` and each
    ``predicted(t)`` and ``reset()``, answers ``predicted`` with the chosen ``rows`` (K, 7)
    and ``moving_mask`` with ``flag(points)`` of the last points fed (all False without)."""

    def __init__(self, rows=(), flag=None, enabled: bool = True) -> None:
        self.cfg = TrackerConfig(enabled=enabled)
        self.rows = np.asarray(rows, float).reshape(-1, len(TRACK_COLUMNS))
        self.flag = flag
        self.updates: list[tuple[float, np.ndarray, np.ndarray]] = []
        self.predicted_at: list[float] = []
        self.resets = 0

    def update(self, t, pose, points):
        pts = np.array(points, float)
        self.updates.append((t, np.array(pose, float), pts))
        return np.full(len(pts), -1, dtype=np.int64)

    def predicted(self, t, hidden=True):
        self.predicted_at.append(t)
        return self.rows.copy()

    def moving_mask(self):
        pts = self.updates[-1][2]
        if self.flag is None:
            return np.zeros(len(pts), bool)
        return np.asarray(self.flag(pts), bool)

    def reset(self) -> None:
        self.resets += 1


def _flag_indices(*indices):
    """A moving mask flagging the fed points at these positions (in the order fed)."""
    return lambda pts: np.isin(np.arange(len(pts)), indices)


def _row(x, y, radius, vx=0.4, vy=0.0, sigma_pos=0.0625, sigma_vel=0.1):
    """A predicted track in TRACK_COLUMNS order: x, y, vx, vy, radius, sigma_pos, sigma_vel."""
    return (x, y, vx, vy, radius, sigma_pos, sigma_vel)


# ---------------------------------------------------------------- references


def _returns(pose, ranges, angles, range_min, range_max):
    """(beam, x, y) of every finite return within [range_min, range_max], in beam order."""
    x, y, yaw = pose
    out = []
    for k, (r, a) in enumerate(zip(ranges, angles)):
        r = float(r)
        if math.isfinite(r) and range_min <= r <= range_max:
            out.append((k, x + math.cos(float(a) + yaw) * r, y + math.sin(float(a) + yaw) * r))
    return out


def _near_a_track(px, py, rows, margin):
    """Does (px, py) lie within radius + margin of the centre of any track row?"""
    return any(math.hypot(px - row[0], py - row[1]) <= row[4] + margin for row in rows)


def _disc(shape, origin, res, x, y, radius):
    """Cells whose square comes closer than ``radius`` to (x, y) (none for radius <= 0)."""
    return _footprint(shape, origin, res, x, y, radius) if radius > 0.0 else set()


def _square_distance(origin, res, i, j, x, y):
    lo_x, lo_y = origin[0] + i * res, origin[1] + j * res
    return math.hypot(max(lo_x - x, 0.0, x - (lo_x + res)), max(lo_y - y, 0.0, y - (lo_y + res)))


# ---------------------------------------------------------------- whole scans, fake tracker

RES, ORIGIN = 0.25, (-2.0, 1.0)
RMIN, RMAX = 0.2, 7.0
SCAN_CFG = dict(mark_range=5.0, clear_range=6.0, static_tolerance=0.1, decay_time=0.0,
                footprint_radius=0.4, moving_margin=0.1)


def _scene(seed):
    rng = np.random.default_rng(seed)
    h, w = 28, 36
    data = np.where(rng.random((h, w)) < 0.06, 100, 0).astype(np.int8)
    data[9:19, 11:25] = 0
    pose = (ORIGIN[0] + 17.4 * RES, ORIGIN[1] + 13.7 * RES, 0.4)
    # some in range beyond mark_range: fed to the tracker, not marked
    angles, ranges = random_beams(rng, 72, (0.3, 6.5), 0.15, (7.5, 9.0))
    return rng, data, pose, ranges, angles


def _tracks_for(rng, hits, static, pose, ranges, angles):
    """Two tracks on returns that mark a cell, one far off the map, and a moving mask on
    three returns farther than a metre from every track."""
    marking = [n for n, (k, _, _) in enumerate(hits)
               if _marks(static, ORIGIN, RES, pose, ranges[[k]], angles[[k]], RMIN, RMAX,
                         SCAN_CFG['mark_range'], SCAN_CFG['static_tolerance'])]
    on = rng.choice(marking, 2, replace=False)
    rows = [_row(hits[n][1] + 0.12, hits[n][2] - 0.07, 0.2, vx=0.3, vy=-0.5) for n in on]
    rows.append(_row(-40.0, 3.0, 0.5))
    far = [n for n in marking
           if all(math.hypot(hits[n][1] - r[0], hits[n][2] - r[1]) > 1.0 for r in rows)]
    flagged = sorted(int(n) for n in rng.choice(far, 3, replace=False))
    return rows, flagged


@pytest.mark.parametrize('seed', [11, 12, 13])
@pytest.mark.parametrize('skip_moving, enabled', [(True, True), (False, True), (True, False)])
def test_update_with_a_fake_tracker_as_the_beam_by_beam_reference(seed, skip_moving, enabled):
    rng, data, pose, ranges, angles = _scene(seed)
    static = data == 100
    shape = data.shape
    layer = ObstacleLayer(GridMap(data, RES, (*ORIGIN, 0.0)),
                          ObstacleLayerConfig(skip_moving=skip_moving, **SCAN_CFG))
    hits = _returns(pose, ranges, angles, RMIN, RMAX)
    rows, flagged = _tracks_for(rng, hits, static, pose, ranges, angles)
    fake = layer.tracker = FakeTracker(rows, _flag_indices(*flagged), enabled)
    layer.marked[:] = (rng.random(shape) < 0.3) & ~static
    layer.seen[layer.marked] = 0.0
    before = _cells(layer.marked)
    t = 4.5
    new = layer.update(t, (*pose, 7.0), ranges, angles, RMIN, RMAX)

    margin = SCAN_CFG['moving_margin']
    active = skip_moving and enabled
    skipped = {k for n, (k, hx, hy) in enumerate(hits)
               if _near_a_track(hx, hy, rows, margin) or n in flagged} if active else set()
    kept = np.array([k for k in range(len(ranges)) if k not in skipped], int)
    marks = _marks(static, ORIGIN, RES, pose, ranges[kept], angles[kept], RMIN, RMAX,
                   SCAN_CFG['mark_range'], SCAN_CFG['static_tolerance'])
    every = _marks(static, ORIGIN, RES, pose, ranges, angles, RMIN, RMAX,
                   SCAN_CFG['mark_range'], SCAN_CFG['static_tolerance'])
    cleared = _cleared(shape, ORIGIN, RES, pose, ranges, angles, RMIN, RMAX,
                       SCAN_CFG['clear_range'])
    foot = _footprint(shape, ORIGIN, RES, pose[0], pose[1], SCAN_CFG['footprint_radius'])
    discs = set().union(*(_disc(shape, ORIGIN, RES, r[0], r[1], r[4] + margin)
                          for r in rows)) if active else set()
    expected = ((before - cleared) | marks) - foot - discs
    assert _cells(layer.marked) == expected
    fresh = (marks - (before - cleared)) - foot - discs
    assert sorted(_cell_of(ORIGIN, RES, px, py) for px, py in new) == sorted(fresh)
    for i, j in marks:
        assert layer.seen[j, i] == t
    if active:
        # the tracker saw this scan's returns, in beam order, from the pose (x, y, yaw)
        assert len(fake.updates) == 1
        got_t, got_pose, got_pts = fake.updates[0]
        assert got_t == t
        np.testing.assert_array_equal(got_pose, pose)
        np.testing.assert_allclose(got_pts, [(hx, hy) for _, hx, hy in hits], rtol=0,
                                   atol=1e-12)
        assert fake.predicted_at and set(fake.predicted_at) == {t}
        # the scene separates the terms: the mask skips marks outside every disc, the discs
        # forget earlier marks, some returns were fed that mark_range keeps from marking
        mask_only = {k for n, (k, _, _) in enumerate(hits) if n in flagged}
        assert (_marks(static, ORIGIN, RES, pose, ranges[sorted(mask_only)],
                       angles[sorted(mask_only)], RMIN, RMAX, SCAN_CFG['mark_range'],
                       SCAN_CFG['static_tolerance']) - discs) - marks
        assert (before - cleared - foot) & discs
        assert any(float(ranges[k]) > SCAN_CFG['mark_range'] for k, _, _ in hits)
    else:
        assert fake.updates == [] and fake.predicted_at == []
        # the returns on the tracks mark as any other
        on_tracks = [k for k, hx, hy in hits if _near_a_track(hx, hy, rows, margin)]
        assert (_marks(static, ORIGIN, RES, pose, ranges[on_tracks], angles[on_tracks], RMIN,
                       RMAX, SCAN_CFG['mark_range'], SCAN_CFG['static_tolerance'])
                - foot) & _cells(layer.marked)
    assert every - foot - discs


# ---------------------------------------------------------------- skip off, tracker off

FREE = np.zeros((16, 40), np.int8)             # 10 m x 4 m, 0.25 m cells, origin (0, 0)


def _free_layer(fake, **cfg):
    base = dict(decay_time=0.0, footprint_radius=0.0, moving_margin=0.125)
    base.update(cfg)
    layer = ObstacleLayer(GridMap(FREE, 0.25, (0.0, 0.0, 0.0)), ObstacleLayerConfig(**base))
    layer.tracker = fake
    return layer


@pytest.mark.parametrize('skip_moving, enabled', [(False, True), (True, False), (False, False)])
def test_without_the_filter_the_tracker_is_not_fed_and_moving_returns_mark(skip_moving,
                                                                           enabled):
    # a return in the middle of a track's disc, also flagged by the mask
    fake = FakeTracker([_row(3.0, 2.125, 0.3)], _flag_indices(0), enabled)
    layer = _free_layer(fake, skip_moving=skip_moving)
    layer.marked[8, 20] = True                                # under nothing that clears
    layer.marked[8, 13] = True                                # under the disc
    layer.update(0.0, (1.0, 2.125, 0.0), [2.0], [0.0], 0.1, 9.0)
    assert fake.updates == [] and fake.predicted_at == []
    assert _cells(layer.marked) == {(12, 8), (13, 8), (20, 8)}


# ---------------------------------------------------------------- the margin boundary

# One beam along +x or -x, its return 1.96875 m from the robot, nudged 0.05 m into the cell
# beyond a cell edge; the track's centre lies d from the return towards the robot, so that its
# cleared disc (radius + margin = 0.375 m) ends 0.03125 m short of that cell: whether the cell
# is marked shows whether the return was skipped.
BOUNDARY = [
    (0.0, (1.0, 2.125, 0.0), (12, 8)),                  # return at x = 2.96875
    (math.pi, (9.0, 2.125, 0.0), (27, 8)),              # return at x = 7.03125
]


@pytest.mark.parametrize('angle, pose, cell', BOUNDARY)
@pytest.mark.parametrize('d, skipped', [
    (0.375, True),                        # exactly radius + margin: the track's
    (0.375 - 2.0 ** -20, True),
    (0.375 + 2.0 ** -20, False),
    (0.36, True),
    (1.0, False),
])
def test_a_return_within_radius_plus_margin_of_a_track_marks_nothing(angle, pose, cell, d,
                                                                    skipped):
    r = 1.96875
    hx = pose[0] + math.cos(angle) * r
    cx = hx - math.cos(angle) * d
    # radius 0.25, vy 0 and sigma_pos 0.0625 in the row: only radius + 0.125 skips at d
    row = _row(cx, pose[1], 0.25, vx=0.4, vy=0.0, sigma_pos=0.0625)
    assert math.hypot(hx - cx, 0.0) == pytest.approx(d, rel=0, abs=1e-12)
    assert _near_a_track(hx, pose[1], [row], 0.125) == skipped
    fake = FakeTracker([row])
    layer = _free_layer(fake, moving_margin=0.125)
    layer.update(1.0, pose, [r], [angle], 0.1, 9.0)
    disc = _disc(FREE.shape, (0.0, 0.0), 0.25, cx, pose[1], 0.375)
    assert cell not in disc and _cell_of((0.0, 0.0), 0.25, hx + math.cos(angle) * 0.05,
                                         pose[1]) == cell
    assert _cells(layer.marked) == (set() if skipped else {cell})
    np.testing.assert_allclose(fake.updates[0][2], [(hx, pose[1])], rtol=0, atol=1e-12)


def test_a_return_near_a_track_but_not_in_the_mask_is_skipped():
    # the mask flags nothing; the return 0.36 m from the track's centre (radius 0.25 +
    # margin 0.125) is the track's, its cell 0.39 m from it is beyond the cleared disc
    fake = FakeTracker([_row(2.96875 - 0.36, 2.125, 0.25)], _flag_indices())
    layer = _free_layer(fake)
    layer.update(1.0, (1.0, 2.125, 0.0), [1.96875, 1.0], [0.0, math.pi / 2], 0.1, 9.0)
    assert _cells(layer.marked) == {(4, 12)}                  # only the beam upwards marks


def test_a_return_far_from_every_track_but_in_the_mask_is_skipped():
    # beams: no reading, a return flagged by the mask (the first point fed), a return not
    # flagged; the only track is far from both
    fake = FakeTracker([_row(8.0, 1.0, 0.25)], _flag_indices(0))
    layer = _free_layer(fake)
    ranges = [np.nan, 1.96875, 1.0]
    angles = [0.3, 0.0, math.pi / 2]
    layer.update(1.0, (1.0, 2.125, 0.0), ranges, angles, 0.1, 9.0)
    assert _cells(layer.marked) == {(4, 12)}
    np.testing.assert_array_equal(fake.updates[0][2], [(2.96875, 2.125), (1.0, 3.125)])
    # the mask on the other point instead
    fake = FakeTracker([_row(8.0, 1.0, 0.25)], _flag_indices(1))
    layer = _free_layer(fake)
    layer.update(1.0, (1.0, 2.125, 0.0), ranges, angles, 0.1, 9.0)
    assert _cells(layer.marked) == {(12, 8)}


# ---------------------------------------------------------------- the cleared discs


def test_marks_within_radius_plus_margin_of_a_track_are_forgotten():
    # a track at (2.0625, 2.125), radius 0.25, margin 0.125: cell (6, 8) is 0.3125 m away
    row = _row(2.0625, 2.125, 0.25, vx=0.4, vy=0.0, sigma_pos=0.0625)
    shape = FREE.shape
    fake = FakeTracker([row])
    layer = _free_layer(fake, moving_margin=0.125)
    layer.marked[:] = True
    layer.update(1.0, (9.0, 0.125, 0.0), [], [], 0.1, 9.0)        # the robot far away
    expected = _disc(shape, (0.0, 0.0), 0.25, row[0], row[1], 0.375)
    assert (6, 8) in expected - _disc(shape, (0.0, 0.0), 0.25, row[0], row[1], 0.25)
    assert (10, 8) not in expected          # its edge 0.4375 m away
    assert _cells(~layer.marked) == expected | {(36, 0)}          # and the robot's own cell
    assert len(fake.updates) == 1 and fake.updates[0][2].shape == (0, 2)


def test_a_later_update_forgets_the_marks_under_a_track():
    for skip_moving in (True, False):
        fake = FakeTracker()
        layer = _free_layer(fake, skip_moving=skip_moving)
        # two returns straight up from (1.0, 1.125) and (5.0, 1.125): cells (4, 8), (20, 8)
        layer.update(1.0, (1.0, 1.125, 0.0), [1.0], [math.pi / 2], 0.1, 9.0)
        layer.update(1.1, (5.0, 1.125, 0.0), [1.0], [math.pi / 2], 0.1, 9.0)
        assert _cells(layer.marked) == {(4, 8), (20, 8)}
        fake.rows = np.array([_row(*_centre((0.0, 0.0), 0.25, 4, 8), 0.05)])
        # a scan elsewhere: a return straight down from (8.0, 3.125)
        layer.update(1.2, (8.0, 3.125, 0.0), [1.0], [-math.pi / 2], 0.1, 9.0)
        left = {(20, 8), (32, 8)} if skip_moving else {(4, 8), (20, 8), (32, 8)}
        assert _cells(layer.marked) == left


@pytest.mark.parametrize('x, y, radius', [
    (1.125, 1.625, 0.375),         # at a cell centre: four cells touch the disc exactly
    (0.3, 1.95, 0.1),              # smaller than half a cell, near a corner: four cells
    (0.375, 2.125, 0.05),          # smaller than half a cell, at a centre: one cell
    (0.5, 2.0, 0.5),               # on a cell edge, twice the resolution
    (1.0, 2.0, 1.3),
    (-0.9, 2.0, 0.6),              # beside the left edge
    (-1.2, 0.3, 0.7),              # centre off the map below-left, the disc reaching in
    (3.1, 3.6, 0.45),              # centre off the map above-right
    (0.0, 3.55, 0.2),              # centre just above the top edge
    (-1.3, 2.0, 0.25),             # 0.05 m short of the left edge: nothing
    (-1.25, 2.0, 0.25),            # touching the left edge: nothing
    (10.0, 2.0, 0.5),              # far off the map: nothing
    (-5.0, -4.0, 0.5),
])
def test_clear_disc_forgets_the_cells_whose_square_overlaps_the_disc(x, y, radius):
    res, origin = 0.25, (-1.0, 0.5)
    shape = (12, 16)
    layer = ObstacleLayer(GridMap(np.zeros(shape, np.int8), res, (*origin, 0.0)))
    layer.marked[:] = True
    layer._clear_disc(x, y, radius)
    expected = set()
    for j in range(shape[0]):
        for i in range(shape[1]):
            if _square_distance(origin, res, i, j, x, y) < radius:
                expected.add((i, j))
    assert _cells(~layer.marked) == expected
    assert expected == _disc(shape, origin, res, x, y, radius)
    if (x, y, radius) in ((1.125, 1.625, 0.375), (0.5, 2.0, 0.5)):
        # cells exactly the radius away: kept
        assert any(_square_distance(origin, res, i, j, x, y) == radius
                   for j in range(shape[0]) for i in range(shape[1]))


def test_clear_disc_at_random_places_and_radii():
    rng = np.random.default_rng(21)
    res, origin = 0.25, (-1.0, 0.5)
    shape = (12, 16)
    layer = ObstacleLayer(GridMap(np.zeros(shape, np.int8), res, (*origin, 0.0)))
    sizes = []
    for x, y, radius in zip(rng.uniform(-1.6, 3.6, 40), rng.uniform(-0.1, 4.1, 40),
                            rng.uniform(0.02, 1.2, 40)):
        layer.marked[:] = True
        layer._clear_disc(x, y, radius)
        expected = {(i, j) for j in range(shape[0]) for i in range(shape[1])
                    if _square_distance(origin, res, i, j, x, y) < radius}
        assert _cells(~layer.marked) == expected, (x, y, radius)
        sizes.append(len(expected))
    assert min(sizes) == 0 and max(sizes) > 40


def test_clear_disc_on_a_rotated_map_clears_the_cells_around_its_centre():
    res, yaw = 0.5, 0.6
    origin = (0.3, -0.2, yaw)
    layer = ObstacleLayer(GridMap(np.zeros((12, 12), np.int8), res, origin))
    layer.marked[:] = True
    c, s = math.cos(yaw), math.sin(yaw)
    u, v = 3 * res + 0.02, 3 * res + 0.02        # map frame: inside cell (3, 3) by its corner
    x, y = origin[0] + c * u - s * v, origin[1] + s * u + c * v
    radius = 0.05
    expected = set()
    for j in range(12):
        for i in range(12):
            d = math.hypot(max(i * res - u, 0.0, u - (i + 1) * res),
                           max(j * res - v, 0.0, v - (j + 1) * res))
            if d < radius:
                expected.add((i, j))
    assert expected == {(2, 2), (2, 3), (3, 2), (3, 3)}
    layer._clear_disc(x, y, radius)
    assert _cells(~layer.marked) == expected


# ---------------------------------------------------------------- construction, reset


def test_the_tracker_takes_tracker_cfg_and_the_map():
    res, origin = 0.25, (-1.0, 0.5)
    data = np.zeros((12, 16), np.int8)
    data[6, 10] = 100
    grid = GridMap(data, res, (*origin, 0.0))
    tcfg = TrackerConfig(cluster_gap=0.3, min_points=4, enabled=False)
    layer = ObstacleLayer(grid, ObstacleLayerConfig(), tcfg)
    assert isinstance(layer.tracker, ObstacleTracker) and layer.tracker.cfg is tcfg
    assert ObstacleLayer(grid).tracker.cfg == TrackerConfig()
    # the tracker knows the map: distances to its occupied cell and to its edge, 0 off it
    # (a tracker without a map answers inf)
    at = [_centre(origin, res, 6, 6), _centre(origin, res, 1, 6), (-3.0, 1.0)]
    expected = [min(_square_distance(origin, res, 10, 6, *p),
                    p[0] - origin[0], p[1] - origin[1],
                    origin[0] + 16 * res - p[0], origin[1] + 12 * res - p[1]) for p in at[:2]]
    assert expected == [0.875, 0.375]
    np.testing.assert_allclose(layer.tracker.map_distance(np.array(at)), expected + [0.0],
                               rtol=0, atol=1e-12)
    assert np.isinf(ObstacleTracker(tcfg).map_distance(np.array(at))).all()


def test_reset_resets_the_tracker():
    fake = FakeTracker()
    layer = _free_layer(fake)
    layer.update(1.0, (1.0, 1.125, 0.0), [1.0], [math.pi / 2], 0.1, 9.0)
    assert layer.marked.any() and fake.resets == 0
    layer.reset()
    assert fake.resets == 1 and not layer.marked.any()


# ---------------------------------------------------------------- end to end, real tracker

E2E_RES, E2E_ORIGIN = 0.05, (-3.5, -2.5)
E2E_POSE = (0.3, 0.2, 0.4)
E2E_ANGLES = -math.pi + np.arange(720) * 2.0 * math.pi / 720        # sensor frame
E2E_BOX = (-2.2, -0.6, -1.8, 0.3)
DISC_R, DISC_V, DISC_START = 0.25, (0.1, 0.55), (2.0, -1.2)


def _disc_at(t):
    return (DISC_START[0] + DISC_V[0] * t, DISC_START[1] + DISC_V[1] * t, DISC_R)


def _run_e2e(skip_moving, tracker_cfg=None):
    """21 scans at 10 Hz from a still robot: the disc crossing at 0.56 m/s and the still box.
    Returns the layer and, per scan, the marks within the disc's radius + 0.15 m."""
    grid = GridMap(np.zeros((120, 140), np.int8), E2E_RES, (*E2E_ORIGIN, 0.0))
    layer = ObstacleLayer(grid, ObstacleLayerConfig(skip_moving=skip_moving), tracker_cfg)
    near = []
    for k in range(21):
        t = 0.1 * k
        disc = _disc_at(t)
        ranges = exact_ranges(E2E_POSE[:2], E2E_ANGLES + E2E_POSE[2], [disc], [E2E_BOX])
        layer.update(t, E2E_POSE, ranges, E2E_ANGLES, 0.05, 6.0)
        pts = layer.marked_points()
        near.append(int((np.hypot(pts[:, 0] - disc[0], pts[:, 1] - disc[1])
                         <= DISC_R + 0.15).sum()))
    return layer, near


def test_a_crossing_disc_leaves_no_marks_with_the_filter_a_still_box_does():
    static = np.zeros((120, 140), bool)
    box_ranges = exact_ranges(E2E_POSE[:2], E2E_ANGLES + E2E_POSE[2], [], [E2E_BOX])
    cfg = ObstacleLayerConfig()
    box = _marks(static, E2E_ORIGIN, E2E_RES, E2E_POSE, box_ranges, E2E_ANGLES, 0.05, 6.0,
                 cfg.mark_range, cfg.static_tolerance)
    assert len(box) >= 10
    path = np.array([_disc_at(t)[:2] for t in np.linspace(0.0, 2.0, 201)])

    def near_path(layer):
        pts = layer.marked_points()
        d = np.hypot(pts[:, None, 0] - path[None, :, 0], pts[:, None, 1] - path[None, :, 1])
        return int((d.min(axis=1, initial=np.inf) <= DISC_R + 0.15).sum())

    on, near_on = _run_e2e(True)
    # the tracker follows the disc: one moving track at its place and speed
    rows = on.tracker.predicted(2.0)
    assert rows.shape == (1, 7)
    disc = _disc_at(2.0)
    assert math.hypot(rows[0, 0] - disc[0], rows[0, 1] - disc[1]) < 0.05
    assert math.hypot(rows[0, 2] - DISC_V[0], rows[0, 3] - DISC_V[1]) < 0.1
    # once tracked, no mark near the disc; at the end only the box, exactly as one scan of it
    assert near_on[5:] == [0] * 16
    assert near_path(on) == 0
    assert _cells(on.marked) == box
    # without the filter, or with tracking disabled: the disc's last positions are marked
    off, near_off = _run_e2e(False)
    disabled, near_disabled = _run_e2e(True, TrackerConfig(enabled=False))
    assert min(near_off[5:]) >= 25 and near_disabled == near_off
    np.testing.assert_array_equal(disabled.marked, off.marked)
    assert near_path(off) >= 25
    assert box <= _cells(off.marked) and _cells(on.marked) <= _cells(off.marked)
    assert len(disabled.tracker.predicted(2.0)) == 0 and len(off.tracker.predicted(2.0)) == 0
    # a reset forgets the marks and the tracks
    on.reset()
    assert not on.marked.any() and on.tracker.predicted(2.0).shape == (0, 7)


def test_a_disc_hidden_behind_a_box_clears_no_mark_in_its_shadow():
    """A disc crosses at 0.6 m/s behind a box (both unknown to the map); the tracker predicts
    it on while no beam reaches it (``TrackerConfig.occluded_time``). A mark in the box's
    shadow on the disc's way, which no beam can clear, stays: the layer forgets marks under
    the discs the scan saw, not under hidden ones."""
    grid = GridMap(np.zeros((120, 140), np.int8), 0.05, (-1.0, -3.0, 0.0))
    layer = ObstacleLayer(grid, ObstacleLayerConfig(decay_time=60.0))
    angles = -math.pi + np.arange(720) * 2.0 * math.pi / 720
    box, pose = (2.0, -0.45, 2.3, 0.45), (0.0, 0.0, 0.0)     # hides it while |y| < 0.66
    mark = (4.0, 0.0)
    i, j = (int(v) for v in grid.world_to_cell(np.array([mark]))[0])
    hidden_over_mark = 0
    for k in range(61):
        t = 0.1 * k
        disc = (4.0, -1.8 + 0.6 * t, 0.3)
        if k == 1:
            layer.marked[j, i], layer.seen[j, i] = True, t      # an earlier mark, in shadow
        ranges = exact_ranges(pose[:2], angles, [disc], [box])
        layer.update(t, pose, ranges, angles, 0.05, 8.0)
        for tr in layer.tracker.moving():
            if tr.last_seen < t and math.hypot(tr.x[0] - mark[0], tr.x[1] - mark[1]) < 0.2:
                hidden_over_mark += 1
    assert hidden_over_mark >= 3                 # the hidden disc was predicted over the mark
    assert layer.marked[j, i]
