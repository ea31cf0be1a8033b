"""Moving obstacles in the DWA: predicted discs checked at the same future time as each pose.

A ``MovingObstacles`` value carries the tracked obstacles that move, as rows
(x, y, vx, vy, radius, sigma_pos, sigma_vel) at the control step's time, and the scan points
that belong to them. The DWA (``DWAPlanner.compute(..., moving=...)``) checks pose k of every
arc (time k * dt ahead) against each disc at its predicted position at that time; the disc
grows by ``margin_sigmas`` standard deviations of the predicted position,
sqrt(sigma_pos^2 + (tau * sigma_vel)^2), at most ``max_margin``, up to ``horizon`` [s]
ahead (the DWA takes sigma_vel from ``plan_sigma_vel`` when given, the tracker's measured
one; so does the escape guard with ``guard_measured``, else from the rows). The disc's own
points are left out of the static points (they would be a still wall in the obstacle's past
position) but still count for the clearance of the start pose.

The predicted centres are straight lines unless ``paths`` is given: centres (K, N, 2) at
times j * ``path_dt`` [s] (``predict_paths``: a disc keeps its velocity and bounces off the
static obstacles the way the simulated discs do, one axis at a time), and ``spread`` (K, N)
[m], extra margin from a predicted bounce on (its timing and direction are the least sure
part of a prediction).

``track_clearance`` is the numpy reference of the compiled check; the escape guard
(``core.control.escape``) uses the same predictions over its longer horizon.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
import math

import numpy as np

from ..errors import ConfigError
from ..motion import collide_discs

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
    slow_distance: float = 0.0
    slow_speed: float = math.inf
    paths: np.ndarray | None = None
    spread: np.ndarray | None = None
    path_dt: float = 0.1
    guard_horizon: float = 4.0
    guard_margin: float = 0.05
    guard_sigmas: float = 1.0
    guard_hold: float = 0.0
    guard_measured: bool = True
    passage_horizon: float = 0.0
    passage_ahead: float = 4.0
    passage_lead: float = 1.0
    passage_delay: float = 1.0
    plan_sigma_vel: np.ndarray | None = None

    def __post_init__(self) -> None:
        rows = np.asarray(self.rows, float).reshape(-1, N_COLUMNS)
        finite = np.isfinite(rows).all(axis=1)
        if self.plan_sigma_vel is not None:
            sv = np.asarray(self.plan_sigma_vel, float).reshape(-1)
            if sv.shape != (len(rows),) or not (np.isfinite(sv[finite]).all()
                                                 and (sv[finite] >= 0.0).all()):
                raise ConfigError(f'MovingObstacles.plan_sigma_vel must be {len(rows)} finite '
                                  f'numbers >= 0, got {self.plan_sigma_vel!r}')
            object.__setattr__(self, 'plan_sigma_vel', np.ascontiguousarray(sv[finite]))
        rows = rows[finite]
        if (rows[:, 4:] < 0.0).any():
            raise ConfigError('moving obstacles: radius and sigmas must be >= 0')
        if self.paths is not None:
            paths = np.asarray(self.paths, float)
            if paths.ndim != 3 or paths.shape[0] != len(finite) or paths.shape[2] != 2 \
                    or paths.shape[1] < 1:
                raise ConfigError(f'MovingObstacles.paths must have shape ({len(finite)}, N, 2), '
                                  f'got {paths.shape}')
            spread = np.zeros(paths.shape[:2]) if self.spread is None \
                else np.asarray(self.spread, float).reshape(paths.shape[:2])
            paths, spread = paths[finite], spread[finite]
            if not (np.isfinite(paths).all() and np.isfinite(spread).all()):
                raise ConfigError('MovingObstacles.paths and spread must be finite')
            object.__setattr__(self, 'paths', np.ascontiguousarray(paths))
            object.__setattr__(self, 'spread', np.ascontiguousarray(spread))
        elif self.spread is not None:
            raise ConfigError('MovingObstacles.spread needs paths')
        if not (isinstance(self.path_dt, (int, float)) and math.isfinite(self.path_dt)
                and self.path_dt > 0.0):
            raise ConfigError(f'MovingObstacles.path_dt must be a finite number > 0, '
                              f'got {self.path_dt!r}')
        if not isinstance(self.guard_measured, (bool, np.bool_)):
            raise ConfigError(f'MovingObstacles.guard_measured must be true or false, '
                              f'got {self.guard_measured!r}')
        pts = np.asarray(self.points, float).reshape(-1, 2)
        object.__setattr__(self, 'rows', np.ascontiguousarray(rows))
        object.__setattr__(self, 'points', np.ascontiguousarray(pts[np.isfinite(pts).all(axis=1)]))
        for name in ('horizon', 'margin_sigmas', 'max_margin', 'slow_distance', 'guard_horizon',
                     'guard_margin', 'guard_sigmas', 'guard_hold'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ConfigError(f'MovingObstacles.{name} must be a finite number >= 0, '
                                  f'got {v!r}')
        ids = tuple(self.ids) if len(self.ids) == len(rows) else tuple(range(1, len(rows) + 1))
        object.__setattr__(self, 'ids', ids)

    def __len__(self) -> int:
        return len(self.rows)

    def subset(self, which: np.ndarray) -> MovingObstacles:
        """The same obstacles restricted to the rows of the (K,) bool mask ``which``; the
        points stay."""
        pick = np.flatnonzero(which)
        return replace(self, rows=self.rows[pick], ids=tuple(self.ids[i] for i in pick),
                       paths=None if self.paths is None else self.paths[pick],
                       spread=None if self.spread is None else self.spread[pick],
                       plan_sigma_vel=None if self.plan_sigma_vel is None
                       else self.plan_sigma_vel[pick])

    def centres(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predicted centres (K, T, 2) [m] at times ``tau`` (T,) [s] and the extra margin
        (K, T) [m] of predicted bounces: along ``paths`` (linear between its samples, straight
        on with the last velocity beyond them), else straight lines."""
        tau = np.asarray(tau, float)
        rows = self.rows
        if self.paths is None:
            c = rows[:, None, :2] + rows[:, None, 2:4] * tau[None, :, None]
            return c, np.zeros(c.shape[:2])
        n = self.paths.shape[1]
        u = tau / self.path_dt
        i = np.clip(np.floor(u + 1e-9).astype(np.int64), 0, n - 1)
        j = np.minimum(i + 1, n - 1)
        f = np.clip(u - i, 0.0, 1.0)[None, :, None]
        c = self.paths[:, i] * (1.0 - f) + self.paths[:, j] * f
        if n > 1:
            beyond = np.maximum(u - (n - 1), 0.0)[None, :, None] * self.path_dt
            last_v = (self.paths[:, -1] - self.paths[:, -2]) / self.path_dt
            c = c + last_v[:, None, :] * beyond
        return c, self.spread[:, i]

    def margins(self, tau: np.ndarray, sigmas: float, cap: float,
                plan: bool = False) -> np.ndarray:
        """``sigmas`` standard deviations of each predicted position at times ``tau`` [s],
        sqrt(sigma_pos^2 + (tau sigma_vel)^2), at most ``cap`` [m]: (K, T). ``plan``: with
        the DWA's sigma_vel (``plan_sigma_vel``) instead of the rows'."""
        tau = np.asarray(tau, float)
        r = self.rows
        sv = self.plan_sigma_vel[:, None] if plan and self.plan_sigma_vel is not None \
            else r[:, 6:7]
        return np.minimum(sigmas * np.sqrt(r[:, 5:6] ** 2 + (tau[None] * sv) ** 2), cap)


def predict_paths(rows: np.ndarray, static_distance, dt: float, steps: int,
                  bounce_margin: float = 0.1,
                  each_other: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Centres (K, steps + 1, 2) [m] of discs ``rows`` (K, >= 5: x, y, vx, vy, radius) at
    times k * dt [s], each keeping its velocity and bouncing off the static obstacles as the
    simulated discs do: a move along one axis that would bring the centre nearer than the
    radius to an obstacle (``static_distance(points (N, 2)) -> (N,)`` [m], None: nothing to
    bounce off) is not made and that axis' velocity is reversed; a disc that already touches
    one moves freely. With ``each_other`` the discs also bounce off one another
    (``core.motion.collide_discs``). Returns the centres and the extra margin
    (K, steps + 1): 0 before a disc's first predicted bounce, ``bounce_margin`` [m] from it
    on."""
    rows = np.asarray(rows, float).reshape(-1, N_COLUMNS)
    k = len(rows)
    pos, vel, rad = rows[:, :2].copy(), rows[:, 2:4].copy(), rows[:, 4]
    out = np.empty((k, steps + 1, 2))
    spread = np.zeros((k, steps + 1))
    out[:, 0] = pos
    bounced = np.zeros(k, bool)
    for s in range(1, steps + 1):
        if static_distance is None or not k:
            pos = pos + vel * dt
        else:
            tx, ty = pos.copy(), pos.copy()
            tx[:, 0] += vel[:, 0] * dt
            ty[:, 1] += vel[:, 1] * dt
            d = np.asarray(static_distance(np.concatenate((pos, tx, ty))), float)
            free = d[:k] >= rad
            for axis, trial, da in ((0, tx, d[k:2 * k]), (1, ty, d[2 * k:])):
                hit = (da < rad) & free
                pos[~hit, axis] = trial[~hit, axis]
                vel[hit, axis] *= -1.0
                bounced |= hit
        if each_other and k > 1:
            discs = np.column_stack((pos, rad, vel))
            collide_discs(discs, out[:, s - 1])
            bounced |= (discs[:, 3:5] != vel).any(axis=1)
            pos, vel = discs[:, :2], discs[:, 3:5]
        out[:, s] = pos
        spread[:, s] = np.where(bounced, bounce_margin, 0.0)
    return out, spread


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
    centres, spread = moving.centres(tau)
    margin = moving.margins(tau, moving.margin_sigmas, moving.max_margin, plan=True) + spread
    for c, r, m in zip(centres, moving.rows[:, 4], margin):
        d = np.hypot(trajs[..., 0] - c[:, 0], trajs[..., 1] - c[:, 1])
        out = np.minimum(out, np.where(live, d - (r + r_sum + m), np.inf))
    return out


def reach_standing(moving: MovingObstacles | None, xy: np.ndarray, r_sum: float,
                   dt: float) -> np.ndarray:
    """(K,) bool: the discs whose predicted centre comes within their reach (radius +
    ``r_sum`` + the DWA's margin) of a robot standing at ``xy`` during ``guard_horizon`` [s],
    sampled every ``dt`` [s]: waiting where it is does not let such a disc pass."""
    if moving is None or not len(moving):
        return np.zeros(0, dtype=bool)
    tau = np.arange(int(math.ceil(moving.guard_horizon / dt - 1e-9)) + 1) * dt
    centres, spread = moving.centres(tau)
    reach = (moving.rows[:, 4:5] + r_sum + spread
             + moving.margins(tau, moving.margin_sigmas, moving.max_margin, plan=True))
    d = np.hypot(centres[..., 0] - xy[0], centres[..., 1] - xy[1])
    return (d <= reach).any(axis=1)


def track_points(moving: MovingObstacles | None, t: int, dt: float, r_sum: float) -> np.ndarray:
    """(K, t, 3): each moving disc's predicted centre at times k * dt [s], k < t, and its
    reach (radius + ``r_sum`` + margin) [m], -1 beyond the horizon; the compiled check's
    input (K = 0 without moving obstacles)."""
    if moving is None or not len(moving):
        return np.zeros((0, t, 3))
    tau = np.arange(t) * dt
    rows = moving.rows
    out = np.empty((len(rows), t, 3))
    if moving.paths is None:
        out[..., 0] = rows[:, 0:1] + rows[:, 2:3] * tau
        out[..., 1] = rows[:, 1:2] + rows[:, 3:4] * tau
        spread = 0.0
    else:
        centres, spread = moving.centres(tau)
        out[..., :2] = centres
    margin = moving.margins(tau, moving.margin_sigmas, moving.max_margin, plan=True) + spread
    out[..., 2] = np.where(tau <= moving.horizon + 1e-9, rows[:, 4:5] + r_sum + margin, -1.0)
    return out
