#!/usr/bin/env python3
"""Reproduce the paper's simulation experiments (Section 4.1.2-4.1.3) in the simulator.

1. Table 2 / Figs 11-12: improved DWA on the two DWA maps (start (0, 0), goals (10, 8) and
   (10, 4)), alpha 0.06, beta 0.20, gamma 0.25, theta in {1, 2, 3}: time, collisions, reached.
   (a) As in the paper, the DWA alone: the global path is the straight line start -> goal
   (one key point, the goal); (b) for comparison, the same DWA following the adaptive A*
   path's key points. Obstacles are sensed by the lidar only.
2. Figs 13-14: traditional (theta 0) vs improved (theta 2) DWA on both maps, both variants:
   time and smoothness (turning angle of the track, mean |w|, RMS angular acceleration).
3. Table 4 / Fig 15: fusion (adaptive A* + improved DWA, theta 2) vs baseline (traditional
   A* + traditional DWA, theta 0) on the 30 x 30 paper map, start (5, 2), goal (23, 25), with
   1-4 random unknown 1 m squares (grid cells), several seeds per row. The obstacles come from
   ``core.sim.scenario.build_world`` (seed = the run's seed): squares on the builder's
   reference path (traditional A* raw grid path on the static map), at least 1 m (one free
   cell) from every wall and from each other, so that no doorway is closed or narrowed. Both
   algorithms see the same obstacles per seed. The reference path is the path the baseline
   plans on the static map, so the baseline meets every square head-on while the fusion's
   smoothed path may pass some of them.
4. Not in the paper (its future work): the same two algorithms on the paper map with 1 and 3
   moving discs crossing the reference path (``build_world`` again, the same for both).
5. Not in the paper either: the fusion with the DWA that treats every scan point as a still
   wall (static) against the DWA that tracks what moves and checks the discs' predicted
   positions pose by pose (predictive), the same worlds per seed: 3 discs crossing the
   reference path at 0.3 and at 0.5 m/s (``--only predictive`` runs this part alone into
   ``PREDICTIVE.md`` / ``predictive.json``; figure ``fig_predictive.png``: tracks, predicted
   positions and the robot's path).
``--sweep`` adds the alpha/gamma (beta 0.3) and beta (alpha 0.06) sweeps of Figs 9-10 on both
DWA maps (theta 0 there: the three original terms are tuned first, as in the paper's order).

Writes ``<out>/REPORT.md``, ``<out>/results.json`` and PNG figures; prints the tables.
Usage: python scripts/run_experiments.py [--out results/] [--seeds N] [--quick] [--sweep]
"""
from __future__ import annotations

import importlib
import json
import math
import multiprocessing as mp
from pathlib import Path
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fusion_nav.cli.args import StrictParser, count, run_main  # noqa: E402

PROG = 'run_experiments.py'

DWA_MAPS = {'map1': ('maps/dwa_map1.yaml', (10.0, 8.0)),
            'map2': ('maps/dwa_map2.yaml', (10.0, 4.0))}
PAPER_MAP = 'maps/paper_30x30.yaml'
PAPER_START, PAPER_GOAL = (5.0, 2.0), (23.0, 25.0)
WEIGHTS = {'alpha': 0.06, 'beta': 0.20, 'gamma': 0.25}
_GRIDS: dict = {}


def grid(path: str):
    from fusion_nav.core.maps.map_io import load_map
    if path not in _GRIDS:
        _GRIDS[path] = load_map(ROOT / path)
    return _GRIDS[path]


def job(spec: dict) -> dict:
    """One run (in a worker process): spec -> summary + track/plans for the figures."""
    from dataclasses import replace

    from fusion_nav.core.control.presets import load_preset
    from fusion_nav.core.navigation.config import NavigatorConfig, TrackerConfig
    from fusion_nav.core.sim.run import run_navigation
    robot, dwa = load_preset('paper')
    dwa = replace(dwa, **spec.get('weights', {}), theta=spec['theta'])
    start, goal = spec['start'], spec['goal']
    g = grid(spec['map'])
    kwargs = {}
    if spec.get('straight'):                     # the DWA alone: no planner, no replans
        kwargs['global_path'] = np.array([start[:2], goal], float)
        kwargs['navigator_cfg'] = NavigatorConfig(replan_period=0.0)
    res = run_navigation(g, start, goal, planner=spec.get('planner', 'adaptive'),
                         preset=(robot, dwa), obstacles=spec.get('boxes', ()),
                         moving=spec.get('moving', ()), seed=spec.get('seed', 0),
                         timeout_s=spec.get('timeout'),
                         tracker_cfg=TrackerConfig(enabled=spec.get('tracker', True)), **kwargs)
    out = res.to_dict()
    out['moving_track_steps'] = len(res.tracks)        # control steps with a moving track
    if spec['tag'][0] == 'pv':
        out['emergencies'] = sum(1 for e in res.events if e[2].startswith('emergency'))
        out['tracks'] = [(t, rows[:, :7].round(3).tolist()) for t, rows in res.tracks]

    out.update(tag=spec['tag'], track=res.track[:, :2].round(3).tolist(),
               moving_track=(res.moving_track[::5].round(3).tolist()
                             if res.moving_track.shape[1] else []),
               plans=[np.asarray(p).round(3).tolist() for p in res.plans],
               boxes=out['obstacles']['boxes'])
    return out


def run_all(specs: list[dict], workers: int) -> list[dict]:
    """Every spec's result, in order; a progress bar on a terminal."""
    from fusion_nav.progress import progress
    importlib.import_module('fusion_nav.core.sim.run')   # once, before the workers fork
    if workers <= 1:
        return [job(s) for s in progress(specs, total=len(specs), desc='runs', unit='run')]
    with mp.get_context('fork').Pool(workers) as pool:
        return list(progress(pool.imap(job, specs, chunksize=1), total=len(specs), desc='runs',
                             unit='run'))


# ----------------------------------------------------------------------------- specs

def table2_specs(thetas) -> list[dict]:
    """'dwa': the DWA alone toward the goal (straight-line path); 'dwap': the same DWA
    following the adaptive A* path's key points (the fusion controller's rule)."""
    return [{'tag': (kind, name, th), 'map': path, 'start': (0.0, 0.0, 0.0), 'goal': goal,
             'theta': float(th), 'weights': WEIGHTS, 'straight': kind == 'dwa', 'timeout': 90.0}
            for kind in ('dwa', 'dwap') for name, (path, goal) in DWA_MAPS.items()
            for th in thetas]


def table4_obstacles(n: int, seed: int) -> list[list[float]]:
    """The unknown squares of one Table 4 row and seed, the same for both algorithms."""
    from fusion_nav.core.control.presets import load_preset
    from fusion_nav.core.sim.scenario import ScenarioSpec, build_world
    robot, _ = load_preset('paper')
    spec = ScenarioSpec(obstacles=n, obstacle_size=1.0, snap=True, lateral=0.0, wall_gap=1.0,
                        end_clearance=2.5)
    world = build_world(grid(PAPER_MAP), PAPER_START, PAPER_GOAL, spec, seed, robot.radius).world
    return world.describe()['boxes']


def table4_specs(counts, seeds: int) -> list[dict]:
    from fusion_nav.core.sim.scenario import ScenarioError
    specs = []
    for n in counts:
        for seed in range(seeds):
            try:
                boxes = table4_obstacles(n, seed)
            except ScenarioError as exc:
                print(f'skipped Table 4 scenario {n} obstacles, seed {seed}: {exc}',
                      file=sys.stderr)
                continue
            for name, planner, theta in (('fusion', 'adaptive', 2.0), ('baseline', 'astar', 0.0)):
                specs.append({'tag': ('t4', name, n, seed), 'map': PAPER_MAP,
                              'start': (*PAPER_START, math.pi / 2), 'goal': PAPER_GOAL,
                              'planner': planner, 'theta': theta, 'weights': WEIGHTS,
                              'boxes': boxes, 'seed': seed, 'timeout': 200.0})
    return specs


def moving_specs(counts, seeds: int) -> list[dict]:
    """Moving discs (r 0.3 m, 0.3 m/s) crossing the reference path; not in the paper."""
    from fusion_nav.core.control.presets import load_preset
    from fusion_nav.core.sim.scenario import ScenarioError, ScenarioSpec, build_world
    robot, _ = load_preset('paper')
    specs = []
    for n in counts:
        for seed in range(seeds):
            try:
                world = build_world(grid(PAPER_MAP), PAPER_START, PAPER_GOAL,
                                    ScenarioSpec(moving=n, moving_radius=0.3, moving_speed=0.3),
                                    seed, robot.radius).world
            except ScenarioError as exc:
                print(f'skipped moving scenario {n} discs, seed {seed}: {exc}', file=sys.stderr)
                continue
            moving = world.describe()['moving']
            for name, planner, theta in (('fusion', 'adaptive', 2.0), ('baseline', 'astar', 0.0)):
                specs.append({'tag': ('mv', name, n, seed), 'map': PAPER_MAP,
                              'start': (*PAPER_START, math.pi / 2), 'goal': PAPER_GOAL,
                              'planner': planner, 'theta': theta, 'weights': WEIGHTS,
                              'moving': moving, 'seed': seed, 'timeout': 200.0,
                              'tracker': False})
    return specs


def predictive_specs(rows, seeds: int) -> list[dict]:
    """The same moving worlds for the static and the predictive DWA: rows (discs, speed)."""
    from fusion_nav.core.control.presets import load_preset
    from fusion_nav.core.sim.scenario import ScenarioError, ScenarioSpec, build_world
    robot, _ = load_preset('paper')
    specs = []
    for n, speed in rows:
        for seed in range(seeds):
            try:
                world = build_world(grid(PAPER_MAP), PAPER_START, PAPER_GOAL,
                                    ScenarioSpec(moving=n, moving_radius=0.3, moving_speed=speed),
                                    seed, robot.radius).world
            except ScenarioError as exc:
                print(f'skipped predictive scenario {n} discs, seed {seed}: {exc}',
                      file=sys.stderr)
                continue
            for name, on in (('static', False), ('predictive', True)):
                specs.append({'tag': ('pv', name, f'{n}@{speed:g}', seed), 'map': PAPER_MAP,
                              'start': (*PAPER_START, math.pi / 2), 'goal': PAPER_GOAL,
                              'planner': 'adaptive', 'theta': 2.0, 'weights': WEIGHTS,
                              'moving': world.describe()['moving'], 'seed': seed,
                              'timeout': 200.0, 'tracker': on})
    return specs


def save_tracking_figure(path: Path, r: dict, title: str) -> Path:
    """One predictive run: the robot's path, the discs' true paths, and at a few moments the
    tracked discs (estimated position, velocity) with their predicted positions over the
    horizon (the DWA's lookahead)."""
    from matplotlib.patches import Circle

    from fusion_nav.sim_plotting import _pyplot, _save, draw_run
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    p = Panel(r)
    p.moving_track = np.array(r['moving_track']).reshape(len(r['moving_track']), -1, 2) \
        if r.get('moving_track') else None
    draw_run(ax, grid(PAPER_MAP), p, title)
    tracks = r.get('tracks') or []
    for t, rows in tracks[::max(1, len(tracks) // 8)]:
        for x, y, vx, vy, rad, sp, sv in rows:
            ax.add_patch(Circle((x, y), rad, fill=False, color='tab:purple', lw=1.0, zorder=7))
            tau = np.linspace(0.0, 2.0, 5)
            ax.plot(x + vx * tau, y + vy * tau, ':', color='tab:purple', lw=1.2, zorder=7)
            ax.add_patch(Circle((x + 2 * vx, y + 2 * vy), rad + min(2 * np.hypot(sp, 2 * sv), 0.4),
                                fill=False, ls='--', color='tab:purple', lw=0.6, zorder=7))
            ax.annotate(f'{t:.0f} s', (x, y), fontsize=6, color='tab:purple', zorder=8)
        k = min(int(round(t / 0.1)), len(p.track) - 1)      # the paper preset's 0.1 s step
        ax.plot(*p.track[k], 'o', color='tab:blue', ms=4, zorder=8)
        ax.annotate(f'{t:.0f} s', p.track[k], fontsize=6, color='tab:blue', zorder=8)
    ax.plot([], [], ':', color='tab:purple', label='tracked disc, predicted 2 s')
    ax.plot([], [], '--', color='tab:orange', label='true disc path')
    ax.legend(fontsize=7, loc='lower right')
    return _save(plt, fig, path, 110)


def predictive_section(by: dict, seeds: int, out: Path) -> list[str]:
    """Section 5: static vs predictive DWA on the same moving worlds."""
    keys = sorted({k[2] for k in by if k[0] == 'pv'})
    if not keys:
        return []
    rows = []
    for key in keys:
        for name in ('static', 'predictive'):
            rs = [r for k, r in sorted(by.items()) if k[:3] == ('pv', name, key)]
            ok = [r for r in rs if r['reached']]
            errs = [r['track_velocity_error_mps'] for r in rs
                    if r.get('track_velocity_error_mps') is not None]
            n, speed = key.split('@')
            rows.append([n, speed, name, f'{len(ok)}/{len(rs)}',
                         f'{np.median([r["travel_time_s"] for r in ok]):.1f}' if ok else '-',
                         sum(r['collisions'] > 0 for r in rs),
                         f'{np.mean([r["collisions"] for r in rs]):.2f}',
                         f'{np.median(errs):.3f}' if errs else '-',
                         sum(1 for r in rs if r.get('emergencies'))])
    from fusion_nav.core.navigation.config import TrackerConfig
    parts = ['## 5. Static vs predictive DWA with moving discs (paper map)', '',
             f'Fusion (adaptive A* + improved DWA, theta 2), {seeds} seeds per row, the same '
             'world per seed for both. static: every scan point is a still wall (the DWA of '
             'sections 1-4 without tracking); predictive: the supervisor tracks what moves '
             '(constant-velocity Kalman filters on scan clusters the map does not explain) and '
             "the DWA checks each arc pose by pose against the discs' predicted positions at "
             "the same time (margin growing with the prediction's uncertainty, bounces off the "
             'walls predicted); an escape guard keeps a command only if some escape manoeuvre '
             f'stays clear of the predicted discs for {TrackerConfig().guard_horizon:g} s '
             'after it, else it yields or escapes.',
             '', md_table(['discs', 'speed (m/s)', 'DWA', 'reached', 'travel time median (s)',
                           'runs with contact', 'contacts (mean)',
                           'tracking velocity error median (m/s)', 'runs with an emergency'],
                          rows), '']
    static = [r for k, r in by.items() if k[0] in ('dwa', 'dwap', 't4')]
    if static:
        parts += [f'False moving tracks in the {len(static)} runs without moving obstacles '
                  f'(sections 1-3): {sum(r.get("moving_track_steps", 0) > 0 for r in static)} '
                  'runs had one at any step.', '']
    pick = [r for k, r in sorted(by.items()) if k[:2] == ('pv', 'predictive') and r.get('tracks')]
    if pick:
        r = max(pick, key=lambda r: len(r['tracks']))
        f = save_tracking_figure(out / 'fig_predictive.png', r,
                                 f'predictive DWA, {r["tag"][2]} m/s seed {r["tag"][3]}: '
                                 f'{_time(r)} s, {r["collisions"]} contacts')
        parts += [f'![tracks and predictions]({f.name})', '']
    return parts


def sweep_specs() -> list[dict]:
    specs = []
    for name, (path, goal) in DWA_MAPS.items():
        for a in (0.02, 0.04, 0.06, 0.08, 0.10):
            for gm in (0.05, 0.10, 0.15, 0.20, 0.25, 0.30):
                specs.append({'tag': ('ag', name, a, gm), 'map': path, 'start': (0.0, 0.0, 0.0),
                              'goal': goal, 'theta': 0.0, 'straight': True, 'timeout': 90.0,
                              'weights': {'alpha': a, 'beta': 0.3, 'gamma': gm}})
        for b in (0.05, 0.10, 0.15, 0.20, 0.25, 0.30):
            for gm in (0.15, 0.20, 0.25, 0.30):
                specs.append({'tag': ('b', name, b, gm), 'map': path, 'start': (0.0, 0.0, 0.0),
                              'goal': goal, 'theta': 0.0, 'straight': True, 'timeout': 90.0,
                              'weights': {'alpha': 0.06, 'beta': b, 'gamma': gm}})
    return specs


# ----------------------------------------------------------------------------- report

class Panel:
    """What sim_plotting.draw_run needs, rebuilt from a summary dict."""

    def __init__(self, r: dict) -> None:
        self.track = np.array(r['track']).reshape(-1, 2)
        self.plans = [np.array(p).reshape(-1, 2) for p in r['plans']]
        self.obstacles = r['obstacles']
        self.goal = tuple(r['goal'])
        self.moving_track = None


def _yes(b: bool) -> str:
    return 'yes' if b else 'no'


def _time(r: dict) -> str:
    return f'{r["travel_time_s"]:.2f}' if r['reached'] else f'no data ({r["status"]})'


def md_table(header: list[str], rows: list[list]) -> str:
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(str(c) for c in row) + ' |' for row in rows]
    return '\n'.join(lines)


ALGORITHMS = (('fusion', 'fusion: adaptive A* + improved DWA'),
              ('baseline', 'baseline: A* + traditional DWA'))


def algorithm_rows(by: dict, tag: str, counts, mean_keys, replans: bool) -> list[list]:
    """Table rows, one per (count, algorithm): reached, the means of ``mean_keys`` over the runs
    that reached, mean contacts, runs with a contact (and mean replans)."""
    rows = []
    for n in counts:
        for name, label in ALGORITHMS:
            rs = [r for k, r in by.items() if k[:3] == (tag, name, n)]
            ok = [r for r in rs if r['reached']]
            means = [f'{np.mean([r[key] for r in ok]):.2f}' if ok else '-' for key in mean_keys]
            row = [n, label, f'{len(ok)}/{len(rs)}', *means,
                   f'{np.mean([r["collisions"] for r in rs]):.2f}',
                   sum(r['collisions'] > 0 for r in rs)]
            if replans:
                row.append(f'{np.mean([r["replans"] for r in rs]):.1f}')
            rows.append(row)
    return rows


def dwa_sections(by: dict, kind: str, label: str, text: str, suffix: str, out: Path,
                 letter: str) -> list[str]:
    """Table 2 and the Figs 13-14 comparison for one variant of the DWA runs."""
    from fusion_nav.sim_plotting import save_runs
    thetas = sorted({k[2] for k in by if k[0] == kind})
    if not thetas:
        return []
    rows = []
    for name in DWA_MAPS:
        for th in thetas:
            r = by[(kind, name, th)]
            rows.append([name, f'{th:g}', _time(r),
                         f'{_yes(r["collisions"] > 0)} ({r["collisions"]})',
                         _yes(r['reached']), f'{r["length_m"]:.2f}',
                         f'{r["turning_angle_deg"]:.0f}',
                         f'{r["min_clearance_m"]:.3f}' if r['min_clearance_m'] is not None
                         else '-'])
    parts = [f'## 1{letter}. Table 2: the theta parameter ({label})', '',
             f'alpha 0.06, beta 0.20, gamma 0.25. {text}', '',
             md_table(['map', 'theta', 'time (s)', 'collision (count)', 'reached', 'length (m)',
                       'turning (deg)', 'min clearance (m)'], rows), '',
             'Paper (Table 2): map 1: 15.33 / 11.51 / 21.19 s (theta 1/2/3, collision only at 3); '
             'map 2: 19.27 s (collision) / 11.89 s / not reached.', '']
    for name in DWA_MAPS:
        panels = [(grid(DWA_MAPS[name][0]), Panel(by[(kind, name, th)]),
                   f'{name} theta={th:g}: {_time(by[(kind, name, th)])} s')
                  for th in thetas if th > 0]
        f = save_runs(out / f'fig_theta_{name}{suffix}.png', panels)
        parts += [f'![theta on {name}]({f.name})', '']
    if 0.0 in thetas and 2.0 in thetas:
        rows, gains = [], []
        for name in DWA_MAPS:
            for th in (0.0, 2.0):
                r = by[(kind, name, th)]
                rows.append([name, 'traditional (theta 0)' if th == 0 else 'improved (theta 2)',
                             _time(r), r['collisions'], f'{r["length_m"]:.2f}',
                             f'{r["turning_angle_deg"]:.0f}', f'{r["mean_abs_w"]:.3f}',
                             f'{r["rms_angular_acc"]:.3f}'])
            a, b = by[(kind, name, 0.0)], by[(kind, name, 2.0)]
            if a['reached'] and b['reached']:
                gains.append(100.0 * (a['travel_time_s'] - b['travel_time_s'])
                             / a['travel_time_s'])
        gain = f'{np.mean(gains):.1f} %' if gains else 'n/a'
        parts += [f'## 2{letter}. Figs 13-14: traditional vs improved DWA ({label})', '',
                  md_table(['map', 'DWA', 'time (s)', 'collisions', 'length (m)', 'turning (deg)',
                            'mean abs w (rad/s)', 'RMS angular acc (rad/s^2)'], rows), '',
                  f'Mean time reduction of the improved DWA: {gain} (paper: 6 %).', '']
        panels = [(grid(DWA_MAPS[n][0]), Panel(by[(kind, n, th)]),
                   f'{n} {"traditional" if th == 0 else "improved"}: {_time(by[(kind, n, th)])} s')
                  for n in DWA_MAPS for th in (0.0, 2.0)]
        f = save_runs(out / f'fig13_14_traditional_vs_improved{suffix}.png', panels, ncols=4)
        parts += [f'![traditional vs improved]({f.name})', '']
    return parts


def build_report(res: dict, out: Path, seeds: int, quick: bool) -> str:
    from fusion_nav.sim_plotting import save_bars, save_runs
    by = {tuple(r['tag']): r for group in res.values() for r in group}
    parts = ['# Simulation experiments (Sections 4.1.2-4.1.3)', '',
             'Generated by `python scripts/run_experiments.py' + (' --quick' if quick else '') +
             f' --seeds {seeds}' + (' --sweep' if 'sweep' in res else '') + '`. '
             'Robot: the `paper` preset (Table 3: v_max 1 m/s, w_max 2 pi rad/s, a_v 0.4 m/s^2, '
             'a_w 5 pi rad/s^2, dt 0.1 s; radius 0.25 m). Lidar: 360 beams, 0.15-12 m, no noise; '
             'the DWA sees only the scan points. Times are simulated seconds to the goal '
             '(xy tolerance 0.25 m); a collision is a contact of the robot disc (the simulator '
             'stops the robot at the obstacle instead of letting it pass through). Length and '
             'turning angle are those of the driven track (turning angle = sum of the absolute '
             'heading changes along it, so every wiggle counts; the paper does not define its '
             'measure for tracks).', '']
    variants = (('dwa', 'DWA alone: straight-line global path',
                 "The local goal is the final goal (no global planner), as in the paper's DWA "
                 'experiments.', ''),
                ('dwap', 'following the adaptive A* path',
                 'The same DWA driven by the fusion controller along the adaptive A* path (its '
                 'key points as local goals), for comparison.', '_planned'))
    for num, (kind, label, text, suffix) in enumerate(variants):
        parts += dwa_sections(by, kind, label, text, suffix, out, 'a' if num == 0 else 'b')
    counts = sorted({k[2] for k in by if k[0] == 't4'})
    rows = algorithm_rows(by, 't4', counts, ('travel_time_s', 'length_m', 'turning_angle_deg'),
                          replans=True)
    parts += ['## 3. Table 4: fusion vs baseline with random unknown obstacles (paper map)', '',
              f'{seeds} seeds per row; means over the runs that reached the goal; '
              'collisions: mean contacts per run and the number of runs with any contact.', '',
              md_table(['obstacles', 'algorithm', 'reached', 'travel time (s)', 'length (m)',
                        'turning (deg)', 'collisions (mean)', 'runs with collision',
                        'replans (mean)'], rows), '',
              'Paper (Table 4, this article vs Reference [24]): 199.66/209.89, 201.06/214.43, '
              '204.71/218.39, 206.49/222.01 s; lengths 29.5-30.4 m; '
              'angles 216-309 vs 243-332 deg; '
              "the paper's simulated times are ~4x longer than a 1 m/s robot needs "
              'for a 30 m path.', '']
    panels = []
    for n in counts:
        first = min(k[3] for k in by if k[:3] == ('t4', 'fusion', n))    # skipped seeds are absent
        for name in ('fusion', 'baseline'):
            r = by[('t4', name, n, first)]
            panels.append((grid(PAPER_MAP), Panel(r),
                           f'{n} obst., {name}: {_time(r)} s, {r["collisions"]} coll.'))
    f = save_runs(out / 'fig15_fusion_vs_baseline.png', panels, ncols=4)
    parts += [f'![fusion vs baseline]({f.name})', '']
    failed = [r for k, r in sorted(by.items()) if k[0] == 't4' and not r['reached']]
    if failed:
        where = ', '.join(f'{r["tag"][1]} {r["tag"][2]}/{r["tag"][3]} {r["status"]} at '
                          f'({r["track"][-1][0]:.1f}, {r["track"][-1][1]:.1f})' for r in failed)
        parts += [f'Runs that did not reach the goal (algorithm obstacles/seed, outcome, '
                  f'where the robot stopped): {where}.', '']
    pairs = [(by[('t4', 'fusion', n, sd)], by[('t4', 'baseline', n, sd)])
             for n in counts for sd in range(seeds) if ('t4', 'fusion', n, sd) in by]
    both = [(a, b) for a, b in pairs if a['reached'] and b['reached']]
    if both:
        dt = np.mean([(b['travel_time_s'] - a['travel_time_s']) / b['travel_time_s']
                      for a, b in both])
        da = np.mean([(b['turning_angle_deg'] - a['turning_angle_deg']) / b['turning_angle_deg']
                      for a, b in both])
        parts += [f'Over the {len(both)} obstacle draws that both reached, the fusion is '
                  f'{100 * dt:.1f} % faster and turns {100 * da:.1f} % less than the baseline '
                  f'(paper: 6.1 % faster, 7-11 % smaller angle); contacts: fusion '
                  f'{sum(a["collisions"] > 0 for a, _ in pairs)} runs, baseline '
                  f'{sum(b["collisions"] > 0 for _, b in pairs)} runs of {len(pairs)}.', '']
    mcounts = sorted({k[2] for k in by if k[0] == 'mv'})
    if mcounts:
        rows = algorithm_rows(by, 'mv', mcounts, ('travel_time_s', 'length_m'), replans=False)
        parts += ['## 4. Moving obstacles (not in the paper: its future work)', '',
                  f'Paper map, discs of radius 0.3 m crossing the A* reference path at 0.3 m/s '
                  f'(bouncing off the walls and off each other), {seeds} seeds per row. '
                  'The DWA treats the scan points as '
                  'static, so a disc that cuts in from the side can still hit the robot.', '',
                  md_table(['moving', 'algorithm', 'reached', 'travel time (s)', 'length (m)',
                            'collisions (mean)', 'runs with collision'], rows), '']
        panels = []
        for n in mcounts:
            first = min(k[3] for k in by if k[:3] == ('mv', 'fusion', n))
            for name in ('fusion', 'baseline'):
                r = by[('mv', name, n, first)]
                p = Panel(r)
                p.moving_track = (np.array(r['moving_track']).reshape(len(r['moving_track']),
                                                                      -1, 2)
                                  if r.get('moving_track') else None)
                panels.append((grid(PAPER_MAP), p, f'{n} moving, {name}: {_time(r)} s, '
                                                   f'{r["collisions"]} coll.'))
        f = save_runs(out / 'fig_moving.png', panels, ncols=4)
        parts += [f'![moving obstacles]({f.name})', '']
    parts += predictive_section(by, seeds, out)
    if 'sweep' in res:
        parts += ['## Parameter sweeps (Figs 9-10, theta 0)', '']
        for name in DWA_MAPS:
            ag = {k: r for k, r in by.items() if k[0] == 'ag' and k[1] == name}
            alphas, gammas = sorted({k[2] for k in ag}), sorted({k[3] for k in ag})

            def t(r):
                return r['travel_time_s'] if r['reached'] else float('nan')

            f = save_bars(out / f'fig9_alpha_gamma_{name}.png', [f'a={a:g}' for a in alphas],
                          {f'g={gm:g}': [t(ag[('ag', name, a, gm)]) for a in alphas]
                           for gm in gammas},
                          'time (s)', f'{name}: beta 0.3, theta 0')
            rows = [[f'{a:g}'] + [f'{t(ag[("ag", name, a, gm)]):.2f}' for gm in gammas]
                    for a in alphas]
            parts += [f'### {name}: time (s) over alpha (rows) x gamma (columns), beta 0.3', '',
                      md_table(['alpha \\ gamma'] + [f'{gm:g}' for gm in gammas], rows), '',
                      f'![alpha gamma {name}]({f.name})', '']
            bs = {k: r for k, r in by.items() if k[0] == 'b' and k[1] == name}
            betas, gammas = sorted({k[2] for k in bs}), sorted({k[3] for k in bs})
            f = save_bars(out / f'fig10_beta_{name}.png', [f'b={b:g}' for b in betas],
                          {f'g={gm:g}': [t(bs[('b', name, b, gm)]) for b in betas]
                           for gm in gammas},
                          'time (s)', f'{name}: alpha 0.06, theta 0')
            rows = [[f'{b:g}'] + [f'{t(bs[("b", name, b, gm)]):.2f}' for gm in gammas]
                    for b in betas]
            parts += [f'### {name}: time (s) over beta (rows) x gamma (columns), alpha 0.06', '',
                      md_table(['beta \\ gamma'] + [f'{gm:g}' for gm in gammas], rows), '',
                      f'![beta {name}]({f.name})', '']
    return '\n'.join(parts) + '\n'


def main(argv: list[str] | None = None) -> int:
    parser = StrictParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument('--out', default=str(ROOT / 'results'))
    parser.add_argument('--seeds', type=count(1, 1000, 'random draws per Table 4 row'), default=5,
                        help='random obstacle draws per Table 4 row')
    parser.add_argument('--quick', action='store_true',
                        help='2 seeds, obstacle counts 1 and 4 only')
    parser.add_argument('--sweep', action='store_true', help='add the Figs 9-10 parameter sweeps')
    parser.add_argument('--workers', type=count(1, 2, 'processes'), default=2,
                        help='processes (at most 2)')
    parser.add_argument('--only', choices=('predictive',), default=None,
                        help='run only section 5 (into PREDICTIVE.md and predictive.json)')
    args = parser.parse_args(argv)
    seeds = 2 if args.quick else args.seeds
    counts = (1, 4) if args.quick else (1, 2, 3, 4)
    workers = args.workers
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    prows = ((3, 0.3), (3, 0.5)) if not args.quick else ((3, 0.5),)
    if args.only == 'predictive':
        res = {'predictive': run_all(predictive_specs(prows, seeds), workers)}
        by = {tuple(r['tag']): r for r in res['predictive']}
        report = '\n'.join(['# Static vs predictive DWA', '',
                            f'Generated by `python scripts/run_experiments.py --only predictive '
                            f'--seeds {seeds}`' + (' (--quick)' if args.quick else '') + '.', '']
                           + predictive_section(by, seeds, out)) + '\n'
        (out / 'PREDICTIVE.md').write_text(report, encoding='utf-8')
        drop = ('track', 'plans', 'moving_track', 'tracks')
        slim = [{k: v for k, v in r.items() if k not in drop} for r in res['predictive']]
        (out / 'predictive.json').write_text(json.dumps(slim, indent=1), encoding='utf-8')
        print(report)
        return 0
    res = {'dwa': run_all(table2_specs((0.0, 1.0, 2.0, 3.0)), workers),
           'table4': run_all(table4_specs(counts, seeds), workers),
           'moving': run_all(moving_specs((1, 3) if not args.quick else (2,), seeds), workers),
           'predictive': run_all(predictive_specs(prows, seeds), workers)}
    if args.sweep:
        res['sweep'] = run_all(sweep_specs(), workers)
    report = build_report(res, out, seeds, args.quick)
    sim_s = sum(r['travel_time_s'] for g in res.values() for r in g)
    wall = time.perf_counter() - t0
    rtf = [r['real_time_factor'] for r in res['table4'] if r['real_time_factor']]
    report += (f'\n{sum(len(g) for g in res.values())} runs, {sim_s:.0f} simulated s '
               f'in {wall:.0f} s wall with {workers} workers; '
               f'control loop on the paper map (Table 4 runs): median '
               f'{np.median(rtf):.0f}x real time (min {min(rtf):.0f}x) per process.\n')
    (out / 'REPORT.md').write_text(report, encoding='utf-8')
    slim = {k: [{kk: vv for kk, vv in r.items()
                 if kk not in ('track', 'plans', 'moving_track', 'tracks')}
                for r in g]
            for k, g in res.items()}
    (out / 'results.json').write_text(json.dumps(slim, indent=1), encoding='utf-8')
    print(report)
    return 0


if __name__ == '__main__':
    sys.exit(run_main(PROG, main))
