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

With ``--scaling`` it runs the scaling benchmark instead: square maps of ``--sizes`` cells a
side (default 500 1000 2000 4000), seeded random 20 % obstacles and office-like maps (rooms,
doors, corridors, desks), ``--pairs`` random start/goal pairs each (default 100; maps above
2000 x 2000 get ``--big-pairs``, default 10, because tcod takes seconds a plan there) plus the
far-corner pair, every algorithm of ours against tcod's C A* on the same mask and pairs, corner
cutting allowed (tcod's graph), ``--heuristic`` (default octile) for ours. Times are the search
with path extraction (ours: ``astar_search`` on a padded mask built once per map; tcod:
``get_path``). Memory: the process peak RSS after each map. ``--plot FILE`` writes time
against cells (log-log).

``alt`` gets its landmark tables built once per map before the pairs are timed (the build
time is printed beside its rows). ``--memory`` instead runs, for each map and algorithm, a
fresh process that builds the map (and the tables) and plans the far-corner pair twice, and
prints its peak RSS. ``--from-json`` prints and plots the rows of earlier ``--json`` runs.

Usage: python scripts/bench_planners.py [--repeats N] [--json FILE]
       python scripts/bench_planners.py --scaling [--sizes N ...] [--pairs P] [--big-pairs P]
           [--maps random office] [--algorithms A ...] [--plot FILE] [--json FILE]
       python scripts/bench_planners.py --scaling --memory [--sizes N ...] [--algorithms A ...]
       python scripts/bench_planners.py --scaling --from-json FILE ... [--plot FILE]
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from fusion_nav.bench import (  # noqa: E402
    PAPER_REDUCTIONS,
    SCALING_ALGORITHMS,
    format_table1,
    reductions,
    table1,
)
from fusion_nav.cli.args import StrictParser, count  # noqa: E402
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
             f'{"ratio":>6s} {"ratio call":>10s} {"ratio min":>9s} {"len ours":>9s} '
             f'{"len tcod":>9s}']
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


def _peak_rss_mb() -> float:
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def scaling_run(kind: str, size: int, pairs: int, algorithms, heuristic: str,
                seed: int = 0) -> list[dict]:
    """One map of the scaling benchmark: rows per algorithm (and tcod), random pairs and the
    far-corner pair, medians and ratios to tcod in the same run."""
    import tcod.path

    from fusion_nav.bench import far_corner_pair, office_blocked, random_blocked, random_pairs
    from fusion_nav.core.planning.astar import astar_search, pad_blocked, warm_up
    from fusion_nav.core.planning.landmarks import build_landmarks
    warm_up()
    blocked = random_blocked(size, 0.2, seed) if kind == 'random' else office_blocked(size, seed)
    blocked.setflags(write=False)
    padded = pad_blocked(blocked)
    landmarks = None
    if 'alt' in algorithms:                  # once per map, as plan_path caches them
        landmarks = build_landmarks(padded.reshape(-1), size + 2, True)
    cases = random_pairs(blocked, pairs, seed)
    corner = far_corner_pair(blocked)
    astar_c = tcod.path.AStar(np.ascontiguousarray((~blocked).T.astype(np.int8)),
                              diagonal=math.sqrt(2.0))
    out = []
    for label, todo in (('random pairs', cases), ('far corner', [corner])):
        times = {a: [] for a in (*algorithms, 'tcod')}
        nodes = {a: [] for a in algorithms}
        lengths = {a: [] for a in (*algorithms, 'tcod')}
        for (s, g) in todo:
            t0 = time.perf_counter()
            path = astar_c.get_path(s[0], s[1], g[0], g[1])
            times['tcod'].append(time.perf_counter() - t0)
            lengths['tcod'].append(cells_length(np.array([s, *path])) if path else math.inf)
            for a in algorithms:
                t0 = time.perf_counter()
                res = astar_search(blocked, s, g, algorithm=a, heuristic=heuristic,
                                   corner_cutting=True, padded=padded, landmarks=landmarks)
                times[a].append(time.perf_counter() - t0)
                nodes[a].append((res.expanded, res.generated))
                lengths[a].append(res.cost_m)
        tcod_ms = float(np.median(times['tcod']) * 1e3)
        for a in (*algorithms, 'tcod'):
            t = np.array(times[a]) * 1e3
            row = {'map': kind, 'size': size, 'cells': size * size, 'pairs': label,
                   'count': len(todo), 'algorithm': a, 'median_ms': float(np.median(t)),
                   'p90_ms': float(np.percentile(t, 90)), 'max_ms': float(t.max()),
                   'ratio_to_tcod': float(np.median(t)) / tcod_ms,
                   'median_pair_ratio': float(np.median(t / (np.array(times['tcod']) * 1e3))),
                   'blocked_fraction': float(blocked.mean())}
            if a != 'tcod':
                e = np.array(nodes[a])
                row['median_expanded'] = int(np.median(e[:, 0]))
                row['median_generated'] = int(np.median(e[:, 1]))
                excess = np.array(lengths[a]) - np.array(lengths['tcod'])
                row['mean_length_excess_pct'] = float(
                    100.0 * np.mean(excess / np.maximum(np.array(lengths['tcod']), 1.0)))
                row['lengths_equal_tcod'] = bool(np.all(np.abs(excess) <= 1e-6 * size + 1e-6))
            if a == 'alt' and landmarks is not None:
                row['prepare_s'] = landmarks.build_s
                row['landmarks'] = len(landmarks.cells)
                row['table_mb'] = landmarks.nbytes / 2 ** 20
            out.append(row)
    for row in out:
        row['peak_rss_mb'] = _peak_rss_mb()
    return out


def _rss_mb() -> float:
    """The process's resident memory now [MiB] (Linux)."""
    with open('/proc/self/statm') as f:
        return int(f.read().split()[1]) * os.sysconf('SC_PAGE_SIZE') / 2 ** 20


def memory_child(kind: str, size: int, algorithm: str, heuristic: str) -> dict:
    """In a fresh process: build the map (and the tables for 'alt'), then plan the far-corner
    pair twice; the process's peak RSS, its RSS before the first plan and the times."""
    from fusion_nav.bench import far_corner_pair, office_blocked, random_blocked
    from fusion_nav.core.planning.astar import astar_search, pad_blocked, warm_up
    from fusion_nav.core.planning.landmarks import build_landmarks
    warm_up()
    base = _rss_mb()
    blocked = random_blocked(size, 0.2, 0) if kind == 'random' else office_blocked(size, 0)
    start, goal = far_corner_pair(blocked)
    padded = pad_blocked(blocked)
    landmarks, build_s = None, 0.0
    if algorithm == 'alt':
        landmarks = build_landmarks(padded.reshape(-1), size + 2, True)
        build_s = landmarks.build_s
    before = _rss_mb()
    times = []
    for _ in range(2):
        t0 = time.perf_counter()
        res = astar_search(blocked, start, goal, algorithm=algorithm, heuristic=heuristic,
                           corner_cutting=True, padded=padded, landmarks=landmarks)
        times.append(time.perf_counter() - t0)
    return {'map': kind, 'size': size, 'algorithm': algorithm, 'baseline_rss_mb': base,
            'rss_before_plan_mb': before, 'rss_after_plan_mb': _rss_mb(),
            'peak_rss_mb': _peak_rss_mb(), 'first_plan_ms': 1e3 * times[0],
            'second_plan_ms': 1e3 * times[1], 'prepare_s': build_s,
            'expanded': res.expanded, 'generated': res.generated}


def memory_run(kinds, sizes, algorithms, heuristic: str) -> list[dict]:
    """``memory_child`` for each map and algorithm, each in its own process."""
    import subprocess
    rows = []
    for size in sizes:
        for kind in kinds:
            for a in algorithms:
                code = (f'import json, sys; sys.path.insert(0, {str(ROOT / "scripts")!r}); '
                        f'import bench_planners as b; '
                        f'print(json.dumps(b.memory_child({kind!r}, {size}, {a!r}, '
                        f'{heuristic!r})))')
                out = subprocess.run([sys.executable, '-c', code], capture_output=True,
                                     text=True, env=os.environ.copy(), timeout=1800)
                if out.returncode != 0:
                    rows.append({'map': kind, 'size': size, 'algorithm': a,
                                 'error': out.stderr.strip().splitlines()[-1:]})
                    continue
                row = json.loads(out.stdout.strip().splitlines()[-1])
                rows.append(row)
                print(f'{kind:7s} {size:5d} {a:13s} peak RSS {row["peak_rss_mb"]:6.0f} MB '
                      f'(before the plan {row["rss_before_plan_mb"]:5.0f}, after '
                      f'{row["rss_after_plan_mb"]:5.0f}, imports {row["baseline_rss_mb"]:4.0f}) '
                      f'plans {row["first_plan_ms"]:8.1f} / {row["second_plan_ms"]:7.1f} ms  '
                      f'tables {row["prepare_s"]:5.1f} s', flush=True)
    return rows


def format_scaling(rows: list[dict]) -> str:
    lines = ['Scaling (corner cutting allowed as tcod does; ours: search + path extraction)',
             f'{"map":7s} {"size":>5s} {"pairs":13s} {"algorithm":13s} {"median ms":>10s} '
             f'{"p90 ms":>9s} {"/tcod":>6s} {"expanded":>9s} {"generated":>9s} '
             f'{"len +%":>7s} {"RSS MB":>7s}']
    for r in rows:
        lines.append(f'{r["map"]:7s} {r["size"]:5d} {r["pairs"]:13s} {r["algorithm"]:13s} '
                     f'{r["median_ms"]:10.2f} {r["p90_ms"]:9.2f} {r["ratio_to_tcod"]:6.3f} '
                     f'{r.get("median_expanded", 0):9d} {r.get("median_generated", 0):9d} '
                     f'{r.get("mean_length_excess_pct", 0.0):7.2f} {r["peak_rss_mb"]:7.0f}'
                     + (f'  ({r["landmarks"]} landmarks, {r["table_mb"]:.0f} MB, built in '
                        f'{r["prepare_s"]:.1f} s)' if 'prepare_s' in r else ''))
    return '\n'.join(lines)


def plot_scaling(rows: list[dict], path: str):
    """Median time against cells (log-log), one panel per map kind: random pairs solid, the
    far-corner pair dashed, one colour per algorithm, a legend in each panel; written to
    ``path`` and returned (a matplotlib Figure)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(12, 5), sharey=True)
    names = list(dict.fromkeys(r['algorithm'] for r in rows))
    colours = {a: f'C{k}' for k, a in enumerate(names)}
    for ax, kind in zip(axes, ('random', 'office')):
        for pairs, style in (('random pairs', 'o-'), ('far corner', 's--')):
            sel = [r for r in rows if r['map'] == kind and r['pairs'] == pairs]
            for a in names:
                pts = sorted((r['cells'], r['median_ms']) for r in sel if r['algorithm'] == a)
                if pts:
                    ax.loglog(*zip(*pts), style, color=colours[a],
                              label=a if pairs == 'random pairs' else None)
        ax.set_title(f'{kind} maps: median of random pairs (solid), far corners (dashed)')
        ax.set_xlabel('cells')
        ax.grid(True, which='both', alpha=0.3)
    axes[0].set_ylabel('search + path extraction [ms]')
    for ax in axes:                          # each panel names the searches it draws
        if ax.get_legend_handles_labels()[1]:
            ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return fig


def scaling_main(args) -> int:
    from fusion_nav.progress import progress
    if args.from_json:                       # merge earlier runs: one table and one figure
        rows = [r for f in args.from_json for r in json.loads(Path(f).read_text())['scaling']]
        print(format_scaling(rows))
        if args.plot:
            plot_scaling(rows, args.plot)
            print(f'\nwrote {args.plot}')
        return 0
    if args.memory:
        rows = memory_run(args.maps, args.sizes, args.algorithms, args.heuristic)
        if args.json:
            Path(args.json).write_text(json.dumps({'memory': rows, 'versions': versions()},
                                                  indent=2) + '\n')
            print(f'wrote {args.json}')
        return 0
    rows = []
    bar = progress(total=len(args.sizes) * len(args.maps), desc='scaling', unit='map')
    for size in args.sizes:
        for kind in args.maps:
            bar.update()
            pairs = args.pairs if size <= 2000 else min(args.pairs, args.big_pairs)
            rows += scaling_run(kind, size, pairs, args.algorithms, args.heuristic)
            print(format_scaling([r for r in rows if r['size'] == size and r['map'] == kind]
                                 ).split('\n', 2)[-1], flush=True)
    bar.close()
    print()
    print(format_scaling(rows))
    if args.plot:
        plot_scaling(rows, args.plot)
        print(f'\nwrote {args.plot}')
    if args.json:
        Path(args.json).write_text(json.dumps({'scaling': rows, 'versions': versions()},
                                              indent=2) + '\n')
        print(f'wrote {args.json}')
    return 0


def versions() -> dict:
    import platform

    import numba
    import tcod
    return {'python': platform.python_version(), 'numpy': np.__version__,
            'numba': numba.__version__, 'tcod': tcod.__version__, 'machine': platform.machine(),
            'cpus': os.cpu_count()}


def main(argv: list[str] | None = None) -> int:
    parser = StrictParser(prog='bench_planners.py',
                          description='Table 1 and the tcod speed comparison.')
    parser.add_argument('--repeats', type=count(1, 10000, 'timed runs per measurement'),
                        default=50,
                        help='timed runs per measurement (Table 1 uses 10x as many; default 50)')
    parser.add_argument('--json', metavar='FILE', help='write every number to FILE')
    parser.add_argument('--map', default=str(ROOT / 'maps' / 'paper_30x30.yaml'),
                        help='Table 1 map (default maps/paper_30x30.yaml)')
    parser.add_argument('--scaling', action='store_true',
                        help='run the scaling benchmark (map sizes, random and office maps)')
    parser.add_argument('--sizes', type=count(8, 10000, 'cells a side of a generated map'),
                        nargs='+', default=[500, 1000, 2000, 4000])
    parser.add_argument('--pairs', type=count(1, 100000, 'random pairs per map'), default=100,
                        help='random pairs per map')
    parser.add_argument('--big-pairs', type=count(1, 100000, 'random pairs per map'), default=10,
                        help='random pairs per map above 2000 x 2000 (default 10)')
    parser.add_argument('--maps', nargs='+', choices=('random', 'office'),
                        default=['random', 'office'])
    parser.add_argument('--algorithms', nargs='+', default=list(SCALING_ALGORITHMS),
                        choices=SCALING_ALGORITHMS)
    parser.add_argument('--from-json', nargs='+', metavar='FILE',
                        help='--scaling: print and plot the rows of earlier --json runs')
    parser.add_argument('--memory', action='store_true',
                        help='--scaling: peak memory of one far-corner plan per map and '
                             'algorithm, each in a fresh process')
    parser.add_argument('--heuristic', choices=('euclidean', 'octile'), default='octile',
                        help='heuristic of our searches in --scaling (default octile)')
    parser.add_argument('--plot', metavar='FILE.png', help='--scaling: time against cells')
    args = parser.parse_args(argv)
    if args.scaling:
        return scaling_main(args)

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
        print(f'\nfresh process: import fusion_nav.core {first["import_s"]:.2f} s, '
              f'first plan_path call {first["first_call_ms"]:.0f} ms (of which "search" '
              f'{first["first_search_time_ms"]:.0f} ms: loading the numba cache), '
              f'second call {first["second_call_ms"]:.1f} ms')
    if args.json:
        out = {'table1': {'map': args.map, 'rows': rows, 'reductions_pct': reductions(rows),
                          'paper_reductions_pct': PAPER_REDUCTIONS},
               'tcod': tcod_rows, 'first_call': first,
               'versions': versions(),
               'random_grid': {'size': RANDOM_SIZE, 'density': RANDOM_DENSITY,
                               'seed': RANDOM_SEED}}
        Path(args.json).write_text(json.dumps(out, indent=2) + '\n')
        print(f'\nwrote {args.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
