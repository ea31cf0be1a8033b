"""The ideal robot of a scenario: how soon it could arrive knowing the moving discs' future.

A benchmark oracle for the campaign, not a planner. The ideal robot is a disc of the robot's
radius that moves in any direction at up to ``v_max``, with no acceleration or turning limits,
and knows where every moving disc will be (the world is advanced as the simulator advances
it; the discs do not react to the robot). ``ideal_run`` sweeps the set of places it can be,
step by step: cells of ``resolution`` [m], one step the time ``dt`` to cross a cell at
``v_max``. Each step adds the neighbours of the reachable cells, the 8 neighbours and the 4
in turn (``step_shapes``: together their moves make an octagon, exact along the axes and at
most 6 % faster than ``v_max`` in between), and keeps the cells clear of the static
obstacles by the radius and of every disc by the radius plus ``margin`` [m] at the step's
time. The discs are only checked at the steps (a disc crossing a cell between two steps is
missed: optimistic by up to ``v_disc * dt / 2`` of clearance) and the robot stands at cell
centres (pessimistic in a gap by up to ``resolution / sqrt(2)``). The times are a lower
bound within those few centimetres and per cent.

``arrival_s`` is the first step at which a cell within ``goal_tolerance`` of the goal is
reachable (None: not within ``timeout_s``); ``trapped_s`` the first step at which no cell is
(None: the ideal robot can stay clear for the whole timeout, even if it cannot arrive). A
scenario that the ideal robot cannot pass with a margin of a few centimetres is one that a
real robot passes only by luck; one where it is trapped has a contact that nothing avoids.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
import math

import numpy as np
from scipy import ndimage

from ..errors import ConfigError
from .world import World


def step_shapes() -> tuple[np.ndarray, np.ndarray]:
    """The two neighbourhoods the steps take in turn: the 8 neighbours, the 4."""
    cross = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], bool)
    return np.ones((3, 3), bool), cross


@dataclass(frozen=True)
class IdealRun:
    """What the ideal robot can do in a scenario (times [s] from the start)."""

    arrival_s: float | None
    trapped_s: float | None


def _positive(name: str, value: object, zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) \
            or not math.isfinite(value) or value < 0.0 or (value == 0.0 and not zero):
        raise ConfigError(f'{name} must be a finite number {">=" if zero else ">"} 0, '
                          f'got {value!r}')
    return float(value)


def ideal_run(world: World, start_xy, goal_xy, radius: float, v_max: float, timeout_s: float,
              margin: float = 0.0, resolution: float = 0.05, goal_tolerance: float = 0.25,
              substep: float = 0.05) -> IdealRun:
    """The ideal robot from ``start_xy`` to ``goal_xy`` (x, y) [m] in ``world`` (see the
    module docstring); the world is copied, not advanced. ``substep`` [s]: the world is
    advanced in steps no longer than this, as the simulator does. Raises ConfigError for bad
    arguments."""
    if not isinstance(world, World):
        raise ConfigError(f'world must be a World, got {type(world).__name__}')
    radius = _positive('radius', radius, zero=True)
    v_max = _positive('v_max', v_max)
    timeout_s = _positive('timeout_s', timeout_s)
    margin = _positive('margin', margin, zero=True)
    resolution = _positive('resolution', resolution)
    goal_tolerance = _positive('goal_tolerance', goal_tolerance, zero=True)
    substep = _positive('substep', substep)
    ends = []
    for name, xy in (('start_xy', start_xy), ('goal_xy', goal_xy)):
        p = np.asarray(xy, float).reshape(-1)[:2]
        if p.shape != (2,) or not np.isfinite(p).all():
            raise ConfigError(f'{name} must be finite (x, y), got {xy!r}')
        ends.append(p)
    start, goal = ends

    world = copy.deepcopy(world)
    g = world.grid
    # the cells cover the map's bounding box in the world frame (a rotated map's corners)
    ox, oy, yaw = (float(v) for v in g.origin)
    w, h = g.width * g.resolution, g.height * g.resolution
    c, s = math.cos(yaw), math.sin(yaw)
    corners = np.array([[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]]) @ np.array([[c, s], [-s, c]])
    ox, oy = ox + float(corners[:, 0].min()), oy + float(corners[:, 1].min())
    nx = max(1, int(math.ceil(float(np.ptp(corners[:, 0])) / resolution - 1e-9)))
    ny = max(1, int(math.ceil(float(np.ptp(corners[:, 1])) / resolution - 1e-9)))
    xs = ox + (np.arange(nx) + 0.5) * resolution
    ys = oy + (np.arange(ny) + 0.5) * resolution
    free_static = np.zeros((ny, nx), bool)
    known = np.zeros((ny, nx), bool)       # free_static is computed where known
    i, j = int((start[1] - oy) // resolution), int((start[0] - ox) // resolution)
    if not (0 <= i < ny and 0 <= j < nx):
        raise ConfigError(f'start_xy ({start[0]:g}, {start[1]:g}) is off the map')
    goal_r2 = (goal_tolerance + 0.5 * resolution) ** 2
    shapes = step_shapes()
    dt = resolution / v_max
    n_sub = max(1, int(math.ceil(dt / substep - 1e-9)))

    def clear(win: tuple[slice, slice]) -> np.ndarray:
        """The cells of the window ``win`` clear of the static obstacles and the discs."""
        xw, yw = xs[win[1]], ys[win[0]]
        todo = ~known[win]
        if todo.any():
            ii, jj = np.nonzero(todo)
            d = world.static_distance(np.column_stack((xw[jj], yw[ii])))
            free_static[win][ii, jj] = d >= radius
            known[win] = True
        free = free_static[win].copy()
        for x, y, r in world.moving[:, :3]:
            reach = r + radius + margin
            i0, i1 = np.searchsorted(yw, [y - reach, y + reach])
            j0, j1 = np.searchsorted(xw, [x - reach, x + reach])
            if i0 < i1 and j0 < j1:
                dx, dy = xw[j0:j1] - x, yw[i0:i1] - y
                free[i0:i1, j0:j1] &= dx[None, :] ** 2 + dy[:, None] ** 2 >= reach * reach
        return free

    # the start itself, not its cell's centre, decides whether the robot is clear at t = 0
    reach = np.zeros((ny, nx), bool)
    d = [float(world.static_distance(start[None])[0]) - radius]
    d += [math.dist(start, m[:2]) - m[2] - radius - margin for m in world.moving]
    reach[i, j] = min(d) >= 0.0
    # the reachable set grows by at most one cell a step: only its bounding box, one cell
    # wider, is swept
    box = [i, i + 1, j, j + 1]
    t, k = 0.0, 0
    while True:
        win = (slice(box[0], box[1]), slice(box[2], box[3]))
        if not reach[win].any():
            return IdealRun(None, t)
        gx, gy = xs[win[1]] - goal[0], ys[win[0]] - goal[1]
        if (reach[win] & (gx[None, :] ** 2 + gy[:, None] ** 2 <= goal_r2)).any():
            return IdealRun(t, None)
        if t >= timeout_s - 1e-9:
            return IdealRun(None, None)
        for _ in range(n_sub):
            world.advance(dt / n_sub)
        t, k = t + dt, k + 1
        box = [max(box[0] - 1, 0), min(box[1] + 1, ny), max(box[2] - 1, 0), min(box[3] + 1, nx)]
        win = (slice(box[0], box[1]), slice(box[2], box[3]))
        reach[win] = ndimage.binary_dilation(reach[win], shapes[k % 2]) & clear(win)
        rows, cols = np.flatnonzero(reach[win].any(axis=1)), np.flatnonzero(reach[win].any(axis=0))
        if rows.size:
            box = [box[0] + int(rows[0]), box[0] + int(rows[-1]) + 1,
                   box[2] + int(cols[0]), box[2] + int(cols[-1]) + 1]
