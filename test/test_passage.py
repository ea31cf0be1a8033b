"""The timed passage past moving discs (core.control.passage), judged by geometry computed
here: the discs' true motion (a triangle wave between two walls, worked out in the test), the
walls' points, and the robot's reach."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fusion_nav.core import run_navigation
from fusion_nav.core.control.passage import plan_passage, way_ahead
from fusion_nav.core.control.predictive import MovingObstacles
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.navigation.config import TrackerConfig
from fusion_nav.core.sim.world import MovingObstacle

DISC_R, R_SUM, V_MAX = 0.3, 0.3, 0.4
WALL_LO, WALL_HI = 0.0, 2.0                 # a 2 m corridor's walls (lines of points) [m]
WALLS = np.array([(x, y) for x in np.arange(-1.0, 12.0, 0.05) for y in (WALL_LO, WALL_HI)])
WIDE = np.array([(x, y) for x in np.arange(-1.0, 12.0, 0.05) for y in (0.0, 3.0)])
ROUTE = np.array([[2.0, 1.0], [9.0, 1.0]])


def wiper_y(y0: float, vy: float, t: np.ndarray) -> np.ndarray:
    """A disc's y sweeping between the walls: its centre bounces at WALL_LO + r and
    WALL_HI - r (a triangle wave)."""
    lo, hi = WALL_LO + DISC_R, WALL_HI - DISC_R
    span = hi - lo
    u = (y0 - lo + vy * np.asarray(t, float)) % (2.0 * span)
    return lo + np.where(u <= span, u, 2.0 * span - u)


def wiper(x: float, y0: float, vy: float, dt: float = 0.1, steps: int = 200,
          **kw) -> MovingObstacles:
    """One wiper disc with its true path as the prediction."""
    t = np.arange(steps + 1) * dt
    path = np.column_stack([np.full(len(t), x), wiper_y(y0, vy, t)])[None]
    rows = np.array([[x, y0, 0.0, vy, DISC_R, 0.0, 0.0]])
    kw.setdefault('guard_margin', 0.05)
    return MovingObstacles(rows, paths=path, path_dt=dt, **kw)


def follow(way, t: np.ndarray) -> np.ndarray:
    """The way's position at times t (linear between its samples)."""
    return np.column_stack([np.interp(t, way.times, way.xy[:, 0]),
                            np.interp(t, way.times, way.xy[:, 1])])


def test_way_waits_for_a_wiper_and_passes_it_untouched():
    """A disc sweeps across a 2 m corridor at 0.5 m/s, 3 m ahead. Driving straight on at
    v_max meets it (checked here); the way instead arrives later than the free run, never
    comes within the two radii of the true disc, keeps off the walls, and asks for no more
    than the grid's diagonal speed (1.2 x v_max)."""
    x_d, y0, vy = 5.0, 0.3, 0.5
    t = np.arange(0.0, 30.0, 0.02)
    straight = np.column_stack([np.minimum(2.0 + V_MAX * t, 9.0), np.full(len(t), 1.0)])
    gap = np.hypot(straight[:, 0] - x_d, straight[:, 1] - wiper_y(y0, vy, t))
    assert gap.min() < DISC_R + R_SUM                       # the naive run is hit
    way = plan_passage(ROUTE[0], ROUTE, WALLS, wiper(x_d, y0, vy), R_SUM, V_MAX, 25.0)
    assert way is not None and way.reached
    assert way.delay > 0.0
    assert way.times[-1] >= 7.0 / V_MAX                     # no faster than v_max
    assert np.hypot(*(way.xy[-1] - ROUTE[-1])) <= 0.15
    t = np.arange(0.0, way.times[-1], 0.02)
    pos = follow(way, t)
    gap = np.hypot(pos[:, 0] - x_d, pos[:, 1] - wiper_y(y0, vy, t))
    assert gap.min() >= DISC_R + R_SUM
    wall = np.minimum(pos[:, 1] - WALL_LO, WALL_HI - pos[:, 1])
    assert wall.min() >= R_SUM - 0.05                     # a cell centre's half-diagonal
    speed = np.hypot(*np.diff(way.xy, axis=0).T) / np.diff(way.times)
    assert speed.max() <= 1.2 * V_MAX + 1e-9


def test_no_delay_when_the_disc_is_elsewhere():
    """The same disc sweeping 6 m behind the robot does not hold it up."""
    way = plan_passage(ROUTE[0], ROUTE, WALLS, wiper(-4.0, 0.3, 0.5), R_SUM, V_MAX, 25.0)
    assert way is not None and way.reached and way.delay == 0.0


def test_no_way_when_the_robot_is_cornered():
    """A dead end 1.2 m wide: a disc (0.6 m) coming in leaves no cell out of its reach."""
    walls = np.array([(x, y) for x in np.arange(0.0, 6.0, 0.05) for y in (0.9, 2.1)]
                     + [(0.0, y) for y in np.arange(0.9, 2.1, 0.05)])
    rows = np.array([[4.0, 1.5, -0.5, 0.0, DISC_R, 0.0, 0.0]])
    moving = MovingObstacles(rows, guard_margin=0.05)
    route = np.array([[0.6, 1.5], [5.5, 1.5]])
    assert plan_passage(route[0], route, walls, moving, R_SUM, V_MAX, 15.0) is None
    away = MovingObstacles(rows * [1, 1, -1, 1, 1, 1, 1], guard_margin=0.05)
    way = plan_passage(route[0], route, walls, away, R_SUM, V_MAX, 25.0)
    assert way is not None and way.reached                  # heading out: the way follows


@pytest.mark.parametrize('side', [0.6, 2.4])
def test_way_keeps_to_the_side_the_last_one_took(side):
    """A disc standing in the middle of a 3 m corridor can be passed on either side; the way
    passes it where the last way meant to be."""
    rows = np.array([[5.5, 1.5, 0.0, 0.0, DISC_R, 0.0, 0.0]])
    moving = MovingObstacles(rows, guard_margin=0.05)
    route = ROUTE + [0.0, 0.5]

    def previous(tau):
        x = 2.0 + 0.35 * np.asarray(tau)
        return np.column_stack([x, np.where(np.abs(x - 5.5) < 1.5, side, 1.5)])
    way = plan_passage(route[0], route, WIDE, moving, R_SUM, V_MAX, 30.0, previous=previous)
    assert way is not None and way.reached
    beside = way.xy[np.abs(way.xy[:, 0] - 5.5) < 0.1, 1]
    assert beside.size and (np.sign(beside - 1.5) == np.sign(side - 1.5)).all()


def test_way_ahead_starts_at_the_progress_point_and_has_the_length_asked():
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 3.0], [5.0, 3.0]])
    s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))))
    route = way_ahead(path, s, 1.5, 2.6)
    assert np.allclose(route[0], [1.5, 0.0])
    assert math.isclose(np.hypot(*np.diff(route, axis=0).T).sum(), 2.6)
    assert np.allclose(route, [[1.5, 0.0], [2.0, 0.0], [2.0, 2.1]])
    assert math.isclose(np.hypot(*np.diff(way_ahead(path, s, 0.0, 100.0), axis=0).T).sum(), 8.0)


def _corridor(width: float, length: float = 14.0, res: float = 0.05) -> GridMap:
    """A walled corridor: free ``width`` [m] between two-cell walls."""
    data = np.zeros((int(round((width + 0.2) / res)), int(round(length / res))), np.int8)
    data[:2] = data[-2:] = 100
    data[:, :2] = data[:, -2:] = 100
    return GridMap(data, res)


@pytest.mark.slow
def test_robot_passes_a_wiper_it_could_not_pass_without_the_timed_way():
    """A disc (0.6 m) sweeps across a 2.4 m corridor at 0.5 m/s, faster than the 0.4 m/s
    base, 5 m ahead. The simulator's ground truth: with the timed way the robot reaches the
    goal 10 m on with no contact, in under 55 s (40 s measured, 25 s at v_max). Without it
    (``passage_horizon`` 0) the same run does not arrive in 60 s (it drives into the lane,
    escapes, and does so again)."""
    grid = _corridor(2.4)
    disc = [MovingObstacle(7.0, 1.0, DISC_R, 0.0, 0.5)]
    runs = {}
    for horizon in (15.0, 0.0):
        runs[horizon] = run_navigation(grid, (2.0, 1.3, 0.0), (12.0, 1.3), moving=disc,
                                       seed=0, timeout_s=60.0,
                                       tracker_cfg=TrackerConfig(passage_horizon=horizon))
    timed, blind = runs[15.0], runs[0.0]
    assert timed.reached and timed.collisions == 0, timed.reason
    assert timed.travel_time_s < 55.0
    assert not blind.reached
