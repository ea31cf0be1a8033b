"""Seeded scenarios: the one place that turns a map, start, goal, spec and seed into a World.

``build_world`` is deterministic in its arguments only: it plans its own reference path on the
static truth grid (traditional A*, raw grid path, inflated by the robot radius), so the world
never depends on the planner the robot drives with later, and it draws every random number
from one ``np.random.default_rng(seed)`` in a fixed order (the boxes, then the moving discs).
The simulator run, the ``sim_base`` node and the experiment script all build their worlds
here, so one seed gives one ``World.describe()`` everywhere.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Sequence, Union

import numpy as np

from ..errors import ConfigError, PlanningError
from ..maps.grid import GridMap
from .limits import MAX_MOVING, MAX_OBSTACLES
from .world import (
    BoxObstacle,
    CircleObstacle,
    MovingObstacle,
    PassageCheck,
    ScenarioError,
    World,
    as_specs,
    random_moving_obstacles,
    random_obstacles_on_path,
)

__all__ = ['MAX_MOVING', 'MAX_OBSTACLES', 'Scenario', 'ScenarioError', 'ScenarioSpec',
           'build_world']

MOVING_GAP = 0.05           # [m] a random moving disc starts at least this far from walls

StaticSpec = Union[CircleObstacle, BoxObstacle]
_KINDS = {CircleObstacle: 'circle', BoxObstacle: 'box', MovingObstacle: 'moving'}


def _number(name: str, value, least: float, strict: bool = False) -> float:
    """``value`` as a float, or ConfigError naming ``ScenarioSpec.<name>`` and the value."""
    ok = (isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
          and math.isfinite(value) and (value > least if strict else value >= least))
    if not ok:
        bound = f'> {least:g}' if strict else f'>= {least:g}'
        raise ConfigError(f'ScenarioSpec.{name} must be a finite number {bound}, got {value!r}')
    return float(value)


def _count_or_specs(name: str, value, cap: int, kinds: tuple[str, ...]):
    """An integer count in [0, cap] or a tuple of obstacle specs of ``kinds``."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        if value < 0:
            raise ConfigError(f'ScenarioSpec.{name} must be a count >= 0 or a list of obstacle '
                              f'specs, got {value!r}')
        if value > cap:
            raise ConfigError(f'ScenarioSpec.{name} = {value!r} exceeds the cap of {cap} '
                              f'random obstacles')
        return int(value)
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence | np.ndarray):
        raise ConfigError(f'ScenarioSpec.{name} must be a count >= 0 or a list of obstacle '
                          f'specs, got {value!r}')
    out = []
    for k, item in enumerate(value):
        if isinstance(item, (CircleObstacle, BoxObstacle, MovingObstacle)):
            kind = _KINDS[type(item)]
        else:
            try:
                n = len(item)
            except TypeError:
                n = -1
            kind = {3: 'circle', 4: 'box', 5: 'moving'}.get(n, '')
        if kind not in kinds:
            want = ' or '.join({'circle': '(x, y, r)', 'box': '(xmin, ymin, xmax, ymax)',
                                'moving': '(x, y, r, vx, vy)'}[k] for k in kinds)
            raise ConfigError(f'ScenarioSpec.{name}[{k}] must be {want}, got {item!r}')
        try:
            out += as_specs([item], kind)
        except ConfigError as exc:
            raise ConfigError(f'ScenarioSpec.{name}[{k}]: {exc}') from None
    return tuple(out)


@dataclass(frozen=True)
class ScenarioSpec:
    """What to put into the world besides the static map.

    obstacles: a count of random squares (at most ``MAX_OBSTACLES``) on the reference path, or
        explicit circles (x, y, r) / boxes (xmin, ymin, xmax, ymax) [m] (dataclasses or tuples).
    moving: a count of random discs (at most ``MAX_MOVING``) crossing the reference path, or
        explicit moving discs (x, y, r, vx, vy) [m, m/s].
    obstacle_size: side of a random square [m]; None: the map resolution, at least 0.5 m.
    moving_radius, moving_speed: of a random disc [m], [m/s].
    passage_margin: the random squares leave start and goal connected for a disc of
        ``robot_radius + passage_margin`` [m] (a robot does not squeeze through a gap of its
        own width).
    wall_gap: least gap [m] between a random square and the static obstacles or another square.
    end_clearance: arc length [m] of the reference path at each end kept free of random
        squares (plus half their diagonal) and of the start points of random discs.
    lateral: sideways shift [m] of a random square off the path, drawn in [-lateral, lateral].
    snap: centre each random square on the map cell it falls in.
    """

    obstacles: int | tuple[StaticSpec, ...] = 0
    moving: int | tuple[MovingObstacle, ...] = 0
    obstacle_size: float | None = None
    moving_radius: float = 0.3
    moving_speed: float = 0.3
    passage_margin: float = 0.15
    wall_gap: float = 0.0
    end_clearance: float = 2.5
    lateral: float = 0.3
    snap: bool = False

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, 'obstacles', _count_or_specs('obstacles', self.obstacles, MAX_OBSTACLES,
                                                ('circle', 'box')))
        set_(self, 'moving', _count_or_specs('moving', self.moving, MAX_MOVING, ('moving',)))
        if self.obstacle_size is not None:
            set_(self, 'obstacle_size', _number('obstacle_size', self.obstacle_size, 0.0, True))
        set_(self, 'moving_radius', _number('moving_radius', self.moving_radius, 0.0, True))
        for name in ('moving_speed', 'passage_margin', 'wall_gap', 'end_clearance', 'lateral'):
            set_(self, name, _number(name, getattr(self, name), 0.0))
        if not isinstance(self.snap, (bool, np.bool_)):
            raise ConfigError(f'ScenarioSpec.snap must be true or false, got {self.snap!r}')
        set_(self, 'snap', bool(self.snap))

    @property
    def random(self) -> bool:
        """True when the spec draws random obstacles (and so needs a reference path)."""
        return isinstance(self.obstacles, int) and self.obstacles > 0 or \
            isinstance(self.moving, int) and self.moving > 0

    def size_on(self, grid: GridMap) -> float:
        """The side [m] of a random square on ``grid``."""
        return self.obstacle_size if self.obstacle_size is not None else max(grid.resolution, 0.5)


@dataclass(frozen=True, eq=False)
class Scenario:
    """A built scenario: the ``world``, the ``reference_path`` (M, 2) [m] the random obstacles
    were placed on (None when nothing was random), and the ``spec`` and ``seed`` it came from."""

    world: World
    reference_path: np.ndarray | None
    spec: ScenarioSpec
    seed: int
    robot_radius: float = field(default=0.0)

    def describe(self) -> dict:
        """The world's obstacles plus the seed (JSON-able)."""
        return {**self.world.describe(), 'seed': self.seed}


def _point(name: str, xy) -> np.ndarray:
    p = np.asarray(xy, float).reshape(-1) if np.ndim(xy) else np.array([np.nan])
    if p.shape != (2,) or not np.isfinite(p).all():
        raise ConfigError(f'{name} must be two finite numbers (x, y), got {xy!r}')
    return p


def _reference_path(grid: GridMap, static: World, start: np.ndarray, goal: np.ndarray,
                    robot_radius: float) -> np.ndarray:
    """The traditional A* raw path from start to goal on the static grid, ending exactly at
    start and goal; ScenarioError when an end is unusable or there is no path."""
    from ..planning.planner import plan_path
    for name, p in (('start', start), ('goal', goal)):
        check_robot_fits(static, name, p, robot_radius)
    try:
        res = plan_path(grid, tuple(start), tuple(goal), algorithm='astar',
                        robot_radius=robot_radius, postprocess=False)
    except PlanningError as exc:
        raise ScenarioError(f'start ({start[0]:g}, {start[1]:g}) and goal ({goal[0]:g}, '
                            f'{goal[1]:g}) are not connected for robot_radius {robot_radius:g} m '
                            f'even without obstacles: {exc}') from exc
    path = np.array(res.path, float).reshape(-1, 2)
    if len(path) < 2:
        path = np.array([start, goal])
    path[0], path[-1] = start, goal
    return path


def build_world(grid: GridMap, start_xy, goal_xy, spec: ScenarioSpec, seed: int,
                robot_radius: float) -> Scenario:
    """The world of one scenario on the static truth ``grid`` for a robot of ``robot_radius``
    [m] going from ``start_xy`` to ``goal_xy`` (x, y) [m].

    Random squares (``spec.obstacles`` a count) go on the reference path (see the module
    docstring) and leave start and goal connected for a disc of ``robot_radius +
    spec.passage_margin``; random discs (``spec.moving`` a count) start 1-2 m beside it and
    head across it, never within ``moving_radius + 0.05`` m of a static obstacle or a square,
    nor within ``robot_radius + moving_radius + max(passage_margin, 0.05)`` of start or goal.
    Explicit specs are used as they are (no checks against the map). Returns a ``Scenario``
    (``.world``, ``.reference_path``). Raises ConfigError for bad arguments and ScenarioError
    when the scenario cannot be built (start or goal off the map or in a wall, no path, no
    passage for the margin, a path too short, obstacles that cannot be placed).
    """
    if not isinstance(grid, GridMap):
        raise ConfigError(f'grid must be a GridMap, got {type(grid).__name__}')
    if not isinstance(spec, ScenarioSpec):
        raise ConfigError(f'spec must be a ScenarioSpec, got {type(spec).__name__}')
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f'seed must be an integer >= 0, got {seed!r}')
    if isinstance(robot_radius, bool) or not isinstance(robot_radius, (int, float, np.number)) \
            or not math.isfinite(robot_radius) or robot_radius < 0.0:
        raise ConfigError(f'robot_radius must be a finite number >= 0 [m], got {robot_radius!r}')
    start, goal = _point('start_xy', start_xy), _point('goal_xy', goal_xy)
    robot_radius, seed = float(robot_radius), int(seed)

    static = () if isinstance(spec.obstacles, int) else spec.obstacles
    circles = [o for o in static if isinstance(o, CircleObstacle)]
    boxes = [o for o in static if isinstance(o, BoxObstacle)]
    movers = [] if isinstance(spec.moving, int) else list(spec.moving)
    path = None
    if spec.random:
        path = _reference_path(grid, World(grid, circles, boxes), start, goal, robot_radius)
        rng = np.random.default_rng(seed)
        if isinstance(spec.obstacles, int) and spec.obstacles > 0:
            passage = robot_radius + spec.passage_margin
            check = PassageCheck(World(grid), start, goal, passage)
            for which, name in ((0, 'start'), (1, 'goal')):
                if not check.end_is_free(which):
                    p = (start, goal)[which]
                    raise ScenarioError(
                        f'{name} ({p[0]:g}, {p[1]:g}) has less clearance than robot_radius + '
                        f'passage_margin = {passage:g} m: passage_margin {spec.passage_margin:g} '
                        f'is too wide for this map')
            if not check.connected():
                raise ScenarioError(
                    f'start and goal are not connected for a disc of robot_radius + '
                    f'passage_margin = {passage:g} m: passage_margin {spec.passage_margin:g} is '
                    f'too wide for this map')
            boxes = random_obstacles_on_path(
                path, spec.obstacles, rng, size=spec.size_on(grid), world=World(grid),
                clear_radius=spec.end_clearance, lateral=spec.lateral, robot_radius=robot_radius,
                snap=spec.snap, wall_gap=spec.wall_gap, passage_radius=passage, start_xy=start,
                goal_xy=goal)
        if isinstance(spec.moving, int) and spec.moving > 0:
            movers = random_moving_obstacles(
                path, spec.moving, rng, radius=spec.moving_radius, speed=spec.moving_speed,
                clear_radius=spec.end_clearance, world=World(grid, circles, boxes),
                start_xy=start, goal_xy=goal, robot_radius=robot_radius,
                margin=MOVING_GAP, end_margin=max(spec.passage_margin, MOVING_GAP))
    world = World(grid, circles, boxes, movers)
    check_robot_fits(world, 'start', start, robot_radius)
    return Scenario(world, path, spec, seed, robot_radius)


def check_robot_fits(world: World, where: str, xy, robot_radius: float) -> None:
    """ScenarioError naming ``where`` when a robot disc of ``robot_radius`` [m] at ``xy`` is
    off the map or inside or touching a static obstacle (the map's walls and edges included,
    as the simulator counts contacts)."""
    p = np.asarray(xy, float).reshape(2)
    if not world.contains_point(p):
        raise ScenarioError(f'{where} ({p[0]:g}, {p[1]:g}) is off the map')
    d = float(world.distance(p[None])[0])
    if d <= robot_radius:
        raise ScenarioError(f'{where} ({p[0]:g}, {p[1]:g}) is inside or touching a wall or '
                            f'an obstacle: {d:.3f} m clearance for robot_radius '
                            f'{robot_radius:g} m')
