"""Traditional A* (Section 2.1, eq. 1-2) and the adaptive-weight A* (Section 2.2.1, eq. 3-5).

The search runs on a blocked mask (True = the robot centre may not be there), 8-connected:
a straight step costs one cell, a diagonal step sqrt(2) cells (times the resolution [m]).
Without corner cutting (the default) a diagonal step also needs both orthogonal neighbours
free, so a path never squeezes between two diagonally touching obstacles.

Choices, with the paper's step numbers (Section 2.1):
- g(n) is the accumulated path cost from the start, h(n) the heuristic to the goal:
  Euclidean (eq. 2, the paper's) or octile (an option; exact on an empty 8-connected grid).
- Traditional: f = g + h (eq. 1). Adaptive: f = g + tau * h with tau = h / g (eq. 3-4), i.e.
  f = (g^2 + h^2) / g (eq. 5). At the start g = 0, so g is floored at one straight cell step.
- Closed nodes are never reopened (step 5); an open node gets a new parent when the new g is
  lower. The search stops when the goal is taken from the open list (the classical form of
  step 6, which keeps the traditional search optimal), or when the open list is empty: at most
  one full search of the reachable cells, never a hang.

The loop is compiled with numba (``cache=True``: compiled once per machine, then loaded from
the cache). It works in cell units over flat int32 indices of a padded grid (a one-cell
blocked border, so no bounds checks) with a binary heap of (f, index) pairs written here and
lazy deletion of stale entries. The scalar functions below are the documented reference for
each equation; the search calls exactly these (numba inlines them).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from numba import njit
import numpy as np

from ..errors import ConfigError, NoPathError
from .algorithms import ALGORITHMS, HEURISTICS, JPS_ALGORITHMS

SQRT2 = math.sqrt(2.0)


@njit(cache=True)
def euclidean_heuristic(dx: float, dy: float) -> float:
    """Eq. 2: h(n) = sqrt((x_goal - x_n)^2 + (y_goal - y_n)^2) for offsets (dx, dy) [cells
    or m]."""
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def octile_heuristic(dx: float, dy: float) -> float:
    """Octile distance: the shortest 8-connected path length on an empty grid (not in the
    paper)."""
    ax = abs(dx)
    ay = abs(dy)
    return max(ax, ay) + (SQRT2 - 1.0) * min(ax, ay)


@njit(cache=True)
def traditional_cost(g: float, h: float) -> float:
    """Eq. 1: f(n) = g(n) + h(n)."""
    return g + h


@njit(cache=True)
def adaptive_weight(g: float, h: float, g_min: float = 1.0) -> float:
    """Eq. 4: tau = h(n) / g(n), with g floored at ``g_min`` (one cell step) at the start."""
    return h / max(g, g_min)


@njit(cache=True)
def adaptive_cost(g: float, h: float, g_min: float = 1.0) -> float:
    """Eq. 3/5: f(n) = g + tau * h = (g^2 + h^2) / g, with g floored at ``g_min`` as in eq. 4.

    The floor only replaces g in the weight: f = g + (h / max(g, g_min)) * h.
    """
    return g + adaptive_weight(g, h, g_min) * h


@njit(cache=True)
def _heap_push(heap, size, f, idx):
    """Insert (f, idx) at slot ``size`` of the binary min-heap ``heap`` (capacity > size).

    The heap is one float64 array of pairs: heap[2k] = f, heap[2k + 1] = cell index (exact as
    a float below 2**53), so that a sift step touches one cache line.
    """
    pos = size
    while pos > 0:
        parent = (pos - 1) >> 1
        if heap[2 * parent] <= f:
            break
        heap[2 * pos] = heap[2 * parent]
        heap[2 * pos + 1] = heap[2 * parent + 1]
        pos = parent
    heap[2 * pos] = f
    heap[2 * pos + 1] = idx


@njit(cache=True)
def _heap_pop(heap, size):
    """Remove and return the cell index with the smallest f from ``heap[:2 * size]`` (size > 0)."""
    top = np.int64(heap[1])
    size -= 1
    f = heap[2 * size]
    idx = heap[2 * size + 1]
    pos = 0
    while True:
        child = 2 * pos + 1
        if child >= size:
            break
        if child + 1 < size and heap[2 * child + 2] < heap[2 * child]:
            child += 1
        if heap[2 * child] >= f:
            break
        heap[2 * pos] = heap[2 * child]
        heap[2 * pos + 1] = heap[2 * child + 1]
        pos = child
    heap[2 * pos] = f
    heap[2 * pos + 1] = idx
    return top


@njit(cache=True, nogil=True)
def _search(blocked_pad, width_pad, start, goal, adaptive, octile, corner_cutting):
    """Run one search on the flat padded mask; return (parent int32 array, expanded,
    generated, g_goal [cells]).

    ``generated`` counts the pushes on the open list, ``g_goal`` is -1 when the goal is
    unreachable. ``parent[start] == start``.
    """
    n = blocked_pad.shape[0]
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int32)
    done = blocked_pad.copy()  # 1 = blocked or closed: one test per neighbour
    offsets = np.array([1, -1, width_pad, -width_pad,
                        width_pad + 1, width_pad - 1, -width_pad + 1, -width_pad - 1],
                       dtype=np.int64)
    # (x, y) parts of each step; a diagonal step (k >= 4) must not cut cur + x or cur + y * W
    off_x = np.array([1, -1, 0, 0, 1, -1, 1, -1], dtype=np.int64)
    off_y = np.array([0, 0, 1, -1, 1, 1, -1, -1], dtype=np.int64)
    gx = goal % width_pad
    gy = goal // width_pad
    cap = 4096
    heap = np.empty(2 * cap, dtype=np.float64)
    g[start] = 0.0
    parent[start] = start
    _heap_push(heap, 0, 0.0, start)
    size = 1
    expanded = 0
    generated = 1
    while size > 0:
        cur = _heap_pop(heap, size)
        size -= 1
        if done[cur]:
            continue  # stale entry (lazy deletion)
        done[cur] = 1
        expanded += 1
        if cur == goal:
            return parent, expanded, generated, g[goal]
        gc = g[cur]
        cx = gx - cur % width_pad
        cy = gy - cur // width_pad
        for k in range(8):
            nb = cur + offsets[k]
            if done[nb]:
                continue
            if k >= 4:
                if not corner_cutting and (blocked_pad[cur + off_x[k]]
                                           or blocked_pad[cur + off_y[k] * width_pad]):
                    continue
                ng = gc + SQRT2
            else:
                ng = gc + 1.0
            if ng < g[nb]:
                g[nb] = ng
                parent[nb] = cur
                dx = float(cx - off_x[k])
                dy = float(cy - off_y[k])
                h = octile_heuristic(dx, dy) if octile else euclidean_heuristic(dx, dy)
                f = adaptive_cost(ng, h, 1.0) if adaptive else traditional_cost(ng, h)
                if size == cap:  # grow the heap
                    bigger = np.empty(4 * cap, dtype=np.float64)
                    bigger[:2 * cap] = heap
                    heap = bigger
                    cap *= 2
                _heap_push(heap, size, f, nb)
                size += 1
                generated += 1
    return parent, expanded, generated, -1.0


@njit(cache=True, nogil=True)
def _trace(parent, start, goal, width_pad):
    """Cells (N, 2) as (col, row) of the unpadded grid from start to goal, following parents."""
    count = 1
    cur = goal
    while cur != start and count <= parent.shape[0]:
        cur = parent[cur]
        count += 1
    out = np.empty((count, 2), dtype=np.int64)
    cur = goal
    for k in range(count - 1, -1, -1):
        out[k, 0] = cur % width_pad - 1
        out[k, 1] = cur // width_pad - 1
        cur = parent[cur]
    return out


@dataclass(frozen=True)
class SearchResult:
    """One search: ``cells`` (N, 2) int (col, row) start to goal, ``expanded`` nodes closed,
    ``cost_m`` the path cost g(goal) [m], ``generated`` the pushes on the open list (for the
    jump point searches: jump points generated)."""

    cells: np.ndarray
    expanded: int
    cost_m: float
    generated: int = 0


def pad_blocked(blocked: np.ndarray) -> np.ndarray:
    """(H + 2, W + 2) uint8 copy of a blocked mask with a blocked one-cell border."""
    blocked = np.asarray(blocked, dtype=bool)
    if blocked.ndim != 2 or blocked.size == 0:
        raise ConfigError(f'blocked mask must be a non-empty 2-D array, got shape {blocked.shape}')
    return np.pad(blocked, 1, constant_values=True).astype(np.uint8)


def _landmark_table(landmarks, flat: np.ndarray, width_pad: int,
                    corner_cutting: bool) -> np.ndarray:
    """The distance table of ``landmarks`` (built for ``flat`` when None; no landmark, the
    octile distance alone, when none can be built)."""
    from .landmarks import build_landmarks
    if landmarks is None:
        landmarks = build_landmarks(flat, width_pad, corner_cutting)
        if landmarks is None:
            return np.empty((flat.shape[0], 0), dtype=np.uint16)
    if landmarks.table.shape[0] != flat.shape[0] or landmarks.width_pad != width_pad:
        raise ConfigError(f'landmarks for a grid {landmarks.width_pad - 2} cells wide '
                          f'({landmarks.table.shape[0]} padded cells) do not fit this grid')
    if landmarks.corner_cutting != corner_cutting:
        raise ConfigError(f'landmarks built with corner_cutting={landmarks.corner_cutting} '
                          f'used with corner_cutting={corner_cutting}')
    return landmarks.table


_WARM = False


def warm_up() -> None:
    """Load (or, on a new machine, compile) the numba search once per process.

    Called before the search is timed, so ``search_time_s`` never includes the one-off cost
    (about 0.4 s to load the cache; several seconds to compile it the first time).
    """
    global _WARM
    if not _WARM:
        tiny = np.zeros((2, 2), dtype=bool)
        for algorithm in ALGORITHMS:
            for heuristic in HEURISTICS:
                astar_search(tiny, (0, 0), (1, 1), algorithm=algorithm, heuristic=heuristic)
        _WARM = True


def astar_search(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int], *,
                 algorithm: str = 'astar', heuristic: str = 'euclidean',
                 corner_cutting: bool = False, resolution: float = 1.0,
                 padded: np.ndarray | None = None, landmarks=None) -> SearchResult:
    """Search ``blocked`` (H, W) bool from cell ``start`` to ``goal`` (col, row).

    ``algorithm`` 'astar' (eq. 1), 'adaptive' (eq. 5), their jump point searches 'jps'
    (optimal, as 'astar') and 'adaptive_jps' (see :mod:`.jps`), or 'alt' (optimal, A* with
    landmark distances, see :mod:`.alt`; it ignores ``heuristic``: its bound already holds
    the octile distance); ``heuristic`` 'euclidean' (eq. 2) or 'octile'. ``padded`` may pass
    ``pad_blocked(blocked)`` to skip the copy on repeated calls. ``landmarks`` (for 'alt')
    passes :func:`.landmarks.build_landmarks` of this mask or of one blocking no more cells;
    without them 'alt' builds them for this call (seconds on a big map).
    Raises NoPathError when the goal is unreachable (after one full search), ConfigError on
    bad options or endpoints that are blocked or off the grid.
    """
    if algorithm not in ALGORITHMS:
        raise ConfigError(f'algorithm must be one of {ALGORITHMS}, got {algorithm!r}')
    if heuristic not in HEURISTICS:
        raise ConfigError(f'heuristic must be one of {HEURISTICS}, got {heuristic!r}')
    if not (np.isfinite(resolution) and resolution > 0):
        raise ConfigError(f'resolution must be a positive number of metres, got {resolution!r}')
    blocked = np.asarray(blocked, dtype=bool)
    if padded is None:
        padded = pad_blocked(blocked)
    elif padded.shape != (blocked.shape[0] + 2, blocked.shape[1] + 2):
        raise ConfigError(f'padded mask shape {padded.shape} does not fit the grid '
                          f'{blocked.shape}')
    height, width = blocked.shape
    for name, (i, j) in (('start', start), ('goal', goal)):
        if not (0 <= i < width and 0 <= j < height):
            raise ConfigError(f'{name} cell {(i, j)} is outside the {width}x{height} grid')
        if blocked[j, i]:
            raise ConfigError(f'{name} cell {(i, j)} is blocked')
    width_pad = width + 2
    s = (int(start[1]) + 1) * width_pad + int(start[0]) + 1
    t = (int(goal[1]) + 1) * width_pad + int(goal[0]) + 1
    flat = padded.reshape(-1)
    if flat.dtype != np.uint8 or not flat.flags.c_contiguous:
        flat = np.ascontiguousarray(flat, dtype=np.uint8)
    if algorithm == 'alt':
        from .alt import alt_search
        table = _landmark_table(landmarks, flat, width_pad, bool(corner_cutting))
        cells, expanded, generated, g_goal = alt_search(flat, width_pad, s, t, table,
                                                        corner_cutting=bool(corner_cutting))
    elif algorithm in JPS_ALGORITHMS:
        from .jps import jump_point_search
        cells, expanded, generated, g_goal = jump_point_search(
            flat, width_pad, s, t, adaptive=algorithm == 'adaptive_jps',
            octile=heuristic == 'octile', corner_cutting=bool(corner_cutting))
    else:
        parent, expanded, generated, g_goal = _search(
            flat, np.int64(width_pad), np.int64(s), np.int64(t), algorithm == 'adaptive',
            heuristic == 'octile', bool(corner_cutting))
    if g_goal < 0.0:
        raise NoPathError(f'no path from cell {tuple(start)} to cell {tuple(goal)} '
                          f'({expanded} cells searched)')
    if algorithm not in (*JPS_ALGORITHMS, 'alt'):
        cells = _trace(parent, np.int64(s), np.int64(t), np.int64(width_pad))
    return SearchResult(cells=cells, expanded=int(expanded), cost_m=float(g_goal) * resolution,
                        generated=int(generated))
