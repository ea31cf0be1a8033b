"""Moving obstacles in the DWA: predicted discs checked at the same future time as each pose.

A ``MovingObstacles`` value carries the tracked obstacles that move, as rows
(x, y, vx, vy, radius, sigma_pos, sigma_vel) at the control step's time, and the scan points
that belong to them. The DWA (``DWAPlanner.compute(..., moving=...)``) checks pose k of every
arc (time k * dt ahead) against each disc at its predicted position at that time; the disc
grows by ``margin_sigmas`` standard deviations of the predicted position,
sqrt(sigma_pos^2 + (tau * sigma_vel)^2), at most ``max_margin``, up to ``horizon`` [s]
ahead. The disc's own points are left out of the static points (they would be a still wall
in the obstacle's past position) but still count for the clearance of the start pose.

When every arc collides, ``last_line`` is the collision-monitor-like fallback: of braking,
backing away (straight or curving) and the DWA arcs whose contact comes latest, it picks the
motion whose first contact (with the bare discs, at the base's acceleration limits) comes
last, braking on a tie. ``track_clearance`` is the numpy reference of the compiled check.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

from ..errors import ConfigError
from .robot import RobotConfig

N_COLUMNS = 7


@dataclass(frozen=True)
class MovingObstacles:
    """Moving obstacles for one DWA step (see the module docstring); ``ids`` name the rows."""

    rows: np.ndarray
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    ids: tuple = ()
    horizon: float = 2.0
    margin_sigmas: float = 2.0
    max_margin: float = 0.4
    backup_speed: float = 0.2
    slow_distance: float = 0.0
    slow_speed: float = math.inf

    def __post_init__(self) -> None:
        rows = np.asarray(self.rows, float).reshape(-1, N_COLUMNS)
        rows = rows[np.isfinite(rows).all(axis=1)]
        if (rows[:, 4:] < 0.0).any():
            raise ConfigError('moving obstacles: radius and sigmas must be >= 0')
        pts = np.asarray(self.points, float).reshape(-1, 2)
        object.__setattr__(self, 'rows', np.ascontiguousarray(rows))
        object.__setattr__(self, 'points', np.ascontiguousarray(pts[np.isfinite(pts).all(axis=1)]))
        for name in ('horizon', 'margin_sigmas', 'max_margin', 'backup_speed', 'slow_distance'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ConfigError(f'MovingObstacles.{name} must be a finite number >= 0, '
                                  f'got {v!r}')
        ids = tuple(self.ids) if len(self.ids) == len(rows) else tuple(range(1, len(rows) + 1))
        object.__setattr__(self, 'ids', ids)

    def __len__(self) -> int:
        return len(self.rows)


def speed_limit(moving: MovingObstacles | None, xy: np.ndarray) -> float:
    """slow_speed [m/s] while a moving disc's predicted edge comes within slow_distance [m]
    of ``xy`` during the horizon, else inf."""
    if moving is None or not len(moving) or moving.slow_distance <= 0.0:
        return math.inf
    tau = np.linspace(0.0, moving.horizon, 11)
    r = moving.rows
    px = r[:, 0:1] + r[:, 2:3] * tau - xy[0]
    py = r[:, 1:2] + r[:, 3:4] * tau - xy[1]
    near = (np.hypot(px, py) - r[:, 4:5]).min() <= moving.slow_distance
    return float(moving.slow_speed) if near else math.inf


def track_clearance(trajs: np.ndarray, moving: MovingObstacles, dt: float,
                    r_sum: float) -> np.ndarray:
    """Clearance [m] of arc poses (S, T, 3), pose k at time k * dt [s], to the predicted
    moving discs (grown by their margins), minus ``r_sum``; +inf beyond the horizon or with
    no obstacle. Returns (S, T)."""
    s, t = trajs.shape[:2]
    out = np.full((s, t), np.inf)
    tau = np.arange(t) * dt
    live = tau <= moving.horizon + 1e-9
    for x, y, vx, vy, r, sp, sv in moving.rows:
        margin = np.minimum(moving.margin_sigmas * np.sqrt(sp * sp + (tau * sv) ** 2),
                            moving.max_margin)
        d = np.hypot(trajs[..., 0] - (x + vx * tau), trajs[..., 1] - (y + vy * tau))
        out = np.minimum(out, np.where(live, d - (r + r_sum + margin), np.inf))
    return out


def track_points(moving: MovingObstacles | None, t: int, dt: float, r_sum: float) -> np.ndarray:
    """(K, t, 3): each moving disc's predicted centre at times k * dt [s], k < t, and its
    reach (radius + ``r_sum`` + margin) [m], -1 beyond the horizon; the compiled check's
    input (K = 0 without moving obstacles)."""
    if moving is None or not len(moving):
        return np.zeros((0, t, 3))
    tau = np.arange(t) * dt
    rows = moving.rows
    out = np.empty((len(rows), t, 3))
    out[..., 0] = rows[:, 0:1] + rows[:, 2:3] * tau
    out[..., 1] = rows[:, 1:2] + rows[:, 3:4] * tau
    margin = np.minimum(moving.margin_sigmas * np.sqrt(rows[:, 5:6] ** 2
                                                       + (tau * rows[:, 6:7]) ** 2),
                        moving.max_margin)
    out[..., 2] = np.where(tau <= moving.horizon + 1e-9, rows[:, 4:5] + r_sum + margin, -1.0)
    return out


def _profile_rollout(pose: np.ndarray, v0: float, w0: float, v_target: float, w_target: float,
                     robot: RobotConfig, dt: float, steps: int) -> np.ndarray:
    """Poses (steps + 1, 3) of a base that accelerates from (v0, w0) toward the target
    velocities at its acceleration limits."""
    out = np.empty((steps + 1, 3))
    out[0] = pose
    x, y, th, v, w = float(pose[0]), float(pose[1]), float(pose[2]), v0, w0
    for k in range(1, steps + 1):
        v += float(np.clip(v_target - v, -robot.acc_v_max * dt, robot.acc_v_max * dt))
        w += float(np.clip(w_target - w, -robot.acc_w_max * dt, robot.acc_w_max * dt))
        x += v * dt * math.cos(th)
        y += v * dt * math.sin(th)
        th += w * dt
        out[k] = (x, y, th)
    return out


def _first_contact(traj: np.ndarray, moving: MovingObstacles, static: np.ndarray, dt: float,
                   r_sum: float) -> tuple[float, float]:
    """Time [s] of the first pose of ``traj`` (T, 3) within reach of a moving disc (without
    margin) or a static point (inf when none), and the least clearance [m] on the way."""
    bare = MovingObstacles(moving.rows * [1, 1, 1, 1, 1, 0, 0], horizon=moving.horizon)
    clear = track_clearance(traj[None], bare, dt, r_sum)[0]
    if static.shape[0]:
        d = np.sqrt(((traj[:, None, :2] - static[None]) ** 2).sum(-1)).min(axis=1)
        clear = np.minimum(clear, d - r_sum)
    hit = np.flatnonzero(clear[1:] <= 0.0)
    return (float((hit[0] + 1) * dt) if hit.size else math.inf), float(clear[1:].min())


def last_line(robot: RobotConfig, pose: np.ndarray, vel: np.ndarray, moving: MovingObstacles,
              static: np.ndarray, dt: float, steps: int, r_sum: float,
              arcs: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[float, float, str]:
    """Every arc collides: brake, back away, or drive the DWA arc (``arcs``: samples (S, 2)
    and their first contact times (S,) [s]) whose contact comes latest, whichever puts the
    first contact latest. Returns (v, w, reason)."""
    v0, w0 = float(vel[0]), float(vel[1])
    near = static[((static - pose[:2]) ** 2).sum(axis=1) <= 4.0] if static.shape[0] else static
    vb = min(moving.backup_speed, robot.v_max)
    options = [(0.0, 0.0, 'brake')]
    if vb > 0.0:
        wb = min(robot.w_max, 0.5)
        options += [(-vb, 0.0, 'back'), (-vb, wb, 'back'), (-vb, -wb, 'back')]
    if arcs is not None and len(arcs[0]):
        samples, t_first = arcs
        for i in np.argsort(-t_first, kind='stable')[:3]:
            if samples[i, 0] > 0.0:
                options.append((float(samples[i, 0]), float(samples[i, 1]), 'evade'))
    best, best_key, best_t = options[0], (-1.0, -math.inf), -1.0
    for v, w, kind in options:
        traj = _profile_rollout(pose, v0, w0, v, w, robot, dt, steps)
        t_hit, least = _first_contact(traj, moving, near, dt, r_sum)
        key = (t_hit, least)          # contact latest, then the shallowest
        if key[0] > best_key[0] + 1e-9 or (abs(key[0] - best_key[0]) <= 1e-9
                                           and key[1] > best_key[1] + 1e-9):
            best, best_key, best_t = (v, w, kind), key, t_hit
    rel = moving.rows[:, :2] - pose[:2]
    k = int(np.argmin(np.hypot(*rel.T))) if len(moving) else 0
    who = f'moving obstacle {moving.ids[k]}' if len(moving) else 'an obstacle'
    when = 'no contact ahead' if math.isinf(best_t) else f'first contact in {best_t:.1f} s'
    if best[2] == 'brake':
        v0_abs, dv = abs(v0), robot.acc_v_max * robot.dt
        w = w0 * (v0_abs - dv) / v0_abs if v0_abs > dv else 0.0
        return 0.0, float(w), f'emergency stop: every arc meets {who} ({when})'
    if best[2] == 'evade':
        return best[0], best[1], f'emergency: evading {who} ({when})'
    return best[0], best[1], f'emergency: backing away from {who} ({when})'
