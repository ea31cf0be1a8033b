"""One simulated navigation run: the navigator (both halves) against the simulator, measured.

``run_navigation`` wires the global navigator and the local supervisor of
``core.navigation`` to the simulator in one process, exchanging the same plans and statuses
the ROS nodes exchange on topics: the same behaviour, in simulated time, far faster than real
time. The world comes from the seeded scenario builder (``core.sim.scenario``).
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace
import math
import time

import numpy as np

from ..control.controller import ControllerConfig
from ..control.robot import RobotConfig, wrap_angle
from ..control.scan import scan_to_points
from ..errors import ConfigError, PlanningError
from ..maps.grid import GridMap
from ..navigation.config import (
    NavigatorConfig,
    ObstacleLayerConfig,
    PlannerConfig,
    SupervisorConfig,
    TrackerConfig,
)
from ..navigation.global_navigator import GlobalNavigator, NavEvent, Plan
from ..navigation.supervisor import LocalSupervisor
from ..navigation.tracker import velocity_errors
from ..planning.astar import warm_up
from ..planning.metrics import path_length, turning_angle_deg
from .lidar import LidarConfig
from .scenario import ScenarioSpec, build_world
from .simulator import Simulator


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
    recoveries: int = 0             # recovery actions of the supervisor's ladder
    events: tuple = ()              # (t [s], status, reason) at every change
    track_velocity_errors: tuple = ()   # [m/s] every control step's tracked moving obstacles
    tracks: tuple = ()              # (t [s], (K, 7) predicted moving tracks) per control step

    @property
    def success(self) -> bool:
        """Reached without any collision."""
        return self.reached and self.collisions == 0

    def to_dict(self, arrays: bool = False) -> dict:
        """JSON-able summary; ``arrays`` adds the track and the plans."""
        out = {k: getattr(self, k) for k in (
            'reached', 'status', 'reason', 'collisions', 'travel_time_s', 'length_m',
            'turning_angle_deg', 'rotation_deg', 'mean_abs_w', 'rms_angular_acc',
            'min_clearance_m',
            'plan_time_s', 'planned_length_m', 'planned_turning_angle_deg', 'replans', 'steps',
            'recoveries',
            'wall_time_s', 'real_time_factor', 'planner', 'theta', 'seed')}
        out['start'] = list(self.start)
        out['goal'] = list(self.goal)
        out['success'] = self.success
        out['obstacles'] = self.obstacles
        errs = self.track_velocity_errors
        out['track_velocity_error_mps'] = float(np.median(errs)) if len(errs) else None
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


def _deliver(sup: LocalSupervisor, t: float, event: NavEvent | None, plans: list) -> None:
    """Hand a navigator decision to the supervisor, as the topics do between the nodes."""
    if event is None:
        return
    if event.kind == 'planned':
        if sup.on_plan(t, event.plan):
            plans.append(event.plan)
    elif event.kind == 'failed':
        sup.on_goal_failed(t, event.reason, event.goal)
    elif event.kind == 'replan_failed':
        sup.on_replan_failed(t, event.reason)


def _planner_config(planner: str, plan_kwargs: dict | None) -> PlannerConfig:
    known = {f.name for f in fields(PlannerConfig)}
    extra = dict(plan_kwargs or {})
    bad = sorted(set(extra) - known)
    if bad:
        raise ConfigError(f'plan_kwargs: unknown setting(s) {", ".join(bad)} '
                          f'(allowed: {", ".join(sorted(known))})')
    extra.setdefault('algorithm', planner)
    return PlannerConfig(**extra)


def _check_pose(name: str, value) -> np.ndarray:
    pose = np.asarray(value, float).reshape(-1)
    if pose.shape != (3,) or not np.isfinite(pose).all():
        raise ConfigError(f'{name} must be three finite numbers (x, y, yaw), got {value!r}')
    return pose


def _check_goal(name: str, value) -> np.ndarray:
    goal = np.asarray(value, float).reshape(-1)
    if goal.shape != (2,) or not np.isfinite(goal).all():
        raise ConfigError(f'{name} must be two finite numbers (x, y), got {value!r}')
    return goal


def _check_run_args(timeout_s, scan_rate) -> None:
    if timeout_s is not None and not (math.isfinite(timeout_s) and timeout_s > 0.0):
        raise ConfigError(f'timeout_s must be a finite number > 0, got {timeout_s!r}')
    if not (math.isfinite(scan_rate) and scan_rate > 0.0):
        raise ConfigError(f'scan_rate must be a finite number > 0 [Hz], got {scan_rate!r}')


def _supervisor_config(supervisor_cfg: SupervisorConfig | None, replan: bool) -> SupervisorConfig:
    sup_cfg = supervisor_cfg if supervisor_cfg is not None else SupervisorConfig()
    return sup_cfg if replan else replace(sup_cfg, recoveries=())


class RobotRun:
    """One robot's navigation against its simulated body ``sim``: the global navigator and
    the local supervisor exchanging what the ROS nodes exchange on topics, recorded.

    The caller (``drive``) owns the clock and the physics: per control period it asks every
    robot for ``command()``, steps the world ``n_sub`` times and calls ``after_step`` of every
    robot after each sub-step (the lidar scans at ``scan_rate``). A finished robot commands a
    stop; the track keeps its braking steps (not after 'reached').
    """

    def __init__(self, sim: Simulator, grid: GridMap, robot: RobotConfig, dwa_cfg,
                 pcfg: PlannerConfig, sup_cfg: SupervisorConfig, lidar_cfg: LidarConfig,
                 start: np.ndarray, goal: np.ndarray, goal_yaw: float | None = None,
                 global_path=None, timeout_s: float | None = None, scan_rate: float = 10.0,
                 controller_cfg: ControllerConfig | None = None,
                 navigator_cfg: NavigatorConfig | None = None,
                 layer_cfg: ObstacleLayerConfig | None = None,
                 tracker_cfg: TrackerConfig | None = None, observer=None) -> None:
        self.sim, self.grid, self.robot, self.cfg = sim, grid, robot, lidar_cfg
        self.dwa_cfg, self.pcfg = dwa_cfg, pcfg
        self.nav = GlobalNavigator(robot, pcfg, navigator_cfg, layer_cfg, tracker_cfg)
        self.sup = LocalSupervisor(robot, dwa_cfg, controller_cfg, sup_cfg, tracker_cfg)
        self.observe = observer if observer is not None else (lambda kind, t, data: None)
        self.v_errors: list[np.ndarray] = []
        self.tracks: list[tuple[float, np.ndarray]] = []
        self.start, self.goal, self.goal_yaw = start, goal, goal_yaw
        self.global_path = global_path
        self.timeout_s = timeout_s
        self.n_sub = max(1, round(robot.dt * scan_rate))
        self.h = robot.dt / self.n_sub
        self.angles = lidar_cfg.angle_min + lidar_cfg.increment * np.arange(lidar_cfg.beams)
        self.plans: list[Plan] = []
        self.events: list[tuple[float, str, str]] = []
        self.active = True
        self.status, self.reason = 'timeout', ''
        self.plan_time = 0.0
        self.end_time, self.end_steps = 0.0, 0
        self.ranges = None

    def plan_first(self) -> None:
        """Give the navigator the map, pose and goal and make (or adopt) the first plan.
        Raises PlanningError when it fails."""
        nav, start, goal = self.nav, self.start, self.goal
        self.observe('start', 0.0, {'sim': self.sim, 'grid': self.grid, 'goal': goal,
                                    'goal_yaw': self.goal_yaw, 'lidar': self.cfg})
        nav.set_map(self.grid)
        self.sup.set_map(self.grid)
        nav.set_pose(0.0, start)
        goal_id = nav.set_goal(0.0, goal, self.goal_yaw)
        t0 = time.perf_counter()
        if self.global_path is None:
            first = nav.step(0.0)
            if first is None or first.kind != 'planned':
                if first is not None and isinstance(first.error, PlanningError):
                    raise first.error
                raise PlanningError(first.reason if first is not None else 'no plan')
        else:
            path = np.asarray(self.global_path, float).reshape(-1, 2)
            first = NavEvent('planned', plan=nav.adopt(Plan(
                plan_id=0, goal_id=goal_id, stamp=0.0, goal=tuple(goal),
                goal_yaw=self.goal_yaw, path=path, key_points=path, raw_path=path,
                trigger='given', start=tuple(start))))
        self.plan_time = time.perf_counter() - t0
        _deliver(self.sup, 0.0, first, self.plans)
        for plan in self.plans:
            self.observe('plan', 0.0, {'plan': plan})
        if self.timeout_s is None:
            self.timeout_s = 3.0 * path_length(self.plans[0].path) / self.robot.v_max + 30.0
        self.status, self.reason = 'timeout', f'no arrival within {self.timeout_s:g} s'
        steps = int(math.ceil(self.timeout_s / self.robot.dt - 1e-9)) * self.n_sub
        self.rec = _Recorder(self.sim, steps)

    def sense(self) -> None:
        """Scan and hand pose and scan to the navigator (after every physics sub-step)."""
        sim = self.sim
        pose = sim.pose
        self.ranges = sim.scan()
        self.nav.set_pose(sim.time, pose)
        self.nav.update_scan(sim.time, pose, self.ranges, self.angles, self.cfg.range_min,
                             self.cfg.range_max)
        self.observe('state', sim.time, {'sim': sim, 'ranges': self.ranges})

    def command(self) -> tuple[float, float]:
        """One control period at the simulator's time: the supervisor's (v, w), or a stop
        once the robot has finished (reached, failed or timed out)."""
        if not self.active:
            return 0.0, 0.0
        sim, sup, cfg = self.sim, self.sup, self.cfg
        t = sim.time
        if t >= self.timeout_s - 1e-9:
            return self._finish(t, self.status, self.reason)
        pose = sim.pose
        sup.set_odom(t, pose, sim.velocity)
        sup.set_scan(t, scan_to_points(self.ranges, cfg.angle_min, cfg.increment,
                                       cfg.range_min, cfg.range_max, pose))
        cmd = sup.step(t)
        if sup.moving is not None and len(sup.moving):
            self.v_errors.append(velocity_errors(sup.moving.rows, sim.world.moving))
            self.tracks.append((round(t, 2), sup.moving.rows.copy()))
        self.observe('command', t, {'cmd': cmd, 'status': cmd.status, 'reason': sup.reason})
        if not self.events or self.events[-1][1:] != (cmd.status, sup.reason):
            self.events.append((round(t, 2), cmd.status, sup.reason))
        if cmd.status in ('reached', 'failed'):
            return self._finish(t, cmd.status, cmd.reason)
        self.nav.on_status(t, sup.status_dict())
        n_plans = len(self.plans)
        _deliver(sup, t, self.nav.step(t), self.plans)
        for plan in self.plans[n_plans:]:
            self.observe('plan', t, {'plan': plan})
        self.nav.tick(t)
        return cmd.v, cmd.w

    def _finish(self, t: float, status: str, reason: str) -> tuple[float, float]:
        self.active = False
        self.status, self.reason = status, reason
        self.end_time, self.end_steps = t, self.sim.steps
        return 0.0, 0.0

    def wants_record(self) -> bool:
        """Whether the coming sub-step belongs to this robot's track: while navigating, and
        while braking after a failure or a timeout."""
        return self.active or (self.status != 'reached'
                               and np.abs(self.sim.velocity).max() > 1e-9)

    def after_step(self, record: bool) -> None:
        """After a physics sub-step: record it (when ``record``), sense while navigating."""
        if record:
            self.rec.record()
            self.end_time, self.end_steps = self.sim.time, self.sim.steps
        if self.active:
            self.sense()
        elif record:
            self.observe('state', self.sim.time, {'sim': self.sim, 'ranges': None})

    def brake_steps(self) -> int:
        """Sub-steps enough to brake from full speed to a standstill."""
        r = self.robot
        return math.ceil(max(r.v_max / r.acc_v_max, r.w_max / r.acc_w_max) / self.h) + 2

    def result(self, seed: int, wall_time: float, loop_time: float) -> NavResult:
        """The run's ``NavResult`` (contacts and clearance up to the end of the whole run)."""
        sim, rec, plans = self.sim, self.rec, self.plans
        track, vels, mtrack = rec.track[:rec.n], rec.vels[:rec.n], rec.moving[:rec.n]
        m = track_metrics(track, vels, self.h)
        first_path = plans[0].path
        return NavResult(
            reached=self.status == 'reached', status=self.status, reason=self.reason,
            collisions=sim.collisions, travel_time_s=self.end_time, length_m=m['length_m'],
            turning_angle_deg=m['turning_angle_deg'], rotation_deg=m['rotation_deg'],
            mean_abs_w=m['mean_abs_w'], rms_angular_acc=m['rms_angular_acc'],
            min_clearance_m=float(sim.min_clearance), plan_time_s=self.plan_time,
            planned_length_m=path_length(first_path),
            planned_turning_angle_deg=turning_angle_deg(first_path),
            replans=len(plans) - 1, steps=self.end_steps, wall_time_s=wall_time,
            real_time_factor=sim.time / loop_time if loop_time > 0.0 else math.inf,
            start=tuple(float(v) for v in self.start), goal=tuple(float(v) for v in self.goal),
            planner=self.pcfg.algorithm if self.global_path is None else 'given',
            theta=float(self.dwa_cfg.theta), seed=int(seed), track=track, velocities=vels,
            plans=tuple(p.path for p in plans), key_points=tuple(p.key_points for p in plans),
            obstacles=sim.world.describe(), moving_track=mtrack,
            recoveries=self.sup.recoveries, events=tuple(self.events),
            track_velocity_errors=(tuple(np.concatenate(self.v_errors).tolist())
                                   if self.v_errors else ()),
            tracks=tuple(self.tracks))


def drive(agents: list[RobotRun], step) -> float:
    """Run ``agents`` (planned: ``plan_first`` done) to the end in one shared simulation;
    ``step(commands, h)`` advances the physics of all robots by ``h`` [s] with commands
    (N, 2). Every control period each agent commands, then ``n_sub`` sub-steps run, each
    followed by every agent's ``after_step``; once no agent navigates, the ones that failed
    brake to a standstill (recorded). Returns the wall time [s] of the loop."""
    n_sub, h = agents[0].n_sub, agents[0].h
    loop0 = time.perf_counter()
    for a in agents:
        a.sense()
    while True:
        cmds = [a.command() for a in agents]
        if not any(a.active for a in agents):
            break
        for _ in range(n_sub):
            record = [a.wants_record() for a in agents]
            step(cmds, h)
            for a, r in zip(agents, record):
                a.after_step(r)
    stop = [(0.0, 0.0)] * len(agents)
    for _ in range(max(a.brake_steps() for a in agents)):
        record = [a.wants_record() for a in agents]
        if not any(record):
            break
        step(stop, h)
        for a, r in zip(agents, record):
            a.after_step(r)
    return time.perf_counter() - loop0


def run_navigation(grid: GridMap, start_pose, goal_xy, planner: str = 'adaptive',
                   preset='xq5', theta: float | None = None, obstacles=0, moving=0,
                   seed: int = 0, timeout_s: float | None = None,
                   world_grid: GridMap | None = None,
                   replan: bool = True, controller_cfg: ControllerConfig | None = None,
                   lidar_cfg: LidarConfig | None = None, obstacle_size: float | None = None,
                   moving_speed: float = 0.3, moving_radius: float = 0.3,
                   passage_margin: float = 0.15, global_path=None, goal_yaw: float | None = None,
                   plan_kwargs: dict | None = None, scenario: ScenarioSpec | None = None,
                   navigator_cfg: NavigatorConfig | None = None,
                   layer_cfg: ObstacleLayerConfig | None = None,
                   supervisor_cfg: SupervisorConfig | None = None,
                   scan_rate: float = 10.0,
                   tracker_cfg: TrackerConfig | None = None, observer=None) -> NavResult:
    """Navigate from ``start_pose`` (x, y, yaw) to ``goal_xy`` in the simulator.

    The global navigator plans on ``grid`` (the map the robot knows) and the local supervisor
    drives the fusion controller, exactly as the ROS nodes do. preset: 'paper', 'xq5', a
    preset YAML path, a RobotConfig (default DWAConfig) or a (RobotConfig, DWAConfig) pair;
    ``theta`` overrides the trajcost weight. planner 'adaptive' follows the post-processed
    path (Douglas-Peucker key points + B-spline), 'astar' (the traditional baseline) its raw
    grid path; ``plan_kwargs`` override other ``PlannerConfig`` fields. obstacles / moving:
    counts or explicit specs for the scenario builder, random boxes leaving start and goal
    connected for a disc of robot radius + ``passage_margin`` (``scenario`` gives the whole
    spec instead); ``world_grid`` the true static map if it differs from ``grid``. ``global_path``:
    follow this (M, 2) polyline first (key points = its vertices) instead of planning.
    ``replan=False`` gives up at the first failure (no recovery). The lidar scans at
    ``scan_rate`` [Hz] (the obstacle layer's rate) and the supervisor runs every control period
    (the preset's dt); ``tracker_cfg`` sets the supervisor's moving-obstacle tracker
    (``enabled=False``: the DWA sees every point as a still wall). Stops at reached / failed or
    after ``timeout_s`` simulated seconds (default 3 x planned length / v_max + 30 s), then
    brakes to a standstill (those steps are in the track and the travel time). Raises
    PlanningError if the first plan fails and ScenarioError (a ConfigError) if the scenario
    cannot be built. ``observer(kind, t, data)``,
    if given, sees the run as it happens (e.g. to record it): 'start' (sim, grid, goal,
    goal_yaw, lidar config) once, 'plan' (plan) for every plan, 'state' (sim, ranges: None
    while braking) after every physics step and 'command' (cmd, status, reason) every
    control period.
    """
    wall0 = time.perf_counter()
    robot, dwa_cfg = _resolve_preset(preset, theta)
    start = _check_pose('start_pose', start_pose)
    goal = _check_goal('goal_xy', goal_xy)
    _check_run_args(timeout_s, scan_rate)
    pcfg = _planner_config(planner, plan_kwargs)
    sup_cfg = _supervisor_config(supervisor_cfg, replan)
    truth = world_grid if world_grid is not None else grid
    spec = scenario if scenario is not None else ScenarioSpec(
        obstacles=obstacles, moving=moving, obstacle_size=obstacle_size,
        moving_radius=moving_radius, moving_speed=moving_speed, passage_margin=passage_margin)
    world = build_world(truth, start[:2], goal, spec, seed, robot.radius).world
    cfg = lidar_cfg if lidar_cfg is not None else LidarConfig()
    sim = Simulator(world, robot, cfg, seed=seed, initial_pose=start)
    agent = RobotRun(sim, grid, robot, dwa_cfg, pcfg, sup_cfg, cfg, start, goal,
                     goal_yaw=goal_yaw, global_path=global_path, timeout_s=timeout_s,
                     scan_rate=scan_rate, controller_cfg=controller_cfg,
                     navigator_cfg=navigator_cfg, layer_cfg=layer_cfg,
                     tracker_cfg=tracker_cfg, observer=observer)
    warm_up()                      # the one-off numba cache load is not planning time
    agent.plan_first()

    def step(cmds, h):
        sim.step(cmds[0][0], cmds[0][1], h)
    loop_time = drive([agent], step)
    return agent.result(seed, time.perf_counter() - wall0, loop_time)
