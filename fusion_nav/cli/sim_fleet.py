"""``python -m fusion_nav sim --robots N``: several robots navigating in one simulated world.

Starts and goals come from ``--start``/``--goal`` (once per robot), a ``--scenario`` file or a
generated ``--exchange`` layout; the run is ``core.sim.fleet_run.run_fleet``. Prints one line
per robot and the totals (or one JSON object with ``--json``); exit 0 only when every robot
reached its goal without any contact, 1 otherwise, 2 on bad input.
"""
from __future__ import annotations

import argparse
import json
import sys

from ..core.errors import ConfigError, FusionNavError, MapError, NoPathError

PROG = 'fusion_nav sim'


def add_fleet_arguments(p: argparse.ArgumentParser, robots_help: str,
                        exchange_help: str) -> None:
    """The multi-robot options shared by ``sim`` and the launcher: ``--robots``,
    ``--scenario`` and ``--exchange`` (``--start``/``--goal`` are each command's own)."""
    from ..core.sim.limits import MAX_ROBOTS
    from .args import count
    p.add_argument('--robots', type=count(1, MAX_ROBOTS, 'robots in one world'), default=None,
                   metavar='N', help=robots_help)
    p.add_argument('--scenario', default=None, metavar='FILE',
                   help='multi-robot scenario file (YAML/JSON: robots: [{start, goal}, ...])')
    p.add_argument('--exchange', choices=('circle', 'corridor'), default=None,
                   help=exchange_help)


def wants_fleet(args: argparse.Namespace) -> bool:
    """Whether parsed arguments ask for several robots: ``--robots``, ``--scenario``,
    ``--exchange`` or ``--start``/``--goal`` given more than once."""
    return (args.robots is not None or bool(args.scenario or args.exchange)
            or len(args.start or ()) > 1 or len(args.goal or ()) > 1)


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
                            moving_speed=args.moving_speed,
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
