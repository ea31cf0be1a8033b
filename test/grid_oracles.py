"""Oracles the tests share, written without the package's code: 8-connected reachability
(breadth-first) and shortest path length (Dijkstra), a sampled segment-against-grid touch
test, and exact lidar ranges against discs and boxes."""
from __future__ import annotations

from collections import deque
import heapq
import math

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


def distances(blocked: np.ndarray, source, corner_cutting: bool = False, goal=None) -> dict:
    """Shortest 8-connected path lengths [cells] from the (col, row) cell ``source`` by a plain
    heapq Dijkstra: a diagonal step costs sqrt 2 and, without corner cutting, needs both side
    cells free. Every reachable cell -> its distance; with ``goal``, stops once the goal is
    settled (the other entries are then upper bounds)."""
    h, w = blocked.shape
    source = tuple(source)
    goal = None if goal is None else tuple(goal)
    dist = {source: 0.0}
    heap = [(0.0, source)]
    while heap:
        d, (x, y) = heapq.heappop(heap)
        if (x, y) == goal:
            return dist
        if d > dist[(x, y)]:
            continue
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                nx, ny = x + dx, y + dy
                if (dx, dy) == (0, 0) or not (0 <= nx < w and 0 <= ny < h) or blocked[ny, nx]:
                    continue
                if dx and dy and not corner_cutting and (blocked[y, nx] or blocked[ny, x]):
                    continue
                nd = d + (math.sqrt(2.0) if dx and dy else 1.0)
                if nd < dist.get((nx, ny), math.inf):
                    dist[(nx, ny)] = nd
                    heapq.heappush(heap, (nd, (nx, ny)))
    return dist


def shortest_length(blocked: np.ndarray, start, goal, corner_cutting: bool = False) -> float:
    """Shortest 8-connected path length [cells] between (col, row) cells (``distances``);
    inf when the goal is unreachable."""
    return distances(blocked, start, corner_cutting, goal).get(tuple(goal), math.inf)


def exact_ranges(origin, angles, discs, boxes=()) -> np.ndarray:
    """Exact ranges of beams at world ``angles`` from ``origin`` (x, y) against discs
    (x, y, r) and axis-aligned boxes (x0, y0, x1, y1); inf for a miss."""
    o = np.asarray(origin, float)
    d = np.stack((np.cos(angles), np.sin(angles)), axis=1)
    best = np.full(len(angles), np.inf)
    for cx, cy, r in discs:
        rel = np.array([cx, cy]) - o
        b = d @ rel
        disc = b * b - (rel @ rel - r * r)
        hit = np.where(disc >= 0.0, b - np.sqrt(np.maximum(disc, 0.0)), np.inf)
        best = np.minimum(best, np.where(hit > 0.0, hit, np.inf))
    for x0, y0, x1, y1 in boxes:
        with np.errstate(divide='ignore', invalid='ignore'):
            t1 = (np.array([x0, y0]) - o) / d
            t2 = (np.array([x1, y1]) - o) / d
        tmin = np.nanmax(np.minimum(t1, t2), axis=1)
        tmax = np.nanmin(np.maximum(t1, t2), axis=1)
        best = np.minimum(best, np.where((tmax >= tmin) & (tmin > 0.0), tmin, np.inf))
    return best
