"""Landmark distances for the ALT heuristic (A*, Landmarks, Triangle inequality).

Goldberg & Harrelson (2005): with the exact distances d(L, .) from a few landmark cells L,
h_L(n) = |d(L, goal) - d(L, n)| is an admissible and consistent heuristic on an undirected
graph (triangle inequality), and so is the maximum of several of them and the octile distance.
On a cluttered map it is far tighter than the octile distance, so A* closes far fewer nodes.

Exactness: on the 8-connected grid every path cost is a + b sqrt(2) with integers a (straight
steps) and b (diagonal steps), and the shortest path's pair (a, b) is unique (sqrt(2) is
irrational). The tables keep that pair as two uint16 per landmark and cell (4 bytes), so
h_L is evaluated from integer differences, ``(a_g - a_n) + (b_g - b_n) sqrt(2)``, to float64
precision: the search keeps the optimal lengths of the traditional A*.

Validity under change: distances are computed on a mask. On any mask that blocks at least the
same cells (the static map plus sensed obstacles) a path costs at least as much and every step
is also a step of the original graph, so the tables stay admissible and consistent there: they
are built once per static map, radius and corner rule, not per plan or per scan.

Landmarks are chosen by farthest-point selection in the largest connected free region: the
first is the region's cell nearest the grid's first corner, each next one the cell farthest
from all those already chosen. Cells out of that region keep the ``UNREACHED`` marker and
contribute nothing.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import time

from numba import njit
import numpy as np

from .astar import _heap_pop, _heap_push

SQRT2 = math.sqrt(2.0)
UNREACHED = 0xFFFF
MAX_STEPS = UNREACHED - 1  # a landmark distance needs fewer straight and diagonal steps
DEFAULT_COUNT = 4
TABLE_BUDGET_BYTES = 128 * 2 ** 20  # the count is reduced on big maps to stay within this


@njit(cache=True, nogil=True)
def _distances(blk, width, source, corner_cutting, table, column, closed):
    """Dijkstra from flat index ``source`` over the flat padded mask ``blk``: write the steps
    (straight, diagonal) of every reached cell into ``table[cell, column]`` and
    ``table[cell, column + 1]`` (UNREACHED elsewhere). ``closed`` (uint8, zeros) is scratch.

    Returns (the reached cell farthest from the source, the number of cells reached, False
    when a distance needed more than MAX_STEPS steps of one kind)."""
    offsets = np.array([1, -1, width, -width,
                        width + 1, width - 1, -width + 1, -width - 1], dtype=np.int64)
    off_x = np.array([1, -1, 0, 0, 1, -1, 1, -1], dtype=np.int64)
    off_y = np.array([0, 0, 1, -1, 1, 1, -1, -1], dtype=np.int64)
    cap = 4096
    heap = np.empty(2 * cap, dtype=np.float64)
    table[source, column] = 0
    table[source, column + 1] = 0
    _heap_push(heap, 0, 0.0, source)
    size = 1
    far = source
    reached = 0
    ok = True
    while size > 0:
        cur = _heap_pop(heap, size)
        size -= 1
        if closed[cur]:
            continue
        closed[cur] = 1
        reached += 1
        far = cur
        a = np.int64(table[cur, column])
        b = np.int64(table[cur, column + 1])
        for k in range(8):
            nb = cur + offsets[k]
            if blk[nb] or closed[nb]:
                continue
            if k >= 4:
                if not corner_cutting and (blk[cur + off_x[k]] or blk[cur + off_y[k] * width]):
                    continue
                na, nbd = a, b + 1
            else:
                na, nbd = a + 1, b
            if na > MAX_STEPS or nbd > MAX_STEPS:
                ok = False
                continue
            old_a = table[nb, column]
            nd = na + nbd * SQRT2
            if old_a != UNREACHED and nd >= old_a + table[nb, column + 1] * SQRT2:
                continue
            table[nb, column] = na
            table[nb, column + 1] = nbd
            if size == cap:
                bigger = np.empty(4 * cap, dtype=np.float64)
                bigger[:2 * cap] = heap
                heap = bigger
                cap *= 2
            _heap_push(heap, size, nd, nb)
            size += 1
    return far, reached, ok


@njit(cache=True, nogil=True)
def _nearest_corner(label, wanted, width):
    """The flat index of the cell labelled ``wanted`` with the smallest row + column."""
    best = -1
    best_d = 1 << 62
    for i in range(label.shape[0]):
        if label[i] == wanted:
            d = i // width + i % width
            if d < best_d:
                best_d = d
                best = i
    return best


@njit(cache=True, nogil=True)
def _farthest(table, count):
    """The cell maximising the smallest distance to the first ``count`` landmarks (all
    reached), or -1."""
    best = -1
    best_d = -1.0
    for i in range(table.shape[0]):
        if table[i, 0] == UNREACHED:
            continue
        d = np.inf
        for j in range(count):
            v = table[i, 2 * j] + table[i, 2 * j + 1] * SQRT2
            if v < d:
                d = v
        if d > best_d:
            best_d = d
            best = i
    return best


@dataclass(frozen=True, eq=False)
class Landmarks:
    """Distance tables for one padded mask: ``table`` (n, 2k) uint16 with the straight and
    diagonal steps from landmark j in columns 2j and 2j + 1; ``cells`` the landmarks' flat
    padded indices; ``build_s`` the wall time it took to build them."""

    table: np.ndarray
    cells: tuple[int, ...]
    width_pad: int
    corner_cutting: bool
    build_s: float

    @property
    def nbytes(self) -> int:
        return int(self.table.nbytes)


def no_landmarks(cells: int, width_pad: int, corner_cutting: bool) -> Landmarks:
    """An empty table for a padded grid of ``cells`` cells: the octile distance alone."""
    table = np.empty((int(cells), 0), dtype=np.uint16)
    return Landmarks(table=table, cells=(), width_pad=int(width_pad),
                     corner_cutting=bool(corner_cutting), build_s=0.0)


def landmark_count(cells: int, count: int = DEFAULT_COUNT) -> int:
    """Landmarks kept for a padded grid of ``cells`` cells: ``count``, fewer when the tables
    would exceed TABLE_BUDGET_BYTES (4 bytes per landmark and cell), at least one."""
    return max(1, min(int(count), TABLE_BUDGET_BYTES // max(4 * int(cells), 1)))


def build_landmarks(flat: np.ndarray, width_pad: int, corner_cutting: bool,
                    count: int = DEFAULT_COUNT) -> Landmarks | None:
    """Landmark tables for the flat padded uint8 mask ``flat`` (None when no cell is free or
    a distance would not fit the tables)."""
    from scipy import ndimage
    t0 = time.perf_counter()
    n = flat.shape[0]
    k = landmark_count(n, count)
    free = flat.reshape(-1, width_pad) == 0
    structure = np.ones((3, 3), bool) if corner_cutting else None
    label, found = ndimage.label(free, structure=structure)
    if found == 0:
        return None
    sizes = np.bincount(label.ravel())
    sizes[0] = 0
    first = int(_nearest_corner(label.ravel(), int(np.argmax(sizes)), np.int64(width_pad)))
    del label
    table = np.full((n, 2 * k), UNREACHED, dtype=np.uint16)
    closed = np.zeros(n, dtype=np.uint8)
    ok = True
    cells = [int(first)]
    for j in range(k):
        table[:, 2 * j:2 * j + 2] = UNREACHED
        closed[:] = 0
        _, _, ok_j = _distances(flat, np.int64(width_pad), np.int64(cells[j]),
                                bool(corner_cutting), table, np.int64(2 * j), closed)
        ok = ok and ok_j
        if j + 1 < k:
            cells.append(int(_farthest(table, j + 1)))
    if not ok:
        return None
    table.setflags(write=False)
    return Landmarks(table=table, cells=tuple(cells), width_pad=int(width_pad),
                     corner_cutting=bool(corner_cutting), build_s=time.perf_counter() - t0)
