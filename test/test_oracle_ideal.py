"""The ideal robot (core.sim.oracle): physics in closed form and a brute-force search."""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from fusion_nav.core.errors import ConfigError
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.sim.oracle import ideal_run
from fusion_nav.core.sim.world import CircleObstacle, MovingObstacle, World

V, R, RES = 0.4, 0.25, 0.05
DT = RES / V


def _world(w: float, h: float, movers=()) -> World:
    """An empty map w x h [m] (cells of 0.1 m) whose edge is a wall."""
    data = np.zeros((int(round(h / 0.1)), int(round(w / 0.1))), np.int8)
    return World(GridMap(data, 0.1, (0.0, 0.0, 0.0)), moving=list(movers))


@pytest.mark.parametrize('start, goal, octagon', [
    ((1.0, 2.0), (5.0, 2.0), 1.0),                 # along an axis: exact speed
    ((1.0, 1.0), (4.0, 4.0), 1.5 / math.sqrt(2)),  # at 45 degrees: the octagon's 6 % more
])
def test_free_space_arrival_is_distance_over_speed(start, goal, octagon):
    """Without discs the ideal robot goes straight: (distance - goal tolerance) / speed, the
    speed v_max along the axes and the octagon's sqrt(1.5^2 + 1.5^2) / 2 cells a step at 45
    degrees; within a step and a half (the cell centres)."""
    d = math.dist(start, goal) - 0.25
    run = ideal_run(_world(6.0, 6.0), start, goal, R, V, 60.0)
    assert run.trapped_s is None
    assert run.arrival_s == pytest.approx(d / (V * octagon), abs=1.5 * DT)


def test_a_rotated_map_gives_the_same_times():
    """The same 6 m x 4 m room with its origin turned by 90 degrees (map_server allows a yaw):
    the arrival between the same two points of the room is the same, within a step."""
    data = np.zeros((40, 60), np.int8)
    flat = World(GridMap(data, 0.1, (0.0, 0.0, 0.0)))
    turned = World(GridMap(data, 0.1, (0.0, 0.0, math.pi / 2)))   # x' = -y, y' = x
    a = ideal_run(flat, (1.0, 2.0), (5.0, 2.0), R, V, 60.0)
    b = ideal_run(turned, (-2.0, 1.0), (-2.0, 5.0), R, V, 60.0)
    assert a.arrival_s == pytest.approx(b.arrival_s, abs=1.5 * DT)
    assert a.arrival_s == pytest.approx(3.75 / V, abs=1.5 * DT)


def test_a_start_just_clear_of_an_obstacle_is_not_trapped():
    """The start 0.251 m from a round obstacle's edge (the robot's radius 0.25 m), in the half
    of its 5 cm cell away from it: the cell's centre, 1.775 m, is 0.235 m from the edge, but
    the robot itself is clear and drives off."""
    world = World(_world(6.0, 4.0).grid, circles=[CircleObstacle(1.0, 2.0, 0.54)])
    run = ideal_run(world, (1.791, 2.0), (4.0, 2.0), R, V, 30.0)
    assert run.trapped_s is None
    assert run.arrival_s == pytest.approx((4.0 - 1.791 - 0.25) / V, abs=1.5 * DT)


def test_a_disc_that_fills_a_dead_end_traps_the_robot_when_it_gets_there():
    """A 3 m x 1 m dead end, the robot at its closed end, a disc of radius 0.45 m coming in at
    0.5 m/s: it cannot be passed (0.45 + 0.25 > 0.5 m, half the width), so the robot is
    trapped when the disc's centre is within 0.7 m (+ margin) of the nearest place the robot
    fits, x = 0.25 m (the first cell centre there is 0.275 m)."""
    disc = MovingObstacle(2.5, 0.5, 0.45, -0.5, 0.0)
    world = _world(3.0, 1.0, [disc])
    before = world.moving.copy()
    for margin in (0.0, 0.1):
        run = ideal_run(world, (0.3, 0.5), (2.9, 0.5), R, V, 20.0, margin=margin)
        expect = (2.5 - (0.275 + 0.45 + R + margin)) / 0.5
        assert run.arrival_s is None
        assert run.trapped_s == pytest.approx(expect, abs=1.5 * DT)
    np.testing.assert_array_equal(world.moving, before)         # the caller's world is kept


def _brute(world: World, start, goal, timeout: float, margin: float):
    """The same search state by state: cell centres, 8 and 4 neighbours in turn, the discs
    at each step's time from the world advanced step by step."""
    world = copy.deepcopy(world)
    g = world.grid
    nx, ny = int(round(g.width * g.resolution / RES)), int(round(g.height * g.resolution / RES))

    def centre(i, j):
        return np.array([(j + 0.5) * RES, (i + 0.5) * RES])

    def free(i, j):
        p = centre(i, j)
        if world.static_distance(p[None])[0] < R:
            return False
        return all(math.dist(p, m[:2]) >= m[2] + R + margin for m in world.moving)

    eight = [(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)]
    four = [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)]
    s = (int(start[1] // RES), int(start[0] // RES))
    reach = {s} if free(*s) else set()
    t, k = 0.0, 0
    while True:
        if not reach:
            return None, t
        if any(math.dist(centre(*c), goal) <= 0.25 + 0.5 * RES for c in reach):
            return t, None
        if t >= timeout - 1e-9:
            return None, None
        world.advance(DT)
        t, k = t + DT, k + 1
        moves = eight if k % 2 else four
        reach = {(i + a, j + b) for i, j in reach for a, b in moves
                 if 0 <= i + a < ny and 0 <= j + b < nx}
        reach = {c for c in reach if free(*c)}


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_the_search_matches_a_state_by_state_search(seed):
    """A 2.4 m x 1.6 m room with three random discs crossing it (random speeds to 0.6 m/s,
    some bouncing off the walls and one another)."""
    rng = np.random.default_rng(seed)
    movers = []
    for x, y in ((1.0, 0.4), (1.6, 1.2), (1.3, 0.8)):
        a = rng.uniform(0.0, 2.0 * math.pi)
        s = rng.uniform(0.2, 0.6)
        movers.append(MovingObstacle(x, y, 0.2, s * math.cos(a), s * math.sin(a)))
    world = _world(2.4, 1.6, movers)
    for margin in (0.0, 0.1):
        run = ideal_run(world, (0.3, 0.3), (2.1, 1.3), R, V, 12.0, margin=margin,
                        substep=DT)
        arrival, trapped = _brute(world, (0.3, 0.3), (2.1, 1.3), 12.0, margin)
        assert (run.arrival_s, run.trapped_s) == pytest.approx((arrival, trapped)) \
            if arrival is not None or trapped is not None else \
            (run.arrival_s, run.trapped_s) == (None, None)


def test_bad_input_is_a_config_error():
    world = _world(3.0, 3.0)
    with pytest.raises(ConfigError, match='World'):
        ideal_run('map', (1, 1), (2, 2), R, V, 10.0)
    with pytest.raises(ConfigError, match='v_max'):
        ideal_run(world, (1, 1), (2, 2), R, 0.0, 10.0)
    with pytest.raises(ConfigError, match='margin'):
        ideal_run(world, (1, 1), (2, 2), R, V, 10.0, margin=-0.1)
    with pytest.raises(ConfigError, match='off the map'):
        ideal_run(world, (-1, 1), (2, 2), R, V, 10.0)
    with pytest.raises(ConfigError, match='goal_xy'):
        ideal_run(world, (1, 1), (math.nan, 2), R, V, 10.0)
