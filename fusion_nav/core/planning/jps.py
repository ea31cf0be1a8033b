"""Jump Point Search (Harabor & Grastien 2011) on the 8-connected grid of :mod:`.astar`.

Same graph as the traditional A*: straight steps cost 1 cell, diagonal steps sqrt(2); without
corner cutting a diagonal step needs both orthogonal neighbours free. JPS expands only *jump
points*: from a node it scans straight or diagonal lines (``_jump``) and stops at the goal or
at a cell with a *forced neighbour*, a neighbour that no path of equal length avoiding the
cell reaches. Every other cell on the line has a symmetric path of the same length, so it is
never put on the open list. With an admissible heuristic (Euclidean or octile) the path has
the optimal length of A* (tested against Dijkstra and the MovingAI optimal lengths).

Pruning rules, for an arrival at cell x along direction d = (dx, dy):

- straight d, no corner cutting: neighbour x + d, and for each side s (perpendicular unit
  step) with x + s free and x - d + s blocked, the forced x + s and x + d + s;
- straight d, corner cutting: x + d, and x + d + s where x + s is blocked and x + d + s free;
- diagonal d, no corner cutting: x + (dx, 0), x + (0, dy), x + d (no forced neighbours: the
  two orthogonal cells beside the step are free, so every other neighbour is reached at least
  as cheaply around x);
- diagonal d, corner cutting: the three above, plus x + (-dx, dy) when x - (dx, 0) is
  blocked and x + (dx, -dy) when x - (0, dy) is blocked.

A diagonal scan stops at a cell from which one of its two straight scans finds a jump point.

Priorities: ``adaptive=False`` is f = g + h (eq. 1, :func:`.astar.traditional_cost`);
``adaptive=True`` applies the paper's adaptive weight over jump-point successors, f = g + (h/g) h
(eq. 5, :func:`.astar.adaptive_cost`), which is not optimal, as the adaptive A* is not.

Each node keeps the set of directions still to scan (``pending``, one bit per direction) and
those already scanned (``scanned``). A new arrival at a node adds the directions its pruning
rule asks for and not yet scanned; a closed node is put back on the open list for those only
(its g and parent stay), so no direction any arrival needs is ever skipped: the search stays
complete whatever the priority, and exact ties between arrivals cannot prune an optimal path.

Memory: the per-cell arrays (g float64, parent int32, two uint8 direction sets: 14 bytes a
cell of the padded grid) live in a workspace reused from one search to the next on a grid of
the same size (one per thread); a search resets only the cells it touched, so a plan costs
time in proportion to the jump points it generates, not to the map size.
"""
from __future__ import annotations

import math
import threading

from numba import njit
import numpy as np

from .astar import (
    _heap_pop,
    _heap_push,
    adaptive_cost,
    euclidean_heuristic,
    octile_heuristic,
    traditional_cost,
)

SQRT2 = math.sqrt(2.0)
ALL_DIRECTIONS = 0xFF
TIE_EPS = 1e-9  # [cells]: arrivals whose g differ by less are ties


@njit(cache=True, inline='always')
def _dir_index(dx, dy):
    """Index 0..7 of the unit step (dx, dy), in the order of ``_DX`` / ``_DY`` below."""
    if dy == 0:
        return 0 if dx > 0 else 1
    if dx == 0:
        return 2 if dy > 0 else 3
    if dy > 0:
        return 4 if dx > 0 else 5
    return 6 if dx > 0 else 7


_DX = np.array([1, -1, 0, 0, 1, -1, 1, -1], dtype=np.int64)
_DY = np.array([0, 0, 1, -1, 1, 1, -1, -1], dtype=np.int64)


@njit(cache=True, inline='always')
def _straight_forced(blk, x, step, side, corner_cutting):
    """True when cell ``x``, entered along the straight ``step``, has a forced neighbour on
    ``side``."""
    if corner_cutting:
        return blk[x + side] != 0 and blk[x + step + side] == 0
    return blk[x + side] == 0 and blk[x - step + side] != 0


@njit(cache=True)
def _jump_straight(blk, x, step, side, goal, corner_cutting):
    """Scan from ``x`` along the straight ``step`` (flat offset); ``side`` is a perpendicular
    unit offset. Return (jump point or -1, cells moved)."""
    c = x
    k = 0
    while True:
        c += step
        if blk[c] != 0:
            return -1, k
        k += 1
        if c == goal:
            return c, k
        if _straight_forced(blk, c, step, side, corner_cutting) \
                or _straight_forced(blk, c, step, -side, corner_cutting):
            return c, k


@njit(cache=True)
def _jump_diagonal(blk, x, sx, sy, goal, corner_cutting):
    """Scan from ``x`` along the diagonal ``sx + sy`` (flat offsets of its two components).
    Return (jump point or -1, diagonal steps moved)."""
    c = x
    k = 0
    while True:
        nxt = c + sx + sy
        if blk[nxt] != 0:
            return -1, k
        if not corner_cutting and (blk[c + sx] != 0 or blk[c + sy] != 0):
            return -1, k
        c = nxt
        k += 1
        if c == goal:
            return c, k
        if corner_cutting and ((blk[c - sx] != 0 and blk[c - sx + sy] == 0)
                               or (blk[c - sy] != 0 and blk[c + sx - sy] == 0)):
            return c, k
        if _jump_straight(blk, c, sx, sy, goal, corner_cutting)[0] >= 0 \
                or _jump_straight(blk, c, sy, sx, goal, corner_cutting)[0] >= 0:
            return c, k


@njit(cache=True)
def _successor_directions(blk, width, x, k_in, corner_cutting):
    """Bit set of the directions to scan from ``x`` after arriving along direction ``k_in``."""
    dx = _DX[k_in]
    dy = _DY[k_in]
    if dx != 0 and dy != 0:
        out = (1 << _dir_index(dx, 0)) | (1 << _dir_index(0, dy)) | (1 << k_in)
        if corner_cutting:
            if blk[x - dx] != 0:
                out |= 1 << _dir_index(-dx, dy)
            if blk[x - dy * width] != 0:
                out |= 1 << _dir_index(dx, -dy)
        return out
    out = 1 << k_in
    step = dx + dy * width
    for sgn in (1, -1):
        ex = sgn * dy  # the side (ex, ey) is perpendicular to (dx, dy)
        ey = sgn * dx
        side = ex + ey * width
        if _straight_forced(blk, x, step, side, corner_cutting):
            out |= 1 << _dir_index(dx + ex, dy + ey)
            if not corner_cutting:
                out |= 1 << _dir_index(ex, ey)
    return out


@njit(cache=True, nogil=True)
def _jps(blk, width, start, goal, adaptive, octile, corner_cutting, g, parent, pending,
         scanned):
    """One search on the flat padded mask ``blk``, with the workspace arrays g (inf),
    parent (-1), pending and scanned (0) as a previous search left them.

    Return (cells (N, 2) col/row of the unpadded grid or an empty array, expanded,
    generated, g_goal [cells] or -1). The workspace is restored before returning.
    """
    gx = goal % width
    gy = goal // width
    cap = 1024
    heap = np.empty(2 * cap, dtype=np.float64)
    touched = np.empty(cap, dtype=np.int64)
    n_touched = 1
    touched[0] = start
    g[start] = 0.0
    parent[start] = start
    pending[start] = ALL_DIRECTIONS
    _heap_push(heap, 0, 0.0, start)
    size = 1
    expanded = 0
    generated = 1
    found = False
    while size > 0:
        cur = _heap_pop(heap, size)
        size -= 1
        dirs = pending[cur]
        if dirs == 0:
            continue  # stale entry
        pending[cur] = 0
        scanned[cur] |= dirs
        expanded += 1
        if cur == goal:
            found = True
            break
        gc = g[cur]
        for k in range(8):
            if not (dirs >> k) & 1:
                continue
            sx = _DX[k]
            sy = _DY[k] * width
            if sx != 0 and sy != 0:
                jp, steps = _jump_diagonal(blk, cur, sx, sy, goal, corner_cutting)
                cost = steps * SQRT2
            else:
                side = width if sx != 0 else 1
                jp, steps = _jump_straight(blk, cur, sx + sy, side, goal, corner_cutting)
                cost = float(steps)
            if jp < 0:
                continue
            new_dirs = _successor_directions(blk, width, jp, k, corner_cutting)
            ng = gc + cost
            fresh = parent[jp] < 0
            if fresh:
                if n_touched == touched.shape[0]:
                    bigger = np.empty(2 * n_touched, dtype=np.int64)
                    bigger[:n_touched] = touched
                    touched = bigger
                touched[n_touched] = jp
                n_touched += 1
            if scanned[jp] == 0 and (fresh or ng < g[jp] - TIE_EPS):
                g[jp] = ng
                parent[jp] = cur
                pending[jp] |= new_dirs
            else:
                add = new_dirs & ~scanned[jp] & ~pending[jp]
                if add == 0:
                    continue
                pending[jp] |= add
            gj = g[jp]
            dx = float(gx - jp % width)
            dy = float(gy - jp // width)
            h = octile_heuristic(dx, dy) if octile else euclidean_heuristic(dx, dy)
            f = adaptive_cost(gj, h, 1.0) if adaptive else traditional_cost(gj, h)
            if size == cap:
                bigger_heap = np.empty(4 * cap, dtype=np.float64)
                bigger_heap[:2 * cap] = heap
                heap = bigger_heap
                cap *= 2
            _heap_push(heap, size, f, jp)
            size += 1
            generated += 1

    cost_goal = g[goal] if found else -1.0
    if found:
        count = 1
        cur = goal
        while cur != start:
            p = parent[cur]
            count += max(abs(cur % width - p % width), abs(cur // width - p // width))
            cur = p
        cells = np.empty((count, 2), dtype=np.int64)
        pos = count - 1
        cur = goal
        cells[pos, 0] = cur % width - 1
        cells[pos, 1] = cur // width - 1
        while cur != start:
            p = parent[cur]
            cx = cur % width
            cy = cur // width
            px = p % width
            py = p // width
            ux = (px > cx) - (px < cx)
            uy = (py > cy) - (py < cy)
            for _ in range(max(abs(cx - px), abs(cy - py))):
                cx += ux
                cy += uy
                pos -= 1
                cells[pos, 0] = cx - 1
                cells[pos, 1] = cy - 1
            cur = p
    else:
        cells = np.empty((0, 2), dtype=np.int64)
    for t in range(n_touched):
        idx = touched[t]
        g[idx] = np.inf
        parent[idx] = -1
        pending[idx] = 0
        scanned[idx] = 0
    return cells, expanded, generated, cost_goal


class _Workspace(threading.local):
    """Per-thread search arrays for one padded grid size."""

    size = 0
    arrays: tuple = ()

    def get(self, n: int) -> tuple:
        if self.size != n:
            self.arrays = ()
            self.arrays = (np.full(n, np.inf), np.full(n, -1, dtype=np.int32),
                           np.zeros(n, dtype=np.uint8), np.zeros(n, dtype=np.uint8))
            self.size = n
        return self.arrays


_WORKSPACE = _Workspace()


def release_workspace() -> None:
    """Free this thread's search arrays (they are rebuilt on the next search)."""
    _WORKSPACE.arrays = ()
    _WORKSPACE.size = 0


def jump_point_search(flat: np.ndarray, width_pad: int, start: int, goal: int, *,
                      adaptive: bool, octile: bool,
                      corner_cutting: bool) -> tuple[np.ndarray, int, int, float]:
    """JPS on the flat padded uint8 mask ``flat`` between flat indices ``start`` and ``goal``.

    Returns (cells (N, 2) col/row, expanded, generated, g_goal [cells], -1 when unreachable).
    """
    g, parent, pending, scanned = _WORKSPACE.get(flat.shape[0])
    cells, expanded, generated, cost = _jps(
        flat, np.int64(width_pad), np.int64(start), np.int64(goal), bool(adaptive),
        bool(octile), bool(corner_cutting), g, parent, pending, scanned)
    return cells, int(expanded), int(generated), float(cost)
