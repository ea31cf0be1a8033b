"""``python -m fusion_nav sim --robots N``: several robots navigating in one simulated world.

Starts and goals come from ``--start``/``--goal`` (once per robot), a ``--scenario`` file or a
generated ``--exchange`` layout; the run is ``core.sim.fleet_run.run_fleet``. Prints one line
per robot and the totals (or one JSON object with ``--json``); exit 0 only when every robot
reached its goal without any contact, 1 otherwise, 2 on bad input.
"""
from __future__ import annotations

import argparse
import json
import math
import sys

from ..core.errors import ConfigError, FusionNavError, MapError, NoPathError

PROG = 'fusion_nav sim'


def fleet_ends(args: argparse.Namespace, grid):
    """(starts, goals, ScenarioSpec or None, seed) from the command line; ConfigError."""
    from ..core.sim.fleet_scenario import check_robot_count, exchange_positions, load_fleet_file
    from ..core.sim.scenario import ScenarioSpec
    given = sum(bool(x) for x in (args.scenario, args.exchange, args.start or args.goal))
    if given > 1:
        raise ConfigError('give --start/--goal, --scenario or --exchange, not several')
    if args.robots is not None:
        check_robot_count(args.robots)
    spec = None
    if args.obstacles or args.moving:
        spec = ScenarioSpec(obstacles=args.obstacles, moving=args.moving,
                            passage_margin=args.passage_margin)
    if args.exchange:
        if args.robots is None:
            raise ConfigError('--exchange needs --robots N')
        starts, goals = exchange_positions(grid, args.robots, args.exchange, args.seed)
        return starts, goals, spec, args.seed
    if args.scenario:
        doc = load_fleet_file(args.scenario)
        return doc['starts'], doc['goals'], spec or doc['spec'], args.seed or doc['seed']
    if not args.start or not args.goal:
        raise ConfigError('--robots needs --start and --goal once per robot (or --scenario or '
                          '--exchange)')
    return args.start, args.goal, spec, args.seed


def run_fleet_cli(args: argparse.Namespace, fail) -> int:
    """Run the multi-robot simulation of ``args``; the exit status (``fail`` prints errors)."""
    from ..core.maps.map_io import load_map
    from ..core.sim.fleet_run import fleet_summary, run_fleet
    from ..core.sim.lidar import LidarConfig
    if args.obstacles < 0 or args.moving < 0:
        return fail('--obstacles and --moving must be >= 0')
    if args.timeout is not None and not (math.isfinite(args.timeout) and args.timeout > 0):
        return fail(f'--timeout must be a positive number of seconds, got {args.timeout}')
    if args.theta is not None and not (math.isfinite(args.theta) and args.theta >= 0):
        return fail(f'--theta must be a finite number >= 0, got {args.theta}')
    if not (math.isfinite(args.lidar_noise) and args.lidar_noise >= 0):
        return fail(f'--lidar-noise must be a number >= 0 [m], got {args.lidar_noise}')
    if args.seed < 0:
        return fail(f'--seed must be an integer >= 0, got {args.seed}')
    try:
        grid = load_map(args.map)
    except (MapError, OSError) as exc:
        return fail(str(exc))
    try:
        starts, goals, spec, seed = fleet_ends(args, grid)
        result = run_fleet(grid, starts, goals, planner=args.planner, preset=args.preset,
                           theta=args.theta, scenario=spec, seed=seed, timeout_s=args.timeout,
                           replan=not args.no_replan, robots=args.robots,
                           lidar_cfg=LidarConfig(noise_std=args.lidar_noise))
    except ConfigError as exc:
        return fail(str(exc))
    except NoPathError as exc:
        print(f'{PROG}: no path: {exc}', file=sys.stderr)
        if args.json:
            print(json.dumps({'total': {'success': False, 'status': 'no_path',
                                        'reason': str(exc)}}))
        return 1
    except FusionNavError as exc:
        return fail(str(exc))
    if args.plot:
        try:
            from ..sim_plotting import save_runs
            save_runs(args.plot, [(grid, r, f'robot{k + 1}: {r.status}, {r.collisions} contacts')
                                  for k, r in enumerate(result.robots)], panel_size=5.0)
        except (OSError, ValueError, ImportError) as exc:
            print(f'{PROG}: warning: could not write the plot: {exc}', file=sys.stderr)
    if args.json:
        print(json.dumps(result.to_dict()))
    else:
        print(fleet_summary(result))
    return 0 if result.success else 1
