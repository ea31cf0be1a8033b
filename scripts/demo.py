#!/usr/bin/env python3
"""`make demo`: the paper's Table 1 on the paper map, then the full ROS 2 navigation run.

1. Plans on maps/paper_30x30.yaml from (5, 2) to (23, 25) with traditional and adaptive A*
   and prints the Table 1 comparison next to the paper's numbers.
2. Starts the four fusion_nav nodes through scripts/launch.py, headless, with two unknown
   obstacles on the planned path, drives the simulated XQ-5 to the goal and prints the summary.
   Writes out/demo_metrics.json and out/demo_run.png.

Exit status: the launcher's (0 only when the goal was reached without collision).
"""
from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fusion_nav.cli.args import StrictParser, count, run_main  # noqa: E402

PROG = 'demo.py'
MAX_REPEATS = 10000


def main(argv: list[str] | None = None) -> int:
    parser = StrictParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=ROOT / 'out', help='output folder')
    parser.add_argument('--repeats', type=count(1, MAX_REPEATS, 'timed runs per Table 1 row'),
                        default=50, help='timed runs per Table 1 row')
    parser.add_argument('--skip-ros', action='store_true', help='only print Table 1')
    args = parser.parse_args(argv)

    from fusion_nav.bench import DEFAULT_MAP, format_table1, table1
    print(format_table1(table1(DEFAULT_MAP, repeats=args.repeats)))
    if args.skip_ros:
        return 0

    args.out.mkdir(parents=True, exist_ok=True)
    env = os.environ.copy()
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    cmd = [sys.executable, str(ROOT / 'scripts' / 'launch.py'),
           '--map', str(DEFAULT_MAP), '--start', '5', '2', '1.57', '--goal', '23', '25',
           '--obstacles', '2', '--seed', '1',
           '--metrics', str(args.out / 'demo_metrics.json'),
           '--plot', str(args.out / 'demo_run.png')]
    print('\nFull stack (map_loader, sim_base, global_planner, local_planner):\n  '
          + ' '.join(cmd[1:]), flush=True)
    try:
        return subprocess.run(cmd, env=env, check=False).returncode
    except KeyboardInterrupt:       # the launcher has already ended its children
        return 130


if __name__ == '__main__':
    sys.exit(run_main(PROG, main))
