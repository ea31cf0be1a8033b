"""``python -m fusion_nav plan``: plan a global path on a Nav2 map from the command line.

Exit status: 0 a path was found, 3 no path exists, 2 bad input (map file, endpoints, options);
errors are one line on stderr starting ``fusion_nav plan: error:``.
"""
from __future__ import annotations

import argparse
import json
import math

import numpy as np

from fusion_nav.cli.args import bounded, fail, finite
from fusion_nav.core.errors import (
    ConfigError,
    FusionNavError,
    InvalidEndpointError,
    MapError,
    NoPathError,
    PlanningError,
)
from fusion_nav.core.planning.algorithms import ALGORITHMS

PROG = 'fusion_nav plan'
EXIT_OK, EXIT_BAD_INPUT, EXIT_NO_PATH = 0, 2, 3


def _fail(message: object, status: int = EXIT_BAD_INPUT) -> int:
    return fail(PROG, message, status)


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``plan`` sub-command to ``subparsers``."""
    p = subparsers.add_parser(
        'plan', prog=PROG, help='plan a path with the adaptive A* (or traditional A*) on a map',
        description='Plan a global path on a Nav2 map (YAML + PGM/PNG): A* search, '
                    'Douglas-Peucker key points and cubic B-spline smoothing.')
    p.add_argument('--map', required=True, metavar='FILE.yaml', help='Nav2 map YAML')
    p.add_argument('--start', required=True, nargs=2, type=finite, metavar=('X', 'Y'),
                   help='start in world coordinates [m]')
    p.add_argument('--goal', required=True, nargs=2, type=finite, metavar=('X', 'Y'),
                   help='goal in world coordinates [m]')
    p.add_argument('--algorithm', choices=ALGORITHMS, default='adaptive',
                   help='adaptive-weight A* (paper, default), traditional A*, jump point '
                        'search (jps: the optimal length of astar, fast on open maps), '
                        'adaptive_jps, or alt (A* with landmarks: the optimal length, fast '
                        'on big maps; its tables are built on every call here)')
    p.add_argument('--heuristic', choices=('euclidean', 'octile'), default='euclidean')
    p.add_argument('--corner-cutting', action='store_true',
                   help='allow a diagonal step past a blocked orthogonal neighbour')
    p.add_argument('--robot-radius', type=bounded(0.0, 100.0, unit='m'), default=0.0, metavar='R',
                   help='inflate obstacles by R [m] (default 0)')
    p.add_argument('--goal-tolerance', type=bounded(0.0, 1000.0, unit='m'), default=0.0,
                   metavar='T',
                   help='use the nearest free cell within T [m] of a blocked goal (default 0)')
    p.add_argument('--allow-unknown', action='store_true', help='plan through unknown cells')
    p.add_argument('--no-postprocess', action='store_true',
                   help='skip Douglas-Peucker and B-spline (path = raw A* path)')
    p.add_argument('--plot', metavar='OUT.png', help='save a figure of the map and the paths')
    p.add_argument('--json', action='store_true', help='print one JSON object with the result')
    p.set_defaults(func=run)
    return p


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _summary(args, grid, res) -> str:
    post = 'off' if args.no_postprocess else 'Douglas-Peucker + B-spline'
    return '\n'.join([
        f'map        {args.map}: {grid.width} x {grid.height} cells at {grid.resolution:g} m',
        f'algorithm  {args.algorithm} ({args.heuristic} heuristic, corner cutting '
        f'{"on" if args.corner_cutting else "off"}), post-processing {post}',
        f'start      ({args.start[0]:g}, {args.start[1]:g})  '
        f'goal ({args.goal[0]:g}, {args.goal[1]:g})',
        f'search     {res.expanded} nodes expanded, {res.generated} generated in '
        f'{res.search_time_s * 1e3:.3f} ms',
        f'raw path   {len(res.raw_path)} cells, {res.raw_length_m:.3f} m, '
        f'{res.raw_turning_angle_deg:.1f} deg over {res.raw_turning_points} turning points',
        f'key points {len(res.key_points)}',
        f'final path {len(res.path)} points, {res.length_m:.3f} m, '
        f'{res.turning_angle_deg:.1f} deg over {res.turning_points} turning points',
    ])


def run(args: argparse.Namespace) -> int:
    """Plan and report; returns the exit status."""
    from fusion_nav.core import load_map, plan_path
    try:
        grid = load_map(args.map)
        res = plan_path(grid, tuple(args.start), tuple(args.goal), algorithm=args.algorithm,
                        heuristic=args.heuristic, corner_cutting=args.corner_cutting,
                        robot_radius=args.robot_radius, goal_tolerance=args.goal_tolerance,
                        postprocess=not args.no_postprocess, allow_unknown=args.allow_unknown)
    except NoPathError as exc:
        return _fail(f'no path: {exc}', EXIT_NO_PATH)
    except (InvalidEndpointError, MapError, ConfigError) as exc:
        return _fail(exc)
    except PlanningError as exc:                        # any other planning failure
        return _fail(exc, EXIT_NO_PATH)
    except FusionNavError as exc:
        return _fail(exc)
    except KeyboardInterrupt:
        return _fail('interrupted', 130)

    if args.plot:
        from fusion_nav.plotting import plot_plan
        try:
            plot_plan(grid, res, args.plot, robot_radius=args.robot_radius,
                      title=f'{args.algorithm}: {res.expanded} nodes, {res.length_m:.2f} m')
        except (OSError, ValueError) as exc:
            return _fail(f'--plot {args.plot}: cannot write the figure ({exc})')

    if args.json:
        print(json.dumps(_jsonable(res.to_dict())))
    else:
        print(_summary(args, grid, res))
        if args.plot:
            print(f'plot       {args.plot}')
    return EXIT_OK
