"""Path metrics, the columns of the paper's Table 1, for (N, 2) polylines [m].

- length: sum of the segment lengths [m];
- turning angle: sum of the absolute heading changes at the interior vertices [deg];
- turning points: interior vertices where the heading changes by more than ``TURN_TOL_DEG``.

Repeated consecutive points (zero-length segments) are dropped first: they have no heading.
The tolerance (0.1 deg) only absorbs floating-point noise on collinear points and heading
changes no robot could follow; note that a smooth curve sampled at the map resolution turns
at (almost) every sample, so its turning-point count is the number of curved samples.
"""
from __future__ import annotations

import numpy as np

from ..errors import ConfigError

TURN_TOL_DEG = 0.1


def _as_path(path) -> np.ndarray:
    pts = np.asarray(path, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ConfigError(f'a path must be an (N, 2) array of points, got shape {pts.shape}')
    if not np.isfinite(pts).all():
        raise ConfigError('a path must hold finite coordinates only')
    return pts


def path_length(path) -> float:
    """Length [m] of the polyline ``path`` (N, 2); 0 for fewer than two points."""
    pts = _as_path(path)
    return float(np.hypot(*np.diff(pts, axis=0).T).sum()) if len(pts) > 1 else 0.0


def heading_changes(path) -> np.ndarray:
    """Absolute heading change [rad] at each interior vertex, in [0, pi], after dropping
    zero-length segments."""
    pts = _as_path(path)
    seg = np.diff(pts, axis=0)
    seg = seg[np.hypot(seg[:, 0], seg[:, 1]) > 1e-12]
    if len(seg) < 2:
        return np.zeros(0)
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    return np.abs((np.diff(heading) + np.pi) % (2.0 * np.pi) - np.pi)


def turning_angle_deg(path) -> float:
    """Sum of the absolute heading changes at the interior vertices [deg]."""
    return float(np.degrees(heading_changes(path).sum()))


def turning_points(path, tol_deg: float = TURN_TOL_DEG) -> int:
    """Number of interior vertices where the heading changes by more than ``tol_deg`` [deg]."""
    if not (np.isfinite(tol_deg) and tol_deg >= 0.0):
        raise ConfigError(f'tol_deg must be a finite angle >= 0, got {tol_deg!r}')
    return int((heading_changes(path) > np.radians(tol_deg)).sum())


def path_metrics(path) -> dict[str, float | int]:
    """``{'length_m', 'turning_angle_deg', 'turning_points'}`` of ``path``."""
    return {'length_m': path_length(path), 'turning_angle_deg': turning_angle_deg(path),
            'turning_points': turning_points(path)}
