"""Grid oracles the tests share, written without the package's code: 8-connected
reachability (breadth-first) and a sampled segment-against-grid touch test."""
from __future__ import annotations

from collections import deque

import numpy as np


def reachable(blocked: np.ndarray, start, goal, corner_cutting: bool = False) -> bool:
    """Is cell ``goal`` (col, row) reachable from ``start`` on the 8-connected grid? Without
    corner cutting a diagonal step needs both side cells free."""
    height, width = blocked.shape
    seen = np.zeros_like(blocked, dtype=bool)
    queue = deque([tuple(start)])
    seen[start[1], start[0]] = True
    while queue:
        x, y = queue.popleft()
        if (x, y) == tuple(goal):
            return True
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                nx, ny = x + dx, y + dy
                if not (0 <= nx < width and 0 <= ny < height) or seen[ny, nx] or blocked[ny, nx]:
                    continue
                if dx and dy and not corner_cutting and (blocked[y, nx] or blocked[ny, x]):
                    continue
                seen[ny, nx] = True
                queue.append((nx, ny))
    return False


def touches_blocked(blocked: np.ndarray, p, q, samples: int = 2000, half: float = 1e-6) -> bool:
    """Does segment p-q (cell units, cell (i, j) = [i, i+1) x [j, j+1)) touch a blocked or
    off-grid cell? Samples the segment densely and tests a tiny square around each sample,
    so a segment through the corner shared by two blocked diagonal cells counts as touching."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    t = np.linspace(0.0, 1.0, samples)[:, None]
    pts = p + t * (q - p)
    height, width = blocked.shape
    for ox in (-half, half):
        for oy in (-half, half):
            ij = np.floor(pts + (ox, oy)).astype(int)
            if ((ij < 0) | (ij >= (width, height))).any():
                return True
            if blocked[ij[:, 1], ij[:, 0]].any():
                return True
    return False


def first_touch(blocked: np.ndarray, grid, path_xy: np.ndarray) -> int:
    """Index of the first segment of a world polyline on ``grid`` touching a blocked cell,
    -1 if none."""
    cells = (np.asarray(path_xy) - np.asarray(grid.origin[:2])) / grid.resolution
    return next((k for k in range(len(cells) - 1)
                 if touches_blocked(blocked, cells[k], cells[k + 1])), -1)
