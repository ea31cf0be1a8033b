#!/usr/bin/env python3
"""Benchmark one DWA control step: median time of DWAPlanner.compute after warm-up.

About N sampled (v, w) trajectories of T poses each are scored against the B endpoints of a
simulated laser scan of a room with round obstacles. Example:
    python scripts/bench_dwa.py                      # 400 x 31 x 360
    python scripts/bench_dwa.py --trajectories 2000 --steps 56 --json
    python scripts/bench_dwa.py --tracks 10          # + 10 moving discs checked in time
"""
from __future__ import annotations

import json
import math
from pathlib import Path
import platform
import statistics
import sys
import time
from typing import TYPE_CHECKING

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fusion_nav.cli.args import StrictParser, count, run_main  # noqa: E402

if TYPE_CHECKING:
    from fusion_nav.core.control.predictive import MovingObstacles
    from fusion_nav.core.control.robot import RobotConfig

PROG = 'bench_dwa.py'

ROOM = (-4.0, 8.0, -4.0, 4.0)                     # x_min, x_max, y_min, y_max [m]
CIRCLES = np.array([[2.0, 0.6, 0.4], [1.5, -1.5, 0.3], [3.0, 1.8, 0.5], [-1.0, 1.2, 0.3],
                    [4.5, -0.5, 0.6]])            # x, y, r [m]


def synthetic_scan(pose: np.ndarray, beams: int, range_max: float = 12.0) -> np.ndarray:
    """Ranges [m] of ``beams`` beams over 360 deg from ``pose``: room walls and circles."""
    ang = pose[2] - math.pi + np.arange(beams) * (2.0 * math.pi / beams)
    d = np.stack((np.cos(ang), np.sin(ang)), axis=1)
    o = pose[:2]
    with np.errstate(divide='ignore', invalid='ignore'):
        tx = np.where(d[:, 0] > 0, (ROOM[1] - o[0]) / d[:, 0], (ROOM[0] - o[0]) / d[:, 0])
        ty = np.where(d[:, 1] > 0, (ROOM[3] - o[1]) / d[:, 1], (ROOM[2] - o[1]) / d[:, 1])
    t = np.fmin(np.abs(tx), np.abs(ty))
    rel = CIRCLES[:, :2] - o                                       # (C, 2)
    b = d @ rel.T                                                  # (B, C)
    disc = b ** 2 - ((rel ** 2).sum(1) - CIRCLES[:, 2] ** 2)
    hit = np.where(disc >= 0, b - np.sqrt(np.maximum(disc, 0)), np.inf)
    hit = np.where(hit > 0, hit, np.inf).min(axis=1)
    r = np.minimum(t, hit)
    return np.where(r <= range_max, r, np.inf)


def moving_discs(count: int, seed: int = 0) -> MovingObstacles | None:
    """``count`` moving discs (r 0.3 m, 0.3-0.6 m/s) 1-4 m around the robot, heading anywhere."""
    from fusion_nav.core.control.predictive import MovingObstacles
    if count == 0:
        return None
    rng = np.random.default_rng(seed)
    dist, bearing = rng.uniform(1.0, 4.0, count), rng.uniform(-math.pi, math.pi, count)
    speed, heading = rng.uniform(0.3, 0.6, count), rng.uniform(-math.pi, math.pi, count)
    rows = np.column_stack((dist * np.cos(bearing), dist * np.sin(bearing),
                            speed * np.cos(heading), speed * np.sin(heading),
                            np.full(count, 0.3), np.full(count, 0.03), np.full(count, 0.05)))
    return MovingObstacles(rows)


def make_robot(trajectories: int, steps: int) -> RobotConfig:
    """A robot whose dynamic window holds about ``trajectories`` samples, horizon steps-1."""
    from fusion_nav.core.control.robot import RobotConfig
    nw = max(2, int(round(math.sqrt(trajectories * 1.5))))
    nv = max(2, int(round(trajectories / nw)))
    dt = 0.1
    acc_v, acc_w = 3.0, 10.0 * math.pi                            # window +/-0.3 m/s, +/-pi rad/s
    return RobotConfig(v_max=1.0, w_max=2.0 * math.pi, v_min=0.0,
                       v_resolution=2 * acc_v * dt / (nv - 1),
                       w_resolution=2 * acc_w * dt / (nw - 1),
                       acc_v_max=acc_v, acc_w_max=acc_w, dt=dt,
                       predict_time=max(dt, (steps - 1) * dt), radius=0.25, name='bench')


def main(argv: list[str] | None = None) -> int:
    ap = StrictParser(prog=PROG, description=__doc__.splitlines()[0])
    ap.add_argument('--trajectories', type=count(4, 20000, '(v, w) samples per step'),
                    default=400, help='about this many (v, w) samples')
    ap.add_argument('--steps', type=count(2, 1000, 'poses per trajectory'), default=31,
                    help='poses per trajectory (start included)')
    ap.add_argument('--beams', type=count(1, 10000, 'laser beams'), default=360,
                    help='laser beams (obstacle points)')
    ap.add_argument('--repeats', type=count(1, 100000, 'timed steps'), default=200,
                    help='timed steps')
    ap.add_argument('--method', default='grid', choices=('grid', 'kdtree'),
                    help='clearance method')
    ap.add_argument('--tracks', type=count(0, 1000, 'moving discs'), default=0,
                    help='moving discs checked at their predicted positions (default 0)')
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    args = ap.parse_args(argv)
    from fusion_nav.core.control.dwa import DWAConfig, DWAPlanner
    from fusion_nav.core.control.scan import scan_to_points

    robot = make_robot(args.trajectories, args.steps)
    planner = DWAPlanner(robot, DWAConfig(clearance_method=args.method, max_turn=None))
    pose = np.array([0.0, 0.0, 0.3])
    velocity = np.array([0.6, 0.2])
    goal = np.array([6.0, 2.0])
    obstacles = scan_to_points(synthetic_scan(pose, args.beams), -math.pi,
                               2.0 * math.pi / args.beams, 0.15, 12.0, pose)
    moving = moving_discs(args.tracks)
    res = planner.compute(pose, velocity, goal, obstacles, moving=moving)
    for _ in range(20):
        planner.compute(pose, velocity, goal, obstacles, moving=moving)
    times, cpu = [], []
    from fusion_nav.progress import progress
    for _ in progress(range(args.repeats), total=args.repeats, desc='dwa steps', unit='step'):
        t0, c0 = time.perf_counter(), time.process_time()
        planner.compute(pose, velocity, goal, obstacles, moving=moving)
        times.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)
    out = {
        'median_step_ms': round(statistics.median(times), 4),
        'p90_step_ms': round(float(np.percentile(times, 90)), 4),
        # less sensitive to a busy machine
        'median_step_cpu_ms': round(statistics.median(cpu), 4),
        'trajectories': int(res.samples.shape[0]),
        'steps': int(res.trajectory.shape[0]),
        'beams': args.beams,
        'obstacle_points': int(obstacles.shape[0]),
        'admissible_samples': int(res.valid.sum()),
        'method': args.method,
        'tracks': args.tracks,
        'repeats': args.repeats,
        'python': platform.python_version(),
        'numpy': np.__version__,
    }
    if args.json:
        print(json.dumps(out))
    else:
        print(f"DWA step: median {out['median_step_ms']:.3f} ms (p90 {out['p90_step_ms']:.3f} ms, "
              f"CPU {out['median_step_cpu_ms']:.3f} ms), "
              f"{out['trajectories']} trajectories x {out['steps']} poses, "
              f"{out['obstacle_points']} scan points, {args.tracks} moving discs, "
              f"method {args.method}")
    return 0


if __name__ == '__main__':
    sys.exit(run_main(PROG, main))
