"""``python -m fusion_nav sim``: plan on a map, then drive the fusion controller in the simulator.

Several robots in one world: ``--robots N`` with ``--start``/``--goal`` given once per robot,
``--scenario FILE`` or ``--exchange circle|corridor`` (see ``cli.sim_fleet``).

Exit status: 0 reached without collision (every robot), 1 not reached or collided (or no
path), 2 bad input.
"""
from __future__ import annotations

import argparse
import json
import sys

from ..core.errors import ConfigError, FusionNavError, InvalidEndpointError, MapError, NoPathError
from .args import MAX_SIM_TIME, add_moving_speed, bounded, count, fail, finite, positive, seed
from .sim_fleet import add_fleet_arguments, run_fleet_cli, wants_fleet

PROG = 'fusion_nav sim'


def _fail(message: object) -> int:
    return fail(PROG, message)


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``sim`` sub-command to ``subparsers``."""
    p = subparsers.add_parser(
        'sim', prog=PROG, help='simulate a navigation run (plan + improved DWA) on a map',
        description='Plan with the adaptive (or traditional) A*, then drive the fusion '
                    'controller (improved DWA) in the simulator with a lidar, unknown and '
                    'moving obstacles. Exit 0 when reached without collision, 1 when not, '
                    '2 on bad input.')
    p.add_argument('--map', required=True, help='Nav2 map YAML file')
    p.add_argument('--start', nargs=3, type=finite, action='append', metavar=('X', 'Y', 'YAW'),
                   help='start pose [m m rad]; once per robot with --robots')
    p.add_argument('--goal', nargs=2, type=finite, action='append', metavar=('X', 'Y'),
                   help='goal position [m m]; once per robot with --robots')
    add_fleet_arguments(p, 'N robots in one world (each sees the others; contacts between '
                           'them count for both)',
                        'generated multi-robot scenario: --robots robots swap positions on a '
                        'circle (or the 2 ends of a corridor); --seed turns and jitters it')
    from ..core.planning.algorithms import ALGORITHMS
    p.add_argument('--planner', choices=ALGORITHMS, default='adaptive',
                   help='global search (astar: the traditional baseline, follows its raw path)')
    p.add_argument('--theta', type=bounded(0.0), default=None,
                   help="trajcost weight (default: the preset's; 0 = traditional DWA)")
    p.add_argument('--preset', default='xq5',
                   help='robot preset: xq5 (the default, as the ROS stack), paper or a YAML file')
    p.add_argument('--obstacles', type=count(0), default=0,
                   help='random unknown obstacles on the path')
    p.add_argument('--moving', type=count(0), default=0,
                   help='random moving obstacles crossing the path')
    add_moving_speed(p)
    p.add_argument('--seed', type=seed, default=0)
    p.add_argument('--passage-margin', type=bounded(0.0, 10.0, unit='m'), default=0.15,
                   metavar='M',
                   help='random boxes leave start and goal connected for a disc of robot '
                        'radius + M [m]')
    p.add_argument('--timeout', type=positive(MAX_SIM_TIME, 's'), default=None,
                   help='simulated seconds (default from the path length)')
    p.add_argument('--lidar-noise', type=bounded(0.0, 10.0, unit='m'), default=0.0,
                   metavar='SIGMA',
                   help='Gaussian lidar range noise [m] (seeded by --seed)')
    p.add_argument('--no-replan', action='store_true',
                   help='stop when blocked instead of replanning')
    p.add_argument('--plot', default=None, metavar='OUT.png', help='draw the run to a PNG')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument('--record', default=None, metavar='PATH',
                   help='record the run to this new rosbag2 (MCAP) directory, simulated time')

    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run one simulation; returns the exit status."""
    from ..core.maps.map_io import load_map
    from ..core.sim.lidar import LidarConfig
    from ..core.sim.run import run_navigation

    if wants_fleet(args):
        return run_fleet_cli(args, _fail)
    if not args.start or not args.goal:
        return _fail('--start and --goal are required (or --robots with --exchange/--scenario)')
    args.start, args.goal = args.start[0], args.goal[0]
    try:
        grid = load_map(args.map)
    except (MapError, OSError) as exc:
        return _fail(str(exc))
    recording = None
    if args.record:
        from ..core.errors import RecordingError
        try:
            from ..bag.sim_record import SimRecording
            recording = SimRecording(args.record)
        except RecordingError as exc:
            return _fail(str(exc))
        except ImportError as exc:
            return _fail(f'--record needs the rosbags package ({exc})')
    try:
        result = run_navigation(grid, args.start, args.goal, planner=args.planner,
                                preset=args.preset, theta=args.theta, obstacles=args.obstacles,
                                moving=args.moving, seed=args.seed, timeout_s=args.timeout,
                                moving_speed=args.moving_speed,
                                passage_margin=args.passage_margin,
                                replan=not args.no_replan,
                                lidar_cfg=LidarConfig(noise_std=args.lidar_noise),
                                observer=recording)
    except (InvalidEndpointError, ConfigError) as exc:
        return _fail(str(exc))
    except NoPathError as exc:
        print(f'{PROG}: no path: {exc}', file=sys.stderr)
        if args.json:
            print(json.dumps({'reached': False, 'collisions': 0, 'status': 'no_path',
                              'reason': str(exc)}))
        return 1
    except FusionNavError as exc:
        return _fail(str(exc))
    finally:
        if recording is not None:
            recording.close()
            print(f'{PROG}: recorded {sum(recording.counts.values())} messages to '
                  f'{args.record}', file=sys.stderr)
    if args.plot:
        try:
            from ..sim_plotting import save_runs
            title = (f'{args.planner} A* + DWA theta={result.theta:g}: '
                     f'{"reached" if result.reached else result.status}, '
                     f'{result.travel_time_s:.1f} s, '
                     f'{result.collisions} collisions')
            save_runs(args.plot, [(grid, result, title)], panel_size=5.0)
        except (OSError, ValueError, ImportError) as exc:
            print(f'{PROG}: warning: could not write the plot: {exc}', file=sys.stderr)
    if args.json:
        print(json.dumps(result.to_dict()))
    else:
        d = result.to_dict()
        print(f'status {d["status"]} ({d["reason"]}); reached {d["reached"]}, '
              f'collisions {d["collisions"]}')
        clearance = d['min_clearance_m']
        print(f'travel time {d["travel_time_s"]:.2f} s, length {d["length_m"]:.2f} m, '
              f'turning {d["turning_angle_deg"]:.0f} deg, min clearance '
              f'{clearance if clearance is None else round(clearance, 3)} m')
        print(f'plan {d["plan_time_s"] * 1e3:.1f} ms ({d["planned_length_m"]:.2f} m), replans '
              f'{d["replans"]}, {d["steps"]} steps in {d["wall_time_s"]:.2f} s wall '
              f'({d["real_time_factor"]:.0f}x real time)')
    return 0 if result.success else 1
