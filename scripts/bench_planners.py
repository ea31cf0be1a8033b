#!/usr/bin/env python3
"""Planner benchmark: the paper's Table 1, and our A* side by side with tcod's C A*.

Part 1 reproduces Table 1 on ``maps/paper_30x30.yaml`` (start (5, 2), goal (23, 25)); see
:mod:`fusion_nav.bench`.

Part 2 times the traditional A* against ``tcod.path.AStar`` (libtcod's C A*) on the same
8-connected graph: step costs 1 and sqrt(2) cells, diagonal steps allowed past blocked
corners (tcod's rule, our ``corner_cutting=True``), Euclidean heuristic, on

* a seeded 512 x 512 grid with 25 % random obstacles, corner to corner;
* the warehouse map (maps/warehouse.yaml) inflated by 0.3 m, start (3, 3) to goal (96, 56).

Both searches get the same blocked mask; the path lengths are compared (in cells). Times are
medians after a warm-up: ours is the search alone (``res.search_time_s``) and, separately, the
whole ``plan_path`` call without post-processing; tcod's is the ``get_path`` call (search plus
path extraction; the AStar object holding the cost array is built once outside the timing).

Usage: python scripts/bench_planners.py [--repeats N] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from fusion_nav.bench import PAPER_REDUCTIONS, format_table1, reductions, table1  # noqa: E402
from fusion_nav.core import GridMap, load_map, plan_path  # noqa: E402

RANDOM_SIZE, RANDOM_DENSITY, RANDOM_SEED = 512, 0.25, 2024
WAREHOUSE = ROOT / 'maps' / 'warehouse.yaml'
WAREHOUSE_START, WAREHOUSE_GOAL, WAREHOUSE_RADIUS = (3.0, 3.0), (96.0, 56.0), 0.3


def random_grid(size: int = RANDOM_SIZE, density: float = RANDOM_DENSITY,
                seed: int = RANDOM_SEED) -> GridMap:
    """Seeded size x size grid (1 m cells), ``density`` of the cells occupied, corners free."""
    rng = np.random.default_rng(seed)
    data = np.where(rng.random((size, size)) < density, 100, 0).astype(np.int8)
    data[:2, :2] = 0
    data[-2:, -2:] = 0
    return GridMap(data, 1.0, (0.0, 0.0, 0.0), source=f'random{size}-{density:g}-seed{seed}')


def cells_length(cells: np.ndarray) -> float:
    """Length of a cell path (N, 2) in cells (steps 1 or sqrt(2))."""
    steps = np.abs(np.diff(cells, axis=0)).sum(axis=1)
    return float(np.where(steps == 2, math.sqrt(2.0), steps).sum())


def compare_with_tcod(name: str, grid: GridMap, start_xy, goal_xy, robot_radius: float,
                      repeats: int) -> dict:
    import tcod.path
    blocked = grid.blocked_mask(robot_radius)
    (si, sj), (gi, gj) = grid.world_to_cell(np.array([start_xy, goal_xy]))
    # tcod indexes its cost array [x, y] = [column, row]; 0 = blocked, 1 = step cost
    astar_c = tcod.path.AStar(np.ascontiguousarray((~blocked).T.astype(np.int8)),
                              diagonal=math.sqrt(2.0))

    def ours():
        return plan_path(grid, start_xy, goal_xy, algorithm='astar', heuristic='euclidean',
                         corner_cutting=True, postprocess=False, robot_radius=robot_radius,
                         blocked=blocked)

    for _ in range(3):                       # warm-up: numba compilation, caches
        res = ours()
        tcod_path = astar_c.get_path(int(si), int(sj), int(gi), int(gj))
    search, call, tc = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = ours()
        call.append(time.perf_counter() - t0)
        search.append(res.search_time_s)
        t0 = time.perf_counter()
        tcod_path = astar_c.get_path(int(si), int(sj), int(gi), int(gj))
        tc.append(time.perf_counter() - t0)
    if not tcod_path:
        raise SystemExit(f'{name}: tcod found no path')
    tcod_cells = np.array([(si, sj), *tcod_path])
    tcod_len = cells_length(tcod_cells)
    ours_len = res.raw_length_m / grid.resolution
    ours_ms, call_ms, tcod_ms = (float(np.median(t) * 1e3) for t in (search, call, tc))
    return {
        'map': name, 'cells': [grid.width, grid.height], 'robot_radius_m': robot_radius,
        'blocked_fraction': float(blocked.mean()), 'start_cell': [int(si), int(sj)],
        'goal_cell': [int(gi), int(gj)], 'repeats': repeats,
        'ours_search_ms': ours_ms, 'ours_plan_path_ms': call_ms, 'tcod_ms': tcod_ms,
        'ratio_search': ours_ms / tcod_ms, 'ratio_plan_path': call_ms / tcod_ms,
        'ours_search_min_ms': float(np.min(search) * 1e3), 'tcod_min_ms': float(np.min(tc) * 1e3),
        'ratio_search_min': float(np.min(search) / np.min(tc)),
        'ours_expanded': int(res.expanded), 'ours_length_cells': ours_len,
        'tcod_length_cells': tcod_len, 'tcod_path_cells': len(tcod_cells),
        'lengths_agree': bool(abs(ours_len - tcod_len) <= 1e-6 * max(1.0, tcod_len) + 1e-3),
        'ours_minus_tcod_length_cells': ours_len - tcod_len,
    }


def format_tcod(rows: list[dict]) -> str:
    lines = ['Traditional A* vs tcod.path.AStar (libtcod C), corner cutting allowed, '
             'medians [ms]:',
             f'{"map":34s} {"ours search":>11s} {"ours call":>10s} {"tcod":>8s} '
             f'{"ratio":>6s} {"ratio call":>10s} {"ratio min":>9s} {"len ours":>9s} {"len tcod":>9s}']
    for r in rows:
        lines.append(f'{r["map"]:34s} {r["ours_search_ms"]:11.3f} {r["ours_plan_path_ms"]:10.3f} '
                     f'{r["tcod_ms"]:8.3f} {r["ratio_search"]:6.2f} {r["ratio_plan_path"]:10.2f} '
                     f'{r["ratio_search_min"]:9.2f} '
                     f'{r["ours_length_cells"]:9.3f} {r["tcod_length_cells"]:9.3f}'
                     + ('' if r['lengths_agree'] else '  (lengths differ)'))
    lines.append('ratio = median search time ours / median tcod get_path time;')
    lines.append('ratio call = our whole plan_path call (no post-processing) / tcod; '
                 'ratio min = fastest / fastest')
    return '\n'.join(lines)


FIRST_CALL_CODE = """
import json, time
t0 = time.perf_counter()
from fusion_nav.core import load_map, plan_path
t1 = time.perf_counter()
grid = load_map({map!r})
t2 = time.perf_counter()
first = plan_path(grid, (5.0, 2.0), (23.0, 25.0))
t3 = time.perf_counter()
second = plan_path(grid, (5.0, 2.0), (23.0, 25.0))
t4 = time.perf_counter()
print(json.dumps({{'import_s': t1 - t0, 'first_call_ms': (t3 - t2) * 1e3,
                  'first_search_time_ms': first.search_time_s * 1e3,
                  'second_call_ms': (t4 - t3) * 1e3}}))
"""


def first_call_cost(map_path: str) -> dict:
    """Cost of the first plan_path call in a fresh process (numba cache already on disk)."""
    import subprocess
    out = subprocess.run([sys.executable, '-c', FIRST_CALL_CODE.format(map=map_path)],
                         capture_output=True, text=True, timeout=300, env=os.environ.copy(),
                         cwd=ROOT)
    if out.returncode != 0:
        return {'error': out.stderr.strip().splitlines()[-1] if out.stderr.strip() else 'failed'}
    return json.loads(out.stdout.strip().splitlines()[-1])


def versions() -> dict:
    import platform
    import numba
    import tcod
    return {'python': platform.python_version(), 'numpy': np.__version__,
            'numba': numba.__version__, 'tcod': tcod.__version__, 'machine': platform.machine(),
            'cpus': os.cpu_count()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description='Table 1 and the tcod speed comparison.')
    parser.add_argument('--repeats', type=int, default=50,
                        help='timed runs per measurement (Table 1 uses 10x as many; default 50)')
    parser.add_argument('--json', metavar='FILE', help='write every number to FILE')
    parser.add_argument('--map', default=str(ROOT / 'maps' / 'paper_30x30.yaml'),
                        help='Table 1 map (default maps/paper_30x30.yaml)')
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f'--repeats must be >= 1, got {args.repeats}')

    rows = table1(args.map, repeats=10 * args.repeats)
    print(format_table1(rows))
    print()
    tcod_rows = [
        compare_with_tcod(f'random {RANDOM_SIZE}x{RANDOM_SIZE}, {RANDOM_DENSITY:.0%} obstacles',
                          random_grid(), (0.5, 0.5), (RANDOM_SIZE - 0.5, RANDOM_SIZE - 0.5),
                          0.0, args.repeats),
        compare_with_tcod(f'warehouse 2000x1200, r={WAREHOUSE_RADIUS} m', load_map(WAREHOUSE),
                          WAREHOUSE_START, WAREHOUSE_GOAL, WAREHOUSE_RADIUS,
                          max(3, args.repeats // 5)),
    ]
    print(format_tcod(tcod_rows))
    first = first_call_cost(args.map)
    if 'error' not in first:
        print(f'\nfresh process: import fusion_nav.core {first["import_s"]:.2f} s, first plan_path '
              f'call {first["first_call_ms"]:.0f} ms (of which "search" {first["first_search_time_ms"]:.0f} '
              f'ms: loading the numba cache), second call {first["second_call_ms"]:.1f} ms')
    if args.json:
        out = {'table1': {'map': args.map, 'rows': rows, 'reductions_pct': reductions(rows),
                          'paper_reductions_pct': PAPER_REDUCTIONS},
               'tcod': tcod_rows, 'first_call': first,
               'versions': versions(),
               'random_grid': {'size': RANDOM_SIZE, 'density': RANDOM_DENSITY, 'seed': RANDOM_SEED}}
        Path(args.json).write_text(json.dumps(out, indent=2) + '\n')
        print(f'\nwrote {args.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
