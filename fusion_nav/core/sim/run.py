"""One simulated navigation run: plan, drive the fusion controller in the simulator, measure."""
from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from ..control.robot import RobotConfig, wrap_angle
from ..errors import ConfigError, FusionNavError, NoPathError
from ..maps.grid import OCCUPIED, GridMap
from ..planning.astar import warm_up
from .lidar import Lidar, LidarConfig
from .simulator import Simulator
from .world import World, as_specs, random_moving_obstacles, random_obstacles_on_path


def track_metrics(track: np.ndarray, velocities: np.ndarray, dt: float) -> dict[str, float]:
    """Length [m] and smoothness of a driven track (T, 3) with velocities (T, 2) at period dt [s].

    length_m and turning_angle_deg are those of the track's (x, y) polyline (core/metrics.py,
    the planner's Table 1 metrics: sum of the absolute heading changes between successive
    moving steps); rotation_deg is the robot's total absolute yaw change, turning in place
    included; mean_abs_w [rad/s] and rms_angular_acc [rad/s^2] are of the applied w.
    """
    from ..planning.metrics import path_length, turning_angle_deg
    track = np.asarray(track, float).reshape(-1, 3)
    if len(track) < 2:
        return {'length_m': 0.0, 'turning_angle_deg': 0.0, 'rotation_deg': 0.0,
                'mean_abs_w': 0.0, 'rms_angular_acc': 0.0}
    w = np.asarray(velocities, float).reshape(-1, 2)[1:, 1]     # row 0 is the start (no command)
    acc = np.diff(w) / dt if len(w) > 1 else np.zeros(1)
    return {'length_m': path_length(track[:, :2]),
            'turning_angle_deg': turning_angle_deg(track[:, :2]),
            'rotation_deg': float(np.degrees(np.abs(wrap_angle(np.diff(track[:, 2]))).sum())),
            'mean_abs_w': float(np.abs(w).mean()),
            'rms_angular_acc': float(np.sqrt((acc ** 2).mean()))}


@dataclass(frozen=True, eq=False)
class NavResult:
    """One simulated navigation run (times [s], lengths [m], angles [deg])."""

    reached: bool
    status: str                     # final controller status or 'timeout'
    reason: str
    collisions: int
    travel_time_s: float            # simulated
    length_m: float
    turning_angle_deg: float
    rotation_deg: float
    mean_abs_w: float
    rms_angular_acc: float
    min_clearance_m: float          # disc edge to the nearest obstacle
    plan_time_s: float              # wall time of the first global plan
    planned_length_m: float
    planned_turning_angle_deg: float
    replans: int
    steps: int
    wall_time_s: float              # the whole call, planning included
    real_time_factor: float         # simulated / wall time of the control loop (no planning)
    start: tuple[float, float, float]
    goal: tuple[float, float]
    planner: str
    theta: float
    seed: int
    track: np.ndarray               # (T, 3) poses, start included
    velocities: np.ndarray          # (T, 2) applied (v, w)
    plans: tuple                    # global paths (M, 2): the first plan, then each replan
    key_points: tuple               # their key points (K, 2)
    obstacles: dict                 # circles, boxes, moving (initial state) as lists
    moving_track: np.ndarray        # (T, M, 2) moving obstacle centres

    @property
    def success(self) -> bool:
        """Reached without any collision."""
        return self.reached and self.collisions == 0

    def to_dict(self, arrays: bool = False) -> dict:
        """JSON-able summary; ``arrays`` adds the track and the plans."""
        out = {k: getattr(self, k) for k in (
            'reached', 'status', 'reason', 'collisions', 'travel_time_s', 'length_m',
            'turning_angle_deg', 'rotation_deg', 'mean_abs_w', 'rms_angular_acc', 'min_clearance_m',
            'plan_time_s', 'planned_length_m', 'planned_turning_angle_deg', 'replans', 'steps',
            'wall_time_s', 'real_time_factor', 'planner', 'theta', 'seed')}
        out['start'] = list(self.start)
        out['goal'] = list(self.goal)
        out['success'] = self.success
        out['obstacles'] = self.obstacles
        if arrays:
            out['track'] = self.track.tolist()
            out['plans'] = [np.asarray(p).tolist() for p in self.plans]
        for key, val in out.items():                  # strict JSON has no inf/NaN
            if isinstance(val, float) and not math.isfinite(val):
                out[key] = None
        return out


def _resolve_preset(preset, theta):
    from ..control.dwa import DWAConfig
    from ..control.presets import load_preset
    if isinstance(preset, RobotConfig):
        robot, dwa_cfg = preset, DWAConfig()
    elif isinstance(preset, tuple) and len(preset) == 2:
        robot, dwa_cfg = preset
    else:
        robot, dwa_cfg = load_preset(preset)
    if theta is not None:
        if not (isinstance(theta, (int, float)) and math.isfinite(theta) and theta >= 0.0):
            raise ConfigError(f'theta must be a finite number >= 0, got {theta!r}')
        dwa_cfg = replace(dwa_cfg, theta=float(theta))
    return robot, dwa_cfg


def _sensed_grid(grid: GridMap, points: np.ndarray, pose=None, radius: float = 0.0) -> GridMap:
    """``grid`` with the cells holding sensed obstacle points marked occupied.

    The robot's footprint is cleared, as a Nav2 costmap does: points within ``radius`` of
    ``pose`` and the robot's own cell are not marked (on a coarse map a point beside the robot
    would otherwise block the cell it stands in, and every replan would fail at the start)."""
    if len(points) == 0:
        return grid
    points = np.asarray(points, dtype=float)
    if pose is not None:
        near = np.hypot(points[:, 0] - pose[0], points[:, 1] - pose[1]) <= radius
        points = points[~near]
    cells = grid.world_to_cell(points)
    cells = cells[grid.in_bounds(cells)]
    if pose is not None:
        own = grid.world_to_cell(np.asarray(pose[:2], dtype=float))
        cells = cells[(cells != own).any(axis=1)]
    data = np.array(grid.data)
    data[cells[:, 1], cells[:, 0]] = OCCUPIED
    return grid.with_data(data)


def _exact_ends(path: np.ndarray, keys: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The planner ends paths at the goal cell's centre: end them at the requested goal."""
    path, keys = np.array(path, float), np.array(keys, float)
    path[-1] = goal
    keys[-1] = goal
    return path, keys


def _build_world(truth: GridMap, path: np.ndarray, obstacles, moving, rng: np.random.Generator,
                 robot: RobotConfig, obstacle_size: float | None, wall_gap: float,
                 moving_radius: float, moving_speed: float) -> World:
    """The simulated world: ``truth`` plus unknown obstacles (a count drawn on ``path``, or
    specs) and moving ones (likewise)."""
    circles, boxes = [], []
    if isinstance(obstacles, (int, np.integer)):
        size = obstacle_size if obstacle_size is not None else max(truth.resolution, 0.5)
        boxes = random_obstacles_on_path(path, int(obstacles), rng, size=size, world=World(truth),
                                         robot_radius=robot.radius, wall_gap=wall_gap)
    else:
        for item in obstacles or ():
            n = len(item.__dataclass_fields__) if hasattr(item, '__dataclass_fields__') else len(item)
            (circles if n == 3 else boxes).append(item)
        circles, boxes = as_specs(circles, 'circle'), as_specs(boxes, 'box')
    if isinstance(moving, (int, np.integer)):
        movers = random_moving_obstacles(path, int(moving), rng, radius=moving_radius,
                                         speed=moving_speed, world=World(truth, circles, boxes))
    else:
        movers = as_specs(moving, 'moving')
    return World(truth, circles, boxes, movers)


class _Recorder:
    """Pre-allocated track, velocities and moving-obstacle positions of one run."""

    def __init__(self, sim: Simulator, n_steps: int) -> None:
        self.sim = sim
        m = len(sim.world.moving)
        self.track = np.empty((n_steps + 1, 3))
        self.vels = np.zeros((n_steps + 1, 2))
        self.moving = np.empty((n_steps + 1, m, 2))
        self.n = 0
        self.record()

    def record(self) -> None:
        if self.n == len(self.track):                      # the braking tail: grow
            self.track = np.vstack([self.track, np.empty_like(self.track[:16])])
            self.vels = np.vstack([self.vels, np.zeros_like(self.vels[:16])])
            self.moving = np.concatenate([self.moving, np.empty_like(self.moving[:16])])
        self.track[self.n] = self.sim.pose
        self.vels[self.n] = self.sim.velocity
        self.moving[self.n] = self.sim.world.moving[:, :2]
        self.n += 1


def run_navigation(grid: GridMap, start_pose, goal_xy, planner: str = 'adaptive',
                   preset='paper', theta: float | None = None, obstacles=0, moving=0,
                   seed: int = 0, timeout_s: float | None = None, world_grid: GridMap | None = None,
                   replan: bool = True, max_replans: int = 5, controller_cfg=None,
                   lidar_cfg: LidarConfig | None = None, obstacle_size: float | None = None,
                   obstacle_wall_gap: float = 0.0, moving_speed: float = 0.3,
                   moving_radius: float = 0.3, plan_radius: float | None = None,
                   global_path=None, goal_yaw: float | None = None, memory_scans: int = 10,
                   plan_kwargs: dict | None = None) -> NavResult:
    """Plan on ``grid`` with ``plan_path``, then drive the fusion controller in the simulator.

    preset: 'paper', 'xq5', a preset YAML path, a RobotConfig (default DWAConfig) or a
    (RobotConfig, DWAConfig) pair; ``theta`` overrides the trajcost weight.
    obstacles / moving: a count (drawn with ``seed`` on or near the planned path: squares of
    side ``obstacle_size`` [m], default the map resolution but at least 0.5 m, at least
    ``obstacle_wall_gap`` [m] from the static obstacles and each other; discs of
    ``moving_radius`` [m] crossing the path at ``moving_speed`` [m/s]) or explicit specs
    (circles (x, y, r) / boxes (xmin, ymin, xmax, ymax) / moving (x, y, r, vx, vy)).
    planner 'adaptive' follows the post-processed path (Douglas-Peucker key points + B-spline),
    'astar' (the traditional baseline) its raw grid path; ``plan_kwargs`` go to ``plan_path``
    and override both. ``world_grid``: the true static map if it differs from the planner's.
    ``global_path``: skip planning and follow this (M, 2) polyline (key points = its
    vertices). On BLOCKED the path is replanned on the map plus the points of the last
    ``memory_scans`` scans (at most ``max_replans`` times; no path around what is sensed ends
    the run as 'blocked'). Stops at REACHED, FAILED or after ``timeout_s`` simulated seconds
    (default 3 x planned length / v_max + 30 s), then brakes to a standstill (those steps are
    in the track and the travel time). Raises PlanningError if the first plan fails.
    """
    from ..control.controller import ControllerConfig, FusionController, NavStatus
    from ..planning.metrics import path_length, turning_angle_deg
    from ..planning.planner import plan_path
    from ..control.scan import scan_to_points

    wall0 = time.perf_counter()
    robot, dwa_cfg = _resolve_preset(preset, theta)
    start = np.asarray(start_pose, float).reshape(-1)
    goal = np.asarray(goal_xy, float).reshape(-1)
    if start.shape != (3,) or not np.isfinite(start).all():
        raise ConfigError(f'start_pose must be three finite numbers (x, y, yaw), got {start_pose!r}')
    if goal.shape != (2,) or not np.isfinite(goal).all():
        raise ConfigError(f'goal_xy must be two finite numbers (x, y), got {goal_xy!r}')
    if timeout_s is not None and not (math.isfinite(timeout_s) and timeout_s > 0.0):
        raise ConfigError(f'timeout_s must be a finite number > 0, got {timeout_s!r}')
    for name, val, least in (('max_replans', max_replans, 0), ('memory_scans', memory_scans, 1)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < least:
            raise ConfigError(f'{name} must be an integer >= {least}, got {val!r}')
    radius = robot.radius if plan_radius is None else float(plan_radius)
    # the traditional A* baseline drives its raw grid path; the adaptive A* its smoothed one
    kwargs = dict(algorithm=planner, robot_radius=radius, postprocess=planner != 'astar')
    kwargs.update(plan_kwargs or {})

    warm_up()                      # the one-off numba cache load is not planning time
    t0 = time.perf_counter()
    if global_path is None:
        res = plan_path(grid, start[:2], goal, **kwargs)
        path, keys = _exact_ends(res.path, res.key_points, goal)
    else:
        path = np.asarray(global_path, float).reshape(-1, 2)
        keys = path
    plan_time = time.perf_counter() - t0

    truth = world_grid if world_grid is not None else grid
    world = _build_world(truth, path, obstacles, moving, np.random.default_rng(seed), robot,
                         obstacle_size, obstacle_wall_gap, moving_radius, moving_speed)
    cfg = lidar_cfg if lidar_cfg is not None else LidarConfig()
    sim = Simulator(world, robot, cfg, seed=seed, initial_pose=start)
    ctrl = FusionController(robot, dwa_cfg, controller_cfg if controller_cfg is not None
                            else ControllerConfig())
    ctrl.set_path(keys, path, goal_yaw)
    dt = robot.dt
    if timeout_s is None:
        timeout_s = 3.0 * path_length(path) / robot.v_max + 30.0
    rec = _Recorder(sim, int(math.ceil(timeout_s / dt - 1e-9)))
    plans, key_sets = [path], [keys]
    memory: deque = deque(maxlen=int(memory_scans))
    status, reason, replans, note = 'timeout', f'no arrival within {timeout_s:g} s', 0, ''
    loop0 = time.perf_counter()
    while sim.time < timeout_s - 1e-9:
        pose = sim.pose
        pts = scan_to_points(sim.scan(), cfg.angle_min, cfg.increment, cfg.range_min,
                             cfg.range_max, pose)
        if len(pts):                    # a hair beyond the surface: into the obstacle's cell
            ray = pts - pose[:2]
            memory.append(pts + 1e-4 * ray / np.maximum(np.hypot(ray[:, 0], ray[:, 1]), 1e-9)[:, None])
        out = ctrl.update(sim.time, pose, sim.velocity, pts)
        st = NavStatus(out.status)
        if st in (NavStatus.REACHED, NavStatus.FAILED) or \
                (st is NavStatus.BLOCKED and (not replan or replans >= max_replans)):
            status, reason = st.value, out.reason
            break
        if st is NavStatus.BLOCKED:
            replans += 1
            try:
                seen = np.concatenate(list(memory)) if memory else np.zeros((0, 2))
                res = plan_path(_sensed_grid(grid, seen, pose, robot.radius), pose[:2], goal,
                                **kwargs)
            except NoPathError as exc:                  # the sensed obstacles close the way
                status, reason = st.value, f'no path around the sensed obstacles: {exc}'
                break
            except FusionNavError as exc:               # e.g. the start is inside what is sensed
                note = f'; last replan failed: {exc}'
                ctrl.set_path(key_sets[-1], plans[-1], goal_yaw)   # keep trying the last path
            else:
                path, keys = _exact_ends(res.path, res.key_points, goal)
                plans.append(path)
                key_sets.append(keys)
                ctrl.set_path(keys, path, goal_yaw)
        sim.step(out.v, out.w, dt)
        rec.record()
    if status != NavStatus.REACHED.value:                # brake to a standstill (recorded)
        steps = math.ceil(max(robot.v_max / robot.acc_v_max, robot.w_max / robot.acc_w_max) / dt) + 2
        for _ in range(steps):
            if np.abs(sim.velocity).max() <= 1e-9:
                break
            sim.step(0.0, 0.0, dt)
            rec.record()
    now = time.perf_counter()
    track, vels, mtrack = rec.track[:rec.n], rec.vels[:rec.n], rec.moving[:rec.n]
    m = track_metrics(track, vels, dt)
    return NavResult(
        reached=status == NavStatus.REACHED.value, status=status, reason=reason + note,
        collisions=sim.collisions, travel_time_s=sim.time, length_m=m['length_m'],
        turning_angle_deg=m['turning_angle_deg'], rotation_deg=m['rotation_deg'],
        mean_abs_w=m['mean_abs_w'], rms_angular_acc=m['rms_angular_acc'],
        min_clearance_m=float(sim.min_clearance), plan_time_s=plan_time,
        planned_length_m=path_length(plans[0]), planned_turning_angle_deg=turning_angle_deg(plans[0]),
        replans=replans, steps=sim.steps, wall_time_s=now - wall0,
        real_time_factor=sim.time / (now - loop0) if now > loop0 else math.inf,
        start=tuple(float(v) for v in start), goal=tuple(float(v) for v in goal),
        planner=planner if global_path is None else 'given', theta=float(dwa_cfg.theta),
        seed=int(seed), track=track, velocities=vels, plans=tuple(plans),
        key_points=tuple(key_sets), obstacles=world.describe(), moving_track=mtrack)
