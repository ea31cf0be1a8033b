"""The global half of the navigator: goal, map, pose and scans in; plans out.

``GlobalNavigator`` owns the obstacle layer and decides when to plan: on a new goal, when a
sensed obstacle covers the plan ahead, on a request of the local supervisor (its recovery
ladder: ``clear_layer``, ``replan``), and every ``replan_period`` while the plan was made
around sensed marks; such a periodic plan is followed only if it is ``shortcut_gain`` shorter
(``route_cost``, turning counted), so a detour around an obstacle that has gone since (a
moving one sensed before it was tracked) is left once the way is clear. Planning runs on a
snapshot (``take_job`` under the lock, ``search`` outside it, ``finish`` under it again), so a
thread can search while callbacks go on feeding scans and poses. Every method takes the
caller's time ``t`` [s] (simulated time under ``use_sim_time``); nothing here reads a clock
except ``plan``'s wall-time figures. The ROS node ``global_planner`` and the ROS-free
``run_navigation`` drive the same object.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import threading

import numpy as np

from ..control.robot import RobotConfig
from ..errors import ConfigError, FusionNavError
from ..maps.grid import GridMap
from ..planning.planner import PlanResult, cached_landmarks, plan_path
from .config import NavigatorConfig, ObstacleLayerConfig, PlannerConfig, TrackerConfig
from .obstacle_layer import ObstacleLayer


@dataclass(frozen=True, eq=False)
class Plan:
    """A plan the local supervisor follows: ``path`` (M, 2) and ``key_points`` (K, 2) [m]
    ending at the requested goal, ``raw_path`` the grid search's cells."""

    plan_id: int
    goal_id: int
    stamp: float
    goal: tuple[float, float]
    goal_yaw: float | None
    path: np.ndarray
    key_points: np.ndarray
    raw_path: np.ndarray
    trigger: str
    start: tuple[float, float, float]
    result: PlanResult | None = None
    info: dict = field(default_factory=dict)


@dataclass(frozen=True)
class PlanJob:
    """A planning request frozen with its inputs (a snapshot: the layer may change meanwhile)."""

    goal_id: int
    goal: tuple[float, float]
    goal_yaw: float | None
    trigger: str
    grid: GridMap
    blocked: np.ndarray
    pose: np.ndarray
    marked: bool = False        # sensed marks were in the blocked mask


@dataclass(frozen=True)
class NavEvent:
    """What ``finish`` or ``take_job`` decided: 'planned' (with ``plan``), 'failed' (the goal is
    given up: ``reason``) or 'replan_failed' (the current plan is kept: ``reason``)."""

    kind: str
    reason: str = ''
    plan: Plan | None = None
    goal: tuple[float, float] | None = None
    trigger: str = ''
    error: Exception | None = None


def thin_path(path: np.ndarray, spacing: float) -> np.ndarray:
    """``path`` (M, 2) with one point per ``spacing`` [m] of arc length (the first sample of
    each stretch), always with the first and the last point."""
    if spacing <= 0.0 or len(path) < 3:
        return path
    seg = np.hypot(*np.diff(path, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    bucket = np.floor(s / spacing + 1e-9)
    keep = np.flatnonzero(np.diff(bucket, prepend=-1.0) > 0)
    if keep[-1] != len(path) - 1:
        keep = np.append(keep, len(path) - 1)
    return path[keep]


def route_cost(path: np.ndarray, pose, turn_radius: float) -> float:
    """What is left to drive along ``path`` (M, 2) from ``pose`` (x, y, yaw), in metres: the
    distance to the path's nearest vertex, the arc length from there to the end, and
    ``turn_radius`` [m] per radian the robot must turn to face the path (its point 0.5 m or
    more away, past that vertex): a route behind the robot costs the time of turning round.
    """
    pts = np.asarray(path, float)
    if not len(pts):
        return math.inf
    x, y, yaw = (float(v) for v in pose[:3])
    d = np.hypot(pts[:, 0] - x, pts[:, 1] - y)
    k = int(np.argmin(d))
    rest = float(np.hypot(*np.diff(pts[k:], axis=0).T).sum()) if k < len(pts) - 1 else 0.0
    far = np.flatnonzero(d[k:] >= 0.5)
    aim = pts[k + int(far[0])] if len(far) else pts[-1]
    turn = abs(math.remainder(math.atan2(aim[1] - y, aim[0] - x) - yaw, math.tau))
    return float(d[k]) + rest + turn_radius * turn


def exact_goal_end(points: np.ndarray, goal: np.ndarray, resolution: float) -> np.ndarray:
    """The planner ends paths at the goal cell's centre: end them at the requested goal when
    that lies in the same cell (a goal moved off an obstacle keeps the free end)."""
    out = np.array(points, float)
    if len(out) and np.hypot(*(out[-1] - goal)) <= 0.71 * resolution:
        out[-1] = goal
    return out


class GlobalNavigator:
    """See the module docstring. ``robot`` gives the radius (planning radius = robot radius +
    ``planner.inflation``); ``tracker`` sets the obstacle layer's moving-obstacle tracker
    (``ObstacleLayerConfig.skip_moving``)."""

    def __init__(self, robot: RobotConfig, planner: PlannerConfig | None = None,
                 nav: NavigatorConfig | None = None,
                 layer: ObstacleLayerConfig | None = None,
                 tracker: TrackerConfig | None = None) -> None:
        if not isinstance(robot, RobotConfig):
            raise ConfigError(f'robot must be a RobotConfig, got {type(robot).__name__}')
        self.robot = robot
        self.tracker_cfg = tracker
        self._lock = threading.RLock()
        self.layer: ObstacleLayer | None = None
        self.configure(planner if planner is not None else PlannerConfig(),
                       nav if nav is not None else NavigatorConfig(),
                       layer if layer is not None else ObstacleLayerConfig())
        self.pose: np.ndarray | None = None
        self.goal: dict | None = None        # {'id', 'xy', 'yaw', 't'}
        self.plan: Plan | None = None
        self._request: dict | None = None    # latest wins
        self._goal_id = 0
        self._plan_id = 0
        self._failures = 0
        self._last_plan_t = -math.inf
        self._last_period_t = -math.inf
        self._handled_request = 0
        self._deferred: str | None = None
        self.replans = 0

    def configure(self, planner: PlannerConfig, nav: NavigatorConfig,
                  layer: ObstacleLayerConfig, tracker: TrackerConfig | None = None) -> None:
        """New settings (a running layer takes the new layer and tracker settings at its next
        scan)."""
        with self._lock:
            self.planner, self.cfg, self.layer_cfg = planner, nav, layer
            self.radius = self.robot.radius + planner.inflation
            if tracker is not None:
                self.tracker_cfg = tracker
            if self.layer is not None:
                self.layer.cfg = layer
                if tracker is not None:
                    self.layer.tracker.configure(tracker)

    # ------------------------------------------------------------------ inputs
    def set_map(self, grid: GridMap) -> None:
        """A new static map: a fresh layer (inflation of the static part computed here, once,
        and for the 'alt' search the landmark tables)."""
        layer = ObstacleLayer(grid, self.layer_cfg, self.tracker_cfg)
        layer.blocked(self.radius, self.planner.allow_unknown)
        if self.planner.algorithm == 'alt':
            cached_landmarks(grid, self.radius, self.planner.allow_unknown,
                             self.planner.corner_cutting)
        with self._lock:
            self.layer = layer
            if self.goal is not None and self.plan is not None:
                # the plan was made on the old map: replan now, not rate-limited (a deferred
                # replan waits for sensed obstacles on the path, which a map change is not)
                self._request = {'trigger': 'map', 't': self.goal['t'],
                                 'goal_id': self.goal['id']}

    def set_pose(self, t: float, pose) -> None:  # noqa: ARG002 - t kept for symmetry
        p = np.asarray(pose, float).reshape(-1)
        if p.shape != (3,) or not np.isfinite(p).all():
            raise ConfigError(f'pose must be three finite numbers, got {pose!r}')
        with self._lock:
            self.pose = p

    def set_goal(self, t: float, xy, yaw: float | None = None) -> int:
        """A new goal replaces the old one: the layer is reset and a plan requested. Returns the
        goal id. Raises ConfigError for a non-finite goal."""
        g = np.asarray(xy, float).reshape(-1)
        if g.shape != (2,) or not np.isfinite(g).all():
            raise ConfigError(f'goal must be two finite numbers (x, y), got {xy!r}')
        if yaw is not None and not math.isfinite(float(yaw)):
            raise ConfigError(f'goal yaw must be finite, got {yaw!r}')
        with self._lock:
            self._goal_id += 1
            self.goal = {'id': self._goal_id, 'xy': (float(g[0]), float(g[1])),
                         'yaw': None if yaw is None else float(yaw), 't': t}
            self.plan = None
            self._failures = 0
            self._deferred = None
            self._last_period_t = t
            self.replans = 0
            if self.layer is not None:
                self.layer.reset()
            self._request = {'trigger': 'goal', 't': t, 'goal_id': self._goal_id}
            return self._goal_id

    def cancel(self) -> None:
        with self._lock:
            self.goal, self.plan, self._request = None, None, None

    def update_scan(self, t: float, pose, ranges, angles, range_min: float,
                    range_max: float) -> bool:
        """Apply a scan taken at ``pose``; True when it asked for a replan (a sensed obstacle
        covers the plan ahead)."""
        with self._lock:
            if self.layer is None:
                return False
            new = self.layer.update(t, pose, ranges, angles, range_min, range_max)
            if len(new) and self.plan is not None and self._plan_blocked(np.asarray(pose, float)):
                return self._ask('blocked_path', self.cfg.replan_min_interval, t)
            return False

    def on_status(self, t: float, status: dict) -> bool:
        """The local supervisor's status: its requests (``clear_layer``, ``replan``) and the
        goal's end (reached / failed). True when a plan was requested."""
        kind, request = status.get('status'), status.get('request')
        with self._lock:
            if self.goal is None or status.get('goal_id', self.goal['id']) != self.goal['id']:
                return False                  # about a goal that is no longer active
            rid = status.get('request_id', 0)
            if request is not None and rid <= self._handled_request:
                return False                  # the same request published again
            if request is not None:
                self._handled_request = rid
            if kind in ('reached', 'failed'):
                if self._request is None or self._request['trigger'] != 'goal':
                    self.goal, self.plan, self._request = None, None, None
                return False
            if request == 'clear_layer' and self.layer is not None and self.pose is not None:
                self.layer.clear_around(self.pose[:2], self.layer_cfg.clear_around_radius)
            if request in ('clear_layer', 'replan'):
                return self._ask(f'recovery_{request}', 0.0, t, force=True)
            return False

    def tick(self, t: float) -> bool:
        """A replan deferred by ``replan_min_interval`` once it is due, and periodic
        replanning (``replan_period`` > 0); True when a plan was requested."""
        with self._lock:
            if self._deferred is not None \
                    and t - self._last_plan_t >= self.cfg.replan_min_interval:
                trigger, self._deferred = self._deferred, None
                if self.plan is not None and self.pose is not None \
                        and self._plan_blocked(self.pose):
                    return self._ask(trigger, 0.0, t)
            if self.cfg.replan_period <= 0.0 or t - self._last_period_t < self.cfg.replan_period:
                return False
            self._last_period_t = t
            if self.plan is None or not self.plan.info.get('marked', True):
                return False            # a plan on the static map alone has no shorter way
            return self._ask('period', 0.0, t)

    # ------------------------------------------------------------------ planning
    def take_job(self, t: float) -> PlanJob | NavEvent | None:
        """The pending request as a snapshot to ``search`` (the request is taken), a 'failed'
        event when the map or the pose did not come within ``input_wait``, or None (nothing
        to do, or still waiting for inputs)."""
        with self._lock:
            req = self._request
            if req is None or self.goal is None or req['goal_id'] != self.goal['id']:
                self._request = None
                return None
            if self.layer is None or self.pose is None:
                if t - req['t'] < self.cfg.input_wait:
                    return None
                self._request = None
                goal = self.goal['xy']
                self.goal = None
                missing = 'no map received' if self.layer is None else 'no robot pose received'
                return NavEvent('failed', f'{missing} within {self.cfg.input_wait:g} s',
                                goal=goal, trigger=req['trigger'])
            self._request = None
            blocked = self.layer.blocked(self.radius, self.planner.allow_unknown)
            return PlanJob(goal_id=self.goal['id'], goal=self.goal['xy'],
                           goal_yaw=self.goal['yaw'],
                           trigger=req['trigger'], grid=self.layer.grid, blocked=blocked,
                           pose=self.pose.copy(), marked=bool(self.layer.marked.any()))

    def search(self, job: PlanJob) -> PlanResult | FusionNavError:
        """Search on the job's snapshot (no lock held, no shared state). When the sensed
        obstacles close every way the outcome is that error: forgetting marks is the
        supervisor's ``clear_layer`` recovery, and the marks decay."""
        pc = self.planner
        kwargs = dict(algorithm=pc.algorithm, heuristic=pc.heuristic,
                      corner_cutting=pc.corner_cutting, robot_radius=self.radius,
                      goal_tolerance=pc.goal_tolerance, allow_unknown=pc.allow_unknown,
                      smoothing=pc.smoothing, postprocess=pc.algorithm != 'astar')
        if pc.dp_threshold >= 0.0:
            kwargs['dp_threshold'] = pc.dp_threshold
        try:
            return plan_path(job.grid, job.pose[:2], job.goal, blocked=job.blocked, **kwargs)
        except FusionNavError as exc:
            return exc

    def finish(self, t: float, job: PlanJob, outcome) -> NavEvent | None:
        """Turn a search outcome into the navigator's decision (None: the goal changed while
        planning, or a periodic replan found no route ``shortcut_gain`` shorter than the rest
        of the current plan: the outcome is dropped)."""
        with self._lock:
            if self.goal is None or self.goal['id'] != job.goal_id:
                return None
            path = None if isinstance(outcome, FusionNavError) \
                else self._follow_path(outcome, job.goal, job.grid.resolution)
            if job.trigger == 'period' and self.plan is not None:
                # a look for a shorter route: the current plan stays unless this one saves
                # at least ``shortcut_gain`` (a search that fails is no failure of the goal)
                if path is None:
                    return None
                turn = self.robot.v_max / self.robot.w_max
                if route_cost(path, job.pose, turn) > \
                        route_cost(self.plan.path, job.pose, turn) - self.cfg.shortcut_gain:
                    return None
            self._last_plan_t = t
            if isinstance(outcome, FusionNavError):
                first = job.trigger == 'goal' or self.plan is None
                self._failures += 1
                if first or self._failures >= self.cfg.max_replan_failures:
                    goal = self.goal['xy']
                    self.goal, self.plan = None, None
                    why = str(outcome) if first else (
                        f'{self._failures} replans failed in a row: {outcome}')
                    return NavEvent('failed', why, goal=goal, trigger=job.trigger, error=outcome)
                return NavEvent('replan_failed', str(outcome), goal=self.goal['xy'],
                                trigger=job.trigger)
            self._failures = 0
            self._plan_id += 1
            if job.trigger != 'goal':
                self.replans += 1
            self.plan = self._make_plan(t, job, outcome, path)
            return NavEvent('planned', plan=self.plan, goal=job.goal, trigger=job.trigger)

    def _make_plan(self, t: float, job: PlanJob, res: PlanResult, path: np.ndarray) -> Plan:
        """The plan of a search result ``res`` whose followed path is ``path``."""
        goal = np.asarray(job.goal, float)
        res_m = job.grid.resolution
        keys = res.raw_path if self.planner.algorithm == 'astar' else res.key_points
        keys = exact_goal_end(np.asarray(keys, float), goal, res_m)
        info = {k: getattr(res, k) for k in res.__dataclass_fields__   # the scalar figures
                if not isinstance(getattr(res, k), (np.ndarray, tuple))}
        info.update(plan_id=self._plan_id, trigger=job.trigger,
                    goal=[float(v) for v in job.goal], start=[float(v) for v in job.pose],
                    goal_yaw=job.goal_yaw, key_points=len(keys), path_points=len(path),
                    marked=job.marked)
        return Plan(plan_id=self._plan_id, goal_id=job.goal_id, stamp=t, goal=job.goal,
                    goal_yaw=job.goal_yaw, path=path, key_points=keys,
                    raw_path=np.asarray(res.raw_path, float), trigger=job.trigger,
                    start=tuple(float(v) for v in job.pose), result=res, info=info)

    def _follow_path(self, res: PlanResult, goal, resolution: float) -> np.ndarray:
        """The path (M, 2) the local planner follows for a search result."""
        follow = res.raw_path if self.planner.algorithm == 'astar' else res.path
        return exact_goal_end(thin_path(np.asarray(follow, float), self.planner.plan_spacing),
                              np.asarray(goal, float), resolution)

    def adopt(self, plan: Plan) -> Plan:
        """Follow ``plan`` (given by the caller, e.g. a straight line) for the current goal
        instead of planning one; later replans follow the usual rules."""
        with self._lock:
            self._request = None
            self.plan = plan
            return plan

    def step(self, t: float) -> NavEvent | None:
        """Plan the pending request now, in the caller's thread (the ROS-free loop)."""
        job = self.take_job(t)
        if job is None or isinstance(job, NavEvent):
            return job
        return self.finish(t, job, self.search(job))

    # ------------------------------------------------------------------ helpers
    def _ask(self, trigger: str, min_interval: float, t: float, force: bool = False) -> bool:
        if self.goal is None or (self._request is not None and not force):
            return False
        if t - self._last_plan_t < min_interval:
            self._deferred = trigger         # asked again by tick() once the interval is over
            return False
        self._request = {'trigger': trigger, 't': t, 'goal_id': self.goal['id']}
        return True

    def _plan_blocked(self, pose: np.ndarray) -> bool:
        """True when a marked cell lies in the way of the plan ahead."""
        marked = self.layer.marked_points()
        plan = self.plan.path
        if not len(marked) or len(plan) == 0:
            return False
        k = int(np.argmin(np.hypot(*(plan - pose[:2]).T)))
        seg = np.diff(plan[k:], axis=0)
        ahead = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
        pts = plan[k:][ahead <= self.cfg.path_check_distance]
        near = marked[np.hypot(marked[:, 0] - pose[0], marked[:, 1] - pose[1])
                      <= self.cfg.path_check_distance + self.radius + 1.0]
        if not len(near) or not len(pts):
            return False
        # blocked: a mark inside the robot radius plus half the planning margin (a plan keeps
        # the whole margin, so marks seen beside an obstacle it already avoids do not count)
        radius = self.robot.radius + 0.5 * self.planner.inflation
        d2 = ((pts[:, None, :] - near[None, :, :]) ** 2).sum(axis=-1)
        return bool(d2.min() < radius * radius)
