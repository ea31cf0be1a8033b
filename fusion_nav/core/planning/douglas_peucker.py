"""Collision-safe Douglas-Peucker pruning of a grid path (Section 2.2.2, steps 1-6).

Steps of the paper: (1) a threshold ``d_threshold`` [m]; (2) join the first and the last
point of a stretch; (3) find the point farthest from that chord, ``d_max``; (4) if
``d_max < d_threshold`` the chord replaces the stretch; (5) otherwise split at that point and
repeat (2) on both halves; (6) until every stretch is done.

Made collision-safe: a chord that would replace removed points is accepted only if every grid
cell it crosses is free on the (inflated) blocked mask; otherwise the stretch is split at its
farthest point as well. A chord between two neighbouring path points replaces nothing and is
always kept, so the result follows the input wherever no free shortcut exists.

Distances are taken to the chord as a segment (equal to the paper's distance to the line when
the foot of the perpendicular falls inside the chord; larger otherwise, so a path that doubles
back beyond its end point is not flattened away).

``GridCollision`` holds the supercover line traversal used here and by the B-spline smoother.
"""
from __future__ import annotations

import math

from numba import njit
import numpy as np

from ..errors import ConfigError
from ..maps.grid import GridMap


@njit(cache=True)
def _cell_blocked(blocked, i, j):
    if i < 0 or j < 0 or j >= blocked.shape[0] or i >= blocked.shape[1]:
        return True
    return blocked[j, i]


@njit(cache=True)
def _segment_free(blocked, x0, y0, x1, y1, corner_cutting):
    """True when every cell the segment (x0, y0)-(x1, y1) [cell units] touches is free.

    Supercover traversal (Amanatides-Woo DDA): where the segment passes exactly through a
    cell corner, both cells beside the corner count as crossed unless ``corner_cutting``.
    """
    i = int(math.floor(x0))
    j = int(math.floor(y0))
    ie = int(math.floor(x1))
    je = int(math.floor(y1))
    if _cell_blocked(blocked, i, j) or _cell_blocked(blocked, ie, je):
        return False
    dx = x1 - x0
    dy = y1 - y0
    si = 1 if dx > 0 else -1
    sj = 1 if dy > 0 else -1
    tdx = abs(1.0 / dx) if dx != 0.0 else np.inf
    tdy = abs(1.0 / dy) if dy != 0.0 else np.inf
    tx = ((i + 1 - x0) if dx > 0 else (x0 - i)) * tdx if dx != 0.0 else np.inf
    ty = ((j + 1 - y0) if dy > 0 else (y0 - j)) * tdy if dy != 0.0 else np.inf
    eps = 1e-9
    for _ in range(abs(ie - i) + abs(je - j) + 2):
        if i == ie and j == je:
            return True
        if min(tx, ty) > 1.0 + eps:
            break
        if abs(tx - ty) <= eps:
            if not corner_cutting and (_cell_blocked(blocked, i + si, j)
                                       or _cell_blocked(blocked, i, j + sj)):
                return False
            i += si
            j += sj
            tx += tdx
            ty += tdy
        elif tx < ty:
            i += si
            tx += tdx
        else:
            j += sj
            ty += tdy
        if _cell_blocked(blocked, i, j):
            return False
    return True


@njit(cache=True)
def _segment_clear(blocked, x0, y0, x1, y1, corner_cutting, half):
    """Like :func:`_segment_free` for an axis-aligned square of half-size ``half`` (< 0.5)
    [cells] swept along the segment: the centre line and the four corner lines must be free.

    Complete because the square is smaller than a cell: a cell meeting the swept hexagon
    either meets one of its boundary lines or end squares (whose corners lie on the corner
    lines), or contains the whole hexagon and so the centre line.
    """
    if not _segment_free(blocked, x0, y0, x1, y1, corner_cutting):
        return False
    if half <= 0.0:
        return True
    for sx in (-half, half):
        for sy in (-half, half):
            if not _segment_free(blocked, x0 + sx, y0 + sy, x1 + sx, y1 + sy, corner_cutting):
                return False
    return True


@njit(cache=True)
def _segments_free(blocked, pts, corner_cutting, half):
    """Free flag of each segment pts[k]-pts[k + 1] (cell units)."""
    out = np.empty(max(pts.shape[0] - 1, 0), dtype=np.bool_)
    for k in range(pts.shape[0] - 1):
        out[k] = _segment_clear(blocked, pts[k, 0], pts[k, 1], pts[k + 1, 0], pts[k + 1, 1],
                                corner_cutting, half)
    return out


class GridCollision:
    """Line-of-sight checks of world segments [m] against a blocked mask of ``grid``.

    ``corner_cutting`` lets a segment pass exactly through the corner between two blocked
    cells, as the search does with the same option. ``clearance`` [cells, 0..0.5] sweeps a
    square of that half-size along each segment: with 0.5 (what the planner uses) a path
    keeps at least half a cell from every blocked cell, as the grid path through cell
    centres does, which matters on coarse maps where the inflation is less than a cell.
    """

    def __init__(self, grid: GridMap, blocked: np.ndarray, corner_cutting: bool = False,
                 clearance: float = 0.0) -> None:
        blocked = np.asarray(blocked)
        if blocked.shape != grid.data.shape or blocked.dtype != bool:
            raise ConfigError(f'blocked mask must be bool of shape {grid.data.shape}, '
                              f'got {blocked.dtype} {blocked.shape}')
        if not (np.isfinite(clearance) and 0.0 <= clearance <= 0.5):
            raise ConfigError(f'clearance must lie in [0, 0.5] cells, got {clearance!r}')
        self.grid = grid
        self.blocked = np.ascontiguousarray(blocked)
        self.corner_cutting = bool(corner_cutting)
        # just under the half-size so that touching a blocked cell's side is not a hit
        self.half = max(float(clearance) - 1e-6, 0.0)

    def to_cells(self, xy) -> np.ndarray:
        """World points (N, 2) [m] to continuous cell coordinates (cell (i, j) spans [i, i+1))."""
        local = self.grid.to_map_frame(np.asarray(xy, dtype=float).reshape(-1, 2))
        return np.ascontiguousarray(local / self.grid.resolution)

    def segment_free(self, p, q) -> bool:
        """True when the straight segment p-q [m] crosses only free cells (with the clearance)."""
        c = self.to_cells([p, q])
        return bool(_segment_clear(self.blocked, c[0, 0], c[0, 1], c[1, 0], c[1, 1],
                                   self.corner_cutting, self.half))

    def segments_free(self, path) -> np.ndarray:
        """(N - 1,) bool: whether each segment of the polyline ``path`` (N, 2) [m] is free."""
        return _segments_free(self.blocked, self.to_cells(path), self.corner_cutting, self.half)

    def path_free(self, path) -> bool:
        """True when the whole polyline (and, for a single point, its cell) is free."""
        c = self.to_cells(path)
        if len(c) == 1:
            return bool(_segment_clear(self.blocked, c[0, 0], c[0, 1], c[0, 0], c[0, 1],
                                       self.corner_cutting, self.half))
        return bool(_segments_free(self.blocked, c, self.corner_cutting, self.half).all())


def point_segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance [m] of each of ``points`` (N, 2) to the segment a-b (step 3 of Section 2.2.2)."""
    ab = b - a
    denom = float(ab @ ab)
    rel = points - a
    if denom == 0.0:
        return np.hypot(rel[:, 0], rel[:, 1])
    t = np.clip(rel @ ab / denom, 0.0, 1.0)
    foot = rel - t[:, None] * ab
    return np.hypot(foot[:, 0], foot[:, 1])


def douglas_peucker_indices(points, d_threshold: float,
                            collision: GridCollision | None = None) -> np.ndarray:
    """Sorted indices of the points kept by Douglas-Peucker (steps 1-6), first and last included.

    With ``collision`` a chord is accepted only if it is free (see module docstring).
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or not np.isfinite(pts).all():
        raise ConfigError(f'points must be a finite (N, 2) array, got shape {pts.shape}')
    if not (np.isfinite(d_threshold) and d_threshold >= 0.0):
        raise ConfigError(f'd_threshold must be a finite distance >= 0 [m], got {d_threshold!r}')
    n = len(pts)
    if n <= 2:
        return np.arange(n)
    keep = np.zeros(n, dtype=bool)
    keep[[0, n - 1]] = True
    stack = [(0, n - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        dist = point_segment_distance(pts[a + 1:b], pts[a], pts[b])
        k = a + 1 + int(np.argmax(dist))
        if dist[k - a - 1] < d_threshold and (collision is None
                                              or collision.segment_free(pts[a], pts[b])):
            continue  # step 4: the chord represents the stretch
        keep[k] = True  # step 5 (or the chord is blocked): split at the farthest point
        stack.append((a, k))
        stack.append((k, b))
    return np.flatnonzero(keep)


def douglas_peucker(points, d_threshold: float,
                    collision: GridCollision | None = None) -> np.ndarray:
    """The key points (K, 2) of ``points`` (N, 2) kept by :func:`douglas_peucker_indices`."""
    pts = np.asarray(points, dtype=float)
    return pts[douglas_peucker_indices(pts, d_threshold, collision)]
