"""Laser scans (sensor_msgs/LaserScan fields, without ROS) to obstacle points in the world.

``scan_to_points`` keeps only real returns: inf is 'no return', NaN is dropped, and ranges
outside [range_min, range_max] are ignored (a range equal to range_max counts as no return
only when it is inf). ``grid_points`` lists the static map's occupied cells near a point, so
that a caller can add them to the scan points.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import ConfigError


def _finite(name: str, value: Any) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f'{name} must be a number, got {value!r}') from None
    if not math.isfinite(out):
        raise ConfigError(f'{name} must be finite, got {value!r}')
    return out


def _vector(name: str, value: Any, n: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigError(f'{name} must be {n} numbers, got {value!r}') from None
    if arr.shape != (n,) or not np.isfinite(arr).all():
        raise ConfigError(f'{name} must be {n} finite numbers, got {value!r}')
    return arr


def check_scan(ranges: Any, angle_min: float, angle_max: float,
               angle_increment: float) -> None:
    """ConfigError when a scan cannot be trusted: its number of ranges does not match its beam
    geometry, (angle_max - angle_min) / angle_increment + 1 beams (one beam of slack, as
    drivers round differently), or none of its ranges is a number (all NaN: REP 117's invalid
    measurement, a blind sensor; inf is 'no return' and fine)."""
    r = np.asarray(ranges, dtype=np.float64).reshape(-1)
    a0, a1 = _finite('angle_min', angle_min), _finite('angle_max', angle_max)
    da = _finite('angle_increment', angle_increment)
    if da != 0.0:
        expected = (a1 - a0) / da + 1.0
        if abs(r.size - expected) > 1.0:
            raise ConfigError(f'{r.size} ranges for a beam geometry of {expected:.0f} '
                              f'(angle_min {a0:g}, angle_max {a1:g}, angle_increment {da:g})')
    if r.size and np.isnan(r).all():
        raise ConfigError(f'all {r.size} ranges are NaN (no valid measurement)')


def scan_to_points(ranges: Any, angle_min: float, angle_increment: float, range_min: float,
                   range_max: float, pose: Any,
                   sensor_offset: Any = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Beam endpoints of a scan as world points (N, 2) [m].

    ranges (B,) [m]; beam i points at angle_min + i*angle_increment [rad] in the sensor
    frame; the sensor sits at ``sensor_offset`` (x [m], y [m], yaw [rad]) in the robot frame
    and the robot at ``pose`` (x, y, yaw) in the world. Empty, all-inf or all-NaN scans give
    an empty (0, 2) array; a ranges array that is not 1-D or bad numbers raise ConfigError.
    """
    try:
        r = np.asarray(ranges, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError('ranges must be a 1-D array of numbers') from None
    if r.ndim != 1:
        raise ConfigError(f'ranges must be 1-D, got shape {r.shape}')
    a0 = _finite('angle_min', angle_min)
    da = _finite('angle_increment', angle_increment)
    rmin = _finite('range_min', range_min)
    rmax = _finite('range_max', range_max)
    if rmin < 0.0 or rmax <= rmin:
        raise ConfigError(f'need 0 <= range_min < range_max, got {range_min!r}, {range_max!r}')
    p = _vector('pose', pose, 3)
    s = _vector('sensor_offset', sensor_offset, 3)
    if r.size == 0:
        return np.zeros((0, 2))
    with np.errstate(invalid='ignore'):
        keep = np.isfinite(r) & (r >= rmin) & (r <= rmax)
    idx = np.flatnonzero(keep)
    if idx.size == 0:
        return np.zeros((0, 2))
    rr = r[idx]
    ang = a0 + da * idx
    cy, sy = math.cos(p[2]), math.sin(p[2])
    # Sensor origin and heading in the world frame.
    ox = p[0] + cy * s[0] - sy * s[1]
    oy = p[1] + sy * s[0] + cy * s[1]
    world = ang + p[2] + s[2]
    return np.stack((ox + rr * np.cos(world), oy + rr * np.sin(world)), axis=1)


def grid_points(grid: Any, center: Any, radius: float) -> np.ndarray:
    """World centres (N, 2) [m] of the occupied cells of a GridMap within ``radius`` [m] of
    ``center`` (x, y)."""
    from ..maps.grid import OCCUPIED

    c = _vector('center', center, 2)
    rad = _finite('radius', radius)
    if rad <= 0.0:
        return np.zeros((0, 2))
    res = grid.resolution
    lo = np.floor((c - rad - np.array(grid.origin[:2])) / res).astype(int)
    hi = np.ceil((c + rad - np.array(grid.origin[:2])) / res).astype(int)
    i0, j0 = max(lo[0], 0), max(lo[1], 0)
    i1, j1 = min(hi[0] + 1, grid.width), min(hi[1] + 1, grid.height)
    if grid.origin[2] != 0.0:        # rotated map: the window above is not axis-aligned
        i0, j0, i1, j1 = 0, 0, grid.width, grid.height
    if i0 >= i1 or j0 >= j1:
        return np.zeros((0, 2))
    rows, cols = np.nonzero(grid.data[j0:j1, i0:i1] == OCCUPIED)
    if rows.size == 0:
        return np.zeros((0, 2))
    pts = np.asarray(grid.cell_to_world(np.stack((cols + i0, rows + j0), axis=1)),
                     dtype=np.float64)
    pts = pts.reshape(-1, 2)
    return pts[((pts - c) ** 2).sum(axis=1) <= rad * rad]
