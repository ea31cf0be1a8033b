"""The fast optimal search for big maps: A* with the ALT heuristic (:mod:`.landmarks`).

Same graph and step costs as the traditional A* (:mod:`.astar`), f = g + h (eq. 1) with
h = max(octile, landmark bounds): consistent, so the path has the traditional A*'s optimal
length. Differences from :func:`.astar._search`, all for speed on big maps:

- the heuristic: the landmark bounds are exact distances on most of a far pair's route, so the
  search closes few nodes off the optimal paths;
- ties on f go to the larger g (deeper nodes first), so of the many equal-length grid paths
  one is followed to the goal instead of all being opened;
- a per-thread workspace reused from plan to plan, 6 bytes a cell: nothing of the grid's
  size is allocated or cleared per plan except once every 127 plans (the state array).

Workspace: a uint8 state holding a search generation (seen / closed in this search), the
parent as a direction uint8, written when the node is closed, and g as float32. The exact g
(float64) and the direction travel in the heap entries; the float32 g only spares pushes
that are certainly no better (the new g exceeds it by more than its rounding). Any other
arrival is pushed, and the first entry of a node taken from the heap is its best one (lazy
deletion), so the search is the exact A* with float64 costs.
"""
from __future__ import annotations

import math
import threading

from numba import njit
import numpy as np

from .astar import octile_heuristic, traditional_cost
from .landmarks import UNREACHED

SQRT2 = math.sqrt(2.0)
TIE = 1e-9  # [cells] f values closer than this are ties (distinct path costs differ more)
MAX_GENERATION = 127
G32_MARGIN = 1.0 + 2.0 ** -21  # a float32 g is within a factor 1 +- 2**-24 of the exact g


@njit(cache=True, inline='always')
def _before(fa, ga, fb, gb):
    """Heap order: smaller f first; on a tie the larger g."""
    if fa < fb - TIE:
        return True
    if fa > fb + TIE:
        return False
    return ga > gb


@njit(cache=True)
def _push(heap, size, f, g, idx):
    """Insert (f, g, idx) at slot ``size`` of the min-heap of triples ``heap``."""
    pos = size
    while pos > 0:
        up = (pos - 1) >> 1
        if not _before(f, g, heap[3 * up], heap[3 * up + 1]):
            break
        heap[3 * pos] = heap[3 * up]
        heap[3 * pos + 1] = heap[3 * up + 1]
        heap[3 * pos + 2] = heap[3 * up + 2]
        pos = up
    heap[3 * pos] = f
    heap[3 * pos + 1] = g
    heap[3 * pos + 2] = idx


@njit(cache=True)
def _pop(heap, size):
    """Remove the first triple of ``heap[:3 * size]`` (size > 0); return its (g, idx)."""
    top_g = heap[1]
    top = np.int64(heap[2])
    size -= 1
    f = heap[3 * size]
    g = heap[3 * size + 1]
    idx = heap[3 * size + 2]
    pos = 0
    while True:
        child = 2 * pos + 1
        if child >= size:
            break
        if child + 1 < size and _before(heap[3 * child + 3], heap[3 * child + 4],
                                        heap[3 * child], heap[3 * child + 1]):
            child += 1
        if not _before(heap[3 * child], heap[3 * child + 1], f, g):
            break
        heap[3 * pos] = heap[3 * child]
        heap[3 * pos + 1] = heap[3 * child + 1]
        heap[3 * pos + 2] = heap[3 * child + 2]
        pos = child
    heap[3 * pos] = f
    heap[3 * pos + 1] = g
    heap[3 * pos + 2] = idx
    return top_g, top


@njit(cache=True, inline='always')
def alt_heuristic(table, n, goal_row, gx, gy, width):
    """max(octile, |d(L, goal) - d(L, n)| over the landmarks L) for flat cell ``n``
    (``goal_row`` is the goal's table row)."""
    h = octile_heuristic(float(gx - n % width), float(gy - n // width))
    for c in range(0, table.shape[1], 2):
        a_n = table[n, c]
        a_g = goal_row[c]
        if a_n == UNREACHED or a_g == UNREACHED:
            continue
        d = (np.int64(a_g) - np.int64(a_n)) \
            + (np.int64(goal_row[c + 1]) - np.int64(table[n, c + 1])) * SQRT2
        d = abs(d)
        if d > h:
            h = d
    return h


@njit(cache=True, nogil=True)
def _alt(blk, width, start, goal, corner_cutting, table, g32, direction, state, generation):
    """One search on the flat padded mask; the workspace (g32, direction, state) is valid
    where ``state`` holds ``2 * generation`` (seen) or ``2 * generation + 1`` (closed).

    Returns (cells (N, 2) col/row of the unpadded grid or empty, expanded, generated,
    g_goal [cells] or -1)."""
    seen = np.uint8(2 * generation)
    closed = np.uint8(2 * generation + 1)
    offsets = np.array([1, -1, width, -width,
                        width + 1, width - 1, -width + 1, -width - 1], dtype=np.int64)
    off_x = np.array([1, -1, 0, 0, 1, -1, 1, -1], dtype=np.int64)
    off_y = np.array([0, 0, 1, -1, 1, 1, -1, -1], dtype=np.int64)
    gx = goal % width
    gy = goal // width
    goal_row = table[goal].copy()
    cap = 4096
    heap = np.empty(3 * cap, dtype=np.float64)
    g32[start] = 0.0
    state[start] = seen
    _push(heap, 0, 0.0, 0.0, 8 * start)     # entry index: 8 * cell + arrival direction
    size = 1
    expanded = 0
    generated = 1
    g_goal = -1.0
    while size > 0:
        gc, entry = _pop(heap, size)
        size -= 1
        cur = entry >> 3
        if state[cur] == closed:
            continue  # a worse entry of a closed node (lazy deletion)
        state[cur] = closed
        direction[cur] = entry & 7
        expanded += 1
        if cur == goal:
            g_goal = gc
            break
        for k in range(8):
            nb = cur + offsets[k]
            if blk[nb]:
                continue
            st = state[nb]
            if st == closed:
                continue
            if k >= 4:
                if not corner_cutting and (blk[cur + off_x[k]] or blk[cur + off_y[k] * width]):
                    continue
                ng = gc + SQRT2
            else:
                ng = gc + 1.0
            if st == seen:
                if ng >= g32[nb] * G32_MARGIN:
                    continue               # certainly no better than an entry already pushed
                if ng < g32[nb]:
                    g32[nb] = ng
            else:
                g32[nb] = ng
                state[nb] = seen
            f = traditional_cost(ng, alt_heuristic(table, nb, goal_row, gx, gy, width))
            if size == cap:
                bigger = np.empty(6 * cap, dtype=np.float64)
                bigger[:3 * cap] = heap
                heap = bigger
                cap *= 2
            _push(heap, size, f, ng, 8 * nb + k)
            size += 1
            generated += 1
    if g_goal < 0.0:
        return np.empty((0, 2), dtype=np.int64), expanded, generated, -1.0
    count = 1
    cur = goal
    while cur != start:
        cur -= offsets[direction[cur]]
        count += 1
    cells = np.empty((count, 2), dtype=np.int64)
    cur = goal
    for pos in range(count - 1, -1, -1):
        cells[pos, 0] = cur % width - 1
        cells[pos, 1] = cur // width - 1
        if pos:
            cur -= offsets[direction[cur]]
    return cells, expanded, generated, g_goal


class _Workspace(threading.local):
    """Per-thread search arrays for one padded grid size, and the generation counter."""

    size = 0
    generation = MAX_GENERATION
    arrays: tuple = ()

    def next(self, n: int) -> tuple:
        if self.size != n:
            self.arrays = ()
            self.arrays = (np.empty(n, dtype=np.float32), np.zeros(n, dtype=np.uint8),
                           np.zeros(n, dtype=np.uint8))
            self.size = n
            self.generation = 0
        self.generation += 1
        if self.generation > MAX_GENERATION:
            self.arrays[2].fill(0)
            self.generation = 1
        return (*self.arrays, self.generation)


_WORKSPACE = _Workspace()


def release_workspace() -> None:
    """Free this thread's search arrays (they are rebuilt on the next search)."""
    _WORKSPACE.arrays = ()
    _WORKSPACE.size = 0


def alt_search(flat: np.ndarray, width_pad: int, start: int, goal: int, table: np.ndarray, *,
               corner_cutting: bool) -> tuple[np.ndarray, int, int, float]:
    """ALT A* on the flat padded uint8 mask ``flat`` between flat indices ``start`` and
    ``goal`` with the landmark ``table`` of this mask or of one blocking no more cells.

    Returns (cells (N, 2) col/row, expanded, generated, g_goal [cells], -1 when unreachable).
    """
    g32, direction, state, generation = _WORKSPACE.next(flat.shape[0])
    cells, expanded, generated, cost = _alt(
        flat, np.int64(width_pad), np.int64(start), np.int64(goal), bool(corner_cutting),
        table, g32, direction, state, np.int64(generation))
    return cells, int(expanded), int(generated), float(cost)
