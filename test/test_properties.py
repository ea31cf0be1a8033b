"""Property tests (Hypothesis) of the core, each against an oracle written here: a Dijkstra
for the search cost, a sampled touch test for collisions, Nav2's map_server rules for the map
reader, the dynamic window (eq. 8) and the robot's limits for the commands."""
from __future__ import annotations

import math

from grid_oracles import first_touch, reachable, shortest_length
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
import numpy as np
from PIL import Image
import pytest

from fusion_nav.core import plan_path
from fusion_nav.core.control.controller import FusionController
from fusion_nav.core.control.dwa import DWAPlanner
from fusion_nav.core.control.presets import load_preset
from fusion_nav.core.errors import NoPathError
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.maps.map_io import load_map, read_map, save_map

SQRT2 = math.sqrt(2.0)
SETTINGS = settings(max_examples=60, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])


@st.composite
def grid_problems(draw):
    h = draw(st.integers(2, 18))
    w = draw(st.integers(2, 18))
    density = draw(st.floats(0.0, 0.45))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    blocked = rng.random((h, w)) < density
    free = np.argwhere(~blocked)
    if len(free) < 2:
        blocked[0, 0] = blocked[-1, -1] = False
        free = np.argwhere(~blocked)
    i, j = draw(st.integers(0, len(free) - 1)), draw(st.integers(0, len(free) - 1))
    start = (int(free[i][1]), int(free[i][0]))
    goal = (int(free[j][1]), int(free[j][0]))
    return blocked, start, goal, draw(st.booleans())


@SETTINGS
@given(grid_problems(), st.sampled_from(['astar', 'jps']))
def test_optimal_searches_cost_what_dijkstra_says(problem, algorithm):
    blocked, start, goal, corner_cutting = problem
    grid = GridMap(np.where(blocked, 100, 0).astype(np.int8), 1.0, (0.0, 0.0, 0.0))
    xy = grid.cell_to_world([start, goal])
    best = shortest_length(blocked, start, goal, corner_cutting)
    try:
        r = plan_path(grid, xy[0], xy[1], algorithm=algorithm, corner_cutting=corner_cutting,
                      postprocess=False)
    except NoPathError:
        assert best == math.inf
        return
    assert r.raw_length_m == pytest.approx(best, abs=1e-9)
    cells = grid.world_to_cell(r.raw_path)
    assert tuple(cells[0]) == start and tuple(cells[-1]) == goal
    assert np.abs(np.diff(cells, axis=0)).max(initial=0) <= 1


@SETTINGS
@given(grid_problems(), st.sampled_from(['adaptive', 'astar']))
def test_raw_pruned_and_smoothed_paths_are_valid(problem, algorithm):
    blocked, start, goal, _ = problem
    grid = GridMap(np.where(blocked, 100, 0).astype(np.int8), 0.5, (-2.0, 3.0, 0.0))
    xy = grid.cell_to_world([start, goal])
    try:
        r = plan_path(grid, xy[0], xy[1], algorithm=algorithm)
    except NoPathError:
        assert not reachable(blocked, start, goal)
        return
    for path in (r.raw_path, r.key_points, r.path):
        assert first_touch(blocked, grid, path) == -1
        np.testing.assert_allclose(path[0], xy[0], atol=1e-9)
        np.testing.assert_allclose(path[-1], xy[1], atol=1e-9)
    # key points are raw points (pruning only drops points), so never longer than the raw path
    raw = [tuple(p) for p in np.round(r.raw_path, 9)]
    assert all(tuple(p) in raw for p in np.round(r.key_points, 9))
    key_len = np.hypot(*np.diff(r.key_points, axis=0).T).sum()
    assert key_len <= r.raw_length_m + 1e-9


@st.composite
def map_images(draw):
    h, w = draw(st.integers(1, 12)), draw(st.integers(1, 12))
    pixels = draw(arrays(np.uint8, (h, w)))
    negate = draw(st.booleans())
    # thresholds often exactly on a grey level of the image, where >= and > differ
    levels = sorted(set((pixels.ravel() / 255.0 if negate
                         else (255 - pixels.ravel().astype(int)) / 255.0).tolist()))

    def threshold(lo: float, hi: float) -> float:
        exact = [p for p in levels if lo <= p <= hi]
        floats = st.floats(lo, hi)
        return draw(st.one_of(floats, st.sampled_from(exact)) if exact else floats)

    free = threshold(0.0, 0.6)
    occupied = threshold(free + 0.05, 1.0)
    return pixels, free, occupied, negate, draw(st.sampled_from(['trinary', 'scale', 'raw']))


def nav2_values(pixels, free, occupied, negate, mode) -> np.ndarray:
    """map_server's OccupancyGrid values for an 8-bit grey image, rows bottom-up (Nav2's
    map_io: p = (255 - v) / 255, or v / 255 with negate; trinary: 100 at p >= occupied,
    0 at p <= free, else -1; scale: the same ends, rint(100 (p - free) / (occupied - free))
    between; raw: the value itself, -1 above 100)."""
    v = pixels.astype(float)
    if mode == 'raw':
        out = np.where(v <= 100, v, -1)
    else:
        p = v / 255.0 if negate else (255.0 - v) / 255.0
        out = np.full(p.shape, -1.0)
        if mode == 'scale':
            out = np.rint((p - free) / (occupied - free) * 100.0)
        out = np.where(p >= occupied, 100, np.where(p <= free, 0, out))
    return out[::-1].astype(int)


@SETTINGS
@given(map_images())
def test_map_reader_follows_map_server(tmp_path_factory, image):
    pixels, free, occupied, negate, mode = image
    folder = tmp_path_factory.mktemp('map')
    Image.fromarray(pixels).save(folder / 'm.pgm')
    (folder / 'm.yaml').write_text(
        f'image: m.pgm\nmode: {mode}\nresolution: 0.05\norigin: [1.0, -2.0, 0.0]\n'
        f'negate: {int(negate)}\noccupied_thresh: {occupied!r}\nfree_thresh: {free!r}\n')
    got = read_map(folder / 'm.yaml').values
    np.testing.assert_array_equal(got, nav2_values(pixels, free, occupied, negate, mode))


@SETTINGS
@given(arrays(np.int8, st.tuples(st.integers(1, 20), st.integers(1, 20)),
              elements=st.sampled_from([0, 100, -1])),
       st.floats(1e-3, 10.0), st.floats(-1e3, 1e3), st.floats(-1e3, 1e3),
       st.floats(-math.pi, math.pi))
def test_save_then_load_gives_the_same_grid(tmp_path_factory, data, res, x, y, yaw):
    folder = tmp_path_factory.mktemp('round')
    grid = GridMap(data, res, (x, y, yaw))
    save_map(grid, folder / 'out.yaml')
    back = load_map(folder / 'out.yaml')
    np.testing.assert_array_equal(back.data, data)
    assert back.resolution == res and back.origin == (x, y, yaw)


PRESETS = {name: load_preset(name) for name in ('paper', 'xq5')}


@st.composite
def dwa_scenes(draw):
    robot, _ = PRESETS[draw(st.sampled_from(sorted(PRESETS)))]
    v = draw(st.floats(robot.v_min, robot.v_max))
    w = draw(st.floats(-robot.w_max, robot.w_max))
    goal = draw(st.tuples(st.floats(-5, 5), st.floats(-5, 5)))
    n = draw(st.integers(0, 40))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    pts = np.random.default_rng(seed).uniform(-3, 3, (n, 2))
    return robot, np.array([v, w]), np.array(goal), pts


@SETTINGS
@given(dwa_scenes(), st.sampled_from(sorted(PRESETS)))
def test_dwa_command_lies_in_the_dynamic_window(scene, preset):
    robot, vel, goal, obs = scene
    _, cfg = PRESETS[preset]
    r = DWAPlanner(robot, cfg).compute([0.0, 0.0, 0.3], vel, goal, obs)
    dv, dw = robot.acc_v_max * robot.dt, robot.acc_w_max * robot.dt        # eq. 8
    assert robot.v_min - 1e-9 <= r.v <= robot.v_max + 1e-9
    assert abs(r.w) <= robot.w_max + 1e-9
    assert vel[1] - dw - 1e-9 <= r.w <= vel[1] + dw + 1e-9
    if r.admissible:
        assert vel[0] - dv - 1e-9 <= r.v <= vel[0] + dv + 1e-9
    else:                          # nothing admissible: stop (the base brakes at its limit)
        assert r.v == 0.0


@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.integers(0, 2 ** 32 - 1), st.sampled_from(sorted(PRESETS)))
def test_controller_never_commands_beyond_the_limits(seed, preset):
    """A random walk of poses, velocities and obstacles: every command within the robot's
    speed limits, and either reachable in one period from the reported velocity (eq. 7-8) or
    a stop (v = 0, w braking toward 0: the base brakes at its own limit)."""
    robot, cfg = PRESETS[preset]
    rng = np.random.default_rng(seed)
    ctl = FusionController(robot, cfg)
    path = np.cumsum(rng.uniform(-1.0, 2.0, (6, 2)), axis=0)
    ctl.set_path(path, path)
    dv, dw = robot.acc_v_max * robot.dt, robot.acc_w_max * robot.dt
    pose = np.array([path[0, 0], path[0, 1], rng.uniform(-math.pi, math.pi)])
    vel = np.zeros(2)
    obs = rng.uniform(-3, 8, (30, 2))
    for k in range(40):
        out = ctl.update(k * robot.dt, pose, vel, obs)
        assert robot.v_min - 1e-9 <= out.v <= robot.v_max + 1e-9
        assert abs(out.w) <= robot.w_max + 1e-9
        in_window = abs(out.v - vel[0]) <= dv + 1e-9 and abs(out.w - vel[1]) <= dw + 1e-9
        braking = out.v == 0.0 and (out.w == 0.0 or (out.w * vel[1] > 0.0
                                                     and abs(out.w) <= abs(vel[1]) + 1e-12))
        assert in_window or braking, (out, vel)
        vel = np.array([out.v, out.w])
        pose = pose + [out.v * robot.dt * math.cos(pose[2]),
                       out.v * robot.dt * math.sin(pose[2]), out.w * robot.dt]
        if rng.random() < 0.2:                       # the base lags or slips
            vel = vel * rng.uniform(0.5, 1.0)
