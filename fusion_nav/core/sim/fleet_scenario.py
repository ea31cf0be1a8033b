"""Scenarios for several robots in one world: given or generated starts and goals, validated.

``build_fleet`` turns a map, N starts (x, y, yaw), N goals (x, y), a ``ScenarioSpec`` and a
seed into a ``FleetScenario`` (the shared ``World`` plus the checked starts and goals); random
obstacles go on robot 1's reference path (``scenario.build_world``), and must leave every
other robot's start and goal clear. ``exchange_positions`` generates the usual multi-robot
test: robots on a circle swap with the robot opposite ('circle'), or two robots at the two
ends of a corridor swap ('corridor'); the seed turns and jitters the layout.
``load_fleet_file`` reads the same from a YAML/JSON scenario file.
"""
from __future__ import annotations

from dataclasses import dataclass
import json
import math
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..maps.grid import GridMap
from .limits import MAX_ROBOTS
from .scenario import ScenarioSpec, build_world, check_robot_fits
from .world import ScenarioError, World

START_GAP = 0.05        # [m] least gap between two robots' discs at their starts (and goals)
LAYOUTS = ('circle', 'corridor')


@dataclass(frozen=True, eq=False)
class FleetScenario:
    """A built fleet scenario: the shared ``world``, ``starts`` (N, 3), ``goals`` (N, 2)."""

    world: World
    starts: np.ndarray
    goals: np.ndarray
    spec: ScenarioSpec
    seed: int
    robot_radius: float

    def describe(self) -> dict:
        """The obstacles, starts, goals and seed (JSON-able)."""
        return {**self.world.describe(), 'starts': self.starts.tolist(),
                'goals': self.goals.tolist(), 'seed': self.seed}


def check_robot_count(n) -> int:
    """``n`` as a robot count in 1..MAX_ROBOTS, else ScenarioError naming ``robots``."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= MAX_ROBOTS:
        raise ScenarioError(f'robots must be an integer in 1..{MAX_ROBOTS}, got {n!r}')
    return int(n)


def check_robot_names(names) -> list[str]:
    """Robot names usable as ROS namespaces (a letter, then letters, digits, '_'), distinct;
    ScenarioError naming ``robots`` otherwise."""
    import re
    names = list(names)
    check_robot_count(len(names))
    for name in names:
        if not isinstance(name, str) or not re.fullmatch(r'[A-Za-z][A-Za-z0-9_]*', name):
            raise ScenarioError(f'robots: {name!r} is not a namespace name (a letter, then '
                                f'letters, digits or _)')
    if len(set(names)) != len(names):
        raise ScenarioError(f'robots: names must differ, got {names}')
    return names


def _poses(name: str, values, width: int) -> np.ndarray:
    out = []
    for k, v in enumerate(values):
        try:
            p = np.asarray(v, float).reshape(-1) if np.ndim(v) else np.array([np.nan])
        except (TypeError, ValueError):
            p = np.array([np.nan])
        if width == 2 and p.shape == (3,):
            p = p[:2]
        if width == 3 and p.shape == (2,):
            p = np.append(p, 0.0)
        if p.shape != (width,) or not np.isfinite(p).all():
            what = '(x, y, yaw)' if width == 3 else '(x, y)'
            raise ScenarioError(f'{name}[{k + 1}] must be {width} finite numbers {what}, '
                                f'got {v!r}')
        out.append(p)
    return np.array(out, float).reshape(-1, width)


def validate_fleet(grid: GridMap, starts, goals, robot_radius: float,
                   robots: int | None = None, world: World | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Checked starts (N, 3) and goals (N, 2): as many as ``robots`` (when given), each on the
    map and clear of the walls (and of ``world``'s obstacles) for a disc of ``robot_radius``,
    no two starts (nor two goals) with overlapping discs. ScenarioError naming the field."""
    if robots is not None:
        check_robot_count(robots)
    starts = _poses('start', starts, 3)
    goals = _poses('goal', goals, 2)
    n = check_robot_count(len(starts) if robots is None else robots)
    if len(starts) != n:
        raise ScenarioError(f'robots = {n} needs {n} starts, got {len(starts)}')
    if len(goals) != n:
        raise ScenarioError(f'robots = {n} needs {n} goals, got {len(goals)}')
    truth = world if world is not None else World(grid)
    for name, pts in (('start', starts[:, :2]), ('goal', goals)):
        for k, p in enumerate(pts):
            check_robot_fits(truth, f'{name} of robot {k + 1}', p, robot_radius)
        need = 2.0 * robot_radius + START_GAP
        for i in range(n):
            for j in range(i + 1, n):
                gap = float(np.hypot(*(pts[i] - pts[j])))
                if gap < need:
                    raise ScenarioError(
                        f'robots {i + 1} and {j + 1} {name} overlapping: {name}s {gap:.2f} m '
                        f'apart, need >= {need:.2f} m (2 x robot_radius + {START_GAP:g})')
    return starts, goals


def build_fleet(grid: GridMap, starts, goals, spec: ScenarioSpec | None, seed: int,
                robot_radius: float, robots: int | None = None) -> FleetScenario:
    """The world of a fleet scenario (see the module docstring). Raises ScenarioError when the
    starts and goals do not fit (count, off the map, in a wall, overlapping) or the scenario
    cannot be built."""
    spec = spec if spec is not None else ScenarioSpec()
    starts, goals = validate_fleet(grid, starts, goals, robot_radius, robots)
    scen = build_world(grid, starts[0, :2], goals[0], spec, seed, robot_radius)
    if spec.random and len(starts) > 1:
        validate_fleet(grid, starts, goals, robot_radius, robots, world=scen.world)
    return FleetScenario(scen.world, starts, goals, spec, int(seed), float(robot_radius))


def exchange_positions(grid: GridMap, robots: int, layout: str = 'circle', seed: int = 0,
                       margin: float = 1.0, jitter: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    """Starts (N, 3) and goals (N, 2) of robots exchanging positions on ``grid``.

    'circle': N robots evenly spaced on a circle about the map centre, ``margin`` [m] inside
    the map's smaller half-size, each facing the centre, each going to the point opposite;
    the seed turns the circle by a random phase and shrinks its radius by up to ``jitter``.
    'corridor' (2 robots): the two ends of the map's long axis, ``margin`` [m] from the ends,
    swapping; the seed shifts each across the corridor by up to ``jitter`` [m].
    """
    n = check_robot_count(robots)
    if layout not in LAYOUTS:
        raise ScenarioError(f'layout must be one of {", ".join(LAYOUTS)}, got {layout!r}')
    rng = np.random.default_rng(seed)
    w, h = grid.size_m
    ox, oy, _ = grid.origin
    c = np.array([ox + w / 2, oy + h / 2])
    if layout == 'circle':
        radius = min(w, h) / 2 - margin - rng.uniform(0.0, jitter)
        phase = rng.uniform(0.0, 2.0 * math.pi / n)
        a = phase + 2.0 * math.pi * np.arange(n) / n
        ring = np.stack([np.cos(a), np.sin(a)], axis=1)
        starts = np.column_stack([c + radius * ring, np.arctan2(-ring[:, 1], -ring[:, 0])])
        goals = c - radius * ring
        return starts, goals
    if n != 2:
        raise ScenarioError(f'layout corridor takes 2 robots, got {n}')
    along = 0 if w >= h else 1
    half = (w if along == 0 else h) / 2 - margin
    ends = np.array([c, c], float)
    ends[0, along] -= half
    ends[1, along] += half
    ends[:, 1 - along] += rng.uniform(-jitter, jitter, 2)
    yaw0 = 0.0 if along == 0 else math.pi / 2
    starts = np.column_stack([ends, [yaw0, yaw0 + math.pi]])
    goals = ends[::-1].copy()
    goals[:, 1 - along] = ends[:, 1 - along]          # each keeps its side of the corridor
    return starts, goals


def load_fleet_file(path: str | Path) -> dict:
    """A fleet scenario file (YAML or JSON): ``robots: [{start: [x, y, yaw], goal: [x, y]},
    ...]``, optional ``map``, ``obstacles``/``moving`` (counts or specs) and ``seed``. Returns
    {'starts', 'goals', 'map', 'spec', 'seed'}; ConfigError naming the file and field."""
    p = Path(path)
    try:
        text = p.read_text(encoding='utf-8')
    except OSError as exc:
        raise ConfigError(f'{p}: cannot read the scenario file: {exc.strerror or exc}') from None
    try:
        if p.suffix.lower() == '.json':
            doc = json.loads(text)
        else:
            import yaml
            doc = yaml.safe_load(text)
    except Exception as exc:  # noqa: BLE001 - any parser error is bad input
        raise ConfigError(f'{p}: not a valid scenario file: {exc}') from None
    if not isinstance(doc, dict) or not isinstance(doc.get('robots'), list) or not doc['robots']:
        raise ConfigError(f'{p}: field robots must be a non-empty list of {{start, goal}}')
    starts, goals = [], []
    for k, item in enumerate(doc['robots']):
        if not isinstance(item, dict) or 'start' not in item or 'goal' not in item:
            raise ConfigError(f'{p}: field robots[{k}] needs start [x, y, yaw] and goal [x, y]')
        starts.append(item['start'])
        goals.append(item['goal'])
    try:
        spec = ScenarioSpec(obstacles=doc.get('obstacles', 0), moving=doc.get('moving', 0))
    except ConfigError as exc:
        raise ConfigError(f'{p}: {exc}') from None
    seed = doc.get('seed', 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f'{p}: field seed must be an integer >= 0, got {seed!r}')
    return {'starts': _poses('start', starts, 3), 'goals': _poses('goal', goals, 2),
            'map': doc.get('map'), 'spec': spec, 'seed': seed}
