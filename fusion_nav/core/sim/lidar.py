"""A 2D lidar ray-cast against the simulated ``World``.

The static grid is traversed cell by cell (Amanatides–Woo DDA, exact for cell-aligned walls)
and circles, boxes and moving circles are intersected analytically (ray-disc quadratic, slab
method); both are numba-compiled loops over all beams of a scan in one call. ``ray_circles``
and ``ray_boxes`` are the same intersections vectorised with numpy over beams x shapes, kept
as the reference the compiled code is tested against. Ranges follow sensor_msgs/LaserScan
(REP 117): +inf no return within ``range_max``, -inf closer than ``range_min``.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numba
import numpy as np

from ..errors import ConfigError
from .world import World


@dataclass(frozen=True)
class LidarConfig:
    """Beam layout and sensor limits: ``beams`` over ``angle_min`` + k·``angle_increment`` [rad]
    (default: a full turn), ranges in [``range_min``, ``range_max``] [m], ``rate_hz`` [Hz],
    Gaussian range noise ``noise_std`` [m] drawn from ``seed``."""

    beams: int = 360
    range_min: float = 0.15
    range_max: float = 12.0
    rate_hz: float = 10.0
    angle_min: float = -math.pi
    angle_increment: float | None = None
    noise_std: float = 0.0
    seed: int | None = 0

    def __post_init__(self) -> None:
        if not isinstance(self.beams, (int, np.integer)) or isinstance(self.beams, bool) \
                or self.beams < 1:
            raise ConfigError(f'LidarConfig.beams must be an integer >= 1, got {self.beams!r}')
        for name in ('range_min', 'range_max', 'rate_hz', 'angle_min', 'noise_std'):
            val = getattr(self, name)
            if not isinstance(val, (int, float)) or not math.isfinite(val):
                raise ConfigError(f'LidarConfig.{name} must be a finite number, got {val!r}')
        if self.range_min < 0.0:
            raise ConfigError(f'LidarConfig.range_min must be >= 0, got {self.range_min!r}')
        if not self.range_max > self.range_min:
            raise ConfigError(f'LidarConfig.range_max must exceed range_min, '
                              f'got {self.range_max!r}')
        if self.rate_hz <= 0.0:
            raise ConfigError(f'LidarConfig.rate_hz must be > 0, got {self.rate_hz!r}')
        if self.noise_std < 0.0:
            raise ConfigError(f'LidarConfig.noise_std must be >= 0, got {self.noise_std!r}')
        inc = self.angle_increment
        if inc is not None and not (isinstance(inc, (int, float)) and math.isfinite(inc)
                                    and inc > 0.0):
            raise ConfigError(f'LidarConfig.angle_increment must be a finite number > 0, '
                              f'got {inc!r}')

    @property
    def increment(self) -> float:
        """Angle between beams [rad]."""
        return (self.angle_increment if self.angle_increment is not None
                else 2.0 * math.pi / self.beams)

    @property
    def angle_max(self) -> float:
        return self.angle_min + (self.beams - 1) * self.increment

    @property
    def angles(self) -> np.ndarray:
        """Beam angles in the sensor frame (B,) [rad]."""
        return self.angle_min + np.arange(self.beams) * self.increment

    @property
    def period(self) -> float:
        """Time between scans [s]."""
        return 1.0 / self.rate_hz


@numba.njit(cache=True)
def _dda(occ, res, ox, oy, cos_a, sin_a, max_range, walls):  # pragma: no cover - compiled
    """First-hit distance [m] of rays from (ox, oy) (map frame) through the boolean grid."""
    h, w = occ.shape
    out = np.full(cos_a.shape[0], np.inf)
    x, y = ox / res, oy / res
    i0, j0 = int(math.floor(x)), int(math.floor(y))
    inside = 0 <= i0 < w and 0 <= j0 < h
    if not inside or occ[j0, i0]:
        if inside or walls:
            out[:] = 0.0
        return out
    t_limit = max_range / res
    for b in range(cos_a.shape[0]):
        dx, dy = cos_a[b], sin_a[b]
        i, j = i0, j0
        step_i = 1 if dx > 0 else -1
        step_j = 1 if dy > 0 else -1
        if dx != 0.0:
            t_dx = abs(1.0 / dx)
            t_x = ((i + 1 - x) / dx) if dx > 0 else ((x - i) / -dx)
        else:
            t_dx, t_x = np.inf, np.inf
        if dy != 0.0:
            t_dy = abs(1.0 / dy)
            t_y = ((j + 1 - y) / dy) if dy > 0 else ((y - j) / -dy)
        else:
            t_dy, t_y = np.inf, np.inf
        while True:
            if t_x < t_y:
                t = t_x
                i += step_i
                t_x += t_dx
            else:
                t = t_y
                j += step_j
                t_y += t_dy
            if t > t_limit:
                break
            if i < 0 or i >= w or j < 0 or j >= h:
                if walls:
                    out[b] = t * res
                break
            if occ[j, i]:
                out[b] = t * res
                break
    return out


def ray_circles(origin: np.ndarray, cos_a: np.ndarray, sin_a: np.ndarray,
                circles: np.ndarray) -> np.ndarray:
    """Distance [m] along each ray (B,) to the nearest disc of (C, 3); 0 from inside one."""
    if len(circles) == 0:
        return np.full(len(cos_a), np.inf)
    cx = circles[None, :, 0] - origin[0]
    cy = circles[None, :, 1] - origin[1]
    r2 = circles[None, :, 2] ** 2
    b = cos_a[:, None] * cx + sin_a[:, None] * cy             # projection of the centre
    c = cx * cx + cy * cy - r2
    disc = b * b - c
    with np.errstate(invalid='ignore'):
        t = b - np.sqrt(disc)
    t = np.where((disc >= 0.0) & (t >= 0.0), t, np.inf)
    t = np.where(c <= 0.0, 0.0, t)                            # origin inside the disc
    return t.min(axis=1)


def ray_boxes(origin: np.ndarray, cos_a: np.ndarray, sin_a: np.ndarray,
              boxes: np.ndarray) -> np.ndarray:
    """Distance [m] along each ray (B,) to the nearest box of (K, 4) (slab method)."""
    if len(boxes) == 0:
        return np.full(len(cos_a), np.inf)
    with np.errstate(divide='ignore', invalid='ignore'):
        inv_x = 1.0 / cos_a[:, None]
        inv_y = 1.0 / sin_a[:, None]
        tx1 = (boxes[None, :, 0] - origin[0]) * inv_x
        tx2 = (boxes[None, :, 2] - origin[0]) * inv_x
        ty1 = (boxes[None, :, 1] - origin[1]) * inv_y
        ty2 = (boxes[None, :, 3] - origin[1]) * inv_y
    # a ray parallel to a slab: inside it -> (-inf, inf), outside -> empty
    in_x = (origin[0] >= boxes[None, :, 0]) & (origin[0] <= boxes[None, :, 2])
    in_y = (origin[1] >= boxes[None, :, 1]) & (origin[1] <= boxes[None, :, 3])
    par_x = cos_a[:, None] == 0.0
    par_y = sin_a[:, None] == 0.0
    tx_lo = np.where(par_x, np.where(in_x, -np.inf, np.inf), np.minimum(tx1, tx2))
    tx_hi = np.where(par_x, np.where(in_x, np.inf, -np.inf), np.maximum(tx1, tx2))
    ty_lo = np.where(par_y, np.where(in_y, -np.inf, np.inf), np.minimum(ty1, ty2))
    ty_hi = np.where(par_y, np.where(in_y, np.inf, -np.inf), np.maximum(ty1, ty2))
    t_near = np.maximum(tx_lo, ty_lo)
    t_far = np.minimum(tx_hi, ty_hi)
    t = np.where((t_far >= np.maximum(t_near, 0.0)), np.maximum(t_near, 0.0), np.inf)
    return t.min(axis=1)


@numba.njit(cache=True)
def _ray_shapes(ox, oy, cos_a, sin_a, circles, boxes, out):  # pragma: no cover - compiled
    """Lower ``out`` (B,) to the first hit of each ray with discs (C, 3) and boxes (K, 4)."""
    for b in range(cos_a.shape[0]):
        dx, dy = cos_a[b], sin_a[b]
        best = out[b]
        for c in range(circles.shape[0]):
            cx, cy, r = circles[c, 0] - ox, circles[c, 1] - oy, circles[c, 2]
            cc = cx * cx + cy * cy - r * r
            if cc <= 0.0:
                best = 0.0
                break
            proj = dx * cx + dy * cy
            disc = proj * proj - cc
            if proj > 0.0 and disc >= 0.0:
                t = proj - math.sqrt(disc)
                if t < best:
                    best = t
        for k in range(boxes.shape[0]):
            lo, hi = 0.0, np.inf
            ok = True
            for axis in range(2):
                o = ox if axis == 0 else oy
                d = dx if axis == 0 else dy
                b0, b1 = boxes[k, axis], boxes[k, axis + 2]
                if d == 0.0:
                    if o < b0 or o > b1:
                        ok = False
                        break
                else:
                    t0, t1 = (b0 - o) / d, (b1 - o) / d
                    if t0 > t1:
                        t0, t1 = t1, t0
                    lo, hi = max(lo, t0), min(hi, t1)
                    if lo > hi:
                        ok = False
                        break
            if ok and lo < best:
                best = lo
        out[b] = best


def cast_rays(world: World, origin_xy, angles: np.ndarray, max_range: float,
              include_moving: bool = True, extra_circles=None) -> np.ndarray:
    """Exact first-hit distance [m] of rays from ``origin_xy`` at world ``angles`` (B,) [rad]
    to anything in ``world`` and to ``extra_circles`` (K, 3) = (x, y, r) [m] (the other
    robots of a fleet); inf beyond ``max_range`` [m]."""
    o = np.asarray(origin_xy, float).reshape(2)
    angles = np.asarray(angles, float)
    cos_a, sin_a = np.cos(angles), np.sin(angles)
    g = world.grid
    ox, oy, yaw = g.origin
    dxm, dym = o[0] - ox, o[1] - oy
    if yaw != 0.0:
        c, s = math.cos(yaw), math.sin(yaw)
        dxm, dym = c * dxm + s * dym, -s * dxm + c * dym
        cg, sg = np.cos(angles - yaw), np.sin(angles - yaw)
    else:
        cg, sg = cos_a, sin_a
    r = _dda(world.occupied, g.resolution, dxm, dym, cg, sg, float(max_range),
             world.bounds_are_walls)
    circles = world.circle_array
    if include_moving and len(world.moving):
        circles = np.vstack([circles, world.moving[:, :3]])
    if extra_circles is not None and len(extra_circles):
        circles = np.vstack([circles, np.asarray(extra_circles, float).reshape(-1, 3)])
    if len(circles) or len(world.box_array):
        _ray_shapes(float(o[0]), float(o[1]), cos_a, sin_a, circles, world.box_array, r)
    r[r > max_range] = np.inf
    return r


class Lidar:
    """A lidar with its own seeded noise stream: ``scan(world, pose)`` -> ranges (B,) [m]."""

    def __init__(self, cfg: LidarConfig | None = None, seed: int | None = None) -> None:
        """``seed`` (if given) overrides ``cfg.seed`` for the noise stream."""
        self.cfg = cfg if cfg is not None else LidarConfig()
        if not isinstance(self.cfg, LidarConfig):
            raise ConfigError(f'lidar config must be a LidarConfig, got {type(self.cfg).__name__}')
        self.rng = np.random.default_rng(self.cfg.seed if seed is None else seed)
        self._angles = self.cfg.angles

    def scan(self, world: World, pose, others=None) -> np.ndarray:
        """Ranges [m] from the sensor at ``pose`` (x, y, yaw); +inf no return, -inf too close.
        ``others`` (K, 3): more discs (x, y, r) [m] to see (the other robots)."""
        x, y, yaw = (float(v) for v in pose)
        cfg = self.cfg
        r = cast_rays(world, (x, y), self._angles + yaw, cfg.range_max, extra_circles=others)
        if cfg.noise_std > 0.0:
            finite = np.isfinite(r)
            noise = self.rng.normal(0.0, cfg.noise_std, r.shape)
            r = np.where(finite, np.maximum(r + noise, 0.0), r)
        r[r > cfg.range_max] = np.inf
        r[r < cfg.range_min] = -np.inf
        return r
