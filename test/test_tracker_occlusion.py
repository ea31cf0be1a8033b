"""Tracks hidden behind something nearer: kept and predicted on, not dropped as unseen
(exact synthetic scans, ray-cast here, not by the simulator)."""
from __future__ import annotations

import math

from grid_oracles import exact_ranges
import numpy as np
import pytest
from test_tracker import cast

from fusion_nav.core.navigation.config import TrackerConfig
from fusion_nav.core.navigation.tracker import ObstacleTracker, occluded


def shadowed(origin, centre, radius, discs, boxes, separation=0.3):
    """Oracle: the beam from ``origin`` through ``centre`` meets one of ``discs``/``boxes``
    nearer than the disc's near side, at a point more than radius + separation from it."""
    o, c = np.asarray(origin, float), np.asarray(centre, float)
    rel = c - o
    ang = math.atan2(rel[1], rel[0])
    r = float(exact_ranges(o, np.array([ang]), discs, boxes)[0])
    if not math.isfinite(r):
        return False
    hit = o + r * np.array([math.cos(ang), math.sin(ang)])
    return r < math.hypot(*rel) - radius and math.hypot(*(hit - c)) > radius + separation


@pytest.mark.parametrize('scene, centre, expect', [
    (([(2.0, 0.0, 0.3)], []), (4.0, 0.0), True),             # a disc in front of it
    (([], [(2.0, -0.5, 2.2, 0.5)]), (4.0, 0.1), True),       # a wall piece in front of it
    (([], [(5.0, -3.0, 5.2, 3.0)]), (4.0, 0.0), False),      # a wall behind it: beams pass
    (([], []), (4.0, 0.0), False),                          # nothing: beams pass
    (([(4.0, 0.0, 0.3)], []), (4.0, 0.0), False),            # its own side is there
    (([], [(3.5, -0.2, 3.55, 0.2)]), (4.0, 0.0), False),     # right against it: not apart
    (([(2.0, 1.0, 0.3)], []), (4.0, 0.0), False),            # something off its bearing
])
def test_occluded_against_the_beam_through_the_centre(scene, centre, expect):
    discs, boxes = scene
    pts = cast((0.0, 0.0), discs, boxes, beams=720)
    assert shadowed((0.0, 0.0), centre, 0.3, discs, boxes) is expect      # the oracle agrees
    assert occluded(np.zeros(2), pts, np.asarray(centre, float), 0.3, 12.0) is expect


def test_occluded_matches_the_beam_oracle_on_random_scenes():
    rng = np.random.default_rng(7)
    checked = hidden = 0
    for _ in range(300):
        discs = [(*rng.uniform(-5, 5, 2), rng.uniform(0.2, 0.5)) for _ in range(3)]
        centre = rng.uniform(-6, 6, 2)
        radius = 0.3
        if any(math.hypot(x - centre[0], y - centre[1]) < r + radius for x, y, r in discs) \
                or math.hypot(*centre) < 1.0:
            continue
        pts = cast((0.0, 0.0), discs, beams=3600)
        want = shadowed((0.0, 0.0), centre, radius, discs, [])
        # beams just off the centre may see past an occluder's edge: skip the borderline
        ang = math.atan2(centre[1], centre[0])
        off = [want != shadowed((0.0, 0.0), (math.hypot(*centre) * math.cos(ang + e),
                                              math.hypot(*centre) * math.sin(ang + e)),
                                radius, discs, []) for e in (-0.003, 0.003)]
        if any(off):
            continue
        assert occluded(np.zeros(2), pts, centre, radius, 12.0) is want
        checked += 1
        hidden += want
    assert checked > 200 and 20 < hidden < checked - 20


def _behind_a_box(cfg: TrackerConfig, speed: float = 0.5, half: float = 0.3):
    """A disc (r 0.3 m) crossing at ``speed`` [m/s] along x = 4 from y = -1.8 to 1.7 behind a
    box at x = 2 (|y| <= ``half``) as the robot at the origin sees it; per scan (t, the
    disc's true centre, how many returns lie on the disc, the tracks handed on as moving)."""
    trk = ObstacleTracker(cfg)
    box = [(2.0, -half, 2.3, half)]
    out = []
    for k in range(int(3.5 / speed * 10) + 1):
        t = 0.1 * k
        c = np.array([4.0, -1.8 + speed * t])
        pts = cast((0.0, 0.0), [(c[0], c[1], 0.3)], box)
        on_disc = int((np.hypot(*(pts - c).T) < 0.31).sum())
        trk.update(t, (0.0, 0.0, 0.0), pts)
        out.append((t, c, on_disc, [(tr.id, tr.x[:2].copy()) for tr in trk.moving()]))
    return out


@pytest.mark.parametrize('speed, half', [(0.5, 0.3), (0.3, 0.25)])
def test_a_disc_behind_a_box_is_predicted_through_and_keeps_its_track(speed, half):
    """No beam reaches the disc for 1.3 s and 1.7 s (2.0 s and 2.7 s with fewer than
    min_points returns on it); slower, it stays hidden long enough for its predicted
    velocity to lose its significance: it is still handed on as moving (it was moving when
    last seen)."""
    frames = _behind_a_box(TrackerConfig(), speed, half)
    # no beam reaches it, or too few to track (min_points)
    hidden = [f for f in frames if f[2] < 3 and abs(f[1][1]) < 1.0]
    assert hidden and hidden[-1][0] - hidden[0][0] >= 1.1       # longer than max_missed_time
    ids = {i for _, _, _, moving in frames[20:] for i, _ in moving}
    assert len(ids) == 1                                        # one track all the way
    for t, truth, _, moving in hidden:
        assert len(moving) == 1, t                              # still handed on
        assert np.hypot(*(moving[0][1] - truth)) < 0.15, t      # where the disc is
    t, truth, _, moving = frames[-1]
    assert len(moving) == 1 and np.hypot(*(moving[0][1] - truth)) < 0.1


def test_without_occlusion_handling_the_hidden_disc_is_lost():
    frames = _behind_a_box(TrackerConfig(occluded_time=0.0), 0.3, 0.25)
    hidden = [f for f in frames if f[2] < 3 and abs(f[1][1]) < 1.0]
    assert any(not moving for _, _, _, moving in hidden)
    ids = {i for _, _, _, moving in frames[20:] for i, _ in moving}
    assert len(ids) == 2                                        # a new track behind the box


def test_a_hidden_track_is_dropped_after_occluded_time():
    """A disc that stops behind the box's shadow for good is not kept for ever."""
    cfg = TrackerConfig(occluded_time=1.5)
    trk = ObstacleTracker(cfg)
    box = [(2.0, -0.6, 2.3, 0.6)]
    for k in range(80):
        t = 0.1 * k
        y = min(-1.8 + 0.5 * t, 0.0)                 # comes to rest in the shadow at t 3.6
        trk.update(t, (0.0, 0.0, 0.0), cast((0.0, 0.0), [(4.0, y, 0.3)], box))
        seen = max((tr.last_seen for tr in trk.tracks if tr.x[0] > 3.0), default=None)
        if seen is not None and t - seen > cfg.occluded_time + 0.05:
            raise AssertionError(f'a track unseen for {t - seen:.1f} s is kept at t {t:.1f}')
    assert not [tr for tr in trk.tracks if tr.x[0] > 3.0]


def test_a_disc_that_vanishes_in_the_open_is_dropped_as_before():
    """Beams pass where the track should be: it is unseen, not hidden."""
    trk = ObstacleTracker()
    for k in range(10):
        t = 0.1 * k
        trk.update(t, (0, 0, 0), cast((0, 0), [(3.0, -1.0 + 0.5 * t, 0.3)]))
    assert len(trk.moving()) == 1
    for k in range(10, 30):
        t = 0.1 * k
        trk.update(t, (0, 0, 0), cast((0, 0), []))
        if t - 0.9 > TrackerConfig().coast_time + 0.05:
            assert not trk.moving()
    assert trk.tracks == []
