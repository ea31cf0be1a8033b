"""The paper's Table 1 on the project's 30 x 30 map: rows, reductions and a printable table.

Used by ``scripts/bench_planners.py`` and ``scripts/demo.py``. Each row runs
:func:`fusion_nav.core.plan_path` with one combination of the parts (traditional or adaptive
A*, Douglas-Peucker, B-spline) and reports the paper's columns for the path that combination
produces: search time (median of repeated runs after a warm-up) [ms], searched (expanded)
nodes, length [m], turning angle [deg] and turning points.
"""
from __future__ import annotations

from pathlib import Path
import time

import numpy as np

DEFAULT_MAP = Path(__file__).resolve().parents[1] / 'maps' / 'paper_30x30.yaml'
PAPER_START = (5.0, 2.0)
PAPER_GOAL = (23.0, 25.0)

#: (name, algorithm, postprocess, smoothing, which path the columns describe)
ROWS = (
    ('traditional A* (raw)', 'astar', False, False, 'raw'),
    ('traditional A* + DP', 'astar', True, False, 'final'),
    ('adaptive A* (raw)', 'adaptive', False, False, 'raw'),
    ('adaptive A* + DP (paper)', 'adaptive', True, False, 'final'),
    ('adaptive A* + DP + B-spline', 'adaptive', True, True, 'final'),
)
BASELINE, PAPER_ROW = ROWS[0][0], ROWS[3][0]
COLUMNS = ('search_time_ms', 'nodes', 'length_m', 'turning_angle_deg', 'turning_points')

#: Table 1 of the paper (MATLAB, its own 30 x 30 map) and the reductions it reports [%].
PAPER_TABLE = {
    'traditional A*': {'search_time_ms': 2510.0, 'nodes': 369, 'length_m': 41.05,
                       'turning_angle_deg': 1065.0, 'turning_points': 15},
    'adaptive A*': {'search_time_ms': 1420.0, 'nodes': 178, 'length_m': 33.70,
                    'turning_angle_deg': 495.0, 'turning_points': 8},
}
PAPER_REDUCTIONS = {'search_time_ms': -43.4, 'nodes': -51.8, 'length_m': -17.9,
                    'turning_angle_deg': -53.5, 'turning_points': -46.7}


def _row(name, result, which, times_s, wall_s, algorithm, postprocess, smoothing) -> dict:
    raw = which == 'raw'
    return {
        'name': name, 'algorithm': algorithm, 'postprocess': postprocess, 'smoothing': smoothing,
        'search_time_ms': float(np.median(times_s) * 1e3),
        'plan_time_ms': float(np.median(wall_s) * 1e3),
        'nodes': int(result.expanded),
        'length_m': float(result.raw_length_m if raw else result.length_m),
        'turning_angle_deg': float(result.raw_turning_angle_deg if raw
                                   else result.turning_angle_deg),
        'turning_points': int(result.raw_turning_points if raw else result.turning_points),
        'path_points': int(len(result.raw_path) if raw else len(result.path)),
    }


def table1(map_path: str | Path = DEFAULT_MAP, repeats: int = 200, start=PAPER_START,
           goal=PAPER_GOAL, warmup: int = 5) -> list[dict]:
    """The Table 1 rows (dicts with :data:`COLUMNS` and more) on ``map_path``.

    Every row is planned ``warmup`` times (numba compilation, caches) and then ``repeats``
    times; times are medians. ``search_time_ms`` is the search alone (res.search_time_s),
    ``plan_time_ms`` the whole plan_path call including post-processing."""
    from fusion_nav.core import load_map, plan_path
    if repeats < 1:
        raise ValueError(f'repeats must be >= 1, got {repeats}')
    grid = load_map(map_path)
    runs = [(lambda a=algorithm, p=postprocess, s=smoothing:
             plan_path(grid, start, goal, algorithm=a, postprocess=p, smoothing=s))
            for _, algorithm, postprocess, smoothing, _ in ROWS]
    results = [None] * len(ROWS)
    for _ in range(warmup):
        results = [run() for run in runs]
    times = [[] for _ in ROWS]
    walls = [[] for _ in ROWS]
    from fusion_nav.progress import progress
    for _ in progress(range(repeats), total=repeats, desc='table 1', unit='repeat'):
        # interleaved, so that load drifts hit every row alike
        for k, run in enumerate(runs):
            t0 = time.perf_counter()
            results[k] = run()
            walls[k].append(time.perf_counter() - t0)
            times[k].append(results[k].search_time_s)
    rows = [_row(name, results[k], which, times[k], walls[k], algorithm, postprocess, smoothing)
            for k, (name, algorithm, postprocess, smoothing, which) in enumerate(ROWS)]
    return rows


def reductions(rows: list[dict], base: str = BASELINE, new: str = PAPER_ROW) -> dict:
    """Change of every column from row ``base`` to row ``new`` [%] (negative = reduction)."""
    by_name = {r['name']: r for r in rows}
    a, b = by_name[base], by_name[new]
    return {c: (100.0 * (b[c] - a[c]) / a[c] if a[c] else float('nan')) for c in COLUMNS}


def format_table1(rows: list[dict]) -> str:
    """Table 1 as text: our rows, the paper's rows, then our reductions next to the paper's."""
    head = f'{"":30s} {"search [ms]":>11s} {"nodes":>6s} {"length [m]":>10s} ' \
           f'{"turn [deg]":>10s} {"turn pts":>8s}'
    lines = ['Table 1 (start (5, 2), goal (23, 25)); times are medians of the search alone', head]
    for r in rows:
        lines.append(f'{r["name"]:30s} {r["search_time_ms"]:11.4f} {r["nodes"]:6d} '
                     f'{r["length_m"]:10.2f} {r["turning_angle_deg"]:10.1f} '
                     f'{r["turning_points"]:8d}')
    lines.append('paper (MATLAB R2022a, its own map):')
    for name, r in PAPER_TABLE.items():
        lines.append(f'  {name:28s} {r["search_time_ms"]:11.1f} {r["nodes"]:6d} '
                     f'{r["length_m"]:10.2f} {r["turning_angle_deg"]:10.1f} '
                     f'{r["turning_points"]:8d}')
    ours = reductions(rows)
    lines.append(f'change {BASELINE} -> {PAPER_ROW}:')
    lines.append(f'  {"":28s} {"ours":>8s} {"paper":>8s}')
    for c in COLUMNS:
        lines.append(f'  {c:28s} {ours[c]:+7.1f}% {PAPER_REDUCTIONS[c]:+7.1f}%')
    return '\n'.join(lines)


# --- scaling benchmark (scripts/bench_planners.py --scaling) ---------------------------------

SCALING_ALGORITHMS = ('astar', 'adaptive', 'jps', 'adaptive_jps', 'alt')


def random_blocked(size: int, density: float = 0.2, seed: int = 0) -> np.ndarray:
    """Seeded size x size mask with ``density`` of the cells blocked, the corners free
    (drawn 256 rows at a time: the same map as one draw, without a size^2 float array)."""
    rng = np.random.default_rng(seed)
    blocked = np.empty((size, size), dtype=bool)
    for r in range(0, size, 256):
        blocked[r:r + 256] = rng.random((min(256, size - r), size)) < density
    blocked[:3, :3] = blocked[-3:, -3:] = False
    return blocked


def office_blocked(size: int, seed: int = 0, room: int = 60, corridor: int = 16,
                   wall: int = 2, door: int = 10) -> np.ndarray:
    """Seeded office-like size x size mask: blocks of rooms (``room`` cells square, walls
    ``wall`` thick, one or two doors of ``door`` cells each) between corridors ``corridor``
    cells wide every three rooms, and a few desks (small boxes) in each room."""
    rng = np.random.default_rng(seed)
    blocked = np.zeros((size, size), dtype=bool)
    pitch = room + wall
    block = 3 * pitch + corridor
    for by in range(0, size, block):
        for bx in range(0, size, block):
            for ry in range(3):
                for rx in range(3):
                    x0, y0 = bx + rx * pitch, by + ry * pitch
                    x1, y1 = min(x0 + pitch + wall, size), min(y0 + pitch + wall, size)
                    if x0 >= size or y0 >= size:
                        continue
                    blocked[y0:y0 + wall, x0:x1] = True
                    blocked[y1 - wall:y1, x0:x1] = True
                    blocked[y0:y1, x0:x0 + wall] = True
                    blocked[y0:y1, x1 - wall:x1] = True
                    for _ in range(int(rng.integers(1, 3))):   # doors on random sides
                        side = int(rng.integers(4))
                        off = int(rng.integers(wall + 2, max(wall + 3, pitch - door - 2)))
                        if side == 0:
                            blocked[y0:y0 + wall, x0 + off:x0 + off + door] = False
                        elif side == 1:
                            blocked[y1 - wall:y1, x0 + off:x0 + off + door] = False
                        elif side == 2:
                            blocked[y0 + off:y0 + off + door, x0:x0 + wall] = False
                        else:
                            blocked[y0 + off:y0 + off + door, x1 - wall:x1] = False
                    for _ in range(int(rng.integers(0, 4))):   # desks
                        dx, dy = rng.integers(wall + 6, max(wall + 7, room - 14), size=2)
                        blocked[y0 + dy:y0 + dy + 6, x0 + dx:x0 + dx + 10] = True
    blocked[:3, :3] = blocked[-3:, -3:] = False
    return blocked


def random_pairs(blocked: np.ndarray, count: int, seed: int = 0,
                 corner_cutting: bool = True) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """``count`` seeded (start, goal) cell pairs (col, row) in the largest connected free
    region, so that every pair has a path."""
    from scipy import ndimage
    structure = np.ones((3, 3), bool) if corner_cutting else None
    label, _ = ndimage.label(~blocked, structure=structure)
    sizes = np.bincount(label.ravel())
    sizes[0] = 0
    cells = np.argwhere(label == int(np.argmax(sizes)))
    rng = np.random.default_rng(seed)
    pick = cells[rng.integers(len(cells), size=(count, 2))]
    return [((int(a[1]), int(a[0])), (int(b[1]), int(b[0]))) for a, b in pick]


def _nearest_to_origin(region: np.ndarray) -> tuple[int, int] | None:
    """(row, col) of a True cell of ``region`` with the smallest row + col, looked for in
    growing windows at the origin (a cell outside a k x k window has row + col >= k)."""
    h, w = region.shape
    k = 16
    while True:
        rows, cols = np.nonzero(region[:k, :k])
        if len(rows):
            best = int(np.argmin(rows + cols))
            if rows[best] + cols[best] < k or (k >= h and k >= w):
                return int(rows[best]), int(cols[best])
        elif k >= h and k >= w:
            return None
        k *= 2


def far_corner_pair(blocked: np.ndarray,
                    corner_cutting: bool = True) -> tuple[tuple[int, int], tuple[int, int]]:
    """The cells of the largest connected free region nearest to the two far corners
    (0, 0) and (W - 1, H - 1) (by rows + columns), as (col, row)."""
    from scipy import ndimage
    structure = np.ones((3, 3), bool) if corner_cutting else None
    label, _ = ndimage.label(~blocked, structure=structure)
    sizes = np.bincount(label.ravel())
    sizes[0] = 0
    region = label == int(np.argmax(sizes))
    del label
    h, w = blocked.shape
    a = _nearest_to_origin(region)
    b = _nearest_to_origin(region[::-1, ::-1])
    return (a[1], a[0]), (w - 1 - b[1], h - 1 - b[0])
