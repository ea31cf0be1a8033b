"""The local half of the navigator: the fusion controller with plan activation, staleness,
progress monitoring and the recovery ladder.

``LocalSupervisor`` takes plans from the global navigator (``on_plan``), odometry and scans
with their stamps, and once per control period ``step(t)`` returns a command and a status.
Failures (the controller's progress checker, or the track: circling or no progress across
replans) climb the recovery ladder of ``SupervisorConfig.recoveries`` in order: ask the global
side to clear the sensed layer around the robot and replan, ask for a replan, back up, rotate
in place toward the path, wait; after the last one the goal is given up with the reason.
Getting ``reset_distance`` closer to the goal than ever before the last failure starts the
ladder over; ``max_recoveries`` per goal bounds the whole. Every method takes the caller's
time [s]; the ROS node ``local_planner`` and the ROS-free ``run_navigation`` drive the same
object.

The supervisor owns the moving-obstacle tracker (``tracker.ObstacleTracker``): once per
control step it feeds it the newest scan (with the static map of ``set_map``), and hands the
controller the scan points without those of moving tracks plus the tracks' predicted discs,
so that the DWA checks them at their future positions.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math

import numpy as np
from scipy.spatial import cKDTree

from ..control.controller import ControllerConfig, FusionController, NavStatus, segment_clear
from ..control.dwa import DWAConfig, DWAResult
from ..control.escape import guard_span
from ..control.predictive import MovingObstacles, predict_paths
from ..control.robot import RobotConfig, wrap_angle
from ..maps.grid import GridMap
from .config import SupervisorConfig, TrackerConfig
from .global_navigator import Plan
from .tracker import ObstacleTracker

OWN_SURFACE = 0.1     # [m] scan points this close to a track's disc are its own surface


Distance = Callable[[np.ndarray], np.ndarray]


def bounce_distance(map_distance: Distance, static: np.ndarray, rows: np.ndarray,
                    horizon: float) -> Distance:
    """Distance function [m] to what the moving discs ``rows`` (K, >= 5: x, y, vx, vy,
    radius) bounce off in their predictions (``predict_paths``): ``map_distance`` (points
    (N, 2) -> (N,) [m], the static map) and the static scan points (M, 2) within their reach
    in ``horizon`` [s], less those within ``OWN_SURFACE`` of a disc. Those are the disc's own
    surface (a disc beside a wall has some of its returns taken for the wall's), and a
    prediction that bounced off them would turn the disc round where it goes on."""
    static = np.asarray(static, float).reshape(-1, 2)
    reach = np.hypot(rows[:, 2], rows[:, 3]) * horizon + rows[:, 4] + 0.5
    if static.shape[0]:
        d2 = ((static[:, None, :] - rows[None, :, :2]) ** 2).sum(-1)
        own = (d2 <= (rows[None, :, 4] + OWN_SURFACE) ** 2).any(axis=1)
        static = static[(d2 <= reach[None] ** 2).any(axis=1) & ~own]
    tree = cKDTree(static) if static.shape[0] else None

    def distance(points: np.ndarray) -> np.ndarray:
        d = map_distance(points)
        if tree is not None:
            d = np.minimum(d, tree.query(points, k=1)[0])
        return d
    return distance


@dataclass
class Command:
    """One control period's decision: (v [m/s], w [rad/s]) and the status to publish."""

    v: float
    w: float
    status: str                 # idle | following | recovering | blocked | reached | failed
    reason: str
    dwa: DWAResult | None = None


class TrackMonitor:
    """Progress judged from the driven track, across replans: the best distance to the goal so
    far and the progress along the current plan. Circling (``circling_angle`` of turning
    without ``progress_step`` of progress) and no progress for ``progress_window`` are
    failures; the controller's own checker cannot see them when replans keep resetting it."""

    def __init__(self, cfg: SupervisorConfig) -> None:
        self.cfg = cfg
        self.restart(0.0)

    def restart(self, t: float) -> None:
        self.t_progress = t
        self.turned = 0.0
        self.best_goal = math.inf
        self.plan_mark = 0.0
        self.yaw: float | None = None

    def new_plan(self) -> None:
        self.plan_mark = 0.0

    def update(self, t: float, pose: np.ndarray, goal_dist: float, plan_progress: float) -> str:
        """Record one step; '' while fine, else the failure reason."""
        if self.yaw is not None:
            self.turned += abs(float(wrap_angle(pose[2] - self.yaw)))
        self.yaw = float(pose[2])
        d = self.cfg.progress_step
        progressed = False
        if not math.isfinite(self.best_goal):          # the first step after a restart
            self.best_goal = goal_dist
        elif goal_dist <= self.best_goal - d:
            self.best_goal, progressed = goal_dist, True
        if plan_progress >= self.plan_mark + d:
            self.plan_mark, progressed = plan_progress, True
        if progressed:
            self.t_progress, self.turned = t, 0.0
            return ''
        if self.turned >= self.cfg.circling_angle \
                and t - self.t_progress <= self.cfg.circling_window:
            return (f'circling: turned {math.degrees(self.turned):.0f} deg without '
                    f'{d:g} m of progress')
        if t - self.t_progress >= self.cfg.progress_window:
            return f'no progress of {d:g} m toward the goal in {self.cfg.progress_window:g} s'
        if self.turned >= self.cfg.circling_angle:
            return (f'circling: turned {math.degrees(self.turned):.0f} deg in '
                    f'{t - self.t_progress:.0f} s without {d:g} m of progress')
        return ''


class LocalSupervisor:
    """See the module docstring."""

    def __init__(self, robot: RobotConfig, dwa_cfg: DWAConfig | None = None,
                 ctrl_cfg: ControllerConfig | None = None,
                 cfg: SupervisorConfig | None = None,
                 tracker_cfg: TrackerConfig | None = None) -> None:
        self.robot = robot
        self.cfg = cfg if cfg is not None else SupervisorConfig()
        self.ctrl = FusionController(robot, dwa_cfg, ctrl_cfg)
        self.tracker = ObstacleTracker(tracker_cfg)
        self.moving: MovingObstacles | None = None
        self._tracked_stamp: float | None = None
        self.monitor = TrackMonitor(self.cfg)
        self.odom: tuple[float, np.ndarray, np.ndarray] | None = None
        self.scan: tuple[float, np.ndarray] | None = None
        self.plan: Plan | None = None
        # idle | follow | wait_plan | backup | rotate | wait | done
        self.phase = 'idle'
        self.status = 'idle'
        self.reason = 'no plan yet'
        self.goal: tuple[float, float] | None = None
        self.goal_id = 0
        self.request: str | None = None
        self.request_id = 0
        self.recovery: str | None = None
        self.recoveries = 0              # recovery actions taken for this goal
        self._rung = 0
        self._phase_t = 0.0
        self._phase_xy = np.zeros(2)
        self._best_goal = self._best_at_failure = math.inf
        self._done_goal = 0

    def configure(self, ctrl_cfg: ControllerConfig, cfg: SupervisorConfig,
                  tracker_cfg: TrackerConfig | None = None) -> None:
        """New controller, supervisor (and tracker) settings, taken from the next step on."""
        self.ctrl.cfg = ctrl_cfg
        self.cfg = self.monitor.cfg = cfg
        if tracker_cfg is not None:
            self.tracker.configure(tracker_cfg)

    def set_map(self, grid: GridMap | None) -> None:
        """The static map: the tracker ignores the scan points it explains."""
        self.tracker.set_map(grid)

    # ------------------------------------------------------------------ inputs
    def set_odom(self, stamp: float, pose, velocity) -> None:
        p = np.asarray(pose, float).reshape(-1)
        v = np.asarray(velocity, float).reshape(-1)
        if p.shape == (3,) and v.shape == (2,) and np.isfinite(np.r_[p, v]).all():
            self.odom = (float(stamp), p, v)

    def set_scan(self, stamp: float, points) -> None:
        pts = np.asarray(points, float).reshape(-1, 2)
        self.scan = (float(stamp), pts[np.isfinite(pts).all(axis=1)])

    def on_plan(self, t: float, plan: Plan) -> bool:
        """Follow ``plan`` (a new goal's first plan, or a replan); False when it belongs to a
        goal that has already ended."""
        if plan.goal_id <= self._done_goal or plan.goal_id < self.goal_id:
            return False
        new_goal = plan.goal_id != self.goal_id
        self.plan = plan
        self.goal, self.goal_id = tuple(plan.goal), plan.goal_id
        self.ctrl.set_path(plan.key_points, plan.path, plan.goal_yaw)
        if new_goal:
            self._rung, self.recoveries = 0, 0
            self._best_goal = self._best_at_failure = math.inf
            self.monitor.restart(t)
        self.monitor.new_plan()
        self.request, self.recovery = None, None
        self.phase = 'follow'
        self._set('following', f'plan {plan.plan_id} ({plan.trigger})')
        return True

    def on_goal_failed(self, t: float, reason: str, goal=None) -> None:  # noqa: ARG002
        """The global side gave the goal up (no path, no map...): stop with its reason."""
        if goal is not None:
            self.goal = tuple(goal)
        self._end('failed', reason)

    def on_replan_failed(self, t: float, reason: str) -> None:
        """A requested replan found nothing (the old plan is kept): the next recovery."""
        if self.phase == 'wait_plan':
            self.ctrl.resume()
            self._fail(t, f'replan failed: {reason}')

    def cancel(self, reason: str = 'cancelled') -> None:
        self.ctrl.cancel()
        self.plan = None
        self.phase = 'idle'
        self.request, self.recovery = None, None
        self._set('idle', reason)

    # ------------------------------------------------------------------ the control step
    def step(self, t: float) -> Command:
        """One control period at time ``t`` [s]."""
        if self.phase in ('idle', 'done'):
            return self._stop(self.status, self.reason)
        stale = []
        if self.odom is None or t - self.odom[0] > self.cfg.odom_timeout:
            stale.append('pose')
        if self.scan is None or t - self.scan[0] > self.cfg.scan_timeout:
            stale.append('scan')
        if stale:
            return self._stop(self.status, f"{' and '.join(stale)} stale: stopped", zero=True)
        _, pose, vel = self.odom
        pts = self.scan[1]
        static = self._track(t, pose, pts)
        if self.phase == 'wait_plan':
            if t - self._phase_t > self.cfg.plan_wait:
                self.ctrl.resume()
                self._fail(t, f'no plan within {self.cfg.plan_wait:g} s')
            return self._guarded(self._brake(vel), pose, vel, static)
        if self.phase in ('backup', 'rotate', 'wait'):
            return self._guarded(self._recover(t, pose, vel, pts), pose, vel, static)
        out = self.ctrl.update(t, pose, vel, static, self.moving)
        if out.status is NavStatus.REACHED:
            self._end('reached', out.reason)
            return Command(0.0, 0.0, 'reached', out.reason)
        if out.status is NavStatus.FAILED:            # unusable input this step: stop, go on
            return Command(0.0, 0.0, self.status, out.reason)
        goal_dist = float(np.hypot(*(np.asarray(self.goal) - pose[:2])))
        why = ''
        if out.status is NavStatus.BLOCKED:
            why = out.reason
        elif not self.ctrl.at_goal:
            why = self.monitor.update(t, pose, goal_dist, self.ctrl.progress_m)
            self._best_goal = min(self._best_goal, goal_dist)
            if self._rung and goal_dist <= self._best_at_failure - self.cfg.reset_distance:
                self._rung = 0
        if why:
            self._fail(t, why)
            return self._guarded(self._brake(vel), pose, vel, static)
        self._set('following', out.reason)
        return Command(out.v, out.w, 'following', out.reason, out.dwa)

    def _guarded(self, cmd: Command, pose: np.ndarray, vel: np.ndarray,
                 static: np.ndarray) -> Command:
        """A recovery's or a stop's command through the controller's escape guard: out of
        the way of the moving obstacles first."""
        if self.moving is None or not len(self.moving):
            return cmd
        dec = self.ctrl.guard(pose, vel, (cmd.v, cmd.w), static, self.moving)
        return Command(dec.v, dec.w, cmd.status, dec.reason, cmd.dwa) if dec.replaced else cmd

    def _track(self, t: float, pose: np.ndarray, pts: np.ndarray) -> np.ndarray:
        """Feed the tracker the newest scan (once per scan) and set ``moving``; returns the
        scan points that are not on a moving track."""
        tcfg = self.tracker.cfg
        if not tcfg.enabled:
            self.moving = None
            return pts
        stamp = self.scan[0]
        if stamp != self._tracked_stamp:
            self.tracker.update(stamp, pose, pts)
            self._tracked_stamp = stamp
        mask = self.tracker.moving_mask()
        if len(mask) != len(pts):
            mask = np.zeros(len(pts), bool)
        ids = tuple(tr.id for tr in self.tracker.moving())
        rows = self.tracker.predicted(t)
        static = pts[~mask]
        paths = spread = None
        dt = self.ctrl.dwa.dt
        if tcfg.bounces and len(rows):
            # as far as the DWA, the guard and (when it may plan this step) the timed way read
            span = max(tcfg.horizon, guard_span(tcfg.guard_horizon, tcfg.guard_hold,
                                                self.ctrl.robot.dt))
            if self.ctrl.may_time_passage(t):
                span = max(span, tcfg.passage_horizon)
            steps = int(math.ceil(span / dt)) + 4
            bounce = bounce_distance(self.tracker.map_distance, static, rows, steps * dt)
            paths, spread = predict_paths(rows, bounce, dt, steps, tcfg.bounce_margin,
                                          each_other=tcfg.bounce_each_other)
        self.moving = MovingObstacles(rows, pts[mask], ids,
                                      horizon=tcfg.horizon, margin_sigmas=tcfg.margin_sigmas,
                                      max_margin=tcfg.max_margin,
                                      slow_distance=tcfg.slow_distance,
                                      slow_speed=tcfg.slow_speed, paths=paths, spread=spread,
                                      path_dt=dt, guard_horizon=tcfg.guard_horizon,
                                      guard_margin=tcfg.guard_margin,
                                      guard_sigmas=tcfg.guard_sigmas,
                                      guard_measured=tcfg.guard_measured,
                                      guard_hold=tcfg.guard_hold,
                                      passage_horizon=tcfg.passage_horizon,
                                      passage_ahead=tcfg.passage_ahead,
                                      passage_lead=tcfg.passage_lead,
                                      passage_delay=tcfg.passage_delay,
                                      plan_sigma_vel=self.tracker.measured_sigma_vel(rows))
        return static

    # ------------------------------------------------------------------ recovery
    def _fail(self, t: float, why: str) -> None:
        """One failure: the next rung of the ladder, or give up."""
        self._best_at_failure = self._best_goal
        self.monitor.restart(t)
        rec = self.cfg.recoveries
        if self._rung >= len(rec) or self.recoveries >= self.cfg.max_recoveries:
            self._end('failed', f'gave up after {self.recoveries} recoveries: {why}')
            return
        action = rec[self._rung]
        self._rung += 1
        self.recoveries += 1
        self.recovery = action
        self._phase_t = t
        if self.odom is not None:
            self._phase_xy = self.odom[1][:2].copy()
        if action in ('clear_layer', 'replan'):
            self.phase = 'wait_plan'
            self.request = action
            self.request_id += 1
            self._set('blocked', f'{why}; recovery {self.recoveries}: {action}')
        else:
            self.phase = action
            self._set('recovering', f'{why}; recovery {self.recoveries}: {action}')

    def _recover(self, t: float, pose: np.ndarray, vel: np.ndarray, pts: np.ndarray) -> Command:
        cfg, r = self.cfg, self.robot
        elapsed = t - self._phase_t
        reason = self.reason
        if self._rolling(vel) and self.phase != 'backup':
            return self._brake(vel, status='recovering')
        if self.phase == 'backup':
            moved = float(np.hypot(*(pose[:2] - self._phase_xy)))
            behind = pose[:2] - cfg.backup_distance * np.array([math.cos(pose[2]),
                                                                math.sin(pose[2])])
            free = self._backup_free(pose[:2], behind, pts, r.radius + 0.05)
            if moved < cfg.backup_distance and elapsed < cfg.recovery_timeout and free:
                dv = r.acc_v_max * r.dt
                v = float(np.clip(-cfg.backup_speed, vel[0] - dv, vel[0] + dv))
                return Command(v, self._window_w(vel, 0.0), 'recovering', reason)
        elif self.phase == 'rotate':
            err = float(wrap_angle(self._path_heading(pose) - pose[2]))
            if abs(err) > cfg.rotate_tolerance and elapsed < cfg.recovery_timeout:
                w = math.copysign(max(min(abs(1.5 * err), r.w_max), 0.1), err)
                return Command(0.0, self._window_w(vel, w), 'recovering', reason)
        elif self.phase == 'wait':
            if elapsed < cfg.wait_time:
                return Command(0.0, 0.0, 'recovering', reason)
        # the recovery is over: follow the current plan again with a fresh progress window
        self.ctrl.resume()
        self.monitor.restart(t)
        self.phase, self.recovery = 'follow', None
        self._set('following', f'recovery {self.recoveries} ({self._rung_name()}) done')
        return self._brake(vel, status='following')

    @staticmethod
    def _backup_free(xy: np.ndarray, behind: np.ndarray, pts: np.ndarray, radius: float) -> bool:
        """True when backing from ``xy`` to ``behind`` comes no nearer to any sensed point
        than ``radius`` [m] - or than the robot is now, when it is already nearer (a robot
        whose disc touches an obstacle in front may still back away from it)."""
        if pts.shape[0] == 0:
            return True
        now = float(np.sqrt(((pts - xy) ** 2).sum(axis=1).min()))
        return segment_clear(xy, behind, pts, min(radius, now - 1e-6))

    def _rung_name(self) -> str:
        rec = self.cfg.recoveries
        return rec[self._rung - 1] if 0 < self._rung <= len(rec) else ''

    def _path_heading(self, pose: np.ndarray) -> float:
        """Bearing [rad] from the robot to the path 1 m ahead of its progress point."""
        path = self.ctrl.path
        if len(path) == 0:
            return float(pose[2])
        seg = np.hypot(*np.diff(path, axis=0).T) if len(path) > 1 else np.zeros(0)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        k = min(int(np.searchsorted(s, self.ctrl.progress_m + 1.0)), len(path) - 1)
        d = path[k] - pose[:2]
        return math.atan2(d[1], d[0]) if np.hypot(*d) > 1e-6 else float(pose[2])

    # ------------------------------------------------------------------ helpers
    def _rolling(self, vel: np.ndarray) -> bool:
        return abs(float(vel[0])) > self.robot.acc_v_max * self.robot.dt

    def _window_w(self, vel: np.ndarray, w: float) -> float:
        dw = self.robot.acc_w_max * self.robot.dt
        return float(np.clip(w, max(-self.robot.w_max, vel[1] - dw),
                             min(self.robot.w_max, vel[1] + dw)))

    def _brake(self, vel: np.ndarray, status: str | None = None) -> Command:
        """Stop on the current arc (the base cannot stop at once)."""
        v0, dv = abs(float(vel[0])), self.robot.acc_v_max * self.robot.dt
        w = float(vel[1]) * (v0 - dv) / v0 if v0 > dv else 0.0
        return Command(0.0, w, status or self.status, self.reason)

    def _stop(self, status: str, reason: str, zero: bool = False) -> Command:
        if zero or self.odom is None:
            return Command(0.0, 0.0, status, reason)
        return self._brake(self.odom[2], status)

    def _end(self, status: str, reason: str) -> None:
        self.ctrl.cancel()
        self.phase = 'done'
        self._done_goal = max(self._done_goal, self.goal_id)
        self.request, self.recovery = None, None
        self._set(status, reason)

    def _set(self, status: str, reason: str) -> None:
        self.status, self.reason = status, reason

    def status_dict(self) -> dict:
        """The status as the ROS node publishes it (JSON on ``navigation_status``)."""
        return {'status': self.status, 'reason': self.reason,
                'goal': None if self.goal is None else [float(v) for v in self.goal],
                'goal_id': self.goal_id, 'request': self.request,
                'request_id': self.request_id, 'recovery': self.recovery,
                'recoveries': self.recoveries,
                'plan_id': None if self.plan is None else self.plan.plan_id,
                'pose': self.odom is not None}

