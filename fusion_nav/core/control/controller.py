"""The fusion controller (paper Section 3.2.3): follow the global path with the improved DWA.

The adaptive A* path gives key points (Douglas-Peucker nodes) and smoothed samples. The
controller hands the next key point to the DWA as its local goal and advances when the robot
is within ``waypoint_tolerance`` of it (the paper's rule); a lookahead mode (the farthest
path point within L metres in free line of sight) is the alternative. A key point that a
newly sensed obstacle covers moves to the first free path sample after it (or is skipped);
key points the robot has already passed along the path are skipped. Progress along the path
is the arc length of the robot's projection onto the path polyline (the nearest point it
sees within ``progress_reach``), so a dense path (one key point per grid cell) is not taken
as passed half a cell early, nor at a corner it has not turned, nor through a wall; a key
point passed along the path is left behind when the next one is in sight or covered by an
obstacle (no turning back to it). At the goal it
optionally turns to the goal yaw. A progress checker (0.5 m in 10 s as Nav2's) reports BLOCKED
with the reason (hardly moved, or moved without getting closer, or nothing admissible for
``no_admissible_time``); the navigator's supervisor (``core.navigation``) then runs its
recovery ladder and calls ``set_path`` or ``resume``. Every stop brakes along the current
arc: the base cannot stop at once.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from enum import Enum
import math

import numpy as np

from ..errors import ConfigError
from .dwa import DWAConfig, DWAPlanner, DWAResult
from .escape import GuardDecision, guard
from .passage import Passage, plan_passage, way_ahead
from .predictive import MovingObstacles, speed_limit
from .robot import RobotConfig, _check_number, wrap_angle

_MODES = ('keypoints', 'lookahead')
_PROGRESS = ('goal', 'displacement')


class NavStatus(str, Enum):
    """Outcome of a control step."""

    IDLE = 'idle'            # no path
    FOLLOWING = 'following'  # driving (or turning to the goal yaw)
    REACHED = 'reached'      # within the goal tolerances; command is zero
    BLOCKED = 'blocked'      # no progress, or nothing admissible for long
    FAILED = 'failed'        # this step's input was unusable (NaN pose...); command is zero


@dataclass(frozen=True)
class ControllerConfig:
    """Fusion controller settings (units in brackets).

    xy_goal_tolerance [m], yaw_goal_tolerance [rad], rotate_to_goal_yaw: goal checks.
    waypoint_tolerance [m]: advance to the next key point within this distance (Section
    3.2.3), or within waypoint_turn_factor x the base's turning radius at full speed
    (v_max / w_max) when that is larger: a base that cannot turn tighter reaches a corner key
    point only by looping round it (XQ-5: 0.9 x 0.76 m; the paper's robot: 0.16 m, so 0.5 m).
    A key point is skipped when it is covered (an obstacle point within robot +
    obstacle radius of it), or hidden: the robot is within hidden_skip_m [m] (0: never) and
    its line of sight is cut by obstacle points within cover_radius [m] of the key point -
    the key point lies in or just behind a newly sensed obstacle. A covered key point is
    first moved to the first free path sample after it within detour_search_m [m] (0:
    skip at once), and skipped only if there is none. mode 'keypoints' |
    'lookahead' with lookahead_m [m]. rotate_in_place_angle [rad] (0: never): when the local
    goal lies farther off the robot's heading than this, the robot brakes and turns in place
    toward it until it is within rotate_exit_angle [rad], then the DWA drives (Nav2's rotation
    shim; without it a slow-turning base loops round a key point behind it). slow_near_goal:
    cap v at sqrt(2 a_v d) so that the robot arrives at the goal slowly, and at the speed
    whose tightest turn still passes through the goal (``arc_speed_limit``).
    progress_distance [m] / progress_time [s]: the progress checker; progress_metric 'goal'
    (the distance to the current key point - the goal in lookahead mode - must shrink, or the
    robot's projection onto the path must get farther along it; sliding along a wall is no
    progress) or
    'displacement' (Nav2's: distance from the checkpoint pose). progress_reach [m]: the
    robot's progress along the path is its projection onto the path, counted only where that
    point is this near and in sight (off the path, no progress). no_admissible_time [s]:
    nothing admissible this long also counts as stuck.
    """

    xy_goal_tolerance: float = 0.25
    yaw_goal_tolerance: float = 0.25
    rotate_to_goal_yaw: bool = True
    waypoint_tolerance: float = 0.5
    waypoint_turn_factor: float = 0.9
    hidden_skip_m: float = 2.0
    cover_radius: float = 0.6
    detour_search_m: float = 3.0
    mode: str = 'keypoints'
    lookahead_m: float = 1.5
    slow_near_goal: bool = True
    progress_distance: float = 0.5
    progress_reach: float = 1.5
    progress_time: float = 10.0
    progress_metric: str = 'goal'
    no_admissible_time: float = 3.0
    yaw_gain: float = 1.5
    rotate_in_place_angle: float = 2.0
    rotate_exit_angle: float = 0.5

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ('rotate_to_goal_yaw', 'slow_near_goal'):
                if not isinstance(value, bool):
                    raise ConfigError(f'{f.name} must be true or false, got {value!r}')
            elif f.name == 'mode':
                if value not in _MODES:
                    raise ConfigError(f'mode must be one of {_MODES}, got {value!r}')
            elif f.name == 'progress_metric':
                if value not in _PROGRESS:
                    raise ConfigError(f'progress_metric must be one of {_PROGRESS}, got {value!r}')
            elif f.name in ('hidden_skip_m', 'detour_search_m', 'rotate_in_place_angle',
                            'waypoint_turn_factor'):
                object.__setattr__(self, f.name, _check_number(f.name, value, non_negative=True))
            else:
                object.__setattr__(self, f.name, _check_number(f.name, value, positive=True))


@dataclass
class ControlOutput:
    """One control decision: command (v [m/s], w [rad/s]) and why."""

    v: float
    w: float
    status: NavStatus
    reason: str
    local_goal: np.ndarray | None = None
    dwa: DWAResult | None = None


def arc_speed_limit(pose: np.ndarray, target: np.ndarray, w_max: float) -> float:
    """The highest speed [m/s] at which the base can still drive through ``target`` (x, y):
    the circle tangent to the heading through the target has radius d / (2 |sin a|) (d its
    distance, a its bearing off the heading), and a turn rate of at most ``w_max`` follows it
    only at v <= w_max x radius; faster, the base circles round a target inside its turn.
    Infinite for a target straight ahead."""
    dx, dy = float(target[0]) - float(pose[0]), float(target[1]) - float(pose[1])
    side = abs(math.sin(math.atan2(dy, dx) - float(pose[2])))
    if side < 1e-9:
        return math.inf
    return w_max * math.hypot(dx, dy) / (2.0 * side)


def _points(name: str, value: object) -> np.ndarray:
    arr = np.asarray(value if value is not None else np.zeros((0, 2)), dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 2))
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ConfigError(f'{name} must have shape (N, 2), got {arr.shape}')
    if not np.isfinite(arr).all():
        raise ConfigError(f'{name} must be finite')
    return np.ascontiguousarray(arr)


def segment_clear(p: np.ndarray, q: np.ndarray, obstacles: np.ndarray, radius: float) -> bool:
    """True if no obstacle point lies within ``radius`` [m] of the segment p-q."""
    if obstacles.shape[0] == 0:
        return True
    d = q - p
    L2 = float(d @ d)
    t = np.clip(((obstacles - p) @ d) / L2, 0.0, 1.0) if L2 > 0.0 else np.zeros(len(obstacles))
    closest = p + t[:, None] * d
    return bool((((obstacles - closest) ** 2).sum(axis=1) >= radius * radius).all())


def _visible(p: np.ndarray, targets: np.ndarray, obstacles: np.ndarray,
             radius: float) -> np.ndarray:
    """(T,) bool: no obstacle point lies within ``radius`` [m] of the segment p-target."""
    if obstacles.shape[0] == 0:
        return np.ones(len(targets), dtype=bool)
    reach = float(np.sqrt(((targets - p) ** 2).sum(axis=1).max())) + radius
    obs = obstacles[((obstacles - p) ** 2).sum(axis=1) <= reach * reach]
    if obs.shape[0] == 0:
        return np.ones(len(targets), dtype=bool)
    d = targets - p                                                   # (T, 2)
    L2 = (d ** 2).sum(axis=1)
    t = np.clip(((obs - p) @ d.T) / np.where(L2 > 0.0, L2, 1.0), 0.0, 1.0)   # (N, T)
    gap2 = ((obs[:, None, :] - (p + t[..., None] * d[None])) ** 2).sum(axis=-1)
    return (gap2 >= radius * radius).all(axis=0)


PASSAGE_AFTER = 10.0      # [s] a timed way takes over only this soon after an emergency


class FusionController:
    """Drive along a global path with the DWA; see the module docstring."""

    def __init__(self, robot: RobotConfig, dwa_cfg: DWAConfig | None = None,
                 ctrl_cfg: ControllerConfig | None = None) -> None:
        self.robot = robot
        self.dwa = DWAPlanner(robot, dwa_cfg if dwa_cfg is not None else DWAConfig())
        self.cfg = ctrl_cfg if ctrl_cfg is not None else ControllerConfig()
        if not isinstance(self.cfg, ControllerConfig):
            raise ConfigError(f'ctrl_cfg must be a ControllerConfig, '
                              f'got {type(self.cfg).__name__}')
        self.r_sum = robot.radius + self.dwa.cfg.obstacle_radius
        self._clear()

    @property
    def waypoint_reach(self) -> float:
        """Distance [m] within which a key point counts as reached (see waypoint_tolerance)."""
        turn = self.robot.v_max / self.robot.w_max if self.robot.w_max > 0.0 else 0.0
        return max(self.cfg.waypoint_tolerance, self.cfg.waypoint_turn_factor * turn)

    # --- path handling -----------------------------------------------------------------
    def _clear(self) -> None:
        self.status = NavStatus.IDLE
        self.reason = 'no path'
        self.key_points = np.zeros((0, 2))
        self.path = np.zeros((0, 2))
        self.goal_yaw: float | None = None
        self.index = 0
        self._path_s = np.zeros(0)
        self._kp_s = np.zeros(0)
        self._prog = 0
        self._s = 0.0
        self._at_goal = False
        self._checkpoint: tuple[float, np.ndarray, float, float] | None = None
        self._no_adm_since: float | None = None
        self._turning = False
        self._last_passage: tuple[float, Passage] | None = None
        self._emergency_t = -math.inf

    def set_path(self, key_points: object, path: object, goal_yaw: float | None = None) -> None:
        """Follow a new global path: key points (K, 2) and path samples (M, 2) [m], both in
        the world frame, and an optional goal yaw [rad]. Resets BLOCKED/REACHED."""
        kp = _points('key_points', key_points)
        pa = _points('path', path)
        if kp.shape[0] == 0 and pa.shape[0] == 0:
            raise ConfigError('set_path needs at least one key point or path point')
        if kp.shape[0] == 0:
            kp = pa[-1:].copy()
        if pa.shape[0] == 0:
            pa = kp.copy()
        if goal_yaw is not None:
            goal_yaw = _check_number('goal_yaw', goal_yaw)
        self._clear()
        self.key_points, self.path, self.goal_yaw = kp.copy(), pa, goal_yaw
        seg = np.sqrt((np.diff(pa, axis=0) ** 2).sum(axis=1))
        self._path_s = np.concatenate(([0.0], np.cumsum(seg)))
        # Arc length of each key point: its nearest path sample, never going backwards.
        s, j = np.zeros(len(kp)), 0
        for i, p in enumerate(kp):
            j = j + int(np.argmin(((pa[j:] - p) ** 2).sum(axis=1)))
            s[i] = self._path_s[j]
        self._kp_s = s
        self.status = NavStatus.FOLLOWING
        self.reason = 'following path'

    def cancel(self) -> None:
        """Drop the path; the next update returns IDLE with a zero command."""
        self._clear()
        self.reason = 'cancelled'

    def resume(self) -> None:
        """Follow the current path again after BLOCKED (a recovery moved the robot): a fresh
        progress window, the key points and the progress along the path kept."""
        if self.status is NavStatus.BLOCKED:
            self.status, self.reason = NavStatus.FOLLOWING, 'following path (resumed)'
            self._checkpoint = None
            self._no_adm_since = None

    @property
    def goal(self) -> np.ndarray | None:
        return self.key_points[-1] if self.key_points.shape[0] else None

    @property
    def at_goal(self) -> bool:
        """Within the xy goal tolerance (braking or turning to the goal yaw)."""
        return self._at_goal

    @property
    def progress_m(self) -> float:
        """Arc length [m] of the robot's progress along the current path (never decreases)."""
        return float(self._s)

    @property
    def path_length_m(self) -> float:
        """Length [m] of the current path."""
        return float(self._path_s[-1]) if len(self._path_s) else 0.0

    def _update_progress_index(self, xy: np.ndarray, obstacles: np.ndarray) -> float:
        """Arc length [m] of the robot's projection onto the path polyline: the nearest point
        of its segments (not its nearest vertex: with one vertex per grid cell the nearest
        vertex runs up to half a cell ahead of the robot, and at a corner the corner vertex
        is nearest before the robot has turned) within progress_reach that the robot sees (no
        sensed obstacle point within 0.1 m of the line of sight: a path behind a wall or an
        obstacle, or far off, is no progress). Searched
        from the current segment up to 3 m (plus the lookahead) ahead so that a looping path
        cannot make it jump; never decreases. ``_prog``: the segment's first vertex."""
        if len(self.path) < 2:
            return 0.0
        hi = int(np.searchsorted(self._path_s, self._s + 3.0 + self.cfg.lookahead_m, side='right'))
        hi = min(hi + 1, len(self.path))     # through the segment that holds s + 3 m + L
        a, b = self.path[self._prog:hi - 1], self.path[self._prog + 1:hi]
        d = b - a
        L2 = (d ** 2).sum(axis=1)
        u = np.clip(((xy - a) * d).sum(axis=1) / np.where(L2 > 0.0, L2, 1.0), 0.0, 1.0)
        q = a + u[:, None] * d
        dist2 = ((q - xy) ** 2).sum(axis=1)
        seen = (dist2 <= self.cfg.progress_reach ** 2) & _visible(xy, q, obstacles, 0.1)
        if not seen.any():
            return self._s
        k = int(np.flatnonzero(seen)[np.argmin(dist2[seen])])
        i = self._prog + k
        s = float(self._path_s[i] + u[k] * (self._path_s[i + 1] - self._path_s[i]))
        if s > self._s:
            self._prog, self._s = i, s
        return self._s

    def _kp_blocked(self, p: np.ndarray, obstacles: np.ndarray) -> bool:
        if obstacles.shape[0] == 0:
            return False
        return bool(((obstacles - p) ** 2).sum(axis=1).min() < self.r_sum ** 2)

    def _kp_hidden(self, xy: np.ndarray, p: np.ndarray, obstacles: np.ndarray) -> bool:
        """Line of sight robot -> key point cut by obstacle points near the key point."""
        if obstacles.shape[0] == 0 or np.hypot(*(p - xy)) > self.cfg.hidden_skip_m:
            return False
        near = obstacles[((obstacles - p) ** 2).sum(axis=1) <= self.cfg.cover_radius ** 2]
        return near.shape[0] > 0 and not segment_clear(xy, p, near,
                                                       self.dwa.cfg.obstacle_radius + 0.05)

    def _move_along_path(self, i: int, xy: np.ndarray, obstacles: np.ndarray) -> bool:
        """Replace key point i, which an obstacle covers, by the first free path sample
        after it (within detour_search_m [m] and before key point i + 1): the local goal
        stays near the path instead of jumping to the next key point. False if none."""
        s0, s1 = self._kp_s[i], min(self._kp_s[i + 1], self._kp_s[i] + self.cfg.detour_search_m)
        cand = np.flatnonzero((self._path_s > s0 + 1e-9) & (self._path_s < s1 - 1e-9))
        if cand.size == 0:
            return False
        pts = self.path[cand]
        d2 = ((pts[:, None, :] - obstacles[None, :, :]) ** 2).sum(-1).min(axis=1) \
            if obstacles.shape[0] else np.full(len(cand), np.inf)
        for j in np.flatnonzero(d2 >= (self.r_sum + 0.1) ** 2):
            if not self._kp_hidden(xy, pts[j], obstacles):
                self.key_points[i] = pts[j]
                self._kp_s[i] = self._path_s[cand[j]]
                return True
        return False

    def _advance_keypoints(self, xy: np.ndarray, s_robot: float, obstacles: np.ndarray) -> str:
        last = len(self.key_points) - 1
        why = ''
        while self.index < last:
            kp, nxt = self.key_points[self.index], self.key_points[self.index + 1]
            if np.hypot(*(kp - xy)) <= self.waypoint_reach:
                why = 'key point reached'
            elif self._kp_blocked(kp, obstacles) or self._kp_hidden(xy, kp, obstacles):
                if self._move_along_path(self.index, xy, obstacles):
                    why = 'key point covered by an obstacle, moved along the path'
                    continue
                why = 'key point covered by an obstacle, skipped'
            elif (s_robot >= self._kp_s[self.index]
                  or np.hypot(*(nxt - xy)) < np.hypot(*(nxt - kp))) \
                    and (segment_clear(xy, nxt, obstacles, self.r_sum)
                         or self._kp_blocked(nxt, obstacles)
                         or self._kp_hidden(xy, nxt, obstacles)):
                # passed; the next one is in sight, or covered (then moved or skipped in turn)
                why = 'key point passed, skipped'
            else:
                break
            self.index += 1
        return why

    def _lookahead_goal(self, xy: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
        L = self.cfg.lookahead_m
        goal = self.key_points[-1]
        if np.hypot(*(goal - xy)) <= L and segment_clear(xy, goal, obstacles, self.r_sum):
            return goal
        ahead = self.path[self._prog:]
        within = np.flatnonzero(((ahead - xy) ** 2).sum(axis=1) <= L * L)
        if within.size:
            # The run of path points within L that starts at the robot's progress point.
            breaks = np.flatnonzero(np.diff(within) > 1)
            run = within[:breaks[0] + 1] if breaks.size else within
            for j in run[::-1]:
                if segment_clear(xy, ahead[j], obstacles, self.r_sum):
                    return ahead[j]
        return ahead[min(1, len(ahead) - 1)]

    # --- the control step ----------------------------------------------------------------
    def update(self, t: float, pose: object, velocity: object, obstacles: object,
               moving: MovingObstacles | None = None) -> ControlOutput:
        """One control step at time t [s] with the robot pose (x, y, yaw), its velocity
        (v, w) and the sensed obstacle points (N, 2) in the world frame. ``moving``: tracked
        moving obstacles (their points not among ``obstacles``), which the DWA checks at
        their predicted positions; every command while they are near passes the escape guard,
        which replaces a command that would leave the robot in a disc's way (reason
        'emergency ...')."""
        try:
            t = _check_number('t', t)
            p = np.asarray(pose, dtype=np.float64).reshape(-1)
            vel = np.asarray(velocity, dtype=np.float64).reshape(-1)
            if p.shape != (3,) or vel.shape != (2,) or not np.isfinite(np.r_[p, vel]).all():
                raise ConfigError(f'pose (3,) and velocity (2,) must be finite, '
                                  f'got {pose!r}, {velocity!r}')
            obs = np.asarray(obstacles if obstacles is not None else np.zeros((0, 2)),
                             dtype=np.float64)
            if obs.size == 0:
                obs = np.zeros((0, 2))
            if obs.ndim != 2 or obs.shape[1] != 2:
                raise ConfigError(f'obstacles must have shape (N, 2), got {obs.shape}')
            obs = np.ascontiguousarray(obs[np.isfinite(obs).all(axis=1)])
        except (ConfigError, TypeError, ValueError) as exc:
            return ControlOutput(0.0, 0.0, NavStatus.FAILED, f'bad input: {exc}')
        out = self._step(t, p, vel, obs, moving)
        if out.status is not NavStatus.FOLLOWING or moving is None or not len(moving):
            return out
        dec = self.guard(p, vel, (out.v, out.w), obs, moving, out.dwa)
        if not dec.replaced:
            return out
        self._emergency_t = t
        self.reason = dec.reason
        return ControlOutput(dec.v, dec.w, out.status, dec.reason, out.local_goal, out.dwa)

    def guard(self, pose: np.ndarray, vel: np.ndarray, command: tuple[float, float],
              obstacles: np.ndarray, moving: MovingObstacles | None,
              res: DWAResult | None = None, alternatives: int = 8) -> GuardDecision:
        """The escape guard (``core.control.escape``) on ``command``, with the best
        ``alternatives`` admissible samples of the DWA result ``res`` to yield with."""
        alt = None
        if res is not None and res.valid.any():
            order = np.argsort(-np.where(res.valid, res.scores, -np.inf), kind='stable')
            alt = res.samples[order[:min(alternatives, int(res.valid.sum()))]]
        return guard(self.robot, pose, vel, command, moving, obstacles, self.r_sum, alt,
                     self.dwa.dt)

    def _step(self, t: float, p: np.ndarray, vel: np.ndarray, obs: np.ndarray,
              moving: MovingObstacles | None) -> ControlOutput:
        """The control step on checked input (``update`` without the guard)."""
        if self.status != NavStatus.FOLLOWING:
            w = self._brake_w(vel) if self.status is not NavStatus.IDLE else 0.0
            return ControlOutput(0.0, w, self.status, self.reason)

        xy = p[:2]
        goal = self.key_points[-1]
        d_goal = float(np.hypot(*(goal - xy)))
        if self._at_goal or d_goal <= self.cfg.xy_goal_tolerance:
            return self._finish(p, vel)
        if self._checkpoint is None:
            self._set_checkpoint(t, p)

        s_robot = self._update_progress_index(xy, obs)
        before = self.index
        why = ''
        if self.cfg.mode == 'keypoints':
            why = self._advance_keypoints(xy, s_robot, obs)
            local = self.key_points[self.index]
        else:
            local = self._lookahead_goal(xy, obs)
        if self.index != before:
            self._set_checkpoint(t, p)
        passage = self._passage(t, xy, obs, moving)
        if passage is not None:
            local, timed = passage.target(moving.passage_lead, self.robot.v_max,
                                          self.robot.acc_v_max)
            if passage.reached:             # a way exists: waiting for it is progress
                self._set_checkpoint(t, p)
                self._no_adm_since = None
            why = why or ('waiting for a moving obstacle to pass' if timed == 0.0
                          else 'timing the passage past moving obstacles')
        turn = self._rotate_first(p, vel, local)
        if turn is not None:
            self._progress(t, p)
            return turn
        max_speed = None
        if self.cfg.slow_near_goal:
            max_speed = min(math.sqrt(2.0 * self.robot.acc_v_max *
                                      max(d_goal - 0.5 * self.cfg.xy_goal_tolerance, 0.0)),
                            arc_speed_limit(p, goal, self.robot.w_max))
        slow = speed_limit(moving, xy)
        if passage is not None:
            slow = min(slow, timed)
        if math.isfinite(slow):
            max_speed = slow if max_speed is None else min(max_speed, slow)
        res = self.dwa.compute(p, vel, local, obs, max_speed=max_speed, moving=moving)

        if res.admissible:
            self._no_adm_since = None
        elif self._no_adm_since is None:
            self._no_adm_since = t
        stuck = ''
        if self._no_adm_since is not None \
                and t - self._no_adm_since >= self.cfg.no_admissible_time:
            stuck = f'no admissible velocity for {t - self._no_adm_since:.1f} s'
        else:
            state = self._progress(t, p)
            if state == 'detour':       # driving, but not toward the target: replan, no spin
                self.status = NavStatus.BLOCKED
                self.reason = (f'blocked: moving without {self.cfg.progress_distance:g} m '
                               f'progress toward the key point in {self.cfg.progress_time:g} s')
                return ControlOutput(0.0, self._brake_w(vel), self.status, self.reason)
            if state == 'stuck':
                stuck = (f'less than {self.cfg.progress_distance:g} m progress in '
                         f'{self.cfg.progress_time:g} s')
        if stuck:
            self.status = NavStatus.BLOCKED
            self.reason = f'blocked: {stuck}'
            return ControlOutput(0.0, self._brake_w(vel), self.status, self.reason)
        reason = why or ('following path' if res.admissible else 'no admissible velocity: stop')
        self.reason = reason
        return ControlOutput(res.v, res.w, NavStatus.FOLLOWING, reason, np.array(local), res)

    def may_time_passage(self, t: float) -> bool:
        """Whether the control step at time t [s] may plan a timed way (``_passage``): one
        is kept, or the escape guard had an emergency within ``PASSAGE_AFTER`` [s]."""
        return self._last_passage is not None or t - self._emergency_t <= PASSAGE_AFTER

    def _passage(self, t: float, xy: np.ndarray, obs: np.ndarray,
                 moving: MovingObstacles | None) -> Passage | None:
        """The timed way past the moving discs (``core.control.passage``), or None. It takes
        over when the discs hold the robot up by at least ``passage_delay`` [s] on the way
        ahead within ``PASSAGE_AFTER`` [s] of the escape guard's last emergency, and keeps
        it (the way to the horizon's end when it reaches no farther) until the way is no
        longer late, or there is none. The last step's way, while it lasts, is the one to
        keep near."""
        if moving is None or not len(moving) or moving.passage_horizon <= 0.0 \
                or not self.may_time_passage(t):
            self._last_passage = None
            return None
        last, self._last_passage = self._last_passage, None
        previous = None if last is None else (lambda tau: last[1].at(tau + t - last[0]))
        route = way_ahead(self.path, self._path_s, self._s, moving.passage_ahead)
        way = plan_passage(xy, route, obs, moving, self.r_sum, self.robot.v_max,
                           moving.passage_horizon, previous=previous)
        if way is None:
            return None
        if last is None:
            if not way.reached or way.delay < moving.passage_delay:
                return None
        elif way.reached and way.delay == 0.0:
            return None
        self._last_passage = (t, way)
        return way

    # --- goal and progress ----------------------------------------------------------
    def _window_w(self, vel: np.ndarray, w: float) -> float:
        dw = self.robot.acc_w_max * self.robot.dt
        return float(np.clip(w, max(-self.robot.w_max, vel[1] - dw),
                             min(self.robot.w_max, vel[1] + dw)))

    def _brake_w(self, vel: np.ndarray) -> float:
        """w [rad/s] that keeps the current curvature while the base brakes to v = 0 at
        acc_v_max (it stops on the arc it is on); 0 once at rest."""
        v0, dv = abs(float(vel[0])), self.robot.acc_v_max * self.robot.dt
        return float(vel[1]) * (v0 - dv) / v0 if v0 > dv else 0.0

    def _rolling(self, vel: np.ndarray) -> bool:
        return abs(float(vel[0])) > self.robot.acc_v_max * self.robot.dt

    def _finish(self, p: np.ndarray, vel: np.ndarray) -> ControlOutput:
        self._at_goal = True
        if self._rolling(vel):
            self.reason = 'at the goal: braking'
            return ControlOutput(0.0, self._brake_w(vel), NavStatus.FOLLOWING, self.reason,
                                 self.key_points[-1].copy())
        if self.cfg.rotate_to_goal_yaw and self.goal_yaw is not None:
            err = float(wrap_angle(self.goal_yaw - p[2]))
            if abs(err) > self.cfg.yaw_goal_tolerance:
                w = self.cfg.yaw_gain * err
                w = math.copysign(max(abs(w), 0.1), w)
                self.reason = 'rotating to the goal yaw'
                return ControlOutput(0.0, self._window_w(vel, w), NavStatus.FOLLOWING, self.reason,
                                     self.key_points[-1].copy())
        self.status, self.reason = NavStatus.REACHED, 'goal reached'
        return ControlOutput(0.0, 0.0, self.status, self.reason, self.key_points[-1].copy())

    def _rotate_first(self, p: np.ndarray, vel: np.ndarray, local) -> ControlOutput | None:
        """Brake and turn in place toward ``local`` while it lies far off the heading (see
        rotate_in_place_angle); None when the DWA should drive."""
        limit = self.cfg.rotate_in_place_angle
        if limit <= 0.0:
            return None
        d = np.asarray(local, float) - p[:2]
        if float(np.hypot(*d)) < 1e-6:
            return None
        err = float(wrap_angle(math.atan2(d[1], d[0]) - p[2]))
        if not self._turning and abs(err) <= limit:
            return None
        if self._turning and abs(err) <= self.cfg.rotate_exit_angle:
            self._turning = False
            return None
        self._turning = True
        if self._rolling(vel):
            self.reason = 'braking to turn toward the path'
            return ControlOutput(0.0, self._brake_w(vel), NavStatus.FOLLOWING, self.reason,
                                 np.array(local))
        w = float(np.clip(self.cfg.yaw_gain * err, -self.robot.w_max, self.robot.w_max))
        w = math.copysign(max(abs(w), 0.1), w)
        self.reason = 'turning in place toward the path'
        return ControlOutput(0.0, self._window_w(vel, w), NavStatus.FOLLOWING, self.reason,
                             np.array(local))

    def _goal_distance(self, xy: np.ndarray) -> float:
        """Distance [m] to the current key point (keypoints mode) or the goal (lookahead)."""
        target = self.key_points[self.index if self.cfg.mode == 'keypoints' else -1]
        return float(np.hypot(*(target - xy)))

    def _set_checkpoint(self, t: float, p: np.ndarray) -> None:
        self._checkpoint = (t, p.copy(), self._goal_distance(p[:2]), self._s)

    def _progress(self, t: float, p: np.ndarray) -> str:
        """'' while progressing; after progress_time without progress 'stuck' (the robot
        hardly moved) or 'detour' (it moved, but not toward the target: 'goal' metric)."""
        t0, p0, d0, s0 = self._checkpoint
        displaced = float(np.hypot(*(p[:2] - p0[:2])))
        if self.cfg.progress_metric == 'displacement':
            moved = displaced
        else:   # closer to the target, or farther along the path
            moved = max(d0 - self._goal_distance(p[:2]), self._s - s0)
        if moved >= self.cfg.progress_distance:
            self._set_checkpoint(t, p)
            return ''
        if t - t0 < self.cfg.progress_time:
            return ''
        return 'detour' if displaced >= self.cfg.progress_distance else 'stuck'
