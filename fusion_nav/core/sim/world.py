"""The simulated world: the static map plus obstacles the planner's map does not know.

``World`` holds the ground-truth static ``GridMap`` (occupied = 100; unknown cells count as
free here), unknown static obstacles (circles and axis-aligned boxes, in the world frame) and
moving circles with constant velocity that bounce off the map bounds, every static obstacle
and each other (solid discs never pass through one another; a bounce keeps the speed). It
answers the exact distance from points to everything (collision, clearance) and rasterises
everything to a grid. ``random_obstacles_on_path`` and ``random_moving_obstacles``
place random obstacles along a path (``scenario.build_world`` is their caller); ``PassageCheck``
tells whether a disc still gets from start to goal.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Iterable, Sequence

import numpy as np
from scipy import ndimage

from ..errors import ConfigError
from ..maps.distance import map_distance
from ..maps.grid import OCCUPIED, GridMap
from ..motion import collide_discs


def _finite(name: str, **values: float) -> None:
    for field_name, value in values.items():
        if not isinstance(value, (int, float, np.floating, np.integer)) \
                or not math.isfinite(value):
            raise ConfigError(f'{name}.{field_name} must be a finite number, got {value!r}')


@dataclass(frozen=True)
class CircleObstacle:
    """A static disc: centre (x, y) [m], radius r [m] > 0."""

    x: float
    y: float
    r: float

    def __post_init__(self) -> None:
        _finite('CircleObstacle', x=self.x, y=self.y, r=self.r)
        if self.r <= 0.0:
            raise ConfigError(f'CircleObstacle.r must be > 0, got {self.r!r}')


@dataclass(frozen=True)
class BoxObstacle:
    """A static axis-aligned box [xmin, xmax] x [ymin, ymax] [m] with positive extent."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    def __post_init__(self) -> None:
        _finite('BoxObstacle', xmin=self.xmin, ymin=self.ymin, xmax=self.xmax, ymax=self.ymax)
        if not self.xmax > self.xmin:
            raise ConfigError(f'BoxObstacle.xmax must exceed xmin, '
                              f'got xmin={self.xmin!r} xmax={self.xmax!r}')
        if not self.ymax > self.ymin:
            raise ConfigError(f'BoxObstacle.ymax must exceed ymin, '
                              f'got ymin={self.ymin!r} ymax={self.ymax!r}')

    @classmethod
    def square(cls, cx: float, cy: float, side: float) -> 'BoxObstacle':
        """A square of ``side`` [m] centred at (cx, cy) [m]."""
        if not (isinstance(side, (int, float)) and math.isfinite(side) and side > 0.0):
            raise ConfigError(f'BoxObstacle side must be a finite number > 0, got {side!r}')
        h = 0.5 * side
        return cls(cx - h, cy - h, cx + h, cy + h)


@dataclass(frozen=True)
class MovingObstacle:
    """A disc of radius r [m] starting at (x, y) [m] with constant velocity (vx, vy) [m/s]."""

    x: float
    y: float
    r: float
    vx: float
    vy: float

    def __post_init__(self) -> None:
        _finite('MovingObstacle', x=self.x, y=self.y, r=self.r, vx=self.vx, vy=self.vy)
        if self.r <= 0.0:
            raise ConfigError(f'MovingObstacle.r must be > 0, got {self.r!r}')


def circle_distance(points: np.ndarray, circles: np.ndarray) -> np.ndarray:
    """Distance [m] from points (N, 2) to the nearest of discs (C, 3) = (x, y, r); 0 inside."""
    if len(circles) == 0:
        return np.full(len(points), np.inf)
    d = np.hypot(points[:, None, 0] - circles[None, :, 0],
                 points[:, None, 1] - circles[None, :, 1])
    return np.maximum(d - circles[None, :, 2], 0.0).min(axis=1)


def box_distance(points: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Distance [m] from points (N, 2) to the nearest of boxes (B, 4) = (xmin, ymin, xmax,
    ymax)."""
    if len(boxes) == 0:
        return np.full(len(points), np.inf)
    px, py = points[:, None, 0], points[:, None, 1]
    dx = np.maximum(np.maximum(boxes[None, :, 0] - px, px - boxes[None, :, 2]), 0.0)
    dy = np.maximum(np.maximum(boxes[None, :, 1] - py, py - boxes[None, :, 3]), 0.0)
    return np.hypot(dx, dy).min(axis=1)


class World:
    """Ground truth for the simulator: static grid + unknown circles/boxes + moving circles.

    ``bounds_are_walls``: the map's outer edge is an obstacle (the lidar sees it, the robot
    collides with it). Moving obstacles keep their current state; ``reset()`` restores it.
    They bounce off the static obstacles, the map edge and each other (``collide_discs``) but
    not off the robot (they do not react to it: a disc that runs into the robot is a contact).
    """

    def __init__(self, grid: GridMap, circles: Iterable[CircleObstacle] = (),
                 boxes: Iterable[BoxObstacle] = (), moving: Iterable[MovingObstacle] = (),
                 bounds_are_walls: bool = True) -> None:
        if not isinstance(grid, GridMap):
            raise ConfigError(f'World.grid must be a GridMap, got {type(grid).__name__}')
        self.grid = grid
        self.circles = tuple(self._check(circles, CircleObstacle, 'circles'))
        self.boxes = tuple(self._check(boxes, BoxObstacle, 'boxes'))
        self.moving_specs = tuple(self._check(moving, MovingObstacle, 'moving'))
        self.bounds_are_walls = bool(bounds_are_walls)
        self.circle_array = np.array([(c.x, c.y, c.r) for c in self.circles], float).reshape(-1, 3)
        self.box_array = np.array([(b.xmin, b.ymin, b.xmax, b.ymax) for b in self.boxes],
                                  float).reshape(-1, 4)
        self._occ = np.ascontiguousarray(grid.occupied_mask())
        self._occ.setflags(write=False)
        self.reset()

    @staticmethod
    def _check(items, cls, name):
        out = list(items)
        for k, item in enumerate(out):
            if not isinstance(item, cls):
                raise ConfigError(f'World.{name}[{k}] must be a {cls.__name__}, got {item!r}')
        return out

    @property
    def occupied(self) -> np.ndarray:
        """The static map's occupied cells (H, W) bool (read-only view)."""
        return self._occ

    # ----------------------------------------------------------------- moving obstacles
    def reset(self) -> None:
        """Put the moving obstacles back to their initial state and the clock to 0."""
        self.time = 0.0
        self.moving = np.array([(m.x, m.y, m.r, m.vx, m.vy) for m in self.moving_specs],
                               float).reshape(-1, 5)

    def moving_circles(self) -> np.ndarray:
        """Current moving discs (M, 3) = (x, y, r) [m]."""
        return self.moving[:, :3].copy()

    def advance(self, dt: float) -> None:
        """Move the moving obstacles by ``dt`` [s]; a move that would touch a static obstacle
        or leave the map is undone on that axis and the axis velocity is reversed (a bounce)."""
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ConfigError(f'dt must be a finite number >= 0, got {dt!r}')
        self.time += dt
        if len(self.moving) == 0 or dt == 0.0:
            return
        m = self.moving
        k = len(m)
        trial_x, trial_y = m[:, :2].copy(), m[:, :2].copy()
        trial_x[:, 0] += m[:, 3] * dt
        trial_y[:, 1] += m[:, 4] * dt
        d = self.static_distance(np.concatenate([m[:, :2], trial_x, trial_y]))
        stuck = d[:k] < m[:, 2]                                       # let stuck ones escape
        before = m[:, :2].copy()
        for axis, trial in ((0, trial_x), (1, trial_y)):
            hit = (d[(axis + 1) * k:(axis + 2) * k] < m[:, 2]) & ~stuck
            m[~hit, axis] = trial[~hit, axis]
            m[hit, 3 + axis] *= -1.0
        if k > 1:
            collide_discs(m, before)

    # ----------------------------------------------------------------- distances
    def grid_distance(self, points: np.ndarray) -> np.ndarray:
        """Exact distance [m] from points (N, 2) to the nearest occupied cell square (and to the
        map edge when ``bounds_are_walls``; 0 off the map): ``maps.distance.map_distance``."""
        return map_distance(self.grid, self._occ, points, self.bounds_are_walls)

    def static_distance(self, points: np.ndarray) -> np.ndarray:
        """Distance [m] from points (N, 2) to the static grid, unknown circles and boxes."""
        p = np.asarray(points, float).reshape(-1, 2)
        return np.minimum.reduce([self.grid_distance(p), circle_distance(p, self.circle_array),
                                  box_distance(p, self.box_array)])

    def distance(self, points, include_moving: bool = True) -> np.ndarray:
        """Distance [m] from points (N, 2) to the nearest obstacle of any kind (0 inside one)."""
        p = np.asarray(points, float).reshape(-1, 2)
        d = self.static_distance(p)
        if include_moving and len(self.moving):
            d = np.minimum(d, circle_distance(p, self.moving[:, :3]))
        return d

    # ----------------------------------------------------------------- rasterising
    def occupancy_at(self, grid: GridMap | None = None, include_moving: bool = True) -> GridMap:
        """Everything rasterised onto ``grid``'s geometry (default: the static map): a cell is
        occupied (100) when it is occupied in the static map or overlaps any obstacle shape."""
        g = self.grid if grid is None else grid
        jj, ii = np.mgrid[0:g.height, 0:g.width]
        centres = g.cell_to_world(np.stack([ii, jj], axis=-1).reshape(-1, 2))
        h = 0.5 * g.resolution
        hit = np.zeros(len(centres), bool)
        if g is self.grid:
            hit |= self.grid.occupied_mask().ravel()
        else:
            hit |= self.grid_distance(centres) < h
        circles = self.circle_array
        if include_moving and len(self.moving):
            circles = np.vstack([circles, self.moving[:, :3]])
        for cx, cy, r in circles:       # few shapes; each test is vectorised over all cells
            dx = np.maximum(np.abs(centres[:, 0] - cx) - h, 0.0)
            dy = np.maximum(np.abs(centres[:, 1] - cy) - h, 0.0)
            hit |= np.hypot(dx, dy) < r
        for x0, y0, x1, y1 in self.box_array:
            hit |= ((centres[:, 0] + h > x0) & (centres[:, 0] - h < x1)
                    & (centres[:, 1] + h > y0) & (centres[:, 1] - h < y1))
        data = np.where(hit.reshape(g.height, g.width), OCCUPIED,
                        np.asarray(g.data)).astype(np.int8)
        return g.with_data(data)

    def box_clearance(self, box: BoxObstacle) -> float:
        """Gap [m] between ``box`` and the nearest static obstacle: occupied cell squares, the
        unknown circles and boxes, and the map edge when ``bounds_are_walls``."""
        g = self.grid
        corners = np.array([[box.xmin, box.ymin], [box.xmax, box.ymin], [box.xmin, box.ymax],
                            [box.xmax, box.ymax]])
        local = self.grid.to_map_frame(corners)
        lo, hi = local.min(axis=0), local.max(axis=0)        # the box in the map frame
        gaps = [np.inf]
        occ = np.argwhere(self._occ)[:, ::-1] * g.resolution  # lower-left corners (i, j)
        if len(occ):
            dx = np.maximum(np.maximum(lo[0] - (occ[:, 0] + g.resolution), occ[:, 0] - hi[0]), 0.0)
            dy = np.maximum(np.maximum(lo[1] - (occ[:, 1] + g.resolution), occ[:, 1] - hi[1]), 0.0)
            gaps.append(float(np.hypot(dx, dy).min()))
        if self.bounds_are_walls:
            w, h = g.size_m
            gaps.append(float(max(min(lo[0], lo[1], w - hi[0], h - hi[1]), 0.0)))
        if len(self.box_array):
            b = self.box_array
            dx = np.maximum(np.maximum(box.xmin - b[:, 2], b[:, 0] - box.xmax), 0.0)
            dy = np.maximum(np.maximum(box.ymin - b[:, 3], b[:, 1] - box.ymax), 0.0)
            gaps.append(float(np.hypot(dx, dy).min()))
        if len(self.circle_array):
            c = self.circle_array
            d = box_distance(c[:, :2],
                             np.array([[box.xmin, box.ymin, box.xmax, box.ymax]])) - c[:, 2]
            gaps.append(float(np.maximum(d, 0.0).min()))
        return min(gaps)

    def contains_point(self, xy) -> bool:
        """True when the point (x, y) [m] lies on the map."""
        return bool(self.grid.contains(np.asarray(xy, float)))

    def describe(self) -> dict:
        """The obstacles as plain lists (JSON-able)."""
        return {'circles': self.circle_array.tolist(), 'boxes': self.box_array.tolist(),
                'moving': [[m.x, m.y, m.r, m.vx, m.vy] for m in self.moving_specs]}


def start_goal_connected(world: World, start_xy, goal_xy, robot_radius: float = 0.0) -> bool:
    """True when a robot of ``robot_radius`` [m] can get from start to goal in ``world``
    (static obstacles only, 8-connected free cells of the rasterised map)."""
    occ = world.occupancy_at(include_moving=False)
    free = ~occ.blocked_mask(robot_radius, allow_unknown=True)
    labels, _ = ndimage.label(free, structure=np.ones((3, 3), int))
    cells = world.grid.world_to_cell(np.array([start_xy, goal_xy], float))
    if not world.grid.in_bounds(cells).all():
        return False
    a, b = (labels[j, i] for i, j in cells)
    return bool(a and a == b)


class ScenarioError(ConfigError):
    """A scenario cannot be built: start or goal unusable, no passage even without the random
    obstacles, a path too short for them, or obstacles that cannot be placed."""


class PassageCheck:
    """Whether a disc of ``radius`` [m] can travel from start to goal among the static
    obstacles of ``world`` (its grid, circles and boxes, and the map edge when
    ``bounds_are_walls``) plus boxes carved into a free mask one by one.

    The check is conservative: it never reports a passage that does not exist. The map is
    sampled on a lattice of ``spacing`` [m] or finer (each map cell split k x k, so occupied
    cells are exact unions of lattice cells). A lattice centre is free when a lower bound of
    its distance to every obstacle exceeds ``radius + spacing / 2``: along a step of one
    lattice spacing to a 4-neighbour the distance then stays above ``radius``. Distances to
    occupied cells come from a Euclidean distance transform between lattice centres, minus
    half a lattice diagonal; distances to circles and boxes are exact. Start and goal are
    joined to the lattice cells that hold them.
    """

    def __init__(self, world: World, start_xy, goal_xy, radius: float,
                 spacing: float = 0.05) -> None:
        if not (math.isfinite(radius) and radius >= 0.0):
            raise ConfigError(f'passage radius must be a finite number >= 0, got {radius!r}')
        if not (math.isfinite(spacing) and spacing > 0.0):
            raise ConfigError(f'passage spacing must be a finite number > 0, got {spacing!r}')
        g = world.grid
        self.world = world
        self.k = max(1, int(math.ceil(g.resolution / spacing - 1e-9)))
        self.h = g.resolution / self.k
        self.pad = 1 if world.bounds_are_walls else 0
        self.threshold = float(radius) + 0.5 * self.h
        occ = np.repeat(np.repeat(world.occupied, self.k, axis=0), self.k, axis=1)
        if self.pad:
            occ = np.pad(occ, 1, constant_values=True)
        if occ.any():
            lower = ndimage.distance_transform_edt(~occ) * self.h - self.h * math.sqrt(0.5)
        else:
            lower = np.full(occ.shape, np.inf)
        if len(world.circle_array) or len(world.box_array):
            jj, ii = np.mgrid[0:occ.shape[0], 0:occ.shape[1]]
            centres = self._centres(ii.ravel(), jj.ravel())
            exact = np.minimum(circle_distance(centres, world.circle_array),
                               box_distance(centres, world.box_array))
            lower = np.minimum(lower, exact.reshape(occ.shape))
        self.free = lower > self.threshold
        self.free.setflags(write=False)
        self.ends = [self._cell(xy) for xy in (start_xy, goal_xy)]

    def _centres(self, ii: np.ndarray, jj: np.ndarray) -> np.ndarray:
        """World coordinates (N, 2) of the lattice cells (column ii, row jj), padding included."""
        local = np.stack([(ii - self.pad + 0.5) * self.h, (jj - self.pad + 0.5) * self.h], axis=1)
        ox, oy, yaw = self.world.grid.origin
        if yaw != 0.0:
            c, s = math.cos(yaw), math.sin(yaw)
            local = np.stack([c * local[:, 0] - s * local[:, 1],
                              s * local[:, 0] + c * local[:, 1]], axis=1)
        return local + (ox, oy)

    def _cell(self, xy) -> tuple[int, int] | None:
        """(row, column) of the lattice cell holding the world point ``xy``; None off the map."""
        p = self.world.grid.to_map_frame(np.asarray(xy, float).reshape(1, 2))[0]
        i, j = (int(math.floor(v / self.h)) + self.pad for v in p)
        if not (0 <= j < self.free.shape[0] and 0 <= i < self.free.shape[1]):
            return None
        return j, i

    def end_is_free(self, which: int) -> bool:
        """True when start (0) or goal (1) lies on the map in a free lattice cell."""
        cell = self.ends[which]
        return cell is not None and bool(self.free[cell])

    def carve(self, free: np.ndarray, box: BoxObstacle) -> None:
        """Mark the lattice cells of ``free`` too close to ``box`` as not free (in place)."""
        corners = self.world.grid.to_map_frame(np.array([[box.xmin, box.ymin],
                                                         [box.xmax, box.ymin],
                                                         [box.xmin, box.ymax],
                                                         [box.xmax, box.ymax]]))
        reach = self.threshold + self.h
        lo = np.floor((corners.min(axis=0) - reach) / self.h).astype(int) + self.pad
        hi = np.ceil((corners.max(axis=0) + reach) / self.h).astype(int) + self.pad
        i0, j0 = max(lo[0], 0), max(lo[1], 0)
        i1, j1 = min(hi[0], free.shape[1]), min(hi[1], free.shape[0])
        if i0 >= i1 or j0 >= j1:
            return
        jj, ii = np.mgrid[j0:j1, i0:i1]
        d = box_distance(self._centres(ii.ravel(), jj.ravel()),
                         np.array([[box.xmin, box.ymin, box.xmax, box.ymax]]))
        free[j0:j1, i0:i1] &= (d > self.threshold).reshape(jj.shape)

    def connected(self, free: np.ndarray | None = None) -> bool:
        """True when start and goal lie in one 4-connected region of ``free`` (default: the
        static free mask)."""
        free = self.free if free is None else free
        a, b = self.ends
        if a is None or b is None or not (free[a] and free[b]):
            return False
        labels, _ = ndimage.label(free)
        return bool(labels[a] == labels[b])


def _arc_lengths(path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    path = np.asarray(path, float)
    if path.ndim != 2 or path.shape[1] != 2 or len(path) < 2 or not np.isfinite(path).all():
        raise ConfigError(f'path must be a finite (M>=2, 2) array, got shape {path.shape}')
    seg = np.diff(path, axis=0)
    return seg, np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])


def _point_at(path: np.ndarray, seg: np.ndarray, s: np.ndarray,
              at: float) -> tuple[np.ndarray, np.ndarray]:
    """The point at arc length ``at`` on ``path`` and the path's unit normal there."""
    k = int(np.clip(np.searchsorted(s, at) - 1, 0, len(seg) - 1))
    t = seg[k] / max(float(np.hypot(*seg[k])), 1e-12)
    pt = np.array([np.interp(at, s, path[:, 0]), np.interp(at, s, path[:, 1])])
    return pt, np.array([-t[1], t[0]])


def _box_gap(box: BoxObstacle, boxes: Sequence[BoxObstacle]) -> float:
    """Gap [m] between ``box`` and the nearest of ``boxes`` (inf when there are none)."""
    if not boxes:
        return math.inf
    b = np.array([(o.xmin, o.ymin, o.xmax, o.ymax) for o in boxes])
    dx = np.maximum(np.maximum(box.xmin - b[:, 2], b[:, 0] - box.xmax), 0.0)
    dy = np.maximum(np.maximum(box.ymin - b[:, 3], b[:, 1] - box.ymax), 0.0)
    return float(np.hypot(dx, dy).min())


def random_obstacles_on_path(path: np.ndarray, n: int, rng: np.random.Generator,
                             size: float = 1.0, world: World | None = None,
                             clear_radius: float = 2.0, lateral: float = 0.3,
                             robot_radius: float = 0.0, snap: bool = False,
                             wall_gap: float = 0.0, max_tries: int = 200,
                             passage_radius: float | None = None, start_xy=None,
                             goal_xy=None) -> list[BoxObstacle]:
    """``n`` square obstacles of side ``size`` [m] on or near ``path`` (M, 2) [m] (Table 4).

    The squares are placed one after another on the path (minus ``clear_radius`` [m] plus half
    the diagonal at each end, so start and goal stay free), shifted sideways by up to
    ``lateral`` [m]: square k at a random arc length in the k-th of ``n`` equal stretches of
    the path, or, after ``max_tries // 2`` rejected draws, anywhere along it. ``snap`` centres
    a square on the map cell it falls in. Start and goal are ``start_xy`` / ``goal_xy``
    (default the path's ends). With ``world`` given, a draw is rejected when it comes within
    ``robot_radius`` + 0.05 m of start or goal, leaves less than ``wall_gap`` [m] to the static
    obstacles and the squares already placed (so that it does not narrow a passage), or leaves
    no passage from start to goal for a disc of ``passage_radius`` [m] (default
    ``robot_radius``; see ``PassageCheck``). Raises ScenarioError when the path is too short,
    when start and goal have no such passage even without the squares, or after ``max_tries``
    rejections of one square.
    """
    path = np.asarray(path, float)
    seg, s = _arc_lengths(path)
    if isinstance(n, bool) or not (isinstance(n, (int, np.integer)) and n >= 0):
        raise ConfigError(f'n must be an integer >= 0, got {n!r}')
    passage = robot_radius if passage_radius is None else passage_radius
    for name, val in (('size', size), ('clear_radius', clear_radius), ('lateral', lateral),
                      ('robot_radius', robot_radius), ('wall_gap', wall_gap),
                      ('passage_radius', passage)):
        if not math.isfinite(val) or val < 0.0 or (name == 'size' and val == 0.0):
            raise ConfigError(f'{name} must be a finite number >= 0 (size > 0), got {val!r}')
    if n == 0:
        return []
    margin = clear_radius + 0.5 * size * math.sqrt(2.0)
    lo, hi = margin, s[-1] - margin
    if hi <= lo:
        raise ScenarioError(f'path of {s[-1]:.2f} m is too short for obstacles {margin:.2f} m '
                            f'clear of start and goal')
    ends = np.array([path[0] if start_xy is None else start_xy,
                     path[-1] if goal_xy is None else goal_xy], float).reshape(2, 2)
    check = free = None
    if world is not None:
        check = PassageCheck(world, ends[0], ends[1], passage)
        if not check.connected():
            raise ScenarioError(f'start {tuple(ends[0])} and goal {tuple(ends[1])} are not '
                                f'connected for a disc of radius {passage:g} m even without '
                                f'the random obstacles')
        free = check.free.copy()
    edges = np.linspace(lo, hi, n + 1)
    placed: list[BoxObstacle] = []
    for i in range(n):
        for attempt in range(max_tries):
            a, b = (edges[i], edges[i + 1]) if attempt < max_tries // 2 else (lo, hi)
            pt, normal = _point_at(path, seg, s, rng.uniform(a, b))
            pt = pt + normal * rng.uniform(-lateral, lateral)
            if snap and world is not None:
                pt = world.grid.cell_to_world(world.grid.world_to_cell(pt))
            box = BoxObstacle.square(float(pt[0]), float(pt[1]), size)
            if world is None:
                break
            if wall_gap > 0.0 and min(world.box_clearance(box), _box_gap(box, placed)) < wall_gap:
                continue
            if (box_distance(ends, np.array([[box.xmin, box.ymin, box.xmax, box.ymax]]))
                    <= robot_radius + 0.05).any():
                continue
            trial = free.copy()
            check.carve(trial, box)
            if check.connected(trial):
                free = trial
                break
        else:
            raise ScenarioError(f'could not place obstacle {i + 1} of {n} on the path clear of '
                                f'start, goal and walls without blocking it in {max_tries} tries')
        placed.append(box)
    return placed


def random_moving_obstacles(path: np.ndarray, n: int, rng: np.random.Generator,
                            radius: float = 0.3, speed: float = 0.3, clear_radius: float = 2.5,
                            world: World | None = None, max_tries: int = 200,
                            start_xy=None, goal_xy=None, robot_radius: float = 0.0,
                            margin: float = 0.05,
                            end_margin: float | None = None) -> list[MovingObstacle]:
    """``n`` moving discs of ``radius`` [m] that start 1-2 m beside ``path`` (M, 2) [m], at
    least ``clear_radius`` [m] along it from either end, and head across it at ``speed`` [m/s].

    A start is redrawn when it lies within ``robot_radius + radius + end_margin`` [m] (default
    ``margin``) of start or goal (``start_xy`` / ``goal_xy``, default the path's ends) or,
    with ``world`` given, off the map or within ``radius + margin`` of a static obstacle (the
    grid, the map edge, the world's circles and boxes), and within ``margin`` of an earlier
    disc. ScenarioError when the path is too short or after ``max_tries`` draws of one
    disc."""
    path = np.asarray(path, float)
    seg, s = _arc_lengths(path)
    if isinstance(n, bool) or not (isinstance(n, (int, np.integer)) and n >= 0):
        raise ConfigError(f'n must be an integer >= 0, got {n!r}')
    end_margin = margin if end_margin is None else end_margin
    for name, val in (('radius', radius), ('speed', speed), ('clear_radius', clear_radius),
                      ('robot_radius', robot_radius), ('margin', margin),
                      ('end_margin', end_margin)):
        if not math.isfinite(val) or val < 0.0 or (name == 'radius' and val == 0.0):
            raise ConfigError(f'{name} must be a finite number >= 0 (radius > 0), got {val!r}')
    if n and s[-1] <= 2 * clear_radius:
        raise ScenarioError(f'path of {s[-1]:.2f} m is too short for moving obstacles '
                            f'{clear_radius:g} m along it from start and goal')
    ends = np.array([path[0] if start_xy is None else start_xy,
                     path[-1] if goal_xy is None else goal_xy], float).reshape(2, 2)
    out: list[MovingObstacle] = []
    for i in range(n):
        for _ in range(max_tries):
            base, normal = _point_at(path, seg, s, rng.uniform(clear_radius, s[-1] - clear_radius))
            normal = normal * rng.choice([-1.0, 1.0])
            p0 = base + normal * rng.uniform(1.0, 2.0)
            if np.hypot(*(ends - p0).T).min() <= robot_radius + radius + end_margin:
                continue
            if any(math.hypot(p0[0] - o.x, p0[1] - o.y) <= radius + o.r + margin for o in out):
                continue
            if world is None or (world.contains_point(p0)
                                 and world.static_distance(p0[None])[0] > radius + margin):
                break
        else:
            raise ScenarioError(f'could not place moving obstacle {i + 1} of {n} clear of the '
                                f'static obstacles, start, goal and the other discs in '
                                f'{max_tries} tries')
        v = -normal * speed + 0.0                      # + 0.0: no -0.0 in describe()
        out.append(MovingObstacle(float(p0[0]), float(p0[1]), radius, float(v[0]), float(v[1])))
    return out


def as_specs(items: Sequence | None, kind: str) -> list:
    """Obstacle specs from dataclasses or plain sequences: circles (x, y, r), boxes
    (xmin, ymin, xmax, ymax), moving (x, y, r, vx, vy)."""
    cls = {'circle': CircleObstacle, 'box': BoxObstacle, 'moving': MovingObstacle}[kind]
    out = []
    for item in items or ():
        if isinstance(item, cls):
            out.append(item)
            continue
        try:
            values = [float(v) for v in item]
        except (TypeError, ValueError):
            raise ConfigError(f'{kind} obstacle must be a {cls.__name__} or a list of numbers, '
                              f'got {item!r}') from None
        nfields = len(cls.__dataclass_fields__)
        if len(values) != nfields:
            raise ConfigError(f'{kind} obstacle needs {nfields} numbers, got {item!r}')
        out.append(cls(*values))
    return out
