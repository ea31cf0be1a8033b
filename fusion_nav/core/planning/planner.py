"""The global planner: endpoint checks, (adaptive) A*, Douglas-Peucker, B-spline, metrics.

``plan_path(grid, start_xy, goal_xy, ...)`` returns a :class:`PlanResult`:
raw_path (A* cell centres [m]) -> key_points (collision-safe Douglas-Peucker, Section 2.2.2)
-> path (cubic B-spline, Section 3.2.2, never in collision). Endpoint rules:

- NaN/inf or off-map coordinates: InvalidEndpointError.
- Goal cell blocked: the nearest free cell whose centre lies within ``goal_tolerance`` [m] of
  the goal (preferring cells reachable from the start), else InvalidEndpointError.
- Start cell blocked (the robot drifted into the inflated zone): the search starts from the
  nearest free cell whose centre lies within ``robot_radius`` [m] of the start, else
  InvalidEndpointError.
- No path: NoPathError after one search.

Shortcuts and the curve are checked cell by cell on the blocked mask; on coarse maps (robot
radius below one cell) they also keep the robot radius from blocked cells (see
``_clearance_cells``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import time
import weakref

import numpy as np
from scipy import ndimage

from ..errors import ConfigError, InvalidEndpointError, NoPathError
from ..maps.grid import GridMap
from .algorithms import ALGORITHMS, HEURISTICS
from .astar import astar_search, pad_blocked, warm_up
from .bspline import smooth_path
from .douglas_peucker import GridCollision, douglas_peucker
from .landmarks import Landmarks, build_landmarks, no_landmarks
from .metrics import path_length, turning_angle_deg, turning_points

DEFAULT_DP_THRESHOLD_CELLS = 1.5  # d_threshold when not given [cells]: removes the
# staircase of an 8-connected path (deviations below about one cell), keeps real bends


@dataclass(frozen=True, eq=False)
class PlanResult:
    """One plan. Paths are (N, 2) read-only world coordinates [m], start to goal; the metrics
    (length [m], turning angle [deg], turning points) are of ``path`` and, ``raw_*``, of
    ``raw_path``; ``expanded`` is the number of nodes the search closed (cells, or jump
    points for the jump point searches) and ``generated`` the number it put on the open list;
    ``start_cell`` and ``goal_cell`` (col, row) are the cells actually searched from and to;
    ``smoothed`` is False when the B-spline was not used (off, or fell back to the key-point
    polyline)."""

    raw_path: np.ndarray
    key_points: np.ndarray
    path: np.ndarray
    expanded: int
    search_time_s: float
    raw_length_m: float
    length_m: float
    turning_angle_deg: float
    turning_points: int
    raw_turning_angle_deg: float
    raw_turning_points: int
    algorithm: str
    heuristic: str
    start_cell: tuple[int, int]
    goal_cell: tuple[int, int]
    smoothed: bool = field(default=False)
    generated: int = field(default=0)

    def to_dict(self) -> dict:
        """A JSON-able dict of every field (paths as lists of [x, y])."""
        out = {}
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if isinstance(value, np.ndarray):
                value = value.tolist()
            elif isinstance(value, tuple):
                value = [int(v) for v in value]
            out[name] = value
        return out


def _endpoint(name: str, xy, grid: GridMap) -> tuple[np.ndarray, tuple[int, int]]:
    try:
        p = np.asarray(xy, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidEndpointError(f'{name} must be two numbers (x, y) [m], got {xy!r}') from None
    if p.shape != (2,) or not np.isfinite(p).all():
        raise InvalidEndpointError(f'{name} must be two finite numbers (x, y) [m], got {xy!r}')
    cell = grid.world_to_cell(p)
    if not grid.in_bounds(cell):
        w, h = grid.size_m
        ox, oy, _ = grid.origin
        raise InvalidEndpointError(f'{name} ({p[0]:g}, {p[1]:g}) is outside the map '
                                   f'[{ox:g}, {ox + w:g}] x [{oy:g}, {oy + h:g}] m')
    return p, (int(cell[0]), int(cell[1]))


def _free_cells_within(grid: GridMap, blocked: np.ndarray, xy: np.ndarray, cell: tuple[int, int],
                       radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Free cells (n, 2) whose centres lie within ``radius`` [m] of ``xy``, nearest first, and
    their distances [m]."""
    r = int(np.ceil(radius / grid.resolution)) + 1
    i0, j0 = max(cell[0] - r, 0), max(cell[1] - r, 0)
    i1, j1 = min(cell[0] + r, grid.width - 1), min(cell[1] + r, grid.height - 1)
    jj, ii = np.mgrid[j0:j1 + 1, i0:i1 + 1]
    cells = np.stack([ii.ravel(), jj.ravel()], axis=-1)
    dist = np.hypot(*(grid.cell_to_world(cells) - xy).T)
    ok = (dist <= radius + 1e-9) & ~blocked[cells[:, 1], cells[:, 0]]
    order = np.lexsort((cells[ok, 0], cells[ok, 1], dist[ok]))
    return cells[ok][order], dist[ok][order]


def _reachable_label(blocked: np.ndarray, corner_cutting: bool) -> np.ndarray:
    """Connected components of the free cells. Without corner cutting every diagonal step
    needs both orthogonal neighbours free, so reachability is exactly 4-connectivity."""
    structure = np.ones((3, 3), bool) if corner_cutting else None
    return ndimage.label(~blocked, structure=structure)[0]


def _clearance_cells(grid: GridMap, robot_radius: float) -> float:
    """Clearance [cells] the shortcuts and the curve keep from blocked cells.

    When the robot radius is below one cell the inflation blocks no neighbour at all, so a
    straight shortcut or the curve could graze an obstacle: then they keep the radius (at
    most half a cell, what a path through cell centres keeps). Otherwise the inflated mask
    already carries the radius (to within a cell) and no extra clearance is asked.
    """
    if 0.0 < robot_radius < grid.resolution:
        return min(0.5, robot_radius / grid.resolution)
    return 0.0


_BLOCKED_CACHE: 'weakref.WeakKeyDictionary[GridMap, dict]' = weakref.WeakKeyDictionary()
_PADDED_CACHE: list = [None, None]  # [weak reference to a read-only mask, its padded copy]


def cached_blocked_mask(grid: GridMap, robot_radius: float = 0.0,
                        allow_unknown: bool = False) -> np.ndarray:
    """``grid.blocked_mask(robot_radius, allow_unknown)``, computed once per grid and options.

    The grid's cells are read-only, so the inflated mask stays valid as long as the grid
    lives; it is returned read-only and shared between calls.
    """
    masks = _BLOCKED_CACHE.setdefault(grid, {})
    key = (float(robot_radius), bool(allow_unknown))
    mask = masks.get(key)
    if mask is None:
        mask = grid.blocked_mask(*key)
        mask.setflags(write=False)
        masks[key] = mask
    return mask


def cached_landmarks(grid: GridMap, robot_radius: float = 0.0, allow_unknown: bool = False,
                     corner_cutting: bool = False) -> Landmarks | None:
    """Landmark tables of ``cached_blocked_mask(grid, robot_radius, allow_unknown)`` for the
    'alt' search, built once per grid and options (seconds on a big map) and kept with the
    mask; they also serve every mask that blocks at least those cells (sensed obstacles)."""
    masks = _BLOCKED_CACHE.setdefault(grid, {})
    key = ('landmarks', float(robot_radius), bool(allow_unknown), bool(corner_cutting))
    if key not in masks:
        static = cached_blocked_mask(grid, robot_radius, allow_unknown)
        masks[key] = build_landmarks(pad_blocked(static).reshape(-1), grid.width + 2,
                                     bool(corner_cutting))
    return masks[key]


def _landmarks_for(grid: GridMap, blocked: np.ndarray, robot_radius: float,
                   allow_unknown: bool, corner_cutting: bool) -> Landmarks:
    """The static map's landmarks when ``blocked`` blocks at least its cells, else none
    (the 'alt' search then runs on the octile distance alone, still optimal)."""
    static = cached_blocked_mask(grid, robot_radius, allow_unknown)
    found = None
    if blocked is static or not (static & ~blocked).any():
        found = cached_landmarks(grid, robot_radius, allow_unknown, corner_cutting)
    if found is None:
        found = no_landmarks(blocked.size + 2 * (blocked.shape[0] + blocked.shape[1]) + 4,
                             grid.width + 2, corner_cutting)
    return found


def _padded(blocked: np.ndarray) -> np.ndarray | None:
    """The padded search mask of a read-only ``blocked`` mask, built once per mask object
    (the last one is kept); None for a writeable mask, which the caller may change."""
    if blocked.flags.writeable:
        return None
    ref, padded = _PADDED_CACHE
    if ref is None or ref() is not blocked:
        padded = pad_blocked(blocked)
        _PADDED_CACHE[:] = [weakref.ref(blocked), padded]
    return padded


def plan_path(grid: GridMap, start_xy, goal_xy, *, algorithm: str = 'adaptive',
              heuristic: str = 'euclidean', corner_cutting: bool = False,
              robot_radius: float = 0.0, goal_tolerance: float = 0.0, postprocess: bool = True,
              allow_unknown: bool = False, dp_threshold: float | None = None,
              smoothing: bool = True, blocked: np.ndarray | None = None) -> PlanResult:
    """Plan from ``start_xy`` to ``goal_xy`` (world [m]) on ``grid``.

    ``algorithm`` 'adaptive' (eq. 5) or 'astar' (eq. 1), their jump point searches 'jps'
    (the optimal length of 'astar', much faster on maps with open space) and 'adaptive_jps',
    or 'alt' (the optimal length of 'astar', A* with landmark distances: fastest on cluttered
    maps once :func:`cached_landmarks` are built, seconds on a new big map);
    ``heuristic`` 'euclidean' (eq. 2) or 'octile'. ``robot_radius`` [m] inflates the
    obstacles (ignored when ``blocked``, a precomputed (H, W) bool mask, is given); the
    inflated mask is computed once per grid and radius (:func:`cached_blocked_mask`). A
    read-only ``blocked`` mask is padded for the search once and reused while it lives.
    ``dp_threshold`` [m] defaults to 1.5 cells.
    ``postprocess=False``: key_points and path equal raw_path; ``smoothing=False``: path
    equals key_points.
    """
    if algorithm not in ALGORITHMS:
        raise ConfigError(f'algorithm must be one of {ALGORITHMS}, got {algorithm!r}')
    if heuristic not in HEURISTICS:
        raise ConfigError(f'heuristic must be one of {HEURISTICS}, got {heuristic!r}')
    for name, value in (('robot_radius', robot_radius), ('goal_tolerance', goal_tolerance)):
        if not isinstance(value, (int, float, np.number)) or not np.isfinite(value) or value < 0:
            raise ConfigError(f'{name} must be a finite number >= 0 [m], got {value!r}')
    if dp_threshold is None:
        dp_threshold = DEFAULT_DP_THRESHOLD_CELLS * grid.resolution
    elif not isinstance(dp_threshold, (int, float, np.number)) or not np.isfinite(dp_threshold) \
            or dp_threshold < 0:
        raise ConfigError(f'dp_threshold must be a finite number >= 0 [m], got {dp_threshold!r}')
    if blocked is None:
        blocked = cached_blocked_mask(grid, float(robot_radius), allow_unknown)
    else:
        blocked = np.asarray(blocked)
        if blocked.dtype != bool or blocked.shape != grid.data.shape:
            raise ConfigError(f'blocked must be a bool mask of shape {grid.data.shape}, '
                              f'got {blocked.dtype} {blocked.shape}')

    start, start_cell = _endpoint('start', start_xy, grid)
    goal, goal_cell = _endpoint('goal', goal_xy, grid)
    if blocked[start_cell[1], start_cell[0]]:
        cand, _ = _free_cells_within(grid, blocked, start, start_cell, float(robot_radius))
        if len(cand) == 0:
            raise InvalidEndpointError(
                f'start ({start[0]:g}, {start[1]:g}) is blocked and no free cell lies within '
                f'the robot radius {float(robot_radius):g} m')
        start_cell = (int(cand[0, 0]), int(cand[0, 1]))
    if blocked[goal_cell[1], goal_cell[0]]:
        cand, _ = _free_cells_within(grid, blocked, goal, goal_cell, float(goal_tolerance))
        if len(cand) == 0:
            raise InvalidEndpointError(
                f'goal ({goal[0]:g}, {goal[1]:g}) is blocked and no free cell lies within '
                f'goal_tolerance {float(goal_tolerance):g} m')
        if len(cand) > 1:
            label = _reachable_label(blocked, corner_cutting)
            same = label[cand[:, 1], cand[:, 0]] == label[start_cell[1], start_cell[0]]
            cand = cand[same] if same.any() else cand
        goal_cell = (int(cand[0, 0]), int(cand[0, 1]))

    warm_up()
    landmarks = None
    if algorithm == 'alt':
        landmarks = _landmarks_for(grid, blocked, float(robot_radius), allow_unknown,
                                   bool(corner_cutting))
    t0 = time.perf_counter()
    try:
        found = astar_search(blocked, start_cell, goal_cell, algorithm=algorithm,
                             heuristic=heuristic, corner_cutting=corner_cutting,
                             resolution=grid.resolution, padded=_padded(blocked),
                             landmarks=landmarks)
    except NoPathError as exc:
        raise NoPathError(f'no path from ({start[0]:g}, {start[1]:g}) to '
                          f'({goal[0]:g}, {goal[1]:g}): {exc}') from None
    search_time = time.perf_counter() - t0

    raw = grid.cell_to_world(found.cells)
    smoothed = False
    if postprocess:
        collision = GridCollision(grid, blocked, corner_cutting,
                                  clearance=_clearance_cells(grid, float(robot_radius)))
        key = douglas_peucker(raw, float(dp_threshold), collision)
        if smoothing:
            path, smoothed = smooth_path(key, grid.resolution, collision)
        else:
            path = key.copy()
    else:
        key, path = raw.copy(), raw.copy()
    for arr in (raw, key, path):
        arr.setflags(write=False)
    return PlanResult(
        raw_path=raw, key_points=key, path=path, expanded=found.expanded,
        search_time_s=search_time, raw_length_m=path_length(raw), length_m=path_length(path),
        turning_angle_deg=turning_angle_deg(path), turning_points=turning_points(path),
        raw_turning_angle_deg=turning_angle_deg(raw), raw_turning_points=turning_points(raw),
        algorithm=algorithm, heuristic=heuristic, start_cell=start_cell, goal_cell=goal_cell,
        smoothed=smoothed, generated=found.generated)

