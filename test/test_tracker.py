"""The moving-obstacle tracker on exact synthetic scans (ray-cast here, not by the simulator)."""
from __future__ import annotations

import math

from grid_oracles import exact_ranges
import numpy as np
import pytest

from fusion_nav.core.errors import ConfigError
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.navigation.config import TrackerConfig
from fusion_nav.core.navigation.tracker import (
    ObstacleTracker,
    cluster_scan,
    fit_circle,
    swept_free,
)

BEAMS = 360


def cast(origin, discs, boxes=(), beams=BEAMS, range_max=12.0):
    """World points of the returns of a full-turn scan from ``origin`` (x, y) against discs
    (x, y, r) and axis-aligned boxes (x0, y0, x1, y1), in beam order (misses left out)."""
    o = np.asarray(origin, float)
    ang = -math.pi + np.arange(beams) * 2.0 * math.pi / beams
    d = np.stack((np.cos(ang), np.sin(ang)), axis=1)
    best = exact_ranges(o, ang, discs, boxes)
    ok = best <= range_max
    return o + d[ok] * best[ok, None]


def run(tracker, frames, pose_of=lambda t: (0.0, 0.0, 0.0), rate=10.0):
    """Feed ``frames(t) -> (discs, boxes)`` for the given number of seconds."""
    out = []
    for k, t in enumerate(frames['times']):
        discs, boxes = frames['world'](t)
        pose = np.asarray(pose_of(t), float)
        tracker.update(t, pose, cast(pose[:2], discs, boxes))
        out.append([(tr.id, tr.x.copy(), tr.confirmed) for tr in tracker.tracks])
    return out


def test_cluster_and_circle_fit_are_exact():
    pts = cast((0.0, 0.0), [(3.0, 1.0, 0.3)])
    c, r, rms = fit_circle(pts)
    assert np.allclose(c, [3.0, 1.0], atol=1e-9) and r == pytest.approx(0.3, abs=1e-9)
    two = cast((0.0, 0.0), [(3.0, 0.0, 0.3), (-3.0, 0.0, 0.3)])
    assert len(cluster_scan(two, 0.25)) == 2


def test_crossing_disc_velocity_within_005_after_1s():
    vx, vy = -0.1, 0.4                      # 0.41 m/s across the robot's x axis
    trk = ObstacleTracker()
    times = np.arange(0.0, 1.0 + 1e-9, 0.1)
    run(trk, {'times': times,
              'world': lambda t: ([(2.5 + vx * t, -1.5 + vy * t, 0.3)], [])})
    moving = trk.moving()
    assert len(moving) == 1
    tr = moving[0]
    assert math.hypot(tr.x[2] - vx, tr.x[3] - vy) <= 0.05
    assert tr.radius == pytest.approx(0.3, abs=0.05)
    pred = trk.predicted(1.5)
    assert np.allclose(pred[0, :2], [2.5 + vx * 1.5, -1.5 + vy * 1.5], atol=0.05)


def test_crossing_disc_seen_from_a_moving_robot():
    """The robot drives at 0.4 m/s while the disc crosses: velocities are in the world."""
    trk = ObstacleTracker()
    times = np.arange(0.0, 1.5 + 1e-9, 0.3)      # the XQ-5's control period
    run(trk, {'times': times, 'world': lambda t: ([(3.0, -1.5 + 0.5 * t, 0.3)], [])},
        pose_of=lambda t: (0.4 * t, 0.0, 0.0))
    (tr,) = trk.moving()
    assert math.hypot(tr.x[2], tr.x[3] - 0.5) <= 0.05


def test_two_crossing_discs_keep_their_identities():
    """Two discs pass each other 0.9 m apart (centres), moving in opposite directions."""
    trk = ObstacleTracker()
    times = np.arange(0.0, 6.0 + 1e-9, 0.1)
    world = lambda t: ([(1.0 + 0.5 * t, 2.0, 0.3), (4.0 - 0.5 * t, 2.9, 0.3)], [])  # noqa: E731
    hist = run(trk, {'times': times, 'world': world})
    first = {i: x for i, x, c in hist[15] if c}
    assert len(first) == 2
    a = min(first, key=lambda i: first[i][0])            # the one on the left at t = 1.5
    b = max(first, key=lambda i: first[i][0])
    last = {i: x for i, x, c in hist[-1]}
    assert a in last and b in last
    assert last[a][0] > 3.5 and last[a][2] > 0.4         # left one went right
    assert last[b][0] < 1.5 and last[b][2] < -0.4
    assert abs(last[a][1] - 2.0) < 0.1 and abs(last[b][1] - 2.9) < 0.1


def test_static_clutter_never_moving():
    """Boxes and discs that stand still, seen from a robot that drives past and turns,
    never give a moving track (partial views make centroids wander)."""
    trk = ObstacleTracker()
    discs = [(3.0, 1.0, 0.3), (5.0, -1.0, 0.2)]
    boxes = [(2.0, -1.6, 2.6, -1.0), (4.0, 1.2, 4.5, 2.0)]
    times = np.arange(0.0, 12.0 + 1e-9, 0.1)
    for t in times:
        pose = np.array([0.5 * t, 0.2 * math.sin(t), 0.3 * t])
        trk.update(t, pose, cast(pose[:2], discs, boxes))
        assert trk.moving() == [], f't = {t:.1f}: {[(tr.id, tr.x) for tr in trk.moving()]}'
    assert any(tr.confirmed for tr in trk.tracks)         # they are tracked, as static


def test_a_box_passed_closely_at_speed_is_never_moving():
    """A 1 m box the robot rounds at 1 m/s, close to its corner: the faces it sees change
    and the fitted centre drifts by 0.5 m, but no return of the box ever lies where an
    earlier beam went through, so the box is never a moving track (its points stay
    static points for the DWA)."""
    box = (7.5, 5.5, 8.5, 6.5)
    walls = [(0.0, 0.0, 30.0, 0.2), (0.0, 11.8, 30.0, 12.0), (0.0, 0.0, 0.2, 12.0),
             (14.8, 0.0, 15.0, 12.0)]
    route = np.array([(6.0, 3.9), (6.51, 5.42), (6.70, 6.03), (6.98, 6.52), (7.24, 6.83),
                      (7.68, 7.21), (8.6, 7.4), (10.0, 7.4)])
    seg = np.hypot(*np.diff(route, axis=0).T)
    s_at = np.r_[0.0, np.cumsum(seg)]
    trk = ObstacleTracker()
    centres = []
    for t in np.arange(0.0, s_at[-1], 0.1):               # 1 m/s along the route
        xy = np.array([np.interp(t, s_at, route[:, 0]), np.interp(t, s_at, route[:, 1])])
        trk.update(t, np.array([xy[0], xy[1], 0.0]), cast(xy, [], [box] + walls))
        assert trk.moving() == [], f't = {t:.1f}: {[(tr.id, tr.x) for tr in trk.moving()]}'
        centres += [tr.x[:2].copy() for tr in trk.tracks if tr.confirmed]
    drift = np.ptp(np.array(centres), axis=0)
    assert np.hypot(*drift) > 0.3                          # the apparent centre did move


def test_swept_free_against_a_hand_made_earlier_scan():
    """Earlier scan from the origin: one beam per degree, a wall 5 m away on bearings -30..30
    deg, nothing (out of range) elsewhere."""
    b = np.radians(np.arange(-30.0, 31.0))
    scan = (0.0, np.zeros(2), b, np.full(len(b), 5.0))

    def at(r, degs):
        a = np.radians(np.asarray(degs, float))
        return np.stack((r * np.cos(a), r * np.sin(a)), axis=1)
    assert swept_free(scan, at(3.0, [-1, 0, 1]), 0.08, 3)           # in front of the wall
    assert not swept_free(scan, at(3.0, [-1, 0]), 0.08, 3)          # too few
    assert not swept_free(scan, at(5.05, [-1, 0, 1, 2]), 0.08, 3)   # behind it: unseen
    assert not swept_free(scan, at(4.95, [-1, 0, 1, 2]), 0.08, 3)   # within the margin
    assert swept_free(scan, at(4.90, [-1, 0, 1]), 0.08, 3)
    assert swept_free(scan, at(8.0, [90, 91, 92]), 0.08, 3)        # no return there: free
    assert not swept_free(scan, at(3.0, [29.0, 30.0, 30.4]) * [1, 1], 0.08, 4)
    assert not swept_free(None, at(3.0, [-1, 0, 1]), 0.08, 3)


def test_a_face_seen_at_a_grazing_angle_is_not_swept():
    """The top face of a box seen from 9 cm above its plane: from beam to beam its range
    jumps by a decimetre; the same face seen again from a little farther on lies where the
    earlier beams ended, not in front of them."""
    box = [(1.0, -1.0, 3.0, 0.0)]
    def scan_from(o):
        pts = cast(o, [], box)
        rel = pts - np.asarray(o)
        b = np.arctan2(rel[:, 1], rel[:, 0])
        k = np.argsort(b)
        return pts, (0.0, np.asarray(o, float), b[k], np.hypot(*rel[k].T))
    _, earlier = scan_from((0.0, 0.09))
    later, _ = scan_from((0.4, 0.12))
    top = later[np.abs(later[:, 1]) < 1e-9]
    assert len(top) >= 8
    assert not swept_free(earlier, top, 0.08, 3)


def test_map_walls_are_not_tracked():
    data = np.zeros((60, 60), np.int8)
    data[:, 40] = 100                                     # a wall at x = 4.0-4.1 m
    grid = GridMap(data, 0.1, (-2.0, -3.0, 0.0))
    trk = ObstacleTracker(TrackerConfig(max_extent=5.0))  # the wall would be one cluster
    trk.set_map(grid)
    pts = cast((0.0, 0.0), [(1.5, 0.0, 0.3)], boxes=[(2.0, -3.0, 2.1, 3.0)])
    labels = trk.update(0.0, (0.0, 0.0, 0.0), pts)
    assert len(trk.tracks) == 1 and (labels >= 0).sum() > 0
    assert np.all(np.hypot(*(pts[labels >= 0] - (1.5, 0.0)).T) < 0.31)


def test_jump_starts_a_new_track_and_bad_input_is_dropped():
    trk = ObstacleTracker()
    for k in range(6):
        t = 0.1 * k
        trk.update(t, (0, 0, 0), cast((0, 0), [(3.0, 0.3 * t, 0.3)]))
    (old,) = trk.tracks
    trk.update(0.6, (0, 0, 0), cast((0, 0), [(3.0, 2.5, 0.3)]))    # 2.3 m in 0.1 s
    assert {tr.id for tr in trk.tracks} == {old.id, old.id + 1}
    assert trk.tracks[0].x[:2] @ [0, 1] < 1.0                       # the old one coasts
    bad = cast((0, 0), [(3.0, 2.5, 0.3)])
    bad[::3] = np.nan
    bad[1::5] = np.inf
    trk.update(0.7, (0, 0, 0), bad)                                 # no crash
    trk.update(0.8, (np.nan, 0, 0), bad)                            # ignored
    trk.update(0.5, (0, 0, 0), bad)                                 # older: ignored
    assert trk.t == pytest.approx(0.7)
    for _ in range(3):
        trk.update(2.0, (0, 0, 0), np.zeros((0, 2)))
    assert trk.tracks == []                                         # unseen: dropped


def test_config_is_validated():
    with pytest.raises(ConfigError, match='gate'):
        TrackerConfig(gate=-1.0)
    with pytest.raises(ConfigError, match='confirm_hits'):
        TrackerConfig(confirm_hits=0)


# --- end to end: the supervisor's tracker and the predictive DWA in the simulator --------

def _room():
    data = np.zeros((80, 120), np.int8)
    data[0, :] = data[-1, :] = 100
    data[:, 0] = data[:, -1] = 100
    return GridMap(data, 0.1)


@pytest.mark.parametrize('disc', [(5.0, 0.6, 0.3), (4.5, 6.5, -0.3)])
def test_predictive_dwa_avoids_a_crossing_disc_the_static_dwa_hits(disc):
    """A disc crosses the straight path so that it meets the robot mid-way: with every scan
    point a still wall the DWA drives into it; looking ahead in time it does not."""
    from fusion_nav.core.sim.run import run_navigation
    from fusion_nav.core.sim.scenario import ScenarioSpec
    from fusion_nav.core.sim.world import MovingObstacle

    x0, y0, vy = disc
    runs = {}
    for on in (False, True):
        runs[on] = run_navigation(
            _room(), (1.0, 4.0, 0.0), (10.0, 4.0), preset='xq5',
            global_path=[(1.0, 4.0), (10.0, 4.0)], seed=0,
            scenario=ScenarioSpec(moving=(MovingObstacle(x0, y0, 0.3, 0.0, vy),)),
            tracker_cfg=TrackerConfig(enabled=on))
    assert runs[False].collisions >= 1
    assert runs[True].reached and runs[True].collisions == 0
    assert runs[True].min_clearance_m > 0.0
    errs = np.asarray(runs[True].track_velocity_errors)
    assert errs.size and np.median(errs) <= 0.05          # ground truth of the simulator
    assert runs[False].tracks == ()


@pytest.mark.parametrize('measured', [True, False])
def test_supervisor_hands_moving_tracks_to_the_controller_not_their_points(measured):
    """Two scans of a disc in open space, then a confirmed moving track: its points are not
    in the static points the DWA gets, but in ``moving.points``; the guard's margin takes
    the sigma that ``TrackerConfig.guard_measured`` says."""
    from fusion_nav.core.control.presets import load_preset
    from fusion_nav.core.navigation.global_navigator import Plan
    from fusion_nav.core.navigation.supervisor import LocalSupervisor

    robot, dwa = load_preset('xq5')
    sup = LocalSupervisor(robot, dwa, tracker_cfg=TrackerConfig(guard_measured=measured))
    path = np.array([[0.0, 0.0], [6.0, 0.0]])
    sup.on_plan(0.0, Plan(1, 1, 0.0, (6.0, 0.0), None, path, path, path, 'test', (0, 0, 0)))
    for k in range(8):
        t = 0.3 * k
        sup.set_odom(t, (0.0, 0.0, 0.0), (0.0, 0.0))
        sup.set_scan(t, cast((0.0, 0.0), [(3.0, -2.0 + 0.5 * t, 0.3)]))
        cmd = sup.step(t)
    assert sup.moving is not None and len(sup.moving) == 1
    assert sup.moving.points.shape[0] == len(sup.scan[1])
    assert abs(sup.moving.rows[0, 3] - 0.5) < 0.05
    assert cmd.status == 'following'
    assert sup.moving.guard_measured is measured


def test_walls_of_a_coarse_map_are_not_tracked():
    """On a 1 m grid the returns of a wall lie on the face of its cells, in the free cells
    next to them."""
    data = np.zeros((10, 10), np.int8)
    data[0, :] = 100                                      # y in [-0.5, 0.5]
    grid = GridMap(data, 1.0, (-0.5, -0.5, 0.0))
    trk = ObstacleTracker()
    trk.set_map(grid)
    for k in range(10):
        pose = (2.0 + 0.3 * k, 3.0, 0.0)
        labels = trk.update(0.3 * k, pose, cast(pose[:2], [], boxes=[(-0.5, -0.5, 9.5, 0.5)]))
        assert (labels < 0).all() and trk.tracks == []


def test_a_bounce_keeps_the_track_and_is_followed_within_1_2_s():
    """The disc reverses (a bounce off a wall), seen at the XQ-5's 0.3 s period: the jump
    leaves the gate, but the same track follows it to the new velocity."""
    trk = ObstacleTracker()
    ids = set()
    for k in range(13):
        t = 0.3 * k
        y = -1.5 + 0.5 * t if t <= 2.4 else -0.3 - 0.5 * (t - 2.4)
        trk.update(t, (0.0, 0.0, 0.0), cast((0.0, 0.0), [(3.0, y, 0.3)]))
        ids |= {tr.id for tr in trk.tracks}
    (tr,) = trk.moving()
    assert ids == {tr.id}
    assert math.hypot(tr.x[2], tr.x[3] + 0.5) <= 0.1


def test_touching_discs_moving_together_are_two_tracks():
    """Two discs 0.55 m apart (they overlap in the scan: one cluster 1.1 m wide) cross at
    0.5 m/s side by side: the cluster is split at their seam and each gets its own moving
    track with the true velocity (the exact synthetic scan's discs)."""
    trk = ObstacleTracker()
    for k in range(8):
        t = 0.3 * k
        y = -1.0 + 0.5 * t
        trk.update(t, (0.0, 0.0, 0.0), cast((0.0, 0.0), [(3.0, y, 0.3), (3.3, y + 0.47, 0.3)]))
    moving = trk.moving()
    assert len(moving) == 2
    for tr in moving:
        assert math.hypot(tr.x[2], tr.x[3] - 0.5) <= 0.1


def test_a_held_track_reports_the_velocity_sigma_of_a_just_significant_speed():
    """After a bounce the velocity is unsure and the track is only held moving: its predicted
    sigma_vel is at most half its speed (or of its last significant speed, or of
    moving_speed), the bound a track meets when its speed is significant, so its margin grows
    along the look-ahead, not at once."""
    cfg = TrackerConfig()
    trk = ObstacleTracker(cfg)
    held = 0
    last = 0.0
    for k in range(16):
        t = 0.3 * k
        y = -1.5 + 0.5 * t if t <= 2.4 else -0.3 - 0.5 * (t - 2.4)
        trk.update(t, (0.0, 0.0, 0.0), cast((0.0, 0.0), [(3.0, y, 0.3)]))
        for tr, row in zip(trk.moving(), trk.predicted(t)):
            sv_filter = math.sqrt(0.5 * (tr.P[2, 2] + tr.P[3, 3]))
            speed = math.hypot(row[2], row[3])
            if 2.0 * sv_filter >= speed:
                held += 1
                assert 2.0 * row[6] <= max(speed, last, cfg.moving_speed) + 1e-9
            else:
                assert row[6] == pytest.approx(sv_filter)
                last = speed
    assert held >= 1


def test_fit_sigma_vel_matches_least_squares_lines():
    """Oracle: numpy's polyfit per axis; the slope's standard error from the residuals of
    both axes pooled over 2 (n - 2) degrees of freedom."""
    from fusion_nav.core.navigation.tracker import fit_sigma_vel
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0.0, 2.0, 8))
    x = 1.0 + 0.3 * t + rng.normal(0.0, 0.02, 8)
    y = -2.0 - 0.4 * t + rng.normal(0.0, 0.02, 8)
    v = np.array([0.25, -0.45])
    (sx, _), rx = np.polyfit(t, x, 1, full=True)[0], np.polyfit(t, x, 1, full=True)[1]
    (sy, _), ry = np.polyfit(t, y, 1, full=True)[0], np.polyfit(t, y, 1, full=True)[1]
    se = math.sqrt((rx[0] + ry[0]) / (2 * (8 - 2)) / ((t - t.mean()) ** 2).sum())
    expected = math.hypot(math.hypot(v[0] - sx, v[1] - sy), se)
    fit = list(zip(t, x, y))
    assert fit_sigma_vel(fit, v, 8) == pytest.approx(expected, rel=1e-9)
    assert fit_sigma_vel(fit[:5], v, 6) is None


def test_a_disc_on_a_straight_line_gets_a_measured_sigma_a_turn_the_kalman_one():
    """A disc keeping its course: the DWA's sigma_vel falls from the Kalman value to the
    floor once fit_window centres lie on a line; after it reverses, the Kalman value again
    until fit_window new centres have been measured."""
    cfg = TrackerConfig()
    trk = ObstacleTracker(cfg)
    seen = []
    for k in range(25):
        t = 0.3 * k
        y = -1.5 + 0.5 * t if t <= 3.6 else 0.3 - 0.5 * (t - 3.6)
        trk.update(t, (0.0, 0.0, 0.0), cast((0.0, 0.0), [(3.0, y, 0.3)]))
        rows = trk.predicted(t)
        if len(rows):
            seen.append((t, rows[0, 6], trk.measured_sigma_vel(rows)[0]))
    straight = [(kal, dwa) for t, kal, dwa in seen if 2.4 <= t <= 3.6]
    assert straight and all(dwa == pytest.approx(cfg.fit_sigma_floor) and kal > 2 * dwa
                            for kal, dwa in straight)
    turned = [(kal, dwa) for t, kal, dwa in seen if 3.9 <= t <= 3.6 + 0.3 * (cfg.fit_window - 1)]
    assert turned and all(dwa == pytest.approx(kal) for kal, dwa in turned)
    assert seen[-1][2] == pytest.approx(cfg.fit_sigma_floor)


def _brute_map_distance(data, res, origin, p):
    """Oracle: distance [m] from p to every occupied cell square and to the map's edge (yaw 0)."""
    x, y = p[0] - origin[0], p[1] - origin[1]
    h, w = data.shape
    if not (0.0 <= x < w * res and 0.0 <= y < h * res):
        return 0.0
    best = min(x, w * res - x, y, h * res - y)
    for j, i in zip(*np.nonzero(data == 100)):
        dx = max(i * res - x, 0.0, x - (i + 1) * res)
        dy = max(j * res - y, 0.0, y - (j + 1) * res)
        best = min(best, math.hypot(dx, dy))
    return best


def test_map_distance_is_exact_near_the_map():
    """The tracker's bounce model measures to the map as the simulated world does: exactly to
    the occupied cell squares and the map edge (brute force here) wherever a disc can touch
    them; a point off the map is at 0."""
    rng = np.random.default_rng(5)
    data = np.zeros((40, 60), np.int8)
    data[rng.random(data.shape) < 0.03] = 100
    data[10:14, 20:35] = 100
    res, origin = 0.1, (-1.3, 2.2)
    tracker = ObstacleTracker()
    tracker.set_map(GridMap(data, res, (*origin, 0.0)))
    pts = np.column_stack((rng.uniform(origin[0] - 0.2, origin[0] + 6.2, 400),
                           rng.uniform(origin[1] - 0.2, origin[1] + 4.2, 400)))
    want = np.array([_brute_map_distance(data, res, origin, p) for p in pts])
    got = tracker.map_distance(pts)
    near = want < 0.9
    assert near.sum() > 300
    np.testing.assert_allclose(got[near], want[near], rtol=0, atol=1e-9)
    assert (np.abs(got - want) <= res).all()
