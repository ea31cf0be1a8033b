"""Exact distance from points to a grid's occupied cells, shared by the simulated world and the
tracker's bounce model, so that a tracked disc bounces off the map where a simulated one does.

``square_distance`` measures to the occupied cell squares themselves (not to their centres), by
rings of cells around each point's cell until no nearer square can remain; ``map_distance``
adds the map's edge as a wall and works in the world frame.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .grid import GridMap


@numba.njit(cache=True)
def square_distance(occ, res, pts):  # pragma: no cover - compiled
    """Exact distance [m] from map-frame points (N, 2) to the nearest occupied cell square of
    ``occ`` (H, W) bool at ``res`` [m]: rings of cells around each point's cell, outward,
    until no nearer square can remain; inf when nothing is occupied."""
    h, w = occ.shape
    out = np.full(pts.shape[0], np.inf)
    if not occ.any():
        return out
    half = 0.5 * res
    for n in range(pts.shape[0]):
        px, py = pts[n, 0], pts[n, 1]
        ci, cj = int(math.floor(px / res)), int(math.floor(py / res))
        best = np.inf
        k = 0
        while (k - 1) * res < best:          # a ring-k square is >= (k - 1) * res away
            for dj in range(-k, k + 1):
                j = cj + dj
                if j < 0 or j >= h:
                    continue
                edge_row = dj == -k or dj == k
                di = -k
                while di <= k:
                    i = ci + di
                    if 0 <= i < w and occ[j, i]:
                        dx = max(abs(px - (i + 0.5) * res) - half, 0.0)
                        dy = max(abs(py - (j + 0.5) * res) - half, 0.0)
                        d = math.sqrt(dx * dx + dy * dy)
                        if d < best:
                            best = d
                    di += 1 if (edge_row or k == 0) else 2 * k
            if ci - k < 0 and ci + k >= w and cj - k < 0 and cj + k >= h:
                break                        # this ring already enclosed the whole map
            k += 1
        out[n] = best
    return out


def map_distance(grid: GridMap, occ: np.ndarray, points: np.ndarray,
                 edges: bool = True) -> np.ndarray:
    """Exact distance [m] from world points (N, 2) to the occupied cell squares ``occ`` (H, W)
    of ``grid`` and, with ``edges``, to the map's edge (then 0 off the map)."""
    p = np.ascontiguousarray(grid.to_map_frame(np.asarray(points, float).reshape(-1, 2)))
    out = square_distance(occ, grid.resolution, p)
    if edges:
        w, h = grid.size_m
        edge = np.minimum(np.minimum(p[:, 0], w - p[:, 0]), np.minimum(p[:, 1], h - p[:, 1]))
        out = np.minimum(out, np.maximum(edge, 0.0))
    return out
